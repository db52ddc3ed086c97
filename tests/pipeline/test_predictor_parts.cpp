// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The predictor's replaceable parts (PredictorParts): the paper's time modulation inside
/// the pipeline, a caller's own blender, and what PredictorPartsFor rejects.
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

using namespace prescient;

namespace parts_test {

using Vector = Eigen::VectorXd;

/// A blender that switches at once: β jumps to the target at the first step (a model of Blender
/// that is not the library's).
struct StepBlender {
  using Vector = Eigen::VectorXd;
  explicit StepBlender(Eigen::Index signals) : weights_(Vector::Zero(signals)) {}
  [[nodiscard]] Eigen::Index signals() const noexcept { return weights_.size(); }
  void reset() noexcept {
    weights_.setZero();
    target_ = 0;
  }
  [[nodiscard]] Status start(double target, const Eigen::Ref<const Vector>& delayed, const Eigen::Ref<const Vector>& predicted) noexcept {
    if ((target != 0 && target != 1) || delayed.size() != signals() || predicted.size() != signals()) return Status::invalid_input;
    target_ = target;
    return Status::ok;
  }
  [[nodiscard]] Status step(const Eigen::Ref<const Vector>& delayed, const Eigen::Ref<const Vector>& predicted,
                            Eigen::Ref<Vector> out) noexcept {
    if (delayed.size() != signals() || predicted.size() != signals() || out.size() != signals()) return Status::invalid_input;
    weights_.setConstant(target_);
    out = (1 - target_) * delayed + target_ * predicted;
    ++steps;
    return Status::ok;
  }
  [[nodiscard]] const Vector& weights() const noexcept { return weights_; }
  [[nodiscard]] bool settled() const noexcept { return true; }
  [[nodiscard]] double target() const noexcept { return target_; }
  long steps = 0;

 private:
  Vector weights_;
  double target_ = 0;
};

struct StepParts : PredictorParts<double> {
  using Blender = StepBlender;
  [[nodiscard]] static Blender make_blender(const Tasks& tasks, const PredictorSettings&) { return Blender(tasks.signals()); }
};

/// StepBlender without target(): the predictor keeps its ramps' targets itself.
struct UntargetedBlender : StepBlender {
  using StepBlender::StepBlender;
  void target() const noexcept = delete;
};
struct UntargetedParts : PredictorParts<double> {
  using Blender = UntargetedBlender;
  [[nodiscard]] static Blender make_blender(const Tasks& tasks, const PredictorSettings&) { return Blender(tasks.signals()); }
};

/// The library's onset detector and recognizer seen through their concepts alone: no re-dating,
/// no exclusion, no scores.
struct BareOnset {
  using Vector = Eigen::VectorXd;
  explicit BareOnset(MotionOnsetDetector<double> o) : o_(std::move(o)) {}
  void reset() noexcept { o_.reset(); }
  [[nodiscard]] Status observe(double t, const Eigen::Ref<const Vector>& y) noexcept { return o_.observe(t, y); }
  [[nodiscard]] bool started() const noexcept { return o_.started(); }
  [[nodiscard]] double onset_time_s() const noexcept { return o_.onset_time_s(); }

 private:
  MotionOnsetDetector<double> o_;
};
struct BareRecognizer {
  using Vector = Eigen::VectorXd;
  BareRecognizer(const TaskSet<double>& tasks, const RecognitionSettings& s) : r_(tasks, s) {}
  void reset() noexcept { r_.reset(); }
  [[nodiscard]] Status observe(double t, const Eigen::Ref<const Vector>& y) noexcept { return r_.observe(t, y); }
  void decide_now() noexcept { r_.decide_now(); }
  [[nodiscard]] const Recognition& result() const noexcept { return r_.result(); }

 private:
  TaskRecognizer<double> r_;
};
struct BareParts : PredictorParts<double> {
  using Onset = BareOnset;
  using Recognizer = BareRecognizer;
  [[nodiscard]] static Onset make_onset(const Tasks& tasks, const PredictorSettings& s) {
    return Onset(PredictorParts<double>::make_onset(tasks, s));
  }
  [[nodiscard]] static Recognizer make_recognizer(const Tasks& tasks, const PredictorSettings& s) {
    return Recognizer(tasks, s.recognition);
  }
};

/// A time modulation of another scalar type.
struct FloatTimingParts : PredictorParts<double> {
  using Timing = ContinuousAlphaEstimator<float>;
  [[nodiscard]] static Timing make_timing(const Tasks&, const PredictorSettings&);
};

/// A time modulation without estimate(): a PhaseEstimator without the uncertainty the duration
/// averaging uses; the predictor then predicts at its T̂ alone.
struct NoEstimate : DiscreteAlphaEstimator<double> {
  using DiscreteAlphaEstimator<double>::DiscreteAlphaEstimator;
  void estimate() const noexcept = delete;
};
struct NoEstimateParts : PredictorParts<double> {
  using Timing = NoEstimate;
  [[nodiscard]] static Timing make_timing(const Tasks& tasks, const PredictorSettings&) { return Timing(tasks); }
};

/// A backward-delay estimator that says the robot's state comes back at once: τ̂_b = 0 whatever
/// it measures.
struct NoBackwardDelay {
  long added = 0;
  void reset() noexcept { added = 0; }
  void add(double) noexcept { ++added; }
  [[nodiscard]] double estimate_s() const noexcept { return 0.0; }
};
struct NoBackwardDelayParts : PredictorParts<double> {
  using BackwardDelay = NoBackwardDelay;
  [[nodiscard]] static BackwardDelay make_backward_delay(const Tasks&, const PredictorSettings&) { return {}; }
};

/// A factory that returns something else than the part's type.
struct WrongFactoryParts : PredictorParts<double> {
  [[nodiscard]] static int make_recognizer(const Tasks&, const PredictorSettings&) { return 0; }
};

static_assert(PredictorPartsFor<PredictorParts<double>, double, Eigen::Dynamic>);
static_assert(PredictorPartsFor<PredictorParts<double, 20>, double, 20>);
static_assert(PredictorPartsFor<PaperPredictorParts<double>, double, Eigen::Dynamic>);
static_assert(PredictorPartsFor<StepParts, double, Eigen::Dynamic>);
static_assert(Blender<UntargetedBlender>);
static_assert(PredictorPartsFor<UntargetedParts, double, Eigen::Dynamic>);
static_assert(PredictorPartsFor<BareParts, double, Eigen::Dynamic>);
static_assert(RedatableOnsetDetector<MotionOnsetDetector<double>> && !RedatableOnsetDetector<BareOnset>);
static_assert(ExcludingClassifier<TaskRecognizer<double>> && !ExcludingClassifier<BareRecognizer>);
static_assert(ScoredClassifier<TaskRecognizer<double>> && !ScoredClassifier<BareRecognizer>);
static_assert(!PredictorPartsFor<FloatTimingParts, double, Eigen::Dynamic>);
static_assert(PhaseEstimator<NoEstimate> && !UncertainPhaseEstimator<NoEstimate>);
static_assert(UncertainPhaseEstimator<ContinuousAlphaEstimator<double>> && UncertainPhaseEstimator<DiscreteAlphaEstimator<double>>);
static_assert(PredictorPartsFor<NoEstimateParts, double, Eigen::Dynamic>);
static_assert(!PredictorPartsFor<WrongFactoryParts, double, Eigen::Dynamic>);
static_assert(PredictorPartsFor<NoBackwardDelayParts, double, Eigen::Dynamic>);

/// A packet as the predictor received it, and the tick it arrived at.
struct Arrival {
  long tick;
  double sent;
  Vector values;
};

/// What a streamed motion gave: per tick the mode and the state's duration; every arrival.
struct Trace {
  std::vector<PredictorMode> modes;
  std::vector<double> durations, onsets, backward;
  std::vector<bool> soft;
  std::vector<Vector> gaps;  ///< reference − newest received sample
  std::vector<Arrival> arrivals;
};

/// Streams `demo` (held at its end for 1 s) through `delay` (by default a constant 0.5 s) at
/// 100 Hz.
template <typename Predictor>
Trace stream(Predictor& p, const Demonstration& demo, DelayModel delay = {0.5, 0.0}) {
  DelayedChannel<double> ch(delay, 1, 1024, demo.signals());
  Vector y(demo.signals()), ref(Vector::Zero(demo.signals()));
  Trace tr;
  for (long k = 0; k < demo.samples() + 150; ++k) {
    const double now = 0.01 * double(k);
    y = demo.values.row(std::min<Eigen::Index>(demo.samples() - 1, k)).transpose();
    REQUIRE(is_success(ch.send(now, y)));
    ch.receive(now, [&](const Packet<double>& pk) {
      static_cast<void>(p.receive(pk, now));
      tr.arrivals.push_back({k, pk.send_time_s, pk.values});
    });
    static_cast<void>(p.tick(now, ref));
    REQUIRE(ref.allFinite());
    tr.modes.push_back(p.state().mode);
    tr.durations.push_back(p.state().duration_s);
    tr.onsets.push_back(p.state().onset_s);
    tr.backward.push_back(p.state().backward_delay_s);
    tr.soft.push_back(p.state().soft);
    tr.gaps.push_back(ref - p.receiver().newest());
  }
  return tr;
}

long count(const Trace& tr, PredictorMode m) { return long(std::count(tr.modes.begin(), tr.modes.end(), m)); }

}  // namespace parts_test
using namespace parts_test;

TEST_CASE("the paper's parts choose the duration by Eq. (10) once, at the decision", "[pipeline][parts]") {
  // Two shapes demonstrated in 2 to 3 s; an operator of 2.9 s performs the first, slower than
  // most of its demonstrations.
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0)), learn_promp(test::shape_demos(4, 6, 12, 2.0, 3.0))},
                              {"shape2", "shape4"});
  const auto& demonstrated = tasks.model(0).durations_s();
  const auto demo = test::shape_demos(2, 1, 700, 2.9, 2.9)[0];
  PredictorSettings s = PredictorSettings::paper();
  s.compensation = Compensation::forward;
  PrescientPredictor<double, Eigen::Dynamic, PaperPredictorParts<double>> paper(tasks, s);
  const Trace tr = stream(paper, demo);
  REQUIRE(count(tr, PredictorMode::predicting) > 50);

  // The tick of the decision: the first in preparing. The duration is fixed there, from every
  // sample received by then since the onset (fewer than timing_catch_up, so in that tick).
  const auto decided = std::find(tr.modes.begin(), tr.modes.end(), PredictorMode::preparing) - tr.modes.begin();
  REQUIRE(decided < long(tr.modes.size()));
  const double fixed = tr.durations[std::size_t(decided)];
  const double onset = tr.onsets[std::size_t(decided)];
  DiscreteAlphaEstimator<double> eq10(tasks);
  REQUIRE(is_success(eq10.set_task(0)));
  long fed = 0;
  for (const Arrival& a : tr.arrivals)
    if (a.tick <= decided && a.sent >= onset) fed += is_success(eq10.observe(a.sent - onset, a.values));
  CAPTURE(decided, fixed, onset, fed, tasks.model(0).mean_duration_s());
  REQUIRE(fed > 50);
  REQUIRE(fed < s.timing_catch_up);
  CHECK(fixed == eq10.duration_s());
  CHECK(std::find(demonstrated.begin(), demonstrated.end(), fixed) != demonstrated.end());
  // Kept for the whole motion: every tick from the decision to the end of the prediction.
  for (std::size_t k = std::size_t(decided); k < tr.modes.size(); ++k) {
    if (tr.modes[k] == PredictorMode::delayed) break;
    CHECK(tr.durations[k] == fixed);
  }
  // No soft anticipation: the delayed command until the decision.
  CHECK(std::find(tr.soft.begin(), tr.soft.end(), true) == tr.soft.end());
  for (std::size_t k = 0; k < std::size_t(decided); ++k) CHECK(tr.gaps[k].norm() == 0);

  // With re-estimation on (every 0.1 s, as the library's default), Eq. (10) is asked again as
  // the motion goes on: its answer is one of the demonstrated durations at every tick.
  s.retime_interval_s = 0.1;
  PrescientPredictor<double, Eigen::Dynamic, PaperPredictorParts<double>> retimed(tasks, s);
  const Trace rt = stream(retimed, demo);
  REQUIRE(count(rt, PredictorMode::predicting) > 50);
  for (std::size_t k = 0; k < rt.modes.size(); ++k)
    if (rt.modes[k] == PredictorMode::predicting)
      CHECK(std::find(demonstrated.begin(), demonstrated.end(), rt.durations[k]) != demonstrated.end());

  // The library's own parts, same stream: a continuous estimate, none of the demonstrated ones.
  PredictorSettings d;
  d.compensation = Compensation::forward;
  PrescientPredictor<double> library(tasks, d);
  const Trace lt = stream(library, demo);
  double last = 0;
  for (std::size_t k = 0; k < lt.modes.size(); ++k)
    if (lt.modes[k] == PredictorMode::predicting) last = lt.durations[k];
  CAPTURE(last);
  CHECK(std::find(demonstrated.begin(), demonstrated.end(), last) == demonstrated.end());
}

TEST_CASE("a caller's blender replaces both of the predictor's ramps", "[pipeline][parts]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 700, 2.5, 2.5)[0];
  PredictorSettings s;
  s.compensation = Compensation::forward;
  PrescientPredictor<double> library(tasks, s);
  PrescientPredictor<double, Eigen::Dynamic, StepParts> stepped(tasks, s);
  const Trace lt = stream(library, demo);
  const Trace st = stream(stepped, demo);
  CAPTURE(count(lt, PredictorMode::blending_in), count(st, PredictorMode::blending_in));
  // The library's ramp takes min_ramp_ticks at least (its first step in the tick it starts);
  // the step blender settles in the tick it starts, so the predictor goes from preparing
  // straight to predicting.
  CHECK(count(lt, PredictorMode::blending_in) >= s.min_ramp_ticks - 1);
  CHECK(count(st, PredictorMode::blending_in) == 0);
  CHECK(count(st, PredictorMode::predicting) > 50);
  const auto decided = std::size_t(std::find(st.modes.begin(), st.modes.end(), PredictorMode::predicting) - st.modes.begin());
  REQUIRE(decided < st.modes.size());
  CHECK(st.modes[decided - 1] == PredictorMode::preparing);
  // The predictor's blender is the caller's: one step per tick of the prediction, the tick
  // that ends the fallback included.
  long ticks = 0;
  const auto blending = [](PredictorMode m) {
    return m == PredictorMode::blending_in || m == PredictorMode::predicting || m == PredictorMode::falling_back;
  };
  for (std::size_t k = 0; k < st.modes.size(); ++k)
    ticks += blending(st.modes[k]) || (k > 0 && blending(st.modes[k - 1]) && st.modes[k] == PredictorMode::delayed);
  CHECK(stepped.blender().steps == ticks);
  // So is the soft anticipation's: at its first tick, before the decision, both predictors add
  // the same mixture displacement to the delayed command, the step blender all of it, the
  // library's the first part of its ramp.
  const auto first = std::size_t(std::find(lt.soft.begin(), lt.soft.end(), true) - lt.soft.begin());
  REQUIRE(first < lt.soft.size());
  REQUIRE(st.soft[first]);
  REQUIRE(first > 0);
  CHECK(!st.soft[first - 1]);
  CHECK(lt.modes[first] == PredictorMode::delayed);
  const double library_gap = lt.gaps[first].norm(), step_gap = st.gaps[first].norm();
  CAPTURE(first, library_gap, step_gap);
  CHECK(library_gap > 0);
  CHECK(step_gap > 1.5 * library_gap);
}

TEST_CASE("the ramp into the prediction is Eq. (20)'s length up to max_ramp_ticks", "[pipeline][parts]") {
  // At 10⁴ ticks per unit every gap asks for a ramp far longer than the cap, so the predictor
  // blends in over exactly the cap (its first step in the tick the ramp starts, as above) and
  // then predicts: the default 50, 120 when asked; the paper's settings keep 300.
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 700, 2.5, 2.5)[0];
  const auto ramp = [&](PredictorSettings s) {
    s.compensation = Compensation::forward;
    s.ticks_per_unit = Eigen::VectorXd::Constant(2, 1e4);
    PrescientPredictor<double> p(tasks, s);
    const Trace tr = stream(p, demo);
    const auto begin = std::find(tr.modes.begin(), tr.modes.end(), PredictorMode::blending_in);
    REQUIRE(begin != tr.modes.end());
    const long run = long(std::find_if(begin, tr.modes.end(), [](PredictorMode m) { return m != PredictorMode::blending_in; }) - begin);
    // The ramp ran to its end: the predictor then predicts.
    REQUIRE(begin + run != tr.modes.end());
    CHECK(begin[run] == PredictorMode::predicting);
    return run;
  };
  PredictorSettings d;
  CHECK(d.max_ramp_ticks == 50);
  CHECK(PredictorSettings::paper().max_ramp_ticks == 300);
  CHECK(ramp(d) == d.max_ramp_ticks - 1);
  d.max_ramp_ticks = 120;
  CHECK(ramp(d) == 119);
}

TEST_CASE("mode_name() spells each mode as its enumerator, for logs and traces", "[pipeline][parts]") {
  const std::vector<std::pair<PredictorMode, std::string>> names = {
      {PredictorMode::waiting, "waiting"},         {PredictorMode::delayed, "delayed"},
      {PredictorMode::preparing, "preparing"},     {PredictorMode::blending_in, "blending_in"},
      {PredictorMode::predicting, "predicting"},   {PredictorMode::falling_back, "falling_back"}};
  for (const auto& [mode, name] : names) CHECK(mode_name(mode) == name);
  CHECK(mode_name(static_cast<PredictorMode>(7)) == std::string("invalid"));  // not a mode (in the enum's range)
  static_assert(mode_name(PredictorMode::predicting)[0] == 'p');                // usable at compile time
}

TEST_CASE("bad settings for the parts give a clear error", "[pipeline][parts][errors]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 4, 11, 2.0, 3.0))}, {"shape"});
  PredictorSettings s;
  s.onset_fraction = 0;
  CHECK_THROWS_WITH((PrescientPredictor<double>(tasks, s)), Catch::Contains("onset_fraction"));
  s = {};
  s.ticks_per_unit = Eigen::VectorXd::Ones(3);
  CHECK_THROWS_WITH((PrescientPredictor<double>(tasks, s)), Catch::Contains("ticks_per_unit"));
  CHECK_THROWS_WITH((PrescientPredictor<double, Eigen::Dynamic, PaperPredictorParts<double>>(tasks, s)),
                    Catch::Contains("ticks_per_unit"));
}

TEST_CASE("parts that model only their concepts run the pipeline without the features that need more", "[pipeline][parts]") {
  // Four shapes; the operator performs shape 2, then leaves it half-way at the range of the
  // motion per second while still moving: the decided task diverges.
  std::vector<ProMP<double>> models;
  for (int k = 0; k < 4; ++k) models.push_back(learn_promp(test::shape_demos(k, 5, 50 + std::uint32_t(k), 2.0, 3.0)));
  const TaskSet<double> tasks(std::move(models), {"s0", "s1", "s2", "s3"});
  Demonstration demo = test::shape_demos(2, 1, 999, 2.5, 2.5)[0];
  const double range = (demo.values.colwise().maxCoeff() - demo.values.colwise().minCoeff()).maxCoeff();
  const Eigen::Index leave = demo.samples() / 2;
  for (Eigen::Index k = leave + 1; k < demo.samples(); ++k)
    demo.values.row(k) = demo.values.row(leave).array() + range * 0.01 * double(k - leave);
  PredictorSettings s;
  s.compensation = Compensation::forward;
  PrescientPredictor<double> library(tasks, s);
  PrescientPredictor<double, Eigen::Dynamic, BareParts> bare(tasks, s);
  const Trace lt = stream(library, demo), bt = stream(bare, demo);
  // The decisions: each tick that enters preparing, and its onset.
  const auto decisions = [](const Trace& tr) {
    std::vector<double> onsets;
    for (std::size_t k = 1; k < tr.modes.size(); ++k)
      if (tr.modes[k] == PredictorMode::preparing && tr.modes[k - 1] != PredictorMode::preparing) onsets.push_back(tr.onsets[k]);
    return onsets;
  };
  const auto ld = decisions(lt), bd = decisions(bt);
  CAPTURE(ld, bd, library.state().fallbacks, bare.state().fallbacks);
  // Both recognise and predict the motion's first half alike.
  REQUIRE(!ld.empty());
  REQUIRE(!bd.empty());
  CHECK(bd[0] == ld[0]);
  CHECK(count(bt, PredictorMode::predicting) > 20);
  // The library's parts anticipate before the decision (soft anticipation); the bare recognizer
  // has no scores to anticipate from, so its predictor keeps the delayed command until then.
  CHECK(std::find(lt.soft.begin(), lt.soft.end(), true) != lt.soft.end());
  CHECK(std::find(bt.soft.begin(), bt.soft.end(), true) == bt.soft.end());
  const auto first = std::size_t(std::find(bt.modes.begin(), bt.modes.end(), PredictorMode::preparing) - bt.modes.begin());
  for (std::size_t k = 0; k < first; ++k) CHECK(bt.gaps[k].norm() == 0);
  // After the divergence the library rules the task out and decides again from the same onset;
  // the bare recognizer cannot rule it out, so its predictor starts a new motion instead.
  REQUIRE(library.state().fallbacks >= 1);
  REQUIRE(bare.state().fallbacks >= 1);
  REQUIRE(ld.size() >= 2);
  CHECK(ld[1] == ld[0]);
  for (std::size_t i = 1; i < bd.size(); ++i) CHECK(bd[i] > bd[0]);
}

TEST_CASE("a time modulation without estimate() is predicted at its duration alone", "[pipeline][parts]") {
  // Eq. (10) through estimate() (σ 0) and through duration_s() alone: the same references to
  // the bit, with the library's settings (duration averaging on) around it.
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0)), learn_promp(test::shape_demos(4, 6, 12, 2.0, 3.0))},
                              {"shape2", "shape4"});
  const auto demo = test::shape_demos(2, 1, 700, 2.9, 2.9)[0];
  PredictorSettings s;
  s.compensation = Compensation::forward;
  s.grid_timing = false;  // T̂ from the part alone
  PrescientPredictor<double, Eigen::Dynamic, PaperPredictorParts<double>> with(tasks, s);
  PrescientPredictor<double, Eigen::Dynamic, NoEstimateParts> without(tasks, s);
  const Trace a = stream(with, demo), b = stream(without, demo);
  REQUIRE(count(a, PredictorMode::predicting) > 50);
  REQUIRE(a.modes == b.modes);
  for (std::size_t k = 0; k < a.gaps.size(); ++k) {
    CHECK(a.durations[k] == b.durations[k]);
    CHECK((a.gaps[k] - b.gaps[k]).norm() == 0);
  }
  CHECK(without.state().duration_log_sigma == 0);
}

TEST_CASE("the backward-delay estimate is a part", "[pipeline][parts]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 700, 2.5, 2.5)[0];
  // The default part against the paper's mean and the EWMA computed here from a second receiver's
  // verdicts (every packet that is neither a duplicate nor rejected, late ones included), on a
  // jittery channel that loses and duplicates packets: one or the other at every tick.
  DelayModel jittery{0.5, 0.1};
  jittery.loss_probability = 0.1;
  jittery.duplicate_probability = 0.1;
  for (const bool paper : {true, false}) {
    PredictorSettings s;
    s.paper_backward_delay = paper;
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch(jittery, 3, 1024, demo.signals());
    Vector y(demo.signals()), ref(Vector::Zero(demo.signals()));
    PacketReceiver<double> second(demo.signals());
    MeanDelayEstimator mean_of;
    EwmaDelayEstimator recent_of;
    long differ = 0, checked = 0;
    for (long k = 0; k < demo.samples() + 150; ++k) {
      const double now = 0.01 * double(k);
      y = demo.values.row(std::min<Eigen::Index>(demo.samples() - 1, k)).transpose();
      REQUIRE(is_success(ch.send(now, y)));
      ch.receive(now, [&](const Packet<double>& pk) {
        static_cast<void>(p.receive(pk, now));
        const auto verdict = second.receive(pk, now);
        if (verdict == PacketReceiver<double>::Verdict::newest || verdict == PacketReceiver<double>::Verdict::stale)
          mean_of.add(now - pk.send_time_s), recent_of.add(now - pk.send_time_s);
      });
      if (p.tick(now, ref) == Status::warming_up) continue;
      const double mean = mean_of.estimate_s(), recent = recent_of.estimate_s();
      CHECK(p.state().backward_delay_s == (paper ? mean : recent));
      differ += std::abs(mean - recent) > 1e-3;
      ++checked;
    }
    CAPTURE(paper, checked, differ, p.receiver().duplicates(), p.receiver().stale(), p.receiver().lost());
    CHECK(checked > 300);
    CHECK(differ > 100);  // the two estimates are told apart
    CHECK(p.receiver().duplicates() > 10);
    CHECK(p.receiver().stale() > 10);
  }

  // A caller's estimator of τ̂_b = 0 turns Eq. (18)'s anticipation t* + τ_f + τ̂_b into Eq. (17)'s
  // t* + τ_f: the same references to the bit as the library's with forward compensation, and
  // not those of the library's round trip.
  PredictorSettings round_trip, forward;
  forward.compensation = Compensation::forward;
  PrescientPredictor<double, Eigen::Dynamic, NoBackwardDelayParts> zero(tasks, round_trip);
  PrescientPredictor<double> fwd(tasks, forward), full(tasks, round_trip);
  const Trace z = stream(zero, demo), f = stream(fwd, demo), r = stream(full, demo);
  REQUIRE(count(z, PredictorMode::predicting) > 50);
  REQUIRE(z.modes == f.modes);
  double rt_gap = 0;
  for (std::size_t k = 0; k < z.gaps.size(); ++k) {
    CHECK((z.gaps[k] - f.gaps[k]).norm() == 0);
    CHECK(z.backward[k] == 0);
    rt_gap = std::max(rt_gap, (r.gaps[k] - f.gaps[k]).norm());
  }
  CAPTURE(rt_gap, r.backward.back());
  CHECK(r.backward.back() >= 0.5 - 1e-9);  // the channel's 0.5 s, measured at 10 ms ticks
  CHECK(r.backward.back() <= 0.51);
  CHECK(rt_gap > 0.05);
  // It was fed every packet the receiver did not reject or drop as a duplicate.
  CHECK(zero.backward_delay().added == zero.receiver().received());
}
