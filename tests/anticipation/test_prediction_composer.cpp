// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the prediction's composition: each part against its formula written out, the
/// identities it must keep (through the newest sample, the observed velocity there), which sources
/// it calls, and bad input.
#include <prescient/anticipation/prediction_composer.hpp>

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

using namespace prescient;
using Vec = Eigen::VectorXd;

namespace {

/// Smooth sources of two signals, with call counters.
struct Sources {
  int means = 0, displacements = 0, variances = 0;
  bool fail_mean = false;
  static Vec m(double t) { return Vec{{std::sin(t) + 0.3 * t, 2.0 - t * t}}; }
  static Vec d(double t) { return Vec{{std::cos(2 * t), 0.5 * t}}; }
  static Vec v(double t) { return Vec{{1.0 / (1.0 + t), 4.0 * std::exp(-0.2 * t)}}; }
  auto mean() {
    return [this](double t, Vec& out) {
      ++means;
      if (fail_mean) return false;
      out = m(t);
      return true;
    };
  }
  auto displacement() {
    return [this](double t, Vec& out) {
      ++displacements;
      out = d(t);
    };
  }
  auto variance() {
    return [this](double t, Vec& out) {
      ++variances;
      out = v(t);
    };
  }
};

/// The class comment's formula, written out for signal n.
double expected(double t, int n, const CompositionSettings& s, double tn, const Vec& yn, double to, const Vec& yo) {
  const auto c = [&](double u) {
    const double a = s.anchor ? yn(n) - Sources::m(tn)(n) : 0.0;
    const double b = s.continuation_weight;
    return (1 - b) * (Sources::m(u)(n) + a) + b * (yn(n) + Sources::d(u)(n) - Sources::d(tn)(n));
  };
  double p = c(t);
  if (s.velocity_horizon_s > 0) {
    const double g = (c(to) - yo(n)) / (tn - to);
    const double lead = t - tn, h = s.velocity_horizon_s;
    p += g * (lead > 0 ? h * (1 - std::exp(-lead / h)) : 0.0);
  }
  double f = 1.0;
  const double var = Sources::v(t)(n), var_n = Sources::v(tn)(n);
  if (s.offset_fade > 0 && var < var_n) f = std::pow(var / var_n, 0.5 * s.offset_fade);
  return Sources::m(t)(n) + f * (p - Sources::m(t)(n));
}

}  // namespace

TEST_CASE("the composed prediction follows its formula, part by part and all together", "[composer]") {
  const double tn = 1.2, to = 0.95;
  const Vec yn{{0.4, 0.1}}, yo{{0.2, 0.3}};
  const CompositionSettings cases[] = {
      {false, 0.0, 0.0, 0.0},   // the posterior mean alone
      {true, 0.0, 0.0, 0.0},    // anchoring
      {false, 1.0, 0.0, 0.0},   // the continuation alone
      {true, 0.4, 0.0, 0.0},    // the blend
      {true, 0.0, 0.25, 0.0},   // velocity matching
      {true, 0.0, 0.0, 0.5},    // the offset fade
      {true, 0.4, 0.25, 0.5},   // the defaults of PrescientPredictor
      {false, 0.7, 2.0, 2.0}};
  for (const auto& s : cases) {
    CAPTURE(s.anchor, s.continuation_weight, s.velocity_horizon_s, s.offset_fade);
    Sources src;
    PredictionComposer<double> c(2, s);
    c.begin(tn, yn, true, src.mean(), src.displacement(), src.variance());
    CHECK(c.match_velocity(to, tn - to, yo, src.mean(), src.displacement()) == (s.velocity_horizon_s > 0));
    Vec out(2);
    for (const double t : {0.5, tn, 1.3, 2.0, 4.0}) {
      CAPTURE(t);
      REQUIRE(c.at(t, src.mean(), src.displacement(), src.variance(), out));
      for (int n = 0; n < 2; ++n) CHECK(out(n) == Approx(expected(t, n, s, tn, yn, to, yo)).margin(1e-12));
    }
    if (s.anchor || s.continuation_weight == 1.0) {  // the prediction passes through the newest sample
      REQUIRE(c.at(tn, src.mean(), src.displacement(), src.variance(), out));
      CHECK((out - yn).norm() < 1e-12);
    }
    // Each source is called only when its part is on.
    CHECK((src.displacements > 0) == (s.continuation_weight > 0));
    CHECK((src.variances > 0) == (s.offset_fade > 0));
    CHECK((src.means > 0));
  }
}

TEST_CASE("velocity matching gives the prediction the observed velocity at the newest sample", "[composer]") {
  // For a posterior mean linear in t: p'(t_n) = m' + g = (y_n − y_o) / (t_n − t_o).
  const auto mean = [](double t, Vec& out) {
    out = Vec{{1.0 + 0.5 * t, -2.0 * t}};
    return true;
  };
  const auto none = [](double, Vec&) {};
  const double tn = 2.0, to = 1.9, eps = 1e-6;
  const Vec yn{{3.0, -1.0}}, yo{{2.7, -0.9}};
  PredictionComposer<double> c(2, {true, 0.0, 0.3, 0.0});
  c.begin(tn, yn, false, mean, none, none);
  REQUIRE(c.match_velocity(to, tn - to, yo, mean, none));
  Vec a(2), b(2);
  REQUIRE(c.at(tn, mean, none, none, a));
  REQUIRE(c.at(tn + eps, mean, none, none, b));
  const Vec observed = (yn - yo) / (tn - to);
  CHECK(((b - a) / eps - observed).norm() < 1e-5);
  CHECK((c.velocity_gap() - (observed - Vec{{0.5, -2.0}})).norm() < 1e-12);
  // Far ahead the offset is g h at most: the model's velocity again.
  REQUIRE(c.at(tn + 10, mean, none, none, a));
  REQUIRE(c.at(tn + 10 + eps, mean, none, none, b));
  CHECK(((b - a) / eps - Vec{{0.5, -2.0}}).norm() < 1e-4);
  // Without an earlier sample (or with velocity matching off) there is no gap.
  c.begin(tn, yn, false, mean, none, none);
  CHECK(c.velocity_gap().norm() == 0.0);
  CHECK_FALSE(c.match_velocity(tn, 0.0, yo, mean, none));
  PredictionComposer<double> off(2, {true, 0.0, 0.0, 0.0});
  off.begin(tn, yn, false, mean, none, none);
  CHECK_FALSE(off.match_velocity(to, tn - to, yo, mean, none));
  CHECK(off.velocity_gap().norm() == 0.0);
}

TEST_CASE("the offset fade scales the departure from the posterior mean by the spread's ratio", "[composer]") {
  const auto mean = [](double, Vec& out) {
    out = Vec{{0.0, 0.0}};
    return true;
  };
  const auto none = [](double, Vec&) {};
  // The variance is 4 at t_n = 0, 1 at t = 1 (s ratio ½) and 9 at t = 2 (the spread grows).
  const auto variance = [](double t, Vec& out) { out = Vec::Constant(2, t == 0 ? 4.0 : t == 1 ? 1.0 : 9.0); };
  const Vec yn{{1.0, -2.0}};
  for (const double p : {0.5, 1.0, 2.0}) {
    PredictionComposer<double> c(2, {true, 0.0, 0.0, p});
    c.begin(0.0, yn, false, mean, none, variance);
    Vec out(2);
    REQUIRE(c.at(0.0, mean, none, variance, out));
    CHECK((out - yn).norm() < 1e-15);  // f = 1 at the newest sample
    REQUIRE(c.at(1.0, mean, none, variance, out));
    CHECK((out - std::pow(0.5, p) * yn).norm() < 1e-12);
    REQUIRE(c.at(2.0, mean, none, variance, out));
    CHECK((out - yn).norm() < 1e-15);  // no fade where the spread grows
  }
}

TEST_CASE("the composer without the continuation, with a failing mean, and with bad settings", "[composer]") {
  Sources src;
  const Vec yn{{0.4, 0.1}};
  PredictionComposer<double> c(2, {true, 0.4, 0.0, 0.0});
  // Begun without the continuation: β does not apply, and d is never asked for.
  c.begin(1.0, yn, false, src.mean(), src.displacement(), src.variance());
  CHECK(c.continuation_weight() == 0.0);
  Vec out(2);
  REQUIRE(c.at(2.0, src.mean(), src.displacement(), src.variance(), out));
  CHECK((out - (Sources::m(2.0) + yn - Sources::m(1.0))).norm() < 1e-12);
  CHECK(src.displacements == 0);
  c.begin(1.0, yn, true, src.mean(), src.displacement(), src.variance());
  CHECK(c.continuation_weight() == 0.4);
  // A mean that fails: no anchor, and at() leaves its output alone.
  src.fail_mean = true;
  c.begin(1.0, yn, true, src.mean(), src.displacement(), src.variance());
  CHECK(c.anchor().norm() == 0.0);
  out = Vec::Constant(2, 7.0);
  CHECK_FALSE(c.at(2.0, src.mean(), src.displacement(), src.variance(), out));
  CHECK(out == Vec::Constant(2, 7.0));
  // Bad settings and sizes are errors at construction.
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(PredictionComposer<double>(0, {}), Error);
  CHECK_THROWS_WITH(PredictionComposer<double>(2, {true, 1.5, 0.0, 0.0}), Catch::Contains("continuation_weight"));
  CHECK_THROWS_AS(PredictionComposer<double>(2, {true, -0.1, 0.0, 0.0}), Error);
  CHECK_THROWS_AS(PredictionComposer<double>(2, {true, nan, 0.0, 0.0}), Error);
  CHECK_THROWS_WITH(PredictionComposer<double>(2, {true, 0.0, -1.0, 0.0}), Catch::Contains("velocity_horizon_s"));
  CHECK_THROWS_AS(PredictionComposer<double>(2, {true, 0.0, inf, 0.0}), Error);
  CHECK_THROWS_WITH(PredictionComposer<double>(2, {true, 0.0, 0.0, nan}), Catch::Contains("offset_fade"));
  CHECK_THROWS_AS(PredictionComposer<double>(2, {true, 0.0, 0.0, -1.0}), Error);
}
