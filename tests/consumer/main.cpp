// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A consumer program: learns a ProMP, conditions it, prints nothing, returns 0 on success.
#include <prescient/prescient.hpp>

#include <cmath>

int main() {
  std::vector<prescient::Demonstration> demos;
  for (int i = 0; i < 3; ++i) {
    prescient::Demonstration d;
    d.names = {"x"};
    d.time_s = Eigen::VectorXd::LinSpaced(50, 0.0, 1.0 + 0.1 * i);
    d.values = (d.time_s.array() * (1.0 + 0.1 * i)).sin().matrix();
    demos.push_back(d);
  }
  const auto promp = prescient::learn_promp(demos);
  prescient::ProMPConditioner<double> rt(promp);
  Eigen::VectorXd y(1), out(1);
  y << 0.3;
  if (rt.observe(0.2, y) != prescient::Status::ok) return 1;
  if (rt.mean_at(0.2, out) != prescient::Status::ok) return 2;
  return std::abs(out(0) - 0.3) < 0.05 ? 0 : 3;
}
