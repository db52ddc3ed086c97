// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the normalised Gaussian basis (Eq. (5)).
#include <prescient/promp/basis.hpp>

#include <catch2/catch.hpp>
#include <cmath>

using prescient::NormalisedGaussianBasis;

TEST_CASE("basis is a partition of unity with its documented centres and width", "[basis]") {
  const NormalisedGaussianBasis<double> b(11);
  CHECK(b.width() == Approx(0.1));
  CHECK(b.center(0) == 0.0);
  CHECK(b.center(10) == Approx(1.0));
  for (double z = 0.0; z <= 1.0; z += 0.013) {
    const auto phi = b(z);
    CAPTURE(z);
    CHECK(phi.sum() == Approx(1.0).epsilon(1e-14));
    CHECK(phi.minCoeff() > 0.0);
  }
  // Unnormalised values follow exp(−d²/(2h²)): the ratio of two neighbours at a centre.
  const auto phi = b(0.5);
  CHECK(phi(4) / phi(5) == Approx(std::exp(-0.5)).epsilon(1e-12));
  CHECK(phi(3) / phi(5) == Approx(std::exp(-2.0)).epsilon(1e-12));
}

TEST_CASE("basis is mirror-symmetric and clamps the phase", "[basis]") {
  const NormalisedGaussianBasis<double, 8> b(8, 0.2);
  for (double z = 0.0; z <= 1.0; z += 0.05) {
    const auto p = b(z), q = b(1.0 - z);
    for (int j = 0; j < 8; ++j) CHECK(p(j) == Approx(q(7 - j)).margin(1e-14));
  }
  CHECK(b(-3.0).isApprox(b(0.0)));
  CHECK(b(7.0).isApprox(b(1.0)));
  CHECK(b(std::nan("")).isApprox(b(0.0)));
}

TEST_CASE("a very narrow basis stays finite and normalised", "[basis]") {
  const NormalisedGaussianBasis<double> b(50, 1e-4);
  for (double z : {0.0, 0.01, 0.0101, 0.5, 0.777, 1.0}) {
    const auto phi = b(z);
    CAPTURE(z);
    CHECK(std::isfinite(phi.sum()));
    CHECK(phi.sum() == Approx(1.0));
  }
}

TEST_CASE("bad basis settings are rejected", "[basis]") {
  CHECK_THROWS_WITH(NormalisedGaussianBasis<double>(1), Catch::Contains("at least 2"));
  CHECK_THROWS_WITH((NormalisedGaussianBasis<double, 5>(6)), Catch::Contains("compile-time size"));
  CHECK_THROWS_WITH(NormalisedGaussianBasis<double>(5, std::nan("")), Catch::Contains("not finite"));
  CHECK(NormalisedGaussianBasis<double>(5, -1.0).width() == Approx(0.25));
}
