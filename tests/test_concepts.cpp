// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Minimal archetypes for each concept, and non-models that must be rejected.
#include <prescient/anticipation/anticipation.hpp>
#include <prescient/anticipation/blender.hpp>
#include <prescient/anticipation/continuation.hpp>
#include <prescient/channel/delayed_channel.hpp>
#include <prescient/concepts.hpp>
#include <prescient/control/whole_body_controller.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/basis.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>
#include <prescient/recognition/recognizer.hpp>
#include <prescient/retarget/retargeting.hpp>
#include <prescient/timing/time_modulation.hpp>

#include <catch2/catch.hpp>

#include "support/synthetic.hpp"

#include <algorithm>
#include <type_traits>
#include <cmath>
#include <vector>

namespace archetype {
using Vector = Eigen::VectorXd;

/// The smallest type that is a PhaseBasis.
struct Basis {
  using Scalar = double;
  using Vector = Eigen::VectorXd;
  [[nodiscard]] Eigen::Index size() const noexcept { return 2; }
  void evaluate(double z, Eigen::Ref<Vector> out) const noexcept { out << 1 - z, z; }
};

/// The smallest type that is a TrajectoryPredictor: a constant trajectory.
struct Predictor {
  using Scalar = double;
  using Vector = Eigen::VectorXd;
  double value = 0;
  [[nodiscard]] Eigen::Index signals() const noexcept { return 1; }
  void reset() noexcept { value = 0; }
  [[nodiscard]] prescient::Status observe(double, const Eigen::Ref<const Vector>& y) noexcept {
    value = y(0);
    return prescient::Status::ok;
  }
  [[nodiscard]] prescient::Status mean_at(double, Eigen::Ref<Vector> out) const noexcept {
    out(0) = value;
    return prescient::Status::ok;
  }
  [[nodiscard]] prescient::Status variance_at(double, Eigen::Ref<Vector> out) const noexcept {
    out(0) = 0;
    return prescient::Status::ok;
  }
};

/// The smallest type that is a DelayEstimator: the last measurement.
struct LastDelay {
  double last = 0;
  void reset() noexcept { last = 0; }
  void add(double d) noexcept { last = d; }
  [[nodiscard]] double estimate_s() const noexcept { return last; }
};
/// Not a model: add() may throw.
struct ThrowingDelay : LastDelay {
  void add(double) {}
};
/// Not a model: an onset detector whose observe() may throw.
struct ThrowingOnset {
  using Vector = Eigen::VectorXd;
  void reset() noexcept {}
  [[nodiscard]] prescient::Status observe(double, const Eigen::Ref<const Vector>&) { return prescient::Status::ok; }
  [[nodiscard]] bool started() const noexcept { return false; }
  [[nodiscard]] double onset_time_s() const noexcept { return 0; }
};

/// Not a model: its observe() may throw, which would break the real-time contract.
struct ThrowingPredictor : Predictor {
  [[nodiscard]] prescient::Status observe(double, const Eigen::Ref<const Vector>&) { return prescient::Status::ok; }
};
/// The smallest type that is a Retargeter: the operator's value, doubled from the start.
struct Doubling {
  using Scalar = double;
  using Vector = Eigen::VectorXd;
  bool on = false;
  double r0 = 0, h0 = 0;
  [[nodiscard]] Eigen::Index operator_size() const noexcept { return 1; }
  [[nodiscard]] Eigen::Index robot_size() const noexcept { return 1; }
  [[nodiscard]] bool started() const noexcept { return on; }
  [[nodiscard]] prescient::Status start(const Eigen::Ref<const Vector>& r, const Eigen::Ref<const Vector>& h) noexcept {
    r0 = r(0), h0 = h(0), on = true;
    return prescient::Status::ok;
  }
  [[nodiscard]] prescient::Status map(const Eigen::Ref<const Vector>& h, Eigen::Ref<Vector> out) noexcept {
    if (!on) return prescient::Status::not_initialised;
    out(0) = r0 + 2 * (h(0) - h0);
    return prescient::Status::ok;
  }
};
/// Not a model: map() may throw.
struct ThrowingRetargeter : Doubling {
  [[nodiscard]] prescient::Status map(const Eigen::Ref<const Vector>&, Eigen::Ref<Vector>) { return prescient::Status::ok; }
};
/// Not a model: evaluate() is not noexcept.
struct ThrowingBasis : Basis {
  void evaluate(double, Eigen::Ref<Vector>) const {}
};
}  // namespace archetype

static_assert(prescient::PhaseBasis<archetype::Basis>);
static_assert(prescient::TrajectoryPredictor<archetype::Predictor>);
static_assert(!prescient::TrajectoryPredictor<archetype::ThrowingPredictor>);
static_assert(!prescient::PhaseBasis<archetype::ThrowingBasis>);
static_assert(!prescient::TrajectoryPredictor<prescient::ProMP<double>>);  // a model is not a workspace
static_assert(prescient::DelayEstimator<archetype::LastDelay>);
static_assert(!prescient::DelayEstimator<archetype::ThrowingDelay>);
static_assert(!prescient::OnsetDetector<archetype::ThrowingOnset>);
// The stages are not interchangeable: each model meets its own concept only.
static_assert(!prescient::PhaseEstimator<prescient::TaskRecognizer<double>>);  // no set_task()
static_assert(!prescient::TaskClassifier<prescient::ContinuousAlphaEstimator<double>>);  // no result()
static_assert(!prescient::Continuation<prescient::MarginalAlphaEstimator<double>>);  // no displacement_at()
static_assert(!prescient::Blender<prescient::PacketReceiver<double>>);
static_assert(!prescient::SampleReceiver<prescient::DelayedChannel<double>>);
static_assert(prescient::Retargeter<archetype::Doubling>);
static_assert(!prescient::Retargeter<archetype::ThrowingRetargeter>);
static_assert(prescient::Retargeter<prescient::JointRetargeter<float>>);
static_assert(!prescient::Retargeter<prescient::PolicyBlender<double>>);  // no start(robot0, operator0)

// Every stage that keeps a pointer to the model or task set it is built from refuses a
// temporary at compile time (`ProMPConditioner<double> c(learn_promp(demos));` would dangle),
// and takes an lvalue.
namespace lifetime {
using namespace prescient;
template <typename T, typename Arg, typename... Rest>
constexpr bool lvalue_only = std::is_constructible_v<T, const Arg&, Rest...> && !std::is_constructible_v<T, Arg, Rest...> &&
                             !std::is_constructible_v<T, const Arg&&, Rest...>;
using Tasks = TaskSet<double>;
static_assert(lvalue_only<ProMPConditioner<double>, ProMP<double>>);
static_assert(lvalue_only<ProMPConditioner<double, 20>, ProMP<double, 20>>);
static_assert(lvalue_only<HypothesisScores<double>, Tasks, std::size_t>);
static_assert(lvalue_only<TaskRecognizer<double>, Tasks>);
static_assert(lvalue_only<DiscreteAlphaEstimator<double>, Tasks>);
static_assert(lvalue_only<ContinuousAlphaEstimator<double>, Tasks>);
static_assert(lvalue_only<MarginalAlphaEstimator<double>, Tasks>);
static_assert(lvalue_only<DemonstrationContinuation<double>, Tasks>);
static_assert(lvalue_only<PrescientPredictor<double>, Tasks>);
static_assert(lvalue_only<PrescientPredictor<double>, Tasks, PredictorSettings>);
static_assert(lvalue_only<KinematicState, KinematicTree>);
static_assert(lvalue_only<WholeBodyController, KinematicTree>);
}  // namespace lifetime

namespace concepts_test {
template <prescient::TrajectoryPredictor P>
double predict_constant(P& p) {
  Eigen::VectorXd y(1), out(1);
  y << 4.5;
  if (p.observe(0.1, y) != prescient::Status::ok) return -1;
  if (p.mean_at(0.9, out) != prescient::Status::ok) return -1;
  return out(0);
}
}  // namespace concepts_test
using namespace concepts_test;

TEST_CASE("generic code runs on the archetype", "[concepts]") {
  archetype::Predictor p;
  CHECK(predict_constant(p) == 4.5);
}

// Generic code written against each stage's concept alone, run on the library's models.
namespace concepts_test {
using prescient::Status;

/// Feeds the samples of `d` before `cut` (timed from its start) for `task`; returns T̂.
template <prescient::PhaseEstimator E>
double duration_after(E& e, Eigen::Index task, const prescient::Demonstration& d, Eigen::Index cut) {
  if (e.set_task(task) != Status::ok) return -1;
  for (Eigen::Index k = 0; k < cut; ++k)
    if (is_error(e.observe(d.time_s(k) - d.time_s(0), d.values.row(k).transpose()))) return -1;
  return e.duration_s();
}

/// Feeds the samples of `d` before `cut`, decides, and returns the task.
template <prescient::TaskClassifier C>
Eigen::Index classify(C& c, const prescient::Demonstration& d, Eigen::Index cut) {
  c.reset();
  for (Eigen::Index k = 0; k < cut; ++k) static_cast<void>(c.observe(d.time_s(k) - d.time_s(0), d.values.row(k).transpose()));
  c.decide_now();
  return c.result().status == Status::ok ? Eigen::Index(c.result().task) : Eigen::Index(-1);
}

/// A still signal that starts moving at `start_s` (100 Hz); returns the detected onset, or -1.
template <prescient::OnsetDetector O>
double onset_of_ramp(O& o, double start_s, double speed) {
  o.reset();
  Eigen::VectorXd y(1);
  for (int k = 0; k < 300; ++k) {
    const double t = 0.01 * k;
    y(0) = speed * std::max(0.0, t - start_s);
    if (o.observe(t, y) == Status::ok && o.started()) return o.onset_time_s();
  }
  return -1;
}

/// Streams y(t) = t at 100 Hz for 2 s through a channel of constant delay 0.205 s. Ticks are
/// 10 ms apart, so at every tick from 0.21 s on the receiver's newest sample must be the one sent
/// 0.21 s before, and the delays measured at the ticks (and the estimator fed them) 0.21 s.
/// Returns the largest error over the ticks (1e9 for a sample that came too early or not at all).
template <prescient::DelayChannel C, prescient::SampleReceiver R, prescient::DelayEstimator D>
double quantised_delay_error(C& c, R& r, D& d) {
  r.reset();
  d.reset();
  double worst = 0;
  Eigen::VectorXd y(1);
  for (int k = 0; k <= 200; ++k) {
    const double now = 0.01 * k;
    y(0) = now;
    if (c.send(now, y) != Status::ok) return 1e9;
    c.receive(now, [&](const typename C::PacketType& p) {
      static_cast<void>(r.receive(p, now));
      d.add(now - p.send_time_s);
    });
    if (k < 21) {
      if (r.has_sample()) return 1e9;  // nothing can have arrived yet
      continue;
    }
    if (!r.has_sample()) return 1e9;
    worst = std::max({worst, std::abs(r.newest()(0) - r.newest_send_time_s()), std::abs(now - r.newest_send_time_s() - 0.21),
                      std::abs(d.estimate_s() - 0.21)});
  }
  return worst;
}

/// Ramps towards `target` until settled; returns β of signal 0 after each step (empty on error)
/// and checks Eq. (19) on every signal.
template <prescient::Blender B>
std::vector<double> ramp(B& b, double target, const Eigen::VectorXd& delayed, const Eigen::VectorXd& predicted) {
  std::vector<double> beta;
  if (b.start(target, delayed, predicted) != Status::ok) return beta;
  Eigen::VectorXd out(b.signals());
  for (int k = 0; k < 10000 && (beta.empty() || !b.settled()); ++k) {
    if (b.step(delayed, predicted, out) != Status::ok) return {};
    const Eigen::VectorXd expected = (1 - b.weights().array()) * delayed.array() + b.weights().array() * predicted.array();
    if ((out - expected).cwiseAbs().maxCoeff() > 1e-12) return {};
    beta.push_back(b.weights()(0));
  }
  return beta;
}
}  // namespace concepts_test

namespace {
/// Two separable 2-D shapes, 5 demonstrations of 2 to 3 s each.
prescient::TaskSet<double> two_shapes() {
  std::vector<prescient::Task> tasks;
  for (const int shape : {0, 1}) tasks.push_back({"shape" + std::to_string(shape), prescient::test::shape_demos(shape, 5, 7u + std::uint32_t(shape), 2.0, 3.0)});
  return prescient::learn_task_set(tasks);
}
}  // namespace

TEST_CASE("every PhaseEstimator recovers the duration of a performance, through the concept alone", "[concepts][timing]") {
  const auto tasks = two_shapes();
  const auto test = prescient::test::shape_demos(1, 1, 99u, 2.6, 2.6).front();  // a 2.6 s performance of shape 1
  prescient::DiscreteAlphaEstimator<double> discrete(tasks);
  prescient::ContinuousAlphaEstimator<double> continuous(tasks);
  prescient::MarginalAlphaEstimator<double> marginal(tasks);
  prescient::MarginalAlphaEstimator<double> predictive(tasks, prescient::MarginalTimingSettings::predictive());
  // The first 80 % of the motion: at its very end the likelihood's estimate leans long
  // (MarginalTimingSettings::tempering).
  const Eigen::Index cut = test.samples() * 4 / 5;
  const double d = duration_after(discrete, 1, test, cut), c = duration_after(continuous, 1, test, cut),
               m = duration_after(marginal, 1, test, cut), p = duration_after(predictive, 1, test, cut);
  CAPTURE(d, c, m, p);
  CHECK(c == Approx(2.6).margin(0.15));
  CHECK(m == Approx(2.6).margin(0.15));
  CHECK(p == Approx(2.6).margin(0.15));
  // Eq. (10) picks among the demonstrated durations (2 to 3 s here).
  const auto& demonstrated = tasks.model(1).durations_s();
  CHECK(std::find(demonstrated.begin(), demonstrated.end(), d) != demonstrated.end());
  CHECK(d == Approx(2.6).margin(0.3));
  // α = T̄ / T̂, and a bad task index leaves the selection as it was.
  CHECK(continuous.alpha() == Approx(tasks.model(1).mean_duration_s() / c).epsilon(1e-12));
  CHECK(marginal.set_task(5) == prescient::Status::invalid_input);
  CHECK(marginal.task() == 1);
}

TEST_CASE("the TaskClassifier and OnsetDetector models work through their concepts alone", "[concepts][recognition]") {
  const auto tasks = two_shapes();
  prescient::TaskRecognizer<double> recognizer(tasks);
  for (const int shape : {0, 1}) {
    const auto test = prescient::test::shape_demos(shape, 1, 50u + std::uint32_t(shape), 2.5, 2.5).front();
    CHECK(classify(recognizer, test, test.samples() / 2) == shape);
  }
  prescient::MotionOnsetDetector<double> onset(1, 0.5);
  CHECK(onset_of_ramp(onset, 1.2, 5.0) == Approx(1.2).margin(0.011));
  CHECK(onset_of_ramp(onset, 0.4, 5.0) == Approx(0.4).margin(0.011));  // after reset(), a second motion
  Eigen::VectorXd y(1);
  y << 0.0;
  onset.reset();
  CHECK(onset.observe(1.0, y) == prescient::Status::warming_up);
  CHECK(onset.observe(0.5, y) == prescient::Status::invalid_input);  // time going backwards
}

TEST_CASE("DelayChannel, SampleReceiver and DelayEstimator models compose through their concepts", "[concepts][channel]") {
  prescient::DelayModel model;
  model.mean_s = 0.205;
  model.sigma_s = 0.0;  // a constant forward delay
  for (const int estimator : {0, 1, 2}) {
    CAPTURE(estimator);
    prescient::DelayedChannel<double> channel(model, 3, 64, 1);
    prescient::PacketReceiver<double> receiver(1);
    double worst = 0;
    if (estimator == 0) {
      prescient::MeanDelayEstimator mean;
      worst = quantised_delay_error(channel, receiver, mean);
    } else if (estimator == 1) {
      prescient::EwmaDelayEstimator ewma;
      worst = quantised_delay_error(channel, receiver, ewma);
    } else {
      archetype::LastDelay last;
      worst = quantised_delay_error(channel, receiver, last);
    }
    CHECK(worst < 1e-9);
    CHECK(channel.in_flight() == 21);  // sent from 1.80 s to 2.00 s, arriving after 2.00 s
  }
}

TEST_CASE("a Blender ramps each weight monotonically to its target, through the concept alone", "[concepts][blending]") {
  Eigen::VectorXd per_unit(2);
  per_unit << 10.0, 10.0;
  prescient::PolicyBlender<double> blender(per_unit);
  Eigen::VectorXd delayed(2), predicted(2);
  delayed << 0.0, 1.0;
  predicted << 3.0, -2.0;
  for (const double target : {1.0, 0.0}) {
    CAPTURE(target);
    const auto beta = ramp(blender, target, delayed, predicted);
    REQUIRE(beta.size() >= 2);
    for (std::size_t k = 0; k < beta.size(); ++k) {
      CHECK(beta[k] >= 0.0);
      CHECK(beta[k] <= 1.0);
      if (k > 0) CHECK((target == 1.0 ? beta[k] >= beta[k - 1] : beta[k] <= beta[k - 1]));
    }
    CHECK(beta.back() == target);
  }
  CHECK(ramp(blender, 0.5, delayed, predicted).empty());  // only 0 and 1 are targets
}

TEST_CASE("a Continuation and a SampleBuffer keep their contracts", "[concepts][anticipation]") {
  const auto tasks = two_shapes();
  prescient::DemonstrationContinuation<double> continuation(tasks);
  const auto test = prescient::test::shape_demos(1, 1, 61u, 2.5, 2.5).front();
  Eigen::VectorXd out(2);
  REQUIRE(continuation.set_task(1) == prescient::Status::ok);
  CHECK(continuation.displacement_at(0.5, out) == prescient::Status::warming_up);
  const Eigen::Index half = test.samples() / 2;
  for (Eigen::Index k = 0; k < half; ++k) REQUIRE(continuation.observe(test.time_s(k), test.values.row(k).transpose()) == prescient::Status::ok);
  REQUIRE(continuation.displacement_at(continuation.newest_time_s(), out) == prescient::Status::ok);
  CHECK(out.cwiseAbs().maxCoeff() < 1e-12);  // zero at the newest sample
  REQUIRE(continuation.displacement_at(test.time_s(test.samples() - 1), out) == prescient::Status::ok);
  // By the end the shape has moved on from its middle: towards its end point.
  const Eigen::VectorXd rest = test.values.row(test.samples() - 1) - test.values.row(half - 1);
  CHECK((out - rest).norm() < 0.5 * rest.norm());

  prescient::ReferenceBuffer<double> buffer(1, 10, 0.01);
  Eigen::VectorXd one(1);
  CHECK(buffer.at(0.5, one) == prescient::Status::not_initialised);
  buffer.fill(0.5, [](double t, Eigen::Ref<Eigen::VectorXd> o) { o(0) = 3 * t; });
  CHECK(buffer.at(0.555, one) == prescient::Status::ok);
  CHECK(one(0) == Approx(1.665).epsilon(1e-12));
  CHECK(buffer.at(0.7, one) == prescient::Status::saturated);  // past the 10 samples: held
  CHECK(one(0) == Approx(3 * 0.59).epsilon(1e-12));
  buffer.invalidate();
  CHECK(buffer.at(0.55, one) == prescient::Status::not_initialised);
}

namespace concepts_test {
/// Starts `r` and maps the operator's first sample back: every Retargeter gives the robot's
/// initial posture there (Eq. (2) with q_H = q_H0), then a changed sample moves the output.
template <prescient::Retargeter R>
void check_start_identity(R& r, const typename R::Vector& robot0, const typename R::Vector& operator0) {
  typename R::Vector out(r.robot_size());
  REQUIRE_FALSE(r.started());
  CHECK(r.map(operator0, out) == prescient::Status::not_initialised);
  REQUIRE(r.start(robot0, operator0) == prescient::Status::ok);
  REQUIRE(r.started());
  REQUIRE(r.map(operator0, out) == prescient::Status::ok);
  CHECK(out.isApprox(robot0));
  typename R::Vector moved = operator0;
  moved(0) += 0.01;
  REQUIRE(prescient::is_success(r.map(moved, out)));
  CHECK_FALSE(out.isApprox(robot0));
}
}  // namespace concepts_test

TEST_CASE("every Retargeter maps the start sample to the robot's initial posture, through the concept alone", "[concepts][retarget]") {
  archetype::Doubling doubling;
  check_start_identity(doubling, Eigen::VectorXd::Constant(1, 0.5), Eigen::VectorXd::Constant(1, 2.0));
  prescient::CartesianRetargeter hand;
  check_start_identity(hand, Eigen::Vector3d(0.1, -0.2, 0.4), Eigen::Vector3d(0.5, 0.3, 1.1));
  // The first operator component (L5S1.x) moves no iCub joint: the map's other entries do.
  const auto model = prescient::icub::model();
  prescient::JointRetargeter joints(model, {{prescient::icub::r_elbow, {{0, 1.0}}}}, 66, 1.0);
  check_start_identity(joints, prescient::icub::standing_posture(), Eigen::VectorXd::Constant(66, 3.0));
  prescient::ComOffsetRetargeter com;
  REQUIRE(com.set_robot_feet({0.0, -0.07}, {0.0, 0.07}) == prescient::Status::ok);
  Eigen::VectorXd h0(6);
  h0 << 0.0, 0.01, 0.0, -0.15, 0.0, 0.15;
  check_start_identity(com, Eigen::Vector2d(-0.005, 0.001), h0);
}
