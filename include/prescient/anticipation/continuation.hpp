// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The continuation of the demonstrations: each demonstration of the decided task is
/// aligned to the observations by open-end dynamic time warping, and the prediction of the rest
/// is the demonstrations' own displacement from the matched point, at their own pace, weighted by
/// how well they match (docs/promp.md, "Continuing the demonstrations").
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace prescient {

/// Settings of DemonstrationContinuation (chosen on leave-one-out folds, docs/promp.md).
struct ContinuationSettings {
  /// Phases at which each demonstration is tabulated (its own reconstruction from the ProMP's
  /// weights w_i, Eq. (7), at its own duration); the alignment's resolution. ≥ 2.
  Eigen::Index grid = 201;
  /// An observation is aligned only once it is this fraction of the task's mean duration T̄ after
  /// the previous aligned one (the first is always aligned). > 0.
  double spacing = 0.0025;
  /// τ > 0 of the weights: demonstration i with mean alignment cost c_i weighs
  /// exp(−(c_i − min c) / (τ · median c)).
  double temperature = 0.5;
  /// κ ≥ 0, with Coupling::per_signal (each signal aligned on its own): signal n's local cost is
  /// (y_n − x_n)² / v̄_n + κ · (1/N) Σ_m (y_m − x_m)² / v̄_m. A signal that hardly moves matches a
  /// whole stretch of a demonstration about equally well; alone it is placed at the stretch's
  /// start, behind the motion. The mean cost of all signals places it with the others. 0: each
  /// signal alone.
  double joint_cost = 1.0;
};

/// Aligns the demonstrations of one task to the observations of a new performance and continues
/// them. The cost of matching an observation y to a demonstration's sample x is
/// Σ_n (y_n − x_n)² / v̄_n, with v̄_n the signal's prior variance averaged over the phase
/// (TaskSet::inverse_mean_variance), so that signals of different units count alike. The
/// alignment starts at both motions' start and ends anywhere in the demonstration: after the
/// observations y_1..y_a, demonstration i has reached the time s_i of its best-matching sample.
/// The prediction at time t ≥ t_a is then
///
///     d(t) = Σ_i π_i (x_i(s_i + t − t_a) − x_i(s_i)),   π_i ∝ exp(−(c_i − min c) / (τ median c)),
///
/// the displacement each demonstration made from where it matched, at its own pace, with c_i its
/// alignment cost per aligned observation. x_i is held at its end. Tables for every task are
/// built at construction (N × grid values per demonstration of every task: 1.9 MB for 10 tasks of
/// 6 demonstrations of 20 signals in double); set_task(), reset(), observe() and
/// displacement_at() allocate nothing. With Coupling::per_signal each signal is aligned and
/// weighted on its own (the signals vary independently), its cost, and so its weights, joined by
/// ContinuationSettings::joint_cost times the mean cost of all signals; the formula above then
/// holds per signal.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class DemonstrationContinuation {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;
  using Matrix = typename Tasks::Matrix;

  /// The largest grid ContinuationSettings may ask for (each demonstration is tabulated on it).
  static constexpr Eigen::Index max_grid = 100000;

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  explicit DemonstrationContinuation(const Tasks&&, ContinuationSettings = {}) = delete;
  explicit DemonstrationContinuation(const Tasks& tasks, ContinuationSettings settings = {})
      : tasks_(&tasks), s_(settings) {
    if (settings.grid < 2 || settings.grid > max_grid)
      throw Error("DemonstrationContinuation: grid must be in [2, " + std::to_string(max_grid) + "], got " +
                  std::to_string(settings.grid));
    if (!(settings.spacing > 0) || !std::isfinite(settings.spacing))
      throw Error("DemonstrationContinuation: spacing must be finite and > 0");
    if (!(settings.temperature > 0) || !std::isfinite(settings.temperature))
      throw Error("DemonstrationContinuation: temperature must be finite and > 0");
    if (!(settings.joint_cost >= 0) || !std::isfinite(settings.joint_cost))
      throw Error("DemonstrationContinuation: joint_cost must be finite and >= 0");
    const Eigen::Index n = tasks.signals(), g = settings.grid;
    Eigen::Index most = 0;
    first_.resize(std::size_t(tasks.tasks()) + 1);
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
      first_[std::size_t(k)] = std::size_t(most);
      most += tasks.model(k).demonstrations();
    }
    first_.back() = std::size_t(most);
    samples_.resize(n, most * g);
    duration_.resize(most);
    typename Tasks::Model::Basis::Vector phi(tasks.model(0).bases());
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
      const auto& model = tasks.model(k);
      const auto& p = model.parameters();
      const Eigen::Index m = model.bases();
      if (phi.size() != m) phi.resize(m);
      for (Eigen::Index i = 0; i < model.demonstrations(); ++i) {
        const Eigen::Index d = Eigen::Index(first_[std::size_t(k)]) + i;
        duration_(d) = p.durations_s[std::size_t(i)];
        for (Eigen::Index j = 0; j < g; ++j) {
          p.basis.evaluate(Scalar(j) / Scalar(g - 1), phi);
          for (Eigen::Index c = 0; c < n; ++c) samples_(c, d * g + j) = phi.dot(p.demo_weights.col(i).segment(c * m, m));
        }
      }
    }
    Eigen::Index widest = 0;
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) widest = std::max(widest, tasks.model(k).demonstrations());
    cost_.resize(g, widest * n);
    reached_.resize(widest * n);
    mean_cost_.resize(widest * n);
    weight_.resize(widest * n);
    sorted_.resize(std::size_t(widest));
    diff_.resize(n);
    joint_.resize(g);
    static_cast<void>(set_task(0));
  }

  /// Selects task k and resets; invalid_input for an index out of range.
  [[nodiscard]] Status set_task(Eigen::Index k) noexcept {
    if (k < 0 || k >= tasks_->tasks()) return Status::invalid_input;
    task_ = k;
    demos_ = tasks_->model(k).demonstrations();
    groups_ = tasks_->model(k).coupling() == Coupling::per_signal ? tasks_->signals() : 1;
    mean_duration_ = tasks_->model(k).mean_duration_s();
    reset();
    return Status::ok;
  }
  /// Forgets the observations (the task stays).
  void reset() noexcept {
    aligned_ = 0;
    newest_ = -std::numeric_limits<Scalar>::infinity();
  }

  /// One observation y (N values) at time t_s ≥ 0 since the motion start. It is aligned if it is
  /// the first or at least `spacing` · T̄ after the previous aligned one, else ignored (ok).
  /// invalid_input, with nothing changed, for a wrong size, a non-finite value or time, or a time
  /// before the previous aligned observation.
  [[nodiscard]] Status observe(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    if (y.size() != tasks_->signals() || !std::isfinite(t_s) || t_s < 0 || !y.allFinite()) return Status::invalid_input;
    if (aligned_ > 0 && t_s < newest_) return Status::invalid_input;
    if (aligned_ > 0 && t_s < newest_ + Scalar(s_.spacing) * mean_duration_) return Status::ok;
    const auto inv_var = tasks_->inverse_mean_variance(task_);
    const Eigen::Index g = s_.grid, base = Eigen::Index(first_[std::size_t(task_)]);
    for (Eigen::Index col = 0; col < demos_ * groups_; ++col) {
      const Eigen::Index i = col / groups_, q = col % groups_;  // demonstration, signal group
      auto row = cost_.col(col);
      const auto x = samples_.middleCols((base + i) * g, g);
      if (groups_ > 1 && q == 0 && s_.joint_cost > 0)  // κ times the mean cost over signals, per sample
        for (Eigen::Index j = 0; j < g; ++j) {
          diff_ = y - x.col(j);
          joint_(j) = Scalar(s_.joint_cost) * diff_.cwiseAbs2().dot(inv_var) / Scalar(groups_);
        }
      const auto cost = [&](Eigen::Index j) -> Scalar {
        if (groups_ > 1) {  // per signal: signal q, plus κ times the mean over signals
          const Scalar e = y(q) - x(q, j);
          return e * e * inv_var(q) + (s_.joint_cost > 0 ? joint_(j) : Scalar(0));
        }
        diff_ = y - x.col(j);
        return diff_.cwiseAbs2().dot(inv_var);
      };
      if (aligned_ == 0) {  // both motions start together; then only the demonstration advances
        row(0) = cost(0);
        for (Eigen::Index j = 1; j < g; ++j) row(j) = row(j - 1) + cost(j);
      } else {  // row(j) = c(j) + min(previous(j), previous(j − 1), row(j − 1)), in place
        Scalar diagonal = row(0);
        row(0) += cost(0);
        for (Eigen::Index j = 1; j < g; ++j) {
          const Scalar above = row(j);
          row(j) = cost(j) + std::min({above, diagonal, row(j - 1)});
          diagonal = above;
        }
      }
      Eigen::Index best = 0;
      mean_cost_(col) = row.minCoeff(&best);
      reached_(col) = best;
    }
    ++aligned_;
    newest_ = t_s;
    mean_cost_.head(demos_ * groups_) /= Scalar(aligned_);
    for (Eigen::Index q = 0; q < groups_; ++q) update_weights(q);
    return Status::ok;
  }

  /// d(t) above (N values), the predicted displacement from the newest aligned observation.
  /// warming_up (out zero) before any observation, invalid_input for a wrong size or a
  /// non-finite time.
  [[nodiscard]] Status displacement_at(Scalar t_s, Eigen::Ref<Vector> out) const noexcept {
    if (out.size() != tasks_->signals() || !std::isfinite(t_s)) return Status::invalid_input;
    out.setZero();
    if (aligned_ == 0) return Status::warming_up;
    const Eigen::Index g = s_.grid, base = Eigen::Index(first_[std::size_t(task_)]);
    for (Eigen::Index col = 0; col < demos_ * groups_; ++col) {
      const Eigen::Index i = col / groups_, q = col % groups_;
      const auto x = samples_.middleCols((base + i) * g, g);
      const Scalar T = duration_(base + i);
      const Scalar from = Scalar(reached_(col)) / Scalar(g - 1);
      const Scalar u = std::clamp(from + (t_s - newest_) / T, Scalar(0), Scalar(1)) * Scalar(g - 1);
      const Eigen::Index j = std::min<Eigen::Index>(Eigen::Index(u), g - 2);
      const Scalar a = u - Scalar(j);
      if (groups_ > 1)
        out(q) += weight_(col) * ((Scalar(1) - a) * x(q, j) + a * x(q, j + 1) - x(q, reached_(col)));
      else
        out += weight_(col) * ((Scalar(1) - a) * x.col(j) + a * x.col(j + 1) - x.col(reached_(col)));
    }
    return Status::ok;
  }

  [[nodiscard]] Eigen::Index task() const noexcept { return task_; }
  [[nodiscard]] Eigen::Index demonstrations() const noexcept { return demos_; }
  /// How many observations have been aligned since the last reset.
  [[nodiscard]] Eigen::Index aligned() const noexcept { return aligned_; }
  /// t_a, the time of the newest aligned observation (−∞ before any).
  [[nodiscard]] Scalar newest_time_s() const noexcept { return newest_; }
  /// True when each signal is aligned on its own (the task's ProMP has Coupling::per_signal).
  [[nodiscard]] bool per_signal() const noexcept { return groups_ > 1; }
  /// s_i, the time demonstration i has reached (0 before any observation); with per_signal(),
  /// signal n's alignment (else n is ignored).
  [[nodiscard]] Scalar reached_time_s(Eigen::Index i, Eigen::Index n = 0) const noexcept {
    const Eigen::Index c = column(i, n);
    if (c < 0) return Scalar(0);
    return Scalar(reached_(c)) / Scalar(s_.grid - 1) * duration_(Eigen::Index(first_[std::size_t(task_)]) + i);
  }
  /// c_i, demonstration i's alignment cost per aligned observation (0 before any).
  [[nodiscard]] Scalar cost(Eigen::Index i, Eigen::Index n = 0) const noexcept {
    const Eigen::Index c = column(i, n);
    return c < 0 ? Scalar(0) : mean_cost_(c);
  }
  /// π_i, the weight of demonstration i (they sum to 1; 0 before any observation).
  [[nodiscard]] Scalar weight(Eigen::Index i, Eigen::Index n = 0) const noexcept {
    const Eigen::Index c = column(i, n);
    return c < 0 ? Scalar(0) : weight_(c);
  }
  [[nodiscard]] const ContinuationSettings& settings() const noexcept { return s_; }

 private:
  /// The column of demonstration i, signal n; −1 if out of range or nothing is aligned.
  [[nodiscard]] Eigen::Index column(Eigen::Index i, Eigen::Index n) const noexcept {
    if (aligned_ == 0 || i < 0 || i >= demos_ || n < 0 || n >= tasks_->signals()) return -1;
    return i * groups_ + (groups_ > 1 ? n : 0);
  }
  /// The weights of signal group q's alignments (columns i · groups + q) from their costs.
  void update_weights(Eigen::Index q) noexcept {
    Scalar least = std::numeric_limits<Scalar>::infinity();
    for (Eigen::Index i = 0; i < demos_; ++i) {
      sorted_[std::size_t(i)] = mean_cost_(i * groups_ + q);
      least = std::min(least, sorted_[std::size_t(i)]);
    }
    const auto middle = sorted_.begin() + demos_ / 2;
    std::nth_element(sorted_.begin(), middle, sorted_.begin() + demos_);
    const Scalar scale = Scalar(s_.temperature) * *middle;
    Scalar total = 0;
    for (Eigen::Index i = 0; i < demos_; ++i) {
      const Scalar c = mean_cost_(i * groups_ + q);
      // A perfect match of at least half the demonstrations (median 0): those alone, equally.
      Scalar& w = weight_(i * groups_ + q);
      w = scale > 0 ? std::exp(-(c - least) / scale) : (c <= least ? Scalar(1) : Scalar(0));
      total += w;
    }
    for (Eigen::Index i = 0; i < demos_; ++i) weight_(i * groups_ + q) /= total;
  }

  const Tasks* tasks_;
  ContinuationSettings s_;
  std::vector<std::size_t> first_;  // first tabulated demonstration of each task (K + 1 values)
  Matrix samples_;                  // N × (all demonstrations · grid): x_i at phases j / (grid − 1)
  Vector duration_;                 // T_i of every tabulated demonstration
  Matrix cost_;                     // grid × D: the alignment's accumulated cost, one column a demo
  Eigen::Matrix<Eigen::Index, Eigen::Dynamic, 1> reached_;
  Vector mean_cost_, weight_, diff_, joint_;
  std::vector<Scalar> sorted_;
  Eigen::Index task_ = 0, demos_ = 0, aligned_ = 0;
  Eigen::Index groups_ = 1;         // signal groups aligned on their own: 1, or N (Coupling::per_signal)
  Scalar mean_duration_ = 1, newest_ = 0;
};

}  // namespace prescient

static_assert(prescient::Continuation<prescient::DemonstrationContinuation<double>>);
static_assert(prescient::Continuation<prescient::DemonstrationContinuation<double, 20>>);
