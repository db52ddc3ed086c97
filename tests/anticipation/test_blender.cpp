// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of policy blending (Eq. (19)–(20)), anticipation times (Eq. (15)–(18)) and
/// velocity matching's helpers.
#include <prescient/anticipation/anticipation.hpp>
#include <prescient/anticipation/blender.hpp>

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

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

TEST_CASE("velocity matching's ramp has the gap's slope at the newest sample and the horizon as its limit", "[anticipation]") {
  const double h = 0.25;
  CHECK(velocity_ramp(0.0, h) == 0.0);
  CHECK(velocity_ramp(-0.3, h) == 0.0);  // never before the newest sample
  CHECK(velocity_ramp(0.3, 0.0) == 0.0);  // off
  CHECK(velocity_ramp(std::nan(""), h) == 0.0);
  const double eps = 1e-7;
  CHECK(velocity_ramp(eps, h) / eps == Approx(1.0).epsilon(1e-6));  // slope 1: the gap's velocity
  CHECK(velocity_ramp(50.0, h) == Approx(h));                         // relaxed: an offset of g · h
  double previous = 0;
  for (int i = 1; i <= 100; ++i) {  // increasing and concave: the added velocity decays
    const double r = velocity_ramp(0.01 * i, h), step = r - previous;
    CHECK(step > 0);
    if (i > 1) CHECK(step < 0.01 * std::exp(-0.01 * (i - 1) / h) + 1e-12);
    previous = r;
  }
  CHECK(velocity_ramp(0.1, h) == Approx(h * (1 - std::exp(-0.1 / h))));
}

TEST_CASE("velocity matching's earlier sample is the one nearest a window before the newest", "[anticipation]") {
  // Arrival order, not time order: 0.90 arrived late.
  const std::vector<double> t = {0.70, 0.80, 0.95, 0.90, 0.98, 1.00};
  const auto time_of = [&](Eigen::Index i) { return t[std::size_t(i)]; };
  const Eigen::Index last = Eigen::Index(t.size()) - 1;
  CHECK(velocity_partner(time_of, 0, last, 1.00, 0.1) == 3);   // 0.90, though stored after 0.95
  CHECK(velocity_partner(time_of, 0, last, 1.00, 0.2) == 1);   // 0.80
  CHECK(velocity_partner(time_of, 0, last, 1.00, 0.3) == 0);   // 0.70
  CHECK(velocity_partner(time_of, 0, last, 1.00, 0.8) == -1);  // none within 0.4 to 1.2 s before
  CHECK(velocity_partner(time_of, 0, last, 1.00, 0.01) == -1);  // none within 5 to 15 ms before
  CHECK(velocity_partner(time_of, 0, 2, 1.00, 0.1) == 2);      // 0.95 when 0.90 is out of range
  CHECK(velocity_partner(time_of, 0, last, 1.00, 0.0) == -1);  // off
  CHECK(velocity_partner(time_of, 0, -1, 1.00, 0.1) == -1);    // nothing stored
}

TEST_CASE("the offset fade's factor is the prior's spread ratio to the power p, capped at 1", "[anticipation]") {
  CHECK(offset_fade_factor(1.0, 4.0, 1.0) == Approx(0.5));              // s ratio 1/2
  CHECK(offset_fade_factor(1.0, 4.0, 0.5) == Approx(std::sqrt(0.5)));
  CHECK(offset_fade_factor(1.0, 16.0, 2.0) == Approx(1.0 / 16.0));
  CHECK(offset_fade_factor(9.0, 4.0, 0.5) == 1.0);                      // the spread grows: no fade
  CHECK(offset_fade_factor(4.0, 4.0, 0.5) == 1.0);
  CHECK(offset_fade_factor(1.0, 4.0, 0.0) == 1.0);                      // off
  CHECK(offset_fade_factor(1.0, 0.0, 0.5) == 1.0);                      // no spread at the newest sample
  CHECK(offset_fade_factor(std::nan(""), 4.0, 0.5) == 1.0);
  CHECK(offset_fade_factor(0.0, 4.0, 0.5) == 0.0);                      // the demonstrations agree exactly
  double previous = 1.0;
  for (int i = 1; i <= 10; ++i) {  // decreasing as the spread shrinks
    const double f = offset_fade_factor(4.0 * (1 - 0.1 * i), 4.0, 0.5);
    CHECK(f <= previous);
    previous = f;
  }
}
