// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The prescient predictor: receives delayed packets, detects the motion onset, recognises
/// the task, estimates its duration, conditions the task's ProMP on what arrived and outputs the
/// anticipated, blended reference for every control tick.
#pragma once

#include <prescient/anticipation/anticipation.hpp>
#include <prescient/anticipation/blender.hpp>
#include <prescient/anticipation/continuation.hpp>
#include <prescient/anticipation/jump_absorber.hpp>
#include <prescient/anticipation/prediction_composer.hpp>
#include <prescient/anticipation/soft_anticipation.hpp>
#include <prescient/channel/delayed_channel.hpp>
#include <prescient/concepts.hpp>
#include <prescient/pipeline/predictor_parts.hpp>
#include <prescient/pipeline/predictor_settings.hpp>
#include <prescient/pipeline/retimed_posterior.hpp>
#include <prescient/pipeline/sample_history.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/recognition/motion_monitor.hpp>
#include <prescient/recognition/recognizer.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>
#include <prescient/timing/time_modulation.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

namespace prescient {

/// The prescient predictor for one operator stream (Fig. 7, steps 1–3).
///
/// Per control tick: receive() every packet that arrived, then tick() once. Everything is
/// preallocated at construction (two conditioners per task, with grid_timing the time
/// modulation's grid of conditioners per task, with continuation_weight > 0 the tables of every
/// demonstration, the sample history, the buffers);
/// receive() and tick() are noexcept and allocation-free. The task set must outlive it.
/// `Parts` are the backward-delay estimator, onset detector, recognizer, time modulation and
/// blender it composes (PredictorParts, the library's, by default; PaperPredictorParts for
/// Eq. (10)).
template <typename Scalar = double, int Bases = Eigen::Dynamic, typename Parts = PredictorParts<Scalar, Bases>>
  requires PredictorPartsFor<Parts, Scalar, Bases>
class PrescientPredictor {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  /// The most following samples (PredictorSettings::horizon) and stored samples
  /// (PredictorSettings::history) the settings may ask for.
  static constexpr Eigen::Index max_horizon = PredictorSettings::max_horizon;
  static constexpr std::size_t max_history = PredictorSettings::max_history;

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  PrescientPredictor(const Tasks&&, PredictorSettings = {}) = delete;
  PrescientPredictor(const Tasks& tasks, PredictorSettings settings = {})
      : tasks_(&tasks),
        s_(with_history(tasks, std::move(settings))),
        n_(tasks.signals()),
        receiver_(tasks.signals(), s_.max_delay_s),
        backward_(Parts::make_backward_delay(tasks, s_)),
        onset_(Parts::make_onset(tasks, s_)),
        redater_(Parts::make_onset(tasks, s_)),
        recognizer_(Parts::make_recognizer(tasks, s_)),
        timing_(Parts::make_timing(tasks, s_)),
        blender_(Parts::make_blender(tasks, s_)),
        soft_blender_(Parts::make_blender(tasks, s_)),
        buffer_(tasks.signals(), std::max<Eigen::Index>(2, s_.horizon), Scalar(s_.period_s)),
        history_(tasks.signals(), std::max<std::size_t>(1, s_.history)),
        posterior_(tasks, RetimingSettings{s_.refold_per_tick, s_.retime_interval_s, s_.retime_tolerance, s_.sample_spacing,
                                           s_.period_s}),
        monitor_(tasks, MotionMonitorSettings{s_.stop_fraction, s_.stop_time_s, s_.divergence_threshold,
                                              s_.divergence_time_s, s_.period_s}),
        delayed_(Vector::Zero(tasks.signals())),
        predicted_(Vector::Zero(tasks.signals())),
        reference_(Vector::Zero(tasks.signals())),
        mean_(tasks.signals()),
        var_(tasks.signals()),
        soft_(Vector::Zero(tasks.signals())),
        soft_ref_(Vector::Zero(tasks.signals())),
        soft_disp_(Vector::Zero(tasks.signals())),
        composer_(tasks.signals(), CompositionSettings{s_.anchor, s_.continuation_weight, s_.velocity_horizon_s, s_.offset_fade}),
        jumps_(JumpAbsorber<Scalar>::speed_limits(tasks, s_.jump_speed_factor), Scalar(s_.jump_time_constant_s),
               std::max(Scalar(1e-3), Scalar(longest_duration_s(tasks)))) {
    if (s_.continuation_weight > 0) continuation_.emplace(tasks, s_.continuation);
    if constexpr (ScoredClassifier<typename Parts::Recognizer>)
      if (s_.soft_anticipation) soft_mix_.emplace(tasks, Scalar(s_.recognition.temperature));
    if (s_.lower_bounds.size() || s_.upper_bounds.size()) {
      const Eigen::Index n = tasks.signals();
      const Vector lo = s_.lower_bounds.size() ? Vector(s_.lower_bounds.template cast<Scalar>())
                                               : Vector(Vector::Constant(n, -std::numeric_limits<Scalar>::infinity()));
      const Vector hi = s_.upper_bounds.size() ? Vector(s_.upper_bounds.template cast<Scalar>())
                                               : Vector(Vector::Constant(n, std::numeric_limits<Scalar>::infinity()));
      if (lo.size() != n || hi.size() != n || receiver_.set_bounds(lo, hi) != Status::ok)
        throw Error("PrescientPredictor: lower_bounds and upper_bounds need one value per signal (" + std::to_string(n) +
                    ") or none, and lower <= upper");
    }
    if (s_.grid_timing) marginal_.emplace(tasks, s_.marginal_timing);
    reset();
  }

  /// The history PredictorSettings::history = 0 gets (PredictorSettings::default_history() for
  /// the longest task's mean duration T̄).
  [[nodiscard]] static std::size_t history_for(const Tasks& tasks, const PredictorSettings& s) noexcept {
    return s.default_history(longest_duration_s(tasks));
  }

  /// Samples the history holds (PredictorSettings::history, or history_for() when it is 0).
  [[nodiscard]] std::size_t history_capacity() const noexcept { return history_.capacity(); }

  /// Forgets the motion and every packet (a new session).
  void reset() noexcept {
    receiver_.reset();
    backward_.reset();
    new_motion();
    state_ = {};
    reference_.setZero();
    jumps_.reset();
  }

  /// Feeds one packet that arrived at `now_s` (robot clock). `clock_offset_s` (robot − operator
  /// clock) is added to its stamp for unsynchronised clocks. Duplicates, stale (reordered)
  /// packets and rejected ones (non-finite, wrong size, absurd delay, a time Scalar does not
  /// resolve to 1 ms: PacketReceiver::resolvable()) never become the newest
  /// sample; stale ones still inform the posterior (conditioning is order-independent).
  Status receive(const Packet<Scalar>& p, Scalar now_s, Scalar clock_offset_s = 0) noexcept {
    const auto verdict = receiver_.receive(p, now_s, clock_offset_s);
    if (verdict == PacketReceiver<Scalar>::Verdict::rejected) return Status::invalid_input;
    if (verdict == PacketReceiver<Scalar>::Verdict::duplicate) return Status::ok;
    const Scalar sent = p.send_time_s + clock_offset_s;
    backward_.add(double(now_s - sent));
    const bool newest = verdict == PacketReceiver<Scalar>::Verdict::newest;
    const bool kept = store(sent, p.values);
    if (newest) monitor_.track(sent, p.values);
    else reordered_ = true;
    if (!onset_.started()) {
      if (newest && onset_.observe(sent, p.values) == Status::ok) {
        // Onset confirmed: the next ticks score the stored samples of this motion (catch_up()).
        history_.forget_before(onset_.onset_time_s() - Scalar(s_.pre_onset_keep_s));
        recognizer_.reset();
        recognized_ = 0;
      }
      return Status::ok;
    }
    // Past the budget, the ticks' builders take the packet from the history.
    if (++received_since_tick_ > s_.receive_budget) return Status::ok;
    // The recognizer scores the sample now while it is needed and has seen every stored sample;
    // once a decided task is predicted it waits, and catches up from the history if the
    // decision fails (PredictorSettings::recognition_catch_up).
    if (scoring() && recognized_ == history_.size() - (kept ? 1 : 0)) {
      if (sent >= onset_.onset_time_s()) static_cast<void>(recognizer_.observe(sent - onset_.onset_time_s(), p.values));
      if (kept) ++recognized_;
    }
    if (sent < onset_.onset_time_s()) return Status::ok;
    const Scalar t = sent - onset_.onset_time_s();
    if (task_ >= 0) {
      if (timing_fed_ == history_.size() - 1) {
        static_cast<void>(timing_.observe(t, p.values));
        ++timing_fed_;
      }
      monitor_.observe(task_, t, posterior_.duration(), p.values);
      // Fold directly once a posterior has caught up with the history; otherwise the builder
      // reaches this sample from the history.
      if (timing_ready_) posterior_.observe_newest(history_.size(), t, p.values);
      if (marginal_ && marginal_fed_ == history_.size() - 1) {
        static_cast<void>(marginal_->observe(t, p.values));
        ++marginal_fed_;
      }
      if (continuation_ && continuation_fed_ == history_.size() - 1) {  // a stale sample is not aligned
        static_cast<void>(continuation_->observe(t, p.values));
        ++continuation_fed_;
      }
    }
    return Status::ok;
  }

  /// One control tick at robot time `now_s`: writes the reference into `reference`.
  /// Returns warming_up before the first sample (`reference` is then left untouched: keep the
  /// robot where it is), fallback while the reference is the delayed
  /// command, ok when it is (partly) the prediction, unknown_task when recognition rejected the
  /// motion; invalid_input if `reference` has the wrong size or `now_s` is not finite or past
  /// the times Scalar resolves to 1 ms (PacketReceiver::resolvable(): 8 389 s in float).
  [[nodiscard]] Status tick(Scalar now_s, Eigen::Ref<Vector> reference) noexcept {
    if (reference.size() != n_ || !std::isfinite(now_s) || !PacketReceiver<Scalar>::resolvable(now_s))
      return Status::invalid_input;
    received_since_tick_ = 0;
    state_.used_buffer = false;
    if (!receiver_.has_sample()) {  // nothing received yet: the caller's reference stays as it is
      state_.mode = PredictorMode::waiting;
      return Status::warming_up;
    }
    delayed_ = receiver_.newest();
    state_.forward_delay_s = double(receiver_.newest_delay_s());
    state_.backward_delay_s = double(backward_.estimate_s());
    if (mode_ == PredictorMode::waiting) mode_ = PredictorMode::delayed;

    if (mode_ == PredictorMode::delayed && onset_.started() && task_ < 0 && !decided_once_ && !state_.unknown_task &&
        reordered_ && s_.redate_interval_s > 0 && now_s - last_redate_ >= Scalar(s_.redate_interval_s))
      redate(now_s);
    if (mode_ == PredictorMode::delayed && onset_.started() && task_ < 0 && !state_.unknown_task && catch_up())
      try_lock(now_s);
    // Re-arm for the next motion when the operator rests in delayed mode (e.g. after an unknown one).
    if (mode_ == PredictorMode::delayed && onset_.started() && task_ < 0 && monitor_.stopped(receiver_.newest_send_time_s()))
      new_motion();
    update_soft(now_s);
    // What the prediction is blended in from: the soft anticipation while it runs, else the
    // delayed command.
    const Vector& from = soft_on_ ? soft_ref_ : delayed_;
    if (task_ >= 0 && !timing_ready_) start_posterior(now_s);
    if (task_ >= 0 && timing_ready_) {
      feed_stored(timing_, timing_fed_, s_.timing_catch_up, [] { return true; });  // after a burst
      posterior_.build(history_, onset_.onset_time_s());
      feed_marginal();
      feed_continuation();
      const Eigen::Index stored = history_.size();
      if (mode_ == PredictorMode::preparing && posterior_.built() == stored && (!continuation_ || continuation_fed_ == stored)) {
        predict(now_s);
        static_cast<void>(blender_.start(Scalar(1), from, predicted_));
        mode_ = PredictorMode::blending_in;
      }
      if (mode_ == PredictorMode::blending_in || mode_ == PredictorMode::predicting) {
        retime(now_s);
        check_fallback();
      }
    }
    if (mode_ == PredictorMode::blending_in || mode_ == PredictorMode::predicting || mode_ == PredictorMode::falling_back) {
      predict(now_s);
      static_cast<void>(blender_.step(from, predicted_, reference_));
      if (mode_ == PredictorMode::blending_in && blender_.settled()) {
        mode_ = PredictorMode::predicting;
        soft_on_ = false;
        soft_blender_.reset();
      }
      if (mode_ == PredictorMode::falling_back && blender_.settled()) {
        if (retry_) {
          reopen();
        } else {
          new_motion();
          mode_ = PredictorMode::delayed;
        }
      }
    } else {
      reference_ = from;
    }
    // Jump absorption when on (reference_ and now_s are finite here); off, a plain copy.
    if (!(s_.jump_time_constant_s > 0) || !is_success(jumps_.step(now_s, reference_, reference))) reference = reference_;
    state_.mode = mode_;
    state_.task = task_;
    state_.duration_s = double(posterior_.duration());
    state_.duration_log_sigma = double(log_sigma_);
    state_.onset_s = double(onset_.onset_time_s());
    state_.divergence = double(monitor_.divergence());
    state_.blend = double(blender_.weights().mean());
    state_.soft = soft_on_;
    if (state_.unknown_task) return Status::unknown_task;
    return (mode_ == PredictorMode::blending_in || mode_ == PredictorMode::predicting || soft_on_) ? Status::ok
                                                                                                     : Status::fallback;
  }

  [[nodiscard]] const PredictorState& state() const noexcept { return state_; }
  [[nodiscard]] const PacketReceiver<Scalar>& receiver() const noexcept { return receiver_; }
  /// The backward-delay estimator: τ̂_b is its estimate at the last tick (PredictorState).
  [[nodiscard]] const typename Parts::BackwardDelay& backward_delay() const noexcept { return backward_; }
  /// The recognizer. Once the prediction of a decided task has blended in, it is not fed until
  /// the decision fails (PredictorSettings::recognition_catch_up): its scores then stop there.
  [[nodiscard]] const typename Parts::Recognizer& recognizer() const noexcept { return recognizer_; }
  /// The time modulation (fed from the decision on; before it, it holds its last motion's).
  [[nodiscard]] const typename Parts::Timing& timing() const noexcept { return timing_; }
  [[nodiscard]] const typename Parts::Blender& blender() const noexcept { return blender_; }
  [[nodiscard]] const PredictorSettings& settings() const noexcept { return s_; }
  /// The continuation of the demonstrations (nullptr with continuation_weight 0); it follows the
  /// decided task.
  [[nodiscard]] const DemonstrationContinuation<Scalar, Bases>* continuation() const noexcept {
    return continuation_ ? &*continuation_ : nullptr;
  }
  /// Velocity matching's gap between the observed velocity and the prediction's, per signal, at
  /// the last prediction (zero when off or without an earlier sample, state().velocity_partner_s < 0).
  [[nodiscard]] const Vector& velocity_gap() const noexcept { return composer_.velocity_gap(); }
  /// Jump absorption's speed limit v_n per signal (PredictorSettings::jump_time_constant_s), in
  /// the signals' units per second.
  [[nodiscard]] const Vector& jump_speed_limits() const noexcept { return jumps_.limits(); }
  /// Jump absorption's offset, the output's departure from the reference (zero when off).
  [[nodiscard]] const Vector& jump_offset() const noexcept { return jumps_.offset(); }
  /// The posterior of the recognised task (valid when state().task >= 0).
  [[nodiscard]] const ProMPConditioner<Scalar, Bases>& posterior() const noexcept { return posterior_.posterior(); }

 private:
  /// The longest mean duration T̄ among the tasks (s).
  static double longest_duration_s(const Tasks& tasks) noexcept {
    double longest = 0;
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) longest = std::max(longest, double(tasks.model(k).mean_duration_s()));
    return longest;
  }

  /// The settings checked (Error for any out of range, before anything is allocated), with the
  /// default history filled in.
  static PredictorSettings with_history(const Tasks& tasks, PredictorSettings s) {
    s.check();
    if (s.history == 0) s.history = history_for(tasks, s);  // at most 2²⁰ <= max_history
    return s;
  }

  /// Starts a new motion: everything but the receiver and the fallback count.
  void new_motion() noexcept {
    onset_.reset();
    recognizer_.reset();
    timing_.reset();
    blender_.reset();
    buffer_.invalidate();
    history_.clear();
    task_ = -1;
    posterior_.clear();
    marginal_fed_ = continuation_fed_ = recognized_ = timing_fed_ = 0;
    timing_ready_ = false;
    excluding_ = -1;
    retry_ = false;
    monitor_.reset();
    reordered_ = decided_once_ = false;
    state_.unknown_task = false;
    mode_ = receiver_.has_sample() ? PredictorMode::delayed : PredictorMode::waiting;
    // The newest sample starts the next motion's history (the operator may already be moving).
    if (receiver_.has_sample()) {
      store(receiver_.newest_send_time_s(), receiver_.newest());
      static_cast<void>(onset_.observe(receiver_.newest_send_time_s(), receiver_.newest()));
    }
  }

  /// Back to delayed teleoperation of the same motion, the failed task excluded.
  void reopen() noexcept {
    excluding_ = task_;  // ruled out once the recognizer has caught up (catch_up())
    task_ = -1;
    static_cast<void>(catch_up());
    posterior_.clear();
    monitor_.clear_divergence();
    retry_ = false;
    blender_.reset();
    buffer_.invalidate();
    mode_ = PredictorMode::delayed;
  }

  /// Re-dates the onset: runs a fresh onset detector over the stored samples in send order
  /// (late ones included) and, if its onset differs by more than a tenth of a control period,
  /// moves the onset there and rescores every stored sample from it. Only before the first
  /// decision of the motion, so no posterior or excluded task depends on the old onset.
  void redate(Scalar now_s) noexcept {
    last_redate_ = now_s;
    reordered_ = false;
    const Eigen::Index n = history_.size();
    history_.sort_by_time();
    redater_.reset();  // (it ignores a repeated stamp: time must increase)
    for (Eigen::Index i = 0; i < n && !redater_.started(); ++i) {
      const Eigen::Index k = history_.by_time(i);
      static_cast<void>(redater_.observe(history_.time(k), history_.values(k)));
    }
    if (!redater_.started()) return;
    const Scalar t0 = redater_.onset_time_s();
    if (std::abs(t0 - onset_.onset_time_s()) <= Scalar(0.1 * s_.period_s)) return;
    if constexpr (RedatableOnsetDetector<typename Parts::Onset>) {
      static_cast<void>(onset_.redate(t0));
    } else {
      return;
    }
    recognizer_.reset();
    recognized_ = 0;  // catch_up() rescores the stored samples from the new onset
  }

  /// Whether the recognizer's scores are needed: before the decision, and after it while the soft
  /// anticipation, which reads them, may still be in the reference (until the prediction has
  /// blended in).
  [[nodiscard]] bool scoring() const noexcept {
    return task_ < 0 ||
           (s_.soft_anticipation && (mode_ == PredictorMode::preparing || mode_ == PredictorMode::blending_in));
  }

  /// Before a decision: lets the recognizer score the stored samples it has not seen (those that
  /// arrived while a decided task was predicted), at most PredictorSettings::recognition_catch_up
  /// per tick, then rules out the task that failed (reopen()). True once it has caught up.
  bool catch_up() noexcept {
    feed_stored(recognizer_, recognized_, s_.recognition_catch_up, [] { return true; });
    if (recognized_ < history_.size()) return false;
    if constexpr (ExcludingClassifier<typename Parts::Recognizer>)
      if (excluding_ >= 0) static_cast<void>(recognizer_.exclude(excluding_));
    excluding_ = -1;
    return true;
  }

  /// Stores a sample of the motion; false when the history is full (a later sample is then
  /// still scored by a caught-up recognizer, but not folded into the posterior or the fit).
  /// Before the onset a full history drops what was sent pre_onset_keep_s before `t`.
  bool store(Scalar t, const Eigen::Ref<const Vector>& y) noexcept {
    if (history_.full() && !onset_.started()) history_.forget_before(t - Scalar(s_.pre_onset_keep_s));
    if (history_.store(t, y)) return true;
    ++state_.unstored;
    return false;
  }

  void try_lock(Scalar now_s) noexcept {
    const Recognition& r = recognizer_.result();
    if (r.status == Status::unknown_task) {
      state_.unknown_task = true;
      return;
    }
    if (r.status != Status::ok) return;
    decided_once_ = true;
    task_ = r.task;
    posterior_.select(task_);
    static_cast<void>(timing_.set_task(task_));
    timing_fed_ = 0;
    timing_ready_ = false;
    if (marginal_) static_cast<void>(marginal_->set_task(task_));
    marginal_fed_ = 0;
    if (continuation_) static_cast<void>(continuation_->set_task(task_));
    continuation_fed_ = 0;
    mode_ = PredictorMode::preparing;
    start_posterior(now_s);
  }

  /// After the decision: feeds the duration fit the stored samples (at most timing_catch_up per
  /// tick); once it has caught up, the posterior starts at the fit's T̂.
  void start_posterior(Scalar now_s) noexcept {
    feed_stored(timing_, timing_fed_, s_.timing_catch_up, [] { return true; });
    if (timing_fed_ < history_.size()) return;
    const DurationEstimate<Scalar> e = timing_estimate();
    log_sigma_ = e.log_sigma;
    posterior_.start(e.duration_s, history_, now_s);
    timing_ready_ = true;
  }

  /// The soft anticipation (PredictorSettings::soft_anticipation) into soft_ref_. It runs from
  /// the onset while no posterior has taken over; when recognition cannot score (unknown task,
  /// a new motion) it ramps back to the delayed command with its last displacement.
  void update_soft(Scalar now_s) noexcept {
    const bool wanted = s_.soft_anticipation && onset_.started() && !state_.unknown_task &&
                        (mode_ == PredictorMode::delayed || mode_ == PredictorMode::preparing ||
                         mode_ == PredictorMode::blending_in);
    const bool fresh = wanted && soft_mixture(now_s);  // else: the last displacement, faded out
    if (!fresh && !soft_on_) return;
    soft_ = delayed_ + soft_disp_;
    const Scalar target = fresh ? Scalar(1) : Scalar(0);
    if ((!soft_on_ || soft_target_ != target) && is_success(soft_blender_.start(target, delayed_, soft_))) soft_target_ = target;
    soft_on_ = true;
    static_cast<void>(soft_blender_.step(delayed_, soft_, soft_ref_));
    if (soft_target_ == Scalar(0) && soft_blender_.settled()) {
      soft_on_ = false;
      soft_blender_.reset();
    }
  }

  /// soft_disp_ = Σ_k p_k (μ_k(z_ref) − μ_k(z_newest)) from the recognizer's scores
  /// (SoftAnticipation); false when there is nothing to score yet.
  bool soft_mixture(Scalar now_s) noexcept {
    if constexpr (!ScoredClassifier<typename Parts::Recognizer>) {
      static_cast<void>(now_s);
      return false;
    } else {
      if (!soft_mix_) return false;
      const auto times = anticipation_times(double(now_s), double(receiver_.newest_send_time_s()),
                                            double(onset_.onset_time_s()), state_.backward_delay_s, s_.compensation);
      // The task that failed is out as soon as it failed, though the recognizer rules it out only
      // once it has caught up (catch_up()).
      const auto out = [&](Eigen::Index k) { return excluded(k) || k == excluding_; };
      return soft_mix_->displacement(recognizer_.scores(), out, Scalar(times.reference_s),
                                 receiver_.newest_send_time_s() - onset_.onset_time_s(), soft_disp_);
    }
  }

  /// The time modulation's T̂ and σ of log T (σ 0, no duration averaging, for an estimator that
  /// gives only duration_s()).
  [[nodiscard]] DurationEstimate<Scalar> timing_estimate() const noexcept {
    if constexpr (UncertainPhaseEstimator<typename Parts::Timing>) {
      const auto e = timing_.estimate();
      return {Scalar(e.duration_s), Scalar(e.log_sigma)};
    } else {
      return {Scalar(timing_.duration_s()), Scalar(0)};
    }
  }

  /// Whether the recognizer has ruled task k out (never, for one that cannot).
  [[nodiscard]] bool excluded(Eigen::Index k) const noexcept {
    if constexpr (ExcludingClassifier<typename Parts::Recognizer>) {
      return recognizer_.excluded(k);
    } else {
      static_cast<void>(k);
      return false;
    }
  }

  /// Feeds `o` the stored samples from index `fed` on, at their time since the onset, until it
  /// has caught up: at most `budget` samples per tick, fewer once `more()` is false.
  template <typename Observer, typename More>
  void feed_stored(Observer& o, Eigen::Index& fed, int budget, More&& more) noexcept {
    const auto observe = [&](Scalar t, const auto& y) { static_cast<void>(o.observe(t, y)); };
    history_.feed(observe, fed, budget, onset_.onset_time_s(), more);
  }

  /// The grid time modulation (MarginalAlphaEstimator): also at most one accepted sample (grid
  /// conditioner updates) per tick.
  void feed_marginal() noexcept {
    if (!marginal_) return;
    const long before = marginal_->accepted();
    feed_stored(*marginal_, marginal_fed_, s_.refold_per_tick, [&] { return marginal_->accepted() == before; });
  }

  /// The continuation; samples older than its newest aligned one are skipped.
  void feed_continuation() noexcept {
    if (continuation_) feed_stored(*continuation_, continuation_fed_, s_.timing_catch_up, [] { return true; });
  }

  /// The posterior rebuilt when the duration estimate moves (RetimedPosterior): the grid's T̂
  /// once it has caught up and is informed, else the fit's; σ of log T always the fit's.
  void retime(Scalar now_s) noexcept {
    static_cast<void>(posterior_.retime(now_s, history_, onset_.onset_time_s(), [&] {
      const bool grid = marginal_ && marginal_fed_ == history_.size() && marginal_->informed();
      DurationEstimate<Scalar> e = timing_estimate();
      if (grid) e.duration_s = marginal_->duration_s();  // (PredictorSettings::grid_timing)
      log_sigma_ = e.log_sigma;
      return e.duration_s;
    }));
  }

  void check_fallback() noexcept {
    const Scalar newest_t = receiver_.newest_send_time_s();
    const Scalar t = newest_t - onset_.onset_time_s();
    const bool diverged = monitor_.diverged(), stopped = monitor_.stopped(newest_t);
    if (diverged || stopped || t > Scalar(2) * posterior_.duration()) {
      static_cast<void>(blender_.start(Scalar(0), delayed_, predicted_));
      mode_ = PredictorMode::falling_back;
      ++state_.fallbacks;
      // A divergence while the operator keeps moving means the decision was wrong (or the
      // operator switched): rule the task out and re-decide from the same onset.
      retry_ = ExcludingClassifier<typename Parts::Recognizer> && diverged && !stopped && t <= posterior_.duration();
    }
  }

  /// The anticipated prediction for this tick into predicted_ (from the posterior, or from the
  /// buffer of following samples if the posterior cannot be queried).
  void predict(Scalar now_s) noexcept {
    const auto times = anticipation_times(double(now_s), double(receiver_.newest_send_time_s()),
                                          double(onset_.onset_time_s()), state_.backward_delay_s, s_.compensation);
    state_.reference_time_s = times.reference_s;
    const Scalar t_ref = Scalar(times.reference_s);
    const Scalar t_newest = receiver_.newest_send_time_s() - onset_.onset_time_s();
    const auto averaged = [&](Scalar t, Vector& out) { return averaged_mean(t, out); };
    const auto displacement = [&](Scalar t, Vector& out) { static_cast<void>(continuation_->displacement_at(t, out)); };
    const auto variance = [&](Scalar t, Vector& out) {
      tasks_->prior_at(task_, ProMP<Scalar, Bases>::phase(t, posterior_.duration()), mean_, out);
    };
    composer_.begin(t_newest, delayed_, continued(), averaged, displacement, variance);
    // Velocity matching from an earlier received sample.
    state_.velocity_partner_s = -1;
    if (s_.velocity_horizon_s > 0) {
      const Eigen::Index o = velocity_partner([&](Eigen::Index i) { return history_.time(i); },
                                              std::max<Eigen::Index>(0, history_.size() - 256), history_.size() - 1,
                                              double(receiver_.newest_send_time_s()), s_.velocity_window_s);
      if (o >= 0 && composer_.match_velocity(history_.time(o) - onset_.onset_time_s(),
                                             receiver_.newest_send_time_s() - history_.time(o), history_.values(o),
                                             averaged, displacement))
        state_.velocity_partner_s = double(history_.time(o));
    }
    if (composer_.at(t_ref, averaged, displacement, variance, predicted_)) {
      // Refresh the following samples every half horizon: buffer time 0 is this tick. They are
      // composed around the posterior mean at T̂ (no duration averaging).
      if (!buffer_.valid() || now_s - buffer_filled_at_ >= Scalar(s_.period_s) * Scalar(buffer_.horizon() / 2)) {
        buffer_filled_at_ = now_s;
        const auto& c = posterior_.posterior();
        const Scalar dur = posterior_.duration(), shrinkage = Scalar(s_.prediction_shrinkage);
        const auto at_T = [&](Scalar t, Vector& out) {
          static_cast<void>(c.mean_at(ProMP<Scalar, Bases>::phase(t, dur), shrinkage, out));
          return true;
        };
        buffer_.fill(Scalar(0), [&](Scalar dt, auto&& col) {
          static_cast<void>(composer_.at(t_ref + dt, at_T, displacement, variance, col));
        });
      }
    } else if (is_success(buffer_.at(now_s - buffer_filled_at_, predicted_))) {
      state_.used_buffer = true;
    } else {
      predicted_ = delayed_;
    }
  }

  /// True when the continuation is on, has caught up with the stored samples and has aligned one.
  [[nodiscard]] bool continued() const noexcept {
    return continuation_ && continuation_fed_ == history_.size() && continuation_->aligned() > 0;
  }

  /// The posterior mean, shrunk by PredictorSettings::prediction_shrinkage, at time t since the
  /// onset into `out`: at T̂, or averaged over the duration posterior
  /// (PredictorSettings::duration_averaging). False if the posterior cannot be queried.
  bool averaged_mean(Scalar t, Vector& out) noexcept {
    const auto at = [&](Scalar duration, Vector& v) {
      return posterior_.posterior().mean_at(ProMP<Scalar, Bases>::phase(t, duration), Scalar(s_.prediction_shrinkage), v);
    };
    return duration_averaged(at, posterior_.duration(), s_.duration_averaging ? log_sigma_ : Scalar(0), out, mean_);
  }

  const Tasks* tasks_;
  PredictorSettings s_;
  Eigen::Index n_;
  PacketReceiver<Scalar> receiver_;
  typename Parts::BackwardDelay backward_;
  typename Parts::Onset onset_, redater_;  // redater_: onset re-dating over the sorted history
  typename Parts::Recognizer recognizer_;
  typename Parts::Timing timing_;
  std::optional<MarginalAlphaEstimator<Scalar, Bases>> marginal_;  // only with grid_timing
  std::optional<DemonstrationContinuation<Scalar, Bases>> continuation_;  // only with continuation_weight > 0
  typename Parts::Blender blender_, soft_blender_;
  ReferenceBuffer<Scalar> buffer_;
  SampleHistory<Scalar> history_;  // the motion's samples in store (arrival) order
  RetimedPosterior<Scalar, Bases> posterior_;  // the decided task's, at T̂
  MotionMonitor<Scalar, Bases> monitor_;  // stopped, diverged
  Vector delayed_, predicted_, reference_, mean_, var_, soft_, soft_ref_, soft_disp_;
  PredictionComposer<Scalar> composer_;  // anchoring, the continuation, velocity matching, the offset fade
  JumpAbsorber<Scalar> jumps_;  // PredictorSettings::jump_time_constant_s (0: passes the reference)
  std::optional<SoftAnticipation<Scalar, Bases>> soft_mix_;  // with soft_anticipation and a scoring recognizer
  bool reordered_ = false, decided_once_ = false;    // late packets since the last redate(); a decision was made
  bool soft_on_ = false;
  Scalar soft_target_ = 0;  // the target of the soft anticipation's last ramp
  Eigen::Index task_ = -1, marginal_fed_ = 0, continuation_fed_ = 0;
  Eigen::Index recognized_ = 0;   // stored samples the recognizer has seen (in store order)
  Eigen::Index timing_fed_ = 0;   // stored samples the duration fit has seen since the decision
  bool timing_ready_ = false;     // the fit has caught up after the decision: the posterior is built
  int received_since_tick_ = 0;   // packets receive() has taken since the last tick
  Eigen::Index excluding_ = -1;   // the failed task to rule out once the recognizer has caught up
  Scalar log_sigma_ = 0;  // uncertainty of log T̂ (time modulation), refreshed with T̂
  Scalar last_redate_ = 0;
  Scalar buffer_filled_at_ = 0;
  bool retry_ = false;
  PredictorMode mode_ = PredictorMode::waiting;
  PredictorState state_;
};

}  // namespace prescient
