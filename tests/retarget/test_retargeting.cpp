// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of retargeting: Eq. (2) on synthetic and recorded Xsens angles, Cartesian scaling,
/// the CoM normalised offset.
#include <prescient/io/csv.hpp>
#include <prescient/retarget/retargeting.hpp>

#include "../support/data_dir.hpp"

#include <catch2/catch.hpp>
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
  CHECK(q(icub::r_elbow) == Approx(model.joint(icub::r_elbow).upper_rad));
  h(0) = std::nan("");
  CHECK(r.map(h, q) == Status::invalid_input);
  CHECK_THROWS_WITH(JointRetargeter(model, {{0, {{70, 1.0}}}}, 66, 1.0), Catch::Contains("out of range"));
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
  r.start({0.1, 0.2, 0.3}, {1, 1, 1});
  CHECK(r.map({1, 1, 1}).isApprox(Eigen::Vector3d(0.1, 0.2, 0.3)));
  CHECK(r.map({1.5, 0, 1}).isApprox(Eigen::Vector3d(0.3, -0.2, 0.3)));
  CHECK_THROWS(CartesianRetargeter(0.0));
}

TEST_CASE("the CoM normalised offset is 0 over the left foot, 1 over the right, 0.5 between", "[retarget]") {
  ComOffsetRetargeter c;
  const Eigen::Vector2d lh(0, -0.15), rh(0, 0.15), lr(0.01, -0.07), rr(0.01, 0.07);
  CHECK(ComOffsetRetargeter::offsets(lh, lh, rh, 1).first == Approx(0));
  CHECK(ComOffsetRetargeter::offsets(rh, lh, rh, 1).first == Approx(1));
  CHECK(ComOffsetRetargeter::offsets({0.0, 0.0}, lh, rh, 1).first == Approx(0.5));
  CHECK(c.map({0.0, 0.0}, lh, rh, lr, rr).isApprox(Eigen::Vector2d(0.01, 0.0)));
  CHECK(c.map({0.0, 0.075}, lh, rh, lr, rr).isApprox(Eigen::Vector2d(0.01, 0.035)));
  // Across the line: the operator's full forward shift maps to the robot's.
  const Eigen::Vector2d across = c.map({-0.12, 0.0}, lh, rh, lr, rr);
  CHECK(std::abs(across.x() - 0.01) == Approx(c.robot_max_across_m));
  CHECK(c.map({-5.0, 9.0}, lh, rh, lr, rr).allFinite());  // clamped
}
