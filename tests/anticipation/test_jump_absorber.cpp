// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of jump absorption: the speed bound, the offset's fade, the floor of a signal
/// with no limit, the speed limits from a task set, and bad input.
#include <prescient/anticipation/jump_absorber.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <limits>

using namespace prescient;

namespace {

/// The offset's update of the class comment, written out for one signal.
double next_offset(double o, double change, double v, double dt, double tau, double slow) {
  const double c = v * dt;
  const double cap = std::max(c, (1 - std::exp(-dt / slow)) * std::abs(o));
  const double fade = std::clamp((1 - std::exp(-dt / tau)) * o, -cap, cap);
  return o - fade - (change - std::clamp(change, -c, c));
}

}  // namespace

TEST_CASE("jump absorption bounds the output's speed through a step and fades the offset", "[jump]") {
  // A slow ramp (0.1 per s, under the limit v = 0.5) with a jump of 1 at 1 s; |o| stays within
  // T̄ v = 1.5, so the output moves at most 2 v Δt per tick.
  const double dt = 0.01, v = 0.5, slow = 3.0;
  const auto reference_at = [](double t) { return t < 1.0 ? 0.1 * t : 0.1 * t + 1.0; };
  for (const double tau : {0.1, 0.01}) {
    CAPTURE(tau);
    JumpAbsorber<double> j(Eigen::VectorXd::Constant(1, v), tau, slow);
    Eigen::VectorXd r(1), out(1), prev(1);
    double o = 0;
    long capped = 0;
    for (int k = 0; k <= 800; ++k) {
      const double t = dt * k;
      r(0) = reference_at(t);
      REQUIRE(j.step(t, r, out) == Status::ok);
      if (k > 0) {
        o = next_offset(o, r(0) - reference_at(t - dt), v, dt, tau, slow);
        CHECK(j.offset()(0) == Approx(o).margin(1e-12));  // the update written out
        CHECK(std::abs(out(0) - prev(0)) <= 2 * v * dt + 1e-12);
        capped += std::abs(out(0) - prev(0)) > 1.1 * v * dt;  // faster than the limit: the cap holds it
      }
      CHECK(out(0) == Approx(r(0) + j.offset()(0)).margin(1e-12));
      prev = out;
    }
    CHECK(capped > 100);                          // the jump came out over many ticks
    CHECK(std::abs(j.offset()(0)) < 1e-9);        // 7 s after the jump: faded
    CHECK(out(0) == Approx(r(0)).margin(1e-9));   // and the slow ramp passes unchanged
  }
}

TEST_CASE("jump absorption fades a signal with no limit with the slow time constant", "[jump]") {
  const double slow = 3.0;
  JumpAbsorber<double> j(Eigen::VectorXd::Zero(1), 0.1, slow);
  Eigen::VectorXd r = Eigen::VectorXd::Zero(1), out(1);
  REQUIRE(j.step(0.0, r, out) == Status::ok);
  r(0) = 5.0;
  REQUIRE(j.step(0.01, r, out) == Status::ok);
  CHECK(out(0) == Approx(0.0).margin(1e-12));  // the whole step absorbed
  for (int k = 2; k <= 101; ++k) REQUIRE(j.step(0.01 * k, r, out) == Status::ok);
  // 1 s later the offset has faded as e^(−1/3): the cap (1 − e^(−Δt/T̄)) |o| binds every tick.
  CHECK(-j.offset()(0) == Approx(5.0 * std::exp(-1.0 / slow)).epsilon(1e-9));
}

TEST_CASE("jump absorption off, reset, and bad input", "[jump][errors]") {
  Eigen::VectorXd r(2), out(2);
  r << 1.0, -2.0;
  JumpAbsorber<double> off(Eigen::VectorXd::Constant(2, 0.1), 0.0, 1.0);
  REQUIRE(off.step(0.0, r, out) == Status::ok);
  r << 50.0, 60.0;
  REQUIRE(off.step(0.01, r, out) == Status::ok);
  CHECK(out == r);  // τ = 0: the reference passes unchanged

  JumpAbsorber<double> j(Eigen::VectorXd::Constant(2, 0.1), 0.1, 1.0);
  REQUIRE(j.step(0.0, Eigen::VectorXd::Zero(2), out) == Status::ok);
  REQUIRE(j.step(0.01, r, out) == Status::ok);
  CHECK((j.offset().array() != 0).all());
  j.reset();
  CHECK(j.offset().isZero());
  REQUIRE(j.step(0.02, r, out) == Status::ok);
  CHECK(out == r);  // after reset() the first step starts with no offset
  const Eigen::VectorXd jumped = r + Eigen::VectorXd::Constant(2, 10.0);
  REQUIRE(j.step(0.03, jumped, out) == Status::ok);

  const Eigen::VectorXd before = j.offset();
  REQUIRE((before.array() != 0).all());
  Eigen::VectorXd wrong(3), bad = jumped;
  bad(1) = std::numeric_limits<double>::quiet_NaN();
  CHECK(j.step(0.04, wrong, out) == Status::invalid_input);
  CHECK(j.step(0.04, jumped, wrong) == Status::invalid_input);
  CHECK(j.step(std::nan(""), jumped, out) == Status::invalid_input);
  CHECK(j.step(0.04, bad, out) == Status::invalid_input);
  CHECK(j.offset() == before);  // nothing changed
  REQUIRE(j.step(0.02, jumped, out) == Status::ok);  // a step back in time counts as Δt = 0
  CHECK(j.offset() == before);
  CHECK(out == jumped + before);

  CHECK_THROWS_WITH(JumpAbsorber<double>(Eigen::VectorXd::Constant(1, -1.0), 0.1, 1.0), Catch::Contains("speed limits"));
  CHECK_THROWS_WITH(JumpAbsorber<double>(Eigen::VectorXd::Constant(1, std::nan("")), 0.1, 1.0), Catch::Contains("speed limits"));
  CHECK_THROWS_WITH(JumpAbsorber<double>(Eigen::VectorXd::Ones(1), -0.1, 1.0), Catch::Contains("time constant"));
  CHECK_THROWS_WITH(JumpAbsorber<double>(Eigen::VectorXd::Ones(1), std::numeric_limits<double>::infinity(), 1.0),
                    Catch::Contains("time constant"));
  CHECK_THROWS_WITH(JumpAbsorber<double>(Eigen::VectorXd::Ones(1), 0.1, 0.0), Catch::Contains("slow time constant"));
}

TEST_CASE("jump absorption's speed limits are the fastest the task set's prior means move", "[jump]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(0, 5, 3, 2.0, 3.0)), learn_promp(test::shape_demos(3, 5, 4, 4.0, 5.0))},
                              {"a", "b"});
  const Eigen::VectorXd v = JumpAbsorber<double>::speed_limits(tasks, 2.0);
  REQUIRE(v.size() == tasks.signals());
  // A second method: central differences of each prior mean on a finer grid.
  Eigen::VectorXd peak = Eigen::VectorXd::Zero(tasks.signals());
  for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
    const auto& m = tasks.model(k);
    for (int g = 1; g < 2000; ++g) {
      const double h = 1e-4, z = g / 2000.0;
      peak = peak.cwiseMax(((m.mean_at(z + h) - m.mean_at(z - h)) / (2 * h * m.mean_duration_s())).cwiseAbs());
    }
  }
  for (Eigen::Index n = 0; n < v.size(); ++n) {
    CHECK(v(n) <= 2.0 * peak(n) * (1 + 1e-6));
    CHECK(v(n) >= 2.0 * peak(n) * 0.95);  // a 200-point grid's chord slopes are within 5 % of the peak
  }
}
