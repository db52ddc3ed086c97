// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Closed-loop tests of the iCub whole-body controller: feet stay fixed, the CoM stays in
/// the support polygon, the references are tracked by priority.
#include <prescient/control/whole_body_controller.hpp>

#include <catch2/catch.hpp>
#include <random>
#include <type_traits>

using namespace prescient;
using namespace prescient::icub_signals;

TEST_CASE("the controller tracks the hands while keeping the feet fixed and the CoM supported", "[control]") {
  const auto model = icub::model();
  WholeBodyController c(model);
  c.reset(icub::standing_posture());
  REQUIRE(c.polygon_edges() >= 4);
  const Eigen::VectorXd start = c.current_signals();
  CHECK(c.polygon_distance(start.segment<2>(com_x)) > 0);  // the standing posture is balanced
  Eigen::VectorXd ref = start;
  int errors = 0;
  double worst_feet = 0, worst_margin = 1;
  for (int k = 0; k < 300; ++k) {
    const double s = std::min(1.0, k / 200.0), e = s * s * (3 - 2 * s);
    ref = start;
    ref(r_hand_x) -= 0.08 * e;  // forward (x is backward)
    ref(r_hand_z) += 0.05 * e;
    ref(l_hand_y) -= 0.04 * e;
    ref(waist_z) -= 0.03 * e;   // crouch 3 cm
    ref(torso_pitch) += 0.2 * e;
    const Status st = c.step(ref);
    errors += is_error(st);
    const auto te = c.tracking_error();
    worst_feet = std::max(worst_feet, te.feet_m);
    worst_margin = std::min(worst_margin, te.polygon_margin_m);
  }
  const auto te = c.tracking_error();
  CHECK(errors == 0);
  CHECK(worst_feet < 1e-3);                  // feet fixed (level 1)
  CHECK(worst_margin > 0.0);                 // CoM projection inside the polygon (level 0)
  CHECK(te.right_hand_m < 0.01);             // hands tracked (level 2)
  CHECK(te.left_hand_m < 0.01);
  CHECK(te.waist_m < 0.005);
}

TEST_CASE("a CoM reference outside the support polygon is held at the boundary", "[control]") {
  const auto model = icub::model();
  WholeBodyController c(model);
  c.reset(icub::standing_posture());
  Eigen::VectorXd ref = c.current_signals();
  ref(com_y) += 0.3;  // far beyond the right foot
  double worst = 1;
  for (int k = 0; k < 200; ++k) {
    REQUIRE(is_success(c.step(ref)));
    worst = std::min(worst, c.tracking_error().polygon_margin_m);
  }
  CHECK(worst > 0.0);                                         // never leaves the polygon
  CHECK(c.tracking_error().polygon_margin_m < c.settings().com_margin_m + 0.005);  // but goes to its margin
  CHECK(c.tracking_error().feet_m < 1e-3);
}

TEST_CASE("joint limits and velocity bounds hold under an unreachable reference", "[control]") {
  const auto model = icub::model();
  WholeBodyController c(model);
  c.reset(icub::standing_posture());
  Eigen::VectorXd ref = c.current_signals();
  ref(r_elbow) = 5.0;      // far past the elbow limit
  ref(r_hand_x) -= 1.0;    // out of reach
  Eigen::VectorXd before = c.q();
  for (int k = 0; k < 200; ++k) {
    REQUIRE(is_success(c.step(ref)));
    const Eigen::VectorXd now = c.q();
    for (int j = 0; j < 32; ++j) {
      CHECK(now(j) >= model.joint(j).lower_rad - 1e-9);
      CHECK(now(j) <= model.joint(j).upper_rad + 1e-9);
      CHECK(std::abs(now(j) - before(j)) <= model.joint(j).velocity_rad_s * 0.01 + 1e-9);
    }
    before = now;
  }
  Eigen::VectorXd bad = ref;
  bad(3) = std::nan("");
  CHECK(c.step(bad) == Status::invalid_input);
  CHECK(c.step(Eigen::VectorXd::Zero(5)) == Status::invalid_input);
}

namespace wbc_test {

/// Both hands 15 cm further forward than they start, a few centimetres beyond the arms' reach,
/// over 1.5 s, then held for 1.5 s; the postures' references stay at the standing posture.
/// Returns the tracking error at the end. `reversals` counts, over every joint and period, the
/// acceleration changing sign with more than 2 rad/s² on both sides (a period-two oscillation
/// counts once per period); `rms_acceleration` is over every joint and period (rad/s²).
struct OutOfReach {
  TrackingError end;
  long reversals = 0;
  double rms_acceleration = 0;
};
inline OutOfReach out_of_reach(const KinematicTree& model, const WholeBodySettings& s) {
  WholeBodyController c(model, s);
  c.reset(icub::standing_posture());
  const Eigen::VectorXd start = c.current_signals();
  Eigen::VectorXd ref = start, before = c.q(), v_before = Eigen::VectorXd::Zero(model.joints()),
                  dv_before = v_before;
  OutOfReach r;
  double sum = 0;
  const int ticks = 300;
  for (int k = 0; k < ticks; ++k) {
    const double e = std::min(1.0, k / 150.0);
    ref(r_hand_x) = start(r_hand_x) - 0.15 * e;
    ref(l_hand_x) = start(l_hand_x) - 0.15 * e;
    REQUIRE(is_success(c.step(ref)));
    const Eigen::VectorXd v = (c.q() - before) / s.period_s, dv = v - v_before;
    for (int j = 0; j < model.joints(); ++j) {
      const double threshold = 2.0 * s.period_s;  // 2 rad/s² over one period
      r.reversals += k > 1 && dv(j) * dv_before(j) < 0 && std::abs(dv(j)) > threshold && std::abs(dv_before(j)) > threshold;
      sum += dv(j) * dv(j) / (s.period_s * s.period_s);
    }
    before = c.q();
    v_before = v;
    dv_before = dv;
  }
  r.end = c.tracking_error();
  r.rms_acceleration = std::sqrt(sum / double(ticks * model.joints()));
  return r;
}

}  // namespace wbc_test

TEST_CASE("out-of-reach hand targets drive the elbows and wrists to their bounds more slowly with damping", "[control]") {
  // The damped levels (WholeBodySettings::qp) reach as far as the undamped ones and spend the
  // elbows and wrists on the last millimetres more slowly. They still spend them: the hands are
  // on a higher level, and an unreachable target keeps asking for motion. (Before the smoothing
  // of level 4 the damped controller seemed to hold the arms, at 0.63 rad against 1.57: it was
  // oscillating at the velocity bounds, which the next test checks. Now it is at 1.14 after 3 s. The neck still goes to its
  // limit here: with the arms stretched it is what is left to keep the CoM, on a higher level,
  // in place.) Both without the residual damping, which the next tests check: with it, the
  // defaults, the arms are at 0.74 rad.
  const auto model = icub::model();
  WholeBodySettings damped_settings;
  damped_settings.hands_sensitivity_limit = damped_settings.postures_sensitivity_limit = 0;
  WholeBodySettings undamped_settings = damped_settings;
  undamped_settings.qp.regularisation = 1e-12;
  const auto damped = wbc_test::out_of_reach(model, damped_settings).end;
  const auto undamped = wbc_test::out_of_reach(model, undamped_settings).end;
  CAPTURE(damped.head_rad, damped.arms_rad, damped.right_hand_m, undamped.head_rad, undamped.arms_rad,
          undamped.right_hand_m);
  CHECK(damped.right_hand_m > 0.02);                          // out of reach indeed
  CHECK(damped.right_hand_m < undamped.right_hand_m + 0.005);  // reaches as far
  CHECK(damped.arms_rad < 0.8 * undamped.arms_rad);           // what the damping slows down
  CHECK(damped.head_rad <= undamped.head_rad);
  CHECK(damped.feet_m < 1e-3);
}

TEST_CASE("the smoothing of level 4 and the residual damping of levels 3 and 4 each stop the joints oscillating at their bounds",
          "[control]") {
  // With neither (smoothing_weight 0, both sensitivity limits 0), the out-of-reach reach
  // oscillates: joint velocities flip between their bounds every period, with accelerations of
  // 400 rad/s². The smoothing alone, the residual damping alone and the defaults (both) keep the
  // accelerations small; they hardly change sign. The damping needs both levels here.
  const auto model = icub::model();
  const auto with = [](double smoothing, double hands_limit, double postures_limit) {
    WholeBodySettings s;
    s.smoothing_weight = smoothing, s.hands_sensitivity_limit = hands_limit, s.postures_sensitivity_limit = postures_limit;
    return s;
  };
  const auto rough = wbc_test::out_of_reach(model, with(0, 0, 0));
  const auto smoothed = wbc_test::out_of_reach(model, with(1, 0, 0));
  const auto damped = wbc_test::out_of_reach(model, with(0, 100, 30));
  const auto hands_only = wbc_test::out_of_reach(model, with(0, 100, 0));
  const auto postures_only = wbc_test::out_of_reach(model, with(0, 0, 30));
  const auto both = wbc_test::out_of_reach(model, WholeBodySettings{});
  CAPTURE(rough.reversals, rough.rms_acceleration, smoothed.reversals, smoothed.rms_acceleration, damped.reversals,
          damped.rms_acceleration, hands_only.reversals, postures_only.reversals, both.reversals, both.rms_acceleration);
  CHECK(rough.reversals > 1000);
  CHECK(rough.rms_acceleration > 50);
  CHECK(hands_only.reversals > 1000);
  CHECK(postures_only.reversals > 1000);
  for (const auto* r : {&smoothed, &damped, &both}) {
    CHECK(r->reversals < 300);
    CHECK(r->rms_acceleration < 15);
    CHECK(r->end.right_hand_m < rough.end.right_hand_m + 0.002);  // reaches as far
    CHECK(r->end.feet_m < 1e-3);
  }
  CHECK(damped.reversals < 100);
  CHECK(both.reversals < 100);
  // The smoothing makes the elbows and wrists lag; the damping much less.
  CHECK(both.end.arms_rad < 0.8 * smoothed.end.arms_rad);
}

TEST_CASE("the residual damping raises a level's regularisation to its last residual over the limit, never below the QP's",
          "[control]") {
  const auto model = icub::model();
  WholeBodySettings s;
  WholeBodyController c(model, s);
  c.reset(icub::standing_posture());
  const Eigen::VectorXd start = c.current_signals();
  constexpr int hands = 3, postures = 4;
  const double base = s.qp.regularisation;
  for (int k = 0; k < 5; ++k) REQUIRE(is_success(c.step(start)));  // reachable: nothing to damp
  CHECK(c.qp().regularisation(hands) == base);
  CHECK(c.qp().regularisation(postures) == base);
  Eigen::VectorXd ref = start;
  double largest = 0;
  for (int k = 0; k < 200; ++k) {
    ref(r_hand_x) = start(r_hand_x) - 0.3 * std::min(1.0, k / 50.0);  // out of reach
    ref(l_hand_x) = start(l_hand_x) - 0.3 * std::min(1.0, k / 50.0);
    const double r3 = c.qp().result().level[hands].task_residual, r4 = c.qp().result().level[postures].task_residual;
    REQUIRE(is_success(c.step(ref)));
    CHECK(c.qp().regularisation(hands) == Approx(std::max(base, r3 / s.hands_sensitivity_limit)).epsilon(1e-12));
    CHECK(c.qp().regularisation(postures) == Approx(std::max(base, r4 / s.postures_sensitivity_limit)).epsilon(1e-12));
    largest = std::max(largest, c.qp().regularisation(hands));
  }
  CHECK(largest > 10 * base);  // the hands' residual did raise it
  // Back to a reachable reference, the residuals and with them the damping fade.
  for (int k = 0; k < 300; ++k) REQUIRE(is_success(c.step(start)));
  CHECK(c.qp().regularisation(hands) < 2 * base);
  // reset() forgets the residuals: the first step is damped as the QP's settings say.
  c.reset(icub::standing_posture());
  REQUIRE(is_success(c.step(ref)));
  CHECK(c.qp().regularisation(hands) == base);
  CHECK(c.qp().regularisation(postures) == base);
}

namespace wbc_test {

/// What a closed loop from the standing posture did: the largest sole displacement, the smallest
/// CoM margin to the polygon, the largest excess over a joint's velocity bound (rad/s) and
/// beyond a joint's limits (rad), and how many steps failed.
struct LoopFigures {
  double feet_m = 0, margin_m = 1, velocity_excess = 0, outside_rad = 0;
  int errors = 0;
};

/// Vectors of at most 64 entries, on the stack.
using Small = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 64, 1>;

/// Runs `ticks` steps; `move(k, start, ref)` changes the reference before step k.
template <typename Move>
LoopFigures closed_loop(const KinematicTree& model, const WholeBodySettings& s, int ticks, Move&& move) {
  WholeBodyController c(model, s);
  c.reset(icub::standing_posture());
  const Small start = c.current_signals();
  Small ref = start, before = c.q();
  LoopFigures f;
  for (int k = 0; k < ticks; ++k) {
    move(k, start, ref);
    f.errors += !is_success(c.step(ref));
    f.feet_m = std::max(f.feet_m, c.tracking_error().feet_m);
    f.margin_m = std::min(f.margin_m, c.tracking_error().polygon_margin_m);
    for (int j = 0; j < model.joints(); ++j) {
      const auto& spec = model.joint(j);
      f.velocity_excess = std::max(f.velocity_excess, std::abs(c.q()(j) - before(j)) / s.period_s - spec.velocity_rad_s);
      f.outside_rad = std::max({f.outside_rad, spec.lower_rad - c.q()(j), c.q()(j) - spec.upper_rad});
    }
    before = c.q();
  }
  return f;
}

}  // namespace wbc_test

TEST_CASE("CoM reference jumps the joints cannot follow do not slide the feet", "[control]") {
  // Random jumps of up to ±3 cm in the CoM reference every 0.5 s for 20 s, as when delayed
  // commands resume after an outage. With the feet on a level of their own (the default) they
  // hold; sharing a level with the CoM, the compromise slides them (by 15 mm in this run). The
  // jumps are passed on within one period here (no feed-forward limit), as before the limit
  // existed; with the default limit the shared level slid them by 1.6 mm.
  const auto model = icub::model();
  const auto worst_feet = [&](bool feet_first) {
    WholeBodySettings s;
    s.feet_first = feet_first;
    s.feedforward_limit_m_s = INFINITY;
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-0.03, 0.03);
    const auto f = wbc_test::closed_loop(model, s, 2000, [&](int k, const wbc_test::Small& start, wbc_test::Small& ref) {
      if (k % 50 == 0) ref(com_x) = start(com_x) + u(rng), ref(com_y) = start(com_y) + u(rng);
    });
    CHECK(f.errors == 0);
    CHECK(f.margin_m > 0);  // the CoM stays supported either way (level 0)
    return f.feet_m;
  };
  CHECK(worst_feet(true) < 1e-3);
  CHECK(worst_feet(false) > 5e-3);
}

TEST_CASE("random jumps in every reference keep the feet within 2 mm and every joint within its bounds", "[control]") {
  // Every tick, with probability 0.3, all 23 references jump to within ±0.3 (m or rad) of the
  // standing posture's. The joints then move at their velocity bounds most of the time, and the
  // velocities held over each period move the soles by second-order terms; the feet's own gain
  // takes them back (5 mm with the tasks' 10/s instead).
  const auto model = icub::model();
  const auto worst_feet = [&](double feet_gain) {
    WholeBodySettings s;
    s.feet_gain = feet_gain;
    std::mt19937 rng(3);
    std::uniform_real_distribution<double> u(-0.3, 0.3), coin(0, 1);
    const auto f = wbc_test::closed_loop(model, s, 2000, [&](int, const wbc_test::Small& start, wbc_test::Small& ref) {
      if (coin(rng) < 0.3)
        for (Eigen::Index i = 0; i < ref.size(); ++i) ref(i) = start(i) + u(rng);
    });
    CHECK(f.errors == 0);
    CHECK(f.velocity_excess < 1e-5);  // rad/s: the velocity bounds hold to the solver's tolerance
    CHECK(f.outside_rad <= 0);
    return f.feet_m;
  };
  CHECK(worst_feet(50) < 2e-3);
  CHECK(worst_feet(10) > 3e-3);
  WholeBodySettings bad;
  bad.feet_gain = 150;  // more than the whole error back in one 10 ms period
  CHECK_THROWS_WITH(WholeBodyController(model, bad), Catch::Contains("feet_gain must be in (0, 1 / period_s]"));
}

// The controller keeps a reference to its tree: `WholeBodyController c(icub::model());` would
// dangle, and does not compile.
static_assert(!std::is_constructible_v<WholeBodyController, KinematicTree>);
static_assert(!std::is_constructible_v<WholeBodyController, KinematicTree, WholeBodySettings>);
static_assert(std::is_constructible_v<WholeBodyController, const KinematicTree&, WholeBodySettings>);

TEST_CASE("a jump of a hand's reference is not followed within one period", "[control]") {
  // A delayed packet arriving after a burst moves the reference by centimetres at once. The
  // feed-forward velocity is limited (WholeBodySettings::feedforward_limit_m_s), so the hand
  // moves at most (limit + gain × jump) × period in the first period, and the error feedback
  // takes it the rest of the way. Without the limit the hand covers most of the jump at once.
  const auto model = icub::model();
  const auto first_and_last = [&](double limit) {
    WholeBodySettings s;
    s.feedforward_limit_m_s = limit;
    WholeBodyController c(model, s);
    c.reset(icub::standing_posture());
    Eigen::VectorXd ref = c.current_signals();
    REQUIRE(is_success(c.step(ref)));
    const Eigen::Vector3d before = c.current_signals().segment<3>(r_hand_x);
    ref(r_hand_z) += 0.03;  // 3 cm up, within reach
    REQUIRE(is_success(c.step(ref)));
    const double first = (c.current_signals().segment<3>(r_hand_x) - before).norm();
    for (int k = 0; k < 100; ++k) REQUIRE(is_success(c.step(ref)));
    return std::pair{first, c.tracking_error().right_hand_m};
  };
  const auto [limited_first, limited_end] = first_and_last(WholeBodySettings{}.feedforward_limit_m_s);
  const auto [free_first, free_end] = first_and_last(INFINITY);
  CAPTURE(limited_first, limited_end, free_first, free_end);
  const WholeBodySettings d;
  CHECK(limited_first <= (d.feedforward_limit_m_s + d.gain * 0.03) * d.period_s + 1e-4);
  CHECK(free_first > 1.5 * limited_first);
  CHECK(free_first > 0.02);  // most of the 3 cm at once
  CHECK(limited_end < 1e-3);  // the feedback closes the gap within 1 s
  CHECK(free_end < 1e-3);
}

TEST_CASE("settings that would freeze the robot or corrupt its bounds are refused at construction", "[control][errors]") {
  // Before, each of these constructed a controller whose every step failed (a NaN weight:
  // invalid_input; a negative QP tolerance: iteration_limit) or, for a NaN joint-limit margin,
  // whose steps succeeded with the joints' position limits silently dropped from level 0.
  const auto model = icub::model();
  using Catch::Contains;
  const auto with = [](auto change) {
    WholeBodySettings s;
    change(s);
    return s;
  };
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.hand_weight = std::nan(""); })), Contains("task weights"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.arm_weight = -1; })), Contains("task weights"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.limit_margin_rad = std::nan(""); })),
                    Contains("limit_margin_rad must be finite and >= 0"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.com_margin_m = -0.01; })), Contains("com_margin_m"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.polygon_gain = 0; })), Contains("polygon_gain must be in (0, 1]"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.gain = INFINITY; })), Contains("period and gain must be finite"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.qp.tolerance = -1; })), Contains("HierarchicalQP: settings need"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.feedforward_limit_m_s = 0; })),
                    Contains("feedforward_limit_m_s must be > 0"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.feedforward_limit_m_s = std::nan(""); })),
                    Contains("feedforward_limit_m_s must be > 0"));
  CHECK_NOTHROW(WholeBodyController(model, with([](auto& s) { s.feedforward_limit_m_s = INFINITY; })));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.smoothing_weight = -1; })),
                    Contains("smoothing_weight must be finite and >= 0"));
  CHECK_THROWS_WITH(WholeBodyController(model, with([](auto& s) { s.smoothing_weight = std::nan(""); })),
                    Contains("smoothing_weight must be finite and >= 0"));
  for (const double bad : {-1.0, std::nan(""), double(INFINITY)}) {
    CHECK_THROWS_WITH(WholeBodyController(model, with([bad](auto& s) { s.hands_sensitivity_limit = bad; })),
                      Contains("hands_sensitivity_limit and postures_sensitivity_limit must be finite and >= 0"));
    CHECK_THROWS_WITH(WholeBodyController(model, with([bad](auto& s) { s.postures_sensitivity_limit = bad; })),
                      Contains("hands_sensitivity_limit and postures_sensitivity_limit must be finite and >= 0"));
  }
  CHECK_NOTHROW(WholeBodyController(model, with([](auto& s) { s.com_margin_m = 0, s.limit_margin_rad = 0, s.polygon_gain = 1; })));
}
