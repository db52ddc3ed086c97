// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of motion onset detection and task recognition (Eq. (9)) on separable tasks.
#include <prescient/promp/learn.hpp>
#include <prescient/recognition/recognizer.hpp>

#include "../support/synthetic.hpp"

#include <Eigen/Eigenvalues>
#include <catch2/catch.hpp>
#include <cmath>
#include <random>

using namespace prescient;

namespace recognition_test {
/// Four separable 2-D tasks, 5 training demos each, durations 2–3 s.
inline TaskSet<double> four_tasks() {
  std::vector<ProMP<double>> models;
  std::vector<std::string> names;
  for (int k = 0; k < 4; ++k) {
    models.push_back(learn_promp(test::shape_demos(k, 5, 100 + k, 2.0, 3.0)));
    names.push_back("shape" + std::to_string(k));
  }
  return TaskSet<double>(std::move(models), names);
}
}  // namespace recognition_test
using namespace recognition_test;

TEST_CASE("the task set tabulates each prior exactly at the grid points", "[recognition]") {
  const auto tasks = four_tasks();
  Eigen::VectorXd mean(2), var(2);
  tasks.prior_at(2, 0.3, mean, var);
  const auto dist = tasks.model(2).distribution();
  CHECK(mean.isApprox(dist.mean_at(0.3), 1e-9));
  CHECK(var.isApprox(dist.covariance_at(0.3).diagonal() + tasks.model(2).noise_variance(), 1e-9));
}

namespace recognition_test {
/// 30 demos of 3 signals shaped sin(π t / T); each signal's amplitude is drawn per demo, shared
/// by all three signals (`shared`) or independently per signal.
inline std::vector<Demonstration> amplitude_demos(bool shared) {
  std::mt19937 rng(7);
  std::normal_distribution<double> amp(1.0, 0.3);
  std::vector<Demonstration> out;
  for (int d = 0; d < 30; ++d) {
    Demonstration demo;
    demo.names = {"a", "b", "c"};
    demo.time_s = Eigen::VectorXd::LinSpaced(200, 0.0, 2.0);
    demo.values.resize(200, 3);
    const double a0 = amp(rng), a1 = shared ? a0 : amp(rng), a2 = shared ? a0 : amp(rng);
    for (Eigen::Index k = 0; k < 200; ++k) {
      const double shape = std::sin(M_PI * demo.time_s(k) / 2.0);
      demo.values.row(k) << a0 * shape, 1.0 + 2.0 * a1 * shape, -a2 * shape;
    }
    out.push_back(demo);
  }
  return out;
}
}  // namespace recognition_test

TEST_CASE("the effective number of signals is 1 for signals that move together, N for independent ones", "[recognition]") {
  const TaskSet<double> tasks({learn_promp(amplitude_demos(true)), learn_promp(amplitude_demos(false))}, {"shared", "independent"});
  CHECK(tasks.effective_signals(0) < 1.1);
  CHECK(tasks.effective_signals(1) > 2.4);
  CHECK(tasks.effective_signals(1) <= 3.0);
  // Cross-check against the eigenvalues of the correlation of the covariance averaged over the
  // table's phases: (Σ λ)² / Σ λ².
  for (Eigen::Index k = 0; k < 2; ++k) {
    const auto dist = tasks.model(k).distribution();
    Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(3, 3);
    for (int g = 0; g <= 1000; ++g) {
      Eigen::MatrixXd c = dist.covariance_at(g / 1000.0);
      c.diagonal() += tasks.model(k).noise_variance();
      sum += c;
    }
    const Eigen::VectorXd inv = sum.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::VectorXd l = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(inv.asDiagonal() * sum * inv.asDiagonal()).eigenvalues();
    CHECK(tasks.effective_signals(k) == Approx(l.sum() * l.sum() / l.squaredNorm()).epsilon(1e-9));
  }
}

TEST_CASE("a hypothesis score equals the signal-by-signal sums of its definition, for any number of signals", "[recognition]") {
  // The sums run over blocks of four signals plus a remainder: 2, 4, 7 and 13 signals cover a
  // remainder alone, blocks alone, and both.
  for (const int signals : {2, 4, 7, 13}) {
    const TaskSet<double> tasks({learn_promp(test::correlated_demos(5, signals, 40 + signals)),
                                 learn_promp(test::correlated_demos(5, signals, 80 + signals))},
                                {"a", "b"}, 11);
    std::mt19937 rng(signals);
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::VectorXd mean(signals), var(signals), y(signals);
    for (Eigen::Index k = 0; k < 2; ++k) {
      for (const double z : {0.0, 0.3, 0.37, 0.8, 1.0}) {
        tasks.prior_at(k, z, mean, var);
        for (Eigen::Index n = 0; n < signals; ++n) y(n) = mean(n) + 2.0 * std::sqrt(var(n)) * g(rng);
        double l1 = 0, wl1 = 0, loglik = 0, nsq = 0, msq = 0, r_wl1 = 0, r_loglik = 0;
        for (Eigen::Index n = 0; n < signals; ++n) {
          const double e = y(n) - mean(n);
          l1 -= std::abs(e);
          nsq -= e * e / var(n);
          msq -= e * e * tasks.inverse_mean_variance(k)(n);
          r_wl1 += std::abs(e) / std::sqrt(var(n));
          r_loglik -= 0.5 * (e * e / var(n) + std::log(var(n)));
        }
        // score() adds to its arguments: starting from minus the sums must give zero.
        wl1 = 1.0;
        loglik = -2.0;
        tasks.score(k, z, y, l1, wl1, loglik, nsq, msq);
        CAPTURE(signals, k, z);
        CHECK(std::abs(l1) < 1e-12 * (1 + r_wl1));
        CHECK(std::abs(nsq) < 1e-11 * signals);
        CHECK(std::abs(msq) < 1e-11 * signals);
        // log v and 1/√v are interpolated from their own tables: exact at the grid points (the
        // table has 11), within the interpolation error between them.
        const bool on_grid = std::abs(z * 10 - std::round(z * 10)) < 1e-12;
        const double tol = on_grid ? 1e-10 : 0.02;
        CHECK(wl1 - 1.0 == Approx(r_wl1).epsilon(tol));
        CHECK(loglik + 2.0 == Approx(r_loglik).epsilon(tol).margin(on_grid ? 1e-9 : 0.02 * signals));
        // The time modulation's cheaper sum of msq alone: the same figure.
        double only = 0, full = 0, ignored[4] = {0, 0, 0, 0};
        tasks.score_mean_variance_sq(k, z, y, only);
        tasks.score(k, z, y, ignored[0], ignored[1], ignored[2], ignored[3], full);
        CHECK(only == Approx(full).epsilon(1e-14));
      }
    }
    // Hypothesis scores that keep msq alone agree with those that keep every sum, and say NaN
    // for the sums they do not keep.
    using Scores = HypothesisScores<double>;
    Scores all(tasks, 2), msq_only(tasks, 2, Scores::Sums::mean_variance_sq);
    for (Scores* h : {&all, &msq_only}) {
      REQUIRE(h->set(0, 0, 2.0) == Status::ok);
      REQUIRE(h->set(1, 1, 3.0) == Status::ok);
    }
    for (int i = 0; i < 20; ++i) {
      tasks.prior_at(i % 2, 0.05 * i, mean, var);
      REQUIRE(all.add(0.1 * i, mean + var.cwiseSqrt()) == Status::ok);
      REQUIRE(msq_only.add(0.1 * i, mean + var.cwiseSqrt()) == Status::ok);
    }
    for (std::size_t h = 0; h < 2; ++h) {
      CHECK(msq_only.mean_variance_sq(h) == Approx(all.mean_variance_sq(h)).epsilon(1e-14));
      CHECK(all.mean_variance_sq(h) > 0);
      CHECK(std::isnan(msq_only.l1(h)));
      CHECK(std::isnan(msq_only.loglik(h)));
      CHECK(std::isfinite(all.l1(h)));
    }
  }
}

TEST_CASE("held-out demos of separable tasks are recognised at several speeds", "[recognition]") {
  const auto tasks = four_tasks();
  for (const auto score : {RecognitionSettings::Score::distance, RecognitionSettings::Score::likelihood}) {
    RecognitionSettings s;
    s.score = score;
    TaskRecognizer<double> rec(tasks, s);
    int right = 0, total = 0;
    for (int k = 0; k < 4; ++k) {
      for (const double duration : {1.9, 2.5, 3.2}) {
        const auto demo = test::shape_demos(k, 1, 900 + k, duration, duration)[0];
        rec.reset();
        Status last = Status::warming_up;
        for (Eigen::Index i = 0; i < demo.samples() && demo.time_s(i) <= 1.0 + 1e-9; ++i)
          last = rec.observe(demo.time_s(i), demo.values.row(i).transpose());
        CAPTURE(k, duration, int(score));
        CHECK(last == Status::ok);
        right += rec.result().task == k;
        ++total;
      }
    }
    CHECK(right == total);
  }
}

TEST_CASE("recognition decides early when the margin is clear and waits otherwise", "[recognition]") {
  const auto tasks = four_tasks();
  RecognitionSettings s;
  s.min_time_s = 0.2;
  s.decision_time_s = 1.0;
  s.early_margin = 1e9;  // never early
  TaskRecognizer<double> rec(tasks, s);
  const auto demo = test::shape_demos(3, 1, 5, 2.5, 2.5)[0];
  for (Eigen::Index i = 0; demo.time_s(i) < 0.9; ++i) {
    const Status st = rec.observe(demo.time_s(i), demo.values.row(i).transpose());
    CHECK(st == Status::warming_up);
  }
  rec.decide_now();
  CHECK(rec.result().status == Status::ok);
  CHECK(rec.result().task == 3);
}

TEST_CASE("an observation far outside every task is unknown, and exclusion re-decides", "[recognition]") {
  const auto tasks = four_tasks();
  TaskRecognizer<double> rec(tasks);
  for (int i = 0; i < 100; ++i) static_cast<void>(rec.observe(0.01 * i, Eigen::Vector2d(500.0, -500.0)));
  CHECK(rec.result().status == Status::unknown_task);
  rec.reset();
  const auto demo = test::shape_demos(1, 1, 77, 2.4, 2.4)[0];
  for (Eigen::Index i = 0; demo.time_s(i) <= 1.0; ++i) static_cast<void>(rec.observe(demo.time_s(i), demo.values.row(i).transpose()));
  REQUIRE(rec.result().task == 1);
  REQUIRE(rec.exclude(1) == Status::ok);
  CHECK(rec.result().task != 1);
  CHECK(rec.result().task >= 0);
  for (int k : {0, 2, 3}) REQUIRE(rec.exclude(k) == Status::ok);
  CHECK(rec.result().status == Status::unknown_task);
  CHECK(rec.exclude(9) == Status::invalid_input);
}

TEST_CASE("onset detection back-dates the start of the motion", "[recognition]") {
  MotionOnsetDetector<double> onset(1, 1.0, 3);
  Eigen::VectorXd y(1);
  Status st = Status::warming_up;
  double t = 0;
  for (int k = 0; k < 300 && st != Status::ok; ++k) {
    t = 0.01 * k;
    const double moving = std::max(0.0, t - 1.0);
    y << 5 * moving * moving;  // at rest until 1 s, then accelerating (speed 10 (t − 1))
    st = onset.observe(t, y);
  }
  REQUIRE(st == Status::ok);
  CHECK(t > 1.1);                                             // the trigger needs speed > 1
  CHECK(onset.onset_time_s() == Approx(1.0).margin(0.04));    // but the start is back-dated
  CHECK(onset.observe(t, y) == Status::ok);
  y << std::nan("");
  MotionOnsetDetector<double> other(1, 1.0);
  CHECK(other.observe(0.0, y) == Status::invalid_input);
  CHECK_THROWS_WITH(MotionOnsetDetector<double>(1, 0.0), Catch::Contains("positive"));
}

TEST_CASE("onset detection after a gap of late packets needs one sample, a spike does not confirm", "[recognition]") {
  // At rest until 1 s, then moving at speed 2 (threshold 1). The sender's period is 0.01 s.
  const auto y_at = [](double t) { return Eigen::VectorXd::Constant(1, 2 * std::max(0.0, t - 1.0)); };
  const auto rest_until = [&](MotionOnsetDetector<double>& d, double t_end) {
    for (int k = 0; 0.01 * k <= t_end + 1e-9; ++k) REQUIRE(d.observe(0.01 * k, y_at(0.01 * k)) == Status::warming_up);
  };
  SECTION("in order, 3 samples confirm") {
    MotionOnsetDetector<double> d(1, 1.0, 3);
    rest_until(d, 1.0);
    CHECK(d.observe(1.01, y_at(1.01)) == Status::warming_up);
    CHECK(d.observe(1.02, y_at(1.02)) == Status::warming_up);
    CHECK(d.observe(1.03, y_at(1.03)) == Status::ok);
    CHECK(d.onset_time_s() == Approx(1.0));
  }
  SECTION("the newest sample jumps 0.2 s ahead: confirmed at once") {
    MotionOnsetDetector<double> d(1, 1.0, 3);
    rest_until(d, 1.0);
    CHECK(d.observe(1.2, y_at(1.2)) == Status::ok);  // mean speed 2 over 20 periods
    CHECK(d.onset_time_s() == Approx(1.0));
  }
  SECTION("a gap of only 2 periods is not enough on its own") {
    MotionOnsetDetector<double> d(1, 1.0, 3);
    rest_until(d, 1.0);
    CHECK(d.observe(1.02, y_at(1.02)) == Status::warming_up);
    CHECK(d.observe(1.03, y_at(1.03)) == Status::ok);  // the run spans 3 periods
  }
  SECTION("a one-sample spike in order is rejected") {
    MotionOnsetDetector<double> d(1, 1.0, 3);
    rest_until(d, 0.5);
    CHECK(d.observe(0.51, Eigen::VectorXd::Constant(1, 0.5)) == Status::warming_up);  // up
    CHECK(d.observe(0.52, y_at(0.52)) == Status::warming_up);                         // and back
    for (int k = 53; k < 90; ++k) CHECK(d.observe(0.01 * k, y_at(0.01 * k)) == Status::warming_up);
    CHECK_FALSE(d.started());
  }
  SECTION("a slow drift over a gap is not a motion") {
    MotionOnsetDetector<double> d(1, 1.0, 3);
    rest_until(d, 0.5);
    CHECK(d.observe(1.0, Eigen::VectorXd::Constant(1, 0.2)) == Status::warming_up);  // mean speed 0.4
    CHECK_FALSE(d.started());
  }
}
