// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The stages of the prescient predictor a caller may replace (PredictorParts), the
/// paper's (PaperPredictorParts), and what the predictor needs of them (PredictorPartsFor).
#pragma once

#include <prescient/anticipation/blender.hpp>
#include <prescient/channel/delayed_channel.hpp>
#include <prescient/concepts.hpp>
#include <prescient/pipeline/predictor_settings.hpp>
#include <prescient/recognition/recognizer.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>
#include <prescient/timing/time_modulation.hpp>

#include <Eigen/Core>
#include <cmath>
#include <concepts>
#include <string>

namespace prescient {

/// The stages PrescientPredictor composes that a caller may replace: each a type and a factory
/// that builds it from the task set and the settings. The defaults are this library's: the
/// backward-delay estimator (the paper's mean of the measured τ_f, or the EWMA estimate, by
/// PredictorSettings::paper_backward_delay), the onset detector (threshold
/// PredictorSettings::onset_fraction × the typical peak speed), the recognizer
/// (PredictorSettings::recognition), the continuous time modulation (PredictorSettings::timing)
/// and the policy blender (Eq. (19)–(20) with PredictorSettings::ticks_per_unit,
/// min_ramp_ticks, max_ramp_ticks).
///
/// To replace one stage, derive from this and declare the new type and its factory under the
/// same names; the others are inherited:
///
///     struct MyParts : PredictorParts<double> {
///       using Blender = MyBlender;
///       static Blender make_blender(const Tasks& tasks, const PredictorSettings& s) { ... }
///     };
///     PrescientPredictor<double, Eigen::Dynamic, MyParts> predictor(tasks, settings);
///
/// PredictorPartsFor says what the predictor needs of each part. The backward-delay estimator
/// is fed τ_f (Eq. (15)) of every packet that is neither a duplicate nor rejected, late ones
/// included, and its estimate is τ̂_b of Eq. (18). The receiver, the buffer of
/// following samples, the ProMP conditioners and the optional grid time modulation and
/// continuation stay the library's: they are the protocol and the model, not a choice of
/// algorithm.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
struct PredictorParts {
  using Tasks = TaskSet<Scalar, Bases>;
  using BackwardDelay = BackwardDelayEstimator;
  using Onset = MotionOnsetDetector<Scalar>;
  using Recognizer = TaskRecognizer<Scalar, Bases>;
  using Timing = ContinuousAlphaEstimator<Scalar, Bases>;
  using Blender = PolicyBlender<Scalar>;

  [[nodiscard]] static BackwardDelay make_backward_delay(const Tasks&, const PredictorSettings& s) {
    return BackwardDelay{s.paper_backward_delay, {}, {}};
  }
  /// Throws Error if PredictorSettings::onset_fraction is not positive.
  [[nodiscard]] static Onset make_onset(const Tasks& tasks, const PredictorSettings& s) {
    if (!(s.onset_fraction > 0) || !std::isfinite(s.onset_fraction))
      throw Error("PrescientPredictor: onset_fraction must be finite and > 0");
    return Onset(tasks.signals(), Scalar(s.onset_fraction) * Onset::typical_peak_speed(tasks));
  }
  [[nodiscard]] static Recognizer make_recognizer(const Tasks& tasks, const PredictorSettings& s) {
    return Recognizer(tasks, s.recognition);
  }
  [[nodiscard]] static Timing make_timing(const Tasks& tasks, const PredictorSettings& s) { return Timing(tasks, s.timing); }
  /// Throws Error if ticks_per_unit is neither empty nor one value per signal.
  [[nodiscard]] static Blender make_blender(const Tasks& tasks, const PredictorSettings& s) {
    if (s.ticks_per_unit.size() != 0 && s.ticks_per_unit.size() != tasks.signals())
      throw Error("PrescientPredictor: ticks_per_unit needs one value per signal (" + std::to_string(tasks.signals()) + ")");
    using V = typename Blender::Vector;
    const V per_unit = s.ticks_per_unit.size() ? V(s.ticks_per_unit.template cast<Scalar>()) : V(V::Ones(tasks.signals()));
    return Blender(per_unit, s.min_ramp_ticks, s.max_ramp_ticks);
  }
};

/// The paper's time modulation in the pipeline: Eq. (10), the duration of the demonstration
/// that fits the observations best, with no uncertainty. With PredictorSettings::paper() this
/// is the paper's method inside the predictor (the learning's per-signal coupling is chosen
/// when the ProMPs are learned). With grid_timing on, the grid's estimate replaces Eq. (10)'s
/// at each re-estimate, as it replaces the fit's with PredictorParts.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
struct PaperPredictorParts : PredictorParts<Scalar, Bases> {
  using Tasks = TaskSet<Scalar, Bases>;
  using Timing = DiscreteAlphaEstimator<Scalar, Bases>;
  [[nodiscard]] static Timing make_timing(const Tasks& tasks, const PredictorSettings&) { return Timing(tasks); }
};

/// What PrescientPredictor<Scalar, Bases, P> needs of the parts P: each type models its stage's
/// concept over Scalar's vectors, and each factory builds it from the task set and the
/// settings. Everything else is optional: an onset that is a RedatableOnsetDetector, a
/// recognizer that is an ExcludingClassifier or a ScoredClassifier and a time modulation that
/// is an UncertainPhaseEstimator get the predictor's features that use them (the library's
/// parts are all of these). Hot-path calls are noexcept, and nothing may allocate after
/// construction.
template <typename P, typename Scalar, int Bases>
concept PredictorPartsFor =
    DelayEstimator<typename P::BackwardDelay> && OnsetDetector<typename P::Onset> &&
    TaskClassifier<typename P::Recognizer> && PhaseEstimator<typename P::Timing> && Blender<typename P::Blender> &&
    std::same_as<typename P::Onset::Vector, Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> &&
    std::same_as<typename P::Recognizer::Vector, Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> &&
    std::same_as<typename P::Timing::Vector, Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> &&
    std::same_as<typename P::Blender::Vector, Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> &&
    requires(const TaskSet<Scalar, Bases>& tasks, const PredictorSettings& s) {
      { P::make_backward_delay(tasks, s) } -> std::same_as<typename P::BackwardDelay>;
      { P::make_onset(tasks, s) } -> std::same_as<typename P::Onset>;
      { P::make_recognizer(tasks, s) } -> std::same_as<typename P::Recognizer>;
      { P::make_timing(tasks, s) } -> std::same_as<typename P::Timing>;
      { P::make_blender(tasks, s) } -> std::same_as<typename P::Blender>;
    };

}  // namespace prescient
