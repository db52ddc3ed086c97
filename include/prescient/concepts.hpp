// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The C++20 concepts the pipeline's components model.
///
/// Each concept states its semantic requirements in its doc block; the syntactic part is checked
/// by the compiler. Hot-path operations are required `noexcept`, so a model cannot silently
/// break the real-time contract. Every model header ends with a static_assert of its concept.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <concepts>
#include <cstddef>

namespace prescient {

namespace detail {
/// A prvalue of type T for unevaluated noexcept checks (like std::declval, but a prvalue, so it
/// initialises a by-value parameter by guaranteed elision: only the callee's own exception
/// specification is tested, not the non-noexcept copy constructor of Eigen::Ref).
template <typename T>
T prvalue() noexcept;
}  // namespace detail

/// The first stage: the operator's motion mapped to the robot's references, relative to the
/// initial postures of both (Eq. (2) and the paper's Cartesian and CoM retargeting).
///
/// Semantics: `start(robot0, operator0)` records the initial postures (operator_size() and
/// robot_size()-long vectors as each model documents; bad sizes or non-finite values:
/// invalid_input, state unchanged); `map(operator, robot)` writes the robot's references for one
/// operator sample: not_initialised before a successful start(), invalid_input for bad sizes,
/// non-finite values or a non-finite result, in all three cases leaving `robot` unchanged;
/// saturated when a reference was clamped to the robot's range, ok otherwise. What map() writes
/// is always finite. Nothing allocates.
template <typename R>
concept Retargeter = requires(R& r, const R& cr, const Eigen::Ref<const typename R::Vector>& in) {
  typename R::Scalar;
  typename R::Vector;
  { cr.operator_size() } noexcept -> std::convertible_to<Eigen::Index>;
  { cr.robot_size() } noexcept -> std::convertible_to<Eigen::Index>;
  { cr.started() } noexcept -> std::same_as<bool>;
  { r.start(in, in) } noexcept -> std::same_as<Status>;
  { r.map(in, detail::prvalue<Eigen::Ref<typename R::Vector>>()) } noexcept -> std::same_as<Status>;
};

/// A set of m basis functions on the phase z ∈ [0, 1].
///
/// Semantics: `evaluate(z, out)` writes the m values φ(z) into `out` without allocating; phases
/// outside [0, 1] are clamped; the values are finite for any input, including NaN.
template <typename B>
concept PhaseBasis = requires(const B& b, typename B::Scalar z) {
  typename B::Scalar;
  typename B::Vector;
  { b.size() } noexcept -> std::convertible_to<Eigen::Index>;
  { b.evaluate(z, detail::prvalue<Eigen::Ref<typename B::Vector>>()) } noexcept;
};

/// A distribution over trajectories of N signals that is conditioned on streamed observations
/// and queried at phases: the real-time face of a ProMP.
///
/// Semantics: `reset()` returns to the prior; `observe(z, y)` folds in a sample of all N signals
/// at phase z and returns invalid_input, leaving the state unchanged, on bad sizes or non-finite
/// values; `mean_at` / `variance_at` write the posterior mean / variance of the N signals at a
/// phase. None of them allocates; observing then predicting is order-independent in the sense
/// that folding the same samples in any order gives the same posterior.
template <typename P>
concept TrajectoryPredictor = requires(P& p, const P& cp, typename P::Scalar z,
                                       const Eigen::Ref<const typename P::Vector>& y) {
  typename P::Scalar;
  typename P::Vector;
  { cp.signals() } noexcept -> std::convertible_to<Eigen::Index>;
  { p.reset() } noexcept;
  { p.observe(z, y) } noexcept -> std::same_as<Status>;
  { cp.mean_at(z, detail::prvalue<Eigen::Ref<typename P::Vector>>()) } noexcept -> std::same_as<Status>;
  { cp.variance_at(z, detail::prvalue<Eigen::Ref<typename P::Vector>>()) } noexcept -> std::same_as<Status>;
};

/// A consumer of the samples of a motion, timed in seconds: the common part of the stages that
/// observe it (OnsetDetector, TaskClassifier, TaskStream).
///
/// Semantics: `reset()` restarts; `observe(t, y)` takes one sample and returns invalid_input,
/// leaving the state unchanged, for a bad size or non-finite values. Nothing allocates.
template <typename S>
concept SampleStream = requires(S& s, typename S::Vector::Scalar t, const Eigen::Ref<const typename S::Vector>& y) {
  typename S::Vector;
  { s.reset() } noexcept;
  { s.observe(t, y) } noexcept -> std::same_as<Status>;
};

/// Detects the start of a motion in a stream of samples (the trigger of Eq. (9)), a
/// SampleStream.
///
/// Semantics: `reset()` waits for the next motion; `observe(t, y)` takes samples in increasing
/// time and returns ok once the onset is confirmed (from then on `started()` is true), warming_up
/// before, and invalid_input, leaving the state unchanged, also for a time that does not
/// increase; `onset_time_s()` is the motion start t₀ once started, no later than the sample that
/// confirmed it. Nothing allocates.
template <typename O>
concept OnsetDetector = SampleStream<O> && requires(const O& co) {
  { co.started() } noexcept -> std::same_as<bool>;
  { co.onset_time_s() } noexcept -> std::convertible_to<typename O::Vector::Scalar>;
};

/// Recognises which of K learned tasks a motion performs (Eq. (9)), from samples timed since the
/// motion onset: a SampleStream.
///
/// Semantics: `reset()` forgets the motion; `observe(t, y)` scores one sample and returns
/// warming_up while undecided, ok once decided, unknown_task when the motion is none of the
/// tasks, or an error status for a bad sample (state unchanged); `decide_now()` forces the
/// decision on what has been seen; `result()` gives the outcome: its `status` as above and its
/// `task`, the best task so far (fixed once decided, until reset()). Nothing allocates.
template <typename C>
concept TaskClassifier = SampleStream<C> && requires(C& c, const C& cc) {
  { c.decide_now() } noexcept;
  { cc.result() } noexcept;
  { cc.result().status } -> std::convertible_to<Status>;
  { cc.result().task } -> std::convertible_to<Eigen::Index>;
};

/// A per-task SampleStream of the samples of a motion, timed since its onset: the common part of
/// PhaseEstimator and Continuation.
///
/// Semantics: `set_task(k)` selects task k and restarts (invalid_input for a bad index, state
/// unchanged); `reset()` restarts for the same task. Nothing allocates.
template <typename S>
concept TaskStream = SampleStream<S> && requires(S& s, Eigen::Index k) {
  { s.set_task(k) } noexcept -> std::same_as<Status>;
};

/// Estimates the duration T̂ of the motion being performed (time modulation, Eq. (10)), a
/// TaskStream.
///
/// Semantics: `duration_s()` is T̂ > 0 in seconds (the task's mean duration T̄ before any
/// sample) and `alpha()` = T̄ / T̂; `task()` is the selected task. Nothing allocates.
template <typename E>
concept PhaseEstimator = TaskStream<E> && requires(const E& ce) {
  { ce.duration_s() } noexcept -> std::convertible_to<typename E::Vector::Scalar>;
  { ce.alpha() } noexcept -> std::convertible_to<typename E::Vector::Scalar>;
  { ce.task() } noexcept -> std::convertible_to<Eigen::Index>;
};

/// An onset detector whose confirmed onset can be moved: `redate(t)` moves it to t, returning
/// invalid_input, unchanged, before the onset or for a non-finite t. With it, PrescientPredictor
/// re-dates the onset from packets that arrived late (PredictorSettings::redate_interval_s).
template <typename O>
concept RedatableOnsetDetector = OnsetDetector<O> && requires(O& o, typename O::Vector::Scalar t) {
  { o.redate(t) } noexcept -> std::same_as<Status>;
};

/// A task classifier that can rule a task out for the current motion: `exclude(k)` does and
/// reopens the decision among the others with every observation so far (invalid_input for a bad
/// index), `excluded(k)` says whether task k is. With it, PrescientPredictor re-decides after a
/// decision that failed while the operator kept moving; without, it waits for the next motion.
template <typename C>
concept ExcludingClassifier = TaskClassifier<C> && requires(C& c, const C& cc, Eigen::Index k) {
  { c.exclude(k) } noexcept -> std::same_as<Status>;
  { cc.excluded(k) } noexcept -> std::same_as<bool>;
};

/// A task classifier whose running scores the soft anticipation reads: `scores()` has `size()`
/// (task, duration) hypotheses, each with its `task(h)`, `duration_s(h)` and `loglik(h)` (a
/// log-likelihood, tempered by RecognitionSettings::temperature into the mixture of the tasks),
/// after `observations()` samples. With it and PredictorSettings::soft_anticipation,
/// PrescientPredictor anticipates before the decision; without, it keeps the delayed command
/// until the decision.
template <typename C>
concept ScoredClassifier = TaskClassifier<C> && requires(const C& cc, std::size_t h) {
  { cc.scores().observations() } noexcept -> std::convertible_to<long>;
  { cc.scores().size() } noexcept -> std::convertible_to<std::size_t>;
  { cc.scores().task(h) } noexcept -> std::convertible_to<Eigen::Index>;
  { cc.scores().duration_s(h) } noexcept -> std::convertible_to<typename C::Vector::Scalar>;
  { cc.scores().loglik(h) } noexcept -> std::convertible_to<typename C::Vector::Scalar>;
};

/// A phase estimator that also gives the uncertainty of its duration: `estimate()` has
/// `duration_s` (T̂, as duration_s()) and `log_sigma` (≥ 0, σ of log T; 0 for none). With it,
/// PrescientPredictor averages the prediction over that uncertainty
/// (PredictorSettings::duration_averaging); without, it predicts at T̂ alone.
template <typename E>
concept UncertainPhaseEstimator = PhaseEstimator<E> && requires(const E& ce) {
  { ce.estimate() } noexcept;
  { ce.estimate().duration_s } -> std::convertible_to<typename E::Vector::Scalar>;
  { ce.estimate().log_sigma } -> std::convertible_to<typename E::Vector::Scalar>;
};

/// A network that carries time-stamped samples with a forward delay: packets may be delayed,
/// reordered, lost or duplicated.
///
/// Semantics: `send(t, y)` stamps a sample with its send time t (invalid_input for a bad size or
/// time, capacity_exceeded when full); `receive(now, on_packet)` calls `on_packet(const
/// PacketType&)` for every packet that has arrived by `now`, in arrival order, each once per
/// copy, and forgets it; `in_flight()` counts the packets still on the way. Nothing allocates.
template <typename C>
concept DelayChannel = requires(C& c, const C& cc, typename C::Vector::Scalar t,
                                const Eigen::Ref<const typename C::Vector>& y) {
  typename C::Vector;
  typename C::PacketType;
  { c.send(t, y) } noexcept -> std::same_as<Status>;
  { c.receive(t, detail::prvalue<void (*)(const typename C::PacketType&)>()) } noexcept;
  { cc.in_flight() } noexcept -> std::convertible_to<std::size_t>;
};

/// The robot's end of a DelayChannel: keeps the newest sample by send order and measures the
/// forward delay τ_f of the packets (Eq. (15)).
///
/// Semantics: `receive(p, now)` takes one arrived packet; a packet older than the newest (late,
/// reordered), a duplicate or a bad one (non-finite, wrong size, arriving before it was sent, or
/// later than the receiver's limit) does not replace the newest; `has_sample()` is false until
/// the first good packet, `newest()` is that sample (zeros before) and `newest_send_time_s()`
/// its send time. `reset()` forgets everything. Nothing allocates. Estimating τ̂_b from the
/// measured τ_f is a DelayEstimator's job, not the receiver's.
template <typename R>
concept SampleReceiver = requires(R& r, const R& cr, const typename R::PacketType& p, typename R::Vector::Scalar now) {
  typename R::Vector;
  typename R::PacketType;
  { r.reset() } noexcept;
  { r.receive(p, now) } noexcept;
  { cr.has_sample() } noexcept -> std::same_as<bool>;
  { cr.newest() } noexcept -> std::convertible_to<const typename R::Vector&>;
  { cr.newest_send_time_s() } noexcept -> std::convertible_to<typename R::Vector::Scalar>;
};

/// An estimate of a delay from its measurements, in seconds (e.g. τ̂_b from the measured τ_f).
///
/// Semantics: `add(d)` takes one measured delay; `estimate_s()` is the estimate (0 before any
/// measurement); `reset()` forgets every measurement. Nothing allocates.
template <typename D>
concept DelayEstimator = requires(D& d, const D& cd, double s) {
  { d.reset() } noexcept;
  { d.add(s) } noexcept;
  { cd.estimate_s() } noexcept -> std::convertible_to<double>;
};

/// Policy blending, Eq. (19)–(20): per signal, the command (1 − β) y_delayed + β y_predicted
/// with β ramped between 0 and 1.
///
/// Semantics: `reset()` is fully delayed (β = 0) with no ramp; `start(target, delayed,
/// predicted)` starts every signal's ramp from its current β towards target 0 or 1 (any other
/// target, bad sizes or non-finite values: invalid_input, state unchanged); `step(delayed,
/// predicted, out)` advances every ramp by one tick and writes Eq. (19) into `out`; each β stays
/// in [0, 1] and moves monotonically towards the target; `weights()` are the β after the last
/// step and `settled()` is true once every ramp has reached its target. Nothing allocates.
template <typename B>
concept Blender = requires(B& b, const B& cb, typename B::Vector::Scalar target,
                           const Eigen::Ref<const typename B::Vector>& delayed,
                           const Eigen::Ref<const typename B::Vector>& predicted) {
  typename B::Vector;
  { cb.signals() } noexcept -> std::convertible_to<Eigen::Index>;
  { b.reset() } noexcept;
  { b.start(target, delayed, predicted) } noexcept -> std::same_as<Status>;
  { b.step(delayed, predicted, detail::prvalue<Eigen::Ref<typename B::Vector>>()) } noexcept -> std::same_as<Status>;
  { cb.weights() } noexcept -> std::convertible_to<const typename B::Vector&>;
  { cb.settled() } noexcept -> std::same_as<bool>;
};

/// A prediction of the rest of a motion as a displacement from where it has got to, a
/// TaskStream whose samples come in increasing time.
///
/// Semantics: `displacement_at(t, out)` writes the predicted displacement d(t) − d(t_newest)
/// from the newest sample's time to t, zero at t_newest (warming_up before any sample). Nothing
/// allocates.
template <typename C>
concept Continuation = TaskStream<C> && requires(const C& cc, typename C::Vector::Scalar t) {
  { cc.displacement_at(t, detail::prvalue<Eigen::Ref<typename C::Vector>>()) } noexcept -> std::same_as<Status>;
};

/// The following samples of an anticipated reference, kept for the ticks when packets are late
/// or lost (the anticipation's buffer, Eq. (16)–(18)).
///
/// Semantics: `fill(t0, predict)` stores `predict(t0 + i · period, out)` for its horizon of
/// samples and makes the buffer valid; `invalidate()` makes it invalid; `at(t, out)` writes the
/// buffered reference at time t (linear interpolation, held at the ends), ok inside the
/// horizon, saturated past it and not_initialised while invalid. Nothing allocates.
template <typename S>
concept SampleBuffer = requires(S& s, const S& cs, typename S::Vector::Scalar t) {
  typename S::Vector;
  { s.fill(t, detail::prvalue<void (*)(typename S::Vector::Scalar, Eigen::Ref<typename S::Vector>)>()) } noexcept;
  { s.invalidate() } noexcept;
  { cs.valid() } noexcept -> std::same_as<bool>;
  { cs.at(t, detail::prvalue<Eigen::Ref<typename S::Vector>>()) } noexcept -> std::same_as<Status>;
};

}  // namespace prescient
