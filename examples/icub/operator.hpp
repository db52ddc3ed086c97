// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A synthetic human operator performing the paper's tasks with human-like variability,
/// and the retargeting of what they do to the iCub's 23 reference signals.
#pragma once

#include <prescient/control/whole_body_controller.hpp>
#include <prescient/promp/demonstration.hpp>
#include <prescient/retarget/mvn_body.hpp>
#include <prescient/retarget/retargeting.hpp>

#include <array>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace prescient::demo {

/// What the operator's motion-capture suit reports at one instant (human scale, the robot's
/// world axes: x backward, y right, z up; origin between the feet on the ground).
struct HumanSample {
  Eigen::Vector3d right_hand, left_hand;
  Eigen::Vector2d com;            ///< CoM ground projection
  Eigen::Vector2d left_foot{0.0, -0.15}, right_foot{0.0, 0.15};
  double pelvis_z = 1.0;
  Eigen::VectorXd joints = Eigen::VectorXd::Zero(66);  ///< Xsens MVN joint angles (deg)
};

/// The tasks of the paper's experiments (Fig. 2): reaching a bottle on the table or on a box,
/// with or without an obstacle; picking a box up low, mid or high; placing it on the floor, on
/// the table, in a container, or handing it over.
inline const std::vector<std::string>& task_names() {
  static const std::vector<std::string> n = {"reach_table", "reach_box", "reach_table_obstacle", "reach_box_obstacle",
                                             "pick_low", "pick_mid", "pick_high", "place_floor", "place_table",
                                             "place_container", "hand_over"};
  return n;
}

/// One demonstration of a task by the synthetic operator: keyframed degrees of freedom eased
/// with smoothstep, per-demo variability of the targets (±4 cm), the amplitudes (±10 %), the
/// keyframe timing and the duration (5–7 s), plus low-pass motor noise.
class SyntheticOperator {
 public:
  // Degrees of freedom: right hand xyz, left hand xyz (displacements, m), pelvis drop (m),
  // torso pitch, torso yaw, head pitch, head yaw, elbows, wrist pitch (deg).
  enum Dof { rx, ry, rz, lx, ly, lz, drop, pitch, yaw, head_pitch, head_yaw, elbow, wrist, dof_count };
  struct Key {
    double at;
    std::array<double, dof_count> v;
  };

  SyntheticOperator(int task, std::uint32_t seed) : task_(task) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    duration_ = 6.0 + u(rng);
    const auto keys = keyframes(task);
    const double amp = 1.0 + 0.1 * u(rng);
    const std::array<double, 6> shift = {0.04 * u(rng), 0.04 * u(rng), 0.04 * u(rng), 0.04 * u(rng), 0.04 * u(rng), 0.04 * u(rng)};
    for (std::size_t i = 0; i < keys.size(); ++i) {
      Key k = keys[i];
      if (i > 0 && i + 1 < keys.size()) k.at += 0.04 * u(rng);
      for (int d = 0; d < dof_count; ++d) k.v[std::size_t(d)] *= amp;
      if (i > 0)
        for (int d = 0; d < 6; ++d) k.v[std::size_t(d)] += shift[std::size_t(d)] * std::min(1.0, k.at * 2);
      keys_.push_back(k);
    }
    for (auto& p : phase_) p = 6.28 * (0.5 + 0.5 * u(rng));
  }

  [[nodiscard]] double duration_s() const noexcept { return duration_; }
  [[nodiscard]] int task() const noexcept { return task_; }

  /// The operator at time t (held at the end after the duration).
  [[nodiscard]] HumanSample at(double t) const {
    const double s = std::clamp(t / duration_, 0.0, 1.0);
    std::array<double, dof_count> v{};
    std::size_t i = 0;
    while (i + 1 < keys_.size() && keys_[i + 1].at < s) ++i;
    const Key& a = keys_[i];
    const Key& b = keys_[std::min(i + 1, keys_.size() - 1)];
    const double span = std::max(1e-9, b.at - a.at);
    const double x = std::clamp((s - a.at) / span, 0.0, 1.0), e = x * x * (3 - 2 * x);
    for (int d = 0; d < dof_count; ++d) v[std::size_t(d)] = a.v[std::size_t(d)] + e * (b.v[std::size_t(d)] - a.v[std::size_t(d)]);
    // Low-pass "motor noise": a few slow sinusoids, ~3 mm / 1 deg.
    for (int d = 0; d < dof_count; ++d)
      v[std::size_t(d)] += (d < 7 ? 0.003 : 1.0) * std::sin(1.3 * t + phase_[std::size_t(d)]) * std::sin(0.7 * t + 2 * phase_[std::size_t(d)]);
    HumanSample h;
    h.right_hand = Eigen::Vector3d(-0.25 + v[rx], 0.25 + v[ry], 1.1 + v[rz] - v[drop]);
    h.left_hand = Eigen::Vector3d(-0.25 + v[lx], -0.25 + v[ly], 1.1 + v[lz] - v[drop]);
    h.pelvis_z = 1.0 - v[drop];
    const double pitch_rad = v[pitch] * M_PI / 180;
    h.com = Eigen::Vector2d(-0.08 * std::sin(pitch_rad), 0.1 * std::sin(v[yaw] * M_PI / 180));
    // Xsens joint angles (deg, MVN order); see xsens_to_icub_map() for the mapping.
    const auto c = [](int joint, int comp) { return 3 * (joint - 1) + comp; };
    for (int j : {2, 3, 4}) h.joints(c(j, 2)) = v[pitch] / 3;  // L4L3, L1T12, T9T8 .z: torso pitch
    for (int j : {1, 2, 3, 4}) h.joints(c(j, 1)) = -v[yaw] / 4;  // .y: torso yaw (negated by the map)
    h.joints(c(6, 2)) = -v[head_pitch];                          // C1Head.z
    h.joints(c(6, 1)) = v[head_yaw];                             // C1Head.y
    h.joints(c(9, 2)) = v[elbow];                                // RightElbow.z
    h.joints(c(13, 2)) = v[elbow];                               // LeftElbow.z
    h.joints(c(10, 0)) = -v[wrist];                              // RightWrist.x
    h.joints(c(14, 0)) = -v[wrist];                              // LeftWrist.x
    return h;
  }

 private:
  static std::vector<Key> keyframes(int task) {
    // rx ry rz lx ly lz drop pitch yaw hpitch hyaw elbow wrist
    using A = std::array<double, dof_count>;
    const A rest{};
    switch (task) {
      case 0:  // reach a bottle on the table (right hand)
        return {{0, rest}, {0.55, A{-0.35, 0.05, -0.15, 0, 0, 0, 0.02, 15, 0, 20, 5, -20, 10}},
                {0.75, A{-0.36, 0.05, -0.16, 0, 0, 0, 0.02, 16, 0, 20, 5, -20, 10}}, {1.0, A{-0.15, 0.03, -0.05, 0, 0, 0, 0.01, 5, 0, 10, 0, -5, 0}}};
      case 1:  // reach a bottle on a box
        return {{0, rest}, {0.55, A{-0.35, 0.0, 0.12, 0, 0, 0, 0, 5, 0, 0, 0, -25, 10}},
                {0.75, A{-0.36, 0.0, 0.12, 0, 0, 0, 0, 5, 0, 0, 0, -25, 10}}, {1.0, A{-0.15, 0.0, 0.05, 0, 0, 0, 0, 2, 0, 0, 0, -10, 0}}};
      case 2:  // table, around an obstacle
        return {{0, rest}, {0.3, A{-0.15, 0.12, 0.12, 0, 0, 0, 0, 5, 5, 10, 10, -10, 0}},
                {0.6, A{-0.35, 0.08, -0.15, 0, 0, 0, 0.02, 15, 5, 20, 10, -20, 10}}, {1.0, A{-0.33, 0.07, -0.14, 0, 0, 0, 0.02, 14, 5, 20, 10, -20, 10}}};
      case 3:  // box, around an obstacle
        return {{0, rest}, {0.3, A{-0.12, 0.15, 0.25, 0, 0, 0, 0, 0, 5, -5, 10, -10, 0}},
                {0.6, A{-0.35, 0.05, 0.12, 0, 0, 0, 0, 5, 5, 0, 10, -25, 10}}, {1.0, A{-0.34, 0.05, 0.11, 0, 0, 0, 0, 5, 5, 0, 10, -25, 10}}};
      case 4:  // pick a box up, low
        return {{0, rest}, {0.5, A{-0.3, -0.1, -0.5, -0.3, 0.1, -0.5, 0.25, 35, 0, 30, 0, -15, 5}},
                {0.6, A{-0.3, -0.12, -0.5, -0.3, 0.12, -0.5, 0.25, 35, 0, 30, 0, -15, 5}}, {1.0, A{-0.25, -0.1, -0.05, -0.25, 0.1, -0.05, 0.02, 5, 0, 5, 0, 10, 0}}};
      case 5:  // pick a box up, mid height
        return {{0, rest}, {0.45, A{-0.35, -0.12, -0.3, -0.35, 0.12, -0.3, 0.1, 20, 0, 20, 0, -20, 5}},
                {0.6, A{-0.35, -0.14, -0.3, -0.35, 0.14, -0.3, 0.1, 20, 0, 20, 0, -20, 5}}, {1.0, A{-0.25, -0.12, 0.0, -0.25, 0.12, 0.0, 0, 3, 0, 5, 0, 10, 0}}};
      case 6:  // pick a box up, high
        return {{0, rest}, {0.45, A{-0.35, -0.12, 0.12, -0.35, 0.12, 0.12, 0, 5, 0, -10, 0, -25, 0}},
                {0.6, A{-0.35, -0.14, 0.12, -0.35, 0.14, 0.12, 0, 5, 0, -10, 0, -25, 0}}, {1.0, A{-0.25, -0.12, -0.05, -0.25, 0.12, -0.05, 0, 2, 0, 5, 0, 10, 0}}};
      case 7:  // place it on the floor
        return {{0, rest}, {0.55, A{-0.35, -0.12, -0.55, -0.35, 0.12, -0.55, 0.3, 35, 0, 30, 0, -15, 5}},
                {0.7, A{-0.35, -0.16, -0.55, -0.35, 0.16, -0.55, 0.3, 35, 0, 30, 0, -15, 5}}, {1.0, A{-0.2, -0.05, -0.1, -0.2, 0.05, -0.1, 0.05, 10, 0, 10, 0, 0, 0}}};
      case 8:  // place it on a table
        return {{0, rest}, {0.55, A{-0.45, -0.12, -0.2, -0.45, 0.12, -0.2, 0.05, 25, 0, 15, 0, -25, 5}},
                {0.7, A{-0.45, -0.16, -0.2, -0.45, 0.16, -0.2, 0.05, 25, 0, 15, 0, -25, 5}}, {1.0, A{-0.2, -0.05, -0.05, -0.2, 0.05, -0.05, 0, 5, 0, 5, 0, 0, 0}}};
      case 9:  // place it in a container on the side
        return {{0, rest}, {0.55, A{-0.3, 0.3, -0.3, -0.3, 0.5, -0.3, 0.1, 20, 30, 15, 30, -15, 5}},
                {0.7, A{-0.3, 0.32, -0.3, -0.3, 0.52, -0.3, 0.1, 20, 30, 15, 30, -15, 5}}, {1.0, A{-0.15, 0.1, -0.05, -0.15, 0.15, -0.05, 0, 5, 10, 5, 10, 0, 0}}};
      default:  // hand it over to a person
        return {{0, rest}, {0.55, A{-0.5, -0.1, 0.05, -0.5, 0.1, 0.05, 0, 10, 0, -5, 0, -35, 0}},
                {0.75, A{-0.5, -0.12, 0.05, -0.5, 0.12, 0.05, 0, 10, 0, -5, 0, -35, 0}}, {1.0, A{-0.2, -0.05, 0.0, -0.2, 0.05, 0.0, 0, 2, 0, 0, 0, 0, 0}}};
    }
  }

  int task_;
  double duration_ = 6;
  std::vector<Key> keys_;
  std::array<double, dof_count> phase_{};
};

/// An operator replayed from a recording of Xsens MVN segment poses (one CSV of
/// `t,<Segment>_px,...`, as `../shared/data/promp-putasidebox/segment_poses` holds them): the
/// hands (wrists), the centre of mass (MvnSegmentPoses' estimate), the feet and the pelvis height
/// of every recorded sample, in the operator's heading frame at the first sample turned to the
/// robot's world axes (x backward, y right, z up), replayed by linear interpolation and held
/// after the end. The Xsens joint angles of the spine, the neck and the arms come from the
/// segments' orientations (MvnSegmentPoses::upper_body_angles()), so the robot's torso, neck,
/// elbows and wrists follow the operator's (Eq. (2)); the legs' stay 0 (the controller places the
/// legs). Without those orientations in the recording, the postures are held.
class RecordedOperator {
 public:
  /// Throws Error for a recording without the segment columns MvnSegmentPoses needs, without a
  /// sample, or with a sample it refuses (non-finite, a pelvis quaternion that is not a unit one).
  explicit RecordedOperator(const Demonstration& poses) {
    const MvnSegmentPoses<double> mvn = [&] {
      try {
        return MvnSegmentPoses<double>(poses.names);
      } catch (const Error& e) {
        throw Error(poses.source + ": " + e.what());
      }
    }();
    if (poses.samples() == 0) throw Error(poses.source + ": no sample");
    points_.source = poses.source;
    points_.names = {"right_hand_x", "right_hand_y", "right_hand_z", "left_hand_x", "left_hand_y", "left_hand_z",
                     "com_x",        "com_y",        "left_foot_x",  "left_foot_y", "right_foot_x", "right_foot_y",
                     "pelvis_z"};
    for (int j = 0; j < 42; ++j) points_.names.push_back("mvn_angle_" + std::to_string(j));
    points_.time_s = poses.time_s;
    points_.values.resize(poses.samples(), Eigen::Index(points_.names.size()));
    HeadingFrame<double> frame;
    Eigen::VectorXd angles = Eigen::VectorXd::Zero(42);
    for (Eigen::Index k = 0; k < poses.samples(); ++k) {
      OperatorPoints<double> p;
      if (mvn.points(poses.values.row(k).transpose(), p) != Status::ok)
        throw Error(poses.source + ": sample " + std::to_string(k + 1) +
                    " is not a body pose (a value that is not finite, or a pelvis quaternion that is not a unit one)");
      if (mvn.has_upper_body() && mvn.upper_body_angles(poses.values.row(k).transpose(), angles) != Status::ok)
        throw Error(poses.source + ": sample " + std::to_string(k + 1) +
                    " has a segment orientation that is not finite or not a unit quaternion");
      if (k == 0) frame = HeadingFrame<double>::of(p);
      const OperatorPoints<double> l = frame.to_local(p);
      // Forward, left, up → the robot's backward, right, up.
      const Eigen::Vector3d flip(-1, -1, 1);
      points_.values.row(k) << (flip.cwiseProduct(l.right_hand)).transpose(), (flip.cwiseProduct(l.left_hand)).transpose(),
          -l.com.x(), -l.com.y(), -l.left_foot.x(), -l.left_foot.y(), -l.right_foot.x(), -l.right_foot.y(), l.pelvis_z,
          angles.transpose();
    }
  }

  [[nodiscard]] double duration_s() const noexcept { return points_.duration_s(); }
  [[nodiscard]] const std::string& source() const noexcept { return points_.source; }

  /// The operator t seconds after the recording's first sample.
  [[nodiscard]] HumanSample at(double t) const {
    Eigen::VectorXd v(points_.signals());
    points_.value_at(t, v);
    HumanSample h;
    h.right_hand = v.segment<3>(0);
    h.left_hand = v.segment<3>(3);
    h.com = v.segment<2>(6);
    h.left_foot = v.segment<2>(8);
    h.right_foot = v.segment<2>(10);
    h.pelvis_z = v(12);
    h.joints.head<42>() = v.segment<42>(13);  // MVN's first 14 joints: spine, neck, arms
    return h;
  }

 private:
  Demonstration points_;  ///< The points of every recorded sample, in the robot's world axes.
};

/// Retargets the operator to the iCub's 23 reference signals: hands by Cartesian scaling (the
/// paper's factor 0.4), waist height by the waist ratio (0.43, icub-kinematics.md §8.4), the CoM
/// by the normalised offset, the postures by the Xsens joint map (Eq. (2)).
class IcubRetargeting {
 public:
  explicit IcubRetargeting(const KinematicTree& model) : joints_(model, xsens_to_icub_map(), 66, icub::deg) {}

  /// Records the initial postures of operator and robot (Eq. (2)'s q_0H, q_0R, and the
  /// Cartesian start points).
  void start(const HumanSample& h0, const WholeBodyController& robot) {
    using namespace icub_signals;
    const auto y0 = robot.current_signals();
    waist0_r_ = y0(waist_z);
    waist0_h_ = h0.pelvis_z;
    q0_ = robot.q();
    if (is_error(right_.start(y0.segment<3>(r_hand_x), h0.right_hand)) ||
        is_error(left_.start(y0.segment<3>(l_hand_x), h0.left_hand)) ||
        is_error(com_.set_robot_feet(robot.state().frame_position(icub::left_sole).head<2>(),
                                     robot.state().frame_position(icub::right_sole).head<2>())) ||
        is_error(com_.start(y0.segment<2>(com_x), com_sample(h0))) || is_error(joints_.start(q0_, h0.joints)))
      throw Error("IcubRetargeting: the operator's first sample cannot be retargeted (a value that is not finite, or feet "
                  "that coincide)");
    q_ = q0_;
  }

  /// The 23 robot references for an operator sample; throws Error for a sample the retargeters
  /// refuse (non-finite values, coincident feet).
  [[nodiscard]] Eigen::Matrix<double, icub_signals::count, 1> map(const HumanSample& h) {
    using namespace icub_signals;
    Eigen::Matrix<double, count, 1> y;
    if (is_error(right_.map(h.right_hand, y.segment<3>(r_hand_x))) ||
        is_error(left_.map(h.left_hand, y.segment<3>(l_hand_x))) || is_error(com_.map(com_sample(h), y.segment<2>(com_x))) ||
        is_error(joints_.map(h.joints, q_)))
      throw Error("IcubRetargeting: the operator's sample cannot be retargeted (a value that is not finite, or feet that "
                  "coincide)");
    y(waist_z) = waist0_r_ + waist_ratio * (h.pelvis_z - waist0_h_);
    for (int s = neck_pitch; s < count; ++s) y(s) = q_(joint_of(s));
    return y;
  }

  static constexpr double waist_ratio = 0.43;

 private:
  /// The CoM retargeter's operator sample: CoM, left foot, right foot on the ground.
  [[nodiscard]] static Eigen::Matrix<double, 6, 1> com_sample(const HumanSample& h) {
    Eigen::Matrix<double, 6, 1> c;
    c << h.com, h.left_foot, h.right_foot;
    return c;
  }
  JointRetargeter<> joints_;
  CartesianRetargeter<> right_, left_;
  ComOffsetRetargeter<> com_;
  double waist0_r_ = 0, waist0_h_ = 1;
  Eigen::VectorXd q0_, q_;
};

}  // namespace prescient::demo
