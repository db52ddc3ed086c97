// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Motion retargeting from the operator to the robot: the joint map with initial-posture
/// offsets (Eq. (2)), Cartesian scaling of displacements, and the CoM normalised offset.
#pragma once

#include <prescient/robot/icub.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

namespace prescient {

/// One robot joint as a signed sum of operator joint components.
struct JointMapEntry {
  int robot_joint = 0;
  std::vector<std::pair<int, double>> terms;  ///< (operator component index, sign)
};

/// Eq. (2): q_R = q_R0 + Σ_k s_k (q_H,k − q_H0,k) · unit, for each mapped robot joint, with the
/// initial postures q_R0 and q_H0 taken by start(). `unit` converts the operator's angles (e.g.
/// π/180 for degrees). Unmapped robot joints keep q_R0. Outputs are clamped to the joint limits
/// (documented safe behaviour; saturated() reports it). Allocation-free after construction.
class JointRetargeter {
 public:
  JointRetargeter(const KinematicTree& robot, std::vector<JointMapEntry> map, int operator_components, double unit)
      : robot_(&robot), map_(std::move(map)), components_(operator_components), unit_(unit),
        q_r0_(Eigen::VectorXd::Zero(robot.joints())), q_h0_(Eigen::VectorXd::Zero(operator_components)) {
    for (const auto& e : map_) {
      if (e.robot_joint < 0 || e.robot_joint >= robot.joints()) throw Error("JointRetargeter: robot joint out of range");
      for (const auto& [k, s] : e.terms)
        if (k < 0 || k >= operator_components || !std::isfinite(s))
          throw Error("JointRetargeter: operator component " + std::to_string(k) + " out of range");
    }
    if (!(unit > 0)) throw Error("JointRetargeter: unit must be > 0");
  }

  /// Records the initial postures (Eq. (2)'s q_0R and q_0H).
  [[nodiscard]] Status start(const Eigen::Ref<const Eigen::VectorXd>& q_robot0, const Eigen::Ref<const Eigen::VectorXd>& q_operator0) noexcept {
    if (q_robot0.size() != robot_->joints() || q_operator0.size() != components_ || !q_robot0.allFinite() ||
        !q_operator0.allFinite())
      return Status::invalid_input;
    q_r0_ = q_robot0;
    q_h0_ = q_operator0;
    return Status::ok;
  }

  /// Maps operator joint angles to robot joint positions (Eq. (2)).
  [[nodiscard]] Status map(const Eigen::Ref<const Eigen::VectorXd>& q_operator, Eigen::Ref<Eigen::VectorXd> q_robot) noexcept {
    if (q_operator.size() != components_ || q_robot.size() != robot_->joints() || !q_operator.allFinite())
      return Status::invalid_input;
    q_robot = q_r0_;
    saturated_ = false;
    for (const auto& e : map_) {
      double d = 0;
      for (const auto& [k, s] : e.terms) d += s * (q_operator(k) - q_h0_(k));
      const auto& j = robot_->joint(e.robot_joint);
      const double v = q_r0_(e.robot_joint) + unit_ * d;
      q_robot(e.robot_joint) = std::clamp(v, j.lower_rad, j.upper_rad);
      saturated_ |= q_robot(e.robot_joint) != v;
    }
    return saturated_ ? Status::saturated : Status::ok;
  }
  [[nodiscard]] bool saturated() const noexcept { return saturated_; }

 private:
  const KinematicTree* robot_;
  std::vector<JointMapEntry> map_;
  int components_;
  double unit_;
  Eigen::VectorXd q_r0_, q_h0_;
  bool saturated_ = false;
};

/// The Xsens MVN joint-angle stream (22 joints × x, y, z, degrees, MVN order) mapped to the
/// iCub joints, as published by Penco et al. 2018 (the component → joint → sign table of
/// `../shared/reference/icub-kinematics.md` §8.3): torso_pitch = +(L4L3 + L1T12 + T9T8).z,
/// torso_roll = −(…).x, torso_yaw = −(L5S1 + L4L3 + L1T12 + T9T8).y, neck = (−C1Head.z,
/// +C1Head.x, +C1Head.y), shoulder = (−z, +x, +y), elbow = +z, wrist = (+y, −x, −z) for both arms,
/// hip = (+z, +x, −y), knee = −z, ankle = (−z, +x) for both legs.
inline std::vector<JointMapEntry> xsens_to_icub_map() {
  // MVN joint numbers (1-based) and component c ∈ {x=0, y=1, z=2} → value index 3 (j − 1) + c.
  const auto c = [](int joint, int comp) { return 3 * (joint - 1) + comp; };
  enum { X = 0, Y = 1, Z = 2 };
  enum { L5S1 = 1, L4L3, L1T12, T9T8, T1C7, C1Head, RT4Sh, RSh, REl, RWr, LT4Sh, LSh, LEl, LWr, RHip, RKnee, RAnkle, RBall, LHip, LKnee, LAnkle, LBall };
  using namespace icub;
  std::vector<JointMapEntry> m = {
      {torso_pitch, {{c(L4L3, Z), 1}, {c(L1T12, Z), 1}, {c(T9T8, Z), 1}}},
      {torso_roll, {{c(L4L3, X), -1}, {c(L1T12, X), -1}, {c(T9T8, X), -1}}},
      {torso_yaw, {{c(L5S1, Y), -1}, {c(L4L3, Y), -1}, {c(L1T12, Y), -1}, {c(T9T8, Y), -1}}},
      {neck_pitch, {{c(C1Head, Z), -1}}},
      {neck_roll, {{c(C1Head, X), 1}}},
      {neck_yaw, {{c(C1Head, Y), 1}}},
  };
  for (int side = 0; side < 2; ++side) {
    const int o = side == 0 ? 0 : 7, sh = side == 0 ? RSh : LSh, el = side == 0 ? REl : LEl, wr = side == 0 ? RWr : LWr;
    m.push_back({r_shoulder_pitch + o, {{c(sh, Z), -1}}});
    m.push_back({r_shoulder_roll + o, {{c(sh, X), 1}}});
    m.push_back({r_shoulder_yaw + o, {{c(sh, Y), 1}}});
    m.push_back({r_elbow + o, {{c(el, Z), 1}}});
    m.push_back({r_wrist_prosup + o, {{c(wr, Y), 1}}});
    m.push_back({r_wrist_pitch + o, {{c(wr, X), -1}}});
    m.push_back({r_wrist_yaw + o, {{c(wr, Z), -1}}});
    const int l = side == 0 ? 0 : 6, hip = side == 0 ? RHip : LHip, kn = side == 0 ? RKnee : LKnee, an = side == 0 ? RAnkle : LAnkle;
    m.push_back({r_hip_pitch + l, {{c(hip, Z), 1}}});
    m.push_back({r_hip_roll + l, {{c(hip, X), 1}}});
    m.push_back({r_hip_yaw + l, {{c(hip, Y), -1}}});
    m.push_back({r_knee + l, {{c(kn, Z), -1}}});
    m.push_back({r_ankle_pitch + l, {{c(an, Z), -1}}});
    m.push_back({r_ankle_roll + l, {{c(an, X), 1}}});
  }
  return m;
}

/// Cartesian retargeting of a point: p_R = p_R0 + s (p_H − p_H0) ("the same applies to the
/// Cartesian positions" of Eq. (2)), with the paper's fixed scaling factor s = 0.4 by default.
class CartesianRetargeter {
 public:
  explicit CartesianRetargeter(double scale = 0.4) : scale_(scale) {
    if (!(scale > 0) || !std::isfinite(scale)) throw Error("CartesianRetargeter: scale must be positive");
  }
  void start(const Eigen::Vector3d& robot0, const Eigen::Vector3d& operator0) noexcept { r0_ = robot0, h0_ = operator0; }
  [[nodiscard]] Eigen::Vector3d map(const Eigen::Vector3d& p) const noexcept { return r0_ + scale_ * (p - h0_); }
  [[nodiscard]] double scale() const noexcept { return scale_; }

 private:
  double scale_;
  Eigen::Vector3d r0_ = Eigen::Vector3d::Zero(), h0_ = Eigen::Vector3d::Zero();
};

/// The normalised-offset CoM reconstruction: the operator's CoM ground projection relative to
/// the left foot, projected on the line between the feet, gives o ∈ [0, 1] (0: over the left
/// foot, 1: over the right foot); the robot's CoM is placed at the same o on its own feet line.
/// The orthogonal extension does the same across the line, normalised by the largest forward /
/// backward CoM displacement of operator and robot.
struct ComOffsetRetargeter {
  double operator_max_across_m = 0.12;  ///< operator's largest CoM displacement across the feet line
  double robot_max_across_m = 0.04;     ///< the robot's, inside its support polygon

  /// o and the normalised across-line offset of a ground point c between feet l and r (2-D).
  [[nodiscard]] static std::pair<double, double> offsets(const Eigen::Vector2d& c, const Eigen::Vector2d& l,
                                                         const Eigen::Vector2d& r, double max_across) noexcept {
    const Eigen::Vector2d d = r - l;
    const double len2 = d.squaredNorm();
    if (!(len2 > 0)) return {0.5, 0.0};
    const double o = (c - l).dot(d) / len2;
    const Eigen::Vector2d n(-d.y(), d.x());
    const double across = (c - l).dot(n) / std::sqrt(len2) / max_across;
    return {o, across};
  }

  /// The robot CoM ground projection for an operator CoM projection and both pairs of feet.
  [[nodiscard]] Eigen::Vector2d map(const Eigen::Vector2d& c_h, const Eigen::Vector2d& l_h, const Eigen::Vector2d& r_h,
                                    const Eigen::Vector2d& l_r, const Eigen::Vector2d& r_r) const noexcept {
    auto [o, across] = offsets(c_h, l_h, r_h, operator_max_across_m);
    o = std::clamp(o, 0.0, 1.0);
    across = std::clamp(across, -1.0, 1.0);
    const Eigen::Vector2d d = r_r - l_r;
    const Eigen::Vector2d n = Eigen::Vector2d(-d.y(), d.x()).normalized();
    return l_r + o * d + across * robot_max_across_m * n;
  }
};

}  // namespace prescient
