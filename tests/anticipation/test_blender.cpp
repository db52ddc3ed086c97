// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of policy blending (Eq. (19)–(20)) and anticipation times (Eq. (15)–(18)).
#include <prescient/anticipation/anticipation.hpp>
#include <prescient/anticipation/blender.hpp>

#include <catch2/catch.hpp>

using namespace prescient;

TEST_CASE("the blend weight is monotone, continuous and exactly 0 then 1", "[blend]") {
  CHECK(blend_sigmoid(0.0) == 0.0);
  CHECK(blend_sigmoid(1.0) == 1.0);
  CHECK(blend_sigmoid(0.5) == Approx(0.5));
  double prev = 0;
  for (int i = 1; i <= 1000; ++i) {
    const double b = blend_sigmoid(i / 1000.0);
    CHECK(b >= prev);
    CHECK(b - prev < 0.004);  // max slope 3.0: continuous
    prev = b;
  }
  // The shape is Eq. (20)'s, rescaled.
  const double s = 1.0 / (1.0 + std::exp(-12 * (0.25 - 0.5)));
  const double s0 = 1.0 / (1.0 + std::exp(6.0)), s1 = 1.0 / (1.0 + std::exp(-6.0));
  CHECK(blend_sigmoid(0.25) == Approx((s - s0) / (s1 - s0)));
}

TEST_CASE("ramp lengths follow the gap in mm or deg x 1e-1 (Eq. 20)", "[blend]") {
  Eigen::Vector2d per_unit(PolicyBlender<double>::cartesian_m, PolicyBlender<double>::postural_rad);
  PolicyBlender<double> b(per_unit, 1, 1000);
  const Eigen::Vector2d delayed(0.0, 0.0), predicted(0.03, 0.1);  // 30 mm; 0.1 rad = 5.73 deg
  REQUIRE(b.start(1.0, delayed, predicted) == Status::ok);
  CHECK(b.ramp_ticks()(0) == 30);
  CHECK(b.ramp_ticks()(1) == 57);
  Eigen::VectorXd out(2);
  Eigen::Vector2d last(0, 0);
  for (int tick = 1; tick <= 57; ++tick) {
    REQUIRE(b.step(delayed, predicted, out) == Status::ok);
    CHECK((b.weights().array() >= last.array()).all());
    CHECK(out(0) == Approx((1 - b.weights()(0)) * 0 + b.weights()(0) * 0.03));
    last = b.weights();
    if (tick == 30) CHECK(b.weights()(0) == 1.0);
  }
  CHECK(b.settled());
  CHECK(out.isApprox(predicted));
}

TEST_CASE("reversing mid-ramp starts from the current weight: no jump", "[blend]") {
  PolicyBlender<double> b(Eigen::VectorXd::Ones(1), 1, 1000);
  Eigen::VectorXd d(1), p(1), out(1);
  d << 0;
  p << 100;
  REQUIRE(b.start(1.0, d, p) == Status::ok);
  for (int i = 0; i < 50; ++i) REQUIRE(b.step(d, p, out) == Status::ok);
  const double mid = out(0);
  REQUIRE(b.start(0.0, d, p) == Status::ok);
  REQUIRE(b.step(d, p, out) == Status::ok);
  CHECK(std::abs(out(0) - mid) < 1.0);
  for (int i = 0; i < 200; ++i) REQUIRE(b.step(d, p, out) == Status::ok);
  CHECK(out(0) == 0.0);
  CHECK(b.start(0.5, d, p) == Status::invalid_input);
  d << std::nan("");
  CHECK(b.start(1.0, d, p) == Status::invalid_input);
  CHECK_THROWS_WITH(PolicyBlender<double>(Eigen::VectorXd::Zero(1)), Catch::Contains("positive"));
}

TEST_CASE("anticipation times implement Eq. (15)-(18)", "[anticipation]") {
  // Now 10 s, newest sample sent at 9.3 s (tau_f = 0.7), motion started at 8 s, tau_b = 0.6.
  const auto none = anticipation_times(10.0, 9.3, 8.0, 0.6, Compensation::none);
  const auto fwd = anticipation_times(10.0, 9.3, 8.0, 0.6, Compensation::forward);
  const auto rt = anticipation_times(10.0, 9.3, 8.0, 0.6, Compensation::round_trip);
  CHECK(none.conditioning_s == Approx(1.3));  // t* = t − τ_f − t₀
  CHECK(none.reference_s == Approx(1.3));     // Eq. (16)
  CHECK(fwd.reference_s == Approx(2.0));      // Eq. (17): t* + τ_f
  CHECK(rt.reference_s == Approx(2.6));       // Eq. (18): t* + τ_f + τ̂_b
}

TEST_CASE("the buffer of following samples interpolates and saturates", "[anticipation]") {
  ReferenceBuffer<double> buf(1, 11, 0.01);
  Eigen::VectorXd out(1);
  CHECK(buf.at(0.0, out) == Status::not_initialised);
  buf.fill(2.0, [](double t, auto&& col) { col(0) = 3 * t; });
  CHECK(buf.at(2.055, out) == Status::ok);
  CHECK(out(0) == Approx(3 * 2.055));
  CHECK(buf.at(2.2, out) == Status::saturated);
  CHECK(out(0) == Approx(3 * 2.10));
}
