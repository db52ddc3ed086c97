// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the operator's points from Xsens MVN segment poses: the centre of mass's
/// identities, invariance to the operator's place and facing, bad input, and the recorded poses.
#include <prescient/io/csv.hpp>
#include <prescient/retarget/mvn_body.hpp>

#include "../support/data_dir.hpp"

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <algorithm>
#include <limits>
#include <random>
#include <string>
#include <vector>

using namespace prescient;

namespace mvn_test {

using Poses = MvnSegmentPoses<double>;

/// MVN's 23 segments, in its export order, 7 columns each (as the recorded files have them).
const std::vector<std::string>& all_segments() {
  static const std::vector<std::string> s = {
      "Pelvis",        "L5",           "L3",           "T12",          "T8",           "Neck",
      "Head",          "RightShoulder", "RightUpperArm", "RightForeArm", "RightHand",   "LeftShoulder",
      "LeftUpperArm",  "LeftForeArm",  "LeftHand",     "RightUpperLeg", "RightLowerLeg", "RightFoot",
      "RightToe",      "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",     "LeftToe"};
  return s;
}

std::vector<std::string> columns() {
  std::vector<std::string> c;
  for (const auto& s : all_segments())
    for (const char* v : {"_px", "_py", "_pz", "_qw", "_qx", "_qy", "_qz"}) c.push_back(s + v);
  return c;
}

Eigen::Index col(const std::string& name) {
  const auto c = columns();
  for (std::size_t i = 0; i < c.size(); ++i)
    if (c[i] == name) return Eigen::Index(i);
  FAIL("no column " << name);
  return -1;
}

void set_position(Eigen::VectorXd& sample, const std::string& segment, const Eigen::Vector3d& p) {
  for (int c = 0; c < 3; ++c) sample(col(segment + "_p" + "xyz"[c])) = p(c);
}

/// A standing body, facing +x, with its own random variations, every quaternion the identity
/// turned by `yaw` about z.
Eigen::VectorXd body(std::uint32_t seed, double yaw = 0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  Eigen::VectorXd s = Eigen::VectorXd::Zero(Eigen::Index(columns().size()));
  const std::pair<const char*, Eigen::Vector3d> points[] = {
      {"Pelvis", {0, 0, 1.0}},          {"L5", {0, 0, 1.1}},               {"L3", {0, 0, 1.2}},
      {"T12", {0, 0, 1.3}},             {"T8", {0, 0, 1.4}},               {"Neck", {0, 0, 1.5}},
      {"Head", {0, 0, 1.6}},            {"RightShoulder", {0, -0.05, 1.45}}, {"RightUpperArm", {0, -0.2, 1.45}},
      {"RightForeArm", {0, -0.2, 1.15}}, {"RightHand", {0.25, -0.2, 1.1}}, {"LeftShoulder", {0, 0.05, 1.45}},
      {"LeftUpperArm", {0, 0.2, 1.45}}, {"LeftForeArm", {0, 0.2, 1.15}},   {"LeftHand", {0.25, 0.2, 1.1}},
      {"RightUpperLeg", {0, -0.1, 0.95}}, {"RightLowerLeg", {0, -0.1, 0.5}}, {"RightFoot", {0, -0.1, 0.1}},
      {"RightToe", {0.15, -0.1, 0.02}}, {"LeftUpperLeg", {0, 0.1, 0.95}},  {"LeftLowerLeg", {0, 0.1, 0.5}},
      {"LeftFoot", {0, 0.1, 0.1}},      {"LeftToe", {0.15, 0.1, 0.02}}};
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (const auto& [name, p] : points) set_position(s, name, turn * (p + Eigen::Vector3d(u(rng), u(rng), u(rng))));
  for (const auto& seg : all_segments()) {
    s(col(seg + "_qw")) = std::cos(yaw / 2);
    s(col(seg + "_qz")) = std::sin(yaw / 2);
  }
  return s;
}

Eigen::Vector3d position(const Eigen::VectorXd& sample, const std::string& segment) {
  return {sample(col(segment + "_px")), sample(col(segment + "_py")), sample(col(segment + "_pz"))};
}

}  // namespace mvn_test
using namespace mvn_test;

TEST_CASE("the centre of mass is a weighted mean of the segments' points with weights summing to 1", "[retarget][mvn]") {
  const Poses poses(columns());
  // The body fractions add up to the whole body (Winter's table).
  double total = Poses::trunk_mass_fraction + Poses::head_neck_mass_fraction;
  for (const auto& m : Poses::limbs()) total += m.mass_fraction;
  CHECK(total == Approx(1.0).epsilon(1e-12));
  // Every segment at one point: the centre of mass is that point.
  Eigen::VectorXd s = body(1);
  const Eigen::Vector3d p(0.3, -1.2, 0.8);
  for (const auto& seg : all_segments()) set_position(s, seg, p);
  OperatorPoints<double> out;
  REQUIRE(poses.points(s, out) == Status::ok);
  CHECK((out.com - p).norm() < 1e-12);
  // Moving one wrist by d moves the centre of mass by (hand + the forearm's distal share) d, and
  // that hand by d; moving a knee moves it by (thigh's distal + leg's proximal share) d.
  s = body(2);
  REQUIRE(poses.points(s, out) == Status::ok);
  const OperatorPoints<double> before = out;
  const Eigen::Vector3d d(0.1, -0.3, 0.2);
  set_position(s, "RightHand", position(s, "RightHand") + d);
  REQUIRE(poses.points(s, out) == Status::ok);
  CHECK((out.com - before.com - (0.006 + 0.016 * 0.430) * d).norm() < 1e-12);
  CHECK((out.right_hand - before.right_hand - d).norm() < 1e-12);
  CHECK((out.left_hand - before.left_hand).norm() == 0);
  set_position(s, "LeftLowerLeg", position(s, "LeftLowerLeg") + d);
  const Eigen::Vector3d com_hand = out.com;
  REQUIRE(poses.points(s, out) == Status::ok);
  CHECK((out.com - com_hand - (0.100 * 0.433 + 0.0465 * (1 - 0.433)) * d).norm() < 1e-12);
  // A segment the estimate does not use (T8) does not move it.
  set_position(s, "T8", position(s, "T8") + d);
  const Eigen::Vector3d com_knee = out.com;
  REQUIRE(poses.points(s, out) == Status::ok);
  CHECK(out.com == com_knee);
}

TEST_CASE("the operator's points in their own heading frame do not depend on their place and facing", "[retarget][mvn]") {
  const Poses poses(columns());
  for (std::uint32_t seed = 1; seed <= 20; ++seed) {
    OperatorPoints<double> a, b;
    REQUIRE(poses.points(body(seed), a) == Status::ok);
    CHECK(a.heading_rad == Approx(0).margin(1e-15));
    const double yaw = -3.0 + 0.3 * seed;
    Eigen::VectorXd moved = body(seed, yaw);
    const Eigen::Vector3d shift(2.0 - 0.2 * seed, -5.0 + seed, 0.0);
    for (const auto& seg : all_segments()) set_position(moved, seg, position(moved, seg) + shift);
    REQUIRE(poses.points(moved, b) == Status::ok);
    CAPTURE(seed, yaw);
    CHECK(std::remainder(b.heading_rad - yaw, 2 * M_PI) == Approx(0).margin(1e-12));
    const auto la = HeadingFrame<double>::of(a).to_local(a), lb = HeadingFrame<double>::of(b).to_local(b);
    CHECK((la.right_hand - lb.right_hand).norm() < 1e-12);
    CHECK((la.left_hand - lb.left_hand).norm() < 1e-12);
    CHECK((la.com - lb.com).norm() < 1e-12);
    CHECK((la.right_foot - lb.right_foot).norm() < 1e-12);
    CHECK((la.left_foot - lb.left_foot).norm() < 1e-12);
    CHECK(la.pelvis_z == Approx(lb.pelvis_z).epsilon(1e-14));
    CHECK(std::abs(la.heading_rad) < 1e-12);
    CHECK(std::abs(lb.heading_rad) < 1e-12);
    // In the operator's frame, forward is +x and left is +y, and the frame's origin lies between the feet.
    CHECK(la.right_hand.x() > 0.05);
    CHECK(la.left_hand.y() > la.right_hand.y() + 0.2);
    CHECK((la.right_foot + la.left_foot).norm() < 1e-12);
  }
}

TEST_CASE("MVN segment poses: missing columns and bad samples are refused", "[retarget][mvn][errors]") {
  auto c = columns();
  c.erase(c.begin() + col("LeftToe_pz"));
  c.erase(c.begin() + col("Pelvis_qx"));
  CHECK_THROWS_WITH(Poses(c), Catch::Contains("2 of the columns it needs are missing") && Catch::Contains("LeftToe_pz") &&
                                  Catch::Contains("Pelvis_qx"));
  c = columns();
  c.push_back("Head_px");
  CHECK_THROWS_WITH(Poses(c), Catch::Contains("Head_px appears twice"));
  CHECK_THROWS_WITH(Poses({"t", "x"}), Catch::Contains("52 of the columns"));

  const Poses poses(columns());
  CHECK(poses.columns() == Eigen::Index(columns().size()));
  OperatorPoints<double> out, kept;
  REQUIRE(poses.points(body(3), out) == Status::ok);
  kept = out;
  const auto unchanged = [&] {
    CHECK(out.com == kept.com);
    CHECK(out.right_hand == kept.right_hand);
    CHECK(out.heading_rad == kept.heading_rad);
  };
  CHECK(poses.points(Eigen::VectorXd::Zero(5), out) == Status::invalid_input);
  unchanged();
  for (const char* bad : {"RightHand_py", "LeftToe_pz", "Pelvis_qw", "Pelvis_qz"}) {
    for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      Eigen::VectorXd s = body(3);
      s(col(bad)) = v;
      CAPTURE(bad, v);
      CHECK(poses.points(s, out) == Status::invalid_input);
      unchanged();
    }
  }
  // A non-finite value in a column the estimate does not read is not looked at.
  Eigen::VectorXd s = body(3);
  s(col("T8_px")) = std::numeric_limits<double>::quiet_NaN();
  CHECK(poses.points(s, out) == Status::ok);
  // A quaternion scaled by 180/π (a rad-to-deg conversion applied to it), or a zero one.
  s = body(3);
  for (const char* q : {"Pelvis_qw", "Pelvis_qx", "Pelvis_qy", "Pelvis_qz"}) s(col(q)) *= 180 / M_PI;
  CHECK(poses.points(s, out) == Status::invalid_input);
  unchanged();
  for (const char* q : {"Pelvis_qw", "Pelvis_qx", "Pelvis_qy", "Pelvis_qz"}) s(col(q)) = 0;
  CHECK(poses.points(s, out) == Status::invalid_input);
  // The pelvis's forward axis pointing straight up: no heading.
  s = body(3);
  s(col("Pelvis_qw")) = std::sqrt(0.5);
  s(col("Pelvis_qz")) = 0;
  s(col("Pelvis_qy")) = -std::sqrt(0.5);
  CHECK(poses.points(s, out) == Status::invalid_input);
  unchanged();
  // A norm off by less than 1 % is read as the unit quaternion it rounds to.
  s = body(3, 0.4);
  for (const char* q : {"Pelvis_qw", "Pelvis_qz"}) s(col(q)) *= 1.004;
  REQUIRE(poses.points(s, out) == Status::ok);
  CHECK(out.heading_rad == Approx(0.4).epsilon(1e-12));
}

TEST_CASE("the upper body's joint angles are recovered from the segments' orientations", "[retarget][mvn]") {
  const Poses poses(columns());
  REQUIRE(poses.has_upper_body());
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto turn = [](const Eigen::Vector3d& a_deg) {  // R_y(z) R_x(x) R_z(y), MVN's axes
    const double d = M_PI / 180;
    return Eigen::Matrix3d(Eigen::AngleAxisd(a_deg.z() * d, Eigen::Vector3d::UnitY()) *
                           Eigen::AngleAxisd(a_deg.x() * d, Eigen::Vector3d::UnitX()) *
                           Eigen::AngleAxisd(a_deg.y() * d, Eigen::Vector3d::UnitZ()));
  };
  const auto names = Poses::upper_body_segment_names();
  const auto set_orientation = [&](Eigen::VectorXd& s, std::size_t segment, const Eigen::Matrix3d& r) {
    const Eigen::Quaterniond q(r);
    const std::string n = names[segment];
    s(col(n + "_qw")) = q.w();
    s(col(n + "_qx")) = q.x();
    s(col(n + "_qy")) = q.y();
    s(col(n + "_qz")) = q.z();
  };
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::VectorXd s = body(std::uint32_t(trial));
    Eigen::VectorXd expected(42), got(42);
    // A random pelvis, then each joint's angles (the middle one within ±80 degrees): the child's
    // orientation R_c = R_p F_p R F_cᵀ, in the joints' order (every parent comes first).
    std::array<Eigen::Matrix3d, Poses::upper_body_segment_count> r;
    r[0] = Eigen::Quaterniond::UnitRandom().toRotationMatrix();
    set_orientation(s, 0, r[0]);
    for (std::size_t j = 0; j < Poses::upper_body_joint_count; ++j) {
      const auto& joint = Poses::upper_body_joints()[j];
      const Eigen::Vector3d a(80 * u(rng), 170 * u(rng), 170 * u(rng));
      expected.segment<3>(Eigen::Index(3 * j)) = a;
      const Eigen::Matrix3d fp = Poses::upper_body_frames()[joint.parent_frame].cast<double>();
      const Eigen::Matrix3d fc = Poses::upper_body_frames()[joint.child_frame].cast<double>();
      CHECK(fp.determinant() == 1);
      CHECK((fp * fp.transpose() - Eigen::Matrix3d::Identity()).norm() == 0);
      r[joint.child] = r[joint.parent] * fp * turn(a) * fc.transpose();
      set_orientation(s, joint.child, r[joint.child]);
    }
    REQUIRE(poses.upper_body_angles(s, got) == Status::ok);
    CAPTURE(trial);
    CHECK((got - expected).cwiseAbs().maxCoeff() < 1e-8);
  }
  // One joint at a time: a pure bend forward about the lateral axis is z, a pure twist about the
  // vertical is y, a pure lean about the forward axis is x.
  Eigen::VectorXd s = body(1), got(42);
  s(col("L5_qw")) = std::cos(0.1);
  s(col("L5_qy")) = std::sin(0.1);  // 0.2 rad about y (left): the trunk bends forward
  REQUIRE(poses.upper_body_angles(s, got) == Status::ok);
  CHECK(got(2) == Approx(0.2 * 180 / M_PI).epsilon(1e-12));
  CHECK(std::abs(got(0)) + std::abs(got(1)) < 1e-12);
  CHECK(std::abs(got(5)) == Approx(0.2 * 180 / M_PI).epsilon(1e-12));  // L5 → L3 undoes it
  // Bad input: sizes, a non-finite or scaled quaternion; out unchanged. No arm columns.
  const Eigen::VectorXd kept = got;
  CHECK(poses.upper_body_angles(s.head(10), got) == Status::invalid_input);
  Eigen::VectorXd short_out(41);
  CHECK(poses.upper_body_angles(s, short_out) == Status::invalid_input);
  Eigen::VectorXd bad = s;
  bad(col("T12_qx")) = std::numeric_limits<double>::quiet_NaN();
  CHECK(poses.upper_body_angles(bad, got) == Status::invalid_input);
  bad = s;
  for (const char* c : {"LeftHand_qw", "LeftHand_qx", "LeftHand_qy", "LeftHand_qz"}) bad(col(c)) *= 180 / M_PI;
  CHECK(poses.upper_body_angles(bad, got) == Status::invalid_input);
  CHECK(got == kept);
  auto c = columns();
  c.erase(c.begin() + col("RightForeArm_qz"));
  const Poses no_arm(c);
  CHECK_FALSE(no_arm.has_upper_body());
  Eigen::VectorXd shorter(s.size() - 1);
  shorter << s.head(col("RightForeArm_qz")), s.tail(s.size() - col("RightForeArm_qz") - 1);
  OperatorPoints<double> p;
  CHECK(no_arm.points(shorter, p) == Status::ok);
  CHECK(no_arm.upper_body_angles(shorter, got) == Status::not_initialised);
  CHECK(got == kept);
}

TEST_CASE("the upper body's joint angles from recorded segment poses are the ones MVN recorded", "[retarget][mvn][data]") {
  PRESCIENT_REQUIRE_DATA();
  // The joint_angles files hold MVN's joint angles of the same ten trials, sampled at other
  // instants: aligned by normalised time, the two agree. The arms' axes were found on demos 1, 5
  // and 9; the other seven check them.
  const Task poses_task = read_task_folder(test::data_dir() / "promp-putasidebox" / "segment_poses");
  const Task angles_task = read_task_folder(test::data_dir() / "promp-putasidebox" / "joint_angles");
  REQUIRE(poses_task.demonstrations.size() == angles_task.demonstrations.size());
  const Poses poses(poses_task.demonstrations.front().names);
  REQUIRE(poses.has_upper_body());
  std::vector<double> errors[2];  // the spine and neck, the arms
  for (std::size_t d = 0; d < poses_task.demonstrations.size(); ++d) {
    const Demonstration& a = poses_task.demonstrations[d];
    const Demonstration& b = angles_task.demonstrations[d];
    for (std::size_t j = 0; j < Poses::upper_body_joint_count; ++j)  // MVN's order: these 14 joints first
      REQUIRE(b.names[3 * j] == std::string(Poses::upper_body_joints()[j].name) + "_x");
    Eigen::VectorXd got(42), recorded(b.signals());
    for (Eigen::Index k = 0; k < a.samples(); ++k) {
      REQUIRE(poses.upper_body_angles(a.values.row(k).transpose(), got) == Status::ok);
      b.value_at(double(k) / double(a.samples() - 1) * b.duration_s(), recorded);
      for (Eigen::Index i = 0; i < 42; ++i) errors[i < 18 ? 0 : 1].push_back(std::abs(got(i) - recorded(i)));
    }
  }
  for (auto& e : errors) {
    std::sort(e.begin(), e.end());
    const double median = e[e.size() / 2], p95 = e[e.size() * 95 / 100], worst = e.back();
    CAPTURE(e.size(), median, p95, worst);
    CHECK(median < 0.2);
    CHECK(p95 < 1.5);
    CHECK(worst < 10.0);
  }
}

TEST_CASE("recorded Xsens segment poses give a standing operator's points in every sample", "[retarget][mvn][data]") {
  PRESCIENT_REQUIRE_DATA();
  const Task task = read_task_folder(test::data_dir() / "promp-putasidebox" / "segment_poses");
  REQUIRE(task.demonstrations.size() == 10);
  const Poses poses(task.demonstrations.front().names);
  for (const Demonstration& d : task.demonstrations) {
    CAPTURE(d.source);
    OperatorPoints<double> p;
    REQUIRE(poses.points(d.values.row(0).transpose(), p) == Status::ok);
    const HeadingFrame<double> frame = HeadingFrame<double>::of(p);
    const auto start = frame.to_local(p);
    // Standing at the start, holding the box in front: the centre of mass between the feet and
    // a little above the pelvis's origin, the hands in front at chest height, the feet apart.
    CHECK(std::abs(start.com.y()) < 0.05);
    CHECK(std::abs(start.com.x()) < 0.15);
    CHECK(start.com.z() > 0.85);
    CHECK(start.com.z() < 1.15);
    CHECK(std::abs(start.com.z() - start.pelvis_z) < 0.15);
    CHECK(start.right_hand.x() > 0.3);
    CHECK(start.left_hand.y() > start.right_hand.y());
    CHECK(start.right_hand.z() > 1.1);
    CHECK((start.left_foot - start.right_foot).norm() > 0.2);
    CHECK(start.left_foot.y() > start.right_foot.y());
    double turned = 0, lowest_hand = start.right_hand.z();
    for (Eigen::Index k = 0; k < d.samples(); ++k) {
      REQUIRE(poses.points(d.values.row(k).transpose(), p) == Status::ok);
      const auto l = frame.to_local(p);
      REQUIRE(l.com.allFinite());
      // The centre of mass stays over the (unmoving) feet.
      CHECK(std::abs(l.com.y()) < 0.2);
      turned = std::max(turned, std::abs(l.heading_rad));
      lowest_hand = std::min(lowest_hand, l.right_hand.z());
    }
    // The box is put aside: the pelvis turns and the hands go down.
    CHECK(turned > 0.3);
    CHECK(lowest_hand < start.right_hand.z() - 0.5);
  }
}

#include "icub/operator.hpp"

TEST_CASE("the iCub demo's recorded operator replays segment poses in the robot's axes", "[retarget][mvn]") {
  // A synthetic recording, 1 s at 100 Hz, of an operator facing 0.5 rad left of the room's x axis:
  // the right wrist moves 0.3 m forward (along their heading) and the trunk bends by 0.2 rad.
  const double yaw = 0.5;
  Demonstration poses;
  poses.source = "synthetic poses";
  poses.names = columns();
  poses.time_s = Eigen::VectorXd::LinSpaced(101, 2.0, 3.0);  // does not start at 0
  poses.values.resize(101, Eigen::Index(poses.names.size()));
  const Eigen::Vector2d forward(std::cos(yaw), std::sin(yaw));
  for (Eigen::Index k = 0; k < 101; ++k) {
    Eigen::VectorXd s = body(4, yaw);
    const double f = double(k) / 100;
    Eigen::Vector3d hand = position(s, "RightHand");
    hand.head<2>() += 0.3 * f * forward;
    set_position(s, "RightHand", hand);
    // L5 bent about the operator's lateral (left) axis, world frame: q = q_yaw · q_bend.
    const Eigen::Quaterniond q = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) *
                                 Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * f, Eigen::Vector3d::UnitY()));
    s(col("L5_qw")) = q.w(), s(col("L5_qx")) = q.x(), s(col("L5_qy")) = q.y(), s(col("L5_qz")) = q.z();
    poses.values.row(k) = s.transpose();
  }
  const demo::RecordedOperator op(poses);
  CHECK(op.duration_s() == Approx(1.0));
  CHECK(op.source() == "synthetic poses");
  const demo::HumanSample h0 = op.at(0), h1 = op.at(1), half = op.at(0.505), late = op.at(7);
  // Forward is the robot's −x: the wrist's 0.3 m forward is −0.3 m in x, nothing sideways or up.
  CHECK((h1.right_hand - h0.right_hand - Eigen::Vector3d(-0.3, 0, 0)).norm() < 1e-12);
  CHECK((h1.left_hand - h0.left_hand).norm() < 1e-12);
  // The right foot is on the robot's right (+y), the left on its left; the origin between them.
  CHECK(h0.right_foot.y() > h0.left_foot.y() + 0.1);
  CHECK((h0.right_foot + h0.left_foot).norm() < 1e-12);
  // Replayed by linear interpolation and held after the end.
  CHECK((half.right_hand - (h0.right_hand + 0.505 * (h1.right_hand - h0.right_hand))).norm() < 1e-12);
  CHECK((late.right_hand - h1.right_hand).norm() == 0);
  // The bend is jL5S1's lateral angle (z) and, undone above, jL4L3's; the rest stays 0.
  CHECK(h1.joints(2) == Approx(0.2 * 180 / M_PI).epsilon(1e-9));
  CHECK(h1.joints(5) == Approx(-0.2 * 180 / M_PI).epsilon(1e-9));
  CHECK(std::abs(h0.joints(2)) < 1e-9);
  CHECK(h1.joints.tail(24).cwiseAbs().maxCoeff() == 0);  // the legs are not computed

  // A recording it refuses names itself and the sample.
  Demonstration bad = poses;
  bad.values(50, col("LeftHand_qx")) = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH(demo::RecordedOperator(bad), Catch::Contains("synthetic poses: sample 51"));
  bad = poses;
  bad.values(7, col("Pelvis_qw")) *= 60;
  CHECK_THROWS_WITH(demo::RecordedOperator(bad), Catch::Contains("synthetic poses: sample 8"));
  bad = poses;
  bad.names[std::size_t(col("Head_pz"))] = "Head_height";
  CHECK_THROWS_WITH(demo::RecordedOperator(bad), Catch::Contains("synthetic poses: MvnSegmentPoses: 1 of the columns"));
  bad = poses;
  bad.time_s.resize(0);
  bad.values.resize(0, bad.values.cols());
  CHECK_THROWS_WITH(demo::RecordedOperator(bad), Catch::Contains("synthetic poses: no sample"));
}
