// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Hierarchical QP benchmark on the synthetic iCub-shaped stack of hqp-anchors.md §5:
/// 38 variables (base 6, torso 3, head 3, arms 7 + 7, legs 6 + 6); level 0: 32 joint-velocity
/// bounds ±0.6 and 6 support-polygon rows; level 1: feet 12 rows + CoM xy; level 2: hands 3 + 3
/// (w = 1), waist height (w = 0.65); level 3: head 3 (w = 1), torso 3 (w = 0.72), elbows and
/// wrists 8 (w = 0.11). Jacobians and targets drift slowly over 2000 consecutive ticks.
/// Times include building every row. Residuals are compared with the same cascade run cold in
/// long double with a 1e-18 regularisation. Five passes over the same ticks: the first with the
/// reference solved between ticks (caches disturbed), the others back to back.
#include <prescient/hqp/hierarchical_qp.hpp>

#include "harness.hpp"

#include <cstdio>
#include <random>

using namespace prescient;

namespace {
constexpr int n = 38;
// Column blocks: base 0–5, torso 6–8, head 9–11, right arm 12–18, left arm 19–25, right leg 26–31, left leg 32–37.
using TaskJacobian = Eigen::Matrix<double, Eigen::Dynamic, n, 0, 12, n>;  // fixed capacity: no allocation
struct Stack {
  TaskJacobian j0[9], j1[9];  // per task: value and drift direction
  std::vector<int> cols[9];
  int rows[9];
  double phase[9];
};

Stack make_stack(std::mt19937& rng) {
  std::normal_distribution<double> g;
  Stack s;
  const auto range = [](int a, int b) {
    std::vector<int> v;
    for (int i = a; i < b; ++i) v.push_back(i);
    return v;
  };
  const auto join = [](std::vector<int> a, const std::vector<int>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
  };
  const auto base = range(0, 6), torso = range(6, 9), head = range(9, 12), rarm = range(12, 19), larm = range(19, 26),
             rleg = range(26, 32), lleg = range(32, 38);
  // 0 feet (12), 1 CoM xy (2), 2 right hand (3), 3 left hand (3), 4 waist z (1), 5 head (3),
  // 6 torso (3), 7 elbows+wrists (8), 8 polygon normal·J_com (uses CoM Jacobian, 2 rows)
  s.rows[0] = 12, s.cols[0] = join(base, join(rleg, lleg));
  s.rows[1] = 2, s.cols[1] = range(0, 38);
  s.rows[2] = 3, s.cols[2] = join(base, join(torso, rarm));
  s.rows[3] = 3, s.cols[3] = join(base, join(torso, larm));
  s.rows[4] = 1, s.cols[4] = join(base, join(rleg, lleg));
  s.rows[5] = 3, s.cols[5] = head;
  s.rows[6] = 3, s.cols[6] = torso;
  s.rows[7] = 8, s.cols[7] = {15, 16, 17, 18, 22, 23, 24, 25};
  for (int t = 0; t < 8; ++t) {
    s.j0[t] = TaskJacobian::Zero(s.rows[t], n);
    s.j1[t] = TaskJacobian::Zero(s.rows[t], n);
    for (int r = 0; r < s.rows[t]; ++r)
      for (int c : s.cols[t]) {
        s.j0[t](r, c) = g(rng) * (t >= 5 ? 0.0 : 1.0);
        s.j1[t](r, c) = 0.2 * g(rng);
      }
    s.phase[t] = 6.28 * std::uniform_real_distribution<double>()(rng);
  }
  // Postures are joint-space tasks: identity rows on their joints (plus a small drift).
  for (int r = 0; r < 3; ++r) s.j0[5](r, 9 + r) = 1, s.j0[6](r, 6 + r) = 1;
  for (int r = 0; r < 8; ++r) s.j0[7](r, s.cols[7][std::size_t(r)]) = 1;
  return s;
}

template <typename QP, typename Scalar>
void build(QP& qp, const Stack& s, int tick) {
  const double time = 0.01 * tick;
  // The rows are built as a real-time controller would: into fixed-capacity storage, no allocation.
  TaskJacobian jt;
  const auto jac = [&](int t) -> const TaskJacobian& {
    jt = s.j0[t] + std::sin(0.7 * time + s.phase[t]) * s.j1[t];
    return jt;
  };
  qp.clear();
  const int l0 = qp.add_level(), l1 = qp.add_level(), l2 = qp.add_level(), l3 = qp.add_level();
  Eigen::Matrix<Scalar, n, 1> lo, hi;
  lo.setConstant(Scalar(-1e30));
  hi.setConstant(Scalar(1e30));
  lo.tail(32).setConstant(Scalar(-0.6));
  hi.tail(32).setConstant(Scalar(0.6));
  static_cast<void>(qp.add_bounds(l0, lo, hi));
  // Support polygon (hexagon of normals N) on the CoM: N J_com ẋ ≤ 2 (margin − N com).
  const Eigen::Matrix<double, 2, n> jcom = jac(1);
  const Eigen::Vector2d com(0.05 * std::sin(0.9 * time), 0.04 * std::cos(0.6 * time));
  Eigen::Matrix<double, 6, n> poly;
  Eigen::Matrix<double, 6, 1> bound, minus;
  for (int k = 0; k < 6; ++k) {
    const Eigen::RowVector2d nk(std::cos(k * M_PI / 3), std::sin(k * M_PI / 3));
    poly.row(k) = nk * jcom;
    bound(k) = 2 * (0.03 - nk.dot(com));
    minus(k) = -1e30;
  }
  static_cast<void>(qp.add_inequality(l0, poly.template cast<Scalar>(), minus.template cast<Scalar>(), bound.template cast<Scalar>()));
  // Level 1: feet fixed (zero velocity), CoM xy towards a reference that leaves the polygon.
  static_cast<void>(qp.add_task(l1, jac(0).template cast<Scalar>(), Eigen::Matrix<Scalar, 12, 1>::Zero()));
  const Eigen::Vector2d com_ref(0.08 * std::sin(0.5 * time), 0.06 * std::sin(0.3 * time));
  static_cast<void>(qp.add_task(l1, jcom.template cast<Scalar>(), (2.0 * (com_ref - com)).template cast<Scalar>()));
  // Level 2: hands (w 1) and waist height (w 0.65).
  for (int t : {2, 3}) {
    Eigen::Vector3d v(0.1 * std::sin(time + t), 0.1 * std::cos(0.8 * time + t), 0.05 * std::sin(1.3 * time));
    static_cast<void>(qp.add_task(l2, jac(t).template cast<Scalar>(), v.template cast<Scalar>(), Scalar(1)));
  }
  static_cast<void>(qp.add_task(l2, jac(4).template cast<Scalar>(), Eigen::Matrix<Scalar, 1, 1>(Scalar(0.02 * std::sin(time))), Scalar(0.65)));
  // Level 3: postures: head (1), torso (0.72), elbows and wrists (0.11).
  const double weights[3] = {1.0, 0.72, 0.11};
  for (int t : {5, 6, 7}) {
    const Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 12, 1> v =
        Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 12, 1>::Constant(s.rows[t], 0.2 * std::sin(0.4 * time + t));
    static_cast<void>(qp.add_task(l3, jac(t).template cast<Scalar>(), v.template cast<Scalar>(), Scalar(weights[t - 5])));
  }
}
}  // namespace

int main() {
  std::mt19937 rng(2026);
  const Stack stack = make_stack(rng);
  auto qp = std::make_unique<HierarchicalQP<48, 96, 6, double>>(n);
  HierarchicalQPSettings exact;
  exact.regularisation = 1e-18;
  exact.warm_start = false;
  auto ref = std::make_unique<HierarchicalQP<40, 96, 6, long double>>(n, exact);
  Eigen::VectorXd x(n);
  Eigen::Matrix<long double, Eigen::Dynamic, 1> xr(n);
  std::vector<double> us;
  int failures = 0, relaxed = 0, level1_infeasible = 0;
  long active_total = 0;
  double worst[4] = {0, 0, 0, 0}, worst_violation = 0;
  // The residuals of the tick's solution x against the long-double reference, level by level.
  const auto check = [&](int tick) {
    build<decltype(*ref), long double>(*ref, stack, tick);
    static_cast<void>(ref->solve(xr));
    level1_infeasible += ref->result().level[1].task_residual > 1e-9L;
    // Residuals at the final solutions, level by level, and the hard-constraint violation.
    for (int l = 0; l < 4; ++l) {
      long double rq = 0, rr = 0;
      for (int i = 0; i < qp->rows(); ++i) {
        if (qp->level_of(i) != l) continue;
        if (qp->kind(i) == HierarchicalQP<48, 96, 6, double>::RowKind::inequality) {
          const double v = qp->row(i).dot(x);
          worst_violation = std::max({worst_violation, qp->lower(i) - v, v - qp->upper(i)});
          continue;
        }
        const long double eq = (long double)qp->row(i).dot(x) - qp->lower(i);
        const long double er = ref->row(i).dot(xr) - ref->lower(i);
        rq += qp->weight(i) * eq * eq;
        rr += ref->weight(i) * er * er;
      }
      worst[l] = std::max(worst[l], double(std::abs(std::sqrt(rq) - std::sqrt(rr))));
    }
  };
  // The same 2000 ticks, 5 passes. In the first, the long-double reference is solved between
  // the ticks (for the residuals): its workspace evicts the solver's from the caches, as other
  // work in a control loop would. The other 4 run back to back. A shared machine's interference
  // shows as passes that differ.
  constexpr int passes = 5;
  std::vector<bench::Timing> per_pass;
  std::vector<double> first_us;
  for (int pass = 0; pass < passes; ++pass) {
    std::vector<double> pass_us;
    for (int tick = 0; tick < 2000; ++tick) {
      const auto a = std::chrono::steady_clock::now();
      build<decltype(*qp), double>(*qp, stack, tick);
      const Status st = qp->solve(x);
      const auto b = std::chrono::steady_clock::now();
      pass_us.push_back(std::chrono::duration<double, std::micro>(b - a).count());
      failures += is_error(st);
      relaxed += st == Status::infeasible_relaxed && pass == 0;
      if (pass > 0) continue;
      active_total += qp->result().active_count;
      check(tick);
    }
    if (pass == 0)
      first_us = pass_us;
    else
      us.insert(us.end(), pass_us.begin(), pass_us.end());
    per_pass.push_back(bench::summarise(pass_us));
  }
  std::printf("HQP benchmark: iCub-shaped stack, 38 variables, 4 levels, %d rows (32 bounds + 6 polygon | 14 | 7 | 14),\n"
              "2000 consecutive ticks x %d passes, warm start, build + solve timed\n\n",
              qp->rows(), passes);
  bench::print_header();
  bench::print_row("build + solve, passes 2-5 (back to back)", bench::summarise(us));
  bench::print_row("build + solve, pass 1 (reference between ticks)", bench::summarise(first_us));
  std::printf("\nper pass, median / p99 us:");
  for (const auto& t : per_pass) std::printf("  %.1f / %.1f", t.median_us, t.p99_us);
  std::printf("\nfailures (error status) over all passes: %d; infeasible_relaxed: %d; level 1 infeasible (CoM outside): %d ticks\n",
              failures, relaxed, level1_infeasible);
  std::printf("mean active inequalities: %.2f; worst hard-constraint violation: %.2e\n", double(active_total) / 2000.0,
              std::max(0.0, worst_violation));
  std::printf("max |residual - long double reference| per level: L0 %.1e  L1 %.1e  L2 %.1e  L3 %.1e\n", worst[0],
              worst[1], worst[2], worst[3]);
  return 0;
}
