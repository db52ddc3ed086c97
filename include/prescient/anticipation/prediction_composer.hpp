// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The anticipated prediction composed from a posterior mean: anchoring, the
/// demonstrations' continuation, velocity matching and the offset fade.
#pragma once

#include <prescient/anticipation/anticipation.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <cmath>
#include <string>

namespace prescient {

/// How the prediction is composed around the posterior mean (PrescientPredictor's settings of the
/// same names).
struct CompositionSettings {
  bool anchor = true;              ///< the prediction passes through the newest sample
  double continuation_weight = 0;  ///< β in [0, 1]: the continuation's share
  double velocity_horizon_s = 0;   ///< h ≥ 0: velocity matching's time constant (0: off)
  double offset_fade = 0;          ///< p ≥ 0: the offset fade's power (0: off)
};

/// The anticipated prediction P(t) from the posterior mean m(t), as PrescientPredictor makes its
/// reference and `prescient-eval table1` predicts the rest of a motion. With y_n the newest
/// sample, at time t_n since the motion start:
///
///     a    = y_n − m(t_n)                                  anchoring (0 when off)
///     c(t) = (1 − β) (m(t) + a) + β (y_n + d(t) − d(t_n))   d: the continuation's displacement
///     p(t) = c(t) + g · velocity_ramp(t − t_n, h),          g = (c(t_o) − y_o) / (t_n − t_o)
///     P(t) = m(t) + f(t) ∘ (p(t) − m(t)),                   f = offset_fade_factor(v(t), v(t_n), p)
///
/// y_o is an earlier sample at t_o (velocity_partner()), v the prior variance per signal. β = 0,
/// or a prediction begun without the continuation, leaves c = m + a; without match_velocity() g
/// is 0; p = 0 leaves f = 1.
///
/// The sources are callables the caller owns: `mean(t, Vector& out) -> bool` (false: the
/// posterior cannot be queried), `displacement(t, Vector& out)` and `variance(t, Vector& out)`.
/// Each is called only when its part is on. begin() → match_velocity() → at()…, all noexcept and
/// allocation-free if the sources are; the constructor allocates.
template <typename Scalar = double>
class PredictionComposer {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /// `signals` ≥ 1. Throws Error for settings out of range.
  PredictionComposer(Eigen::Index signals, CompositionSettings s)
      : s_(checked(s)),
        anchor_(Vector::Zero(signals > 0 ? signals : 0)),
        gap_(Vector::Zero(anchor_.size())),
        newest_(Vector::Zero(anchor_.size())),
        d_newest_(Vector::Zero(anchor_.size())),
        v_newest_(Vector::Ones(anchor_.size())),
        m_(Vector::Zero(anchor_.size())),
        d_(Vector::Zero(anchor_.size())),
        v_(Vector::Ones(anchor_.size())) {
    if (signals < 1) throw Error("PredictionComposer: expected at least 1 signal, got " + std::to_string(signals));
  }

  [[nodiscard]] Eigen::Index signals() const noexcept { return anchor_.size(); }
  [[nodiscard]] const CompositionSettings& settings() const noexcept { return s_; }

  /// Starts a prediction from the newest sample `y_n` (size signals()) at `t_n`. `continued`:
  /// whether the continuation can be queried (β then applies). If mean(t_n) fails, the anchor is 0.
  /// Clears velocity matching's gap.
  template <typename Mean, typename Displacement, typename Variance>
  void begin(Scalar t_n, const Eigen::Ref<const Vector>& y_n, bool continued, Mean&& mean,
             Displacement&& displacement, Variance&& variance) noexcept {
    t_newest_ = t_n;
    newest_ = y_n;
    beta_ = continued ? Scalar(s_.continuation_weight) : Scalar(0);
    anchor_.setZero();
    if (s_.anchor) {
      if (mean(t_n, anchor_)) anchor_ = newest_ - anchor_;
      else anchor_.setZero();
    }
    if (beta_ > 0) displacement(t_n, d_newest_);
    if (s_.offset_fade > 0) variance(t_n, v_newest_);
    gap_.setZero();
  }

  /// Velocity matching from the earlier sample `y_o` at `t_o`, `interval_s` = t_n − t_o > 0 (passed
  /// as the caller computes it, from absolute times). False, and no gap, if velocity matching is off, the
  /// interval is not positive, or mean(t_o) fails.
  template <typename Mean, typename Displacement>
  bool match_velocity(Scalar t_o, Scalar interval_s, const Eigen::Ref<const Vector>& y_o, Mean&& mean,
                      Displacement&& displacement) noexcept {
    gap_.setZero();
    if (!(s_.velocity_horizon_s > 0) || !(interval_s > 0) || !mean(t_o, gap_)) {
      gap_.setZero();
      return false;
    }
    gap_ += anchor_;
    blend(t_o, displacement, gap_);
    gap_ = (gap_ - y_o) / interval_s;
    return true;
  }

  /// P(t) into `out` (size signals()); false, with `out` untouched, if mean(t) fails.
  template <typename Mean, typename Displacement, typename Variance, typename Out>
  bool at(Scalar t, Mean&& mean, Displacement&& displacement, Variance&& variance, Out&& out) noexcept {
    if (!mean(t, m_)) return false;
    out = m_;
    out += anchor_;
    blend(t, displacement, out);
    out += gap_ * Scalar(velocity_ramp(double(t - t_newest_), s_.velocity_horizon_s));
    if (s_.offset_fade > 0) {
      variance(t, v_);
      for (Eigen::Index n = 0; n < out.size(); ++n)
        out(n) = m_(n) + Scalar(offset_fade_factor(double(v_(n)), double(v_newest_(n)), s_.offset_fade)) * (out(n) - m_(n));
    }
    return true;
  }

  /// a, the anchoring offset of the prediction begun last (0 when off).
  [[nodiscard]] const Vector& anchor() const noexcept { return anchor_; }
  /// g, velocity matching's gap per second (0 without match_velocity()).
  [[nodiscard]] const Vector& velocity_gap() const noexcept { return gap_; }
  /// The continuation's weight in the prediction begun last (0 if it was begun without it).
  [[nodiscard]] Scalar continuation_weight() const noexcept { return beta_; }

 private:
  static CompositionSettings checked(const CompositionSettings& s) {
    if (!(s.continuation_weight >= 0 && s.continuation_weight <= 1))
      throw Error("PredictionComposer: continuation_weight must be in [0, 1], got " + std::to_string(s.continuation_weight));
    if (!(s.velocity_horizon_s >= 0) || !std::isfinite(s.velocity_horizon_s))
      throw Error("PredictionComposer: velocity_horizon_s must be finite and >= 0, got " + std::to_string(s.velocity_horizon_s));
    if (!(s.offset_fade >= 0) || !std::isfinite(s.offset_fade))
      throw Error("PredictionComposer: offset_fade must be finite and >= 0, got " + std::to_string(s.offset_fade));
    return s;
  }

  /// v ← (1 − β) v + β (y_n + d(t) − d(t_n)), when β > 0.
  template <typename Displacement, typename V>
  void blend(Scalar t, Displacement& displacement, V&& v) noexcept {
    if (!(beta_ > 0)) return;
    displacement(t, d_);
    v = (Scalar(1) - beta_) * v + beta_ * (newest_ + d_ - d_newest_);
  }

  CompositionSettings s_;
  Vector anchor_, gap_, newest_, d_newest_, v_newest_, m_, d_, v_;
  Scalar t_newest_ = 0, beta_ = 0;
};

}  // namespace prescient
