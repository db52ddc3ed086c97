// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The decided task's posterior over the stored samples, folded a few samples per tick and
/// rebuilt in the background when the duration estimate moves.
#pragma once

#include <prescient/pipeline/sample_history.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/promp.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace prescient {

/// Settings of RetimedPosterior (PredictorSettings' of the same names).
struct RetimingSettings {
  int refold_per_tick = 6;         ///< Stored samples folded per tick while a posterior is built (≥ 1).
  double retime_interval_s = 0.1;  ///< Ask for a new duration this often (> 0; infinity: never) …
  double retime_tolerance = 0.02;  ///< … and rebuild when it moved by more than this, relative (≥ 0; infinity: never).
  /// Conditioning corrected for the sample spacing (ProMPConditioner::set_sample_spacing()), the
  /// spacing being the stored samples' mean interval over the duration, or period_s before two.
  bool sample_spacing = false;
  double period_s = 0.01;
};

/// The posterior of the decided task, conditioned at phase t / T̂ on the stored samples of a
/// SampleHistory (t the time since the onset; samples before it are skipped). Two conditioners
/// per task are built at construction. start() begins the active one at a duration; build()
/// folds at most refold_per_tick stored samples per tick until it has caught up, and
/// observe_newest() folds a sample just stored into whichever conditioner has caught up. When
/// retime()'s duration estimate moves by more than the tolerance, the other conditioner is built
/// at the new duration, refold_per_tick samples per call, and takes over once it has caught up:
/// the active posterior is never half built. Everything but the constructor is noexcept and
/// allocation-free. The task set must outlive it.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class RetimedPosterior {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Conditioner = ProMPConditioner<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  RetimedPosterior(const Tasks&&, RetimingSettings = {}) = delete;
  RetimedPosterior(const Tasks& tasks, RetimingSettings settings = {}) : s_(settings) {
    if (settings.refold_per_tick < 1 || !(settings.retime_interval_s > 0) || !(settings.retime_tolerance >= 0) ||
        !(settings.period_s > 0) || !std::isfinite(settings.period_s))
      throw Error("RetimedPosterior: expected refold_per_tick >= 1, retime_interval_s > 0, retime_tolerance >= 0 and "
                  "a finite period_s > 0, got " +
                  std::to_string(settings.refold_per_tick) + ", " + std::to_string(settings.retime_interval_s) + ", " +
                  std::to_string(settings.retime_tolerance) + ", " + std::to_string(settings.period_s));
    conditioners_.reserve(std::size_t(2 * tasks.tasks()));
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
      conditioners_.emplace_back(tasks.model(k));
      conditioners_.emplace_back(tasks.model(k));
    }
  }

  /// Nothing folded, no rebuild (a new motion, or a decision that failed). The duration and the
  /// task stay until the next select() and start().
  void clear() noexcept {
    active_built_ = shadow_built_ = 0;
    rebuilding_ = false;
  }

  /// Follows task k (0 ≤ k < tasks): posterior() is its active conditioner, as yet unstarted.
  void select(Eigen::Index k) noexcept { active_index_ = std::size_t(2 * k); }

  /// Begins the active posterior at `duration_s` (> 0) at robot time `now_s`: reset, nothing
  /// folded; the first retime() asks for a duration retime_interval_s later.
  void start(Scalar duration_s, const SampleHistory<Scalar>& history, Scalar now_s) noexcept {
    duration_ = duration_s;
    reset(active(), duration_, history);
    active_built_ = 0;
    last_retime_ = now_s;
  }

  /// Folds into the active posterior at most refold_per_tick stored samples it has not seen.
  void build(const SampleHistory<Scalar>& history, Scalar onset_s) noexcept {
    fold(active(), active_built_, duration_, history, onset_s);
  }

  /// The sample just stored as the history's last (`stored` samples in all, at time t since the
  /// onset): folded into each conditioner that had caught up with the ones before it.
  void observe_newest(Eigen::Index stored, Scalar t, const Eigen::Ref<const Vector>& y) noexcept {
    if (active_built_ == stored - 1 && is_success(active().observe(ProMP<Scalar, Bases>::phase(t, duration_), y)))
      ++active_built_;
    if (rebuilding_ && shadow_built_ == stored - 1 &&
        is_success(shadow().observe(ProMP<Scalar, Bases>::phase(t, shadow_duration_), y)))
      ++shadow_built_;
  }

  /// While a rebuild runs: folds into it and, once it has caught up, makes it the posterior.
  /// Otherwise, once retime_interval_s has passed since the last request: asks `estimate()` for
  /// the duration and, if it differs from duration() by more than the tolerance, starts a
  /// rebuild at it. True when the posterior changed duration in this call.
  template <typename Estimate>
  bool retime(Scalar now_s, const SampleHistory<Scalar>& history, Scalar onset_s, Estimate&& estimate) noexcept {
    if (rebuilding_) {
      fold(shadow(), shadow_built_, shadow_duration_, history, onset_s);
      if (shadow_built_ != history.size()) return false;
      active_index_ ^= 1u;  // caught up: swap
      std::swap(active_built_, shadow_built_);
      duration_ = shadow_duration_;
      rebuilding_ = false;
      return true;
    }
    if (now_s - last_retime_ < Scalar(s_.retime_interval_s)) return false;
    last_retime_ = now_s;
    const Scalar d = estimate();
    if (std::abs(d / duration_ - Scalar(1)) > Scalar(s_.retime_tolerance)) {
      shadow_duration_ = d;
      reset(shadow(), shadow_duration_, history);
      shadow_built_ = 0;
      rebuilding_ = true;
    }
    return false;
  }

  /// The active posterior (of the selected task; meaningful once started).
  [[nodiscard]] const Conditioner& posterior() const noexcept { return conditioners_[active_index_]; }
  /// The duration T̂ the posterior is conditioned at (the last start()'s or rebuild's).
  [[nodiscard]] Scalar duration() const noexcept { return duration_; }
  /// Stored samples the active posterior has folded.
  [[nodiscard]] Eigen::Index built() const noexcept { return active_built_; }
  /// True while a posterior at a new duration is being built.
  [[nodiscard]] bool rebuilding() const noexcept { return rebuilding_; }
  [[nodiscard]] const RetimingSettings& settings() const noexcept { return s_; }

 private:
  Conditioner& active() noexcept { return conditioners_[active_index_]; }
  Conditioner& shadow() noexcept { return conditioners_[active_index_ ^ 1u]; }

  /// Resets `c` for a posterior at `duration` with the sample spacing of the stored history.
  void reset(Conditioner& c, Scalar duration, const SampleHistory<Scalar>& history) noexcept {
    c.reset();
    if (!s_.sample_spacing) return;
    const Scalar interval = history.mean_interval(Scalar(s_.period_s));
    static_cast<void>(c.set_sample_spacing(interval / duration));
  }

  void fold(Conditioner& c, Eigen::Index& built, Scalar duration, const SampleHistory<Scalar>& history,
            Scalar onset_s) noexcept {
    const auto observe = [&](Scalar t, const auto& y) {
      static_cast<void>(c.observe(ProMP<Scalar, Bases>::phase(t, duration), y));
    };
    history.feed(observe, built, s_.refold_per_tick, onset_s, [] { return true; });
  }

  RetimingSettings s_;
  std::vector<Conditioner> conditioners_;
  std::size_t active_index_ = 0;
  Eigen::Index active_built_ = 0, shadow_built_ = 0;
  Scalar duration_ = 1, shadow_duration_ = 1, last_retime_ = 0;
  bool rebuilding_ = false;
};

}  // namespace prescient
