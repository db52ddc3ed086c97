// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Motion retargeting from the operator to the robot: the joint map with initial-posture
/// offsets (Eq. (2)), Cartesian scaling of displacements, and the CoM normalised offset.
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/robot/icub.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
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
/// (documented safe behaviour; map() returns saturated and saturated() reports it). A Retargeter:
/// operator_size() is the operator's component count, robot_size() the robot's joint count.
/// The joint limits are copied at construction, so the tree need not outlive the retargeter.
/// Allocation-free after construction.
template <typename S = double>
class JointRetargeter {
 public:
  using Scalar = S;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /// Throws Error for a map entry naming a robot joint or operator component out of range, a
  /// robot joint mapped twice, a non-finite sign, no operator component, or a unit that is not
  /// finite and > 0.
  JointRetargeter(const KinematicTree& robot, std::vector<JointMapEntry> map, int operator_components, double unit)
      : map_(std::move(map)), components_(operator_components), unit_(Scalar(unit)),
        lower_(robot.joints()), upper_(robot.joints()), q_r0_(Vector::Zero(robot.joints())),
        q_h0_(Vector::Zero(std::max(operator_components, 0))), out_(robot.joints()) {
    if (operator_components < 1) throw Error("JointRetargeter: need at least one operator component");
    if (!(unit > 0) || !std::isfinite(unit)) throw Error("JointRetargeter: unit must be finite and > 0");
    std::vector<bool> mapped(std::size_t(robot.joints()), false);
    for (const auto& e : map_) {
      if (e.robot_joint < 0 || e.robot_joint >= robot.joints())
        throw Error("JointRetargeter: robot joint " + std::to_string(e.robot_joint) + " out of range (the robot has " +
                    std::to_string(robot.joints()) + ")");
      if (mapped[std::size_t(e.robot_joint)])
        throw Error("JointRetargeter: robot joint " + std::to_string(e.robot_joint) + " is mapped twice");
      mapped[std::size_t(e.robot_joint)] = true;
      for (const auto& [k, sign] : e.terms) {
        if (k < 0 || k >= operator_components)
          throw Error("JointRetargeter: operator component " + std::to_string(k) + " out of range (the operator has " +
                      std::to_string(operator_components) + ")");
        if (!std::isfinite(sign)) throw Error("JointRetargeter: non-finite sign for robot joint " + std::to_string(e.robot_joint));
      }
    }
    for (int j = 0; j < robot.joints(); ++j) {
      lower_(j) = Scalar(robot.joint(j).lower_rad);
      upper_(j) = Scalar(robot.joint(j).upper_rad);
    }
  }

  [[nodiscard]] Eigen::Index operator_size() const noexcept { return components_; }
  [[nodiscard]] Eigen::Index robot_size() const noexcept { return lower_.size(); }
  [[nodiscard]] bool started() const noexcept { return started_; }

  /// Records the initial postures (Eq. (2)'s q_0R and q_0H); invalid_input, state unchanged, for
  /// wrong sizes or non-finite values.
  [[nodiscard]] Status start(const Eigen::Ref<const Vector>& q_robot0, const Eigen::Ref<const Vector>& q_operator0) noexcept {
    if (q_robot0.size() != robot_size() || q_operator0.size() != components_ || !q_robot0.allFinite() ||
        !q_operator0.allFinite())
      return Status::invalid_input;
    q_r0_ = q_robot0;
    q_h0_ = q_operator0;
    started_ = true;
    return Status::ok;
  }

  /// Maps operator joint angles to robot joint positions (Eq. (2)): ok, saturated (clamped to a
  /// limit), or, with q_robot unchanged, not_initialised before start() and invalid_input for
  /// wrong sizes, non-finite angles or a sum that overflows.
  [[nodiscard]] Status map(const Eigen::Ref<const Vector>& q_operator, Eigen::Ref<Vector> q_robot) noexcept {
    if (!started_) return Status::not_initialised;
    if (q_operator.size() != components_ || q_robot.size() != robot_size() || !q_operator.allFinite())
      return Status::invalid_input;
    out_ = q_r0_;
    bool saturated = false;
    for (const auto& e : map_) {
      Scalar d = 0;
      for (const auto& [k, sign] : e.terms) d += Scalar(sign) * (q_operator(k) - q_h0_(k));
      const Scalar v = q_r0_(e.robot_joint) + unit_ * d;
      if (!std::isfinite(v)) return Status::invalid_input;
      out_(e.robot_joint) = std::clamp(v, lower_(e.robot_joint), upper_(e.robot_joint));
      saturated |= out_(e.robot_joint) != v;
    }
    q_robot = out_;
    saturated_ = saturated;
    return saturated ? Status::saturated : Status::ok;
  }
  /// Whether the last successful map() clamped a joint.
  [[nodiscard]] bool saturated() const noexcept { return saturated_; }

 private:
  std::vector<JointMapEntry> map_;
  int components_;
  Scalar unit_;
  Vector lower_, upper_, q_r0_, q_h0_, out_;
  bool started_ = false, saturated_ = false;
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
/// Cartesian positions" of Eq. (2)), with the paper's fixed scaling factor s = 0.4 by default. A
/// Retargeter of `dimension`-long points (3 by default) both ways; start(p_R0, p_H0).
template <typename S = double>
class CartesianRetargeter {
 public:
  using Scalar = S;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /// Throws Error unless scale is finite and > 0 and dimension ≥ 1.
  explicit CartesianRetargeter(double scale = 0.4, Eigen::Index dimension = 3)
      : scale_(Scalar(scale)), r0_(Vector::Zero(std::max<Eigen::Index>(dimension, 0))), h0_(r0_) {
    if (!(scale > 0) || !std::isfinite(scale)) throw Error("CartesianRetargeter: scale must be finite and > 0");
    if (dimension < 1) throw Error("CartesianRetargeter: dimension must be >= 1");
  }

  [[nodiscard]] Eigen::Index operator_size() const noexcept { return r0_.size(); }
  [[nodiscard]] Eigen::Index robot_size() const noexcept { return r0_.size(); }
  [[nodiscard]] bool started() const noexcept { return started_; }
  [[nodiscard]] Scalar scale() const noexcept { return scale_; }

  /// Records the start points p_R0 (robot) and p_H0 (operator); invalid_input, state unchanged,
  /// for wrong sizes or non-finite values.
  [[nodiscard]] Status start(const Eigen::Ref<const Vector>& robot0, const Eigen::Ref<const Vector>& operator0) noexcept {
    if (robot0.size() != r0_.size() || operator0.size() != h0_.size() || !robot0.allFinite() || !operator0.allFinite())
      return Status::invalid_input;
    r0_ = robot0;
    h0_ = operator0;
    started_ = true;
    return Status::ok;
  }

  /// p_R for an operator point: ok, or, with p_robot unchanged, not_initialised before start()
  /// and invalid_input for wrong sizes, non-finite values or a result that overflows.
  [[nodiscard]] Status map(const Eigen::Ref<const Vector>& p_operator, Eigen::Ref<Vector> p_robot) const noexcept {
    if (!started_) return Status::not_initialised;
    if (p_operator.size() != h0_.size() || p_robot.size() != r0_.size() || !p_operator.allFinite())
      return Status::invalid_input;
    const auto mapped = r0_ + scale_ * (p_operator - h0_);  // an expression: evaluated, not stored
    if (!mapped.allFinite()) return Status::invalid_input;
    p_robot = mapped;
    return Status::ok;
  }

 private:
  Scalar scale_;
  Vector r0_, h0_;
  bool started_ = false;
};

/// The normalised-offset CoM reconstruction: the operator's CoM ground projection relative to
/// the left foot, projected on the line between the feet, gives o ∈ [0, 1] (0: over the left
/// foot, 1: over the right foot); the robot's CoM is placed at the same o on its own feet line.
/// The orthogonal extension does the same across the line, normalised by the largest forward /
/// backward CoM displacement of operator and robot. Both are clamped (o to [0, 1], the
/// across-line offset to ± 1), which map() reports as saturated.
///
/// A Retargeter relative to the initial postures, as Eq. (2): the robot's CoM ground projection
/// is c_R0 + P(h) − P(h0), P the placement above and h0 the operator's sample at start(), so the
/// robot's CoM does not jump when teleoperation starts. The operator's sample (operator_size()
/// = 6) is [CoM x, y, left foot x, y, right foot x, y] on the ground; the robot's
/// (robot_size() = 2) is its CoM ground projection, c_R0 at start(). The robot's soles are set
/// by set_robot_feet() before start() (double support: they stay where they are). Feet that
/// coincide (either pair) are invalid_input.
template <typename S = double>
class ComOffsetRetargeter {
 public:
  using Scalar = S;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Point = Eigen::Matrix<Scalar, 2, 1>;

  /// The largest CoM displacement across the feet line of the operator (12 cm by default) and of
  /// the robot inside its support polygon (4 cm). Throws Error unless both are finite and > 0.
  explicit ComOffsetRetargeter(double operator_max_across_m = 0.12, double robot_max_across_m = 0.04)
      : operator_max_across_(Scalar(operator_max_across_m)), robot_max_across_(Scalar(robot_max_across_m)) {
    if (!(operator_max_across_m > 0) || !std::isfinite(operator_max_across_m) || !(robot_max_across_m > 0) ||
        !std::isfinite(robot_max_across_m))
      throw Error("ComOffsetRetargeter: the largest CoM displacements across the feet line must be finite and > 0");
  }

  [[nodiscard]] Eigen::Index operator_size() const noexcept { return 6; }
  [[nodiscard]] Eigen::Index robot_size() const noexcept { return 2; }
  [[nodiscard]] bool started() const noexcept { return started_; }
  [[nodiscard]] Scalar operator_max_across_m() const noexcept { return operator_max_across_; }
  [[nodiscard]] Scalar robot_max_across_m() const noexcept { return robot_max_across_; }

  /// o and the normalised across-line offset of a ground point c between feet l and r, unclamped;
  /// {0.5, 0} when the feet coincide.
  [[nodiscard]] static std::pair<Scalar, Scalar> offsets(const Point& c, const Point& l, const Point& r,
                                                         Scalar max_across) noexcept {
    const Point d = r - l;
    const Scalar len2 = d.squaredNorm();
    if (!(len2 > 0)) return {Scalar(0.5), Scalar(0)};
    const Scalar o = (c - l).dot(d) / len2;
    const Point n(-d.y(), d.x());
    return {o, (c - l).dot(n) / std::sqrt(len2) / max_across};
  }

  /// The robot's ground point at the operator's offsets of c_h between l_h and r_h, placed
  /// between the robot's feet l_r and r_r, clamped; `clamped` tells whether it was. The
  /// placement alone: it does not check its input (a NaN gives a NaN), map() does.
  [[nodiscard]] Point place(const Point& c_h, const Point& l_h, const Point& r_h, const Point& l_r, const Point& r_r,
                            bool* clamped = nullptr) const noexcept {
    const auto [o, across] = offsets(c_h, l_h, r_h, operator_max_across_);
    const Scalar oc = std::clamp(o, Scalar(0), Scalar(1)), ac = std::clamp(across, Scalar(-1), Scalar(1));
    if (clamped) *clamped = oc != o || ac != across;
    const Point d = r_r - l_r;
    const Point n = Point(-d.y(), d.x()).normalized();
    return l_r + oc * d + ac * robot_max_across_ * n;
  }

  /// The robot's left and right soles on the ground, between which it places the CoM;
  /// invalid_input, state unchanged, for non-finite or coincident soles. After start(), the
  /// operator's first sample is placed again between the new soles.
  [[nodiscard]] Status set_robot_feet(const Point& left, const Point& right) noexcept {
    if (!left.allFinite() || !right.allFinite() || !((right - left).squaredNorm() > 0)) return Status::invalid_input;
    if (started_) {
      const Point p0 = place(h0_.template head<2>(), h0_.template segment<2>(2), h0_.template segment<2>(4), left, right);
      if (!p0.allFinite()) return Status::invalid_input;
      p0_ = p0;
    }
    l_r_ = left, r_r_ = right, feet_set_ = true;
    return Status::ok;
  }
  [[nodiscard]] bool robot_feet_set() const noexcept { return feet_set_; }

  /// Records the robot's CoM ground projection c_R0 and the operator's first sample h0:
  /// not_initialised before set_robot_feet(); invalid_input, state unchanged, for wrong sizes,
  /// non-finite values or coincident operator feet.
  [[nodiscard]] Status start(const Eigen::Ref<const Vector>& robot0, const Eigen::Ref<const Vector>& operator0) noexcept {
    if (!feet_set_) return Status::not_initialised;
    if (robot0.size() != 2 || operator0.size() != 6 || !robot0.allFinite() || !operator0.allFinite() ||
        !feet_apart(operator0))
      return Status::invalid_input;
    const Point p0 = place(operator0.template head<2>(), operator0.template segment<2>(2),
                           operator0.template segment<2>(4), l_r_, r_r_);
    if (!p0.allFinite()) return Status::invalid_input;
    c_r0_ = robot0, h0_ = operator0, p0_ = p0;
    started_ = true;
    return Status::ok;
  }

  /// The robot's CoM ground projection c_R0 + P(h) − P(h0): ok, saturated (an offset was
  /// clamped), or, with c_robot unchanged, not_initialised before start() and invalid_input for
  /// wrong sizes, non-finite values, coincident operator feet or a result that overflows.
  [[nodiscard]] Status map(const Eigen::Ref<const Vector>& h, Eigen::Ref<Vector> c_robot) const noexcept {
    if (!started_) return Status::not_initialised;
    if (h.size() != 6 || c_robot.size() != 2 || !h.allFinite() || !feet_apart(h)) return Status::invalid_input;
    bool clamped = false;
    const Point c = c_r0_ + place(h.template head<2>(), h.template segment<2>(2), h.template segment<2>(4), l_r_, r_r_,
                                  &clamped) - p0_;
    if (!c.allFinite()) return Status::invalid_input;
    c_robot = c;
    return clamped ? Status::saturated : Status::ok;
  }

 private:
  [[nodiscard]] static bool feet_apart(const Eigen::Ref<const Vector>& h) noexcept {
    return (h.template segment<2>(4) - h.template segment<2>(2)).squaredNorm() > 0;
  }
  Scalar operator_max_across_, robot_max_across_;
  Point c_r0_ = Point::Zero(), l_r_ = Point::Zero(), r_r_ = Point::Zero(), p0_ = Point::Zero();
  Eigen::Matrix<Scalar, 6, 1> h0_ = Eigen::Matrix<Scalar, 6, 1>::Zero();
  bool started_ = false, feet_set_ = false;
};

static_assert(Retargeter<JointRetargeter<double>>);
static_assert(Retargeter<CartesianRetargeter<double>>);
static_assert(Retargeter<ComOffsetRetargeter<double>>);

}  // namespace prescient
