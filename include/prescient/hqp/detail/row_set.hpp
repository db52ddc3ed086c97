// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The HQP's rows: task, equality, inequality and bound rows of every level, checked as
/// they are added, in fixed-capacity storage.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

namespace prescient::detail {

enum class RowKind : unsigned char { task, equality, inequality };

/// Rows aᵢᵀx of n variables with lo ≤ aᵢᵀx ≤ hi (lo = hi, the target, for task and equality rows),
/// a weight, a kind and a level, in the order added. A variable bound is stored as a unit row and
/// read as its variable (value()). At most MaxRows rows; nothing allocates after reset().
template <int MaxVars, int MaxRows, typename Scalar = double>
struct RowSet {
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor, MaxRows, MaxVars> a;
  Eigen::Matrix<Scalar, MaxRows, 1> lo, hi, weight, norm;  // norm: ‖aᵢ‖, for tolerances
  std::array<RowKind, MaxRows> kind{};
  std::array<int, MaxRows> level_of{}, bound_of{};  // bound_of: the variable of a bound row, else −1
  int count = 0;
  Eigen::Index n = 0;

  /// No rows, n variables.
  void reset(Eigen::Index variables) noexcept {
    n = variables;
    a.setZero(MaxRows, n);
    count = 0;
  }

  /// Appends the rows of `c` (rows × n) with bounds lo, hi. invalid_input for wrong sizes, a
  /// non-finite coefficient, a NaN bound, lo > hi, or an infinite target of a task or equality
  /// row; capacity_exceeded past MaxRows. Nothing is added on an error.
  template <typename DA, typename DL, typename DH>
  Status append(int level, RowKind k, const Eigen::MatrixBase<DA>& c, const Eigen::MatrixBase<DL>& l,
                const Eigen::MatrixBase<DH>& h, Scalar w) noexcept {
    if (c.cols() != n || l.size() != c.rows() || h.size() != c.rows()) return Status::invalid_input;
    if (count + c.rows() > MaxRows) return Status::capacity_exceeded;
    if (!c.allFinite()) return Status::invalid_input;
    for (Eigen::Index i = 0; i < c.rows(); ++i) {
      const bool inequality = k == RowKind::inequality;
      if (std::isnan(l(i)) || std::isnan(h(i)) || (!inequality && !std::isfinite(l(i))) || l(i) > h(i))
        return Status::invalid_input;
    }
    for (Eigen::Index i = 0; i < c.rows(); ++i) {
      a.row(count).head(n) = c.row(i).template cast<Scalar>();
      lo(count) = Scalar(l(i));
      hi(count) = Scalar(h(i));
      weight(count) = w;
      kind[std::size_t(count)] = k;
      level_of[std::size_t(count)] = level;
      norm(count) = std::max(a.row(count).norm(), Scalar(1e-300));
      bound_of[std::size_t(count)] = -1;
      ++count;
    }
    return Status::ok;
  }

  /// Appends the bounds l ≤ x ≤ h (n each) as n inequality rows. invalid_input for wrong sizes,
  /// a NaN or l > h; capacity_exceeded past MaxRows.
  template <typename DL, typename DH>
  Status append_bounds(int level, const Eigen::MatrixBase<DL>& l, const Eigen::MatrixBase<DH>& h) noexcept {
    if (l.size() != n || h.size() != n) return Status::invalid_input;
    if (count + n > MaxRows) return Status::capacity_exceeded;
    for (Eigen::Index i = 0; i < n; ++i) {
      if (std::isnan(l(i)) || std::isnan(h(i)) || l(i) > h(i)) return Status::invalid_input;
    }
    for (Eigen::Index i = 0; i < n; ++i) {
      a.row(count).setZero();
      a(count, i) = 1;
      lo(count) = l(i);
      hi(count) = h(i);
      weight(count) = 1;
      kind[std::size_t(count)] = RowKind::inequality;
      level_of[std::size_t(count)] = level;
      norm(count) = 1;
      bound_of[std::size_t(count)] = int(i);
      ++count;
    }
    return Status::ok;
  }

  /// Row i times x (a bound row reads its variable).
  template <typename D>
  [[nodiscard]] Scalar value(int i, const Eigen::MatrixBase<D>& x) const noexcept {
    const int b = bound_of[std::size_t(i)];
    return b >= 0 ? x(b) : a.row(i).dot(x);
  }

  /// At x, for the rows of `level`: ‖W^½ (A x − b)‖ of its task rows, ‖E x − e‖ of its equality
  /// rows, and the largest violation of its inequality rows (0 when none is violated).
  template <typename D>
  void residuals(int level, const Eigen::MatrixBase<D>& x, Scalar& task, Scalar& equality, Scalar& violation) const noexcept {
    Scalar t = 0, e = 0, v = 0;
    for (int i = 0; i < count; ++i) {
      if (level_of[std::size_t(i)] != level) continue;
      const Scalar r = value(i, x);
      switch (kind[std::size_t(i)]) {
        case RowKind::task: t += weight(i) * (r - lo(i)) * (r - lo(i)); break;
        case RowKind::equality: e += (r - lo(i)) * (r - lo(i)); break;
        case RowKind::inequality: v = std::max({v, lo(i) - r, r - hi(i)}); break;
      }
    }
    task = std::sqrt(t);
    equality = std::sqrt(e);
    violation = std::max(Scalar(0), v);
  }
};

}  // namespace prescient::detail
