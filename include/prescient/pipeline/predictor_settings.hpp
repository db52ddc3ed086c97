// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The prescient predictor's settings, its modes and the diagnostics of its last tick.
#pragma once

#include <prescient/anticipation/anticipation.hpp>
#include <prescient/anticipation/continuation.hpp>
#include <prescient/recognition/recognizer.hpp>
#include <prescient/timing/time_modulation.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

namespace prescient {

/// Settings of PrescientPredictor. The defaults are used unchanged for every dataset.
struct PredictorSettings {
  RecognitionSettings recognition;
  TimeModulationSettings timing;
  /// After the decision, re-estimate the duration T̂ by MarginalAlphaEstimator with
  /// marginal_timing: by default its predictive score (which candidate duration would have
  /// anticipated the motion 0.1 T̄ ahead best), or the ProMP's marginal likelihood with
  /// MarginalTimingSettings{} (the iCub demo's choice). Until it has caught up with the stored
  /// samples (at most refold_per_tick samples and one accepted sample per tick), and at the
  /// decision, T̂ is the fit to the prior mean (ContinuousAlphaEstimator with timing). The
  /// uncertainty σ of log T that the prediction is averaged over is always the fit's: the
  /// scores of the grid are tempered, so their curvature is not a posterior width, and with the
  /// fit's σ the leave-one-out figures were better for both scores (docs/evaluation.md).
  /// false: the fit throughout, the library's default before the predictive score.
  bool grid_timing = true;
  MarginalTimingSettings marginal_timing = MarginalTimingSettings::predictive();
  Compensation compensation = Compensation::round_trip;
  /// τ̂_b = mean measured τ_f (paper); false: EWMA estimate (PredictorParts::make_backward_delay).
  bool paper_backward_delay = true;
  double period_s = 0.01;            ///< Control period (100 Hz).
  double onset_fraction = 0.05;      ///< Onset: speed above this fraction of the typical peak speed.
  double stop_fraction = 0.02;       ///< Stopped: speed below this fraction of the peak speed (0: never) …
  double stop_time_s = 0.4;          ///< … for this long (> 0; infinity: never).
  /// Fall back when the exponentially weighted mean (time constant divergence_time_s) of the
  /// squared residual of the received samples, normalised by the demonstrated variance of the
  /// recognised task, exceeds this: the operator left what was demonstrated. Both > 0; an
  /// infinite threshold never falls back on divergence.
  double divergence_threshold = 9.0;
  double divergence_time_s = 0.3;
  /// Until the task is decided, re-date the onset this often from every stored sample in send
  /// order, late ones included, when packets arrived out of order since the last time; 0 never.
  /// Behind a jittery channel the first samples of a motion often arrive after later ones, so
  /// the onset detector, which follows the newest sample, sees the motion start late.
  double redate_interval_s = 0.05;
  double retime_interval_s = 0.1;   ///< Re-estimate the duration this often (infinity: never) …
  double retime_tolerance = 0.02;   ///< … and rebuild the posterior if it moved by more than 2 %.
  int refold_per_tick = 6;          ///< Stored samples folded per tick while a posterior is built.
  /// Recognition scores every hypothesis (tasks × durations) per sample, the costliest step of a
  /// tick, and is only needed until the decision: while a decided task is predicted, the
  /// recognizer is not fed (the divergence check follows the decided task). When the decision
  /// fails (PredictorSettings::divergence_threshold), the recognizer first scores the samples it
  /// missed, this many per tick (more than the packets received per tick, which it must gain
  /// on; at least 2), then rules the failed task out and decides again. Samples that arrived
  /// meanwhile past a full history (PredictorSettings::history) are not scored.
  /// The same budget bounds the recognizer's scoring of the stored samples when the onset is
  /// confirmed or re-dated.
  int recognition_catch_up = 64;
  /// At the decision, the duration fit (ContinuousAlphaEstimator, 41 durations of one task)
  /// scores the stored samples of the motion, at most this many per tick (at least 2); the
  /// posterior is built once it has caught up, at its T̂. 128 samples are 1.28 s of motion at
  /// 100 Hz, so a decision in the first second of a motion takes one tick, as before the budget.
  /// The demonstrations' continuation aligns the stored samples at the same rate, so that after
  /// a burst (receive_budget) it catches up within a tick and stays blended in.
  int timing_catch_up = 128;
  /// Packets that receive() scores and folds at once between two ticks; later ones (a burst, as
  /// after a network outage) are stored, and the next ticks score and fold them from the history
  /// within their budgets (refold_per_tick, recognition_catch_up, timing_catch_up). So a tick's work is bounded
  /// however many packets arrive together. Behind a 0.75 s ± 0.3 s channel at 100 Hz, fewer than
  /// 1 tick in 10⁵ receives more than 8.
  int receive_budget = 8;
  /// Samples stored per motion (the posterior's rebuilds, the catch-ups and the re-dating read
  /// them). 0, the default: enough for the longest task's motion at one sample per period_s, at
  /// least 4096 (PrescientPredictor::history_for()). A motion's samples past a full history
  /// are not stored, nor folded into the posterior, the duration estimates or the continuation
  /// (PredictorState::unstored counts them).
  std::size_t history = 0;
  /// Of the samples before a motion's onset, the history keeps those sent at most this long
  /// before it (the onset's re-dating reads them), so that an operator who rests for a long
  /// time before moving does not fill the history. Before the onset, a full history drops the
  /// samples sent more than this before the newest.
  double pre_onset_keep_s = 1.0;
  Eigen::Index horizon = 50;        ///< Following samples kept for late or lost packets (>= 0; at least 2 are kept).
  /// Anticipate from the newest received sample: the reference is y_newest + μ(z_ref) − μ(z_newest),
  /// the posterior's predicted displacement, so an offset the posterior mean keeps at the newest
  /// observation (a deviation the prior does not explain) does not carry into the prediction.
  /// false: μ(z_ref) alone (Eq. (16)–(18)).
  bool anchor = true;
  /// Anticipate before the task is decided (from the onset until the posterior of the decided
  /// task takes over) with the recognition posterior's mixture of the tasks' prior
  /// displacements: y_newest + Σ_k p_k (μ_k(z_ref) − μ_k(z_newest)), each task k at its
  /// best-scoring duration, p_k its tempered posterior probability (RecognitionSettings::
  /// temperature), ramped in from the delayed command by Eq. (20) like the prediction.
  /// false: the delayed command until the decision (the paper).
  bool soft_anticipation = true;
  /// Average the anticipated prediction over the uncertainty of the duration estimate: a
  /// 3-point Gauss–Hermite rule in log T around T̂ with the time modulation's
  /// log_duration_sigma(), i.e. the expected reference under the duration posterior instead of
  /// the reference at the most likely duration. false: T̂ only.
  bool duration_averaging = true;
  /// λ in [0, 1]: anticipate with the prior mean plus λ times the conditioning's update,
  /// μ_prior + λ (μ_posterior − μ_prior) (ProMPConditioner::mean_at(z, λ, out)). A ProMP learned
  /// from a few demonstrations predicts the rest of a motion from its beginning through
  /// correlations estimated from those few; like any regression fitted to few samples, its
  /// predictions gain from being shrunk towards the mean. 1: the posterior mean.
  double prediction_shrinkage = 0.9;
  /// β in [0, 1]: the anticipated prediction is (1 − β) times the ProMP's (above) plus β times
  /// the continuation of the decided task's demonstrations, y_newest + d(t_ref) − d(t_newest)
  /// (DemonstrationContinuation: each demonstration aligned to the received samples by open-end
  /// dynamic time warping, continued from where it matched at its own pace). The ProMP predicts
  /// through a single linear phase and the correlations of a few demonstrations; the
  /// demonstrations' own continuations keep their pace and shape, and the two err differently.
  /// 0: the ProMP's alone.
  double continuation_weight = 0.4;
  ContinuationSettings continuation;
  /// Velocity matching (velocity_ramp()): the anticipated prediction keeps the newest received
  /// sample's position (anchoring) but takes its velocity from the model, which the duration
  /// averaging, the shrinkage and the continuation smooth. With velocity_horizon_s h > 0 the
  /// reference also follows the velocity observed between the newest sample and the stored one
  /// nearest velocity_window_s before it (velocity_partner(), among the last 256 stored, within
  /// 0.5 to 1.5 windows; none: no matching): the gap g to the prediction's velocity is added as
  /// g · h (1 − e^(−(t_ref − t_newest) / h)). 0: off.
  double velocity_horizon_s = 0.25;
  double velocity_window_s = 0.1;
  /// The offset fade p ≥ 0: the anticipated prediction P (anchored, blended with the
  /// continuation, velocity-matched) departs from the posterior mean m by the newest sample's
  /// residual, the continuation's difference and the matched velocity. Where the demonstrations
  /// agree (as at a common end point) that departure is less likely to last. The reference is
  /// m + f ∘ (P − m) with, per signal, f_n = min(1, s_n(t_ref) / s_n(t_newest))^p, s_n the prior
  /// standard deviation (TaskSet::prior_at()) at the phase t / T̂. At t_ref = t_newest f = 1,
  /// so the reference stays continuous with the newest sample. The decided task's prediction is
  /// faded, the soft anticipation before the decision is not. 0: off (f = 1).
  double offset_fade = 0.5;
  /// true: weigh the received samples as one per basis width (ProMPConditioner::
  /// set_sample_spacing()), with the spacing the mean interval between the stored samples' send
  /// times, so that the posterior does not depend on the operator's sending rate. Off by
  /// default: on the iCub demo it raised the Table 2 ratio at 0.1 s from 0.21 to 0.30, while on
  /// LASA it helped only the long horizons (docs/evaluation.md). false: every sample at Σ*_y.
  bool sample_spacing = false;
  /// Jump absorption, τ ≥ 0 (s; JumpAbsorber, anticipation/jump_absorber.hpp): the reference
  /// tick() writes follows the predictor's reference r* (delayed command, prediction or blend)
  /// with an offset o (PrescientPredictor::jump_offset()) that takes what r* moves faster
  /// than a signal's limit v_n, and fades exponentially with the time constant τ, at most at
  /// the limit unless that is slower than a fade with the longest task's mean duration T̄:
  ///   o ← o − clamp((1 − e^(−Δt/τ)) o, ±max(v_n Δt, (1 − e^(−Δt/T̄)) |o|))
  ///         − (Δr* − clamp(Δr*, ±v_n Δt)),   reference = r* + o,
  /// Δt the time since the last tick, v_n = jump_speed_factor × the fastest the task set's
  /// prior means move signal n (over every task, at its mean duration; jump_speed_limits()).
  /// So while |o| ≤ T̄ v_n (a whole motion at the limit) the reference moves at most 2 v_n Δt
  /// per tick. Where v_n is zero (a signal constant in every task's mean) the offset still
  /// fades, with the time constant T̄. r* slower than v_n passes unchanged once an offset has
  /// faded. Packets that arrive in a burst after a gap move the newest
  /// sample, and with it r*, by several centimetres in one tick: up to 68 mm in the iCub demo
  /// at 0.75 s ± 0.3 s, whose operator's hands peak at 0.14 m/s. There τ = 0.02 s lowered the
  /// largest step to 11 mm, the reference hands' peak speed from 2.97 to 0.89 m/s and the
  /// robot's from 1.22 to 0.87 m/s. The cost is the lag after each jump, which carries what the
  /// burst says: 0.15 % more hands error in the operator's view (0.4 % before the controller's
  /// residual damping and the ramp cap of 50 ticks) and 1.5 % more in the Table 2 protocol;
  /// `prescient-eval table2` at 0.75 s ± 0.3 s went from 0.350 to 0.357 on LASA and
  /// from 0.615 to 0.635 on put-aside-box (docs/evaluation.md, "Jump absorption"). The first
  /// reference after construction or reset() is r* itself. 0: off (the default), the reference
  /// is r*.
  double jump_time_constant_s = 0.0;
  double jump_speed_factor = 2.0;    ///< > 0 (see jump_time_constant_s).
  Eigen::VectorXd ticks_per_unit;   ///< Blending ramp (Eq. (20)); empty: 1 tick per signal unit.
  long min_ramp_ticks = 5;
  /// The longest ramp (0.5 s at 100 Hz). Eq. (20)'s rule, one tick per mm or per 0.1°, makes a
  /// gap of 20 cm a 2 s ramp, as long as a fast motion: with the recorded operator of the iCub
  /// demo (motions of 2.1–3.3 s) the hands ratio in the operator's view at 0.75 s is 0.84 at this
  /// cap and 0.97 at 300, the previous default (paper() keeps 300; docs/icub.md).
  long max_ramp_ticks = 50;
  double max_delay_s = 30.0;        ///< Packets later than this are rejected.
  /// Packets with a value outside [lower_bounds, upper_bounds] (per signal: a joint's limits, a
  /// workspace) are rejected as non-finite ones are: receive() returns invalid_input and
  /// receiver().rejected() counts them. Empty: ± PacketReceiver::largest_value() (5.6 · 10¹⁰²
  /// for double), so that one glitched packet cannot overflow the conditioning; infinite
  /// entries are clipped to it.
  Eigen::VectorXd lower_bounds, upper_bounds;

  /// The most following samples (horizon) and stored samples (history) the settings may ask for.
  static constexpr Eigen::Index max_horizon = 1000000;
  static constexpr std::size_t max_history = 10000000;

  /// The history that history = 0 gets: room for the samples, one per period_s, from
  /// pre_onset_keep_s before the onset of a motion of mean duration `longest_s` (the longest
  /// task's T̄) to the end of its fallback, which starts at the latest 2 T̂ after the onset (T̂ at
  /// most the largest duration factor of the time modulation times T̄) and ramps over
  /// max_ramp_ticks; plus 1 s. At least 4096, at most 2²⁰ samples. 0 if period_s is not positive.
  [[nodiscard]] std::size_t default_history(double longest_s) const noexcept {
    if (!(period_s > 0) || !std::isfinite(period_s)) return 0;
    const double factor = std::max(timing.max_factor, grid_timing ? marginal_timing.max_factor : 0.0);
    const double span_s =
        std::max(0.0, pre_onset_keep_s) + 2 * factor * longest_s + double(std::max(0L, max_ramp_ticks)) * period_s + 1.0;
    const double samples = std::ceil(span_s / period_s);
    constexpr double lo = 4096, hi = double(1 << 20);
    return std::size_t(std::isfinite(samples) ? std::clamp(samples, lo, hi) : hi);
  }

  /// Throws Error, naming the setting, for any setting out of range (PrescientPredictor's
  /// constructor calls it before it allocates anything).
  void check() const {
    const PredictorSettings& s = *this;
    if (!(s.period_s > 0) || !(s.stop_time_s > 0) || !(s.divergence_time_s > 0) || s.refold_per_tick < 1 ||
        s.recognition_catch_up < 2 || s.timing_catch_up < 2 || s.receive_budget < 1 ||
        !(s.retime_interval_s > 0) || !(s.retime_tolerance >= 0) || !(s.redate_interval_s >= 0))
      throw Error("PrescientPredictor: periods and time constants must be positive, refold_per_tick >= 1, recognition_catch_up >= 2, timing_catch_up >= 2, receive_budget >= 1");
    if (!std::isfinite(s.period_s)) throw Error("PrescientPredictor: period_s must be finite and > 0");
    if (!(s.stop_fraction >= 0) || !std::isfinite(s.stop_fraction))
      throw Error("PrescientPredictor: stop_fraction must be finite and >= 0 (0: the stop is never detected), got " +
                  std::to_string(s.stop_fraction));
    if (!(s.divergence_threshold > 0))
      throw Error("PrescientPredictor: divergence_threshold must be > 0 (infinity: never diverged), got " +
                  std::to_string(s.divergence_threshold));
    if (s.horizon < 0 || s.horizon > max_horizon)
      throw Error("PrescientPredictor: horizon must be in [0, " + std::to_string(max_horizon) + "], got " +
                  std::to_string(s.horizon));
    if (!(s.pre_onset_keep_s >= 0) || !std::isfinite(s.pre_onset_keep_s))
      throw Error("PrescientPredictor: pre_onset_keep_s must be finite and >= 0");
    if (!(s.prediction_shrinkage >= 0 && s.prediction_shrinkage <= 1))
      throw Error("PrescientPredictor: prediction_shrinkage must be in [0, 1]");
    if (!(s.continuation_weight >= 0 && s.continuation_weight <= 1))
      throw Error("PrescientPredictor: continuation_weight must be in [0, 1]");
    if (!(s.velocity_horizon_s >= 0) || !std::isfinite(s.velocity_horizon_s) ||
        (s.velocity_horizon_s > 0 && !(s.velocity_window_s > 0 && std::isfinite(s.velocity_window_s))))
      throw Error("PrescientPredictor: velocity_horizon_s must be finite and >= 0, velocity_window_s finite and > 0");
    if (!(s.offset_fade >= 0) || !std::isfinite(s.offset_fade))
      throw Error("PrescientPredictor: offset_fade must be finite and >= 0");
    if (!(s.jump_time_constant_s >= 0) || !std::isfinite(s.jump_time_constant_s) || !(s.jump_speed_factor > 0) ||
        !std::isfinite(s.jump_speed_factor))
      throw Error("PrescientPredictor: jump_time_constant_s must be finite and >= 0 (0: off) and jump_speed_factor finite and > 0, got " +
                  std::to_string(s.jump_time_constant_s) + " and " + std::to_string(s.jump_speed_factor));
    if (s.history > max_history)
      throw Error("PrescientPredictor: history must be at most " + std::to_string(max_history) + " samples, got " +
                  std::to_string(s.history));
  }

  /// The paper's method, with PaperPredictorParts: recognition by Eq. (9)'s L1 distance at the
  /// mean duration T̄ only, decided after RecognitionSettings::decision_time_s (1 s) of motion,
  /// as the evaluation's recognition cut, with no early decision between tasks (a single
  /// remaining task, or a motion no task explains, is decided at min_time_s); the duration
  /// chosen once by Eq. (10) at the decision and kept (the paper: "once estimated the duration
  /// of the current motion, our algorithm does not take into account any duration variation");
  /// the reference μ(z_ref) of the posterior mean (Eq. (16)–(18)), with no anchoring, soft
  /// anticipation, duration averaging, shrinkage, continuation, velocity matching or offset
  /// fade. The channel, onset, blending and the fallbacks are as in the defaults, but for the
  /// longest blending ramp (300 ticks, the defaults' until they took 50).
  [[nodiscard]] static PredictorSettings paper() {
    PredictorSettings s;
    s.recognition.score = RecognitionSettings::Score::distance;
    s.recognition.duration_steps = 1;
    s.recognition.early_margin = std::numeric_limits<double>::infinity();
    s.grid_timing = false;
    s.retime_interval_s = std::numeric_limits<double>::infinity();
    s.anchor = false;
    s.soft_anticipation = false;
    s.duration_averaging = false;
    s.prediction_shrinkage = 1.0;
    s.continuation_weight = 0.0;
    s.velocity_horizon_s = 0.0;
    s.offset_fade = 0.0;
    s.max_ramp_ticks = 300;  // Eq. (20) has no cap; this keeps the one its figures here were measured with
    return s;
  }
};

/// What the predictor is doing.
enum class PredictorMode {
  waiting,       ///< Nothing received yet.
  delayed,       ///< Delayed teleoperation: the reference is the newest received sample.
  preparing,     ///< Task recognised, posterior being built from the stored samples.
  blending_in,   ///< Ramping from the delayed command to the prediction (Eq. (19)–(20)).
  predicting,    ///< The reference is the anticipated prediction.
  falling_back,  ///< Ramping back to the delayed command (divergence, stop or end of motion).
};

/// The mode's name as the enumerator spells it ("blending_in"), for logs and traces.
[[nodiscard]] constexpr const char* mode_name(PredictorMode m) noexcept {
  switch (m) {
    case PredictorMode::waiting: return "waiting";
    case PredictorMode::delayed: return "delayed";
    case PredictorMode::preparing: return "preparing";
    case PredictorMode::blending_in: return "blending_in";
    case PredictorMode::predicting: return "predicting";
    case PredictorMode::falling_back: return "falling_back";
  }
  return "invalid";
}

/// Diagnostics of the last tick.
struct PredictorState {
  PredictorMode mode = PredictorMode::waiting;
  Eigen::Index task = -1;           ///< Recognised task, −1 if none.
  double duration_s = 0;            ///< Current duration estimate T̂.
  double duration_log_sigma = 0;    ///< Its uncertainty: σ of log T (see duration_averaging).
  double onset_s = 0;               ///< Motion start t₀ (receiver clock).
  double forward_delay_s = 0;       ///< τ_f of the newest sample (Eq. (15)).
  double backward_delay_s = 0;      ///< τ̂_b.
  double reference_time_s = 0;      ///< Time since t₀ whose prediction is the reference.
  double divergence = 0;            ///< See PredictorSettings::divergence_threshold.
  double blend = 0;                 ///< Mean β over signals.
  bool unknown_task = false;        ///< Recognition said: not a demonstrated task.
  bool used_buffer = false;         ///< The reference came from the buffer of following samples.
  double velocity_partner_s = -1;   ///< Send time of velocity matching's earlier sample (−1: none).
  bool soft = false;                ///< The soft anticipation (before the decision) is in the reference.
  long fallbacks = 0;               ///< Fallbacks to delayed teleoperation since construction.
  long unstored = 0;                ///< Samples of a motion not stored (a full history) since construction or reset().
};

}  // namespace prescient
