// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the continuation of the demonstrations: the incremental alignment against a
/// full dynamic-time-warping table, a performance of one demonstration, weights, bad input.
#include <prescient/anticipation/continuation.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

using namespace prescient;

namespace continuation_test {
/// Demonstration i of task k reconstructed from its weights at phase z (N values).
inline Eigen::VectorXd demo_at(const ProMP<double>& model, Eigen::Index i, double z) {
  const auto& p = model.parameters();
  const Eigen::Index m = model.bases();
  Eigen::VectorXd phi(m), out(model.signals());
  p.basis.evaluate(z, phi);
  for (Eigen::Index n = 0; n < model.signals(); ++n) out(n) = phi.dot(p.demo_weights.col(i).segment(n * m, m));
  return out;
}

/// The full open-end dynamic-time-warping table of the observations `seen` against demonstration
/// i on a grid of G phases, D(a, j) = c(a, j) + min(D(a−1, j), D(a−1, j−1), D(a, j−1)),
/// D(0, 0) = c(0, 0), with the local cost `local(y, x)`: {the least D of the last row divided by
/// the observations, its phase index}.
template <typename Local>
std::pair<double, Eigen::Index> full_alignment(const std::vector<Eigen::VectorXd>& seen, const ProMP<double>& model,
                                               Eigen::Index i, Eigen::Index G, Local&& local) {
  const auto n = seen.size();
  Eigen::MatrixXd table(Eigen::Index(n), G);
  for (std::size_t a = 0; a < n; ++a)
    for (Eigen::Index j = 0; j < G; ++j) {
      double best = std::numeric_limits<double>::infinity();
      if (a == 0 && j == 0) best = 0;
      if (a > 0) best = std::min(best, table(Eigen::Index(a - 1), j));
      if (a > 0 && j > 0) best = std::min(best, table(Eigen::Index(a - 1), j - 1));
      if (j > 0) best = std::min(best, table(Eigen::Index(a), j - 1));
      table(Eigen::Index(a), j) = local(seen[a], demo_at(model, i, double(j) / double(G - 1))) + best;
    }
  Eigen::Index end = 0;
  const double total = table.row(Eigen::Index(n - 1)).minCoeff(&end);
  return {total / double(n), end};
}

inline TaskSet<double> two_tasks() {
  LearningSettings s;
  s.bases = 12;
  return TaskSet<double>({learn_promp(test::correlated_demos(4, 3, 7), s), learn_promp(test::correlated_demos(5, 3, 8), s)},
                         {"a", "b"});
}
}  // namespace continuation_test
using namespace continuation_test;

TEST_CASE("the incremental alignment equals a full dynamic-time-warping table", "[continuation]") {
  const auto tasks = two_tasks();
  ContinuationSettings cs;
  cs.grid = 41;
  cs.temperature = 0.7;
  DemonstrationContinuation<double> c(tasks, cs);
  const auto& model = tasks.model(1);
  REQUIRE(c.set_task(1) == Status::ok);
  REQUIRE(c.demonstrations() == 5);
  const auto perf = test::correlated_demos(1, 3, 321, 2.0, 3.0, 60)[0];  // a new performance
  const Eigen::Index G = cs.grid, D = model.demonstrations();
  const Eigen::VectorXd inv_var = tasks.inverse_mean_variance(1);
  std::vector<Eigen::VectorXd> seen;
  for (Eigen::Index k = 0; k < perf.samples(); k += 2) {
    const double t = perf.time_s(k) - perf.time_s(0);
    const Eigen::Index before = c.aligned();
    REQUIRE(c.observe(t, perf.values.row(k).transpose()) == Status::ok);
    if (c.aligned() == before) continue;  // closer than the spacing: not aligned
    seen.push_back(perf.values.row(k).transpose());
    std::vector<double> cost(static_cast<std::size_t>(D));
    for (Eigen::Index i = 0; i < D; ++i) {
      const auto [mean, end] = full_alignment(seen, model, i, G, [&](const Eigen::VectorXd& y, const Eigen::VectorXd& x) {
        return (y - x).cwiseAbs2().dot(inv_var);
      });
      cost[std::size_t(i)] = mean;
      CHECK(c.cost(i) == Approx(cost[std::size_t(i)]).epsilon(1e-10));
      CHECK(c.reached_time_s(i) == Approx(double(end) / double(G - 1) * model.durations_s()[std::size_t(i)]));
    }
    // The weights from the costs, by the formula.
    std::vector<double> sorted = cost;
    std::nth_element(sorted.begin(), sorted.begin() + D / 2, sorted.end());
    const double least = *std::min_element(cost.begin(), cost.end()), scale = cs.temperature * sorted[std::size_t(D / 2)];
    double total = 0;
    for (const double ci : cost) total += std::exp(-(ci - least) / scale);
    for (Eigen::Index i = 0; i < D; ++i) CHECK(c.weight(i) == Approx(std::exp(-(cost[std::size_t(i)] - least) / scale) / total));
  }
  CHECK(seen.size() > 10);
}

TEST_CASE("a performance of one demonstration is continued as that demonstration", "[continuation]") {
  const auto tasks = two_tasks();
  ContinuationSettings cs;
  cs.temperature = 1e-3;  // the perfect match alone
  DemonstrationContinuation<double> c(tasks, cs);
  REQUIRE(c.set_task(0) == Status::ok);
  const auto& model = tasks.model(0);
  const Eigen::Index G = cs.grid, pick = 2;
  const double T = model.durations_s()[std::size_t(pick)];
  // Its own samples at the grid's times, up to 40 % of the way.
  const Eigen::Index upto = Eigen::Index(0.4 * double(G - 1));
  for (Eigen::Index j = 0; j <= upto; ++j) {
    const double z = double(j) / double(G - 1);
    REQUIRE(c.observe(z * T, demo_at(model, pick, z)) == Status::ok);
  }
  const double ta = c.newest_time_s();
  CHECK(ta == Approx(double(upto) / double(G - 1) * T));
  CHECK(c.cost(pick) == Approx(0).margin(1e-20));
  CHECK(c.reached_time_s(pick) == Approx(ta));
  CHECK(c.weight(pick) == Approx(1).margin(1e-12));
  double sum = 0;
  for (Eigen::Index i = 0; i < c.demonstrations(); ++i) sum += c.weight(i);
  CHECK(sum == Approx(1).epsilon(1e-12));
  // The rest at its own pace, from where it is: the demonstration's displacement, on and
  // between grid phases, and held at its end.
  Eigen::VectorXd d(3);
  const Eigen::VectorXd here = demo_at(model, pick, ta / T);
  for (const double ahead : {0.0, 0.1, 0.37, 0.8, 1.5 * T}) {
    REQUIRE(c.displacement_at(ta + ahead, d) == Status::ok);
    const double z = std::min(1.0, (ta + ahead) / T);
    const Eigen::VectorXd truth = demo_at(model, pick, z) - here;
    CAPTURE(ahead);
    // Between grid points the table is interpolated linearly: within 1e-3 of the signals' range.
    CHECK((d - truth).cwiseAbs().maxCoeff() < 1e-3 * 3.0);
  }
  REQUIRE(c.displacement_at(ta, d) == Status::ok);
  CHECK(d.cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("the weights favour the demonstrations that match better", "[continuation]") {
  const auto tasks = two_tasks();
  DemonstrationContinuation<double> c(tasks);
  REQUIRE(c.set_task(1) == Status::ok);
  Eigen::VectorXd d(3);
  CHECK(c.displacement_at(0.5, d) == Status::warming_up);
  CHECK(d.isZero());
  CHECK(c.weight(0) == 0);
  const auto perf = test::correlated_demos(1, 3, 99)[0];
  for (Eigen::Index k = 0; k < perf.samples() / 2; ++k)
    REQUIRE(c.observe(perf.time_s(k) - perf.time_s(0), perf.values.row(k).transpose()) == Status::ok);
  double sum = 0;
  for (Eigen::Index i = 0; i < c.demonstrations(); ++i) {
    sum += c.weight(i);
    for (Eigen::Index j = 0; j < c.demonstrations(); ++j)
      if (c.cost(i) < c.cost(j)) CHECK(c.weight(i) > c.weight(j));
  }
  CHECK(sum == Approx(1));
  // d(t) = Σ_i π_i (x_i(s_i + t − t_a) − x_i(s_i)), from the weights and reached times.
  const auto& model = tasks.model(1);
  for (const double ahead : {0.05, 0.5, 2.0, 10.0}) {
    REQUIRE(c.displacement_at(c.newest_time_s() + ahead, d) == Status::ok);
    Eigen::VectorXd truth = Eigen::VectorXd::Zero(3);
    for (Eigen::Index i = 0; i < c.demonstrations(); ++i) {
      const double T = model.durations_s()[std::size_t(i)], s = c.reached_time_s(i);
      truth += c.weight(i) * (demo_at(model, i, std::min(1.0, (s + ahead) / T)) - demo_at(model, i, s / T));
    }
    CAPTURE(ahead);
    CHECK((d - truth).cwiseAbs().maxCoeff() < 1e-3 * 3.0);
  }
  c.reset();
  CHECK(c.aligned() == 0);
  CHECK(c.displacement_at(0.5, d) == Status::warming_up);
}

TEST_CASE("the continuation rejects bad input and settings", "[continuation][errors]") {
  const auto tasks = two_tasks();
  DemonstrationContinuation<double> c(tasks);
  Eigen::VectorXd y = Eigen::VectorXd::Zero(3), wrong = Eigen::VectorXd::Zero(2), d(3);
  CHECK(c.set_task(2) == Status::invalid_input);
  CHECK(c.set_task(-1) == Status::invalid_input);
  REQUIRE(c.set_task(0) == Status::ok);
  CHECK(c.observe(0.0, wrong) == Status::invalid_input);
  CHECK(c.observe(-0.1, y) == Status::invalid_input);
  CHECK(c.observe(std::numeric_limits<double>::quiet_NaN(), y) == Status::invalid_input);
  y(1) = std::numeric_limits<double>::infinity();
  CHECK(c.observe(0.0, y) == Status::invalid_input);
  CHECK(c.aligned() == 0);
  y.setZero();
  REQUIRE(c.observe(0.0, y) == Status::ok);
  REQUIRE(c.observe(0.5, y) == Status::ok);
  REQUIRE(c.aligned() == 2);
  const double cost = c.cost(0), reached = c.reached_time_s(0);
  CHECK(c.observe(0.4, y) == Status::invalid_input);  // before the newest aligned observation
  CHECK(c.observe(0.5 + 1e-6, y) == Status::ok);      // within the spacing: ignored
  CHECK(c.aligned() == 2);
  CHECK(c.cost(0) == cost);
  CHECK(c.reached_time_s(0) == reached);
  CHECK(c.displacement_at(1.0, wrong) == Status::invalid_input);
  CHECK(c.displacement_at(std::numeric_limits<double>::quiet_NaN(), d) == Status::invalid_input);
  ContinuationSettings s;
  s.grid = 1;
  CHECK_THROWS_AS(DemonstrationContinuation<double>(tasks, s), Error);
  s = {};
  s.spacing = 0;
  CHECK_THROWS_AS(DemonstrationContinuation<double>(tasks, s), Error);
  s.spacing = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(DemonstrationContinuation<double>(tasks, s), Error);
  s = {};
  s.temperature = -1;
  CHECK_THROWS_AS(DemonstrationContinuation<double>(tasks, s), Error);
  for (const double kappa : {-0.5, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    s = {};
    s.joint_cost = kappa;
    CHECK_THROWS_WITH(DemonstrationContinuation<double>(tasks, s), Catch::Contains("joint_cost"));
  }
}

TEST_CASE("with per-signal ProMPs each signal is aligned on its own, as a one-signal task", "[continuation]") {
  // A task learned with Coupling::per_signal says its signals vary independently; with
  // joint_cost 0 its continuation aligns and weighs each signal alone. Signal n of the 3-signal
  // task must then behave exactly as the one-signal task learned from signal n alone.
  const auto demos = test::correlated_demos(5, 3, 41);
  LearningSettings s;
  s.bases = 12;
  s.coupling = Coupling::per_signal;
  const TaskSet<double> three({learn_promp(demos, s)}, {"three"});
  ContinuationSettings alone_settings;
  alone_settings.joint_cost = 0;
  DemonstrationContinuation<double> all(three, alone_settings);
  REQUIRE(all.per_signal());
  const auto perf = test::correlated_demos(1, 3, 4242)[0];
  Eigen::VectorXd d3(3), d1(1), y1(1);
  for (Eigen::Index n = 0; n < 3; ++n) {
    std::vector<Demonstration> alone = demos;
    for (auto& d : alone) {
      d.values = Eigen::MatrixXd(d.values.col(n));
      d.names = {d.names[std::size_t(n)]};
    }
    const TaskSet<double> one({learn_promp(alone, s)}, {"one"});
    DemonstrationContinuation<double> single(one, alone_settings);
    all.reset();
    double moved = 0;
    for (Eigen::Index k = 0; k < perf.samples() * 3 / 5; ++k) {
      const double t = perf.time_s(k) - perf.time_s(0);
      y1(0) = perf.values(k, n);
      REQUIRE(all.observe(t, perf.values.row(k).transpose()) == Status::ok);
      REQUIRE(single.observe(t, y1) == Status::ok);
    }
    REQUIRE(all.aligned() == single.aligned());
    for (Eigen::Index i = 0; i < 5; ++i) {
      CAPTURE(n, i);
      CHECK(all.weight(i, n) == Approx(single.weight(i)).margin(1e-12));
      CHECK(all.reached_time_s(i, n) == Approx(single.reached_time_s(i)));
      moved = std::max(moved, std::abs(all.reached_time_s(i, n) - all.reached_time_s(i, (n + 1) % 3)));
    }
    for (const double ahead : {0.2, 1.0}) {
      REQUIRE(all.displacement_at(all.newest_time_s() + ahead, d3) == Status::ok);
      REQUIRE(single.displacement_at(single.newest_time_s() + ahead, d1) == Status::ok);
      CHECK(d3(n) == Approx(d1(0)).margin(1e-9));
    }
    CHECK(moved > 0);  // the signals' alignments differ: they are not one joint alignment
  }
  // Full coupling aligns all signals together: one alignment for every signal.
  s.coupling = Coupling::full;
  const TaskSet<double> joint({learn_promp(demos, s)}, {"joint"});
  DemonstrationContinuation<double> together(joint);
  CHECK_FALSE(together.per_signal());
  for (Eigen::Index k = 0; k < perf.samples() / 2; ++k)
    REQUIRE(together.observe(perf.time_s(k) - perf.time_s(0), perf.values.row(k).transpose()) == Status::ok);
  for (Eigen::Index i = 0; i < 5; ++i) CHECK(together.weight(i, 0) == together.weight(i, 2));
}

TEST_CASE("per-signal alignment adds joint_cost times the mean cost of all signals", "[continuation]") {
  // Signal n's alignment is the full table of (y_n − x_n)² / v̄_n + κ mean_m (y_m − x_m)² / v̄_m,
  // for κ = 1 (the default) and 3; and a signal that does not move at all is placed with the
  // others, where alone (κ = 0) it stays at its demonstrations' start.
  auto demos = test::correlated_demos(4, 3, 43);
  for (auto& d : demos) d.values.col(2).setConstant(1.5);  // signal 2 never moves
  LearningSettings s;
  s.bases = 12;
  s.coupling = Coupling::per_signal;
  const TaskSet<double> tasks({learn_promp(demos, s)}, {"task"});
  const auto& model = tasks.model(0);
  const Eigen::VectorXd inv_var = tasks.inverse_mean_variance(0);
  auto perf = test::correlated_demos(1, 3, 4343)[0];
  perf.values.col(2).setConstant(1.5);
  for (const double kappa : {1.0, 3.0}) {
    ContinuationSettings cs;
    cs.grid = 31;
    cs.joint_cost = kappa;
    DemonstrationContinuation<double> c(tasks, cs);
    std::vector<Eigen::VectorXd> seen;
    for (Eigen::Index k = 0; k < perf.samples() * 2 / 3; k += 3) {
      const Eigen::Index before = c.aligned();
      REQUIRE(c.observe(perf.time_s(k) - perf.time_s(0), perf.values.row(k).transpose()) == Status::ok);
      if (c.aligned() > before) seen.push_back(perf.values.row(k).transpose());
    }
    REQUIRE(seen.size() > 10);
    for (Eigen::Index n = 0; n < 3; ++n)
      for (Eigen::Index i = 0; i < model.demonstrations(); ++i) {
        const auto [mean, end] = full_alignment(seen, model, i, cs.grid, [&](const Eigen::VectorXd& y, const Eigen::VectorXd& x) {
          const Eigen::ArrayXd e = (y - x).array().square() * inv_var.array();
          return e(n) + kappa * e.mean();
        });
        CAPTURE(kappa, n, i);
        CHECK(c.cost(i, n) == Approx(mean).epsilon(1e-10));
        CHECK(c.reached_time_s(i, n) == Approx(double(end) / double(cs.grid - 1) * model.durations_s()[std::size_t(i)]));
      }
  }
  // The still signal: alone it matches every sample equally and stays at the start; with the
  // joint cost it reaches where the moving signals do.
  ContinuationSettings alone, joined;
  alone.joint_cost = 0;
  DemonstrationContinuation<double> a(tasks, alone), b(tasks, joined);
  for (Eigen::Index k = 0; k < perf.samples() * 2 / 3; ++k) {
    const double t = perf.time_s(k) - perf.time_s(0);
    REQUIRE(a.observe(t, perf.values.row(k).transpose()) == Status::ok);
    REQUIRE(b.observe(t, perf.values.row(k).transpose()) == Status::ok);
  }
  long far = 0;
  for (Eigen::Index i = 0; i < model.demonstrations(); ++i) {
    const double T = model.durations_s()[std::size_t(i)], still = b.reached_time_s(i, 2);
    const double m0 = b.reached_time_s(i, 0), m1 = b.reached_time_s(i, 1);
    CAPTURE(i, T, a.reached_time_s(i, 2), still, m0, m1);
    CHECK(a.reached_time_s(i, 2) < 0.1 * T);  // alone: at the start
    CHECK(std::min(std::abs(still - m0), std::abs(still - m1)) < 0.1 * T);  // joined: with a moving signal
    far += std::min(m0, m1) > 0.3 * T;
  }
  CHECK(far >= 2);  // the moving signals got well past the start in most demonstrations
}
