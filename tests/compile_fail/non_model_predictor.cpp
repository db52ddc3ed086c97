// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Must NOT compile: a type whose observe() may throw is passed where a
/// TrajectoryPredictor is required. The build test expects the constraint failure.
#include <prescient/concepts.hpp>

struct ThrowingPredictor {
  using Scalar = double;
  using Vector = Eigen::VectorXd;
  [[nodiscard]] Eigen::Index signals() const noexcept { return 1; }
  void reset() noexcept {}
  prescient::Status observe(double, const Eigen::Ref<const Vector>&) { return prescient::Status::ok; }
  prescient::Status mean_at(double, Eigen::Ref<Vector>) const noexcept { return prescient::Status::ok; }
  prescient::Status variance_at(double, Eigen::Ref<Vector>) const noexcept { return prescient::Status::ok; }
};

template <prescient::TrajectoryPredictor P>
void use(P&) {}

int main() {
  ThrowingPredictor p;
  use(p);
}
