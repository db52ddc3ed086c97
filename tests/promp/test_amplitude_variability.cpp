// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the amplitude variability of a ProMP (the a aᵀ term of Σ_w).
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/prediction.hpp"
#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

using namespace prescient;

namespace amplitude_test {

/// A smooth 2-signal motion of phase z that ends at the origin.
Eigen::Vector2d towards_goal(double z) {
  return {-10.0 * (1.0 - z) * std::cos(2.0 * z), 6.0 * (1.0 - z) * std::sin(3.0 * z) - 4.0 * (1.0 - z) * (1.0 - z)};
}

/// Demonstrations of `towards_goal` performed `1 + scale` times as large about the origin (the
/// shared goal), or, with `from_rest`, of the reversed motion scaled about its shared start; plus
/// a small smooth per-demo wobble so that the demonstrations do not span the scaling exactly.
Demonstration performance(double scale, double wobble, bool from_rest, int samples = 150) {
  return test::sampled_demo("amplitude", {"x", "y"}, 3.0, samples, [&](double z) -> Eigen::Vector2d {
    return (1.0 + scale) * towards_goal(from_rest ? 1.0 - z : z) +
           wobble * Eigen::Vector2d(std::sin(5.0 * z), std::cos(4.0 * z));
  });
}

std::vector<Demonstration> demos(bool from_rest) {
  const double scales[] = {-0.03, 0.01, 0.02, -0.01, 0.0};
  const double wobbles[] = {0.2, -0.1, 0.05, -0.15, 0.1};
  std::vector<Demonstration> out;
  for (int i = 0; i < 5; ++i) out.push_back(performance(scales[i], wobbles[i], from_rest));
  return out;
}

}  // namespace amplitude_test
using namespace amplitude_test;

TEST_CASE("amplitude variability adds the mean scaled about the shared end to the covariance", "[promp][amplitude]") {
  for (const bool from_rest : {false, true}) {
    CAPTURE(from_rest);
    LearningSettings s;
    s.bases = 12;
    const auto plain = learn_promp(demos(from_rest), s);
    s.amplitude_sigma = 0.15;
    const auto with = learn_promp(demos(from_rest), s);
    // The motions towards a goal share their end, the ones from rest their start.
    CHECK(with.amplitude_pivot() == (from_rest ? 0.0 : 1.0));
    CHECK(plain.amplitude_pivot() == with.amplitude_pivot());
    CHECK(with.latent_dimension() == plain.latent_dimension() + 1);
    CHECK(with.mean_weights() == plain.mean_weights());
    // In trajectory space the added covariance is σ_a² (μ(z) − μ(z*)) (μ(z') − μ(z*))ᵀ for every
    // pair of phases and signals, by the prior means alone.
    const Eigen::MatrixXd added = with.weight_covariance() - plain.weight_covariance();
    const Eigen::Vector2d pivot = plain.mean_at(with.amplitude_pivot());
    const Eigen::Index m = plain.bases();
    for (const double z : {0.0, 0.2, 0.55, 0.9}) {
      for (const double zp : {0.1, 0.5, 1.0}) {
        const Eigen::VectorXd phi = plain.basis()(z), phip = plain.basis()(zp);
        const Eigen::Vector2d dz = plain.mean_at(z) - pivot, dzp = plain.mean_at(zp) - pivot;
        for (Eigen::Index n = 0; n < 2; ++n)
          for (Eigen::Index k = 0; k < 2; ++k) {
            const double got = phi.dot(added.block(n * m, k * m, m, m) * phip);
            CHECK(got == Approx(0.15 * 0.15 * dz(n) * dzp(k)).margin(1e-9));
          }
      }
    }
  }
}

TEST_CASE("with per-signal ProMPs the amplitude variability is each signal's own", "[promp][amplitude]") {
  LearningSettings s;
  s.bases = 10;
  s.coupling = Coupling::per_signal;
  const auto plain = learn_promp(demos(false), s);
  s.amplitude_sigma = 0.1;
  const auto with = learn_promp(demos(false), s);
  const Eigen::MatrixXd added = with.weight_covariance() - plain.weight_covariance();
  const Eigen::Index m = plain.bases();
  CHECK(added.block(0, m, m, m).cwiseAbs().maxCoeff() == 0.0);
  CHECK(added.block(m, 0, m, m).cwiseAbs().maxCoeff() == 0.0);
  const Eigen::VectorXd a = with.deviations().col(with.latent_dimension() - 1);
  for (Eigen::Index n = 0; n < 2; ++n)
    CHECK((added.block(n * m, n * m, m, m) - a.segment(n * m, m) * a.segment(n * m, m).transpose())
              .cwiseAbs()
              .maxCoeff() < 1e-12);
}

TEST_CASE("amplitude variability lets conditioning follow a larger performance of the motion", "[promp][amplitude]") {
  // Five demonstrations within ±3 % of one amplitude; the new one is 25 % larger (and 20 %
  // smaller). Seeing its first 30 %, the ProMP with amplitude variability predicts the rest
  // much better than the one without.
  for (const double scale : {0.25, -0.2}) {
    CAPTURE(scale);
    const auto test_demo = performance(scale, 0.0, false);
    const Eigen::Index from = Eigen::Index(0.3 * double(test_demo.samples()));
    LearningSettings s;
    s.bases = 12;
    const double without = test::anchored_rms_after(learn_promp(demos(false), s), test_demo, from);
    s.amplitude_sigma = 0.1;
    const double with = test::anchored_rms_after(learn_promp(demos(false), s), test_demo, from);
    CHECK(with < 0.5 * without);
    // The same demonstrations reversed in time share their start: the pivot is then the start,
    // and the prediction of the reversed larger performance improves as much.
    const auto reversed = performance(scale, 0.0, true);
    s.amplitude_sigma = 0.0;
    const double rev_without = test::anchored_rms_after(learn_promp(demos(true), s), reversed, from);
    s.amplitude_sigma = 0.1;
    const double rev_with = test::anchored_rms_after(learn_promp(demos(true), s), reversed, from);
    CHECK(rev_with < 0.5 * rev_without);
  }
}

TEST_CASE("amplitude variability 0 is the ProMP without it, and bad values are errors", "[promp][amplitude]") {
  LearningSettings s;
  s.bases = 8;
  const auto a = learn_promp(demos(false), s);
  s.amplitude_sigma = 0.0;
  const auto b = learn_promp(demos(false), s);
  CHECK(a.weight_covariance() == b.weight_covariance());
  CHECK(a.latent_dimension() == b.latent_dimension());
  for (const double bad : {-0.1, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    s.amplitude_sigma = bad;
    CHECK_THROWS_WITH(learn_promp(demos(false), s), Catch::Contains("amplitude_sigma must be >= 0"));
    auto p = a.parameters();
    p.amplitude_sigma = bad;
    CHECK_THROWS_WITH(ProMP<double>(p), Catch::Contains("amplitude_sigma must be >= 0"));
  }
}
