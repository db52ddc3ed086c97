// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A floating-base tree of revolute joints in product-of-exponentials form: forward
/// kinematics, frame Jacobians, centre of mass and its Jacobian.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <string>
#include <vector>

namespace prescient {

/// A revolute joint: its unit axis and one point of the axis, both in the root frame at q = 0
/// (the product-of-exponentials description), its parent joint (−1: the floating base), limits.
struct JointSpec {
  std::string name;
  int parent = -1;
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double lower_rad = -M_PI, upper_rad = M_PI;
  double velocity_rad_s = 1.0;
};

/// A rigid body moved by `joint` (−1: the base): mass and centre of mass in the root frame at q = 0.
struct BodySpec {
  std::string name;
  int joint = -1;
  double mass_kg = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
};

/// A task frame fixed on the body moved by `joint`: its pose in the root frame at q = 0.
struct FrameSpec {
  std::string name;
  int joint = -1;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};

/// Immutable model: joints in topological order (parents first), bodies, frames.
/// Velocity variables are ν = [v_base (world, 3); ω_base (world, 3); q̇ (n)].
class KinematicTree {
 public:
  KinematicTree(std::vector<JointSpec> joints, std::vector<BodySpec> bodies, std::vector<FrameSpec> frames)
      : joints_(std::move(joints)), bodies_(std::move(bodies)), frames_(std::move(frames)) {
    const int n = int(joints_.size());
    for (int j = 0; j < n; ++j) {
      const auto& s = joints_[std::size_t(j)];
      if (s.parent < -1 || s.parent >= j)
        throw Error("KinematicTree: joint '" + s.name + "' must come after its parent (topological order)");
      if (!(std::abs(s.axis.norm() - 1.0) <= 1e-6)) throw Error("KinematicTree: axis of joint '" + s.name + "' is not a unit vector");
      if (!s.point.allFinite()) throw Error("KinematicTree: the axis point of joint '" + s.name + "' is not finite");
      if (!(s.lower_rad <= s.upper_rad) || !(s.velocity_rad_s > 0))
        throw Error("KinematicTree: joint '" + s.name + "' needs lower <= upper and a positive velocity limit");
    }
    mass_ = 0;
    for (const auto& b : bodies_) {
      if (b.joint < -1 || b.joint >= n) throw Error("KinematicTree: body '" + b.name + "' names a missing joint");
      if (!(b.mass_kg >= 0) || !std::isfinite(b.mass_kg))
        throw Error("KinematicTree: body '" + b.name + "' needs a finite mass >= 0");
      if (!b.com.allFinite()) throw Error("KinematicTree: the centre of mass of body '" + b.name + "' is not finite");
      mass_ += b.mass_kg;
    }
    if (!(mass_ > 0)) throw Error("KinematicTree: the total mass must be positive");
    for (const auto& f : frames_) {
      if (f.joint < -1 || f.joint >= n) throw Error("KinematicTree: frame '" + f.name + "' names a missing joint");
      if (!f.position.allFinite()) throw Error("KinematicTree: the position of frame '" + f.name + "' is not finite");
      if (!f.rotation.allFinite() || !((f.rotation.transpose() * f.rotation - Eigen::Matrix3d::Identity()).norm() <= 1e-6) ||
          !(f.rotation.determinant() > 0))
        throw Error("KinematicTree: the rotation of frame '" + f.name + "' is not a rotation matrix");
    }
    // ancestor[j][k]: joint k moves joint j's body.
    ancestor_.assign(std::size_t(n) * std::size_t(n), false);
    for (int j = 0; j < n; ++j)
      for (int k = j; k >= 0; k = joints_[std::size_t(k)].parent) ancestor_[std::size_t(j * n + k)] = true;
  }

  [[nodiscard]] int joints() const noexcept { return int(joints_.size()); }
  [[nodiscard]] int velocity_size() const noexcept { return 6 + joints(); }
  [[nodiscard]] const JointSpec& joint(int j) const noexcept { return joints_[std::size_t(j)]; }
  [[nodiscard]] const std::vector<BodySpec>& bodies() const noexcept { return bodies_; }
  [[nodiscard]] const FrameSpec& frame(int f) const noexcept { return frames_[std::size_t(f)]; }
  [[nodiscard]] int frames() const noexcept { return int(frames_.size()); }
  [[nodiscard]] double mass_kg() const noexcept { return mass_; }
  /// True if joint k is joint j itself or one of its ancestors (j ≥ 0).
  [[nodiscard]] bool moves(int k, int j) const noexcept {
    return j >= 0 && ancestor_[std::size_t(j * joints() + k)];
  }
  [[nodiscard]] int joint_index(const std::string& name) const noexcept {
    for (int j = 0; j < joints(); ++j)
      if (joints_[std::size_t(j)].name == name) return j;
    return -1;
  }
  [[nodiscard]] int frame_index(const std::string& name) const noexcept {
    for (int f = 0; f < frames(); ++f)
      if (frames_[std::size_t(f)].name == name) return f;
    return -1;
  }

 private:
  std::vector<JointSpec> joints_;
  std::vector<BodySpec> bodies_;
  std::vector<FrameSpec> frames_;
  std::vector<bool> ancestor_;
  double mass_ = 0;
};

/// The kinematic state of a tree (the workspace): base pose, joint positions and everything
/// derived from them by update(). All queries are noexcept and allocation-free.
class KinematicState {
 public:
  using Matrix6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
  using Matrix3X = Eigen::Matrix<double, 3, Eigen::Dynamic>;

  /// Keeps a reference to `tree`, which must outlive the state (a temporary is refused at
  /// compile time).
  explicit KinematicState(const KinematicTree&&) = delete;
  explicit KinematicState(const KinematicTree& tree)
      : tree_(&tree),
        q_(Eigen::VectorXd::Zero(tree.joints())),
        rot_(std::size_t(tree.joints())),
        pos_(std::size_t(tree.joints())),
        axis_(3, tree.joints()),
        anchor_(3, tree.joints()),
        sub_mass_(tree.joints()),
        sub_moment_(3, tree.joints()) {
    static_cast<void>(update(Eigen::Isometry3d::Identity(), q_));  // q_ is zero, of the tree's size
  }

  [[nodiscard]] const KinematicTree& tree() const noexcept { return *tree_; }

  /// Forward kinematics for a base pose (root frame in world) and joint positions q (rad).
  /// invalid_input, the state unchanged, if q does not have one entry per joint or q or the base
  /// is not finite.
  [[nodiscard]] Status update(const Eigen::Isometry3d& base, const Eigen::Ref<const Eigen::VectorXd>& q) noexcept {
    if (q.size() != tree_->joints() || !q.allFinite() || !base.matrix().allFinite()) return Status::invalid_input;
    base_ = base;
    q_ = q;
    const int n = tree_->joints();
    for (int j = 0; j < n; ++j) {
      const auto& s = tree_->joint(j);
      const Eigen::Matrix3d& parent_r = s.parent < 0 ? base_.linear() : rot_[std::size_t(s.parent)];
      const Eigen::Vector3d parent_p = s.parent < 0 ? Eigen::Vector3d(base_.translation()) : pos_[std::size_t(s.parent)];
      // exp(ξ q): rotation about the axis through `point`: x ↦ R x + (I − R) point.
      const Eigen::Matrix3d r = Eigen::AngleAxisd(q(j), s.axis).toRotationMatrix();
      rot_[std::size_t(j)] = parent_r * r;
      pos_[std::size_t(j)] = parent_p + parent_r * (s.point - r * s.point);
      axis_.col(j) = parent_r * s.axis;
      anchor_.col(j) = parent_p + parent_r * s.point;
    }
    // Centre of mass and the mass moments of every subtree (for the CoM Jacobian).
    sub_mass_.setZero();
    sub_moment_.setZero();
    Eigen::Vector3d moment = Eigen::Vector3d::Zero();
    for (const auto& b : tree_->bodies()) {
      const Eigen::Vector3d c = point_on(b.joint, b.com);
      moment += b.mass_kg * c;
      if (b.joint >= 0) {
        sub_mass_(b.joint) += b.mass_kg;
        sub_moment_.col(b.joint) += b.mass_kg * c;
      }
    }
    for (int j = n - 1; j >= 0; --j) {
      const int p = tree_->joint(j).parent;
      if (p >= 0) {
        sub_mass_(p) += sub_mass_(j);
        sub_moment_.col(p) += sub_moment_.col(j);
      }
    }
    com_ = moment / tree_->mass_kg();
    return Status::ok;
  }

  [[nodiscard]] const Eigen::Isometry3d& base() const noexcept { return base_; }
  [[nodiscard]] const Eigen::VectorXd& q() const noexcept { return q_; }

  /// World position of a point given in root coordinates at q = 0 on the body moved by `joint`.
  [[nodiscard]] Eigen::Vector3d point_on(int joint, const Eigen::Vector3d& p0) const noexcept {
    if (joint < 0) return base_ * p0;
    return rot_[std::size_t(joint)] * p0 + pos_[std::size_t(joint)];
  }
  [[nodiscard]] Eigen::Vector3d frame_position(int f) const noexcept {
    const auto& s = tree_->frame(f);
    return point_on(s.joint, s.position);
  }
  [[nodiscard]] Eigen::Matrix3d frame_rotation(int f) const noexcept {
    const auto& s = tree_->frame(f);
    return (s.joint < 0 ? base_.linear() : rot_[std::size_t(s.joint)]) * s.rotation;
  }
  [[nodiscard]] const Eigen::Vector3d& com() const noexcept { return com_; }

  /// 6 × (6 + n) Jacobian of frame f: rows 0–2 the linear velocity of its origin, rows 3–5 its
  /// angular velocity, both in world coordinates.
  void frame_jacobian(int f, Eigen::Ref<Matrix6X> j) const noexcept {
    const auto& s = tree_->frame(f);
    const Eigen::Vector3d p = frame_position(f);
    j.setZero();
    base_columns(p, j.topRows<3>(), j.bottomRows<3>());
    for (int k = 0; k < tree_->joints(); ++k) {
      if (!tree_->moves(k, s.joint)) continue;
      j.col(6 + k).head<3>() = axis_.col(k).cross(p - anchor_.col(k));
      j.col(6 + k).tail<3>() = axis_.col(k);
    }
  }

  /// 3 × (6 + n) Jacobian of the centre of mass.
  void com_jacobian(Eigen::Ref<Matrix3X> j) const noexcept {
    const double m = tree_->mass_kg();
    j.setZero();
    j.leftCols<3>().setIdentity();
    const Eigen::Vector3d r = com_ - base_.translation();
    j.col(3) = Eigen::Vector3d::UnitX().cross(r);
    j.col(4) = Eigen::Vector3d::UnitY().cross(r);
    j.col(5) = Eigen::Vector3d::UnitZ().cross(r);
    for (int k = 0; k < tree_->joints(); ++k) {
      if (sub_mass_(k) == 0) continue;
      j.col(6 + k) = axis_.col(k).cross(sub_moment_.col(k) - sub_mass_(k) * anchor_.col(k)) / m;
    }
  }

  /// World axis and a world point of joint k's axis.
  [[nodiscard]] Eigen::Vector3d joint_axis(int k) const noexcept { return axis_.col(k); }
  [[nodiscard]] Eigen::Vector3d joint_anchor(int k) const noexcept { return anchor_.col(k); }

 private:
  template <typename L, typename A>
  void base_columns(const Eigen::Vector3d& p, L lin, A ang) const noexcept {
    lin.template leftCols<3>().setIdentity();
    const Eigen::Vector3d r = p - base_.translation();
    lin.col(3) = Eigen::Vector3d::UnitX().cross(r);
    lin.col(4) = Eigen::Vector3d::UnitY().cross(r);
    lin.col(5) = Eigen::Vector3d::UnitZ().cross(r);
    ang.template middleCols<3>(3).setIdentity();
  }

  const KinematicTree* tree_;
  Eigen::Isometry3d base_ = Eigen::Isometry3d::Identity();
  Eigen::VectorXd q_;
  std::vector<Eigen::Matrix3d> rot_;
  std::vector<Eigen::Vector3d> pos_;
  Eigen::Matrix3Xd axis_, anchor_;
  Eigen::VectorXd sub_mass_;
  Eigen::Matrix3Xd sub_moment_;
  Eigen::Vector3d com_ = Eigen::Vector3d::Zero();
};

/// Integrates a velocity ν = [v; ω; q̇] over dt: base translation += v dt, base rotation
/// ← exp([ω dt]×) · rotation (world-frame angular velocity), q += q̇ dt.
inline void integrate(Eigen::Isometry3d& base, Eigen::Ref<Eigen::VectorXd> q, const Eigen::Ref<const Eigen::VectorXd>& nu,
                      double dt) noexcept {
  base.translation() += nu.head<3>() * dt;
  const Eigen::Vector3d w = nu.segment<3>(3) * dt;
  const double angle = w.norm();
  if (angle > 0) base.linear() = Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() * base.linear();
  q += nu.tail(q.size()) * dt;
}

}  // namespace prescient
