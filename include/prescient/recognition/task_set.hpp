// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The K learned tasks with precomputed prior tables, and running scores of
/// (task, duration) hypotheses used by recognition (Eq. (9)) and time modulation (Eq. (10)).
#pragma once

#include <prescient/promp/promp.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace prescient {

/// The learned ProMPs of K tasks over the same N signals, with the prior mean and marginal
/// variance (weight uncertainty + observation noise) of every signal tabulated on a phase grid,
/// so that scoring a hypothesis costs O(N) per observation (linear interpolation in the table).
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class TaskSet {
 public:
  using Model = ProMP<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  /// @param table_size phase grid points per task (≥ 2).
  TaskSet(std::vector<Model> models, std::vector<std::string> names, Eigen::Index table_size = 1001)
      : models_(std::move(models)), names_(std::move(names)), grid_(table_size) {
    if (models_.empty()) throw Error("TaskSet: no task");
    if (names_.size() != models_.size()) throw Error("TaskSet: one name per task is needed");
    if (table_size < 2) throw Error("TaskSet: table_size must be >= 2");
    const auto& first = models_.front();
    for (std::size_t k = 0; k < models_.size(); ++k) {
      if (models_[k].names() != first.names())
        throw Error("TaskSet: task '" + names_[k] + "' has other signals than task '" + names_.front() + "'");
    }
    const Eigen::Index n = first.signals();
    mean_.resize(n, table_size * Eigen::Index(models_.size()));
    var_.resize(n, table_size * Eigen::Index(models_.size()));
    logvar_.resize(n, table_size * Eigen::Index(models_.size()));
    invstd_.resize(n, table_size * Eigen::Index(models_.size()));
    inv_mean_var_.resize(n, Eigen::Index(models_.size()));
    effective_signals_.resize(models_.size());
    Matrix cov(n, n), sum(n, n);
    for (std::size_t k = 0; k < models_.size(); ++k) {
      const Model& model = models_[k];
      sum.setZero();
      for (Eigen::Index g = 0; g < table_size; ++g) {
        const Scalar z = Scalar(g) / Scalar(table_size - 1);
        const Eigen::Index col = Eigen::Index(k) * table_size + g;
        mean_.col(col) = model.mean_at(z);
        cov = model.covariance_at(z);  // from the factors of Σ_w: O(N m (L + m)), not dense
        cov.diagonal() += model.noise_variance();
        sum += cov;
        var_.col(col) = cov.diagonal();
        logvar_.col(col) = var_.col(col).array().log().matrix();
        invstd_.col(col) = var_.col(col).array().rsqrt().matrix();
      }
      inv_mean_var_.col(Eigen::Index(k)) =
          var_.middleCols(Eigen::Index(k) * table_size, table_size).rowwise().mean().array().inverse().matrix();
      // Participation ratio N² / ‖R‖²_F of the correlation matrix R of the phase-averaged
      // covariance (tr R = N): the number of signals that vary independently.
      const Vector scale = sum.diagonal().array().rsqrt().matrix();
      const Scalar frobenius = (scale.asDiagonal() * sum * scale.asDiagonal()).squaredNorm();
      const Scalar ratio = Scalar(n) * Scalar(n) / frobenius;
      effective_signals_[k] = std::isfinite(ratio) ? std::clamp(ratio, Scalar(1), Scalar(n)) : Scalar(1);
    }
  }

  [[nodiscard]] Eigen::Index tasks() const noexcept { return Eigen::Index(models_.size()); }
  [[nodiscard]] Eigen::Index signals() const noexcept { return models_.front().signals(); }
  [[nodiscard]] const Model& model(Eigen::Index k) const noexcept { return models_[std::size_t(k)]; }
  [[nodiscard]] const std::string& name(Eigen::Index k) const noexcept { return names_[std::size_t(k)]; }
  [[nodiscard]] const std::vector<std::string>& names() const noexcept { return names_; }
  /// Phase grid points per task (the constructor's table_size).
  [[nodiscard]] Eigen::Index table_size() const noexcept { return grid_; }
  /// How many of task k's signals vary independently, in [1, N]: the participation ratio
  /// N² / ‖R‖²_F of the correlation matrix R of the signals' covariance (demonstrated
  /// variability plus observation noise) averaged over the phase. 1 when every signal moves
  /// with the others (R = 11ᵀ), N when they are uncorrelated (R = I).
  [[nodiscard]] Scalar effective_signals(Eigen::Index k) const noexcept { return effective_signals_[std::size_t(k)]; }
  /// 1 / v̄_n of task k (N values): each signal's prior variance (weights and observation
  /// noise) averaged over the phase, the unit of the time modulation's squared distances.
  [[nodiscard]] auto inverse_mean_variance(Eigen::Index k) const noexcept { return inv_mean_var_.col(k); }

  /// Prior mean and marginal variance of every signal of task k at phase z (clamped to [0, 1]).
  void prior_at(Eigen::Index k, Scalar z, Eigen::Ref<Vector> mean, Eigen::Ref<Vector> var) const noexcept {
    prior_mean_at(k, z, mean);
    const auto [col, a] = locate(k, z);
    var = (Scalar(1) - a) * var_.col(col) + a * var_.col(col + 1);
  }

  /// Prior mean of every signal of task k at phase z (clamped to [0, 1]), from the table.
  void prior_mean_at(Eigen::Index k, Scalar z, Eigen::Ref<Vector> mean) const noexcept {
    const auto [col, a] = locate(k, z);
    mean = (Scalar(1) - a) * mean_.col(col) + a * mean_.col(col + 1);
  }

  /// Adds, for one observation y of task k at phase z, Σ_n |y_n − μ_n| to `l1` (Eq. (9)),
  /// Σ_n |y_n − μ_n| / √v_n to `wl1`, the Gaussian log-likelihood −½ Σ_n ((y_n − μ_n)²/v_n + log v_n)
  /// to `loglik`, Σ_n (y_n − μ_n)²/v_n to `nsq` and Σ_n (y_n − μ_n)²/v̄_n to `msq`, with v̄_n the
  /// signal's variance averaged over the phase (a squared distance free of the phase-varying
  /// variance, used for time modulation). Between grid points μ_n and v_n are interpolated
  /// linearly, and so are log v_n and 1/√v_n from their own tables. The sums are taken over
  /// blocks of four signals, so they may differ from a signal-by-signal sum in the last bits.
  void score(Eigen::Index k, Scalar z, const Eigen::Ref<const Vector>& y, Scalar& l1, Scalar& wl1, Scalar& loglik,
             Scalar& nsq, Scalar& msq) const noexcept {
    const Totals s = totals<true>(k, z, y);
    l1 += s.l1;
    wl1 += s.wl1;
    nsq += s.nsq;
    msq += s.msq;
    loglik -= Scalar(0.5) * (s.nsq + s.logv);
  }

  /// Adds Σ_n (y_n − μ_n)²/v̄_n to `msq` alone: score()'s `msq` by the same code, for the time
  /// modulation's fit, which needs nothing else.
  void score_mean_variance_sq(Eigen::Index k, Scalar z, const Eigen::Ref<const Vector>& y, Scalar& msq) const noexcept {
    msq += totals<false>(k, z, y).msq;
  }

 private:
  struct Totals {
    Scalar l1 = 0, wl1 = 0, nsq = 0, msq = 0, logv = 0;
  };

  /// The sums of score() for one observation; with Full = false only msq (the rest stay 0).
  template <bool Full>
  [[nodiscard]] Totals totals(Eigen::Index k, Scalar z, const Eigen::Ref<const Vector>& y) const noexcept {
    PRESCIENT_ASSERT(y.size() == mean_.rows(), "score: y needs one value per signal");
    const auto [col, a] = locate(k, z);
    const Scalar b = Scalar(1) - a;
    const Eigen::Index signals = y.size(), stride = mean_.rows();
    // Column col of each table and the next one (the two grid points around z), and y: N
    // contiguous values each. Blocks of 4 signals are summed lane by lane (one SIMD register
    // with AVX), the remaining signals one by one; the lanes are added at the end.
    using Block = Eigen::Array<Scalar, 4, 1>;
    const auto at = [&](const Matrix& table, Eigen::Index n) {
      return Eigen::Map<const Block>(table.data() + col * stride + n);
    };
    const auto next = [&](const Matrix& table, Eigen::Index n) {
      return Eigen::Map<const Block>(table.data() + (col + 1) * stride + n);
    };
    Block b_l1 = Block::Zero(), b_wl1 = Block::Zero(), b_nsq = Block::Zero(), b_msq = Block::Zero(), b_logv = Block::Zero();
    Eigen::Index n = 0;
    for (; n + 4 <= signals; n += 4) {
      const Block e = Eigen::Map<const Block>(y.data() + n) - (b * at(mean_, n) + a * next(mean_, n));
      const Block e2 = e * e;
      b_msq += e2 * Eigen::Map<const Block>(inv_mean_var_.data() + k * stride + n);
      if constexpr (Full) {
        const Block v = b * at(var_, n) + a * next(var_, n);
        b_l1 += e.abs();
        b_wl1 += e.abs() * (b * at(invstd_, n) + a * next(invstd_, n));
        b_nsq += e2 / v;
        b_logv += b * at(logvar_, n) + a * next(logvar_, n);  // tabulated: no log() per call
      }
    }
    Totals s;
    s.msq = b_msq.sum();
    if constexpr (Full) {
      s.l1 = b_l1.sum();
      s.wl1 = b_wl1.sum();
      s.nsq = b_nsq.sum();
      s.logv = b_logv.sum();
    }
    for (; n < signals; ++n) {
      const Scalar e = y(n) - (b * mean_(n, col) + a * mean_(n, col + 1));
      s.msq += e * e * inv_mean_var_(n, k);
      if constexpr (Full) {
        const Scalar v = b * var_(n, col) + a * var_(n, col + 1);
        s.l1 += std::abs(e);
        s.wl1 += std::abs(e) * (b * invstd_(n, col) + a * invstd_(n, col + 1));
        s.nsq += e * e / v;
        s.logv += b * logvar_(n, col) + a * logvar_(n, col + 1);
      }
    }
    return s;
  }

  [[nodiscard]] std::pair<Eigen::Index, Scalar> locate(Eigen::Index k, Scalar z) const noexcept {
    z = std::isnan(z) ? Scalar(0) : std::clamp(z, Scalar(0), Scalar(1));
    const Scalar x = z * Scalar(grid_ - 1);
    const Eigen::Index g = std::min<Eigen::Index>(grid_ - 2, Eigen::Index(x));
    return {k * grid_ + g, x - Scalar(g)};
  }

  std::vector<Model> models_;
  std::vector<std::string> names_;
  Eigen::Index grid_;
  Matrix mean_, var_, logvar_, invstd_;  // N × (K · grid)
  Matrix inv_mean_var_;                 // N × K: 1 / (variance averaged over the phase)
  std::vector<Scalar> effective_signals_;  // K
};

/// Running scores of (task, duration) hypotheses over a stream of observations: for each
/// hypothesis h the observation at time t since the motion start is compared with task k_h's
/// prior at phase t / T_h. Capacity is fixed at construction; everything after is allocation-free.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class HypothesisScores {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;
  /// Which sums add() keeps: all of them (recognition), or mean_variance_sq() alone (the time
  /// modulation's fit, about three times cheaper per hypothesis); the others are then NaN.
  enum class Sums { all, mean_variance_sq };

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  HypothesisScores(const Tasks&&, std::size_t, Sums = Sums::all) = delete;
  HypothesisScores(const Tasks& tasks, std::size_t capacity, Sums sums = Sums::all)
      : tasks_(&tasks), task_(capacity), duration_(capacity), l1_(capacity), wl1_(capacity), ll_(capacity), nsq_(capacity),
        msq_(capacity), sums_(sums) {
    reset();
  }

  /// Replaces the hypotheses (at most the capacity); scores restart from zero.
  [[nodiscard]] Status set(std::size_t index, Eigen::Index task, Scalar duration_s) noexcept {
    if (index >= task_.size() || task < 0 || task >= tasks_->tasks() || !(duration_s > 0)) return Status::invalid_input;
    task_[index] = task;
    duration_[index] = duration_s;
    count_ = std::max(count_, index + 1);
    return Status::ok;
  }
  void resize(std::size_t count) noexcept { count_ = std::min(count, task_.size()); }
  void reset() noexcept {
    const Scalar other = sums_ == Sums::all ? Scalar(0) : std::numeric_limits<Scalar>::quiet_NaN();
    std::fill(l1_.begin(), l1_.end(), other);
    std::fill(wl1_.begin(), wl1_.end(), other);
    std::fill(ll_.begin(), ll_.end(), other);
    std::fill(nsq_.begin(), nsq_.end(), other);
    std::fill(msq_.begin(), msq_.end(), Scalar(0));
    observations_ = 0;
  }

  /// Scores one observation y at `t_s` seconds since the motion start against every hypothesis.
  [[nodiscard]] Status add(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    if (y.size() != tasks_->signals() || !std::isfinite(t_s)) return Status::invalid_input;
    for (Eigen::Index n = 0; n < y.size(); ++n)
      if (!std::isfinite(y(n))) return Status::invalid_input;
    if (sums_ == Sums::all) {
      for (std::size_t h = 0; h < count_; ++h) tasks_->score(task_[h], t_s / duration_[h], y, l1_[h], wl1_[h], ll_[h], nsq_[h], msq_[h]);
    } else {
      for (std::size_t h = 0; h < count_; ++h) tasks_->score_mean_variance_sq(task_[h], t_s / duration_[h], y, msq_[h]);
    }
    ++observations_;
    return Status::ok;
  }

  [[nodiscard]] std::size_t size() const noexcept { return count_; }
  [[nodiscard]] long observations() const noexcept { return observations_; }
  [[nodiscard]] Eigen::Index task(std::size_t h) const noexcept { return task_[h]; }
  [[nodiscard]] Scalar duration_s(std::size_t h) const noexcept { return duration_[h]; }
  /// Σ |y − μ| over observations and signals (Eq. (9) / (10) for this hypothesis).
  [[nodiscard]] Scalar l1(std::size_t h) const noexcept { return l1_[h]; }
  /// Σ |y − μ| / σ: the L1 distance in units of the demonstrated standard deviation.
  [[nodiscard]] Scalar whitened_l1(std::size_t h) const noexcept { return wl1_[h]; }
  /// Σ of the per-signal Gaussian log-likelihoods under the prior.
  [[nodiscard]] Scalar loglik(std::size_t h) const noexcept { return ll_[h]; }
  /// Σ (y − μ)² / v̄: squared distance to the prior mean in units of each signal's mean variance.
  [[nodiscard]] Scalar mean_variance_sq(std::size_t h) const noexcept { return msq_[h]; }
  /// Mean squared normalised residual per observed value (≈ 1 when the observations follow the
  /// demonstrated distribution).
  [[nodiscard]] Scalar mean_normalised_sq(std::size_t h) const noexcept {
    return observations_ ? nsq_[h] / Scalar(observations_ * tasks_->signals()) : Scalar(0);
  }
  [[nodiscard]] const Tasks& tasks() const noexcept { return *tasks_; }

 private:
  const Tasks* tasks_;
  std::vector<Eigen::Index> task_;
  std::vector<Scalar> duration_, l1_, wl1_, ll_, nsq_, msq_;
  std::size_t count_ = 0;
  long observations_ = 0;
  Sums sums_;
};

}  // namespace prescient
