// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A recorded demonstration: time-stamped samples of named signals.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

namespace prescient {

/// One recorded demonstration of a task.
///
/// Samples may be unevenly spaced and demonstrations of one task may differ in duration and
/// sample count: learning regresses every sample at its own phase (no resampling).
struct Demonstration {
  std::string source;              ///< Where it came from (file path or label), for messages.
  std::vector<std::string> names;  ///< N signal names.
  Eigen::VectorXd time_s;          ///< T sample times in seconds, strictly increasing.
  Eigen::MatrixXd values;          ///< T × N samples, one row per time.

  [[nodiscard]] Eigen::Index samples() const noexcept { return time_s.size(); }
  [[nodiscard]] Eigen::Index signals() const noexcept { return values.cols(); }
  /// Duration t_last − t_first in seconds.
  [[nodiscard]] double duration_s() const noexcept {
    return time_s.size() > 0 ? time_s(time_s.size() - 1) - time_s(0) : 0.0;
  }
};

/// The demonstrations of one task, with the task's name.
struct Task {
  std::string name;
  std::vector<Demonstration> demonstrations;
};

}  // namespace prescient
