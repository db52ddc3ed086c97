// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the hierarchical QP: analytic cases, a brute-force lexicographic reference,
/// KKT conditions on random stacks, the weighted-QP limit, degenerate stacks, warm = cold.
#include <prescient/hqp/hierarchical_qp.hpp>

#include <Eigen/SVD>
#include <catch2/catch.hpp>
#include <algorithm>
#include <random>
#include <tuple>
#include <vector>

using namespace prescient;

namespace hqp_test {
using QP = HierarchicalQP<16, 64, 6>;
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;

struct Ineq {
  Eigen::RowVectorXd c;
  double lo, hi;
};
struct Level {
  Mat a;  // task rows (already multiplied by sqrt(weight))
  Vec b;
};

/// Exact lexicographic optimum by enumerating active sets (small n only): for each level the
/// optimal squared residual, given hard inequalities (assumed feasible) above every level.
std::vector<double> brute_force(int n, const std::vector<Ineq>& ineqs, const std::vector<Level>& levels) {
  Mat eq(0, n);
  Vec e(0);
  std::vector<double> best_values;
  const int m = int(ineqs.size());
  for (const auto& lv : levels) {
    double best = std::numeric_limits<double>::infinity();
    Vec best_x;
    // Subsets of at most n active rows, each at its lower or upper bound.
    std::vector<int> pick;
    std::function<void()> recurse = [&]() {
      // Evaluate this active set.
      Mat c(eq.rows() + Eigen::Index(pick.size()), n);
      Vec d(c.rows());
      c.topRows(eq.rows()) = eq;
      d.head(eq.rows()) = e;
      for (std::size_t k = 0; k < pick.size(); ++k) {
        const int r = pick[k] / 2;
        c.row(eq.rows() + Eigen::Index(k)) = ineqs[std::size_t(r)].c;
        d(eq.rows() + Eigen::Index(k)) = pick[k] % 2 ? ineqs[std::size_t(r)].hi : ineqs[std::size_t(r)].lo;
      }
      Vec x0 = Vec::Zero(n);
      Mat null = Mat::Identity(n, n);
      if (c.rows() > 0) {
        Eigen::JacobiSVD<Mat> svd(c, Eigen::ComputeFullU | Eigen::ComputeFullV);
        svd.setThreshold(1e-10);
        x0 = svd.solve(d);
        if ((c * x0 - d).norm() > 1e-8) return;  // inconsistent active set
        null = svd.matrixV().rightCols(n - svd.rank());
      }
      Vec x = x0;
      if (null.cols() > 0 && lv.a.rows() > 0) {
        Eigen::JacobiSVD<Mat> s2(lv.a * null, Eigen::ComputeThinU | Eigen::ComputeThinV);
        s2.setThreshold(1e-10);
        x = x0 + null * s2.solve(lv.b - lv.a * x0);
      }
      for (const auto& q : ineqs) {
        const double v = q.c.dot(x);
        if (v < q.lo - 1e-8 || v > q.hi + 1e-8) return;
      }
      const double f = (lv.a * x - lv.b).squaredNorm();
      if (f < best) best = f, best_x = x;
    };
    std::function<void(int)> enumerate = [&](int start) {
      recurse();
      if (int(pick.size()) >= n) return;
      for (int i = start; i < 2 * m; ++i) {
        if (i % 2 == 1 && std::find(pick.begin(), pick.end(), i - 1) != pick.end()) continue;
        pick.push_back(i);
        enumerate(i + (i % 2 == 0 ? 2 : 1));
        pick.pop_back();
      }
    };
    enumerate(0);
    REQUIRE(std::isfinite(best));
    best_values.push_back(best);
    // The optimal set keeps A x = A x*.
    Mat eq2(eq.rows() + lv.a.rows(), n);
    Vec e2(eq2.rows());
    eq2 << eq, lv.a;
    e2 << e, lv.a * best_x;
    eq = eq2;
    e = e2;
  }
  return best_values;
}

/// Builds `qp` from the same data: inequalities at level 0, then one task level each.
void build(QP& qp, const std::vector<Ineq>& ineqs, const std::vector<Level>& levels) {
  qp.clear();
  const int top = qp.add_level();
  for (const auto& q : ineqs) {
    Eigen::Matrix<double, 1, 1> lo, hi;
    lo << q.lo;
    hi << q.hi;
    REQUIRE(qp.add_inequality(top, q.c, lo, hi) == Status::ok);
  }
  for (const auto& lv : levels) {
    const int l = qp.add_level();
    REQUIRE(qp.add_task(l, lv.a, lv.b) == Status::ok);
  }
}

double residual(const Level& lv, const Vec& x) { return (lv.a * x - lv.b).squaredNorm(); }

/// A random problem: box |x_i| ≤ 1, two general inequalities, `levels` task levels.
/// With `sparse`, each level's rows use only a random half of the columns (as whole-body rows do),
/// which takes the solver's structurally sparse product path.
void random_problem(std::mt19937& rng, int n, int nlevels, int rows_per_level, std::vector<Ineq>& ineqs,
                    std::vector<Level>& levels, bool sparse = false) {
  std::normal_distribution<double> g;
  ineqs.clear();
  levels.clear();
  for (int i = 0; i < n; ++i) {
    Eigen::RowVectorXd c = Eigen::RowVectorXd::Zero(n);
    c(i) = 1;
    ineqs.push_back({c, -1.0, 1.0});
  }
  for (int i = 0; i < 2; ++i) {
    Eigen::RowVectorXd c(n);
    for (int j = 0; j < n; ++j) c(j) = g(rng);
    ineqs.push_back({c, -std::numeric_limits<double>::infinity(), 0.5});
  }
  for (int l = 0; l < nlevels; ++l) {
    Level lv{Mat(rows_per_level, n), Vec(rows_per_level)};
    for (Eigen::Index k = 0; k < lv.a.size(); ++k) lv.a.data()[k] = g(rng);
    for (Eigen::Index k = 0; k < lv.b.size(); ++k) lv.b(k) = 3 * g(rng);
    if (sparse) {
      std::vector<int> cols(static_cast<std::size_t>(n));
      for (int j = 0; j < n; ++j) cols[std::size_t(j)] = j;
      std::shuffle(cols.begin(), cols.end(), rng);
      for (std::size_t j = std::size_t(std::max(1, n / 2)); j < cols.size(); ++j) lv.a.col(cols[j]).setZero();
    }
    levels.push_back(lv);
  }
}
}  // namespace hqp_test
using namespace hqp_test;

TEST_CASE("analytic two- and three-level problems", "[hqp]") {
  QP qp(2);
  Vec x(2);
  // Level 0: x0 + x1 = 1; level 1: x0 = 2  →  (2, −1).
  const int a = qp.add_level(), b = qp.add_level();
  REQUIRE(qp.add_task(a, Eigen::RowVector2d(1, 1), Eigen::Matrix<double, 1, 1>(1.0)) == Status::ok);
  REQUIRE(qp.add_task(b, Eigen::RowVector2d(1, 0), Eigen::Matrix<double, 1, 1>(2.0)) == Status::ok);
  REQUIRE(qp.solve(x) == Status::ok);
  CHECK(x.isApprox(Eigen::Vector2d(2, -1), 1e-9));
  // A hard bound x1 ≥ −0.5 above both: (1.5, −0.5); a third level x1 = 5 has no freedom left.
  qp.clear();
  const int h = qp.add_level(), t0 = qp.add_level(), t1 = qp.add_level(), t2 = qp.add_level();
  const double inf = std::numeric_limits<double>::infinity();
  REQUIRE(qp.add_bounds(h, Eigen::Vector2d(-inf, -0.5), Eigen::Vector2d(inf, inf)) == Status::ok);
  REQUIRE(qp.add_task(t0, Eigen::RowVector2d(1, 1), Eigen::Matrix<double, 1, 1>(1.0)) == Status::ok);
  REQUIRE(qp.add_task(t1, Eigen::RowVector2d(1, 0), Eigen::Matrix<double, 1, 1>(2.0)) == Status::ok);
  REQUIRE(qp.add_task(t2, Eigen::RowVector2d(0, 1), Eigen::Matrix<double, 1, 1>(5.0)) == Status::ok);
  REQUIRE(qp.solve(x) == Status::ok);
  CHECK(x.isApprox(Eigen::Vector2d(1.5, -0.5), 1e-9));
  CHECK(qp.result().level[1].task_residual == Approx(0).margin(1e-9));
  CHECK(qp.result().level[2].task_residual == Approx(0.5).epsilon(1e-9));
  CHECK(qp.result().active_count == 1);
  CHECK(qp.result().free_dimension == 0);
}

TEST_CASE("weights inside a level trade off the rows", "[hqp]") {
  QP qp(1);
  Vec x(1);
  const int l = qp.add_level();
  REQUIRE(qp.add_task(l, Eigen::Matrix<double, 1, 1>(1.0), Eigen::Matrix<double, 1, 1>(0.0), 1.0) == Status::ok);
  REQUIRE(qp.add_task(l, Eigen::Matrix<double, 1, 1>(1.0), Eigen::Matrix<double, 1, 1>(1.0), 0.65) == Status::ok);
  REQUIRE(qp.solve(x) == Status::ok);
  CHECK(x(0) == Approx(0.65 / 1.65).epsilon(1e-10));  // argmin (x)² + 0.65 (x − 1)²
}

TEST_CASE("a level's own regularisation damps its least squares in the freedom left, and no other level", "[hqp]") {
  // Level 0: x0 + x1 + x2 = 3. Level 1: three rows no x meets together, in level 0's freedom,
  // damped by ε: the step v from level 0's point x̄ minimises ‖A₁(x̄ + v) − b₁‖² + ε s ‖v‖² over
  // that freedom, s = max(1, trace(Nᵀ A₁ᵀ A₁ N) / 2), N an orthonormal basis of it. With an
  // inactive inequality row on level 1 too (the level's QP then has a constraint), and with an
  // equality row on it that the damping must not loosen: x0 = 1.5, still met exactly.
  const int extra = GENERATE(0, 1, 2);  // nothing, an inactive inequality, an equality
  CAPTURE(extra);
  const Eigen::RowVector3d a0(1, 1, 1);
  Eigen::Matrix3d a1;
  a1 << 1, -1, 0, 0, 1, -1, 1, 0, -1;
  const Eigen::Vector3d b1(1, 2, 4);
  // The freedom left to level 1's tasks, and the point they start from: level 0's (1, 1, 1), or
  // with the equality the solver's own point after it (the stack without level 1's tasks and
  // without the last level): the nearest of x0 = 1.5, (1.5, 0.75, 0.75).
  Mat fixed(extra == 2 ? 2 : 1, 3);
  fixed.row(0) = a0;
  if (extra == 2) fixed.row(1) = Eigen::RowVector3d(1, 0, 0);
  Eigen::JacobiSVD<Mat> svd(fixed, Eigen::ComputeFullV);
  const Mat nb = svd.matrixV().rightCols(3 - fixed.rows());
  Vec xbar = Eigen::Vector3d::Ones();
  if (extra == 2) {
    QP before(3, HierarchicalQPSettings{.damping = false});
    const int l0 = before.add_level(), l1 = before.add_level();
    REQUIRE(before.add_task(l0, a0, Eigen::Matrix<double, 1, 1>(3.0)) == Status::ok);
    REQUIRE(before.add_equality(l1, Eigen::RowVector3d(1, 0, 0), Eigen::Matrix<double, 1, 1>(1.5)) == Status::ok);
    REQUIRE(before.solve(xbar) == Status::ok);
    CHECK((xbar - Eigen::Vector3d(1.5, 0.75, 0.75)).norm() < 1e-12);
  }
  const Mat m = a1 * nb;
  const double scale = std::max(1.0, (m.transpose() * m).trace() / double(nb.cols()));
  QP qp(3);
  Vec x(3);
  const auto solve = [&](double eps) {
    qp.clear();
    const int l0 = qp.add_level(), l1 = qp.add_level();
    REQUIRE(qp.add_task(l0, a0, Eigen::Matrix<double, 1, 1>(3.0)) == Status::ok);
    REQUIRE(qp.add_task(l1, a1, b1) == Status::ok);
    if (extra == 1) REQUIRE(qp.add_inequality(l1, Eigen::RowVector3d(1, 0, 0), Eigen::Matrix<double, 1, 1>(-100.0),
                                              Eigen::Matrix<double, 1, 1>(100.0)) == Status::ok);
    if (extra == 2) REQUIRE(qp.add_equality(l1, Eigen::RowVector3d(1, 0, 0), Eigen::Matrix<double, 1, 1>(1.5)) == Status::ok);
    CHECK(qp.regularisation(l1) == qp.settings().regularisation);
    if (eps > 0) REQUIRE(qp.set_regularisation(l1, eps) == Status::ok);
    REQUIRE(qp.solve(x) == Status::ok);
  };
  for (const double eps : {0.3, 3.0}) {
    CAPTURE(eps);
    solve(eps);
    CHECK(qp.regularisation(1) == eps);
    const Mat h = m.transpose() * m + eps * scale * Mat::Identity(nb.cols(), nb.cols());
    const Vec y = h.ldlt().solve(m.transpose() * (b1 - a1 * xbar));
    const Eigen::Vector3d expected = xbar + nb * y;
    CHECK((x - expected).norm() < 1e-9);
    CHECK(a0.dot(x) == Approx(3.0).epsilon(1e-12));  // level 0 is not damped with it
    if (extra == 2) CHECK(x(0) == Approx(1.5).epsilon(1e-12));  // nor level 1's equality
  }
  // Undamped (the settings' 1e-12): the least squares of level 1 in that freedom.
  solve(0);
  const Vec y = m.colPivHouseholderQr().solve(b1 - a1 * xbar);
  CHECK((x - (xbar + nb * y)).norm() < 1e-9);
  // Refused: unknown levels and an ε that is not finite and > 0; the level keeps its value.
  REQUIRE(qp.set_regularisation(1, 0.5) == Status::ok);
  for (const double bad : {0.0, -1.0, std::nan(""), double(INFINITY)}) CHECK(qp.set_regularisation(1, bad) == Status::invalid_input);
  CHECK(qp.set_regularisation(-1, 0.5) == Status::invalid_input);
  CHECK(qp.set_regularisation(2, 0.5) == Status::invalid_input);
  CHECK(qp.regularisation(1) == 0.5);
  // clear() and add_level() restore the settings' value.
  qp.clear();
  CHECK(qp.add_level() == 0);
  CHECK(qp.add_level() == 1);
  CHECK(qp.regularisation(1) == qp.settings().regularisation);
}

TEST_CASE("without inequalities the point is the hierarchy's minimum-norm least squares, damped or not", "[hqp]") {
  // Task and equality levels only: x₀ = A₀⁺ b₀, then x_{k+1} = x_k + N_k (A_{k+1} N_k)⁺ (b_{k+1} −
  // A_{k+1} x_k), N_k an orthonormal basis of what the levels above leave free (SVD). The levels'
  // own steps are minimal, so the damping level (min ‖x‖²) must leave this point as it is; without
  // it nothing may move the point along the free directions either (a step solved with
  // ε = 10⁻¹² once drifted there by up to 10⁻³).
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 9;
  for (const bool damping : {false, true}) {
    QP qp(n, HierarchicalQPSettings{.damping = damping});
    Vec x(n);
    for (int trial = 0; trial < 60; ++trial) {
      CAPTURE(damping, trial);
      qp.clear();
      Vec expected = Vec::Zero(n);
      Mat free = Mat::Identity(n, n);
      const int levels = 2 + trial % 3;
      for (int l = 0; l < levels && free.cols() > 0; ++l) {
        const bool equality = (trial + l) % 2 == 1;
        // Equalities within the freedom left (so that they can be met), tasks up to overdetermined;
        // every fifth level repeats a row (rank-deficient).
        const int rows = equality ? 1 + int(rng() % std::min<unsigned>(3, unsigned(free.cols())))
                                  : 1 + int(rng() % 4);
        Mat a(rows, n);
        Vec b(rows);
        for (int i = 0; i < rows; ++i) {
          for (int j = 0; j < n; ++j) a(i, j) = u(rng);
          b(i) = 2 * u(rng);
        }
        if ((trial + l) % 5 == 0 && rows > 1) {
          a.row(rows - 1) = a.row(0);
          b(rows - 1) = equality ? b(0) : b(0) + 0.5;
        }
        const int level = qp.add_level();
        REQUIRE((equality ? qp.add_equality(level, a, b) : qp.add_task(level, a, b)) == Status::ok);
        const Mat m = a * free;
        Eigen::JacobiSVD<Mat> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
        svd.setThreshold(1e-10);
        expected += free * svd.solve(b - a * expected);
        free = (free * svd.matrixV().rightCols(m.cols() - svd.rank())).eval();
      }
      REQUIRE(qp.solve(x) == Status::ok);
      CHECK((x - expected).norm() < 1e-9 * std::max(1.0, expected.norm()));
    }
  }
}

TEST_CASE("double and long double agree on random stacks with inequalities, damped or not", "[hqp]") {
  // The same stacks of tasks, one-row equalities and two-sided inequalities, solved in double and
  // in long double. Rounding that ε = 10⁻¹² scaled by 1/ε along a level's free directions once
  // put them 10⁻³ apart without the damping level.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  const int n = 10;
  for (const bool damping : {false, true}) {
    HierarchicalQP<12, 48, 5> qd(n, HierarchicalQPSettings{.damping = damping});
    HierarchicalQP<12, 48, 5, long double> ql(n, HierarchicalQPSettings{.damping = damping});
    Vec xd(n);
    Eigen::Matrix<long double, Eigen::Dynamic, 1> xl(n);
    for (int trial = 0; trial < 300; ++trial) {
      CAPTURE(damping, trial);
      qd.clear();
      ql.clear();
      const int levels = 2 + trial % 3;
      for (int l = 0; l < levels; ++l) {
        REQUIRE(qd.add_level() == l);
        REQUIRE(ql.add_level() == l);
        const int kind = int(rng() % 3), rows = kind == 2 ? 1 : 1 + int(rng() % 3);
        Mat a(rows, n);
        Vec b(rows), lo(rows), hi(rows);
        for (int i = 0; i < rows; ++i) {
          for (int j = 0; j < n; ++j) a(i, j) = u(rng);
          b(i) = 2 * u(rng);
          lo(i) = -0.5 + 0.3 * u(rng);
          hi(i) = lo(i) + 0.4 + 0.3 * u(rng);
        }
        const auto al = a.cast<long double>();
        if (kind == 0) {
          REQUIRE(qd.add_task(l, a, b) == Status::ok);
          REQUIRE(ql.add_task(l, al, b.cast<long double>()) == Status::ok);
        } else if (kind == 1) {
          REQUIRE(qd.add_inequality(l, a, lo, hi) == Status::ok);
          REQUIRE(ql.add_inequality(l, al, lo.cast<long double>(), hi.cast<long double>()) == Status::ok);
        } else {
          REQUIRE(qd.add_equality(l, a, b) == Status::ok);
          REQUIRE(ql.add_equality(l, al, b.cast<long double>()) == Status::ok);
        }
      }
      const Status sd = qd.solve(xd);
      REQUIRE(is_success(sd));
      REQUIRE(ql.solve(xl) == sd);
      const Vec xref = xl.cast<double>();
      CHECK((xd - xref).norm() < 1e-9 * std::max(1.0, xref.norm()));
    }
  }
}

TEST_CASE("random small stacks match the brute-force lexicographic optimum", "[hqp]") {
  std::mt19937 rng(1);
  QP qp(3);
  Vec x(3);
  for (int trial = 0; trial < 60; ++trial) {
    std::vector<Ineq> ineqs;
    std::vector<Level> levels;
    random_problem(rng, 3, 3, 1 + trial % 2, ineqs, levels, trial % 3 == 2);
    build(qp, ineqs, levels);
    const Status st = qp.solve(x);
    REQUIRE(is_success(st));
    const auto ref = brute_force(3, ineqs, levels);
    CAPTURE(trial);
    for (std::size_t l = 0; l < levels.size(); ++l)
      CHECK(residual(levels[l], x) == Approx(ref[l]).epsilon(1e-9).margin(1e-9));
    for (const auto& q : ineqs) {
      CHECK(q.c.dot(x) >= q.lo - 1e-9);
      CHECK(q.c.dot(x) <= q.hi + 1e-9);
    }
  }
}

TEST_CASE("random larger stacks satisfy the KKT conditions of every level", "[hqp]") {
  std::mt19937 rng(7);
  QP qp(10);
  Vec x(10);
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<Ineq> ineqs;
    std::vector<Level> levels;
    random_problem(rng, 10, 3, 3, ineqs, levels, trial % 2 == 1);
    build(qp, ineqs, levels);
    REQUIRE(is_success(qp.solve(x)));
    // Active inequalities at the solution.
    std::vector<std::pair<Eigen::RowVectorXd, int>> active;
    for (const auto& q : ineqs) {
      const double v = q.c.dot(x);
      REQUIRE(v >= q.lo - 1e-9);
      REQUIRE(v <= q.hi + 1e-9);
      if (std::abs(v - q.lo) < 1e-7) active.push_back({q.c, +1});
      if (std::abs(v - q.hi) < 1e-7) active.push_back({q.c, -1});
    }
    // Level k: ∇f_k = Σ λ_j s_j c_j + (higher levels' rows) μ, with λ ≥ 0 (stationarity and
    // dual feasibility of the lexicographic KKT conditions).
    Mat higher(0, 10);
    for (std::size_t k = 0; k < levels.size(); ++k) {
      const Vec grad = levels[k].a.transpose() * (levels[k].a * x - levels[k].b);
      Mat basis(10, Eigen::Index(active.size()) + higher.rows());
      for (std::size_t j = 0; j < active.size(); ++j) basis.col(Eigen::Index(j)) = active[j].second * active[j].first.transpose();
      basis.rightCols(higher.rows()) = higher.transpose();
      Vec coef = basis.cols() ? Vec(basis.completeOrthogonalDecomposition().solve(grad)) : Vec(0);
      const double stationarity = basis.cols() ? (basis * coef - grad).norm() : grad.norm();
      CAPTURE(trial, k, stationarity);
      CHECK(stationarity < 1e-6 * std::max(1.0, grad.norm()));
      for (std::size_t j = 0; j < active.size() && higher.rows() == 0; ++j) CHECK(coef(Eigen::Index(j)) >= -1e-6);
      Mat h2(higher.rows() + levels[k].a.rows(), 10);
      h2 << higher, levels[k].a;
      higher = h2;
    }
  }
}

TEST_CASE("a weighted QP converges to the hierarchy as the weight ratio grows", "[hqp]") {
  std::mt19937 rng(3);
  std::vector<Ineq> ineqs;
  std::vector<Level> levels;
  random_problem(rng, 6, 2, 3, ineqs, levels);
  QP hier(6), flat(6);
  Vec xh(6), xw(6);
  build(hier, ineqs, levels);
  REQUIRE(is_success(hier.solve(xh)));
  double previous = std::numeric_limits<double>::infinity();
  for (double w : {1e1, 1e2, 1e3, 1e4, 1e5}) {
    flat.clear();
    const int top = flat.add_level(), l = flat.add_level();
    for (const auto& q : ineqs)
      REQUIRE(flat.add_inequality(top, q.c, Eigen::Matrix<double, 1, 1>(q.lo), Eigen::Matrix<double, 1, 1>(q.hi)) == Status::ok);
    REQUIRE(flat.add_task(l, levels[0].a, levels[0].b, w) == Status::ok);
    REQUIRE(flat.add_task(l, levels[1].a, levels[1].b, 1.0) == Status::ok);
    REQUIRE(is_success(flat.solve(xw)));
    const double gap = (xw - xh).norm();
    CAPTURE(w, gap);
    CHECK(gap < previous * 1.0001);
    previous = gap;
  }
  CHECK(previous < 1e-3);
}

TEST_CASE("degenerate stacks: duplicated, zero and rank-deficient rows", "[hqp]") {
  QP qp(3);
  Vec x(3);
  const int a = qp.add_level(), b = qp.add_level();
  Mat j(3, 3);
  j << 1, 2, 3, 2, 4, 6, 0, 0, 0;  // rank 1: a duplicated (scaled) row and a zero row
  REQUIRE(qp.add_task(a, j, Eigen::Vector3d(1, 2, 0.5)) == Status::ok);
  REQUIRE(qp.add_task(b, Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 1, 1)) == Status::ok);
  REQUIRE(qp.solve(x) == Status::ok);
  CHECK(x.allFinite());
  CHECK(Eigen::RowVector3d(1, 2, 3).dot(x) == Approx(1.0).epsilon(1e-9));  // row 1 and 2 agree
  CHECK(qp.result().level[0].task_residual == Approx(0.5).epsilon(1e-9));  // only the zero row misses
  CHECK(qp.result().level[0].rank == 1);
  // Level 1 is then the projection of (1,1,1) onto the plane x·(1,2,3) = 1.
  const Eigen::Vector3d nrm(1, 2, 3);
  const Eigen::Vector3d expect = Eigen::Vector3d::Ones() - nrm * (nrm.dot(Eigen::Vector3d::Ones()) - 1) / nrm.squaredNorm();
  CHECK(x.isApprox(expect, 1e-9));
}

TEST_CASE("a task against an active inequality (CoM against the polygon) is a least-squares compromise", "[hqp]") {
  QP qp(2);
  Vec x(2);
  const int hard = qp.add_level(), com = qp.add_level(), post = qp.add_level();
  const Eigen::RowVector2d c(1, 1);
  // Polygon row c·x ≤ 0.2, CoM task c·x = 0.5 (outside), duplicated, then a posture task.
  REQUIRE(qp.add_inequality(hard, c, Eigen::Matrix<double, 1, 1>(-1e30), Eigen::Matrix<double, 1, 1>(0.2)) == Status::ok);
  Mat two(2, 2);
  two << 1, 1, 1, 1;
  REQUIRE(qp.add_task(com, two, Eigen::Vector2d(0.5, 0.5)) == Status::ok);
  REQUIRE(qp.add_task(post, Eigen::Matrix2d::Identity(), Eigen::Vector2d(1.0, 0.0)) == Status::ok);
  REQUIRE(qp.solve(x) == Status::ok);
  CHECK(c.dot(x) == Approx(0.2).epsilon(1e-9));
  CHECK(qp.result().level[1].task_residual == Approx(std::sqrt(2.0) * 0.3).epsilon(1e-9));
  CHECK(x.isApprox(Eigen::Vector2d(0.6, -0.4), 1e-9));  // closest to (1, 0) on the line
}

TEST_CASE("contradictory hard constraints give a least-squares compromise and say so", "[hqp]") {
  QP qp(2);
  Vec x(2);
  const int hard = qp.add_level(), task = qp.add_level();
  REQUIRE(qp.add_bounds(hard, Eigen::Vector2d(0, -1), Eigen::Vector2d(1, 1)) == Status::ok);
  REQUIRE(qp.add_inequality(hard, Eigen::RowVector2d(1, 0), Eigen::Matrix<double, 1, 1>(2.0),
                            Eigen::Matrix<double, 1, 1>(1e30)) == Status::ok);  // x0 ≥ 2 contradicts x0 ≤ 1
  REQUIRE(qp.add_task(task, Eigen::RowVector2d(0, 1), Eigen::Matrix<double, 1, 1>(0.3)) == Status::ok);
  CHECK(qp.solve(x) == Status::infeasible_relaxed);
  CHECK(qp.result().level[0].status == Status::infeasible_relaxed);
  CHECK(x(0) == Approx(1.5).epsilon(1e-9));  // violations split in the least-squares sense
  CHECK(x(1) == Approx(0.3).epsilon(1e-9));  // the lower level still gets the remaining freedom
  CHECK(qp.result().level[0].violation == Approx(0.5).epsilon(1e-9));
  // An equality on the relaxed level, below a task that leaves it freedom: level 0 puts x at
  // (1, 1, 1, 1); level 1 meets x0 = 1.5 and splits x1 ≥ 1 against x1 ≤ 0 at 0.5, keeping the sum,
  // so x2 = x3 = 1 are untouched, with the damping level or without it (the point is solved again
  // with the violated rows frozen; the slack QP's own point was 1.3·10⁻⁶ off without damping).
  for (const bool damping : {true, false}) {
    CAPTURE(damping);
    HierarchicalQP<8, 16, 4> q4(4, HierarchicalQPSettings{.damping = damping});
    Vec x4(4);
    const int l0 = q4.add_level(), l1 = q4.add_level();
    REQUIRE(q4.add_task(l0, Eigen::RowVector4d(1, 1, 1, 1), Eigen::Matrix<double, 1, 1>(4.0)) == Status::ok);
    REQUIRE(q4.add_equality(l1, Eigen::RowVector4d(1, 0, 0, 0), Eigen::Matrix<double, 1, 1>(1.5)) == Status::ok);
    REQUIRE(q4.add_inequality(l1, Eigen::RowVector4d(0, 1, 0, 0), Eigen::Matrix<double, 1, 1>(1.0),
                              Eigen::Matrix<double, 1, 1>(1e30)) == Status::ok);
    REQUIRE(q4.add_inequality(l1, Eigen::RowVector4d(0, 1, 0, 0), Eigen::Matrix<double, 1, 1>(-1e30),
                              Eigen::Matrix<double, 1, 1>(0.0)) == Status::ok);
    CHECK(q4.solve(x4) == Status::infeasible_relaxed);
    CHECK((x4 - Eigen::Vector4d(1.5, 0.5, 1, 1)).norm() < 1e-11);
  }
  // The compromise is the smallest step from where the level started, not from where the failed
  // QP stopped: x0 + x1 ≥ 2 is met first by moving both, x0 ≤ 0 then moves x1 to 2, and x0 ≥ 1
  // contradicts it. The compromise splits x0 at 0.5, and x1 = 1.5 meets the first row with the
  // smallest step from 0 (the failed QP's x1 = 2 stayed, without damping, before).
  for (const bool damping : {true, false})
    for (const bool equality : {false, true}) {  // an equality makes the level's QP run at once
      CAPTURE(damping, equality);
      HierarchicalQP<8, 16, 4> q3(3, HierarchicalQPSettings{.damping = damping});
      Vec x3(3);
      const int l0 = q3.add_level();
      using V1 = Eigen::Matrix<double, 1, 1>;
      if (equality) REQUIRE(q3.add_equality(l0, Eigen::RowVector3d(0, 0, 1), V1(0.0)) == Status::ok);
      REQUIRE(q3.add_inequality(l0, Eigen::RowVector3d(1, 1, 0), V1(2.0), V1(1e30)) == Status::ok);
      REQUIRE(q3.add_inequality(l0, Eigen::RowVector3d(1, 0, 0), V1(-1e30), V1(0.0)) == Status::ok);
      REQUIRE(q3.add_inequality(l0, Eigen::RowVector3d(1, 0, 0), V1(1.0), V1(1e30)) == Status::ok);
      CHECK(q3.solve(x3) == Status::infeasible_relaxed);
      CHECK((x3 - Eigen::Vector3d(0.5, 1.5, 0)).norm() < 1e-11);
    }
}

TEST_CASE("feasible hard constraints do not change an unconstrained solution", "[hqp]") {
  QP with(2), without(2);
  Vec a(2), b(2);
  for (QP* q : {&with, &without}) {
    const int hard = q->add_level(), task = q->add_level();
    if (q == &with) REQUIRE(q->add_bounds(hard, Eigen::Vector2d(-5, -5), Eigen::Vector2d(5, 5)) == Status::ok);
    REQUIRE(q->add_task(task, Eigen::Matrix2d::Identity(), Eigen::Vector2d(0.3, -0.7)) == Status::ok);
  }
  REQUIRE(with.solve(a) == Status::ok);
  REQUIRE(without.solve(b) == Status::ok);
  CHECK(a.isApprox(b, 1e-12));
}

TEST_CASE("feasible stacks scaled by 10^-150 to 10^150 are solved as at unit scale: the tolerance follows the problem's size",
          "[hqp]") {
  // Stacks feasible by construction around x0: equalities and the upper levels' tasks hold at x0,
  // inequalities (some of zero width, some one-sided, some duplicated) and bounds contain it; the
  // last level's tasks are arbitrary. Scaling every right-hand side and bound by c scales the
  // solution by c. With an absolute tolerance, rounding at 10^4 and above made some of them look
  // infeasible (infeasible_relaxed) and failed others; with one absolute below unit size only,
  // solutions at 10^-8 and below were wrong under `ok`.
  constexpr int n = 12;
  std::mt19937 rng(7);
  std::normal_distribution<double> g;
  std::uniform_real_distribution<double> u(0, 1);
  HierarchicalQP<16, 96, 6> qp(n);
  int compared = 0;
  for (int trial = 0; trial < 600; ++trial) {
    struct Row {
      Eigen::RowVectorXd a;
      double lo, hi;
      int kind, level;  // kind 0 task, 1 equality, 2 inequality
    };
    Vec x0(n);
    for (int i = 0; i < n; ++i) x0(i) = g(rng);
    const int levels = 1 + int(u(rng) * 4);
    std::vector<Row> rows;
    Vec blo(n), bhi(n);
    int bound_level = -1;
    const auto random_row = [&] {
      Eigen::RowVectorXd a(n);
      for (int j = 0; j < n; ++j) a(j) = g(rng);
      return a;
    };
    for (int l = 0; l < levels; ++l) {
      const int kinds = int(u(rng) * 16);
      if (kinds & 1)
        for (int r = 1 + int(u(rng) * 4); r > 0; --r) {
          const auto a = random_row();
          const double b = l == levels - 1 ? 3 * g(rng) : a.dot(x0);
          rows.push_back({a, b, b, 0, l});
        }
      if (kinds & 2)
        for (int r = 1 + int(u(rng) * 3); r > 0; --r) {
          const auto a = random_row();
          rows.push_back({a, a.dot(x0), a.dot(x0), 1, l});
        }
      if (kinds & 4)
        for (int r = 1 + int(u(rng) * 6); r > 0; --r) {
          const auto a = random_row();
          const double v = a.dot(x0), s = u(rng);
          const double lo = v - (s < 0.2 ? 0.0 : u(rng));
          const double hi = s > 0.8 ? std::numeric_limits<double>::infinity() : v + (s < 0.3 ? 0.0 : u(rng));
          rows.push_back({a, lo, hi, 2, l});
          if (u(rng) < 0.1) rows.push_back({a, lo, hi, 2, l});
        }
      if ((kinds & 8) && bound_level < 0) {
        bound_level = l;
        for (int i = 0; i < n; ++i) blo(i) = x0(i) - u(rng), bhi(i) = x0(i) + u(rng);
      }
    }
    const auto solve = [&](double c, Vec& x) {
      qp.clear();
      for (int l = 0; l < levels; ++l) REQUIRE(qp.add_level() == l);
      for (const Row& r : rows) {
        const Eigen::Matrix<double, 1, 1> lo(c * r.lo), hi(c * r.hi);
        const Status st = r.kind == 0   ? qp.add_task(r.level, r.a, lo)
                          : r.kind == 1 ? qp.add_equality(r.level, r.a, lo)
                                        : qp.add_inequality(r.level, r.a, lo, hi);
        REQUIRE(st == Status::ok);
      }
      if (bound_level >= 0) REQUIRE(qp.add_bounds(bound_level, (c * blo).eval(), (c * bhi).eval()) == Status::ok);
      x.resize(n);
      return qp.solve(x);
    };
    Vec x1, xc;
    const Status unit = solve(1.0, x1);
    if (unit != Status::ok) continue;  // a rare degenerate case at unit scale: not this test's subject
    ++compared;
    for (const double c : {1e3, 1e6, 1e9, 1e150, 1e-4, 1e-8, 1e-150}) {
      INFO("trial " << trial << ", scale " << c);
      REQUIRE(solve(c, xc) == Status::ok);
      CHECK((xc / c - x1).norm() <= 1e-6 * (1 + x1.norm()));
      double miss = 0;  // the constraints hold, relative to the scale
      for (const Row& r : rows)
        if (r.kind > 0) miss = std::max({miss, c * r.lo - r.a.dot(xc), r.a.dot(xc) - c * r.hi});
      if (bound_level >= 0) miss = std::max({miss, (c * blo - xc).maxCoeff(), (xc - c * bhi).maxCoeff()});
      CHECK(miss <= 1e-8 * c);
    }
  }
  CHECK(compared >= 590);
}

TEST_CASE("a stack whose right-hand sides and bounds are all zero is solved at x = 0, and one at 10^-300 as at 1",
          "[hqp]") {
  // The tolerance's floor is the data's size (here 0, then 10^-300): nothing is taken for
  // rounding, and nothing is lost to it.
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  Eigen::MatrixXd a(3, 6), c(2, 6), t(4, 6);
  for (Eigen::MatrixXd* m : {&a, &c, &t})
    for (Eigen::Index i = 0; i < m->size(); ++i) m->data()[i] = g(rng);
  Eigen::VectorXd lo(6), hi(6), b(3), clo(2), chi(2), tb(4);
  lo << -1, -2, -1, -3, -1, -2;
  hi << 2, 1, 3, 1, 2, 1;
  b << 0.5, -0.25, 0.125;
  clo << -0.5, -1;
  chi << 0.25, std::numeric_limits<double>::infinity();
  tb << 1, -2, 3, -4;
  HierarchicalQP<8, 32, 4> qp(6);
  const auto solve = [&](double scale, Eigen::VectorXd& x) {
    qp.clear();
    const int hard = qp.add_level(), eq = qp.add_level(), task = qp.add_level();
    REQUIRE(qp.add_bounds(hard, (scale * lo).eval(), (scale * hi).eval()) == Status::ok);
    const Eigen::Vector2d upper(scale * chi(0), chi(1));  // the second row is one-sided (0 · ∞ is NaN)
    REQUIRE(qp.add_inequality(hard, c, (scale * clo).eval(), upper) == Status::ok);
    REQUIRE(qp.add_equality(eq, a, (scale * b).eval()) == Status::ok);
    REQUIRE(qp.add_task(task, t, (scale * tb).eval()) == Status::ok);
    x.setConstant(6, 1.0);
    return qp.solve(x);
  };
  Eigen::VectorXd x0, x1, xs;
  REQUIRE(solve(0.0, x0) == Status::ok);
  CHECK(x0.isZero(0.0));
  REQUIRE(solve(1.0, x1) == Status::ok);
  CHECK((a * x1 - b).norm() < 1e-12);
  REQUIRE(solve(1e-300, xs) == Status::ok);
  CHECK((xs / 1e-300 - x1).norm() <= 1e-9 * x1.norm());
}

TEST_CASE("warm starts give the cold result", "[hqp]") {
  std::mt19937 rng(11);
  std::vector<Ineq> ineqs;
  std::vector<Level> levels;
  HierarchicalQPSettings cold_settings;
  cold_settings.warm_start = false;
  QP warm(8), cold(8, cold_settings);
  Vec xw(8), xc(8);
  random_problem(rng, 8, 3, 2, ineqs, levels);
  for (int tick = 0; tick < 50; ++tick) {
    for (auto& lv : levels) lv.b.array() += 0.05 * std::sin(0.3 * tick);  // slowly drifting targets
    build(warm, ineqs, levels);
    build(cold, ineqs, levels);
    REQUIRE(is_success(warm.solve(xw)));
    REQUIRE(is_success(cold.solve(xc)));
    CHECK((xw - xc).norm() < 1e-9 * std::max(1.0, xc.norm()));
  }
}

TEST_CASE("bad input is rejected without changing the problem", "[hqp][errors]") {
  CHECK_THROWS_WITH(QP(20), Catch::Contains("capacity"));
  // Settings that would fail every solve (or, for a NaN, every factorisation) are refused at
  // construction instead.
  for (const auto& bad : {HierarchicalQPSettings{.max_iterations = 0}, HierarchicalQPSettings{.regularisation = std::nan("")},
                          HierarchicalQPSettings{.regularisation = 0}, HierarchicalQPSettings{.tolerance = -1},
                          HierarchicalQPSettings{.rank_tolerance = 1}, HierarchicalQPSettings{.rank_tolerance = INFINITY}})
    CHECK_THROWS_WITH(QP(2, bad), Catch::Contains("HierarchicalQP: settings need"));
  CHECK_NOTHROW(QP(2, HierarchicalQPSettings{.regularisation = 10}));  // heavy damping is a choice
  QP qp(2);
  Vec x(2), wrong(3);
  const int l = qp.add_level();
  CHECK(qp.add_task(l, Eigen::RowVector3d(1, 1, 1), Eigen::Matrix<double, 1, 1>(0)) == Status::invalid_input);
  CHECK(qp.add_task(5, Eigen::RowVector2d(1, 1), Eigen::Matrix<double, 1, 1>(0)) == Status::invalid_input);
  CHECK(qp.add_task(l, Eigen::RowVector2d(1, std::nan("")), Eigen::Matrix<double, 1, 1>(0)) == Status::invalid_input);
  CHECK(qp.add_task(l, Eigen::RowVector2d(1, 1), Eigen::Matrix<double, 1, 1>(0), -1.0) == Status::invalid_input);
  CHECK(qp.add_bounds(l, Eigen::Vector2d(1, 0), Eigen::Vector2d(0, 1)) == Status::invalid_input);  // lo > hi
  CHECK(qp.rows() == 0);
  CHECK(qp.solve(wrong) == Status::invalid_input);
  for (int i = 0; i < 32; ++i) REQUIRE(qp.add_task(l, Eigen::RowVector2d(1, i), Eigen::Matrix<double, 1, 1>(0)) == Status::ok);
  Mat big(40, 2);
  big.setOnes();
  CHECK(qp.add_task(l, big, Vec::Zero(40)) == Status::capacity_exceeded);
}

TEST_CASE("the pivoted QR reconstructs A P, orders its pivots and reveals rank", "[hqp]") {
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  detail::PivotedQR<12, 16> qr;
  for (const auto& [m, k, rank] : {std::tuple{9, 5, 5}, std::tuple{5, 9, 5}, std::tuple{10, 7, 3}, std::tuple{6, 6, 0}}) {
    Mat a = Mat::Zero(m, k);
    if (rank > 0) {
      Mat l(m, rank), r(rank, k);
      for (Eigen::Index i = 0; i < l.size(); ++i) l.data()[i] = g(rng);
      for (Eigen::Index i = 0; i < r.size(); ++i) r.data()[i] = g(rng);
      a = l * r;
    }
    qr.compute(a);
    const Eigen::Index steps = std::min(m, k);
    Mat q = Mat::Identity(m, m);
    q.applyOnTheLeft(qr.householderQ());
    const Mat rr = qr.matrixQR().triangularView<Eigen::Upper>();
    CAPTURE(m, k, rank);
    CHECK((q.transpose() * q - Mat::Identity(m, m)).norm() < 1e-12);
    // Q R is A with its columns permuted: every column of Q R is a column of A.
    const Mat qrp = q * rr;
    for (Eigen::Index j = 0; j < k; ++j) {
      double best = 1e300;
      for (Eigen::Index c = 0; c < k; ++c) best = std::min(best, (qrp.col(j) - a.col(c)).norm());
      CHECK(best < 1e-10 * std::max(1.0, a.norm()));
    }
    int revealed = 0;
    for (Eigen::Index i = 0; i < steps; ++i) {
      if (i > 0) CHECK(std::abs(rr(i, i)) <= std::abs(rr(i - 1, i - 1)) * (1 + 1e-12) + 1e-14);
      revealed += std::abs(rr(i, i)) > 1e-10 * std::max(qr.maxPivot(), 1e-300);
    }
    CHECK(revealed == rank);
  }
}

TEST_CASE("rows a higher level already fixes cost the lower levels no freedom", "[hqp]") {
  // Level 0 fixes a·x = 1 (a task or an equality row); level 1 repeats it, scaled; level 2 asks
  // for x = t. The lexicographic optimum is t projected onto a·x = 1, whatever level 1 says.
  const Eigen::RowVector3d a(0.3, 0.7, -0.2);
  const Vec t = (Vec(3) << 1, 2, 3).finished();
  const Vec expected = t - a.transpose() * (a.dot(t) - 1) / a.squaredNorm();
  for (const bool equality : {false, true}) {
    CAPTURE(equality);
    QP qp(3);
    const int l0 = qp.add_level(), l1 = qp.add_level(), l2 = qp.add_level();
    const Vec one = Vec::Ones(1), two = Vec::Constant(1, 2.0);
    if (equality) {
      REQUIRE(qp.add_equality(l0, a, one) == Status::ok);
      REQUIRE(qp.add_equality(l1, Eigen::RowVector3d(2 * a), two) == Status::ok);
    } else {
      REQUIRE(qp.add_task(l0, a, one) == Status::ok);
      REQUIRE(qp.add_task(l1, Eigen::RowVector3d(2 * a), two) == Status::ok);
    }
    REQUIRE(qp.add_task(l2, Mat::Identity(3, 3), t) == Status::ok);
    Vec x(3);
    REQUIRE(qp.solve(x) == Status::ok);
    CHECK((x - expected).norm() < 1e-9);
    CHECK(std::abs(a.dot(x) - 1) < 1e-12);
    if (!equality) {
      CHECK(qp.result().level[1].rank == 0);
      CHECK(qp.result().level[2].rank == 2);
    }
    CHECK(qp.result().level[2].task_residual == Approx(std::abs(a.dot(t) - 1) / a.norm()).epsilon(1e-9));
  }
}
