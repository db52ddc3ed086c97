// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A strictly lexicographic hierarchical QP (Eq. (1)) as a null-space cascade of dual
/// active-set QPs, with fixed capacity and an allocation-free solve().
#pragma once

#include <prescient/hqp/detail/dual_active_set.hpp>
#include <prescient/hqp/detail/null_space_basis.hpp>
#include <prescient/hqp/detail/row_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>

namespace prescient {

/// Settings of HierarchicalQP.
struct HierarchicalQPSettings {
  int max_iterations = 400;        ///< Active-set iterations per level.
  double regularisation = 1e-12;   ///< ε‖u‖² per level, relative to the level's Hessian scale.
  /// Constraint satisfaction on row-normalised values, times max(min(1, d), ‖x‖∞), d the
  /// largest row-normalised right-hand side or finite bound: relative to the solution's size,
  /// or to the data's where both are below 1 (a problem in millimetres or at 10⁻¹⁵⁰ is solved as
  /// in metres; README).
  double tolerance = 1e-9;
  double rank_tolerance = 1e-10;   ///< Relative pivot below which a task direction is rank-deficient.
  bool damping = true;             ///< A last level min ‖x‖² (Eq. (1)'s regularisation term Cq).
  bool warm_start = true;          ///< Try the previous solve's active constraints first.
};

/// A lexicographic (strict priority) least-squares problem over n variables:
///
///     level 0 ≻ level 1 ≻ …,  each level k: minimise  Σ_rows w_i (a_iᵀx − b_i)²
///     subject to the level's equality rows, two-sided inequality rows lo ≤ cᵀx ≤ hi and
///     variable bounds, and without degrading any higher level.
///
/// Each level is solved in two steps. Its constraints (equalities, inequalities, bounds) are met
/// first: exactly when possible, otherwise in the least-squares sense (slacks), which the result
/// reports as infeasible_relaxed. Then its weighted task rows are minimised. After each step the
/// optimal set is kept for the lower levels: task and equality rows fix A x = A x* (the null-space
/// basis Z of the remaining freedom is updated by a rank-revealing QR, so rank-deficient and
/// duplicated rows are handled), inequality rows stay hard constraints (violated ones are frozen
/// at their compromise value). Every QP is strictly convex thanks to a tiny regularisation and is
/// solved by a Goldfarb–Idnani dual active set with lazily transformed constraints.
///
/// Capacity is fixed by the template: at most MaxVars variables, MaxRows rows in all, MaxLevels
/// levels, and at most MaxVars contradictory inequality rows in one level. The workspace is
/// allocated once by the constructor; building rows and solve() never allocate; solve() is
/// noexcept.
template <int MaxVars = 48, int MaxRows = 160, int MaxLevels = 8, typename Scalar = double>
class HierarchicalQP {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxVars, 1>;

  using RowKind = detail::RowKind;

  /// What happened at one level.
  struct LevelReport {
    Status status = Status::ok;    ///< ok, infeasible_relaxed, iteration_limit, numerical_failure
    Scalar task_residual = 0;      ///< ‖W^½ (A x − b)‖ of the level's task rows.
    Scalar equality_residual = 0;  ///< ‖E x − e‖ of the level's equality rows.
    Scalar violation = 0;          ///< Largest inequality/bound violation of the level's rows.
    int iterations = 0;
    int rank = 0;                  ///< Rank of the level's task rows in the remaining freedom.
  };

  /// The outcome of solve().
  struct Result {
    Status status = Status::not_initialised;
    int levels = 0;
    std::array<LevelReport, MaxLevels> level{};
    int active_count = 0;                          ///< Active inequality rows at the solution.
    std::array<int, MaxRows> active_rows{};        ///< Their row indices …
    std::array<signed char, MaxRows> active_side{};  ///< … and +1 (lower) / −1 (upper) bound.
    int free_dimension = 0;                        ///< Dimension of the freedom left at the end.
  };

  explicit HierarchicalQP(Eigen::Index variables, HierarchicalQPSettings settings = {}) : n_(variables), s_(settings) {
    if (variables < 1 || variables > MaxVars)
      throw Error("HierarchicalQP: " + std::to_string(variables) + " variables, capacity is " + std::to_string(MaxVars));
    const auto positive = [](double v) { return std::isfinite(v) && v > 0; };
    if (settings.max_iterations < 1 || !positive(settings.regularisation) || !positive(settings.tolerance) ||
        !positive(settings.rank_tolerance) || settings.rank_tolerance >= 1)
      throw Error("HierarchicalQP: settings need max_iterations >= 1 and regularisation, tolerance and rank_tolerance "
                  "finite and > 0, rank_tolerance < 1 (got " +
                  std::to_string(settings.max_iterations) + ", " + std::to_string(settings.regularisation) + ", " +
                  std::to_string(settings.tolerance) + ", " + std::to_string(settings.rank_tolerance) + ")");
    ws_ = std::make_unique<Workspace>();
    ws_->set.reset(n_);
    clear();
  }

  [[nodiscard]] Eigen::Index variables() const noexcept { return n_; }
  [[nodiscard]] int levels() const noexcept { return levels_; }
  [[nodiscard]] int rows() const noexcept { return ws_->set.count; }
  [[nodiscard]] const HierarchicalQPSettings& settings() const noexcept { return s_; }

  /// Removes every row and level (keeps the warm-start memory).
  void clear() noexcept {
    ws_->set.count = 0;
    levels_ = 0;
  }

  /// Appends a level below the existing ones; returns its index or −1 when the capacity is full.
  /// Its regularisation is the settings' until set_regularisation() changes it.
  [[nodiscard]] int add_level() noexcept {
    if (levels_ >= MaxLevels) return -1;
    regularisation_[std::size_t(levels_)] = Scalar(s_.regularisation);
    return levels_++;
  }

  /// The regularisation ε of one level's task rows (ε‖u‖², relative to the level's Hessian
  /// scale, as HierarchicalQPSettings::regularisation): a damped least squares in the freedom
  /// the higher levels leave. The level's equality rows keep the settings' ε, so that a large
  /// one never loosens a constraint that can be met. invalid_input for an unknown level or an ε
  /// that is not finite and > 0. clear() and add_level() restore the settings' value.
  [[nodiscard]] Status set_regularisation(int level, Scalar eps) noexcept {
    if (level < 0 || level >= levels_ || !(eps > 0) || !std::isfinite(eps)) return Status::invalid_input;
    regularisation_[std::size_t(level)] = eps;
    return Status::ok;
  }
  /// The regularisation of `level` (the settings' for a level not added).
  [[nodiscard]] Scalar regularisation(int level) const noexcept {
    return level >= 0 && level < levels_ ? regularisation_[std::size_t(level)] : Scalar(s_.regularisation);
  }

  /// Task rows  w ‖J x − target‖²  at `level` (J: rows × n). In velocity IK: J the Jacobian,
  /// target the desired velocity, weight the relative importance inside the level.
  template <typename DJ, typename DT>
  [[nodiscard]] Status add_task(int level, const Eigen::MatrixBase<DJ>& j, const Eigen::MatrixBase<DT>& target,
                                Scalar weight = 1) noexcept {
    if (!(weight > 0) || !std::isfinite(weight)) return Status::invalid_input;
    return append(level, RowKind::task, j, target, target, weight);
  }
  /// Equality rows A x = b at `level` (met exactly when feasible, else least squares).
  template <typename DA, typename DB>
  [[nodiscard]] Status add_equality(int level, const Eigen::MatrixBase<DA>& a, const Eigen::MatrixBase<DB>& b) noexcept {
    return append(level, RowKind::equality, a, b, b, Scalar(1));
  }
  /// Two-sided inequality rows lo ≤ C x ≤ hi at `level` (±infinity allowed for one side).
  template <typename DC, typename DL, typename DH>
  [[nodiscard]] Status add_inequality(int level, const Eigen::MatrixBase<DC>& c, const Eigen::MatrixBase<DL>& lo,
                                      const Eigen::MatrixBase<DH>& hi) noexcept {
    return append(level, RowKind::inequality, c, lo, hi, Scalar(1));
  }
  /// Variable bounds lo ≤ x ≤ hi at `level`.
  template <typename DL, typename DH>
  [[nodiscard]] Status add_bounds(int level, const Eigen::MatrixBase<DL>& lo, const Eigen::MatrixBase<DH>& hi) noexcept {
    if (level < 0 || level >= levels_) return Status::invalid_input;
    return ws_->set.append_bounds(level, lo, hi);
  }

  /// Solves the hierarchy; `x` (n) receives the solution. Returns ok, infeasible_relaxed (some
  /// level's constraints were contradictory: least-squares compromise), iteration_limit or
  /// numerical_failure (x then holds the best point reached, never NaN), or invalid_input.
  [[nodiscard]] Status solve(Eigen::Ref<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> x) noexcept {
    result_ = Result{};
    result_.levels = levels_;
    if (x.size() != n_) return result_.status = Status::invalid_input;
    ws_->xbar.setZero(n_);
    ws_->basis.reset(n_);
    rotated_ = false;
    inherited_count_ = 0;
    pending_level_ = -1;
    relaxed_ = false;
    // The size below which the tolerance stops following the point: the data's, at most 1. The
    // largest row-normalised right-hand side or finite bound measures it.
    Scalar data = 0;
    for (int i = 0; i < ws_->set.count; ++i)
      for (const Scalar v : {ws_->set.lo(i), ws_->set.hi(i)})
        if (std::isfinite(v)) data = std::max(data, std::abs(v) / ws_->set.norm(i));
    tolerance_floor_ = std::min(Scalar(1), data);
    Status overall = Status::ok;
    for (int level = 0; level < levels_; ++level) {
      LevelReport& rep = result_.level[std::size_t(level)];
      const Status st = solve_constraints(level, rep);
      if (is_error(st)) {
        overall = rep.status = st;
        break;
      }
      const Status tst = solve_tasks(level, rep);
      if (is_error(tst)) {
        overall = rep.status = tst;
        break;
      }
      if (rep.status == Status::ok) rep.status = tst;
    }
    if (!is_error(overall) && s_.damping && ws_->basis.dimension() > 0) {
      // Eq. (1)'s regularisation: the smallest x left free by every level.
      ws_->h.setIdentity(ws_->basis.dimension(), ws_->basis.dimension());
      ws_->g.noalias() = ws_->basis.matrix().transpose() * ws_->xbar;
      Status dst = run_qp(-1, nullptr);
      if (dst == Status::infeasible && pending_level_ < 0) dst = Status::ok;  // rounding at a vertex (see solve_tasks)
      if (dst == Status::infeasible && pending_level_ >= 0) {
        dst = relax_pending(pending_level_);
        if (!is_error(dst)) {
          ws_->h.setIdentity(ws_->basis.dimension(), ws_->basis.dimension());
          ws_->g.noalias() = ws_->basis.matrix().transpose() * ws_->xbar;
          dst = run_qp(-1, nullptr);
        }
      }
      if (is_error(dst)) overall = dst;
      else pending_level_ = -1;
    }
    if (!is_error(overall) && pending_level_ >= 0) {
      const Status pst = settle_pending();
      if (is_error(pst)) overall = pst;
    }
    if (!is_error(overall) && relaxed_) overall = Status::infeasible_relaxed;
    for (int level = 0; level < levels_; ++level) report(level, result_.level[std::size_t(level)]);
    result_.free_dimension = int(ws_->basis.dimension());
    collect_active();
    x = ws_->xbar;
    result_.status = overall;
    if (!ws_->xbar.allFinite()) {
      x.setZero();
      result_.status = Status::numerical_failure;
    }
    return result_.status;
  }

  [[nodiscard]] const Result& result() const noexcept { return result_; }
  /// Row data, for checks: coefficients, bounds, weight, kind and level of row i.
  [[nodiscard]] auto row(int i) const noexcept { return ws_->set.a.row(i); }
  [[nodiscard]] Scalar lower(int i) const noexcept { return ws_->set.lo(i); }
  [[nodiscard]] Scalar upper(int i) const noexcept { return ws_->set.hi(i); }
  [[nodiscard]] Scalar weight(int i) const noexcept { return ws_->set.weight(i); }
  [[nodiscard]] RowKind kind(int i) const noexcept { return ws_->set.kind[std::size_t(i)]; }
  [[nodiscard]] int level_of(int i) const noexcept { return ws_->set.level_of[std::size_t(i)]; }

 private:
  using Solver = detail::DualActiveSet<2 * MaxVars, Scalar>;  // u and up to MaxVars slacks
  using SVector = typename Solver::Vector;
  using SMatrix = typename Solver::Matrix;

  template <typename DA, typename DL, typename DH>
  Status append(int level, RowKind kind, const Eigen::MatrixBase<DA>& a, const Eigen::MatrixBase<DL>& lo,
                const Eigen::MatrixBase<DH>& hi, Scalar weight) noexcept {
    if (level < 0 || level >= levels_) return Status::invalid_input;
    return ws_->set.append(level, kind, a, lo, hi, weight);
  }

  /// `tolerance` relative to the current point's size, or to the data's where both are below 1:
  /// tolerance · max(min(1, data), ‖x̄‖∞).
  [[nodiscard]] Scalar point_tolerance(Scalar tolerance) const noexcept {
    return tolerance * std::max(tolerance_floor_, ws_->xbar.template lpNorm<Eigen::Infinity>());
  }

  /// Row i times x̄ (a variable bound reads its variable).
  [[nodiscard]] Scalar row_value(int i) const noexcept {
    return ws_->set.value(i, ws_->xbar);
  }

  /// The constraints the current QP must respect, in the reduced coordinates u (x = x̄ + Z u),
  /// plus optionally one slack variable per "soft" row appended after u.
  struct ReducedRows {
    HierarchicalQP* q;
    int soft_begin = 0, soft_count = 0;  // rows of ws_->inherited that get a slack
    Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxVars, 1>* w;  // Z u (original space)
    SVector const* u = nullptr;
    bool rotated = false;  // the QP's coordinates are v = Qᵀu (task levels, see level_factor())
    [[nodiscard]] int count() const noexcept { return q->inherited_count_; }
    void prepare(const SVector& uu) noexcept {
      u = &uu;
      const Eigen::Index p = q->ws_->basis.dimension();
      if (rotated) {
        q->ws_->qy = uu.head(p);
        q->ws_->basis.apply_q(q->ws_->qy, false);
        if (q->ws_->basis.identity())
          *w = q->ws_->qy;
        else
          w->noalias() = q->ws_->basis.matrix() * q->ws_->qy;
      } else if (q->ws_->basis.identity()) {
        *w = uu.head(q->n_);
      } else {
        w->noalias() = q->ws_->basis.matrix() * uu.head(p);
      }
    }
    [[nodiscard]] Scalar value(int i) const noexcept {
      const int r = q->ws_->inherited[std::size_t(i)];
      const int b = q->ws_->set.bound_of[std::size_t(r)];
      Scalar v = b >= 0 ? (*w)(b) : q->ws_->set.a.row(r).dot(*w);
      if (i >= soft_begin && i < soft_begin + soft_count) v += (*u)(q->ws_->basis.dimension() + (i - soft_begin));
      return v;
    }
    void normal(int i, Eigen::Ref<SVector> out) const noexcept {
      const int r = q->ws_->inherited[std::size_t(i)];
      const int b = q->ws_->set.bound_of[std::size_t(r)];
      out.setZero();
      if (b >= 0)
        out.head(q->ws_->basis.dimension()) = q->ws_->basis.matrix().row(b).transpose();
      else if (q->ws_->basis.identity())
        out.head(q->n_) = q->ws_->set.a.row(r).transpose();
      else
        out.head(q->ws_->basis.dimension()).noalias() = q->ws_->basis.matrix().transpose() * q->ws_->set.a.row(r).transpose();
      if (rotated) q->ws_->basis.apply_q(out.head(q->ws_->basis.dimension()), true);
      if (i >= soft_begin && i < soft_begin + soft_count) out(q->ws_->basis.dimension() + (i - soft_begin)) = 1;
    }
    [[nodiscard]] Scalar lower(int i) const noexcept { return q->ws_->ilo(i) - q->ws_->ivalue(i); }
    [[nodiscard]] Scalar upper(int i) const noexcept { return q->ws_->ihi(i) - q->ws_->ivalue(i); }
    [[nodiscard]] Scalar norm(int i) const noexcept { return q->ws_->set.norm(q->ws_->inherited[std::size_t(i)]); }
  };

  /// Solves min ½ yᵀ ws_->h y + ws_->gᵀ y over y = [u; slacks] subject to the inherited rows, the last
  /// `soft_count` of which get slacks; applies x̄ += Z u unless the QP is infeasible. `level` < 0:
  /// the damping level.
  Status run_qp(int level, LevelReport* rep, int soft_count = 0, Scalar tolerance = Scalar(-1)) noexcept {
    ReducedRows rr{this, inherited_count_ - soft_count, soft_count, &ws_->zu};
    rr.rotated = rotated_;
    rotated_ = false;
    if (!factor_ready_) {
      ws_->solver_size = ws_->h.rows();
      if (is_error(ws_->solver.set_objective(ws_->h, ws_->g))) return Status::numerical_failure;
    }
    factor_ready_ = false;
    for (int i = 0; i < inherited_count_; ++i) ws_->ivalue(i) = row_value(ws_->inherited[std::size_t(i)]);
    const int warm_count = s_.warm_start && level >= 0 ? ws_->warm_count[std::size_t(level)] : 0;
    ws_->y.resize(ws_->solver_size);
    const auto r = ws_->solver.solve(rr, ws_->y, warm_count ? ws_->warm[std::size_t(level)].data() : nullptr, warm_count,
                                 s_.max_iterations, tolerance > 0 ? tolerance : Scalar(s_.tolerance),
                                 ws_->xbar.template lpNorm<Eigen::Infinity>(), tolerance_floor_);
    if (rep) rep->iterations += r.iterations;
    if (r.status == Status::numerical_failure || !ws_->y.allFinite()) return Status::numerical_failure;
    if (level >= 0 && soft_count == 0) {  // remember the active set for the next solve
      int c = 0;
      for (int k = 0; k < ws_->solver.active_count() && c < MaxRows; ++k) {
        const auto a = ws_->solver.active(k);
        ws_->warm[std::size_t(level)][std::size_t(c++)] = a;
      }
      ws_->warm_count[std::size_t(level)] = c;
    }
    // An infeasible QP's iterate is a partial step that meets only some of the constraints:
    // every caller relaxes or keeps the current point instead, so it is not taken.
    if (r.status == Status::infeasible) return r.status;
    if (rr.rotated) {
      ws_->qy = ws_->y.head(ws_->basis.dimension());
      ws_->basis.apply_q(ws_->qy, false);
      ws_->xbar.noalias() += ws_->basis.matrix() * ws_->qy;
    } else {
      ws_->xbar.noalias() += ws_->basis.matrix() * ws_->y.head(ws_->basis.dimension());
    }
    return r.status;
  }

  /// The level's equalities, inequalities and bounds. Inequality-only levels are checked
  /// lazily: their rows join the hard constraints of the next QP; only if that QP is infeasible
  /// is the level relaxed (relax_pending()).
  Status solve_constraints(int level, LevelReport& rep) noexcept {
    int eq = 0, fresh = 0;
    for (int i = 0; i < ws_->set.count; ++i) {
      if (ws_->set.level_of[std::size_t(i)] != level) continue;
      eq += ws_->set.kind[std::size_t(i)] == RowKind::equality;
      fresh += ws_->set.kind[std::size_t(i)] == RowKind::inequality;
    }
    if (eq == 0 && fresh == 0) return Status::ok;
    if (pending_level_ >= 0) {  // settle the previous level's rows before adding new ones
      const Status st = settle_pending();
      if (is_error(st)) return st;
    }
    const int ineq_begin = inherited_count_;
    for (int i = 0; i < ws_->set.count; ++i) {
      if (ws_->set.level_of[std::size_t(i)] != level || ws_->set.kind[std::size_t(i)] != RowKind::inequality) continue;
      ws_->inherited[std::size_t(inherited_count_)] = i;
      ws_->ilo(inherited_count_) = ws_->set.lo(i);
      ws_->ihi(inherited_count_) = ws_->set.hi(i);
      ++inherited_count_;
    }
    if (eq == 0) {
      bool holds = true;
      const Scalar point_tol = point_tolerance(Scalar(s_.tolerance));
      for (int k = ineq_begin; k < inherited_count_ && holds; ++k) {
        const int r = ws_->inherited[std::size_t(k)];
        const Scalar v = row_value(r), tol = point_tol * ws_->set.norm(r);
        holds = v >= ws_->ilo(k) - tol && v <= ws_->ihi(k) + tol;
      }
      if (!holds) {
        pending_level_ = level;
        pending_begin_ = ineq_begin;
      }
      return Status::ok;
    }
    // Equalities as a least-squares objective, the inequalities hard.
    const Status st = level_factor(level, RowKind::equality) < 0 ? Status::numerical_failure : run_qp(level, &rep);
    if (st == Status::ok || st == Status::iteration_limit) {
      freeze_rows(level, RowKind::equality);
      return st;
    }
    if (st != Status::infeasible) return st;
    pending_level_ = level;
    pending_begin_ = ineq_begin;
    return relax_pending(level);
  }

  /// Makes sure the pending level's rows are feasible (a QP with only them and ε‖u‖²).
  Status settle_pending() noexcept {
    const Eigen::Index p = ws_->basis.dimension();
    ws_->h.setIdentity(p, p);
    ws_->h *= Scalar(s_.regularisation);
    ws_->g.setZero(p);
    const int level = pending_level_;
    const Status st = run_qp(level, &result_.level[std::size_t(level)]);
    if (st == Status::infeasible) return relax_pending(level);
    pending_level_ = -1;
    return st == Status::iteration_limit ? st : Status::ok;
  }

  /// The pending level's inequality rows contradict the constraints above or each other: minimise
  /// their violation with slacks (plus the level's equality residual), keeping the higher levels'
  /// constraints hard, then freeze the rows left violated at their compromise value. Called at
  /// the point the level started from (run_qp() does not take an infeasible QP's partial step).
  ///
  /// The point is then solved for once more from where it started, with the violated rows as
  /// equalities at their compromise values: the slack QP's multipliers are of the violations' size
  /// while its Hessian along the directions the level leaves free is ε, so rounding in the rows'
  /// normals would move the point along them by 1/ε times that (10⁻⁶ at ε = 10⁻¹²). Once the rows
  /// are consistent their multipliers are of ε's size. If that QP fails, the slack QP's point stays.
  Status relax_pending(int level) noexcept {
    const int begin = pending_begin_;
    pending_level_ = -1;
    const Eigen::Index p = ws_->basis.dimension(), ns = inherited_count_ - begin;
    if (p + ns > 2 * MaxVars) return Status::capacity_exceeded;
    relax_xbar_ = ws_->xbar;
    // The level's equality least squares (factorised as in solve_constraints()), one unit-weight
    // slack per inequality row.
    if (level_factor(level, RowKind::equality, ns) < 0) return Status::numerical_failure;
    LevelReport& rep = result_.level[std::size_t(level)];
    const Status relaxed = run_qp(level, &rep, int(ns));
    if (is_error(relaxed) && relaxed != Status::iteration_limit) return relaxed;
    bool violated = false;
    for (int k = begin; k < inherited_count_; ++k) {
      const Scalar v = row_value(ws_->inherited[std::size_t(k)]);
      if (v < ws_->ilo(k) || v > ws_->ihi(k)) ws_->ilo(k) = ws_->ihi(k) = v, violated = true;
    }
    if (violated && relaxed == Status::ok) {
      ws_->xbar.swap(relax_xbar_);  // xbar: the start; relax_xbar_: the slack QP's point
      const Status again = level_factor(level, RowKind::equality) < 0 ? Status::numerical_failure : run_qp(level, &rep);
      if (again != Status::ok) ws_->xbar = relax_xbar_;
    }
    freeze_rows(level, RowKind::equality);
    freeze_violated(begin);
    rep.status = Status::infeasible_relaxed;
    relaxed_ = true;
    return Status::infeasible_relaxed;
  }

  /// The level's weighted task rows. The QR of Mᵀ (M = W^½ A Z) gives both the factor J of the
  /// QP (H = MᵀM + εI = Q diag(RRᵀ + εI, εI) Qᵀ, so J = Q diag(L⁻ᵀ, ε^-½ I) with
  /// RRᵀ + εI = L Lᵀ) and the null space of the level kept for the lower levels, Q(:, rank:).
  Status solve_tasks(int level, LevelReport& rep) noexcept {
    int tasks = 0;
    for (int i = 0; i < ws_->set.count; ++i)
      tasks += ws_->set.level_of[std::size_t(i)] == level && ws_->set.kind[std::size_t(i)] == RowKind::task;
    if (tasks == 0 || ws_->basis.dimension() == 0) return Status::ok;
    int rank = level_factor(level);
    Status st = rank < 0 ? Status::numerical_failure : run_qp(level, &rep);
    if (st == Status::infeasible && pending_level_ >= 0) {  // the deferred constraints were contradictory
      const Status rs = relax_pending(pending_level_);
      if (is_error(rs)) return rs;
      rank = level_factor(level);
      st = rank < 0 ? Status::numerical_failure : run_qp(level, &rep);
    }
    if (st == Status::infeasible) {
      // The current point (u = 0) satisfies every inherited constraint, so a task level cannot be
      // infeasible: this is rounding at a degenerate vertex. Retry with a looser tolerance, else
      // keep the feasible current point for this level.
      rank = level_factor(level);
      st = rank < 0 ? Status::numerical_failure : run_qp(level, &rep, 0, Scalar(1e3) * Scalar(s_.tolerance));
      if (st == Status::infeasible) st = Status::fallback;
    }
    if (is_error(st) && st != Status::iteration_limit) return st;
    pending_level_ = -1;  // the QP ran with every deferred row hard: they hold
    rep.rank = rank;
    ws_->basis.keep(rank);  // Z ← (Z Q)(:, rank:), Q from level_factor()
    return st == Status::iteration_limit || st == Status::fallback ? st : Status::ok;
  }

  /// Builds Mᵀ and c for the level's task rows (or its equality rows, below), factorises, and
  /// hands J and g, in rotated coordinates, to the solver. With the column-pivoted QR Mᵀ P = Q R, the coordinates v = Qᵀu
  /// (Z ← Z Q) make the Hessian block diagonal: Qᵀ(MᵀM + εI)Q = diag(R Rᵀ + εI, εI), so
  /// J = diag(L⁻ᵀ, ε^-½ I) with L Lᵀ = R Rᵀ + εI (or R⁻ᵀ when R is square and well conditioned;
  /// R's rows below the rank are dropped), and the level's null space is the last p − rank
  /// columns of Z Q. Q stays implicit in compact WY form, Q = I − V T Vᵀ: the QP's vectors are
  /// rotated on the fly and only the kept columns of Z Q are formed afterwards
  /// (NullSpaceBasis::keep()). Returns the rank of M, or −1 on a numerical failure.
  /// An equality level's least squares (`kind` equality) is factorised the same way, with the
  /// settings' ε: a dense MᵀM + εI, nearly singular along the directions the rows leave free,
  /// would let rounding move the point along them.
  /// `slacks` > 0 (relax_pending()) appends that many variables with a unit Hessian and no
  /// gradient after the level's coordinates.
  int level_factor(int level, RowKind kind = RowKind::task, Eigen::Index slacks = 0) noexcept {
    build_objective(level, kind);
    const Eigen::Index p = ws_->basis.dimension(), r = mcount_, kk = std::min(p, r);
    const int rank = ws_->basis.factor(ws_->mt, r, Scalar(s_.rank_tolerance));
    const Scalar eps = (kind == RowKind::task ? regularisation(level) : Scalar(s_.regularisation)) * std::max(Scalar(1), ws_->mt.topLeftCorner(p, r).squaredNorm() / Scalar(p));
    if (rank > 0) {
      ws_->basis.build_wy(kk);
      ws_->basis.apply_q(ws_->g.head(p), true);  // g ← Qᵀ g
      // g = −Mᵀc lies in the span of Q's first `rank` columns (up to the pivots the rank
      // tolerance drops): its other rotated entries are rounding, which ε^-½ in J would scale by
      // 1/ε into a drift along the directions the level leaves free (10⁻³ at ε = 10⁻¹²). They are
      // zero, and J below treats those directions as the null space they are for the lower levels.
      ws_->g.segment(rank, p - rank).setZero();
    } else {
      // No direction above the rank tolerance: g is rounding too (exactly zero for zero rows).
      ws_->basis.clear_reflectors();
      ws_->g.head(p).setZero();
    }
    auto& j = ws_->solver.inverse_factor(p + slacks);
    j.setZero();
    if (!ws_->basis.inverse_factor(rank, r, eps, j)) return -1;
    j.block(rank, rank, p - rank, p - rank).diagonal().setConstant(Scalar(1) / std::sqrt(eps));
    j.bottomRightCorner(slacks, slacks).diagonal().setOnes();
    // Only the leading block was computed; the rest is zero or the finite constants above.
    if (!j.topLeftCorner(rank, rank).allFinite()) return -1;
    ws_->g.conservativeResize(p + slacks);
    ws_->g.tail(slacks).setZero();
    if (is_error(ws_->solver.set_gradient(ws_->g, false))) return -1;
    rotated_ = rank > 0;
    factor_ready_ = true;
    ws_->solver_size = p + slacks;
    return rank;
  }

  /// Gathers the level's rows of `kind` into Mᵀ = (W^½ A Z)ᵀ (ws_->mt, p × r) and
  /// c = W^½ (b − A x̄); g = −Mᵀ c. level_factor() factorises MᵀM + εI from Mᵀ.
  void build_objective(int level, RowKind kind) noexcept {
    const int r = gather_rows(level, kind, true);
    const Eigen::Index p = ws_->basis.dimension();
    const auto mt = ws_->mt.topLeftCorner(p, r);
    ws_->g.resize(p);
    ws_->g.noalias() = -(mt * ws_->crhs.head(r));
  }

  /// Mᵀ = (W^½ A Z)ᵀ for the level's rows of `kind` into ws_->mt (and c when `weighted`);
  /// returns the row count.
  int gather_rows(int level, RowKind kind, bool weighted) noexcept {
    int r = 0;
    for (int i = 0; i < ws_->set.count; ++i) {
      if (ws_->set.level_of[std::size_t(i)] != level || ws_->set.kind[std::size_t(i)] != kind) continue;
      const Scalar sw = weighted ? std::sqrt(ws_->set.weight(i)) : Scalar(1);
      ws_->arows.row(r).head(n_) = sw * ws_->set.a.row(i);
      if (weighted) ws_->crhs(r) = sw * (ws_->set.lo(i) - row_value(i));
      ++r;
    }
    mcount_ = r;
    ws_->basis.project(ws_->arows, r, ws_->mt);
    return r;
  }

  /// Keeps M x = M x* for the lower levels: Z ← Z · null(M) (rank-revealing QR of Mᵀ).
  /// Returns the rank of M.
  int freeze_rows(int level, RowKind kind) noexcept {
    gather_rows(level, kind, false);
    return ws_->basis.restrict(ws_->mt, mcount_, Scalar(s_.rank_tolerance));
  }

  void freeze_violated(int ineq_begin) noexcept {
    int r = 0;
    for (int k = ineq_begin; k < inherited_count_; ++k) {
      if (ws_->ilo(k) != ws_->ihi(k)) continue;
      ws_->arows.row(r++).head(n_) = ws_->set.a.row(ws_->inherited[std::size_t(k)]);
    }
    mcount_ = r;
    ws_->basis.project(ws_->arows, r, ws_->mt);
    static_cast<void>(ws_->basis.restrict(ws_->mt, mcount_, Scalar(s_.rank_tolerance)));
  }

  void report(int level, LevelReport& rep) noexcept {
    ws_->set.residuals(level, ws_->xbar, rep.task_residual, rep.equality_residual, rep.violation);
  }

  void collect_active() noexcept {
    int c = 0;
    const Scalar point_tol = point_tolerance(Scalar(1e3 * s_.tolerance));
    for (int k = 0; k < inherited_count_; ++k) {
      const int r = ws_->inherited[std::size_t(k)];
      const Scalar v = row_value(r);
      const Scalar tol = point_tol * ws_->set.norm(r);
      if (std::abs(v - ws_->set.lo(r)) <= tol || std::abs(v - ws_->set.hi(r)) <= tol) {
        result_.active_rows[std::size_t(c)] = r;
        result_.active_side[std::size_t(c)] = std::abs(v - ws_->set.lo(r)) <= tol ? 1 : -1;
        ++c;
      }
    }
    result_.active_count = c;
  }

  /// The large fixed-capacity state, allocated once by the constructor.
  struct Workspace {
    detail::RowSet<MaxVars, MaxRows, Scalar> set;
    Eigen::Matrix<Scalar, MaxRows, 1> ilo, ihi;  // the inherited rows' bounds (frozen: lo = hi)
    std::array<int, MaxRows> inherited{};
    Eigen::Matrix<Scalar, MaxRows, 1> ivalue;
    Eigen::Index solver_size = 0;
    Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxVars, 1> xbar, zu;
    detail::NullSpaceBasis<MaxVars, MaxRows, Scalar> basis;  // Z: x = x̄ + Z u
    Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxVars, 1> qy;
    typename detail::NullSpaceBasis<MaxVars, MaxRows, Scalar>::Gathered arows;
    Eigen::Matrix<Scalar, MaxRows, 1> crhs;
    typename detail::NullSpaceBasis<MaxVars, MaxRows, Scalar>::Projected mt;
    SMatrix h;
    SVector g, y;
    Solver solver;
    std::array<std::array<typename Solver::Active, MaxRows>, MaxLevels> warm{};
    std::array<int, MaxLevels> warm_count{};
  };

  Eigen::Index n_;
  HierarchicalQPSettings s_;
  int levels_ = 0, inherited_count_ = 0, mcount_ = 0, pending_level_ = -1, pending_begin_ = 0;
  std::array<Scalar, std::size_t(MaxLevels)> regularisation_{};  ///< Each level's ε (set_regularisation()).
  bool relaxed_ = false, factor_ready_ = false, rotated_ = false;
  std::unique_ptr<Workspace> ws_;
  Result result_;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1, 0, MaxVars, 1> relax_xbar_;
  Scalar tolerance_floor_ = 1;  // min(1, the data's size): see solve()
};

}  // namespace prescient
