// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the phase variability of a ProMP (the V Vᵀ term of Σ_w) and of the sample
/// spacing of the conditioner.
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/prediction.hpp"
#include "../support/synthetic.hpp"

#include <Eigen/Cholesky>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

using namespace prescient;

namespace phase_test {

/// A smooth 2-signal shape of phase s, with per-demo amplitude a.
Eigen::Vector2d shape(double s, double a) {
  return {(1.0 + a) * std::sin(3.0 * s) + 2.0 * s * s, (1.0 - a) * std::cos(2.5 * s) - s};
}

/// A demonstration of `shape` sampled at `samples` even times over `duration`, performed with
/// the phase s(z) = clamp(z + lead, 0, 1) (lead > 0: ahead of the mean timing).
Demonstration performance(double a, double lead, double duration, int samples) {
  return test::sampled_demo("shape", {"x", "y"}, duration, samples,
                            [&](double z) { return shape(std::clamp(z + lead, 0.0, 1.0), a); });
}

}  // namespace phase_test
using namespace phase_test;

TEST_CASE("the basis slope matches central differences and sums to zero", "[basis]") {
  const NormalisedGaussianBasis<double> b(9, 0.09);
  Eigen::VectorXd phi(9), slope(9);
  const double h = 1e-6;
  for (double z : {0.013, 0.2, 0.5, 0.731, 0.98}) {
    b.evaluate_with_slope(z, phi, slope);
    const Eigen::VectorXd numeric = (b(z + h) - b(z - h)) / (2 * h);
    CAPTURE(z);
    CHECK((phi - b(z)).cwiseAbs().maxCoeff() == 0.0);
    CHECK((slope - numeric).cwiseAbs().maxCoeff() < 1e-6 * numeric.cwiseAbs().maxCoeff());
    CHECK(std::abs(slope.sum()) < 1e-9 * slope.cwiseAbs().maxCoeff());  // d/dz Σ φ = 0
  }
}

TEST_CASE("without phase variability the covariance is exactly Eq. (8) plus the floor", "[learn][phase]") {
  const auto demos = test::correlated_demos(4, 3, 17);
  LearningSettings s;
  s.bases = 8;
  s.phase_sigma = 0.0;
  const auto plain = learn_promp(demos, s);
  CHECK(plain.latent_dimension() == 4);
  Eigen::MatrixXd expected = plain.deviations() * plain.deviations().transpose();
  for (Eigen::Index n = 0; n < 3; ++n) expected.diagonal().segment(n * 8, 8).array() += plain.floor_variance()(n);
  CHECK(plain.weight_covariance() == expected);

  s.phase_sigma = 0.01;
  const auto warped = learn_promp(demos, s);
  REQUIRE(warped.latent_dimension() > 4);
  // The demonstrations' columns and everything else are unchanged: only V Vᵀ is added.
  CHECK(warped.deviations().leftCols(4) == plain.deviations());
  CHECK(warped.mean_weights() == plain.mean_weights());
  CHECK(warped.floor_variance() == plain.floor_variance());
  const Eigen::MatrixXd v = warped.deviations().rightCols(warped.latent_dimension() - 4);
  CHECK((warped.weight_covariance() - plain.weight_covariance() - v * v.transpose()).cwiseAbs().maxCoeff() < 1e-12);
}

TEST_CASE("the phase variability is the covariance of the mean performed with small random time warps",
          "[learn][phase]") {
  // One demonstration: Σ_w = V Vᵀ + F. Cross-check V Vᵀ by Monte Carlo: draw warps δ from the
  // Gaussian process by a Cholesky factor (the model uses an eigen-decomposition), perform the
  // mean at the warped phases, and compare the sample covariance of the performances with the
  // model's trajectory covariance Φ V Vᵀ Φᵀ on phases away from the clamped ends.
  const double sigma = 0.004, length = 0.7;
  LearningSettings s;
  s.bases = 10;
  s.phase_sigma = sigma;
  s.phase_length = length;
  const auto model = learn_promp({performance(0.0, 0.0, 2.0, 400)}, s);
  const int g = 81, draws = 4000;
  Eigen::VectorXd z(g);
  for (int i = 0; i < g; ++i) z(i) = 0.1 + 0.8 * double(i) / double(g - 1);
  Eigen::MatrixXd k(g, g);
  for (int i = 0; i < g; ++i)
    for (int j = 0; j < g; ++j) k(i, j) = sigma * sigma * std::exp(-std::pow(z(i) - z(j), 2) / (2 * length * length));
  k.diagonal().array() += 1e-12 * sigma * sigma;
  const Eigen::MatrixXd root = k.llt().matrixL();
  std::mt19937 rng(3);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd y(2 * g, draws);
  Eigen::VectorXd xi(g);
  for (int r = 0; r < draws; ++r) {
    for (int i = 0; i < g; ++i) xi(i) = normal(rng);
    const Eigen::VectorXd delta = root * xi;
    for (int i = 0; i < g; ++i) {
      const Eigen::VectorXd v = model.mean_at(z(i) + delta(i));
      y(i, r) = v(0);
      y(g + i, r) = v(1);
    }
  }
  const Eigen::MatrixXd centred = y.colwise() - y.rowwise().mean();
  const Eigen::MatrixXd sample = centred * centred.transpose() / double(draws);
  const Eigen::MatrixXd v = model.deviations().rightCols(model.latent_dimension() - 1);
  CHECK(model.deviations().col(0).cwiseAbs().maxCoeff() == 0.0);  // one demo: U = 0
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(2 * g, 20);  // trajectory of the weights at z
  for (int i = 0; i < g; ++i) {
    h.block(i, 0, 1, 10) = model.basis()(z(i)).transpose();
    h.block(g + i, 10, 1, 10) = model.basis()(z(i)).transpose();
  }
  const Eigen::MatrixXd expected = h * v * v.transpose() * h.transpose();
  // Sampling error of a covariance from 4000 draws is about √(2/4000) ≈ 2 %; the
  // linearisation μ(z + δ) ≈ μ(z) + μ'(z) δ adds far less at σ = 0.004.
  CAPTURE((sample - expected).norm() / expected.norm());
  CHECK((sample - expected).norm() < 0.06 * expected.norm());
  // The check is sharp: a 20 % larger σ_δ is far outside it.
  s.phase_sigma = 1.2 * sigma;
  const auto wider = learn_promp({performance(0.0, 0.0, 2.0, 400)}, s);
  const Eigen::MatrixXd vw = wider.deviations().rightCols(wider.latent_dimension() - 1);
  CHECK((sample - h * vw * vw.transpose() * h.transpose()).norm() > 0.3 * expected.norm());
}

TEST_CASE("phase variability lets conditioning explain a lead as timing, not as a new shape", "[learn][phase]") {
  // Demonstrations differ in amplitude only, all with the same timing; the new performance
  // runs 2 % of the duration ahead. Without phase variability the posterior can only change
  // the shape; with it the rest of the motion is predicted several times better.
  std::vector<Demonstration> demos;
  for (double a : {-0.1, -0.03, 0.04, 0.1}) demos.push_back(performance(a, 0.0, 3.0, 300));
  const Demonstration lead = performance(0.02, 0.02, 3.0, 300);
  LearningSettings s;
  s.phase_sigma = 0.0;
  const double plain = test::anchored_rms_after(learn_promp(demos, s), lead, 150);
  s.phase_sigma = 0.01;
  const double warped = test::anchored_rms_after(learn_promp(demos, s), lead, 150);
  CAPTURE(plain, warped);
  CHECK(warped < 0.5 * plain);
  // A performance on the demonstrated timing is predicted as well with it as without.
  const Demonstration on_time = performance(0.02, 0.0, 3.0, 300);
  s.phase_sigma = 0.0;
  const double plain_on_time = test::anchored_rms_after(learn_promp(demos, s), on_time, 150);
  s.phase_sigma = 0.01;
  const double warped_on_time = test::anchored_rms_after(learn_promp(demos, s), on_time, 150);
  CAPTURE(plain_on_time, warped_on_time);
  CHECK(warped_on_time < plain_on_time + 0.1 * plain);
}

TEST_CASE("bad phase variability settings are rejected with a clear error", "[learn][phase][errors]") {
  const auto demos = test::correlated_demos(2, 2, 4);
  using Catch::Contains;
  for (double bad : {-0.01, std::nan(""), std::numeric_limits<double>::infinity()}) {
    LearningSettings s;
    s.phase_sigma = bad;
    CHECK_THROWS_WITH(learn_promp(demos, s), Contains("phase_sigma must be >= 0"));
  }
  for (double bad : {0.0, -1.0, std::nan("")}) {
    LearningSettings s;
    s.phase_length = bad;
    CHECK_THROWS_WITH(learn_promp(demos, s), Contains("phase_length must be > 0"));
  }
  auto p = learn_promp(demos).parameters();
  p.phase_sigma = -1;
  CHECK_THROWS_WITH(ProMP<double>(p), Contains("phase_sigma must be >= 0"));
}

TEST_CASE("with the sample spacing set, the posterior does not depend on the sampling rate", "[conditioning][phase]") {
  // A noisy model, so that the number of samples matters: the same first half of a performance
  // sampled 4 times more densely moves the plain posterior further, but not the spaced one.
  std::vector<Demonstration> demos;
  for (double a : {-0.2, -0.05, 0.1, 0.2}) demos.push_back(performance(a, 0.0, 2.0, 200));
  LearningSettings s;
  s.noise_range = 0.2;
  s.phase_sigma = 0.0;
  const auto model = learn_promp(demos, s);
  const auto predict = [&](int samples, bool spaced) {
    ProMPConditioner<double> c(model);
    if (spaced) REQUIRE(c.set_sample_spacing(0.5 / double(samples)) == Status::ok);
    for (int k = 0; k < samples; ++k) {
      const double z = 0.5 * double(k) / double(samples);
      REQUIRE(c.observe(z, shape(z, 0.35)) == Status::ok);
    }
    Eigen::VectorXd out(2);
    REQUIRE(c.mean_at(0.8, out) == Status::ok);
    return out;
  };
  const double plain_gap = (predict(50, false) - predict(200, false)).norm();
  const double spaced_gap = (predict(50, true) - predict(200, true)).norm();
  CAPTURE(plain_gap, spaced_gap);
  CHECK(plain_gap > 0.02);
  CHECK(spaced_gap < 0.1 * plain_gap);
}

TEST_CASE("the sample spacing scales the noise by the basis width per sample, never below Eq. (11)",
          "[conditioning][phase]") {
  const auto model = learn_promp(test::correlated_demos(3, 2, 9));
  ProMPConditioner<double> c(model);
  const double h = model.basis().width();
  CHECK(c.sample_noise() == model.noise_variance());
  REQUIRE(c.set_sample_spacing(h / 8) == Status::ok);
  CHECK((c.sample_noise() - 8 * model.noise_variance()).cwiseAbs().maxCoeff() < 1e-15);
  REQUIRE(c.set_sample_spacing(3 * h) == Status::ok);  // sparser than a basis width: Σ*_y
  CHECK(c.sample_noise() == model.noise_variance());
  for (double bad : {0.0, -1.0, std::nan("")}) CHECK(c.set_sample_spacing(bad) == Status::invalid_input);
  CHECK(c.sample_noise() == model.noise_variance());
  // observe(z, y) with the spacing is observe(z, y, noise) with the scaled noise.
  ProMPConditioner<double> explicit_noise(model);
  REQUIRE(c.set_sample_spacing(h / 5) == Status::ok);
  c.reset();
  CHECK(c.sample_noise() == 5 * model.noise_variance());  // reset() keeps the spacing
  const Eigen::VectorXd noise = 5 * model.noise_variance();
  Eigen::VectorXd y(2), a(2), b(2);
  for (int k = 0; k < 30; ++k) {
    const double z = 0.02 * k;
    y << std::sin(3 * z), z;
    REQUIRE(c.observe(z, y) == Status::ok);
    REQUIRE(explicit_noise.observe(z, y, noise) == Status::ok);
  }
  REQUIRE(c.mean_at(0.9, a) == Status::ok);
  REQUIRE(explicit_noise.mean_at(0.9, b) == Status::ok);
  CHECK((a - b).cwiseAbs().maxCoeff() < 1e-12);
}
