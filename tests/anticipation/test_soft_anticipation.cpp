// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of soft anticipation: the mixture displacement against its formula recomputed
/// from the scores, the weights, ruled-out tasks, and bad input.
#include <prescient/anticipation/soft_anticipation.hpp>

#include "../support/shape_tasks.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

using namespace prescient;

namespace {

TaskSet<double> three_shapes() { return test::shape_tasks(3, 60, 3); }

/// d recomputed from the scores, as the class comment writes it.
Eigen::VectorXd expected(const TaskSet<double>& tasks, const HypothesisScores<double>& sc, double tau, int ruled_out,
                         double t_ref, double t_new, std::vector<double>& p) {
  const auto K = std::size_t(tasks.tasks());
  std::vector<double> best(K, -std::numeric_limits<double>::infinity()), dur(K, 0.0);
  for (std::size_t h = 0; h < sc.size(); ++h) {
    const auto k = std::size_t(sc.task(h));
    if (int(k) == ruled_out || sc.loglik(h) <= best[k]) continue;
    best[k] = sc.loglik(h);
    dur[k] = sc.duration_s(h);
  }
  const double mx = *std::max_element(best.begin(), best.end());
  double z = 0;
  p.assign(K, 0.0);
  for (std::size_t k = 0; k < K; ++k) z += p[k] = std::isfinite(best[k]) ? std::exp(tau * (best[k] - mx)) : 0.0;
  Eigen::VectorXd d = Eigen::VectorXd::Zero(tasks.signals()), a(tasks.signals()), b(tasks.signals());
  for (std::size_t k = 0; k < K; ++k) {
    p[k] /= z;
    if (p[k] <= 1e-4) continue;
    tasks.prior_mean_at(Eigen::Index(k), t_ref / dur[k], a);
    tasks.prior_mean_at(Eigen::Index(k), t_new / dur[k], b);
    d += p[k] * (a - b);
  }
  return d;
}

}  // namespace

TEST_CASE("soft anticipation mixes the tasks' displacements by their posterior", "[soft]") {
  const TaskSet<double> tasks = three_shapes();
  // Hypotheses: every task at three durations; a performance of task 1 at 2.6 s.
  HypothesisScores<double> sc(tasks, 9);
  for (std::size_t h = 0; h < 9; ++h) REQUIRE(sc.set(h, Eigen::Index(h / 3), 2.2 + 0.4 * double(h % 3)) == Status::ok);
  const auto demo = test::shape_demos(1, 1, 99, 2.6, 2.6, 3)[0];
  for (const double tau : {1.0, 0.05, 0.002}) {
    CAPTURE(tau);
    SoftAnticipation<double> soft(tasks, tau);
    sc.reset();
    Eigen::VectorXd d(3);
    CHECK_FALSE(soft.displacement(sc, [](Eigen::Index) { return false; }, 1.0, 0.5, d));  // nothing scored yet
    for (Eigen::Index k = 0; k < demo.samples() / 3; ++k)
      REQUIRE(sc.add(demo.time_s(k) - demo.time_s(0), demo.values.row(k).transpose()) == Status::ok);
    std::vector<double> p;
    for (const int ruled_out : {-1, 1}) {
      CAPTURE(ruled_out);
      const auto out = [&](Eigen::Index k) { return k == ruled_out; };
      REQUIRE(soft.displacement(sc, out, 1.4, 0.9, d));
      const Eigen::VectorXd e = expected(tasks, sc, tau, ruled_out, 1.4, 0.9, p);
      CHECK((d - e).norm() <= 1e-12 * (1 + e.norm()));
      double sum = 0;
      for (std::size_t k = 0; k < 3; ++k) {
        CHECK(soft.weights()[k] == Approx(p[k]).margin(1e-15));
        sum += soft.weights()[k];
      }
      CHECK(sum == Approx(1.0));
      if (ruled_out >= 0) CHECK(soft.weights()[std::size_t(ruled_out)] == 0.0);
      if (ruled_out < 0 && tau == 1.0) CHECK(soft.weights()[1] > 0.99);  // the performed task
    }
    // No displacement over no time.
    REQUIRE(soft.displacement(sc, [](Eigen::Index) { return false; }, 0.9, 0.9, d));
    CHECK(d.norm() < 1e-12);  // (to rounding: fused multiply-adds need not cancel exactly)
    // Every task ruled out, and a wrongly sized output.
    CHECK_FALSE(soft.displacement(sc, [](Eigen::Index) { return true; }, 1.4, 0.9, d));
    Eigen::VectorXd wrong(2);
    CHECK_FALSE(soft.displacement(sc, [](Eigen::Index) { return false; }, 1.4, 0.9, wrong));
  }
  CHECK_THROWS_AS(SoftAnticipation<double>(tasks, 0.0), Error);
  CHECK_THROWS_WITH(SoftAnticipation<double>(tasks, std::numeric_limits<double>::infinity()), Catch::Contains("temperature"));
}
