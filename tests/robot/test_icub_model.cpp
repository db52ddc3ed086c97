// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the kinematic tree on the iCub: zero-pose numbers of the reference, Jacobians
/// against central differences, CoM against a brute-force sum.
#include <prescient/robot/icub.hpp>

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <type_traits>

using namespace prescient;

namespace model_test {
Eigen::Isometry3d random_base(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  Eigen::Isometry3d b = Eigen::Isometry3d::Identity();
  b.linear() = (Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(u(rng), Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  b.translation() = Eigen::Vector3d(u(rng), u(rng), 0.6 + u(rng));
  return b;
}
Eigen::VectorXd random_q(const KinematicTree& t, std::mt19937& rng) {
  Eigen::VectorXd q(t.joints());
  for (int j = 0; j < t.joints(); ++j) {
    std::uniform_real_distribution<double> u(t.joint(j).lower_rad, t.joint(j).upper_rad);
    q(j) = u(rng);
  }
  return q;
}
/// The state after moving along ν for a tiny time h (base rotation by exp([ω h]×)).
KinematicState moved(const KinematicTree& t, Eigen::Isometry3d base, Eigen::VectorXd q, const Eigen::VectorXd& nu, double h) {
  integrate(base, q, nu, h);
  KinematicState s(t);
  REQUIRE(s.update(base, q) == Status::ok);
  return s;
}
}  // namespace model_test
using namespace model_test;

TEST_CASE("the iCub at the zero pose matches the reference's numbers", "[robot]") {
  const auto t = icub::model();
  KinematicState s(t);
  CHECK(t.joints() == 32);
  CHECK(t.velocity_size() == 38);
  CHECK(t.mass_kg() == Approx(33.0617).margin(1e-3));
  const Eigen::Vector3d rs = s.frame_position(icub::right_sole), ls = s.frame_position(icub::left_sole);
  CHECK(rs.z() == Approx(-0.6194).margin(1e-4));         // soles 0.6194 m below the root
  CHECK(rs.y() - ls.y() == Approx(0.1403).margin(1e-4));  // and 0.1403 m apart
  CHECK(s.com().z() - rs.z() == Approx(0.5427).margin(1e-3));  // CoM 0.5427 m above the soles
  CHECK(s.com().x() - 0.5 * (rs.x() + ls.x()) == Approx(0.0048).margin(5e-4));  // 4.8 mm behind (x is backward)
  CHECK(s.frame_position(icub::right_hand).isApprox(Eigen::Vector3d(-0.00893, 0.08434, -0.18579), 1e-9));
  // Joint axes are unchanged at q = 0 and pass through their points.
  for (int j = 0; j < 32; ++j) {
    CHECK(s.joint_axis(j).isApprox(t.joint(j).axis, 1e-12));
    CHECK(s.joint_anchor(j).isApprox(t.joint(j).point, 1e-12));
  }
}

TEST_CASE("frame and CoM Jacobians match central differences", "[robot]") {
  const auto t = icub::model();
  std::mt19937 rng(4);
  for (int trial = 0; trial < 5; ++trial) {
    const auto base = random_base(rng);
    const auto q = random_q(t, rng);
    KinematicState s(t);
    REQUIRE(s.update(base, q) == Status::ok);
    Eigen::Matrix<double, 6, Eigen::Dynamic> j(6, 38);
    Eigen::Matrix<double, 3, Eigen::Dynamic> jc(3, 38);
    s.com_jacobian(jc);
    const double h = 1e-6;
    for (int k = 0; k < 38; ++k) {
      Eigen::VectorXd nu = Eigen::VectorXd::Zero(38);
      nu(k) = 1;
      const auto plus = moved(t, base, q, nu, h), minus = moved(t, base, q, nu, -h);
      for (int f = 0; f < t.frames(); ++f) {
        s.frame_jacobian(f, j);
        const Eigen::Vector3d dp = (plus.frame_position(f) - minus.frame_position(f)) / (2 * h);
        const Eigen::Matrix3d dr = (plus.frame_rotation(f) - minus.frame_rotation(f)) / (2 * h) * s.frame_rotation(f).transpose();
        const Eigen::Vector3d w(dr(2, 1), dr(0, 2), dr(1, 0));  // vee of Ṙ Rᵀ
        CAPTURE(trial, k, f);
        CHECK((j.col(k).head<3>() - dp).norm() < 1e-7);
        CHECK((j.col(k).tail<3>() - w).norm() < 1e-7);
      }
      const Eigen::Vector3d dc = (plus.com() - minus.com()) / (2 * h);
      CHECK((jc.col(k) - dc).norm() < 1e-7);
    }
  }
}

TEST_CASE("the CoM equals a brute-force mass-weighted sum of the bodies", "[robot]") {
  const auto t = icub::model();
  std::mt19937 rng(9);
  KinematicState s(t);
  for (int trial = 0; trial < 5; ++trial) {
    const auto base = random_base(rng);
    const auto q = random_q(t, rng);
    REQUIRE(s.update(base, q) == Status::ok);
    // Brute force: compose each body's chain from the base explicitly.
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (const auto& b : t.bodies()) {
      std::vector<int> chain;
      for (int k = b.joint; k >= 0; k = t.joint(k).parent) chain.push_back(k);
      Eigen::Isometry3d g = base;
      for (auto it = chain.rbegin(); it != chain.rend(); ++it) {
        const auto& js = t.joint(*it);
        Eigen::Isometry3d e = Eigen::Isometry3d::Identity();
        e.linear() = Eigen::AngleAxisd(q(*it), js.axis).toRotationMatrix();
        e.translation() = js.point - e.linear() * js.point;
        g = g * e;
      }
      sum += b.mass_kg * (g * b.com);
    }
    CHECK((s.com() - sum / t.mass_kg()).norm() < 1e-12);
  }
}

TEST_CASE("bad kinematic trees are rejected", "[robot][errors]") {
  std::vector<JointSpec> j(2);
  j[0].name = "a";
  j[1].name = "b";
  j[1].parent = 1;  // its own parent: not topological
  CHECK_THROWS_WITH(KinematicTree(j, {{"m", -1, 1.0, {}}}, {}), Catch::Contains("topological"));
  j[1].parent = 0;
  j[1].axis = Eigen::Vector3d(1, 1, 0);
  CHECK_THROWS_WITH(KinematicTree(j, {{"m", -1, 1.0, {}}}, {}), Catch::Contains("unit vector"));
  j[1].axis = Eigen::Vector3d::UnitX();
  CHECK_THROWS_WITH(KinematicTree(j, {{"m", 5, 1.0, {}}}, {}), Catch::Contains("missing joint"));
  CHECK_THROWS_WITH(KinematicTree(j, {{"m", -1, 0.0, {}}}, {}), Catch::Contains("mass"));
  // Non-finite geometry, which would make every pose NaN, and frames that are not rotations.
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  const std::vector<BodySpec> body = {{"m", -1, 1.0, {}}};
  j[1].axis = Eigen::Vector3d(nan, 0, 0);
  CHECK_THROWS_WITH(KinematicTree(j, body, {}), Catch::Contains("unit vector"));
  j[1].axis = Eigen::Vector3d::UnitX();
  j[1].point = Eigen::Vector3d(0, inf, 0);
  CHECK_THROWS_WITH(KinematicTree(j, body, {}), Catch::Contains("axis point of joint 'b'"));
  j[1].point.setZero();
  j[1].lower_rad = nan;
  CHECK_THROWS_WITH(KinematicTree(j, body, {}), Catch::Contains("lower <= upper"));
  j[1].lower_rad = -inf;  // unlimited: accepted
  CHECK_NOTHROW(KinematicTree(j, body, {}));
  CHECK_THROWS_WITH(KinematicTree(j, {{"m", -1, inf, {}}}, {}), Catch::Contains("finite mass"));
  CHECK_THROWS_WITH(KinematicTree(j, {{"m", -1, 1.0, {nan, 0, 0}}}, {}), Catch::Contains("centre of mass of body 'm'"));
  FrameSpec f{"hand", 1, {0, 0, nan}, Eigen::Matrix3d::Identity()};
  CHECK_THROWS_WITH(KinematicTree(j, body, {f}), Catch::Contains("position of frame 'hand'"));
  f.position.setZero();
  f.rotation = 2 * Eigen::Matrix3d::Identity();
  CHECK_THROWS_WITH(KinematicTree(j, body, {f}), Catch::Contains("rotation of frame 'hand'"));
  f.rotation = -Eigen::Matrix3d::Identity();  // orthogonal, but a reflection
  CHECK_THROWS_WITH(KinematicTree(j, body, {f}), Catch::Contains("rotation of frame 'hand'"));
  f.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()).toRotationMatrix();
  CHECK_NOTHROW(KinematicTree(j, body, {f}));
}

// The state and the controller keep a reference to their tree: a temporary is refused at
// compile time, as `KinematicState s(icub::model());` would dangle.
static_assert(!std::is_constructible_v<KinematicState, KinematicTree>);
static_assert(std::is_constructible_v<KinematicState, const KinematicTree&>);

TEST_CASE("a joint vector of the wrong size or not finite leaves the kinematic state unchanged", "[robot][errors]") {
  const auto t = icub::model();
  std::mt19937 rng(4);
  const Eigen::Isometry3d base = random_base(rng);
  const Eigen::VectorXd q = random_q(t, rng);
  KinematicState s(t);
  REQUIRE(s.update(base, q) == Status::ok);
  const Eigen::Vector3d hand = s.frame_position(icub::right_hand), com = s.com();
  Eigen::VectorXd nan_q = q;
  nan_q(7) = std::nan("");
  Eigen::Isometry3d nan_base = base;
  nan_base.translation().x() = std::numeric_limits<double>::infinity();
  CHECK(s.update(base, Eigen::VectorXd::Zero(31)) == Status::invalid_input);
  CHECK(s.update(base, Eigen::VectorXd::Zero(33)) == Status::invalid_input);
  CHECK(s.update(base, nan_q) == Status::invalid_input);
  CHECK(s.update(nan_base, q) == Status::invalid_input);
  CHECK(s.q() == q);
  CHECK(s.base().matrix() == base.matrix());
  CHECK(s.frame_position(icub::right_hand) == hand);
  CHECK(s.com() == com);
}
