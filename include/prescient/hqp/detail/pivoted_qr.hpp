// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A small fixed-capacity Householder QR with column pivoting, for the HQP's per-level
/// factorisations (tens of rows and columns, where per-call overhead dominates the flops).
#pragma once

#include <Eigen/Core>
#include <Eigen/Householder>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace prescient::detail {

/// A P = Q R for an m × k matrix A (m ≤ MaxRows, k ≤ MaxCols), Q = H₀ H₁ … with
/// H_i = I − τ_i v_i v_iᵀ. Storage as in LAPACK's geqp3: R on and above the diagonal of
/// matrixQR(), the essential part of v_i below it (v_i(i) = 1 implicit). Columns are chosen by
/// largest remaining norm, downdated step by step and recomputed where the downdate cancels.
/// Allocation-free.
template <int MaxRows, int MaxCols, typename Scalar = double>
class PivotedQR {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, 0, MaxRows, MaxCols>;
  using Coeffs = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, (MaxRows < MaxCols ? MaxRows : MaxCols), 1>;

  template <typename D>
  void compute(const Eigen::MatrixBase<D>& a) noexcept {
    qr_ = a;
    const Eigen::Index m = qr_.rows(), k = qr_.cols(), steps = std::min(m, k);
    tau_.resize(steps);
    norms_.resize(k);
    max_pivot_ = 0;
    full_.resize(k);
    for (Eigen::Index j = 0; j < k; ++j) full_(j) = norms_(j) = qr_.col(j).squaredNorm();
    for (Eigen::Index i = 0; i < steps; ++i) {
      // Pivot: the column with the largest norm below row i.
      Eigen::Index best = i;
      Scalar best_norm = -1;
      for (Eigen::Index j = i; j < k; ++j)
        if (norms_(j) > best_norm) best_norm = norms_(j), best = j;
      if (best != i) {
        qr_.col(i).swap(qr_.col(best));
        std::swap(norms_(i), norms_(best));
        std::swap(full_(i), full_(best));
      }
      // Reflector for column i (the conventions of Eigen's makeHouseholder).
      const Scalar c0 = qr_(i, i);
      const Scalar tail = m - i - 1 > 0 ? qr_.col(i).tail(m - i - 1).squaredNorm() : Scalar(0);
      Scalar beta, tau;
      if (tail <= std::numeric_limits<Scalar>::min()) {
        tau = 0;
        beta = c0;
        if (m - i - 1 > 0) qr_.col(i).tail(m - i - 1).setZero();
      } else {
        beta = std::sqrt(c0 * c0 + tail);
        if (c0 >= Scalar(0)) beta = -beta;
        qr_.col(i).tail(m - i - 1) /= (c0 - beta);
        tau = (beta - c0) / beta;
      }
      qr_(i, i) = beta;
      tau_(i) = tau;
      max_pivot_ = std::max(max_pivot_, std::abs(beta));
      // Apply H_i to the remaining columns: a ← a − τ v (vᵀ a), v = [1; essential].
      if (tau != Scalar(0)) {
        for (Eigen::Index j = i + 1; j < k; ++j) {
          Scalar w = qr_(i, j);
          if (m - i - 1 > 0) w += qr_.col(i).tail(m - i - 1).dot(qr_.col(j).tail(m - i - 1));
          w *= tau;
          qr_(i, j) -= w;
          if (m - i - 1 > 0) qr_.col(j).tail(m - i - 1) -= w * qr_.col(i).tail(m - i - 1);
        }
      }
      // Downdate the remaining norms by the row just finished; recompute where that cancels
      // (the safeguard of LAPACK's xLAQP2: below √ε of the last exact value).
      for (Eigen::Index j = i + 1; j < k; ++j) {
        norms_(j) -= qr_(i, j) * qr_(i, j);
        if (!(norms_(j) > downdate_limit * full_(j)))
          full_(j) = norms_(j) = m - i - 1 > 0 ? qr_.col(j).tail(m - i - 1).squaredNorm() : Scalar(0);
      }
    }
  }

  [[nodiscard]] const Matrix& matrixQR() const noexcept { return qr_; }
  [[nodiscard]] const Coeffs& hCoeffs() const noexcept { return tau_; }
  /// Largest |R(i, i)|.
  [[nodiscard]] Scalar maxPivot() const noexcept { return max_pivot_; }
  /// Q as an Eigen Householder sequence (for applyOnTheLeft / applyOnTheRight).
  [[nodiscard]] auto householderQ() const noexcept { return Eigen::householderSequence(qr_, tau_); }

 private:
  Matrix qr_;
  Coeffs tau_;
  static constexpr Scalar downdate_limit = Scalar(1.4901161193847656e-08);  // √ε of double
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxCols, 1> norms_, full_;
  Scalar max_pivot_ = 0;
};

}  // namespace prescient::detail
