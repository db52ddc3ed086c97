// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A fixed-capacity Goldfarb–Idnani dual active-set solver for strictly convex QPs,
/// the building block of the hierarchical QP.
#pragma once

#include <prescient/detail/linalg.hpp>
#include <prescient/status.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace prescient::detail {

/// Solves  min ½ uᵀ H u + gᵀ u  s.t.  lo_i ≤ n_iᵀ u ≤ hi_i  (i = 0 … m−1),  H ≻ 0,
/// by the dual active-set method of Goldfarb and Idnani (1983): start at the unconstrained
/// minimum and add the most violated constraint until all hold, keeping the multipliers ≥ 0;
/// J = L⁻ᵀ Q and R are updated by Givens rotations, so nothing is refactorised.
///
/// Constraint normals are not stored: the `Rows` object of solve() computes n_i only when row i
/// enters the active set, and the row values for a whole iterate at once. Capacity: at most MaxN
/// variables and MaxN active constraints; allocation-free.
template <int MaxN, typename Scalar = double>
class DualActiveSet {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxN, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic, 0, MaxN, MaxN>;
  static constexpr int none = -1;
  /// zᵀn below this (times max(1, ‖n‖²)) means the new constraint depends on the active ones.
  static constexpr double dependence_tolerance = 1e-14;

  struct Active {
    int row;    ///< constraint index
    int side;   ///< +1: lower bound active (n·u ≥ lo), −1: upper bound active (n·u ≤ hi)
  };

  /// Outcome of solve().
  struct Result {
    Status status = Status::ok;  ///< ok, infeasible, iteration_limit or numerical_failure
    int iterations = 0;
  };

  /// `h` (p × p) must be symmetric positive definite; returns numerical_failure otherwise.
  [[nodiscard]] Status set_objective(const Eigen::Ref<const Matrix>& h, const Eigen::Ref<const Vector>& g) noexcept {
    p_ = h.rows();
    l_.resize(p_, p_);
    l_ = h;
    {
      Eigen::LLT<Eigen::Ref<Matrix>> llt(l_);  // in place, blocked, allocation-free
      if (llt.info() != Eigen::Success) return Status::numerical_failure;
    }
    for (Eigen::Index i = 0; i < p_; ++i)
      if (!(l_(i, i) > Scalar(0)) || !std::isfinite(l_(i, i))) return Status::numerical_failure;
    // J = L⁻ᵀ: solve Lᵀ J = I (upper triangular result).
    j_.setIdentity(p_, p_);
    l_.template triangularView<Eigen::Lower>().transpose().solveInPlace(j_);
    g_ = g;
    r_.resize(p_, p_);
    r_.setZero();
    q_ = 0;
    return Status::ok;
  }

  /// Sets the objective from a factor J with J Jᵀ = H⁻¹ (any such J, e.g. from a QR of the
  /// least-squares rows), skipping the Cholesky factorisation: write J (p × p) into the storage
  /// this returns, then call set_gradient().
  [[nodiscard]] Matrix& inverse_factor(Eigen::Index p) noexcept {
    p_ = p;
    j_.resize(p, p);
    return j_;
  }
  /// Completes an objective whose J was written through inverse_factor(). `check_factor` false:
  /// the caller has already checked that J is finite.
  [[nodiscard]] Status set_gradient(const Eigen::Ref<const Vector>& g, bool check_factor = true) noexcept {
    if (g.size() != p_) return Status::invalid_input;
    g_ = g;
    r_.resize(p_, p_);  // only R's leading q × q upper triangle is ever read
    q_ = 0;
    return (!check_factor || detail::all_finite(j_)) && detail::all_finite(g_) ? Status::ok : Status::numerical_failure;
  }

  /// Runs the active-set iterations. `rows` must provide
  ///   int count() const;                          number of two-sided constraints
  ///   void prepare(const Vector& u);              called before value() for a new iterate
  ///   Scalar value(int i) const;                  n_iᵀ u for the prepared iterate
  ///   void normal(int i, Eigen::Ref<Vector> out); n_i
  ///   Scalar lower(int i) const, upper(int i) const, norm(int i) const;
  /// `warm` lists constraints (row, side) to try first, e.g. the previous solve's active set.
  /// A constraint counts as met within tolerance · max(floor, offset_norm + ‖u‖∞) of its bound,
  /// scaled by its norm: the rounding of the row-normalised values grows with the point's size,
  /// which offset_norm (the caller's ‖x̄‖∞, with x = x̄ + Z u) plus ‖u‖∞ measures (‖·‖∞: no squares
  /// to overflow at 10¹⁵⁴ and above); `floor` is the caller's size of the data below 1.
  template <typename Rows>
  [[nodiscard]] Result solve(Rows& rows, Eigen::Ref<Vector> u_out, const Active* warm, int warm_count,
                             int max_iterations, Scalar tolerance, Scalar offset_norm = Scalar(0),
                             Scalar floor = Scalar(1)) noexcept {
    Result res;
    // Unconstrained minimum u = −H⁻¹ g = −J Jᵀ g.
    u_.resize(p_);
    tmp_.resize(p_);
    tmp_.noalias() = j_.transpose() * g_;
    u_.noalias() = -j_ * tmp_;
    q_ = 0;
    const int m = rows.count();
    int warm_next = 0;
    for (;;) {
      if (res.iterations++ >= max_iterations) {
        res.status = Status::iteration_limit;
        break;
      }
      // Choose the constraint to add: first the warm-start candidates that are violated or
      // tight, then the most violated one (violation scaled by the row norm).
      int pick = none, pick_side = 0;
      const Scalar tol = tolerance * std::max(floor, offset_norm + u_.template lpNorm<Eigen::Infinity>());
      Scalar worst = -tol;
      rows.prepare(u_);
      while (warm_next < warm_count && pick == none) {
        const Active w = warm[warm_next++];
        if (w.row < 0 || w.row >= m || is_active(w.row)) continue;
        const Scalar v = rows.value(w.row);
        const Scalar slack = (w.side > 0 ? v - rows.lower(w.row) : rows.upper(w.row) - v) / rows.norm(w.row);
        if (slack < -tol) pick = w.row, pick_side = w.side;  // violated: add it first
      }
      if (pick == none) {
        for (int i = 0; i < m; ++i) {
          if (is_active(i)) continue;
          const Scalar v = rows.value(i);
          const Scalar scale = rows.norm(i);
          const Scalar lo = (v - rows.lower(i)) / scale, hi = (rows.upper(i) - v) / scale;
          if (lo < worst) worst = lo, pick = i, pick_side = 1;
          if (hi < worst) worst = hi, pick = i, pick_side = -1;
        }
      }
      if (pick == none) break;  // every constraint holds: optimal
      np_.resize(p_);
      rows.normal(pick, np_);
      if (pick_side < 0) np_ = -np_;
      const Scalar bound = pick_side > 0 ? rows.lower(pick) : -rows.upper(pick);
      Scalar u_plus = 0;
      bool added = false;
      while (!added) {
        if (res.iterations++ >= max_iterations) {
          res.status = Status::iteration_limit;
          u_out = u_;
          return res;
        }
        d_.resize(p_);
        d_.noalias() = j_.transpose() * np_;
        z_.resize(p_);
        z_.noalias() = j_.rightCols(p_ - q_) * d_.tail(p_ - q_);
        rv_.resize(q_);
        if (q_ > 0) {
          rv_ = d_.head(q_);
          r_.topLeftCorner(q_, q_).template triangularView<Eigen::Upper>().solveInPlace(rv_);
        }
        // Partial (dual) step: the largest t keeping every active multiplier ≥ 0.
        Scalar t1 = std::numeric_limits<Scalar>::infinity();
        int drop = none;
        for (int k = 0; k < q_; ++k)
          if (rv_(k) > Scalar(0)) {
            const Scalar t = mult_(k) / rv_(k);
            if (t < t1) t1 = t, drop = k;
          }
        // Full (primal) step: the t that makes the new constraint tight.
        // zᵀn = ‖d₂‖² ≥ 0: the part of the new normal outside the span of the active ones, in the
        // H⁻¹ metric; (numerically) zero when the new constraint depends on the active ones.
        const Scalar zn = z_.dot(np_);
        const Scalar slack = np_.dot(u_) - bound;
        const Scalar t2 = zn > Scalar(dependence_tolerance) * std::max(Scalar(1), np_.squaredNorm())
                              ? -slack / zn
                              : std::numeric_limits<Scalar>::infinity();
        const Scalar t = std::min(t1, t2);
        if (!std::isfinite(t)) {
          res.status = Status::infeasible;  // the new constraint contradicts the active ones
          u_out = u_;
          return res;
        }
        if (!std::isfinite(t2)) {  // dual step only
          for (int k = 0; k < q_; ++k) mult_(k) -= t * rv_(k);
          u_plus += t;
          drop_constraint(drop);
          continue;
        }
        u_ += t * z_;
        for (int k = 0; k < q_; ++k) mult_(k) -= t * rv_(k);
        u_plus += t;
        if (t2 <= t1) {
          if (!add_constraint(pick, pick_side, u_plus)) {
            res.status = Status::numerical_failure;
            u_out = u_;
            return res;
          }
          added = true;
        } else {
          drop_constraint(drop);
        }
      }
    }
    u_out = u_;
    return res;
  }

  [[nodiscard]] int active_count() const noexcept { return q_; }
  [[nodiscard]] Active active(int k) const noexcept { return active_[k]; }
  /// Multiplier of the k-th active constraint (≥ 0).
  [[nodiscard]] Scalar multiplier(int k) const noexcept { return mult_(k); }

 private:
  [[nodiscard]] bool is_active(int row) const noexcept {
    for (int k = 0; k < q_; ++k)
      if (active_[k].row == row) return true;
    return false;
  }

  /// Adds the constraint whose d = Jᵀ n is in d_: rotate d(q+1 …) to zero, R(:, q) = d(0 … q).
  bool add_constraint(int row, int side, Scalar multiplier) noexcept {
    if (q_ >= p_) return false;
    for (Eigen::Index k = p_ - 1; k > q_; --k) {
      const Scalar a = d_(k - 1), b = d_(k);
      if (b == Scalar(0)) continue;
      const Scalar h = std::sqrt(a * a + b * b);
      const Scalar c = a / h, s = b / h;
      d_(k - 1) = h;
      d_(k) = 0;
      for (Eigen::Index i = 0; i < p_; ++i) {
        const Scalar x = j_(i, k - 1), y = j_(i, k);
        j_(i, k - 1) = c * x + s * y;
        j_(i, k) = -s * x + c * y;
      }
    }
    if (!(std::abs(d_(q_)) > Scalar(0))) return false;
    r_.col(q_).head(q_ + 1) = d_.head(q_ + 1);
    r_.col(q_).tail(p_ - q_ - 1).setZero();
    active_[q_] = {row, side};
    mult_(q_) = multiplier;
    ++q_;
    return true;
  }

  /// Removes active constraint k and restores R upper-triangular with Givens rotations.
  void drop_constraint(int k) noexcept {
    for (int i = k; i < q_ - 1; ++i) {
      active_[i] = active_[i + 1];
      mult_(i) = mult_(i + 1);
      r_.col(i).head(q_) = r_.col(i + 1).head(q_);
    }
    --q_;
    for (int i = k; i < q_; ++i) {
      const Scalar a = r_(i, i), b = r_(i + 1, i);
      if (b == Scalar(0)) continue;
      const Scalar h = std::sqrt(a * a + b * b);
      const Scalar c = a / h, s = b / h;
      for (int col = i; col < q_; ++col) {
        const Scalar x = r_(i, col), y = r_(i + 1, col);
        r_(i, col) = c * x + s * y;
        r_(i + 1, col) = -s * x + c * y;
      }
      for (Eigen::Index row = 0; row < p_; ++row) {
        const Scalar x = j_(row, i), y = j_(row, i + 1);
        j_(row, i) = c * x + s * y;
        j_(row, i + 1) = -s * x + c * y;
      }
    }
    r_.col(q_).setZero();
    r_.row(q_).setZero();
  }

  Eigen::Index p_ = 0;
  int q_ = 0;
  Matrix j_, l_, r_;
  Vector g_, u_, tmp_, d_, z_, rv_, np_;
  Eigen::Matrix<Scalar, MaxN, 1> mult_ = Eigen::Matrix<Scalar, MaxN, 1>::Zero();
  Active active_[MaxN > 0 ? MaxN : 1] = {};
};

}  // namespace prescient::detail
