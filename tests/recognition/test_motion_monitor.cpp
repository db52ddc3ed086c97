// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the motion monitor: stillness timed from the last moving sample, the
/// divergence against its formula recomputed from the prior, a timing error that is not one,
/// and bad settings.
#include <prescient/recognition/motion_monitor.hpp>

#include "../support/shape_tasks.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

using namespace prescient;

namespace {

TaskSet<double> monitor_tasks() { return test::shape_tasks(3, 70, 3); }

/// The normalised squared residual at the best of the 21 phases, written out.
double best_phase_residual(const TaskSet<double>& tasks, Eigen::Index k, double z, const Eigen::VectorXd& y) {
  double best = std::numeric_limits<double>::infinity();
  Eigen::VectorXd mean(tasks.signals()), var(tasks.signals());
  for (int i = -10; i <= 10; ++i) {
    tasks.prior_at(k, z + 0.01 * i, mean, var);
    double r = 0;
    for (Eigen::Index n = 0; n < y.size(); ++n) r += (y(n) - mean(n)) * (y(n) - mean(n)) / var(n);
    best = std::min(best, r / double(y.size()));
  }
  return best;
}

}  // namespace

TEST_CASE("the motion monitor times the operator's stillness from the last moving sample", "[recognition]") {
  const TaskSet<double> tasks = monitor_tasks();
  MotionMonitorSettings s;
  s.stop_fraction = 0.02;
  s.stop_time_s = 0.4;
  MotionMonitor<double> m(tasks, s);
  const double peak = MotionOnsetDetector<double>::typical_peak_speed(tasks);
  CHECK(m.peak_speed() == peak);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(tasks.signals());
  const Eigen::VectorXd dir = Eigen::VectorXd::Ones(tasks.signals()).normalized();
  // Moving at half the peak speed for 1 s, then at 1 % of it (below 2 %) from t = 1 s.
  double t = 0;
  for (int k = 0; k <= 100; ++k, t += 0.01) {
    y += 0.5 * peak * 0.01 * dir;
    m.track(t, y);
    CHECK(m.still_since() == -1);
  }
  const double last_moving = t - 0.01;  // the sample before the first slow step
  for (int k = 0; k < 60; ++k, t += 0.01) {
    y += 0.01 * peak * 0.01 * dir;
    m.track(t, y);
    CHECK(m.still_since() == Approx(last_moving).margin(1e-12));
    CHECK(m.stopped(t) == (t - last_moving >= 0.4));
  }
  CHECK(m.stopped(t));
  // A sample not later than the last gives no speed: still as before.
  m.track(t - 0.5, y + dir);
  CHECK(m.still_since() == Approx(last_moving).margin(1e-12));
  // Moving again (from that sample, which is now the last) ends the stillness; reset() forgets
  // it and the last sample.
  m.track(t + 0.01, y + 2 * dir);
  CHECK(m.still_since() == -1);
  CHECK_FALSE(m.stopped(t + 10));
  m.track(t + 0.02, y + 2 * dir);
  CHECK(m.still_since() == Approx(t + 0.01).margin(1e-12));
  m.reset();
  CHECK(m.still_since() == -1);
  m.track(t + 0.03, y + dir);  // a first sample: no speed yet
  CHECK(m.still_since() == -1);

  SECTION("a stop fraction of 0 never sees the operator still") {
    s.stop_fraction = 0;
    MotionMonitor<double> never(tasks, s);
    for (int k = 0; k < 100; ++k) never.track(0.01 * k, y);
    CHECK(never.still_since() == -1);
  }
}

TEST_CASE("the motion monitor's divergence is the weighted mean of the best-phase residuals", "[recognition]") {
  const TaskSet<double> tasks = monitor_tasks();
  MotionMonitorSettings s;
  s.divergence_threshold = 9.0;
  s.divergence_time_s = 0.3;
  s.period_s = 0.01;
  MotionMonitor<double> m(tasks, s);
  const double duration = tasks.model(2).mean_duration_s(), a = 0.01 / 0.3;
  Eigen::VectorXd mean(tasks.signals()), var(tasks.signals()), y(tasks.signals());
  CHECK(m.divergence() == 0);
  // On the prior mean, 0.05 of phase ahead of t / T̂: a timing error, no divergence.
  for (int k = 0; k < 50; ++k) {
    const double t = 0.02 * k;
    tasks.prior_at(2, t / duration + 0.05, mean, var);
    m.observe(2, t, duration, mean);
    CHECK(m.divergence() < 1e-6);
  }
  CHECK_FALSE(m.diverged());
  // One prior standard deviation off in every signal, then six: the mean follows the formula,
  // the first nonzero residual starting it, and crosses the threshold only after a while.
  double expected = m.divergence();
  int crossed = -1;
  for (int k = 50; k < 170; ++k) {
    const double t = 0.02 * k, z = t / duration;
    tasks.prior_at(2, z, mean, var);
    y = mean + (k < 70 ? 1.0 : 6.0) * var.cwiseSqrt();
    const double r = best_phase_residual(tasks, 2, z, y);
    expected = expected == 0 ? r : expected + a * (r - expected);
    m.observe(2, t, duration, y);
    CHECK(m.divergence() == Approx(expected).epsilon(1e-9));
    if (crossed < 0 && m.diverged()) crossed = k;
    CHECK(m.diverged() == (m.divergence() > 9.0));
  }
  CAPTURE(crossed, m.divergence());
  CHECK(crossed > 72);  // the weighted mean climbs from the 1σ samples' level
  CHECK(crossed < 170);
  // clear_divergence(): the next residual starts the mean again.
  m.clear_divergence();
  CHECK(m.divergence() == 0);
  tasks.prior_at(1, 0.5, mean, var);
  y = mean + 2.0 * var.cwiseSqrt();
  m.observe(1, 0.5 * duration, duration, y);
  CHECK(m.divergence() == Approx(best_phase_residual(tasks, 1, 0.5, y)).epsilon(1e-9));
}

TEST_CASE("the motion monitor refuses bad settings", "[recognition]") {
  const TaskSet<double> tasks = monitor_tasks();
  const auto make = [&](auto change) {
    MotionMonitorSettings s;
    change(s);
    return MotionMonitor<double>(tasks, s);
  };
  const double inf = std::numeric_limits<double>::infinity(), nan = std::nan("");
  CHECK_THROWS_AS(make([&](MotionMonitorSettings& s) { s.stop_fraction = -0.1; }), Error);
  CHECK_THROWS_AS(make([&](MotionMonitorSettings& s) { s.stop_fraction = inf; }), Error);
  CHECK_THROWS_AS(make([&](MotionMonitorSettings& s) { s.stop_time_s = 0; }), Error);
  CHECK_THROWS_AS(make([&](MotionMonitorSettings& s) { s.divergence_threshold = nan; }), Error);
  CHECK_THROWS_AS(make([&](MotionMonitorSettings& s) { s.divergence_time_s = -1; }), Error);
  CHECK_THROWS_AS(make([&](MotionMonitorSettings& s) { s.period_s = inf; }), Error);
  CHECK_NOTHROW(make([&](MotionMonitorSettings& s) { s.stop_time_s = inf; }));           // never stopped
  CHECK_NOTHROW(make([&](MotionMonitorSettings& s) { s.divergence_threshold = inf; }));  // never diverged
}
