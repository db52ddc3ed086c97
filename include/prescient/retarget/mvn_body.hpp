// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The operator's hands, centre of mass, feet and pelvis from Xsens MVN segment poses.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <numbers>
#include <string>
#include <vector>

namespace prescient {

/// What the iCub's retargeting takes from the operator's body, in one frame (metres, radians).
template <typename S = double>
struct OperatorPoints {
  using Point3 = Eigen::Matrix<S, 3, 1>;
  using Point2 = Eigen::Matrix<S, 2, 1>;
  Point3 right_hand = Point3::Zero();  ///< The right wrist (the origin of MVN's RightHand segment).
  Point3 left_hand = Point3::Zero();   ///< The left wrist.
  Point3 com = Point3::Zero();         ///< The whole body's centre of mass, estimated (MvnSegmentPoses).
  Point2 right_foot = Point2::Zero();  ///< The right foot on the ground: midway between ankle and ball.
  Point2 left_foot = Point2::Zero();   ///< The left foot on the ground.
  S pelvis_z = 0;                      ///< The pelvis's height (the origin of MVN's Pelvis segment).
  S heading_rad = 0;                   ///< The yaw of the pelvis's forward (x) axis about the vertical.
};

/// Reads the operator's points from one sample of Xsens MVN segment poses: for each segment
/// `<Segment>_px, _py, _pz` (its origin, at the proximal joint, in metres, z up) and for the
/// pelvis also `_qw, _qx, _qy, _qz` (its orientation, a unit quaternion), as MVN exports them and
/// as `../shared/data/promp-putasidebox/segment_poses` holds them. The columns may come in any
/// order among others; the constructor finds them by name.
///
/// The centre of mass is estimated from the segment origins with Dempster's segment masses and
/// centre-of-mass locations, as tabulated by Winter (*Biomechanics and Motor Control of Human
/// Movement*, 4th ed., 2009, Table 4.1), fractions of the body mass and of the segment's length
/// from its proximal end: trunk 0.497 at 0.5 (hips to shoulders), head and neck 0.081 at the head,
/// and per side upper arm 0.028 at 0.436, forearm 0.016 at 0.430, hand 0.006 (at the wrist here),
/// thigh 0.100 at 0.433, leg 0.0465 at 0.433, foot 0.0145 at 0.5 (ankle to ball). The joints are
/// MVN's (the hips' centres rather than the greater trochanters, the head segment's origin for
/// the ear canal), so the estimate is an approximation of a few centimetres; the retargeting
/// uses its change over the motion (ComOffsetRetargeter is relative to the start).
///
/// upper_body_angles() gives MVN's joint angles of the spine, the neck and the arms from the
/// orientations of their segments, when the poses have them (upper_body_segment_names(),
/// `_qw.._qz`).
///
/// Setup throws Error; points() and upper_body_angles() are noexcept and allocation-free.
template <typename S = double>
class MvnSegmentPoses {
 public:
  using Scalar = S;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Point3 = Eigen::Matrix<Scalar, 3, 1>;
  using Point2 = Eigen::Matrix<Scalar, 2, 1>;

  /// The segments whose origins are read, in this order (segment_names()).
  enum Segment : int {
    pelvis, head, right_upper_arm, right_fore_arm, right_hand, left_upper_arm, left_fore_arm, left_hand,
    right_upper_leg, right_lower_leg, right_foot, right_toe, left_upper_leg, left_lower_leg, left_foot, left_toe,
    segment_count
  };
  /// MVN's names of the segments above.
  [[nodiscard]] static const std::array<const char*, segment_count>& segment_names() noexcept {
    static const std::array<const char*, segment_count> n = {
        "Pelvis",       "Head",         "RightUpperArm", "RightForeArm", "RightHand",    "LeftUpperArm",
        "LeftForeArm",  "LeftHand",     "RightUpperLeg", "RightLowerLeg", "RightFoot",   "RightToe",
        "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",      "LeftToe"};
    return n;
  }

  /// `columns`: the sample's column names (a Demonstration's names, without `t`). Throws Error
  /// listing the columns it needs and does not find, or naming one found twice.
  explicit MvnSegmentPoses(const std::vector<std::string>& columns) : columns_(Eigen::Index(columns.size())) {
    std::string missing;
    int missing_count = 0;
    const auto find = [&](const std::string& name) -> Eigen::Index {
      const Eigen::Index at = index_of(columns, name);
      if (at < 0) {
        if (missing_count < 8) missing += (missing.empty() ? "" : ", ") + name;
        ++missing_count;
      }
      return at;
    };
    for (int s = 0; s < segment_count; ++s)
      for (int c = 0; c < 3; ++c)
        position_[std::size_t(3 * s + c)] = find(std::string(segment_names()[std::size_t(s)]) + "_p" + "xyz"[c]);
    for (int c = 0; c < 4; ++c) quaternion_[std::size_t(c)] = find(std::string("Pelvis_q") + "wxyz"[c]);
    if (missing_count == 0) {  // the upper body's orientations are optional
      for (std::size_t g = 0; g < upper_body_segment_count; ++g)
        for (int c = 0; c < 4; ++c) {
          const Eigen::Index at = index_of(columns, std::string(upper_body_segment_names()[g]) + "_q" + "wxyz"[c]);
          orientation_[g * 4 + std::size_t(c)] = at;
          has_upper_body_ = has_upper_body_ && at >= 0;
        }
    }
    if (missing_count > 0)
      throw Error("MvnSegmentPoses: " + std::to_string(missing_count) + " of the columns it needs are missing (" + missing +
                  (missing_count > 8 ? ", ..." : "") + "); it needs <Segment>_px, _py, _pz for " + segment_list() +
                  ", and Pelvis_qw, _qx, _qy, _qz");
  }

  /// The number of columns a sample has.
  [[nodiscard]] Eigen::Index columns() const noexcept { return columns_; }
  /// Whether the poses have the orientations upper_body_angles() needs.
  [[nodiscard]] bool has_upper_body() const noexcept { return has_upper_body_; }

  /// The segments whose orientations upper_body_angles() reads.
  static constexpr std::size_t upper_body_segment_count = 15;
  [[nodiscard]] static const std::array<const char*, upper_body_segment_count>& upper_body_segment_names() noexcept {
    static const std::array<const char*, upper_body_segment_count> n = {
        "Pelvis",       "L5",           "L3",          "T12",          "T8",           "Neck",        "Head", "RightShoulder",
        "RightUpperArm", "RightForeArm", "RightHand",  "LeftShoulder", "LeftUpperArm", "LeftForeArm", "LeftHand"};
    return n;
  }
  /// The number of joints upper_body_angles() gives: MVN's first 14 (jL5S1 to jLeftWrist).
  static constexpr std::size_t upper_body_joint_count = 14;

  /// MVN's joint angles (degrees) of its first 14 joints, each as (x, y, z), in MVN's order:
  /// jL5S1, jL4L3, jL1T12, jT9T8, jT1C7, jC1Head, then jRightC7Shoulder, jRightShoulder,
  /// jRightElbow, jRightWrist and the same on the left: the first 42 of MVN's 66 joint angles,
  /// all that xsens_to_icub_map() maps to the iCub's torso, neck and arms.
  ///
  /// A joint's rotation from its parent segment to its child is R = (R_p F_p)ᵀ (R_c F_c), R_p
  /// and R_c the segments' orientations and F_p, F_c each segment's joint-angle axes; the angles
  /// are those of R = R_y(z) R_x(x) R_z(y) in MVN's axes (x forward, y left, z up): MVN's ZXY
  /// sequence about its ISB axes, first about the lateral axis (z), then the forward one (x),
  /// then the long one (y). The spine and the neck use the segments' own axes (F = I). The arms'
  /// F are axis permutations (upper_body_frames()), found by matching the recorded joint angles
  /// of three put-aside-box trials (demos 1, 5 and 9) among all 24 × 24 pairs of the 24 proper
  /// axis permutations per joint; each segment then has the same F as a parent and as a child.
  /// On all ten trials, whose `joint_angles` files hold MVN's own values of the same trials
  /// sampled at other instants, the angles agree within a median of a tenth of a degree (a test
  /// aligns the two by normalised time). ok; not_initialised, `out` unchanged, if the poses lack
  /// an orientation (has_upper_body()); invalid_input, `out` unchanged, for wrong sizes,
  /// non-finite values or a quaternion whose squared norm is not 1 within 2 %.
  [[nodiscard]] Status upper_body_angles(const Eigen::Ref<const Vector>& sample, Eigen::Ref<Vector> out) const noexcept {
    if (!has_upper_body_) return Status::not_initialised;
    if (sample.size() != columns_ || out.size() != 3 * Eigen::Index(upper_body_joint_count)) return Status::invalid_input;
    std::array<Eigen::Matrix<Scalar, 3, 3>, upper_body_segment_count> r;
    for (std::size_t g = 0; g < upper_body_segment_count; ++g) {
      const Eigen::Quaternion<Scalar> q(sample(orientation_[4 * g]), sample(orientation_[4 * g + 1]),
                                        sample(orientation_[4 * g + 2]), sample(orientation_[4 * g + 3]));
      const Scalar norm2 = q.squaredNorm();
      if (!std::isfinite(norm2) || !(std::abs(norm2 - 1) <= Scalar(0.02))) return Status::invalid_input;
      r[g] = q.normalized().toRotationMatrix();
    }
    const Scalar deg = Scalar(180) / std::numbers::pi_v<Scalar>;
    for (std::size_t j = 0; j < upper_body_joint_count; ++j) {
      const UpperBodyJoint& joint = upper_body_joints()[j];
      const Eigen::Matrix<Scalar, 3, 3> rel = (r[joint.parent] * frame(joint.parent_frame)).transpose() *
                                              (r[joint.child] * frame(joint.child_frame));
      const Eigen::Index o = 3 * Eigen::Index(j);
      out(o) = deg * std::asin(std::clamp(-rel(1, 2), Scalar(-1), Scalar(1)));
      out(o + 1) = deg * std::atan2(rel(1, 0), rel(1, 1));
      out(o + 2) = deg * std::atan2(rel(0, 2), rel(2, 2));
    }
    return Status::ok;
  }

  /// The joints of upper_body_angles(): MVN's name, parent and child (indices into
  /// upper_body_segment_names()) and the parent's and child's joint-angle axes (indices into
  /// upper_body_frames()).
  struct UpperBodyJoint {
    const char* name;
    std::size_t parent, child, parent_frame, child_frame;
  };
  [[nodiscard]] static const std::array<UpperBodyJoint, upper_body_joint_count>& upper_body_joints() noexcept {
    static const std::array<UpperBodyJoint, upper_body_joint_count> j = {{{"jL5S1", 0, 1, 0, 0},
                                                                        {"jL4L3", 1, 2, 0, 0},
                                                                        {"jL1T12", 2, 3, 0, 0},
                                                                        {"jT9T8", 3, 4, 0, 0},
                                                                        {"jT1C7", 4, 5, 0, 0},
                                                                        {"jC1Head", 5, 6, 0, 0},
                                                                        {"jRightC7Shoulder", 4, 7, 1, 1},
                                                                        {"jRightShoulder", 7, 8, 1, 2},
                                                                        {"jRightElbow", 8, 9, 2, 3},
                                                                        {"jRightWrist", 9, 10, 3, 3},
                                                                        {"jLeftC7Shoulder", 4, 11, 4, 4},
                                                                        {"jLeftShoulder", 11, 12, 4, 5},
                                                                        {"jLeftElbow", 12, 13, 5, 6},
                                                                        {"jLeftWrist", 13, 14, 6, 6}}};
    return j;
  }
  /// The joint-angle axes F, signed permutation matrices written row by row: 0 the
  /// segment's own; 1 a shoulder girdle's on the right (and T8's towards it), 2 the right upper
  /// arm's, 3 the right forearm's and hand's; 4, 5, 6 the same on the left.
  [[nodiscard]] static const std::array<Eigen::Matrix3i, 7>& upper_body_frames() noexcept {
    static const std::array<Eigen::Matrix3i, 7> f = [] {
      std::array<Eigen::Matrix3i, 7> m;
      m[0] << 1, 0, 0, 0, 1, 0, 0, 0, 1;
      m[1] << -1, 0, 0, 0, -1, 0, 0, 0, 1;
      m[2] << -1, 0, 0, 0, 0, 1, 0, 1, 0;
      m[3] << 0, 1, 0, 0, 0, 1, 1, 0, 0;
      m[4] << 1, 0, 0, 0, -1, 0, 0, 0, -1;
      m[5] << 1, 0, 0, 0, 0, 1, 0, -1, 0;
      m[6] << 0, -1, 0, 0, 0, 1, -1, 0, 0;
      return m;
    }();
    return f;
  }

  /// The operator's points in the frame of the poses (MVN's global frame, z up). ok; or, with
  /// `out` unchanged, invalid_input for a sample of the wrong size, a non-finite value in a column
  /// read, a pelvis quaternion whose norm is not 1 within 1 % (such as one scaled by 180/π), or a
  /// pelvis whose forward axis is vertical (no heading).
  [[nodiscard]] Status points(const Eigen::Ref<const Vector>& sample, OperatorPoints<Scalar>& out) const noexcept {
    if (sample.size() != columns_) return Status::invalid_input;
    std::array<Point3, segment_count> p;
    for (int s = 0; s < segment_count; ++s) {
      for (int c = 0; c < 3; ++c) p[std::size_t(s)](c) = sample(position_[std::size_t(3 * s + c)]);
      if (!p[std::size_t(s)].allFinite()) return Status::invalid_input;
    }
    const Scalar w = sample(quaternion_[0]), x = sample(quaternion_[1]), y = sample(quaternion_[2]), z = sample(quaternion_[3]);
    const Scalar norm2 = w * w + x * x + y * y + z * z;
    if (!std::isfinite(norm2) || !(std::abs(norm2 - 1) <= Scalar(0.02))) return Status::invalid_input;
    // The pelvis's x axis in the global frame: the first column of the quaternion's rotation
    // matrix (for the unit quaternion q / |q|).
    const Scalar fx = (w * w + x * x - y * y - z * z) / norm2, fy = 2 * (x * y + w * z) / norm2;
    if (!(fx * fx + fy * fy > Scalar(1e-12))) return Status::invalid_input;
    out.right_hand = p[right_hand];
    out.left_hand = p[left_hand];
    out.com = centre_of_mass(p);
    out.right_foot = Scalar(0.5) * (p[right_foot] + p[right_toe]).template head<2>();
    out.left_foot = Scalar(0.5) * (p[left_foot] + p[left_toe]).template head<2>();
    out.pelvis_z = p[pelvis](2);
    out.heading_rad = std::atan2(fy, fx);
    return Status::ok;
  }

  /// The body mass fractions and centre-of-mass locations used (Winter 2009, Table 4.1): the
  /// estimate is Σ m_i (a_i + f_i (b_i − a_i)) over the segments i from a_i to b_i.
  struct MassSegment {
    Segment from, to;  ///< Proximal and distal ends (to == from: a point mass at from).
    double mass_fraction, com_fraction;
  };
  [[nodiscard]] static const std::array<MassSegment, 12>& limbs() noexcept {
    static const std::array<MassSegment, 12> t = {{{right_upper_arm, right_fore_arm, 0.028, 0.436},
                                                   {right_fore_arm, right_hand, 0.016, 0.430},
                                                   {right_hand, right_hand, 0.006, 0.0},
                                                   {left_upper_arm, left_fore_arm, 0.028, 0.436},
                                                   {left_fore_arm, left_hand, 0.016, 0.430},
                                                   {left_hand, left_hand, 0.006, 0.0},
                                                   {right_upper_leg, right_lower_leg, 0.100, 0.433},
                                                   {right_lower_leg, right_foot, 0.0465, 0.433},
                                                   {right_foot, right_toe, 0.0145, 0.5},
                                                   {left_upper_leg, left_lower_leg, 0.100, 0.433},
                                                   {left_lower_leg, left_foot, 0.0465, 0.433},
                                                   {left_foot, left_toe, 0.0145, 0.5}}};
    return t;
  }
  static constexpr double trunk_mass_fraction = 0.497;      ///< At the midpoint of hips and shoulders.
  static constexpr double head_neck_mass_fraction = 0.081;  ///< At the head segment's origin.

 private:
  [[nodiscard]] static Point3 centre_of_mass(const std::array<Point3, segment_count>& p) noexcept {
    const Point3 hips = Scalar(0.5) * (p[right_upper_leg] + p[left_upper_leg]);
    const Point3 shoulders = Scalar(0.5) * (p[right_upper_arm] + p[left_upper_arm]);
    Point3 c = Scalar(trunk_mass_fraction) * Scalar(0.5) * (hips + shoulders) + Scalar(head_neck_mass_fraction) * p[head];
    for (const MassSegment& m : limbs()) {
      const Point3& a = p[std::size_t(m.from)];
      c += Scalar(m.mass_fraction) * (a + Scalar(m.com_fraction) * (p[std::size_t(m.to)] - a));
    }
    return c;
  }
  /// The column called `name`, or −1; throws Error if it appears twice.
  [[nodiscard]] static Eigen::Index index_of(const std::vector<std::string>& columns, const std::string& name) {
    Eigen::Index at = -1;
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] != name) continue;
      if (at >= 0) throw Error("MvnSegmentPoses: the column " + name + " appears twice");
      at = Eigen::Index(i);
    }
    return at;
  }
  [[nodiscard]] static std::string segment_list() {
    std::string s;
    for (const char* n : segment_names()) s += (s.empty() ? "" : ", ") + std::string(n);
    return s;
  }
  Eigen::Index columns_;
  std::array<Eigen::Index, 3 * segment_count> position_{};
  std::array<Eigen::Index, 4> quaternion_{};
  [[nodiscard]] static Eigen::Matrix<Scalar, 3, 3> frame(std::size_t f) noexcept {
    return upper_body_frames()[f].template cast<Scalar>();
  }
  std::array<Eigen::Index, 4 * upper_body_segment_count> orientation_{};
  bool has_upper_body_ = true;
};

/// A frame on the ground along a heading: x forward, y to the left, z up, its origin on the
/// ground below `origin`. HeadingFrame::of(points) is the operator's own frame at that instant,
/// centred between the feet: in it the operator's motion reads the same whatever their place and
/// facing in the motion-capture room.
template <typename S = double>
struct HeadingFrame {
  using Point3 = Eigen::Matrix<S, 3, 1>;
  using Point2 = Eigen::Matrix<S, 2, 1>;
  Point2 origin = Point2::Zero();
  S heading_rad = 0;

  [[nodiscard]] static HeadingFrame of(const OperatorPoints<S>& p) noexcept {
    return {S(0.5) * (p.right_foot + p.left_foot), p.heading_rad};
  }
  [[nodiscard]] Point2 to_local(const Point2& g) const noexcept {
    const S c = std::cos(heading_rad), s = std::sin(heading_rad);
    const Point2 d = g - origin;
    return {c * d.x() + s * d.y(), -s * d.x() + c * d.y()};
  }
  [[nodiscard]] Point3 to_local(const Point3& g) const noexcept {
    const Point2 xy = to_local(Point2(g.template head<2>()));
    return {xy.x(), xy.y(), g.z()};
  }
  /// Every point of `p` in this frame; the heading relative to this frame's, in (−π, π].
  [[nodiscard]] OperatorPoints<S> to_local(const OperatorPoints<S>& p) const noexcept {
    OperatorPoints<S> l;
    l.right_hand = to_local(p.right_hand);
    l.left_hand = to_local(p.left_hand);
    l.com = to_local(p.com);
    l.right_foot = to_local(p.right_foot);
    l.left_foot = to_local(p.left_foot);
    l.pelvis_z = p.pelvis_z;
    l.heading_rad = std::remainder(p.heading_rad - heading_rad, 2 * std::numbers::pi_v<S>);
    return l;
  }
};

}  // namespace prescient
