// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Watches a motion's newest samples: whether the operator has stopped, and how far the
/// samples leave the decided task's demonstrations.
#pragma once

#include <prescient/recognition/recognizer.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace prescient {

/// Settings of MotionMonitor (PredictorSettings' of the same names).
struct MotionMonitorSettings {
  double stop_fraction = 0.02;  ///< Still: speed below this fraction of the typical peak speed (≥ 0; 0: never) …
  double stop_time_s = 0.4;     ///< … for this long (> 0; infinity: never stopped).
  /// Diverged: the exponentially weighted mean (time constant divergence_time_s, one step per
  /// period_s) of the normalised squared residual is above this (> 0; infinity: never).
  double divergence_threshold = 9.0;
  double divergence_time_s = 0.3;
  double period_s = 0.01;
};

/// The checks that end a prediction (PrescientPredictor falls back to the delayed command):
/// - **stopped**: the speed between consecutive newest samples has stayed below stop_fraction
///   times the tasks' typical peak speed (MotionOnsetDetector::typical_peak_speed()) for
///   stop_time_s. It is timed from the sample before the first slow step.
/// - **diverged**: after a decision, each sample's squared residual under the decided task's prior,
///   divided by the prior variance and averaged over the signals, is taken at the best phase
///   within ±0.1 of t / T̂ (21 phases). A timing error is thus not a divergence. The residuals'
///   exponentially weighted mean, with weight min(1, period_s / divergence_time_s) per sample,
///   then exceeds divergence_threshold. The first residual starts the mean.
/// Everything but the constructor is noexcept and allocation-free. The task set must outlive it.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class MotionMonitor {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  MotionMonitor(const Tasks&&, MotionMonitorSettings = {}) = delete;
  MotionMonitor(const Tasks& tasks, MotionMonitorSettings settings = {})
      : tasks_(&tasks),
        s_(settings),
        previous_(Vector::Zero(tasks.signals())),
        mean_(tasks.signals()),
        var_(tasks.signals()) {
    const MotionMonitorSettings& s = settings;
    if (!(s.stop_fraction >= 0) || !std::isfinite(s.stop_fraction) || !(s.stop_time_s > 0) ||
        !(s.divergence_threshold > 0) || !(s.divergence_time_s > 0) || !(s.period_s > 0) || !std::isfinite(s.period_s))
      throw Error("MotionMonitor: expected a finite stop_fraction >= 0, stop_time_s > 0, divergence_threshold > 0, "
                  "divergence_time_s > 0 and a finite period_s > 0, got " +
                  std::to_string(s.stop_fraction) + ", " + std::to_string(s.stop_time_s) + ", " +
                  std::to_string(s.divergence_threshold) + ", " + std::to_string(s.divergence_time_s) + ", " +
                  std::to_string(s.period_s));
    peak_speed_ = MotionOnsetDetector<Scalar>::typical_peak_speed(tasks);
  }

  /// A new motion: no sample seen, not still, no divergence.
  void reset() noexcept {
    still_since_ = -1;
    has_previous_ = false;
    divergence_ = 0;
  }
  /// A new decision in the same motion: the divergence starts again; the stillness goes on.
  void clear_divergence() noexcept { divergence_ = 0; }

  /// The newest sample, sent at t (s): updates the stillness. A sample not later than the last
  /// one gives no speed, but becomes the last one.
  void track(Scalar t, const Eigen::Ref<const Vector>& y) noexcept {
    if (has_previous_ && t > previous_t_) {
      const Scalar speed = (y - previous_).norm() / (t - previous_t_);
      if (speed < Scalar(s_.stop_fraction) * peak_speed_) {
        if (still_since_ < 0) still_since_ = previous_t_;
      } else {
        still_since_ = -1;
      }
    }
    previous_ = y;
    previous_t_ = t;
    has_previous_ = true;
  }
  /// The send time the operator has been still since, or −1 while moving.
  [[nodiscard]] Scalar still_since() const noexcept { return still_since_; }
  /// Still for at least stop_time_s at send time `newest_t`.
  [[nodiscard]] bool stopped(Scalar newest_t) const noexcept {
    return still_since_ >= 0 && newest_t - still_since_ >= Scalar(s_.stop_time_s);
  }

  /// A sample at time t since the onset, under task k's prior at duration T̂: updates the
  /// divergence. `y` has the tasks' signals; k is a valid task and T̂ > 0.
  void observe(Eigen::Index k, Scalar t, Scalar duration, const Eigen::Ref<const Vector>& y) noexcept {
    Scalar r = std::numeric_limits<Scalar>::infinity();
    for (int i = -10; i <= 10; ++i) {
      tasks_->prior_at(k, t / duration + Scalar(0.01) * Scalar(i), mean_, var_);
      r = std::min(r, Scalar(((y - mean_).array().square() / var_.array()).mean()));
    }
    const Scalar a = std::min(Scalar(1), Scalar(s_.period_s / s_.divergence_time_s));
    divergence_ = divergence_ == 0 ? r : divergence_ + a * (r - divergence_);
  }
  /// The weighted mean of the normalised squared residuals (0 before a sample is observed).
  [[nodiscard]] Scalar divergence() const noexcept { return divergence_; }
  [[nodiscard]] bool diverged() const noexcept { return divergence_ > Scalar(s_.divergence_threshold); }

  [[nodiscard]] Scalar peak_speed() const noexcept { return peak_speed_; }
  [[nodiscard]] const MotionMonitorSettings& settings() const noexcept { return s_; }

 private:
  const Tasks* tasks_;
  MotionMonitorSettings s_;
  Vector previous_, mean_, var_;
  Scalar peak_speed_ = 1, previous_t_ = 0, still_since_ = -1, divergence_ = 0;
  bool has_previous_ = false;
};

}  // namespace prescient
