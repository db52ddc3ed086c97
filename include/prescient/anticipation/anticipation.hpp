// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Motion anticipation: which time of the prediction becomes the reference (Eq. (15)–(18)),
/// and the buffer of following samples used when packets are late or lost.
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace prescient {

/// What the reference compensates.
enum class Compensation {
  none,        ///< Eq. (16): reconstruct the last received sample, y(t − τ_f).
  forward,     ///< Eq. (17): the operator's current command, y(t) (Table 2's protocol).
  round_trip,  ///< Eq. (18): y(t + τ̂_b), so that the delayed video matches the operator now.
};

/// Times since the motion start t₀ used by anticipation.
struct AnticipationTimes {
  double conditioning_s = 0;  ///< t* = t − τ_f(t) − t₀ of the newest sample (Eq. (15)).
  double reference_s = 0;     ///< The time whose prediction is the reference (Eq. (16)–(18)).
};

/// Eq. (15)–(18): `now_s` is the robot clock, `newest_send_s` the (receiver-clock) send time of
/// the newest sample, `onset_s` the motion start, `backward_delay_s` the estimate τ̂_b.
[[nodiscard]] inline AnticipationTimes anticipation_times(double now_s, double newest_send_s, double onset_s,
                                                          double backward_delay_s, Compensation c) noexcept {
  AnticipationTimes a;
  a.conditioning_s = newest_send_s - onset_s;  // t − τ_f(t) − t₀
  switch (c) {
    case Compensation::none: a.reference_s = a.conditioning_s; break;
    case Compensation::forward: a.reference_s = now_s - onset_s; break;  // t* + τ_f
    case Compensation::round_trip: a.reference_s = now_s - onset_s + backward_delay_s; break;  // t* + τ_f + τ̂_b
  }
  return a;
}

/// Velocity matching. The anticipated prediction P(t) passes through the newest received sample
/// y(t_a) (anchoring), but its velocity there is the model's. With an earlier received sample
/// y(t_o), the observed velocity exceeds P's by g = (P(t_o) − y(t_o)) / (t_a − t_o), and the
/// reference becomes P(t) + g · velocity_ramp(t − t_a, h): the observed velocity at t_a, relaxing
/// to the model's with the time constant h, the offset growing to g · h at most.
/// velocity_ramp(lead, h) = h (1 − e^(−lead / h)) for lead ≥ 0, h > 0; 0 for lead ≤ 0 or h ≤ 0.
[[nodiscard]] inline double velocity_ramp(double lead_s, double horizon_s) noexcept {
  if (!(lead_s > 0) || !(horizon_s > 0)) return 0.0;
  return -horizon_s * std::expm1(-lead_s / horizon_s);
}

/// The offset fade (PredictorSettings::offset_fade): the factor f = min(1, s / s_newest)^p by
/// which a signal's departure from the posterior mean is scaled, from the prior variances
/// var = s² at the anticipated time and var_newest at the newest sample. 1 where the spread does
/// not shrink, for p ≤ 0, or when var_newest is not positive.
[[nodiscard]] inline double offset_fade_factor(double var, double var_newest, double p) noexcept {
  if (!(p > 0) || !(var_newest > 0) || !(var < var_newest)) return 1.0;
  return std::pow(std::max(var, 0.0) / var_newest, 0.5 * p);
}

/// The earlier sample of velocity matching: among the samples i in [first, last], the one whose
/// time `time_of(i)` is nearest `newest_s − window_s`, within [newest_s − 1.5 window_s,
/// newest_s − 0.5 window_s]; −1 if there is none (or window_s ≤ 0). Times need not be sorted:
/// reordered packets are stored in arrival order.
template <typename TimeOf>
[[nodiscard]] Eigen::Index velocity_partner(TimeOf&& time_of, Eigen::Index first, Eigen::Index last, double newest_s,
                                            double window_s) noexcept {
  Eigen::Index best = -1;
  if (!(window_s > 0)) return best;
  double best_gap = 0.5 * window_s;
  for (Eigen::Index i = last; i >= first; --i) {
    const double gap = std::abs(newest_s - double(time_of(i)) - window_s);
    if (gap <= best_gap && (best < 0 || gap < best_gap)) {
      best = i;
      best_gap = gap;
    }
  }
  return best;
}

/// The predicted samples following the current reference, one per control period, kept so that
/// the controller still has a reference when no new prediction can be made (Eq. (18), "the
/// remaining samples are given to the controller"). Preallocated; allocation-free.
template <typename Scalar = double>
class ReferenceBuffer {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  ReferenceBuffer(Eigen::Index signals, Eigen::Index horizon, Scalar period_s)
      : samples_(signals, horizon), period_(period_s) {
    if (signals < 1 || horizon < 1 || !(period_s > 0)) throw Error("ReferenceBuffer: need signals, horizon >= 1 and period > 0");
  }

  /// Refills the buffer: sample i is `predict(start_s + i · period, column)`.
  template <typename F>
  void fill(Scalar start_s, F&& predict) noexcept {
    start_ = start_s;
    for (Eigen::Index i = 0; i < samples_.cols(); ++i) {
      auto col = samples_.col(i);
      predict(start_s + Scalar(i) * period_, col);
    }
    valid_ = true;
  }
  void invalidate() noexcept { valid_ = false; }
  [[nodiscard]] bool valid() const noexcept { return valid_; }

  /// The buffered reference at `time_s` (linear interpolation; held at the last sample past the
  /// horizon). Returns saturated past the horizon, not_initialised if never filled.
  [[nodiscard]] Status at(Scalar time_s, Eigen::Ref<Vector> out) const noexcept {
    if (!valid_) return Status::not_initialised;
    if (out.size() != samples_.rows()) return Status::invalid_input;
    const Scalar x = (time_s - start_) / period_;
    if (!(x >= 0)) {
      out = samples_.col(0);
      return Status::ok;
    }
    const Eigen::Index last = samples_.cols() - 1;
    if (x >= Scalar(last)) {
      out = samples_.col(last);
      return x > Scalar(last) ? Status::saturated : Status::ok;
    }
    const Eigen::Index i = Eigen::Index(x);
    const Scalar a = x - Scalar(i);
    out = (Scalar(1) - a) * samples_.col(i) + a * samples_.col(i + 1);
    return Status::ok;
  }
  [[nodiscard]] Eigen::Index horizon() const noexcept { return samples_.cols(); }

 private:
  Matrix samples_;
  Scalar period_, start_ = 0;
  bool valid_ = false;
};

}  // namespace prescient

static_assert(prescient::SampleBuffer<prescient::ReferenceBuffer<double>>);
