// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief What the README's C++ snippets take as given, so that tests/readme/snippets.cmake can
/// compile them as written: the packets that arrived, the robot's time, a task set, a caller's
/// blender and the QP's matrices. Declarations only: the snippets are compiled, never run.
#pragma once

#include <prescient/prescient.hpp>

#include <memory>
#include <vector>

namespace readme {

extern const std::vector<prescient::Packet<double>> arrived;
extern const double now_s;
extern const prescient::TaskSet<double> tasks;

/// A caller's model of prescient::Blender, as the README's MyBlender.
struct MyBlender : prescient::PolicyBlender<double> {
  explicit MyBlender(Eigen::Index signals) : PolicyBlender(Eigen::VectorXd::Ones(signals)) {}
};

extern const Eigen::VectorXd qdot_min, qdot_max, lower, upper, feet_velocity, hand_velocity, waist_velocity;
extern const Eigen::MatrixXd N, J_com_xy, J_feet, J_hand, J_waist_z;
extern Eigen::VectorXd nu;

}  // namespace readme
