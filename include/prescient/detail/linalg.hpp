// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Allocation-free dense kernels used on the real-time path (in-place Cholesky and solves).
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace prescient::detail {

/// In-place Cholesky A = L Lᵀ of the lower triangle of a square matrix; the strict upper
/// triangle is left untouched. Returns false (and leaves A partly overwritten) if a pivot is not
/// strictly positive and finite. Allocation-free for any Eigen storage.
template <typename Derived>
[[nodiscard]] bool cholesky_in_place(Eigen::MatrixBase<Derived>& a) noexcept {
  using Scalar = typename Derived::Scalar;
  const Eigen::Index n = a.rows();
  for (Eigen::Index j = 0; j < n; ++j) {
    Scalar d = a(j, j);
    for (Eigen::Index k = 0; k < j; ++k) d -= a(j, k) * a(j, k);
    if (!(d > Scalar(0)) || !std::isfinite(d)) return false;
    const Scalar ljj = std::sqrt(d);
    a(j, j) = ljj;
    const Scalar inv = Scalar(1) / ljj;
    for (Eigen::Index i = j + 1; i < n; ++i) {
      Scalar s = a(i, j);
      for (Eigen::Index k = 0; k < j; ++k) s -= a(i, k) * a(j, k);
      a(i, j) = s * inv;
    }
  }
  return true;
}

/// Solves (L Lᵀ) x = b in place for a lower Cholesky factor stored in the lower triangle.
template <typename DerivedL, typename DerivedB>
void cholesky_solve_in_place(const Eigen::MatrixBase<DerivedL>& l, Eigen::MatrixBase<DerivedB>& b) noexcept {
  l.template triangularView<Eigen::Lower>().solveInPlace(b);
  l.template triangularView<Eigen::Lower>().transpose().solveInPlace(b);
}

/// True if every coefficient is finite.
template <typename Derived>
[[nodiscard]] bool all_finite(const Eigen::DenseBase<Derived>& m) noexcept {
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      if (!std::isfinite(m(i, j))) return false;
  return true;
}

}  // namespace prescient::detail
