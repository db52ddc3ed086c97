// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A kinematic iCub (v2.5): 32 revolute joints on a floating base, link masses, task
/// frames, limits and the sole rectangles, as data on top of KinematicTree.
///
/// The numbers are facts taken from the public iCub description, as tabulated in the project's
/// reference note (`../shared/reference/icub-kinematics.md`):
///  * joint axes and points at q = 0, joint limits: §3.1, from `robotology/icub-models`
///    `iCub/robots/iCubGazeboV2_5/model.urdf` @ dca8c618c264be70ce285bad38040411725e3551
///    (CC-BY-SA-4.0 model; numbers used as facts, with this attribution);
///  * masses and centres of mass: the per-segment sums of §3.4 (derived from the same URDF,
///    33.0617 kg in all), each attached to the most distal joint of its group;
///  * task frames: §3.3 (palm frames `*_hand_dh_frame`, soles `*_sole`, head);
///  * sole rectangle: §4.1 (the URDF foot collision box in sole coordinates);
///  * velocity limits: §6 (1 rad/s for the torso, 2 rad/s elsewhere, as in IIT's retargeting IK).
/// Frames are the iCub root frame at q = 0: x backward, y to the robot's right, z up (metres).
#pragma once

#include <prescient/robot/kinematic_tree.hpp>

#include <array>
#include <cmath>

namespace prescient::icub {

/// Joint indices (the order of §3.1).
enum Joint : int {
  torso_pitch, torso_roll, torso_yaw, neck_pitch, neck_roll, neck_yaw,
  r_shoulder_pitch, r_shoulder_roll, r_shoulder_yaw, r_elbow, r_wrist_prosup, r_wrist_pitch, r_wrist_yaw,
  l_shoulder_pitch, l_shoulder_roll, l_shoulder_yaw, l_elbow, l_wrist_prosup, l_wrist_pitch, l_wrist_yaw,
  r_hip_pitch, r_hip_roll, r_hip_yaw, r_knee, r_ankle_pitch, r_ankle_roll,
  l_hip_pitch, l_hip_roll, l_hip_yaw, l_knee, l_ankle_pitch, l_ankle_roll,
  joint_count
};

/// Task frame indices in the model built by model().
enum Frame : int { root, right_hand, left_hand, right_sole, left_sole, head, chest, frame_count };

inline constexpr double deg = M_PI / 180.0;

/// The 32-joint iCub v2.5 kinematic and mass model.
inline KinematicTree model() {
  struct Row {
    const char* name;
    int parent;
    double px, py, pz, ax, ay, az, lo, hi;
  };
  // name, parent joint, point on axis (root, q = 0), unit axis, limits [deg]   (§3.1)
  static constexpr Row rows[joint_count] = {
      {"torso_pitch", -1, +0.00000, +0.02705, +0.00000, +0.00000, -1.00000, +0.00000, -20.0, 70.0},
      {"torso_roll", 0, +0.05734, +0.00000, +0.03200, +1.00000, +0.00000, +0.00000, -30.0, 30.0},
      {"torso_yaw", 1, -0.00550, +0.00000, +0.08200, +0.00000, +0.00000, -1.00000, -50.0, 50.0},
      {"neck_pitch", 2, -0.01081, +0.01430, +0.25480, +0.00000, +1.00000, +0.00000, -40.0, 22.0},
      {"neck_roll", 3, -0.03161, +0.00000, +0.26430, -1.00000, +0.00000, +0.00000, -20.0, 20.0},
      {"neck_yaw", 4, -0.01081, +0.00000, +0.24195, +0.00000, +0.00000, +1.00000, -50.0, 50.0},
      {"r_shoulder_pitch", 2, -0.01347, +0.12002, +0.17480, +0.25882, -0.96593, +0.00000, -95.5, 10.0},
      {"r_shoulder_roll", 6, -0.02198, +0.10635, +0.17480, +0.96593, +0.25882, +0.00000, 0.0, 160.8},
      {"r_shoulder_yaw", 7, -0.01062, +0.10939, +0.15171, +0.00000, +0.00000, +1.00000, -37.0, 80.0},
      {"r_elbow", 8, -0.02562, +0.08689, +0.01574, +0.00000, +1.00000, +0.00000, 15.0, 106.0},
      {"r_wrist_prosup", 9, -0.01062, +0.10939, -0.02006, +0.00000, +0.00000, +1.00000, -60.0, 60.0},
      {"r_wrist_pitch", 10, -0.00817, +0.10940, -0.12656, -1.00000, +0.00000, +0.00000, -80.0, 25.0},
      {"r_wrist_yaw", 11, -0.01062, +0.08990, -0.12656, +0.00000, -1.00000, +0.00000, -20.0, 25.0},
      {"l_shoulder_pitch", 2, -0.01347, -0.12002, +0.17480, -0.25882, -0.96593, +0.00000, -95.5, 10.0},
      {"l_shoulder_roll", 13, -0.02199, -0.10635, +0.17480, -0.96593, +0.25882, +0.00000, 0.0, 160.8},
      {"l_shoulder_yaw", 14, -0.01062, -0.10939, +0.15175, +0.00000, +0.00000, -1.00000, -37.0, 80.0},
      {"l_elbow", 15, -0.02562, -0.07539, +0.01574, +0.00000, +1.00000, +0.00000, 15.0, 106.0},
      {"l_wrist_prosup", 16, -0.01062, -0.10939, -0.02006, +0.00000, +0.00000, -1.00000, -60.0, 60.0},
      {"l_wrist_pitch", 17, -0.00847, -0.10940, -0.12656, +1.00000, +0.00000, +0.00000, -80.0, 25.0},
      {"l_wrist_yaw", 18, -0.01092, -0.08990, -0.12656, +0.00000, -1.00000, +0.00000, -20.0, 25.0},
      {"r_hip_pitch", -1, +0.00645, +0.02600, -0.11991, +0.00000, +1.00000, +0.00000, -45.0, 134.0},
      {"r_hip_roll", 20, +0.00645, +0.07010, -0.11991, +1.00000, +0.00000, +0.00000, -20.0, 120.0},
      {"r_hip_yaw", 21, +0.00739, +0.07009, -0.20861, +0.00000, +0.00000, -1.00000, -80.0, 80.0},
      {"r_knee", 22, +0.00739, +0.07009, -0.35444, +0.00000, +1.00000, +0.00000, -124.0, 4.0},
      {"r_ankle_pitch", 23, +0.00739, +0.07009, -0.55494, +0.00000, -1.00000, +0.00000, -35.0, 35.0},
      {"r_ankle_roll", 24, +0.00739, +0.07009, -0.55494, +1.00000, +0.00000, +0.00000, -25.0, 25.0},
      {"l_hip_pitch", -1, +0.00645, -0.02600, -0.11991, +0.00000, +1.00000, +0.00000, -45.0, 134.0},
      {"l_hip_roll", 26, +0.00645, -0.07010, -0.11991, -1.00000, +0.00000, +0.00000, -20.0, 120.0},
      {"l_hip_yaw", 27, +0.00728, -0.07018, -0.20861, +0.00000, +0.00000, +1.00000, -80.0, 80.0},
      {"l_knee", 28, +0.00728, -0.07018, -0.35444, +0.00000, +1.00000, +0.00000, -124.0, 4.0},
      {"l_ankle_pitch", 29, +0.00728, -0.07018, -0.55494, +0.00000, -1.00000, +0.00000, -35.0, 35.0},
      {"l_ankle_roll", 30, +0.00728, -0.07018, -0.55494, -1.00000, +0.00000, +0.00000, -25.0, 25.0},
  };
  std::vector<JointSpec> joints;
  for (const auto& r : rows) {
    JointSpec j;
    j.name = r.name;
    j.parent = r.parent;
    j.point = Eigen::Vector3d(r.px, r.py, r.pz);
    j.axis = Eigen::Vector3d(r.ax, r.ay, r.az).normalized();
    j.lower_rad = r.lo * deg;
    j.upper_rad = r.hi * deg;
    j.velocity_rad_s = (j.parent <= 1 && std::string(r.name).rfind("torso", 0) == 0) ? 1.0 : 2.0;
    joints.push_back(j);
  }
  // §3.4 segments: mass [kg] and CoM (root, q = 0), on the most distal joint of the group.
  const std::vector<BodySpec> bodies = {
      {"pelvis", -1, 5.0914, {+0.0249, +0.0001, -0.0441}},
      {"lower_torso", torso_roll, 1.0971, {+0.0004, +0.0000, +0.0443}},
      {"chest", torso_yaw, 7.6380, {+0.0417, -0.0002, +0.1551}},
      {"neck_head", neck_yaw, 1.8098, {-0.0042, +0.0005, +0.3434}},
      {"r_upper_arm", r_shoulder_yaw, 1.4573, {-0.0145, +0.1102, +0.1035}},
      {"r_forearm", r_wrist_pitch, 0.9389, {-0.0096, +0.1081, -0.0428}},
      {"r_hand", r_wrist_yaw, 0.2483, {-0.0158, +0.0955, -0.1949}},
      {"l_upper_arm", l_shoulder_yaw, 1.4590, {-0.0145, -0.1102, +0.1034}},
      {"l_forearm", l_wrist_pitch, 0.9403, {-0.0096, -0.1078, -0.0428}},
      {"l_hand", l_wrist_yaw, 0.2478, {-0.0160, -0.0955, -0.1950}},
      {"r_thigh", r_hip_yaw, 3.2629, {+0.0054, +0.0684, -0.2215}},
      {"r_shank", r_knee, 1.4720, {+0.0062, +0.0736, -0.4432}},
      {"r_foot", r_ankle_roll, 1.3283, {-0.0093, +0.0721, -0.5797}},
      {"l_thigh", l_hip_yaw, 3.2703, {+0.0054, -0.0685, -0.2215}},
      {"l_shank", l_knee, 1.4724, {+0.0063, -0.0737, -0.4430}},
      {"l_foot", l_ankle_roll, 1.3279, {-0.0094, -0.0722, -0.5797}},
  };
  Eigen::Matrix3d sole_r;
  sole_r << -1, 0, 0, 0, -1, 0, 0, 0, 1;  // x forward, y left, z up
  const std::vector<FrameSpec> frames = {
      {"root_link", -1, {0, 0, 0}, Eigen::Matrix3d::Identity()},
      {"r_hand_dh_frame", r_wrist_yaw, {-0.00893, +0.08434, -0.18579}, Eigen::Matrix3d::Identity()},
      {"l_hand_dh_frame", l_wrist_yaw, {-0.00923, -0.08434, -0.18579}, Eigen::Matrix3d::Identity()},
      {"r_sole", r_ankle_roll, {+0.00739, +0.07009, -0.61944}, sole_r},
      {"l_sole", l_ankle_roll, {+0.00728, -0.07018, -0.61944}, sole_r},
      {"head", neck_yaw, {-0.01081, +0.00000, +0.24195}, Eigen::Matrix3d::Identity()},
      {"chest", torso_yaw, {-0.00550, +0.00000, +0.08200}, Eigen::Matrix3d::Identity()},
  };
  return KinematicTree(std::move(joints), bodies, frames);
}

/// The sole rectangle in sole coordinates (x forward, y left), §4.1: x ∈ [x_min, x_max],
/// y ∈ [y_min, y_max]; the left foot mirrors y.
struct SoleRectangle {
  double x_min = -0.0535, x_max = 0.1065, y_min = -0.041, y_max = 0.031;
};

/// A standing posture with bent knees (flat feet: hip + knee − ankle pitch = 0) and the arms in
/// front, inside every joint limit.
inline Eigen::VectorXd standing_posture() {
  Eigen::VectorXd q = Eigen::VectorXd::Zero(joint_count);
  for (int s : {0, 7}) {  // arms (right, left)
    q(r_shoulder_pitch + s) = -30 * deg;
    q(r_shoulder_roll + s) = 25 * deg;
    q(r_elbow + s) = 50 * deg;
  }
  for (int s : {0, 6}) {  // legs
    q(r_hip_pitch + s) = 20 * deg;
    q(r_knee + s) = -40 * deg;
    q(r_ankle_pitch + s) = -20 * deg;
  }
  return q;
}

}  // namespace prescient::icub
