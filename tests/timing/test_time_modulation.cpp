// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of time modulation (Eq. (10)): α recovered on time-scaled demonstrations.
#include <prescient/promp/learn.hpp>
#include <prescient/timing/time_modulation.hpp>

#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

using namespace prescient;

namespace timing_test {
/// One task whose demonstrations differ only in duration (2.0–3.0 s) and slightly in shape.
inline TaskSet<double> one_task() {
  return TaskSet<double>({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
}
}  // namespace timing_test
using namespace timing_test;

TEST_CASE("the continuous estimate recovers the duration of time-scaled motions", "[timing]") {
  const auto tasks = one_task();
  ContinuousAlphaEstimator<double> est(tasks);
  const double mean = tasks.model(0).mean_duration_s();
  CHECK(est.duration_s() == Approx(mean));  // no observation: T̄
  for (const double duration : {2.1, 2.5, 2.9}) {
    const auto demo = test::shape_demos(2, 1, 500, duration, duration)[0];
    REQUIRE(est.set_task(0) == Status::ok);
    for (Eigen::Index i = 0; i < demo.samples(); ++i) {
      REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
      if (i == demo.samples() / 2) {
        // Half of the motion: the log-normal prior still pulls towards T̄ (both signals move
        // together, so they count once), but the estimate is well on its way to the truth.
        CAPTURE(duration, est.duration_s());
        CHECK(std::abs(est.duration_s() - duration) < 0.6 * std::abs(mean - duration));
      }
    }
    CAPTURE(duration, est.duration_s());
    CHECK(est.duration_s() == Approx(duration).epsilon(0.05));
    CHECK(est.alpha() == Approx(mean / est.duration_s()));
  }
}

TEST_CASE("the estimate moves continuously between grid points and stays in bounds", "[timing]") {
  const auto tasks = one_task();
  TimeModulationSettings s;
  s.grid = 5;  // coarse grid: the parabola must interpolate
  ContinuousAlphaEstimator<double> est(tasks, s);
  const auto demo = test::shape_demos(2, 1, 501, 2.6, 2.6)[0];
  for (Eigen::Index i = 0; i < demo.samples(); ++i) static_cast<void>(est.observe(demo.time_s(i), demo.values.row(i).transpose()));
  const double mean = tasks.model(0).mean_duration_s();
  CHECK(est.duration_s() >= s.min_factor * mean);
  CHECK(est.duration_s() <= s.max_factor * mean);
  CHECK(est.duration_s() == Approx(2.6).epsilon(0.08));
}

TEST_CASE("the paper's estimator picks one of the demonstrated durations (Eq. 10)", "[timing]") {
  const auto tasks = one_task();
  DiscreteAlphaEstimator<double> est(tasks);
  const auto& durations = tasks.model(0).durations_s();
  const double target = *std::max_element(durations.begin(), durations.end());
  const auto demo = test::shape_demos(2, 1, 502, target, target)[0];
  for (Eigen::Index i = 0; i < demo.samples() / 2; ++i) static_cast<void>(est.observe(demo.time_s(i), demo.values.row(i).transpose()));
  CHECK(std::find(durations.begin(), durations.end(), est.duration_s()) != durations.end());
  CHECK(est.duration_s() == Approx(target).epsilon(0.05));
  CHECK(est.set_task(3) == Status::invalid_input);
}

TEST_CASE("the duration's uncertainty starts at the prior's and shrinks as the motion is observed", "[timing]") {
  const auto tasks = one_task();
  ContinuousAlphaEstimator<double> est(tasks);
  // The prior's σ of log T: the spread of the demonstrated durations and the floor.
  const auto& durations = tasks.model(0).durations_s();
  const double mean = tasks.model(0).mean_duration_s();
  double var = 0;
  for (double d : durations) var += std::pow(std::log(d / mean), 2);
  var /= double(durations.size());
  const double prior = std::sqrt(var + std::pow(est.settings().prior_floor, 2));
  CHECK(est.log_duration_sigma() == Approx(prior));
  const auto demo = test::shape_demos(2, 1, 501, 2.6, 2.6)[0];
  std::vector<double> sigma;
  for (const double fraction : {0.25, 0.5, 1.0}) {
    REQUIRE(est.set_task(0) == Status::ok);
    const auto upto = Eigen::Index(fraction * double(demo.samples() - 1));
    for (Eigen::Index i = 0; i <= upto; ++i) REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
    sigma.push_back(est.log_duration_sigma());
  }
  CAPTURE(prior, sigma[0], sigma[1], sigma[2]);
  CHECK(sigma[0] > 0);
  CHECK(sigma[0] <= prior);
  CHECK(sigma[1] < sigma[0]);
  CHECK(sigma[2] < sigma[1]);
  CHECK(sigma[2] < 0.5 * prior);
}

TEST_CASE("the marginal-likelihood estimate follows the duration of time-scaled motions", "[timing]") {
  const auto tasks = one_task();
  MarginalAlphaEstimator<double> est(tasks);
  const double mean = tasks.model(0).mean_duration_s();
  CHECK(est.duration_s() == Approx(mean));  // no observation: T̄
  double previous = 0;
  for (const double duration : {2.1, 2.5, 2.9}) {
    const auto demo = test::shape_demos(2, 1, 500, duration, duration)[0];
    REQUIRE(est.set_task(0) == Status::ok);
    for (Eigen::Index i = 0; i < demo.samples(); ++i) REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
    // On these complete, clean motions the likelihood leans long at the end (4–10 %;
    // docs/evaluation.md), so the bound is loose.
    CAPTURE(duration, est.duration_s());
    CHECK(std::abs(std::log(est.duration_s() / duration)) < 0.1);
    CHECK(est.duration_s() > previous);
    CHECK(est.alpha() == Approx(mean / est.duration_s()));
    previous = est.duration_s();
  }
}

TEST_CASE("the marginal-likelihood estimate thins the stream, stays in bounds and rejects bad input", "[timing][errors]") {
  const auto tasks = one_task();
  MarginalTimingSettings s;
  s.spacing = 0.02;
  MarginalAlphaEstimator<double> est(tasks, s);
  const double mean = tasks.model(0).mean_duration_s();
  const auto demo = test::shape_demos(2, 1, 501, 2.6, 2.6)[0];  // 100 Hz
  for (Eigen::Index i = 0; i < demo.samples(); ++i) REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
  // One sample folded per 0.02 T̄ at most: far fewer than the 261 received.
  CHECK(est.folded() <= long(2.6 / (0.02 * mean)) + 1);
  CHECK(est.folded() >= long(2.6 / (0.02 * mean + 0.01)));
  CHECK(est.duration_s() >= s.min_factor * mean);
  CHECK(est.duration_s() <= s.max_factor * mean);
  CHECK(std::abs(std::log(est.duration_s() / 2.6)) < 0.1);
  CHECK(est.log_duration_sigma() > 0);
  // A motion far slower than any candidate ends at the bound, with the prior's uncertainty.
  const auto slow = test::shape_demos(2, 1, 501, 2.0 * mean, 2.0 * mean)[0];
  est.reset();
  for (Eigen::Index i = 0; i < slow.samples(); ++i) REQUIRE(est.observe(slow.time_s(i), slow.values.row(i).transpose()) == Status::ok);
  CHECK(est.duration_s() == Approx(s.max_factor * mean));
  const long folded = est.folded();
  Eigen::VectorXd bad = demo.values.row(10).transpose();
  bad(1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(est.observe(10.0, bad) == Status::invalid_input);
  CHECK(est.observe(10.0, Eigen::VectorXd::Zero(3)) == Status::invalid_input);
  CHECK(est.observe(std::numeric_limits<double>::infinity(), demo.values.row(10).transpose()) == Status::invalid_input);
  CHECK(est.folded() == folded);
  CHECK(est.set_task(1) == Status::invalid_input);
  REQUIRE(est.set_task(0) == Status::ok);
  CHECK(est.folded() == 0);
  CHECK(est.duration_s() == Approx(mean));
  s.grid = 2;
  CHECK_THROWS_AS(MarginalAlphaEstimator<double>(tasks, s), Error);
}

TEST_CASE("the predictive estimate follows the duration of partly observed time-scaled motions", "[timing]") {
  const auto tasks = one_task();
  const double mean = tasks.model(0).mean_duration_s();
  // The default tempering (2) weighs the score lightly against the prior on T; with a heavy
  // one (50) the score alone must point at the true duration.
  for (const double tempering : {2.0, 50.0}) {
    auto s = MarginalTimingSettings::predictive();
    s.tempering = tempering;
    MarginalAlphaEstimator<double> est(tasks, s);
    double previous = 0;
    for (const double duration : {2.1, 2.5, 2.9}) {
      const auto demo = test::shape_demos(2, 1, 500, duration, duration)[0];
      REQUIRE(est.set_task(0) == Status::ok);
      CHECK_FALSE(est.informed());
      CHECK(est.duration_s() == Approx(mean));  // nothing predicted yet: T̄
      // The first 60 % of the motion: the predictor's situation, the rest still to come.
      for (Eigen::Index i = 0; i < demo.samples() * 3 / 5; ++i)
        REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
      REQUIRE(est.informed());
      const double error = std::abs(std::log(est.duration_s() / duration));
      CAPTURE(tempering, duration, mean, est.duration_s());
      CHECK(est.duration_s() > previous);
      CHECK(error < std::abs(std::log(mean / duration)));  // closer than T̄
      if (tempering > 2) CHECK(error < 0.1);
      previous = est.duration_s();
    }
  }
}

TEST_CASE("the predictive estimate folds each sample one horizon late and rejects bad settings", "[timing][errors]") {
  const auto tasks = one_task();
  auto s = MarginalTimingSettings::predictive();
  MarginalAlphaEstimator<double> est(tasks, s);
  const double mean = tasks.model(0).mean_duration_s();
  const auto demo = test::shape_demos(2, 1, 501, 2.6, 2.6)[0];
  Eigen::Index i = 0;
  // Nothing is folded, and so nothing predicted, before the first sample is horizon · T̄ old.
  for (; demo.time_s(i) < 0.9 * s.horizon * mean; ++i)
    REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
  CHECK(est.folded() == 0);
  CHECK_FALSE(est.informed());
  for (; i < demo.samples(); ++i) REQUIRE(est.observe(demo.time_s(i), demo.values.row(i).transpose()) == Status::ok);
  CHECK(est.informed());
  // The samples of the last horizon wait: about horizon / spacing of them, one per spacing.
  // Samples come every 5.2 ms, so one is accepted per 3 samples (≥ 0.005 T̄ ≈ 11.5 ms apart).
  const double accepted_every = (demo.time_s(demo.samples() - 1) - demo.time_s(0)) / double(est.accepted() - 1);
  const long waiting = est.accepted() - est.folded();
  CAPTURE(accepted_every, waiting);
  CHECK(accepted_every >= s.spacing * mean);
  CHECK(waiting >= long(s.horizon * mean / accepted_every) - 1);
  CHECK(waiting <= long(s.horizon * mean / accepted_every) + 1);
  CHECK(est.accepted() <= long(2.6 / (s.spacing * mean)) + 1);
  const long accepted = est.accepted();
  Eigen::VectorXd bad = demo.values.row(10).transpose();
  bad(0) = std::numeric_limits<double>::quiet_NaN();
  CHECK(est.observe(10.0, bad) == Status::invalid_input);
  CHECK(est.accepted() == accepted);
  est.reset();
  CHECK(est.accepted() == 0);
  CHECK_FALSE(est.informed());
  s.spacing = 0;  // a horizon needs a bounded buffer
  CHECK_THROWS_AS(MarginalAlphaEstimator<double>(tasks, s), Error);
  s.spacing = 0.005;
  s.horizon = -0.1;
  CHECK_THROWS_AS(MarginalAlphaEstimator<double>(tasks, s), Error);
  s.horizon = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(MarginalAlphaEstimator<double>(tasks, s), Error);
}
