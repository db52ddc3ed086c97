// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Soft anticipation: before the decision, the displacement the task posterior predicts,
/// a mixture of the tasks' prior means.
#pragma once

#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace prescient {

/// The displacement from the newest sample that the recognizer's scores predict before any task
/// is decided (PredictorSettings::soft_anticipation):
///
///     d = Σ_k p_k (μ_k(t_ref / T_k) − μ_k(t_new / T_k)),   p_k ∝ exp(τ (ℓ_k − max_j ℓ_j)),
///
/// ℓ_k the best log-likelihood among task k's (task, duration) hypotheses, T_k that hypothesis's
/// duration, τ the recognizer's temperature, μ_k task k's prior mean and t_ref, t_new times since
/// the onset. Tasks ruled out by the caller's predicate get p_k = 0; tasks with p_k ≤ 10⁻⁴ are
/// skipped. Construct (allocates) → displacement()…, which is noexcept and allocation-free.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class SoftAnticipation {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  SoftAnticipation(const Tasks&&, Scalar) = delete;
  /// `temperature` τ > 0 (finite): RecognitionSettings::temperature. Throws Error otherwise.
  SoftAnticipation(const Tasks& tasks, Scalar temperature)
      : tasks_(&tasks),
        temperature_(temperature),
        weight_(std::size_t(tasks.tasks())),
        duration_(std::size_t(tasks.tasks())),
        mean_(tasks.signals()) {
    if (!(temperature > 0) || !std::isfinite(temperature))
      throw Error("SoftAnticipation: the temperature must be finite and > 0, got " + std::to_string(double(temperature)));
  }

  /// d into `out` (size signals()) from the scores `sc` of this task set (HypothesisScores, or
  /// any type with its observations(), size(), task(h), duration_s(h) and loglik(h), as
  /// ScoredClassifier requires), for the times t_ref and t_new since the onset. `excluded(k)` is true for a task that is ruled out. False, with `out`
  /// unspecified, when nothing is scored yet, every task is ruled out, `out` has the wrong size,
  /// or d is not finite.
  template <typename Scores, typename Excluded>
  bool displacement(const Scores& sc, Excluded&& excluded, Scalar t_ref, Scalar t_new,
                    Eigen::Ref<Vector> out) noexcept {
    if (sc.observations() == 0 || out.size() != tasks_->signals()) return false;
    const Eigen::Index k_count = tasks_->tasks();
    Scalar mx = -std::numeric_limits<Scalar>::infinity();
    std::fill(weight_.begin(), weight_.end(), -std::numeric_limits<Scalar>::infinity());
    for (std::size_t h = 0; h < sc.size(); ++h) {
      const auto k = std::size_t(sc.task(h));
      if (excluded(Eigen::Index(k)) || !(sc.loglik(h) > weight_[k])) continue;
      weight_[k] = sc.loglik(h);
      duration_[k] = sc.duration_s(h);
      mx = std::max(mx, sc.loglik(h));
    }
    if (!std::isfinite(mx)) return false;
    Scalar z = 0;
    for (Eigen::Index k = 0; k < k_count; ++k) {
      Scalar& w = weight_[std::size_t(k)];
      w = std::isfinite(w) ? std::exp(temperature_ * (w - mx)) : Scalar(0);
      z += w;
    }
    out.setZero();
    for (Eigen::Index k = 0; k < k_count; ++k) {
      Scalar& w = weight_[std::size_t(k)];
      w /= z;
      if (!(w > Scalar(1e-4))) continue;  // negligible tasks are skipped
      const Scalar dur = duration_[std::size_t(k)];
      tasks_->prior_mean_at(k, t_ref / dur, mean_);
      out += w * mean_;
      tasks_->prior_mean_at(k, t_new / dur, mean_);
      out -= w * mean_;
    }
    return out.allFinite();
  }

  /// p_k per task from the last displacement() that got that far (0 for a task ruled out).
  [[nodiscard]] const std::vector<Scalar>& weights() const noexcept { return weight_; }

 private:
  const Tasks* tasks_;
  Scalar temperature_;
  std::vector<Scalar> weight_, duration_;
  Vector mean_;
};

}  // namespace prescient
