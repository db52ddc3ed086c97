// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the hierarchical QP's parts: the null-space basis against a second
/// factorisation, its WY rotation and inverse factor, and the row set's checks and residuals.
#include <prescient/hqp/detail/null_space_basis.hpp>
#include <prescient/hqp/detail/row_set.hpp>

#include <Eigen/QR>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <tuple>

using namespace prescient;

namespace hqp_parts_test {
using Mat = Eigen::MatrixXd;
using Vec = Eigen::VectorXd;
using Basis = detail::NullSpaceBasis<12, 24>;
using Rows = detail::RowSet<12, 24>;

/// An m × n matrix of rank `rank` (0 < rank ≤ min(m, n)) whose columns outside `cols` are zero.
Mat low_rank(Eigen::Index m, Eigen::Index n, Eigen::Index rank, std::mt19937& rng, Eigen::Index cols = -1) {
  std::normal_distribution<double> g;
  const Eigen::Index used = cols < 0 ? n : cols;
  Mat l(m, rank), r(rank, used);
  for (Eigen::Index i = 0; i < l.size(); ++i) l.data()[i] = g(rng);
  for (Eigen::Index i = 0; i < r.size(); ++i) r.data()[i] = g(rng);
  Mat a = Mat::Zero(m, n);
  a.leftCols(used) = l * r;
  return a;
}

/// Restricts `basis` by the rows of `a` (as the HQP does: gathered, projected, restricted).
int restrict_by(Basis& basis, const Mat& a) {
  Basis::Gathered rows;
  rows.setZero();
  rows.topLeftCorner(a.rows(), a.cols()) = a;
  Basis::Projected mt;
  basis.project(rows, int(a.rows()), mt);
  return basis.restrict(mt, a.rows(), 1e-10);
}

/// The orthogonal projector onto the null space of `a`, from a complete orthogonal decomposition.
Mat null_projector(const Mat& a) {
  Eigen::CompleteOrthogonalDecomposition<Mat> cod(a);
  cod.setThreshold(1e-10);
  return Mat::Identity(a.cols(), a.cols()) - cod.pseudoInverse() * a;
}
}  // namespace hqp_parts_test

using namespace hqp_parts_test;

TEST_CASE("the null-space basis narrows to the rows' null space, level by level", "[hqp]") {
  std::mt19937 rng(3);
  const Eigen::Index n = 10;
  // Each step adds rows of a given rank using some of the columns: dense ones take the full
  // product, sparse ones (under three quarters of the columns) the compressed one.
  for (const auto& [r1, k1, c1, r2, k2, c2] :
       {std::tuple{5, 3, -1, 4, 2, -1}, std::tuple{4, 4, 6, 3, 2, 3}, std::tuple{6, 2, 4, 6, 5, -1}, std::tuple{3, 3, -1, 5, 4, 7}}) {
    CAPTURE(r1, k1, c1, r2, k2, c2);
    Basis basis;
    basis.reset(n);
    CHECK(basis.identity());
    CHECK(basis.dimension() == n);
    const Mat a1 = low_rank(r1, n, k1, rng, c1);
    CHECK(restrict_by(basis, a1) == k1);
    CHECK_FALSE(basis.identity());
    CHECK(basis.dimension() == n - k1);
    const Mat a2 = low_rank(r2, n, k2, rng, c2);
    Mat both(r1 + r2, n);
    both << a1, a2;
    const Eigen::Index rank_both = Eigen::ColPivHouseholderQR<Mat>(both).setThreshold(1e-10).rank();
    // The second restriction adds the rank a2 has in what a1 left.
    CHECK(restrict_by(basis, a2) == rank_both - k1);
    const Mat z = basis.matrix();
    CHECK(z.cols() == n - rank_both);
    CHECK((z.transpose() * z - Mat::Identity(z.cols(), z.cols())).norm() < 1e-12);
    CHECK((both * z).norm() < 1e-10 * both.norm());
    // The same subspace as the second method's: equal orthogonal projectors.
    CHECK((z * z.transpose() - null_projector(both)).norm() < 1e-9);
  }
  SECTION("rows the basis already satisfies, and no rows, keep it") {
    Basis basis;
    basis.reset(n);
    const Mat a = low_rank(4, n, 2, rng);
    REQUIRE(restrict_by(basis, a) == 2);
    const Mat before = basis.matrix();
    CHECK(restrict_by(basis, Mat(3 * a.topRows(2))) == 0);  // in the span of rows already kept
    CHECK(restrict_by(basis, Mat::Zero(0, n)) == 0);
    CHECK(basis.matrix() == before);
  }
}

TEST_CASE("the null-space basis's WY rotation is the QR's Q, and its inverse factor inverts the Hessian", "[hqp]") {
  std::mt19937 rng(5);
  std::normal_distribution<double> g;
  const Eigen::Index n = 9;
  // (rows kept before, rows of the level, their rank, ε): the last two are square, of full rank
  // and well conditioned (J = R⁻ᵀ); the others take the Cholesky branch.
  for (const auto& [kept, r, rank, eps] : {std::tuple{0, 4, 4, 1e-3}, std::tuple{3, 6, 3, 1e-2}, std::tuple{2, 3, 3, 1e-1},
                                           std::tuple{0, 9, 9, 1e-12}, std::tuple{2, 7, 7, 1e-12}}) {
    CAPTURE(kept, r, rank, eps);
    Basis basis;
    basis.reset(n);
    if (kept > 0) REQUIRE(restrict_by(basis, low_rank(kept, n, kept, rng)) == kept);
    const Eigen::Index p = basis.dimension();
    const Mat a = low_rank(r, n, rank, rng);
    Basis::Gathered rows;
    rows.setZero();
    rows.topLeftCorner(r, n) = a;
    Basis::Projected mt;
    basis.project(rows, r, mt);
    CHECK((mt.topLeftCorner(p, r) - basis.matrix().transpose() * a.transpose()).norm() < 1e-12 * (1 + a.norm()));
    const int found = basis.factor(mt, r, 1e-10);
    CHECK(found == std::min<Eigen::Index>(rank, p));
    const Eigen::Index kk = std::min(p, Eigen::Index(r));
    basis.build_wy(kk);
    Mat q = Mat::Identity(p, p);
    q.applyOnTheLeft(basis.qr().householderQ());
    const Vec y = Vec::NullaryExpr(p, [&] { return g(rng); });
    Vec qy = y, qty = y;
    basis.apply_q(qy, false);
    basis.apply_q(qty, true);
    CHECK((qy - q * y).norm() < 1e-12 * y.norm());
    CHECK((qty - q.transpose() * y).norm() < 1e-12 * y.norm());
    // J Jᵀ (R_top R_topᵀ + εI) = I on the leading rank × rank block (R = the QR's R, rows 0..rank).
    Mat j = Mat::Zero(p, p);
    REQUIRE(basis.inverse_factor(found, r, eps, j));
    const Mat rtop = basis.qr().matrixQR().topLeftCorner(found, r).triangularView<Eigen::Upper>();
    const Mat jb = j.topLeftCorner(found, found);
    const Mat h = rtop * rtop.transpose() + eps * Mat::Identity(found, found);
    CHECK((jb * jb.transpose() * h - Mat::Identity(found, found)).norm() < 1e-8);
    CHECK(j.bottomRows(p - found).isZero(0));  // nothing written outside the block
    CHECK(j.rightCols(p - found).isZero(0));
    // Keeping the level's null space: Z ← (Z Q)(:, rank:), so the level's rows vanish on it.
    const Mat zq = basis.matrix() * q;
    basis.keep(found);
    CHECK((basis.matrix() - zq.rightCols(p - found)).norm() < 1e-12);
    CHECK((a * basis.matrix()).norm() < 1e-10 * a.norm());
  }
  SECTION("a Hessian that is not positive definite is refused") {
    Basis basis;
    basis.reset(3);
    Basis::Gathered rows;
    rows.setZero();
    rows.topLeftCorner(3, 3) << 1, 2, 3, 0, 1, 1, 1, 3, 4;  // rank 2: the Cholesky branch
    Basis::Projected mt;
    basis.project(rows, 3, mt);
    REQUIRE(basis.factor(mt, 3, 1e-10) == 2);
    Mat j = Mat::Zero(3, 3);
    CHECK(basis.inverse_factor(2, 3, 1e-3, j));
    CHECK_FALSE(basis.inverse_factor(2, 3, -1e3, j));
  }
}

TEST_CASE("the row set checks rows as they are added and reports the residuals", "[hqp]") {
  Rows rows;
  rows.reset(3);
  using K = detail::RowKind;
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  Mat a(2, 3);
  a << 1, 2, 0, 0, -1, 3;
  const Vec b = (Vec(2) << 1, -2).finished();
  REQUIRE(rows.append(0, K::task, a, b, b, 4.0) == Status::ok);
  REQUIRE(rows.append(1, K::equality, a.topRows(1), b.head(1), b.head(1), 1.0) == Status::ok);
  const Vec lo = (Vec(2) << -inf, 0).finished(), hi = (Vec(2) << 0.5, inf).finished();
  REQUIRE(rows.append(1, K::inequality, a, lo, hi, 1.0) == Status::ok);
  const Vec blo = (Vec(3) << -1, -1, 0).finished(), bhi = (Vec(3) << 1, 1, 0.2).finished();
  REQUIRE(rows.append_bounds(1, blo, bhi) == Status::ok);
  REQUIRE(rows.count == 8);
  CHECK(rows.norm(0) == Approx(std::sqrt(5.0)));
  CHECK(rows.bound_of[5] == 0);
  CHECK(rows.bound_of[7] == 2);
  CHECK(rows.bound_of[4] == -1);

  // Each error leaves the rows as they were.
  const Vec one = Vec::Ones(1);
  CHECK(rows.append(0, K::task, Mat::Ones(1, 2), one, one, 1.0) == Status::invalid_input);       // wrong width
  CHECK(rows.append(0, K::task, Mat::Ones(1, 3), Vec::Ones(2), Vec::Ones(2), 1.0) == Status::invalid_input);
  CHECK(rows.append(0, K::task, Mat::Constant(1, 3, nan), one, one, 1.0) == Status::invalid_input);
  CHECK(rows.append(0, K::equality, Mat::Ones(1, 3), Vec::Constant(1, inf), Vec::Constant(1, inf), 1.0) ==
        Status::invalid_input);                                                                     // infinite target
  CHECK(rows.append(0, K::inequality, Mat::Ones(1, 3), Vec::Constant(1, 2), one, 1.0) == Status::invalid_input);  // lo > hi
  CHECK(rows.append(0, K::inequality, Mat::Ones(1, 3), Vec::Constant(1, nan), one, 1.0) == Status::invalid_input);
  CHECK(rows.append_bounds(0, Vec::Ones(2), Vec::Ones(2)) == Status::invalid_input);
  CHECK(rows.append_bounds(0, Vec::Ones(3), Vec::Zero(3)) == Status::invalid_input);
  CHECK(rows.append(0, K::task, Mat::Ones(17, 3), Vec::Ones(17), Vec::Ones(17), 1.0) == Status::capacity_exceeded);
  CHECK(rows.count == 8);
  // A partly valid block adds nothing: its bad row is checked before any row is stored.
  const Vec bad = (Vec(2) << 0, nan).finished();
  CHECK(rows.append(0, K::task, a, bad, bad, 1.0) == Status::invalid_input);
  CHECK(rows.count == 8);

  const Vec x = (Vec(3) << 0.3, -0.7, 0.5).finished();
  for (int i = 0; i < rows.count; ++i) CHECK(rows.value(i, x) == Approx(rows.a.row(i).dot(x)).margin(1e-15));
  double task = -1, eq = -1, viol = -1;
  rows.residuals(0, x, task, eq, viol);
  CHECK(task == Approx(std::sqrt(4.0 * (a * x - b).squaredNorm())));
  CHECK(eq == 0);
  CHECK(viol == 0);
  rows.residuals(1, x, task, eq, viol);
  CHECK(task == 0);
  CHECK(eq == Approx(std::abs(a.row(0).dot(x) - b(0))));
  // The largest violation of level 1's rows: a.row(1)·x = 2.2 ≥ 0 holds; a.row(0)·x = −1.1 ≤ 0.5
  // holds; the bound x₂ ≤ 0.2 is violated by 0.3.
  CHECK(viol == Approx(0.3));
}
