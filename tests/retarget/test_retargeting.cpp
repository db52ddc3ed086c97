// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of retargeting: Eq. (2) on synthetic and recorded Xsens angles, Cartesian scaling,
/// the CoM normalised offset, and the Retargeter contract under bad input.
#include <prescient/io/csv.hpp>
#include <prescient/retarget/retargeting.hpp>

#include "../support/data_dir.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>

using namespace prescient;

TEST_CASE("the joint map implements Eq. (2) with the published signs", "[retarget]") {
  const auto model = icub::model();
  JointRetargeter r(model, xsens_to_icub_map(), 66, icub::deg);
  const Eigen::VectorXd q0 = icub::standing_posture();
  Eigen::VectorXd h0 = Eigen::VectorXd::Zero(66), h = h0, q(32);
  REQUIRE(r.start(q0, h0) == Status::ok);
  h(3 * 5 + 2) = 10;  // jC1Head.z = +10°  →  neck_pitch −10°
  h(3 * 1 + 2) = 4;   // jL4L3.z, jL1T12.z, jT9T8.z summed into torso_pitch
  h(3 * 2 + 2) = 3;
  h(3 * 3 + 2) = 2;
  h(3 * 8 + 2) = -7;  // jRightElbow.z −7°  →  r_elbow −7°
  REQUIRE(is_success(r.map(h, q)));
  CHECK(q(icub::neck_pitch) == Approx(q0(icub::neck_pitch) - 10 * icub::deg));
  CHECK(q(icub::torso_pitch) == Approx(q0(icub::torso_pitch) + 9 * icub::deg));
  CHECK(q(icub::r_elbow) == Approx(q0(icub::r_elbow) - 7 * icub::deg));
  CHECK(q(icub::l_elbow) == q0(icub::l_elbow));
  // Far outside the limits: clamped and reported.
  h(3 * 8 + 2) = 500;
  CHECK(r.map(h, q) == Status::saturated);
  CHECK(r.saturated());
  CHECK(q(icub::r_elbow) == Approx(model.joint(icub::r_elbow).upper_rad));
  const Eigen::VectorXd before = q;
  h(0) = std::nan("");
  CHECK(r.map(h, q) == Status::invalid_input);
  CHECK(q == before);
  CHECK_THROWS_WITH(JointRetargeter(model, {{0, {{70, 1.0}}}}, 66, 1.0), Catch::Contains("out of range"));
}

TEST_CASE("the joint map refuses what it cannot map, and leaves the output as it was", "[retarget]") {
  // Built from a temporary tree: the limits are copied, nothing dangles (the sanitizer build
  // would report a read of the freed tree).
  JointRetargeter r(icub::model(), xsens_to_icub_map(), 66, icub::deg);
  CHECK(r.operator_size() == 66);
  CHECK(r.robot_size() == 32);
  const Eigen::VectorXd q0 = icub::standing_posture();
  Eigen::VectorXd h = Eigen::VectorXd::Zero(66), q = Eigen::VectorXd::Constant(32, 7.0);
  const Eigen::VectorXd untouched = q;
  CHECK_FALSE(r.started());
  CHECK(r.map(h, q) == Status::not_initialised);  // no initial posture yet: Eq. (2) has no q_0
  CHECK(q == untouched);
  CHECK(r.start(q0, Eigen::VectorXd::Zero(65)) == Status::invalid_input);
  CHECK(r.start(q0.head(31), h) == Status::invalid_input);
  Eigen::VectorXd bad0 = q0;
  bad0(3) = std::numeric_limits<double>::infinity();
  CHECK(r.start(bad0, h) == Status::invalid_input);
  CHECK_FALSE(r.started());
  REQUIRE(r.start(q0, h) == Status::ok);
  CHECK(r.map(Eigen::VectorXd::Zero(67), q) == Status::invalid_input);
  Eigen::VectorXd q31(31);
  CHECK(r.map(h, q31) == Status::invalid_input);
  // Finite angles whose sum overflows (torso_pitch sums three components): refused, not a NaN
  // clamped into a joint.
  h(3 * 1 + 2) = h(3 * 2 + 2) = h(3 * 3 + 2) = 1e308;
  CHECK(r.map(h, q) == Status::invalid_input);
  CHECK(q == untouched);
  h(3 * 1 + 2) = 1e308, h(3 * 2 + 2) = -1e308, h(3 * 3 + 2) = 0;  // cancels exactly: a valid 0
  REQUIRE(r.map(h, q) == Status::ok);
  CHECK(q.isApprox(q0));
  // Bad maps and units are refused at construction.
  const auto model = icub::model();
  CHECK_THROWS_WITH(JointRetargeter(model, {{3, {{0, 1.0}}}, {3, {{1, 1.0}}}}, 66, 1.0), Catch::Contains("mapped twice"));
  CHECK_THROWS_WITH(JointRetargeter(model, {{32, {{0, 1.0}}}}, 66, 1.0), Catch::Contains("robot joint 32 out of range"));
  CHECK_THROWS_WITH(JointRetargeter(model, {{0, {{0, std::nan("")}}}}, 66, 1.0), Catch::Contains("non-finite sign"));
  CHECK_THROWS_WITH(JointRetargeter(model, {}, 66, std::numeric_limits<double>::infinity()), Catch::Contains("unit"));
  CHECK_THROWS_WITH(JointRetargeter(model, {}, 66, 0.0), Catch::Contains("unit"));
  CHECK_THROWS_WITH(JointRetargeter(model, {}, 0, 1.0), Catch::Contains("at least one operator component"));
}

TEST_CASE("recorded Xsens joint angles retarget to finite iCub joints within limits", "[retarget][data]") {
  PRESCIENT_REQUIRE_DATA();
  const auto demo = read_demonstration_csv(test::data_dir() / "promp-putasidebox" / "joint_angles" / "demo01.csv");
  REQUIRE(demo.signals() == 66);
  const auto model = icub::model();
  JointRetargeter r(model, xsens_to_icub_map(), 66, icub::deg);
  REQUIRE(r.start(icub::standing_posture(), demo.values.row(0).transpose()) == Status::ok);
  Eigen::VectorXd q(32);
  double moved = 0;
  long saturated = 0;
  for (Eigen::Index k = 0; k < demo.samples(); ++k) {
    const Status st = r.map(demo.values.row(k).transpose(), q);
    REQUIRE(is_success(st));
    saturated += st == Status::saturated;
    for (int j = 0; j < 32; ++j) {
      REQUIRE(q(j) >= model.joint(j).lower_rad);
      REQUIRE(q(j) <= model.joint(j).upper_rad);
    }
    moved = std::max(moved, std::abs(q(icub::torso_pitch) - icub::standing_posture()(icub::torso_pitch)));
    if (k == 0) CHECK(q.isApprox(icub::standing_posture()));  // the initial posture maps to q_R0
  }
  CAPTURE(moved, saturated);
  CHECK(moved > 10 * icub::deg);  // the box is put aside with a clear torso motion
}

TEST_CASE("Cartesian scaling maps displacements by the factor", "[retarget]") {
  CartesianRetargeter r;  // 0.4, the paper's factor
  Eigen::Vector3d p(9, 9, 9);
  CHECK(r.map(Eigen::Vector3d(1, 1, 1), p) == Status::not_initialised);
  CHECK(p == Eigen::Vector3d(9, 9, 9));
  REQUIRE(r.start(Eigen::Vector3d(0.1, 0.2, 0.3), Eigen::Vector3d(1, 1, 1)) == Status::ok);
  REQUIRE(r.map(Eigen::Vector3d(1, 1, 1), p) == Status::ok);
  CHECK(p.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  REQUIRE(r.map(Eigen::Vector3d(1.5, 0, 1), p) == Status::ok);
  CHECK(p.isApprox(Eigen::Vector3d(0.3, -0.2, 0.3)));
  const Eigen::Vector3d before = p;
  CHECK(r.map(Eigen::Vector3d(std::nan(""), 0, 0), p) == Status::invalid_input);
  CHECK(r.map(Eigen::Vector2d(0, 0), p) == Status::invalid_input);
  CHECK(p == before);
  CartesianRetargeter far;
  REQUIRE(far.start(Eigen::Vector3d::Zero(), Eigen::Vector3d(1e308, 0, 0)) == Status::ok);
  CHECK(far.map(Eigen::Vector3d(-1e308, 0, 0), p) == Status::invalid_input);  // p − p_H0 overflows
  CHECK(p == before);
  CHECK(r.start(Eigen::Vector3d(0, 0, std::nan("")), Eigen::Vector3d::Zero()) == Status::invalid_input);
  REQUIRE(r.map(Eigen::Vector3d(1, 1, 1), p) == Status::ok);  // the refused start changed nothing
  CHECK(p.isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  // Any dimension; the float instantiation gives the same figures to float precision.
  CartesianRetargeter<float> planar(0.5, 2);
  Eigen::Vector2f q;
  REQUIRE(planar.start(Eigen::Vector2f(1, 2), Eigen::Vector2f(0, 0)) == Status::ok);
  REQUIRE(planar.map(Eigen::Vector2f(2, -2), q) == Status::ok);
  CHECK(q.isApprox(Eigen::Vector2f(2, 1)));
  CHECK_THROWS(CartesianRetargeter(0.0));
  CHECK_THROWS(CartesianRetargeter(std::numeric_limits<double>::infinity()));
  CHECK_THROWS(CartesianRetargeter(0.4, 0));
}

TEST_CASE("the CoM normalised offset is 0 over the left foot, 1 over the right, 0.5 between", "[retarget]") {
  using Com = ComOffsetRetargeter<double>;
  const Eigen::Vector2d lh(0, -0.15), rh(0, 0.15), lr(0.01, -0.07), rr(0.01, 0.07);
  CHECK(Com::offsets(lh, lh, rh, 1).first == Approx(0));
  CHECK(Com::offsets(rh, lh, rh, 1).first == Approx(1));
  CHECK(Com::offsets({0.0, 0.0}, lh, rh, 1).first == Approx(0.5));
  Com c;
  CHECK(c.place({0.0, 0.0}, lh, rh, lr, rr).isApprox(Eigen::Vector2d(0.01, 0.0)));
  CHECK(c.place({0.0, 0.075}, lh, rh, lr, rr).isApprox(Eigen::Vector2d(0.01, 0.035)));
  // Across the line: the operator's full forward shift maps to the robot's.
  const Eigen::Vector2d across = c.place({-0.12, 0.0}, lh, rh, lr, rr);
  CHECK(std::abs(across.x() - 0.01) == Approx(c.robot_max_across_m()));
  bool clamped = false;
  CHECK(c.place({-5.0, 9.0}, lh, rh, lr, rr, &clamped).allFinite());
  CHECK(clamped);
}

TEST_CASE("the CoM retargeter keeps the robot's initial CoM and moves it by the offsets' change", "[retarget]") {
  ComOffsetRetargeter c;
  const auto sample = [](double cx, double cy) {
    Eigen::Matrix<double, 6, 1> h;
    h << cx, cy, 0, -0.15, 0, 0.15;  // CoM, left foot, right foot
    return h;
  };
  const Eigen::Vector2d robot0(0.005, 0.002);  // the robot's CoM is not over its feet' middle
  Eigen::Vector2d out(3, 3);
  CHECK(c.map(sample(0, 0), out) == Status::not_initialised);
  CHECK(out == Eigen::Vector2d(3, 3));
  CHECK(c.start(robot0, sample(0.01, 0.0)) == Status::not_initialised);  // no soles yet
  CHECK(c.set_robot_feet({0.01, -0.07}, {0.01, -0.07}) == Status::invalid_input);
  CHECK(c.set_robot_feet({0.01, -0.07}, {std::nan(""), 0.07}) == Status::invalid_input);
  CHECK_FALSE(c.robot_feet_set());
  REQUIRE(c.set_robot_feet({0.01, -0.07}, {0.01, 0.07}) == Status::ok);
  REQUIRE(c.start(robot0, sample(0.01, 0.0)) == Status::ok);
  REQUIRE(c.map(sample(0.01, 0.0), out) == Status::ok);
  CHECK(out.isApprox(robot0));  // no jump when teleoperation starts
  // Half-way to the right foot (o from 0.5 to 0.75): the robot moves a quarter of its 0.14 m
  // feet line; 0.01 m backwards across the line is 1/12 of the operator's 0.12 m, 1/12 of 0.04 m.
  REQUIRE(c.map(sample(0.0, 0.075), out) == Status::ok);
  CHECK(out.x() == Approx(0.005 - 0.04 / 12));
  CHECK(out.y() == Approx(0.002 + 0.035));
  REQUIRE(c.map(sample(0.01, 3.0), out) == Status::saturated);  // beyond the right foot: clamped
  CHECK(out.y() == Approx(0.002 + 0.07));
  const Eigen::Vector2d before = out;
  auto same_feet = sample(0, 0);
  same_feet.segment<2>(4) = same_feet.segment<2>(2);
  CHECK(c.map(same_feet, out) == Status::invalid_input);
  auto nan = sample(0, 0);
  nan(1) = std::nan("");
  CHECK(c.map(nan, out) == Status::invalid_input);
  CHECK(c.map(sample(0, 0).head<4>(), out) == Status::invalid_input);
  CHECK(out == before);
  CHECK(c.start(robot0, same_feet) == Status::invalid_input);
  CHECK(c.start(Eigen::Vector3d(0, 0, 0), sample(0, 0)) == Status::invalid_input);
  // Soles moved after the start: the first sample is placed between the new ones, so it still
  // maps to c_R0.
  REQUIRE(c.set_robot_feet({0.02, -0.08}, {0.02, 0.08}) == Status::ok);
  REQUIRE(c.map(sample(0.01, 0.0), out) == Status::ok);
  CHECK(out.isApprox(robot0));
  REQUIRE(c.map(sample(0.0, 0.075), out) == Status::ok);
  CHECK(out.y() == Approx(0.002 + 0.04));
  CHECK_THROWS(ComOffsetRetargeter(0.0, 0.04));
  CHECK_THROWS(ComOffsetRetargeter(0.12, std::nan("")));
}

namespace {
/// A value of random sign and magnitude 10^e, e uniform in [−300, 300], or a non-finite one.
double wild(std::mt19937& rng) {
  std::uniform_real_distribution<double> e(-300, 300), u(0, 1);
  const double p = u(rng);
  if (p < 0.02) return std::nan("");
  if (p < 0.04) return (p < 0.03 ? 1 : -1) * std::numeric_limits<double>::infinity();
  if (p < 0.3) return 0.0;
  return (u(rng) < 0.5 ? -1 : 1) * std::pow(10.0, e(rng));
}

/// Feeds `r` random starts and samples of wild values: every call either succeeds with a finite
/// output or fails with the output unchanged. Returns the number of successful maps.
template <Retargeter R>
long wild_samples(R& r, std::mt19937& rng) {
  if constexpr (requires { r.set_robot_feet(Eigen::Vector2d(), Eigen::Vector2d()); })
    REQUIRE(r.set_robot_feet({0.01, -0.07}, {0.01, 0.07}) == Status::ok);
  using V = typename R::Vector;
  V robot0(r.robot_size()), op(r.operator_size()), out(r.robot_size());
  long mapped = 0;
  for (int trial = 0; trial < 400; ++trial) {
    for (Eigen::Index i = 0; i < robot0.size(); ++i) robot0(i) = trial % 2 ? wild(rng) : 0.1 * double(i + 1);
    for (Eigen::Index i = 0; i < op.size(); ++i) op(i) = trial % 3 ? wild(rng) : 0.05 * double(i);
    static_cast<void>(r.start(robot0, op));
    for (int k = 0; k < 20; ++k) {
      for (Eigen::Index i = 0; i < op.size(); ++i)
        if (k % 2 == 0 || i % 3 == 0) op(i) = wild(rng);
      out.setConstant(-12345.0);
      const V before = out;
      const Status st = r.map(op, out);
      if (is_error(st)) {
        REQUIRE(out == before);
      } else {
        REQUIRE(out.allFinite());
        ++mapped;
      }
    }
  }
  return mapped;
}
}  // namespace

TEST_CASE("every retargeter gives a finite output or an error for wild input", "[retarget]") {
  std::mt19937 rng(20261221);
  JointRetargeter joints(icub::model(), xsens_to_icub_map(), 66, icub::deg);
  CartesianRetargeter hand;
  ComOffsetRetargeter com;
  const long j = wild_samples(joints, rng), h = wild_samples(hand, rng), c = wild_samples(com, rng);
  CAPTURE(j, h, c);
  // Each saw both outcomes: the sweep reaches the successful and the refused paths.
  CHECK(j > 0);
  CHECK(h > 0);
  CHECK(c > 0);
  CHECK(j < 8000);
  CHECK(h < 8000);
  CHECK(c < 8000);
}
