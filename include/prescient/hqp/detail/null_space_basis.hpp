// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The HQP's basis Z of the freedom the higher levels leave, narrowed level by level by
/// a rank-revealing QR kept in compact WY form.
#pragma once

#include <prescient/hqp/detail/pivoted_qr.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

namespace prescient::detail {

/// An n × p basis Z with orthonormal columns (Z = I at the start). For the rows A of a level
/// (r × n), project() forms Mᵀ = (A Z)ᵀ and factor() computes the column-pivoted QR Mᵀ P = Q R
/// and its rank. With the reflectors in compact WY form, Q = I − V T Vᵀ (build_wy()), apply_q()
/// rotates a vector by Q or Qᵀ without forming Q, and keep() narrows the basis to the part the
/// rows leave free, Z ← (Z Q)(:, rank:), so that A Z = 0 afterwards. restrict() does all three.
/// Fixed capacity (n ≤ MaxVars, r ≤ MaxRows) in fixed-size storage: nothing allocates.
template <int MaxVars, int MaxRows, typename Scalar = double>
class NullSpaceBasis {
 public:
  using Square = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, 0, MaxVars, MaxVars>;
  using Projected = Eigen::Matrix<Scalar, MaxVars, MaxRows>;  // Mᵀ, p × r used
  using Gathered = Eigen::Matrix<Scalar, MaxRows, MaxVars, Eigen::RowMajor>;  // A, r × n used
  using QR = PivotedQR<MaxVars, MaxRows, Scalar>;

  /// Z = I (n × n).
  void reset(Eigen::Index n) noexcept {
    z_.setIdentity(n, n);
    identity_ = true;
  }

  /// The basis (n × p) and whether it is still the identity (no rows kept yet).
  [[nodiscard]] const Square& matrix() const noexcept { return z_; }
  [[nodiscard]] bool identity() const noexcept { return identity_; }
  [[nodiscard]] Eigen::Index dimension() const noexcept { return z_.cols(); }
  /// The last factor()'s QR of Mᵀ.
  [[nodiscard]] const QR& qr() const noexcept { return qr_; }

  /// mt(0:p, 0:r) = Zᵀ A(0:r, 0:n)ᵀ. Whole-body rows are structurally sparse (a hand depends on
  /// the base, torso and one arm): when fewer than three quarters of the columns are used by
  /// some row, only those enter the product.
  void project(const Gathered& a, int r, Projected& mt) noexcept {
    const Eigen::Index p = z_.cols(), n = z_.rows();
    row_scale_ = 0;
    for (int i = 0; i < r; ++i) row_scale_ = std::max(row_scale_, a.row(i).head(n).norm());
    if (identity_) {
      mt.topLeftCorner(p, r) = a.topRows(r).leftCols(p).transpose();
      return;
    }
    int used = 0;
    for (Eigen::Index c = 0; c < n; ++c) {
      bool any = false;
      for (int i = 0; i < r && !any; ++i) any = a(i, c) != Scalar(0);
      if (any) support_[std::size_t(used++)] = int(c);
    }
    if (4 * used >= 3 * n) {
      mt.topLeftCorner(p, r).noalias() = z_.transpose() * a.topLeftCorner(r, n).transpose();
      return;
    }
    for (int k = 0; k < used; ++k) {
      const int c = support_[std::size_t(k)];
      zs_.row(k).head(p) = z_.row(c);
      acomp_.col(k).head(r) = a.col(c).head(r);
    }
    mt.topLeftCorner(p, r).noalias() = zs_.topLeftCorner(used, p).transpose() * acomp_.topLeftCorner(r, used).transpose();
  }

  /// The column-pivoted QR of mt(0:p, 0:r), p = dimension(); returns the rank: the pivots above
  /// rank_tolerance times the largest pivot or the largest norm of the rows before their
  /// projection (the last project()), whichever is larger. So rows the basis already satisfies,
  /// which the projection leaves as rounding (a row of a higher level repeated, say), have rank 0
  /// and cost the basis no freedom. 0 when r = 0 or every pivot is 0.
  int factor(const Projected& mt, Eigen::Index r, Scalar rank_tolerance) noexcept {
    const Eigen::Index p = z_.cols(), kk = std::min(p, r);
    if (r > 0) qr_.compute(mt.topLeftCorner(p, r));
    const Scalar top = r > 0 ? std::max(qr_.maxPivot(), row_scale_) : Scalar(0);
    const auto& qrm = qr_.matrixQR();
    int rank = 0;
    for (Eigen::Index i = 0; i < kk; ++i)
      if (top > Scalar(0) && std::abs(qrm(i, i)) > rank_tolerance * top) ++rank;
    return rank;
  }

  /// The leading block of J, the inverse factor of the level's Hessian in the coordinates
  /// v = Qᵀu of the last factor() (Mᵀ of r columns, rank `rank`), into `j`, which is zero on entry:
  /// R⁻ᵀ when R is square, of full rank and well conditioned next to ε, else L⁻ᵀ with
  /// L Lᵀ = R_top R_topᵀ + εI (rank × rank). The caller sets the rest of J. False when that
  /// Cholesky factor fails.
  template <typename J>
  bool inverse_factor(int rank, Eigen::Index r, Scalar eps, J& j) noexcept {
    const Eigen::Index kk = std::min(z_.cols(), r);
    const auto& qrm = qr_.matrixQR();
    const Scalar last = kk > 0 ? std::abs(qrm(kk - 1, kk - 1)) : Scalar(0);
    if (rank == kk && kk == r && last * last > Scalar(1e6) * eps) {
      // Square, full rank and well conditioned (the pivots do not increase, so the last one
      // bounds the others): R Rᵀ is positive definite and ε would shift it by less than 1e-6
      // relative, so J = R⁻ᵀ (lower triangular, by forward substitution on Rᵀ J = I) skips
      // forming R Rᵀ + εI and its Cholesky factor. ε stays on the null-space block.
      for (Eigen::Index c = 0; c < kk; ++c) {
        j(c, c) = Scalar(1) / qrm(c, c);
        for (Eigen::Index i = c + 1; i < kk; ++i)
          j(i, c) = -qrm.col(i).segment(c, i - c).dot(j.col(c).segment(c, i - c)) / qrm(i, i);
      }
    } else {
      // J = diag(L⁻ᵀ, ε^-½ I) with L Lᵀ = R_top R_topᵀ + εI (rank × rank: R's rows below the
      // rank are rounding, and coupled through L they would move the point along them too).
      rtop_ = qrm.topRows(rank).template triangularView<Eigen::Upper>();
      small_.resize(rank, rank);
      small_.noalias() = rtop_.lazyProduct(rtop_.transpose());
      small_.diagonal().array() += eps;
      {
        Eigen::LLT<Eigen::Ref<Square>> llt(small_);
        if (llt.info() != Eigen::Success) return false;
      }
      // L⁻ᵀ by forward substitution on the columns of L⁻¹ (kk is small: plain loops beat a blocked solve).
      const auto& l = small_;
      for (Eigen::Index c = 0; c < rank; ++c) {
        j(c, c) = Scalar(1) / l(c, c);
        for (Eigen::Index i = c + 1; i < rank; ++i) {
          Scalar acc = 0;
          for (Eigen::Index k = c; k < i; ++k) acc += l(i, k) * j(c, k);
          j(c, i) = -acc / l(i, i);
        }
      }
    }
    return true;
  }

  /// V (p × kk, unit lower trapezoidal) and T (kk × kk, upper triangular) of the compact WY form
  /// Q = I − V T Vᵀ of the first kk reflectors of the last factor().
  void build_wy(Eigen::Index kk) noexcept {
    const Eigen::Index p = z_.cols();
    auto& v = vq_;
    auto& t = tq_;
    v = qr_.matrixQR().leftCols(kk).template triangularView<Eigen::UnitLower>();
    t.setZero(kk, kk);
    wv_.resize(kk);
    wt_.resize(kk);
    const auto& tau = qr_.hCoeffs();
    for (Eigen::Index i = 0; i < kk; ++i) {
      for (Eigen::Index c = 0; c < i; ++c) wv_(c) = -tau(i) * v.col(c).tail(p - i).dot(v.col(i).tail(p - i));
      for (Eigen::Index rr = 0; rr < i; ++rr) {
        Scalar acc = 0;
        for (Eigen::Index c = rr; c < i; ++c) acc += t(rr, c) * wv_(c);
        t(rr, i) = acc;
      }
      t(i, i) = tau(i);
    }
  }

  /// No rotation (Q = I, p × 0 reflectors) until the next build_wy().
  void clear_reflectors() noexcept { vq_.resize(z_.cols(), 0); }

  /// y ← Q y (or Qᵀ y when `transposed`) for Q = I − V T Vᵀ of build_wy(); y has p entries.
  template <typename D>
  void apply_q(Eigen::MatrixBase<D> const& y_, bool transposed) noexcept {
    auto& y = const_cast<Eigen::MatrixBase<D>&>(y_);
    const Eigen::Index kk = vq_.cols();
    wv_.head(kk).noalias() = vq_.transpose() * y;
    if (transposed)
      wt_.head(kk).noalias() = tq_.transpose() * wv_.head(kk);
    else
      wt_.head(kk).noalias() = tq_ * wv_.head(kk);
    y.noalias() -= vq_ * wt_.head(kk);
  }

  /// Z ← (Z Q)(:, rank:) = Z(:, rank:) − (Z V)(T V(rank:, :)ᵀ) for Q of build_wy(): only the
  /// columns kept are formed, in the cheaper of two product orders. Nothing for rank ≤ 0.
  void keep(Eigen::Index rank) noexcept {
    if (rank <= 0) return;
    const Eigen::Index p = z_.cols(), n = z_.rows(), kk = vq_.cols(), kept = p - rank;
    tv_.noalias() = tq_ * vq_.bottomRows(kept).transpose();
    if (identity_) {
      znew_.noalias() = -vq_ * tv_;
      znew_.bottomRows(kept).diagonal().array() += Scalar(1);
    } else if (p * kk * kept + n * p * kept < n * p * kk + n * kk * kept) {
      // Q(:, rank:) explicitly, then Z Q(:, rank:): fewer flops when few columns are kept.
      zv_.noalias() = -vq_ * tv_;
      zv_.bottomRows(kept).diagonal().array() += Scalar(1);
      znew_.noalias() = z_ * zv_;
    } else {
      zv_.noalias() = z_ * vq_;
      znew_ = z_.rightCols(kept);
      znew_.noalias() -= zv_ * tv_;
    }
    z_ = znew_;
    identity_ = false;
  }

  /// Keeps the rows of mt (p × r, from project()) satisfied for what follows: Z ← Z · null(M).
  /// Returns the rank of M.
  int restrict(const Projected& mt, Eigen::Index r, Scalar rank_tolerance) noexcept {
    const Eigen::Index p = z_.cols();
    if (r == 0 || p == 0) return 0;
    const int rank = factor(mt, r, rank_tolerance);
    if (rank == 0) return 0;
    build_wy(std::min(p, r));
    keep(rank);
    return rank;
  }

 private:
  Square z_, znew_, vq_, tq_, zv_, tv_, small_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, 0, MaxVars, MaxRows> rtop_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxVars, 1> wv_, wt_;
  QR qr_;
  Eigen::Matrix<Scalar, MaxRows, MaxVars> acomp_;
  Eigen::Matrix<Scalar, MaxVars, MaxVars> zs_;
  std::array<int, MaxVars> support_{};
  Scalar row_scale_ = 0;  // the largest norm of the last project()'s rows
  bool identity_ = true;
};

}  // namespace prescient::detail
