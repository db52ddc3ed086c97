// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Minimal archetypes for each concept, and non-models that must be rejected.
#include <prescient/concepts.hpp>
#include <prescient/promp/basis.hpp>
#include <prescient/promp/conditioner.hpp>

#include <catch2/catch.hpp>

namespace archetype {
using Vector = Eigen::VectorXd;

/// The smallest type that is a PhaseBasis.
struct Basis {
  using Scalar = double;
  using Vector = Eigen::VectorXd;
  [[nodiscard]] Eigen::Index size() const noexcept { return 2; }
  void evaluate(double z, Eigen::Ref<Vector> out) const noexcept { out << 1 - z, z; }
};

/// The smallest type that is a TrajectoryPredictor: a constant trajectory.
struct Predictor {
  using Scalar = double;
  using Vector = Eigen::VectorXd;
  double value = 0;
  [[nodiscard]] Eigen::Index signals() const noexcept { return 1; }
  void reset() noexcept { value = 0; }
  [[nodiscard]] prescient::Status observe(double, const Eigen::Ref<const Vector>& y) noexcept {
    value = y(0);
    return prescient::Status::ok;
  }
  [[nodiscard]] prescient::Status mean_at(double, Eigen::Ref<Vector> out) const noexcept {
    out(0) = value;
    return prescient::Status::ok;
  }
  [[nodiscard]] prescient::Status variance_at(double, Eigen::Ref<Vector> out) const noexcept {
    out(0) = 0;
    return prescient::Status::ok;
  }
};

/// Not a model: its observe() may throw, which would break the real-time contract.
struct ThrowingPredictor : Predictor {
  [[nodiscard]] prescient::Status observe(double, const Eigen::Ref<const Vector>&) { return prescient::Status::ok; }
};
/// Not a model: evaluate() is not noexcept.
struct ThrowingBasis : Basis {
  void evaluate(double, Eigen::Ref<Vector>) const {}
};
}  // namespace archetype

static_assert(prescient::PhaseBasis<archetype::Basis>);
static_assert(prescient::TrajectoryPredictor<archetype::Predictor>);
static_assert(!prescient::TrajectoryPredictor<archetype::ThrowingPredictor>);
static_assert(!prescient::PhaseBasis<archetype::ThrowingBasis>);
static_assert(!prescient::TrajectoryPredictor<prescient::ProMP<double>>);  // a model is not a workspace

namespace concepts_test {
template <prescient::TrajectoryPredictor P>
double predict_constant(P& p) {
  Eigen::VectorXd y(1), out(1);
  y << 4.5;
  if (p.observe(0.1, y) != prescient::Status::ok) return -1;
  if (p.mean_at(0.9, out) != prescient::Status::ok) return -1;
  return out(0);
}
}  // namespace concepts_test
using namespace concepts_test;

TEST_CASE("generic code runs on the archetype", "[concepts]") {
  archetype::Predictor p;
  CHECK(predict_constant(p) == 4.5);
}
