// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The whole-body velocity controller of Eq. (1) for the kinematic iCub: a prioritised
/// stack solved by HierarchicalQP at every control period.
#pragma once

#include <prescient/hqp/hierarchical_qp.hpp>
#include <prescient/robot/icub.hpp>
#include <prescient/robot/kinematic_tree.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

namespace prescient {

/// The 23 reference signals of the iCub controller (the trajectories the paper predicts):
/// hands xyz (m, world), CoM ground projection xy (m), waist height (m), then postures (rad):
/// neck pitch/roll/yaw, torso pitch/roll/yaw, and each arm's elbow and three wrist joints.
namespace icub_signals {
enum : int {
  r_hand_x, r_hand_y, r_hand_z, l_hand_x, l_hand_y, l_hand_z, com_x, com_y, waist_z,
  neck_pitch, neck_roll, neck_yaw, torso_pitch, torso_roll, torso_yaw,
  r_elbow, r_wrist_prosup, r_wrist_pitch, r_wrist_yaw, l_elbow, l_wrist_prosup, l_wrist_pitch, l_wrist_yaw,
  count
};
/// Signal names, in order (CSV headers, ProMP signal names).
inline const std::array<const char*, count>& names() {
  static const std::array<const char*, count> n = {
      "r_hand_x", "r_hand_y", "r_hand_z", "l_hand_x", "l_hand_y", "l_hand_z", "com_x", "com_y", "waist_z",
      "neck_pitch", "neck_roll", "neck_yaw", "torso_pitch", "torso_roll", "torso_yaw",
      "r_elbow", "r_wrist_prosup", "r_wrist_pitch", "r_wrist_yaw", "l_elbow", "l_wrist_prosup", "l_wrist_pitch", "l_wrist_yaw"};
  return n;
}
/// The robot joint each postural signal drives.
inline constexpr int joint_of(int signal) noexcept {
  constexpr int map[count - neck_pitch] = {icub::neck_pitch,     icub::neck_roll,     icub::neck_yaw,     icub::torso_pitch,
                                           icub::torso_roll,     icub::torso_yaw,     icub::r_elbow,      icub::r_wrist_prosup,
                                           icub::r_wrist_pitch,  icub::r_wrist_yaw,   icub::l_elbow,      icub::l_wrist_prosup,
                                           icub::l_wrist_pitch,  icub::l_wrist_yaw};
  return map[signal - neck_pitch];
}
/// True for the Cartesian signals (metres), false for the postural ones (radians).
inline constexpr bool cartesian(int signal) noexcept { return signal <= waist_z; }
}  // namespace icub_signals

/// Settings of the controller (priorities and weights of the paper's Eq. (1) implementation).
struct WholeBodySettings {
  double period_s = 0.01;              ///< 100 Hz.
  double gain = 10.0;                  ///< Task error feedback (1/s).
  /// The feet's error feedback (1/s), in (0, 1 / period_s]: 50/s takes half the error back per
  /// period at 100 Hz. Velocities held over a period move the soles by second-order terms when
  /// the joints move fast, which the feedback takes back; with the tasks' 10/s, random jumps in
  /// every reference slid the soles by up to 5.2 mm, against 1.1 mm at 50/s (docs/icub.md).
  double feet_gain = 50.0;
  double com_margin_m = 0.01;          ///< CoM projection kept this far inside the support polygon.
  double polygon_gain = 0.5;           ///< Fraction of the distance to the polygon edge allowed per period.
  double limit_margin_rad = 0.02;      ///< Joint position limits shrunk by this margin.
  double hand_weight = 1.0, waist_weight = 0.65;                      ///< Level 3 (Eq. (1), paper's values)
  double head_weight = 1.0, torso_weight = 0.72, arm_weight = 0.11;   ///< Level 4
  /// The feet on a level of their own, above the CoM ground projection's (the default), or both
  /// on one level (false), as the paper gives both the top priority. On one level a CoM
  /// reference the joints' velocity bounds cannot follow (a jump of a few centimetres, as after
  /// an outage) is traded against the feet: in a closed loop with random CoM jumps of up to
  /// ±3 cm every 0.5 s the soles slid by up to 1.5 cm, against under 1 mm with the feet first
  /// (docs/icub.md). The CoM stays inside the support polygon either way (level 0).
  bool feet_first = true;
  /// The QP's settings. Its regularisation is raised from the solver's 1e-12 to 1e-3 (relative
  /// to each level's Hessian scale): a damped least squares. When a hand target is out of reach
  /// (the arms at their limits), an undamped hands level drives joints that gain it almost nothing,
  /// the neck and torso through the CoM coupling, to their bounds, and the postures below are
  /// lost. On the demo's training demonstrations 1e-3 lowers the median head error from 0.33 to
  /// 0.06 rad and the elbows' and wrists' from 1.07 to 0.47 rad, for 0.02 cm more hand error
  /// (docs/icub.md). Reaching forward beyond the arms, the neck still goes to its limit: with the
  /// arms stretched it is what is left to hold the CoM, on a higher level.
  HierarchicalQPSettings qp{.regularisation = 1e-3};
  /// Level 4 also holds each joint's velocity near the previous period's: one row
  /// q̇_j = q̇_j(previous) per joint, with this weight (0 turns it off). It penalises the
  /// joints' acceleration. Without it, the strict hierarchy can make the joint velocities so
  /// sensitive to the posture that the loop turns unstable. The symptoms are a period-two
  /// oscillation, q̇ flipping between the velocity bounds every period, and joint accelerations
  /// of 400 rad/s². Without the postures level the oscillation was gone too. Over 60 of the
  /// demo's training demonstrations (tasks 0–9), weight 1 lowers the RMS joint acceleration from
  /// 81 to 4.3 rad/s².
  /// Over the 10 Xsens recordings it lowers it from 27 to 11 rad/s², for an elbows-and-wrists
  /// error of 0.10 rad instead of 0.046. The hands, CoM and waist keep their accuracy, because they
  /// are on higher levels. A larger weight smooths more and makes the postures lag more
  /// (docs/icub.md, "Smoothness").
  double smoothing_weight = 1.0;
  /// Residual damping of levels 3 (hands, waist) and 4 (postures): each period, the level's
  /// regularisation ε is raised to r / S, r the level's task residual ‖W^½ (A q̇ − b)‖ in the
  /// previous period (m/s for level 3, rad/s for level 4) and S this limit in the same units
  /// (0 turns it off; never below qp.regularisation). Why: where a level's targets cannot all be
  /// met (a hand out of reach, a posture the hands forbid) its damped least-squares solution
  /// depends on the configuration through the Jacobians with a sensitivity of about
  /// r / (σ² + ε), σ the level's smallest singular value in the freedom the higher levels leave.
  /// A linearisation of the closed loop at every period of an oscillating trial found the loop's
  /// unstable eigenvalue (below −1: the period-two oscillation) entirely in that dependence, none
  /// in the feedback through the targets, and growing with r (docs/icub.md, "Smoothness"). With
  /// r / ε ≤ S it stays away. A level whose targets are met keeps ε. Over 60 of the demo's
  /// training demonstrations without delay, with the smoothing above, 100 and 30 cut the
  /// joint-acceleration reversals from 14 649 to 1 260 and the periods with a joint at a
  /// velocity bound from 3 279 to 1 115, and the postures lag less (head 0.137 → 0.088 rad,
  /// elbows and wrists 0.570 → 0.456 rad), for 0.027 cm more hand error. A larger damping of
  /// the postures (a smaller limit) slows them where the recorded operator's postures can be met.
  double hands_sensitivity_limit = 100.0;
  double postures_sensitivity_limit = 30.0;
  /// The feed-forward velocity of each Cartesian task is limited to this (m/s): each hand's,
  /// the CoM's and the waist's. Each posture's is limited to its joint's velocity bound. The
  /// feed-forward is the reference's difference over one period. When delayed packets arrive
  /// in a burst, the reference jumps by centimetres (up to 6 cm in one period with the demo's
  /// recorded operator), and without a limit the jump would be passed on within that period. The
  /// error feedback takes back what the limit leaves. In the demo at 0.75 s, 1 m/s lowered the
  /// hands' peak speed from 2.12 to 1.22 m/s with compensation. The hands error in the
  /// operator's view grew by 0.03 % with compensation and 0.5 % without. With the recorded
  /// operator, whose commands peak at 0.69 m/s, the peak went from 2.85 to 1.57 m/s, for 0.8 %
  /// and 1.0 % more error (docs/icub.md, "Smoothness"). Infinity: no limit.
  double feedforward_limit_m_s = 1.0;
};

/// Per-task tracking error after a step (the paper's Fig. S12 kind of figure).
struct TrackingError {
  double right_hand_m = 0, left_hand_m = 0, com_m = 0, waist_m = 0, head_rad = 0, torso_rad = 0, arms_rad = 0;
  double feet_m = 0;            ///< Largest sole displacement from its initial position.
  double polygon_margin_m = 0;  ///< Signed distance of the CoM projection to the polygon (> 0 inside).
};

/// The iCub whole-body controller. Per period: step(reference) builds the stack
///   level 0 (hard): joint velocity and position limits, CoM projection inside the support polygon
///   level 1: both feet fixed (6 + 6 rows)
///   level 2: CoM ground projection (2 rows; on level 1 with WholeBodySettings::feet_first false)
///   level 3: hands positions (w = 1), waist height (w = 0.65)
///   level 4: head posture (w = 1), torso (0.72), elbows and wrists (0.11); every joint's
///            velocity near the previous period's (WholeBodySettings::smoothing_weight, 1)
/// with levels 3 and 4 damped by their previous residual (WholeBodySettings::
/// hands_sensitivity_limit, postures_sensitivity_limit), solves it with HierarchicalQP, and
/// integrates the robot state. Allocation-free after construction; step() is noexcept.
class WholeBodyController {
 public:
  using QP = HierarchicalQP<48, 128, 6>;

  /// Keeps a reference to `tree`, which must outlive the controller (a temporary is refused at
  /// compile time).
  WholeBodyController(const KinematicTree& tree, WholeBodySettings settings = {})
      : tree_(&tree),
        s_(settings),
        state_(tree),
        qp_(std::make_unique<QP>(tree.velocity_size(), settings.qp)),
        q_(Eigen::VectorXd::Zero(tree.joints())),
        nu_(Eigen::VectorXd::Zero(tree.velocity_size())),
        jf_(6, tree.velocity_size()),
        jc_(3, tree.velocity_size()),
        previous_(Eigen::VectorXd::Zero(icub_signals::count)) {
    if (tree.joints() != icub::joint_count) throw Error("WholeBodyController: the model must be the 32-joint iCub");
    const auto nonnegative = [](double v) { return std::isfinite(v) && v >= 0; };
    const auto positive = [&](double v) { return nonnegative(v) && v > 0; };
    if (!positive(settings.period_s) || !positive(settings.gain))
      throw Error("WholeBodyController: period and gain must be finite and > 0");
    if (!(positive(settings.feet_gain) && settings.feet_gain * settings.period_s <= 1))
      throw Error("WholeBodyController: feet_gain must be in (0, 1 / period_s], got " + std::to_string(settings.feet_gain) +
                  " /s for a period of " + std::to_string(settings.period_s) + " s");
    if (!nonnegative(settings.com_margin_m) || !nonnegative(settings.limit_margin_rad))
      throw Error("WholeBodyController: com_margin_m and limit_margin_rad must be finite and >= 0, got " +
                  std::to_string(settings.com_margin_m) + " and " + std::to_string(settings.limit_margin_rad));
    if (!(settings.polygon_gain > 0 && settings.polygon_gain <= 1))
      throw Error("WholeBodyController: polygon_gain must be in (0, 1], got " + std::to_string(settings.polygon_gain));
    for (const double w : {settings.hand_weight, settings.waist_weight, settings.head_weight, settings.torso_weight, settings.arm_weight})
      if (!positive(w))
        throw Error("WholeBodyController: task weights must be finite and > 0, got " + std::to_string(w));
    if (!(settings.feedforward_limit_m_s > 0))  // +infinity allowed: no limit
      throw Error("WholeBodyController: feedforward_limit_m_s must be > 0, got " + std::to_string(settings.feedforward_limit_m_s));
    if (!nonnegative(settings.smoothing_weight))
      throw Error("WholeBodyController: smoothing_weight must be finite and >= 0, got " + std::to_string(settings.smoothing_weight));
    if (!nonnegative(settings.hands_sensitivity_limit) || !nonnegative(settings.postures_sensitivity_limit))
      throw Error("WholeBodyController: hands_sensitivity_limit and postures_sensitivity_limit must be finite and >= 0, got " +
                  std::to_string(settings.hands_sensitivity_limit) + " and " + std::to_string(settings.postures_sensitivity_limit));
  }
  WholeBodyController(const KinematicTree&&, WholeBodySettings = {}) = delete;

  /// Places the robot: joint positions q and the base such that both soles lie flat at z = 0,
  /// centred on the world origin; the current sole poses become the fixed-feet targets.
  void reset(const Eigen::VectorXd& q) {
    if (q.size() != tree_->joints() || !q.allFinite()) throw Error("WholeBodyController::reset: bad joint vector");
    q_ = q;
    base_ = Eigen::Isometry3d::Identity();
    static_cast<void>(state_.update(base_, q_));  // q checked above
    const Eigen::Vector3d mid = 0.5 * (state_.frame_position(icub::right_sole) + state_.frame_position(icub::left_sole));
    base_.translation() = -mid;
    static_cast<void>(state_.update(base_, q_));
    for (int f : {0, 1}) {
      const int frame = f == 0 ? icub::right_sole : icub::left_sole;
      foot_pos_[f] = state_.frame_position(frame);
      foot_rot_[f] = state_.frame_rotation(frame);
    }
    build_polygon();
    velocity_.setZero();  // at rest
    residual_ = {};
    has_previous_ = false;
    reference_ = current_signals();
  }

  /// The 23 signals of the robot as it is now (what the robot "shows" the operator).
  [[nodiscard]] Eigen::Matrix<double, icub_signals::count, 1> current_signals() const noexcept {
    using namespace icub_signals;
    Eigen::Matrix<double, count, 1> y;
    y.segment<3>(r_hand_x) = state_.frame_position(icub::right_hand);
    y.segment<3>(l_hand_x) = state_.frame_position(icub::left_hand);
    y.segment<2>(com_x) = state_.com().head<2>();
    y(waist_z) = base_.translation().z();
    for (int s = neck_pitch; s < count; ++s) y(s) = q_(joint_of(s));
    return y;
  }

  /// One control period towards `reference` (23 signals). The feed-forward velocity is the
  /// finite difference of consecutive references, limited (WholeBodySettings::feedforward_limit_m_s). Returns the QP status (ok or
  /// infeasible_relaxed on success); on an error the robot does not move.
  [[nodiscard]] Status step(const Eigen::Ref<const Eigen::VectorXd>& reference) noexcept {
    using namespace icub_signals;
    if (reference.size() != count || !reference.allFinite()) return Status::invalid_input;
    const double dt = s_.period_s, k = s_.gain;
    if (!has_previous_) previous_ = reference;
    Eigen::Matrix<double, count, 1> ff = (reference - previous_) / dt;
    // Feed-forward limits (WholeBodySettings::feedforward_limit_m_s): a jump of the reference is
    // not a velocity to follow within one period.
    const double lim = s_.feedforward_limit_m_s;
    for (const int b : {int(r_hand_x), int(l_hand_x)})
      if (const double n = ff.segment<3>(b).norm(); n > lim) ff.segment<3>(b) *= lim / n;
    if (const double n = ff.segment<2>(com_x).norm(); n > lim) ff.segment<2>(com_x) *= lim / n;
    ff(waist_z) = std::clamp(ff(waist_z), -lim, lim);
    for (int sig = neck_pitch; sig < count; ++sig) {
      const double v = tree_->joint(joint_of(sig)).velocity_rad_s;
      ff(sig) = std::clamp(ff(sig), -v, v);
    }
    previous_ = reference;
    has_previous_ = true;
    reference_ = reference;
    QP& qp = *qp_;
    qp.clear();
    const int hard = qp.add_level(), feet = qp.add_level(), com = s_.feet_first ? qp.add_level() : feet;
    const int hands = qp.add_level(), postures = qp.add_level();
    Status st = Status::ok;
    const auto add = [&st](Status s) { if (is_error(s)) st = s; };
    // Level 0: velocity and position limits (joints), base free; the support polygon.
    lo_.setConstant(-1e30);
    hi_.setConstant(1e30);
    for (int j = 0; j < tree_->joints(); ++j) {
      const auto& spec = tree_->joint(j);
      const double v = spec.velocity_rad_s;
      lo_(6 + j) = std::min(0.0, std::max(-v, (spec.lower_rad + s_.limit_margin_rad - q_(j)) / dt));
      hi_(6 + j) = std::max(0.0, std::min(v, (spec.upper_rad - s_.limit_margin_rad - q_(j)) / dt));
    }
    add(qp.add_bounds(hard, lo_, hi_));
    state_.com_jacobian(jc_);
    const Eigen::Vector2d c = state_.com().head<2>();
    for (int e = 0; e < edges_; ++e) {
      const double slack = offset_[std::size_t(e)] - s_.com_margin_m - normal_[std::size_t(e)].dot(c);
      row_.noalias() = normal_[std::size_t(e)].transpose() * jc_.topRows<2>();
      add(qp.add_inequality(hard, row_, Eigen::Matrix<double, 1, 1>(-1e30), Eigen::Matrix<double, 1, 1>(s_.polygon_gain * slack / dt)));
    }
    // Level 1: feet fixed; then the CoM ground projection.
    for (int f : {0, 1}) {
      const int frame = f == 0 ? icub::right_sole : icub::left_sole;
      state_.frame_jacobian(frame, jf_);
      const Eigen::AngleAxisd err(foot_rot_[f] * state_.frame_rotation(frame).transpose());
      target6_.head<3>() = s_.feet_gain * (foot_pos_[f] - state_.frame_position(frame));
      target6_.tail<3>() = s_.feet_gain * err.angle() * err.axis();
      add(qp.add_task(feet, jf_, target6_));
    }
    target2_ = ff.segment<2>(com_x) + k * (reference.segment<2>(com_x) - c);
    add(qp.add_task(com, jc_.topRows<2>(), target2_));
    // Level 3: hands (w 1), waist height (w 0.65).
    for (int hnd : {0, 1}) {
      const int frame = hnd == 0 ? icub::right_hand : icub::left_hand;
      const int sig = hnd == 0 ? r_hand_x : l_hand_x;
      state_.frame_jacobian(frame, jf_);
      target3_ = ff.segment<3>(sig) + k * (reference.segment<3>(sig) - state_.frame_position(frame));
      add(qp.add_task(hands, jf_.topRows<3>(), target3_, s_.hand_weight));
    }
    row_.setZero();
    row_(2) = 1;  // base z velocity = waist height rate
    add(qp.add_task(hands, row_, Eigen::Matrix<double, 1, 1>(ff(waist_z) + k * (reference(waist_z) - base_.translation().z())),
                    s_.waist_weight));
    // Level 4: postures.
    for (int sig = neck_pitch; sig < count; ++sig) {
      const int j = joint_of(sig);
      row_.setZero();
      row_(6 + j) = 1;
      const double w = sig <= neck_yaw ? s_.head_weight : sig <= torso_yaw ? s_.torso_weight : s_.arm_weight;
      add(qp.add_task(postures, row_, Eigen::Matrix<double, 1, 1>(ff(sig) + k * (reference(sig) - q_(j))), w));
    }
    // Level 4 too: each joint's velocity near the previous period's (WholeBodySettings::smoothing_weight).
    if (s_.smoothing_weight > 0) {
      for (int j = 0; j < tree_->joints(); ++j) {
        row_.setZero();
        row_(6 + j) = 1;
        add(qp.add_task(postures, row_, Eigen::Matrix<double, 1, 1>(velocity_(j)), s_.smoothing_weight));
      }
    }
    // Levels 3 and 4: residual damping (WholeBodySettings::hands_sensitivity_limit and
    // postures_sensitivity_limit), from the previous period's residuals.
    const auto damp = [&](int level, double limit, double residual) {
      if (limit > 0) add(qp.set_regularisation(level, std::max(s_.qp.regularisation, residual / limit)));
    };
    damp(hands, s_.hands_sensitivity_limit, residual_[0]);
    damp(postures, s_.postures_sensitivity_limit, residual_[1]);
    // On an error the robot does not move: its velocity is zero.
    if (is_error(st)) {
      velocity_.setZero();
      return st;
    }
    const Status solved = qp.solve(nu_);
    if (is_error(solved)) {
      velocity_.setZero();
      return solved;
    }
    for (const int i : {0, 1}) {
      const double r = qp.result().level[std::size_t(i == 0 ? hands : postures)].task_residual;
      residual_[std::size_t(i)] = std::isfinite(r) ? r : 0.0;
    }
    integrate(base_, q_, nu_, dt);
    if (const Status moved = state_.update(base_, q_); is_error(moved)) {
      velocity_.setZero();
      return moved;
    }
    velocity_ = nu_.tail(tree_->joints());
    return solved;
  }

  /// Tracking errors of the last step (current state vs the last reference).
  [[nodiscard]] TrackingError tracking_error() const noexcept {
    using namespace icub_signals;
    TrackingError e;
    const auto y = current_signals();
    e.right_hand_m = (y.segment<3>(r_hand_x) - reference_.segment<3>(r_hand_x)).norm();
    e.left_hand_m = (y.segment<3>(l_hand_x) - reference_.segment<3>(l_hand_x)).norm();
    e.com_m = (y.segment<2>(com_x) - reference_.segment<2>(com_x)).norm();
    e.waist_m = std::abs(y(waist_z) - reference_(waist_z));
    e.head_rad = (y.segment<3>(neck_pitch) - reference_.segment<3>(neck_pitch)).norm();
    e.torso_rad = (y.segment<3>(torso_pitch) - reference_.segment<3>(torso_pitch)).norm();
    e.arms_rad = (y.tail<8>() - reference_.tail<8>()).norm();
    e.feet_m = std::max((state_.frame_position(icub::right_sole) - foot_pos_[0]).norm(),
                        (state_.frame_position(icub::left_sole) - foot_pos_[1]).norm());
    e.polygon_margin_m = polygon_distance(state_.com().head<2>());
    return e;
  }

  /// Signed distance of a ground point to the support polygon (> 0 inside).
  [[nodiscard]] double polygon_distance(const Eigen::Vector2d& p) const noexcept {
    double d = 1e30;
    for (int e = 0; e < edges_; ++e) d = std::min(d, offset_[std::size_t(e)] - normal_[std::size_t(e)].dot(p));
    return d;
  }

  [[nodiscard]] const KinematicState& state() const noexcept { return state_; }
  [[nodiscard]] const Eigen::VectorXd& q() const noexcept { return q_; }
  [[nodiscard]] const Eigen::Isometry3d& base() const noexcept { return base_; }
  [[nodiscard]] const QP& qp() const noexcept { return *qp_; }
  [[nodiscard]] const WholeBodySettings& settings() const noexcept { return s_; }
  [[nodiscard]] int polygon_edges() const noexcept { return edges_; }

 private:
  /// Convex hull (counter-clockwise) of the 8 sole corners on the ground, as edge normals/offsets.
  void build_polygon() {
    const icub::SoleRectangle r;
    std::vector<Eigen::Vector2d> pts;
    for (int f : {0, 1}) {
      const double mirror = f == 0 ? 1.0 : -1.0;  // the left foot mirrors y
      for (double x : {r.x_min, r.x_max})
        for (double y : {r.y_min, r.y_max}) {
          const Eigen::Vector3d local(x, mirror * y, 0.0);
          const Eigen::Vector3d w = foot_pos_[f] + foot_rot_[f] * local;
          pts.emplace_back(w.x(), w.y());
        }
    }
    std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y()); });
    std::vector<Eigen::Vector2d> hull;
    const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
      return (a - o).x() * (b - o).y() - (a - o).y() * (b - o).x();
    };
    for (int pass = 0; pass < 2; ++pass) {
      const std::size_t start = hull.size();
      for (std::size_t i = 0; i < pts.size(); ++i) {
        const auto& p = pts[pass == 0 ? i : pts.size() - 1 - i];
        while (hull.size() >= start + 2 && cross(hull[hull.size() - 2], hull.back(), p) <= 0) hull.pop_back();
        hull.push_back(p);
      }
      hull.pop_back();
    }
    edges_ = int(std::min<std::size_t>(hull.size(), normal_.size()));
    for (int e = 0; e < edges_; ++e) {
      const Eigen::Vector2d a = hull[std::size_t(e)], b = hull[std::size_t((e + 1) % hull.size())];
      const Eigen::Vector2d edge = (b - a).normalized();
      normal_[std::size_t(e)] = Eigen::Vector2d(edge.y(), -edge.x());  // outward for a CCW hull
      offset_[std::size_t(e)] = normal_[std::size_t(e)].dot(a);
    }
  }

  const KinematicTree* tree_;
  WholeBodySettings s_;
  KinematicState state_;
  std::unique_ptr<QP> qp_;
  Eigen::Isometry3d base_ = Eigen::Isometry3d::Identity();
  Eigen::VectorXd q_, nu_;
  Eigen::Matrix<double, icub::joint_count, 1> velocity_ = Eigen::Matrix<double, icub::joint_count, 1>::Zero();  ///< The last period's joint velocities.
  Eigen::Matrix<double, 6, Eigen::Dynamic> jf_;
  Eigen::Matrix<double, 3, Eigen::Dynamic> jc_;
  Eigen::Matrix<double, 38, 1> lo_, hi_;
  Eigen::Matrix<double, 1, 38> row_;
  Eigen::Matrix<double, 6, 1> target6_;
  Eigen::Matrix<double, 3, 1> target3_;
  Eigen::Matrix<double, 2, 1> target2_;
  Eigen::Matrix<double, icub_signals::count, 1> previous_, reference_ = Eigen::Matrix<double, icub_signals::count, 1>::Zero();
  bool has_previous_ = false;
  std::array<double, 2> residual_{};  ///< Levels 3 and 4's task residuals in the last period.
  std::array<Eigen::Vector3d, 2> foot_pos_{};
  std::array<Eigen::Matrix3d, 2> foot_rot_{};
  std::array<Eigen::Vector2d, 8> normal_{};
  std::array<double, 8> offset_{};
  int edges_ = 0;
};

}  // namespace prescient
