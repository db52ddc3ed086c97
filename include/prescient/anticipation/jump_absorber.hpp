// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Jump absorption: a reference filter that takes a burst's jump into an offset and fades it.
#pragma once

#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace prescient {

/// Filters a reference r* so that it moves at most about twice a speed limit v_n per signal,
/// without losing where r* goes (PredictorSettings::jump_time_constant_s in the predictor).
/// Packets that arrive in a burst move the newest sample, and with it r*, by a large step in one
/// tick. Per signal n and tick of length Δt, an offset o takes what r* moves faster than v_n,
/// and fades exponentially with the time constant τ, at most at the limit, unless that is slower
/// than a fade with the time constant `slow_s` (the longest task's mean duration T̄):
///
///     o ← o − clamp((1 − e^(−Δt/τ)) o, ±max(v_n Δt, (1 − e^(−Δt/T̄)) |o|)) − (Δr* − clamp(Δr*, ±v_n Δt)),
///     output = r* + o.
///
/// So while |o| ≤ T̄ v_n the output moves at most 2 v_n Δt per tick. The floor is for a signal
/// with v_n = 0: its offset still fades, with the time constant T̄. Once the offset has faded, a
/// reference slower than the limits passes unchanged. τ = 0 turns the filter off: the output
/// is the reference. The first step after construction or reset() starts with no offset.
/// Construct (allocates) → step()…; step() and reset() are noexcept and allocation-free.
template <typename Scalar = double>
class JumpAbsorber {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /// `limits` v_n ≥ 0 per signal (finite), `tau_s` τ ≥ 0 (0: off), `slow_s` T̄ > 0 (finite).
  /// Throws Error otherwise.
  JumpAbsorber(Vector limits, Scalar tau_s, Scalar slow_s)
      : limit_(std::move(limits)),
        last_(Vector::Zero(limit_.size())),
        offset_(Vector::Zero(limit_.size())),
        tau_(tau_s),
        slow_(slow_s) {
    if (!limit_.allFinite() || (limit_.array() < 0).any())
      throw Error("JumpAbsorber: the speed limits must be finite and >= 0");
    if (!(tau_s >= 0) || !std::isfinite(tau_s))
      throw Error("JumpAbsorber: the time constant must be finite and >= 0 (0: off), got " + std::to_string(double(tau_s)));
    if (!(slow_s > 0) || !std::isfinite(slow_s))
      throw Error("JumpAbsorber: the slow time constant must be finite and > 0, got " + std::to_string(double(slow_s)));
  }

  /// v_n: `factor` times the fastest any task's prior mean moves signal n, on a grid of 200
  /// phases at the task's mean duration.
  template <int Bases>
  [[nodiscard]] static Vector speed_limits(const TaskSet<Scalar, Bases>& tasks, double factor) {
    Vector peak = Vector::Zero(tasks.signals());
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
      const auto& m = tasks.model(k);
      Vector prev = m.mean_at(Scalar(0));
      for (int g = 1; g <= 200; ++g) {
        const Vector cur = m.mean_at(Scalar(g) / 200);
        peak = peak.cwiseMax(((cur - prev) * Scalar(200) / Scalar(m.mean_duration_s())).cwiseAbs());
        prev = cur;
      }
    }
    return Scalar(factor) * peak;
  }

  /// The next step starts again with no offset.
  void reset() noexcept {
    started_ = false;
    offset_.setZero();
  }

  /// One tick at time `now_s` (a step back in time counts as Δt = 0): `out` = `reference` + the
  /// offset. invalid_input (nothing changed) on a size mismatch or a non-finite time or reference.
  [[nodiscard]] Status step(Scalar now_s, const Eigen::Ref<const Vector>& reference, Eigen::Ref<Vector> out) noexcept {
    if (reference.size() != limit_.size() || out.size() != limit_.size() || !std::isfinite(now_s) || !reference.allFinite())
      return Status::invalid_input;
    if (tau_ == 0) {
      out = reference;
      return Status::ok;
    }
    if (!started_) {
      started_ = true;
      last_ = reference;
      offset_.setZero();
      time_ = now_s;
    }
    const Scalar dt = std::max(Scalar(0), now_s - time_);
    const Scalar decay = std::exp(-dt / tau_), slow = 1 - std::exp(-dt / slow_);
    for (Eigen::Index n = 0; n < limit_.size(); ++n) {
      const Scalar change = reference(n) - last_(n), c = limit_(n) * dt;
      // The offset fades exponentially with τ, at most at the limit (with the clamped change,
      // the output then moves at most 2 v_n Δt per tick), unless that is slower than a fade
      // with T̄: so it fades where the limit is zero too.
      const Scalar cap = std::max(c, slow * std::abs(offset_(n)));
      const Scalar fade = std::clamp((1 - decay) * offset_(n), -cap, cap);
      offset_(n) -= fade + (change - std::clamp(change, -c, c));
    }
    last_ = reference;
    time_ = now_s;
    out = reference + offset_;
    return Status::ok;
  }

  [[nodiscard]] const Vector& limits() const noexcept { return limit_; }
  [[nodiscard]] const Vector& offset() const noexcept { return offset_; }
  [[nodiscard]] Scalar time_constant_s() const noexcept { return tau_; }
  [[nodiscard]] Eigen::Index signals() const noexcept { return limit_.size(); }

 private:
  Vector limit_, last_, offset_;
  Scalar tau_, slow_, time_ = 0;
  bool started_ = false;
};

}  // namespace prescient
