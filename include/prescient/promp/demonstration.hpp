// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A recorded demonstration: time-stamped samples of named signals.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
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
  /// The sample at `t_since_start` seconds after the first one, linearly interpolated between
  /// the recorded samples and held at the first and last (how an operator's recorded motion is
  /// replayed at a control rate). Throws Error if `out` does not have signals() entries, if the
  /// time is not finite or if there is no sample.
  void value_at(double t_since_start, Eigen::Ref<Eigen::VectorXd> out) const {
    if (out.size() != signals()) throw Error("value_at: the output needs " + std::to_string(signals()) + " entries");
    if (!std::isfinite(t_since_start)) throw Error("value_at: the time is not finite");
    if (samples() == 0) throw Error("value_at: the demonstration has no sample");
    const double t = time_s(0) + t_since_start;
    const Eigen::Index last = samples() - 1;
    if (!(t > time_s(0))) {
      out = values.row(0).transpose();
      return;
    }
    if (t >= time_s(last)) {
      out = values.row(last).transpose();
      return;
    }
    const Eigen::Index i = Eigen::Index(std::upper_bound(time_s.data(), time_s.data() + samples(), t) - time_s.data()) - 1;
    const double a = (t - time_s(i)) / (time_s(i + 1) - time_s(i));
    out = ((1 - a) * values.row(i) + a * values.row(i + 1)).transpose();
  }
};

/// The demonstrations of one task, with the task's name.
struct Task {
  std::string name;
  std::vector<Demonstration> demonstrations;
};

}  // namespace prescient
