// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Policy blending between delayed and predicted references, Eq. (19)–(20), per signal.
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace prescient {

/// The sigmoid of Eq. (20) on a normalised progress p ∈ [0, 1], rescaled so that it starts at
/// exactly 0 and ends at exactly 1 (Eq. (20) itself runs from 0.0025 to 0.9975; the rescaling
/// removes the two small jumps and keeps its shape). Monotone and C^∞ on [0, 1].
[[nodiscard]] inline double blend_sigmoid(double p) noexcept {
  p = std::clamp(p, 0.0, 1.0);
  const auto s = [](double x) { return 1.0 / (1.0 + std::exp(-12.0 * (x - 0.5))); };
  static const double s0 = s(0.0), s1 = s(1.0);
  return (s(p) - s0) / (s1 - s0);
}

/// Per-signal policy blending, Eq. (19): y' = (1 − β_n) y_d + β_n y_p, with β_n ramped by
/// Eq. (20) over Δy_n ticks, Δy_n being the gap between the delayed and the predicted reference
/// when the ramp starts, in mm for Cartesian signals or deg × 10⁻¹ for postural ones.
///
/// The unit conversion is per signal: `ticks_per_unit` = 1000 for a Cartesian signal in metres
/// (one tick per mm), 1800/π ≈ 572.96 for an angle in radians (one tick per 0.1°), 1 for a
/// signal in mm, 10 for one in degrees. The ramp length is clamped to [min_ticks, max_ticks].
/// Ramps start from the current β, so switching direction mid-ramp never jumps.
template <typename Scalar = double>
class PolicyBlender {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /// Ticks per signal unit for a Cartesian signal in metres (Eq. (20): one tick per mm).
  static constexpr double cartesian_m = 1000.0;
  /// Ticks per signal unit for an angle in radians (Eq. (20): one tick per 0.1 degree).
  static constexpr double postural_rad = 1800.0 / 3.14159265358979323846;

  PolicyBlender(const Vector& ticks_per_unit, long min_ticks = 1, long max_ticks = 300)
      : per_unit_(ticks_per_unit),
        from_(Vector::Zero(ticks_per_unit.size())),
        to_(Vector::Zero(ticks_per_unit.size())),
        beta_(Vector::Zero(ticks_per_unit.size())),
        length_(Eigen::VectorXi::Ones(ticks_per_unit.size())),
        tick_(Eigen::VectorXi::Zero(ticks_per_unit.size())),
        min_ticks_(min_ticks),
        max_ticks_(max_ticks) {
    if (ticks_per_unit.size() < 1) throw Error("PolicyBlender: no signals");
    for (Eigen::Index i = 0; i < ticks_per_unit.size(); ++i)
      if (!(ticks_per_unit(i) > 0) || !std::isfinite(ticks_per_unit(i)))
        throw Error("PolicyBlender: ticks_per_unit must be positive and finite");
    if (min_ticks < 1 || max_ticks < min_ticks) throw Error("PolicyBlender: need 1 <= min_ticks <= max_ticks");
  }

  [[nodiscard]] Eigen::Index signals() const noexcept { return per_unit_.size(); }

  /// Back to fully delayed (β = 0), no ramp running.
  void reset() noexcept {
    beta_.setZero();
    from_.setZero();
    to_.setZero();
    tick_.setZero();
    length_.setOnes();
    target_ = 0;
  }

  /// Starts a ramp towards the prediction (target 1) or back to the delayed command (target 0),
  /// sized from the current gap |y_p − y_d| of each signal.
  [[nodiscard]] Status start(Scalar target, const Eigen::Ref<const Vector>& delayed,
                             const Eigen::Ref<const Vector>& predicted) noexcept {
    if (delayed.size() != signals() || predicted.size() != signals() || !(target == 0 || target == 1))
      return Status::invalid_input;
    for (Eigen::Index i = 0; i < signals(); ++i) {
      if (!std::isfinite(delayed(i)) || !std::isfinite(predicted(i))) return Status::invalid_input;
    }
    target_ = target;
    for (Eigen::Index i = 0; i < signals(); ++i) {
      const double gap_ticks = std::abs(double(predicted(i) - delayed(i))) * double(per_unit_(i));
      length_(i) = int(std::clamp<double>(std::round(gap_ticks), double(min_ticks_), double(max_ticks_)));
      tick_(i) = 0;
      from_(i) = beta_(i);
      to_(i) = target;
    }
    return Status::ok;
  }

  /// One control tick: advances every ramp by one step and writes Eq. (19) into `out`.
  [[nodiscard]] Status step(const Eigen::Ref<const Vector>& delayed, const Eigen::Ref<const Vector>& predicted,
                            Eigen::Ref<Vector> out) noexcept {
    if (delayed.size() != signals() || predicted.size() != signals() || out.size() != signals())
      return Status::invalid_input;
    for (Eigen::Index i = 0; i < signals(); ++i) {
      if (tick_(i) < length_(i)) ++tick_(i);
      const double s = blend_sigmoid(double(tick_(i)) / double(length_(i)));
      beta_(i) = Scalar(from_(i) + (to_(i) - from_(i)) * s);
      out(i) = (Scalar(1) - beta_(i)) * delayed(i) + beta_(i) * predicted(i);  // Eq. (19)
    }
    return Status::ok;
  }

  /// β_n of each signal after the last step.
  [[nodiscard]] const Vector& weights() const noexcept { return beta_; }
  /// The ramp target (0: delayed, 1: predicted).
  [[nodiscard]] Scalar target() const noexcept { return target_; }
  /// True when every ramp has reached its target.
  [[nodiscard]] bool settled() const noexcept { return (tick_.array() >= length_.array()).all(); }
  /// The ramp length in ticks chosen for each signal by the last start().
  [[nodiscard]] const Eigen::VectorXi& ramp_ticks() const noexcept { return length_; }

 private:
  Vector per_unit_, from_, to_, beta_;
  Eigen::VectorXi length_, tick_;
  long min_ticks_, max_ticks_;
  Scalar target_ = 0;
};

}  // namespace prescient

static_assert(prescient::Blender<prescient::PolicyBlender<double>>);
