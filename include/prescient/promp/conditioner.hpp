// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Real-time, allocation-free conditioning of a ProMP on streamed observations (Eq. (11)–(14)).
#pragma once

#include <prescient/detail/linalg.hpp>
#include <prescient/promp/promp.hpp>
#include <prescient/concepts.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace prescient {

/// Exact Bayesian conditioning of a ProMP, one observation at a time, without allocation.
///
/// The learned prior is low-rank plus per-signal blocks, Σ_w = U Uᵀ + blockdiag(E_n), where
/// U (N·m × L) is ProMP::shared_deviations(), the demonstrations' deviations and the phase
/// variability scaled by √(1 − λ), and E_n = λ U⁰_n U⁰_nᵀ + f_n I is signal n's own covariance
/// (ProMP::own_root(); E_n = f_n I without coupling shrinkage λ). Write w = μ_w + U a + e with
/// a ~ N(0, I_L) shared by the coupled signals and e_n ~ N(0, E_n) independent per signal.
/// Observations of signal n at phases z_k with noise r_k enter through
///
///     P_n = E_n⁻¹ + Σ_k φ_k φ_kᵀ / r_k,        g_n = Σ_k φ_k (y_k − φ_kᵀ μ_n) / r_k,
///
/// and with S_n = P_n⁻¹, K_n = S_n E_n⁻¹ U_n, the exact posterior (identical to Eq. (12)–(14)
/// with the dense Σ_w) is
///
///     Λ = I + Σ_n U_nᵀ (E_n⁻¹ − E_n⁻¹ S_n E_n⁻¹) U_n,     m = Λ⁻¹ Σ_n K_nᵀ g_n,
///     E[w_n]     = μ_n + S_n g_n + K_n m,
///     Cov(w_n, w_l) = K_n Λ⁻¹ K_lᵀ + δ_nl S_n.
///
/// S_n starts at E_n and K_n at U_n. An observation with basis values φ and noise r, with
/// s = S_n φ, c = φᵀ S_n φ + r and q = K_nᵀ φ, updates S_n ← S_n − s sᵀ / c,
/// K_n ← K_n − s qᵀ / c and Λ ← Λ + q qᵀ / c.
/// One observation of one signal is a rank-one change of S_n, K_n and Λ, so folding in a sample
/// of all N signals costs O(N (m² + m D)) instead of the O((N m)² N) of the dense update.
/// S_n is kept in Potter's square-root form S_n = R_n R_nᵀ (R_n ← R_n − β (R_n v) vᵀ with
/// v = R_nᵀ φ), so it is symmetric positive semi-definite by construction however many samples
/// arrive; Λ ⪰ I is factorised by Cholesky. No matrix is ever inverted.
/// With Coupling::per_signal each signal has its own latent a_n: the paper's independent ProMPs.
///
/// Samples of a motion are not independent evidence: a new performance departs from the model
/// smoothly, over a basis width, not sample by sample. set_sample_spacing(Δz) tells the
/// conditioner that samples arrive every Δz in phase; observe(z, y) then uses the noise
/// Σ*_y · max(1, h / Δz), with h the basis width, so that a basis width of samples weighs as
/// one sample and the posterior no longer depends on the sampling rate. The default, Δz = ∞,
/// is Σ*_y itself (Eq. (11) as written).
///
/// log_marginal() is the log-likelihood of everything observed since reset() under the prior,
/// log N(y | Φ μ_w, Φ Σ_w Φᵀ + R), from the same quantities: with δ = y − Φ μ_w and g = Φᵀ R⁻¹ δ,
/// the quadratic form is δᵀ R⁻¹ δ − gᵀ (E[w] − μ_w) (Woodbury), and the log-determinant is
/// Σ log c over the folded observations (the e-part innovation variances) + log |Λ| (the
/// determinant lemma for the shared part).
///
/// Construct (allocates) → reset() → observe()… → mean_at()/covariance_at(). All methods after
/// construction are noexcept and allocation-free. The model must outlive the conditioner.
/// Prediction methods refresh a cached posterior mean, so they are not thread-safe.
template <typename Scalar_ = double, int Bases = Eigen::Dynamic>
class ProMPConditioner {
 public:
  using Scalar = Scalar_;
  using Model = ProMP<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using BasisVector = typename Model::Basis::Vector;

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  explicit ProMPConditioner(const Model&&) = delete;
  explicit ProMPConditioner(const Model& model)
      : model_(&model),
        n_(model.signals()),
        m_(model.bases()),
        d_(model.latent_dimension()),
        groups_(model.coupling() == Coupling::full ? 1 : model.signals()),
        root_(m_, n_ * m_),
        k_(n_ * m_, d_),
        g_(n_ * m_),
        t_(n_ * m_),
        wmean_(n_ * m_),
        lambda_(d_, d_ * groups_),
        lambda_chol_(d_, d_ * groups_),
        latent_(d_, groups_),
        phi_(m_),
        s_(m_),
        x_(m_),
        w_(m_),
        us_(d_),
        us_scaled_(d_),
        cov_scratch_(d_, n_),
        noise_(model.noise_variance()) {
    reset();
  }

  /// Samples arrive every `spacing` in phase (> 0; ∞ for no scaling): observe(z, y) uses the
  /// noise Σ*_y · max(1, h / spacing) from now on. Returns invalid_input (unchanged) if spacing
  /// is NaN or ≤ 0. Allocation-free; reset() keeps it.
  Status set_sample_spacing(Scalar spacing) noexcept {
    if (!(spacing > 0)) return Status::invalid_input;
    const Scalar factor = std::max(Scalar(1), model_->basis().width() / spacing);
    noise_ = model_->noise_variance() * factor;
    return Status::ok;
  }
  /// The noise variances observe(z, y) uses (see set_sample_spacing()).
  [[nodiscard]] const Vector& sample_noise() const noexcept { return noise_; }

  /// Back to the prior. Allocation-free.
  void reset() noexcept {
    root_ = model_->own_root();
    k_ = model_->shared_deviations();
    g_.setZero();
    t_.setZero();
    lambda_.setZero();
    for (Eigen::Index g = 0; g < groups_; ++g) lambda_.block(0, g * d_, d_, d_).diagonal().setOnes();
    latent_.setZero();
    wmean_ = model_->mean_weights();
    lambda_chol_ = lambda_;
    dirty_ = false;
    count_ = 0;
    sum_d2r_ = sum_logc_ = 0;
  }

  /// log p(y₁ … y_k) under the prior: the log marginal likelihood of every scalar observation
  /// folded in since reset() (0 before any), −∞ if the posterior is not numerically valid.
  [[nodiscard]] Scalar log_marginal() const noexcept {
    if (is_error(refresh())) return -std::numeric_limits<Scalar>::infinity();
    const Scalar quad = sum_d2r_ - g_.dot(wmean_ - model_->mean_weights());
    Scalar logdet = sum_logc_;
    for (Eigen::Index g = 0; g < groups_; ++g)
      logdet += Scalar(2) * lambda_chol_.block(0, g * d_, d_, d_).diagonal().array().log().sum();
    constexpr Scalar log_two_pi = Scalar(1.8378770664093454835606594728112);
    return -Scalar(0.5) * (quad + logdet + Scalar(count_) * log_two_pi);
  }

  [[nodiscard]] const Model& model() const noexcept { return *model_; }
  [[nodiscard]] Eigen::Index signals() const noexcept { return n_; }
  /// Number of scalar observations folded in since reset().
  [[nodiscard]] Eigen::Index observations() const noexcept { return count_; }

  /// Folds in one sample of all N signals at phase z with the model's observation noise, scaled
  /// for the sample spacing (set_sample_spacing()).
  [[nodiscard]] Status observe(Scalar z, const Eigen::Ref<const Vector>& y) noexcept {
    return observe(z, y, noise_);
  }

  /// Folds in one sample of all N signals at phase z with per-signal noise variances Σ*_y.
  /// Returns invalid_input (state unchanged) on a size mismatch, a non-finite value or a
  /// non-positive noise variance.
  [[nodiscard]] Status observe(Scalar z, const Eigen::Ref<const Vector>& y,
                               const Eigen::Ref<const Vector>& noise_variance) noexcept {
    if (y.size() != n_ || noise_variance.size() != n_ || !std::isfinite(z)) return Status::invalid_input;
    for (Eigen::Index n = 0; n < n_; ++n)
      if (!std::isfinite(y(n)) || !(noise_variance(n) > 0) || !std::isfinite(noise_variance(n)))
        return Status::invalid_input;
    model_->basis().evaluate(z, phi_);
    for (Eigen::Index n = 0; n < n_; ++n) fold(n, y(n), noise_variance(n));
    return Status::ok;
  }

  /// Folds in one observation of signal n only (a subset observation).
  [[nodiscard]] Status observe_signal(Eigen::Index n, Scalar z, Scalar y, Scalar noise_variance) noexcept {
    if (n < 0 || n >= n_ || !std::isfinite(z) || !std::isfinite(y) || !(noise_variance > 0) ||
        !std::isfinite(noise_variance))
      return Status::invalid_input;
    model_->basis().evaluate(z, phi_);
    fold(n, y, noise_variance);
    return Status::ok;
  }

  /// Posterior mean of the N signals at phase z (clamped to [0, 1]).
  [[nodiscard]] Status mean_at(Scalar z, Eigen::Ref<Vector> out) const noexcept {
    if (out.size() != n_ || std::isnan(z)) return Status::invalid_input;
    if (const Status s = refresh(); is_error(s)) return s;
    model_->basis().evaluate(z, phi_);
    for (Eigen::Index n = 0; n < n_; ++n) out(n) = phi_.dot(segment(wmean_, n));
    return Status::ok;
  }

  /// The prior mean plus `shrinkage` λ times the conditioning's update, at phase z (clamped to
  /// [0, 1]): H(z) (μ_w + λ (E[w] − μ_w)). λ = 1 is mean_at(z, out) exactly, λ = 0 the prior
  /// mean. λ < 1 shrinks the update as a prediction from a regression fitted to few samples is
  /// shrunk (PredictorSettings::prediction_shrinkage). invalid_input for λ outside [0, 1].
  [[nodiscard]] Status mean_at(Scalar z, Scalar shrinkage, Eigen::Ref<Vector> out) const noexcept {
    if (!(shrinkage >= 0 && shrinkage <= 1)) return Status::invalid_input;
    if (shrinkage == 1) return mean_at(z, out);
    if (out.size() != n_ || std::isnan(z)) return Status::invalid_input;
    if (const Status s = refresh(); is_error(s)) return s;
    model_->basis().evaluate(z, phi_);
    const Vector& prior = model_->mean_weights();
    const Scalar keep = 1 - shrinkage;
    for (Eigen::Index n = 0; n < n_; ++n) out(n) = shrinkage * phi_.dot(segment(wmean_, n)) + keep * phi_.dot(segment(prior, n));
    return Status::ok;
  }

  /// Posterior variance of each signal at phase z (weight uncertainty, no observation noise).
  [[nodiscard]] Status variance_at(Scalar z, Eigen::Ref<Vector> out) const noexcept {
    if (out.size() != n_ || std::isnan(z)) return Status::invalid_input;
    if (const Status s = refresh(); is_error(s)) return s;
    model_->basis().evaluate(z, phi_);
    for (Eigen::Index n = 0; n < n_; ++n) out(n) = own_variance(n) + latent_column(n).squaredNorm();
    return Status::ok;
  }

  /// Posterior N × N covariance of the signals at phase z (no observation noise).
  [[nodiscard]] Status covariance_at(Scalar z, Eigen::Ref<Matrix> out) const noexcept {
    if (out.rows() != n_ || out.cols() != n_ || std::isnan(z)) return Status::invalid_input;
    if (const Status s = refresh(); is_error(s)) return s;
    model_->basis().evaluate(z, phi_);
    for (Eigen::Index n = 0; n < n_; ++n) cov_scratch_.col(n) = latent_column(n);
    if (groups_ == 1) {
      out.noalias() = cov_scratch_.transpose() * cov_scratch_;
    } else {
      out.setZero();
      for (Eigen::Index n = 0; n < n_; ++n) out(n, n) = cov_scratch_.col(n).squaredNorm();
    }
    for (Eigen::Index n = 0; n < n_; ++n) out(n, n) += own_variance(n);
    return Status::ok;
  }

  /// Posterior mean of the weights (N·m), refreshed if needed.
  [[nodiscard]] const Vector& mean_weights() const noexcept {
    static_cast<void>(refresh());
    return wmean_;
  }

  /// The posterior as a dense distribution. Allocates; for checks and the offline path.
  [[nodiscard]] typename Model::Distribution posterior() const {
    if (is_error(refresh())) throw Error("ProMPConditioner: posterior is not numerically valid");
    const Eigen::Index nw = n_ * m_;
    Matrix cov = Matrix::Zero(nw, nw);
    for (Eigen::Index a = 0; a < n_; ++a) {
      for (Eigen::Index b = 0; b < n_; ++b) {
        if (group(a) != group(b)) continue;
        const auto lc = lambda_chol_.block(0, group(a) * d_, d_, d_);
        Matrix ka = k_.middleRows(a * m_, m_).transpose();
        Matrix kb = k_.middleRows(b * m_, m_).transpose();
        lc.template triangularView<Eigen::Lower>().solveInPlace(ka);
        lc.template triangularView<Eigen::Lower>().solveInPlace(kb);
        cov.block(a * m_, b * m_, m_, m_) = ka.transpose() * kb;
      }
      const auto r = root_.block(0, a * m_, m_, m_);
      cov.block(a * m_, a * m_, m_, m_) += r * r.transpose();
    }
    cov = Scalar(0.5) * (cov + cov.transpose()).eval();
    return typename Model::Distribution(model_->basis(), n_, wmean_, std::move(cov), model_->noise_variance());
  }

 private:
  [[nodiscard]] Eigen::Index group(Eigen::Index n) const noexcept { return groups_ == 1 ? 0 : n; }

  template <typename V>
  [[nodiscard]] static auto segment_of(V& v, Eigen::Index n, Eigen::Index m) noexcept {
    return v.template segment<Bases>(n * m, m);
  }
  [[nodiscard]] auto segment(Vector& v, Eigen::Index n) const noexcept { return segment_of(v, n, m_); }
  [[nodiscard]] auto segment(const Vector& v, Eigen::Index n) const noexcept { return segment_of(v, n, m_); }
  [[nodiscard]] auto root_block(Eigen::Index n) noexcept { return root_.template block<Bases, Bases>(0, n * m_, m_, m_); }
  [[nodiscard]] auto root_block(Eigen::Index n) const noexcept {
    return root_.template block<Bases, Bases>(0, n * m_, m_, m_);
  }
  [[nodiscard]] auto k_block(Eigen::Index n) noexcept { return k_.template middleRows<Bases>(n * m_, m_); }
  [[nodiscard]] auto k_block(Eigen::Index n) const noexcept { return k_.template middleRows<Bases>(n * m_, m_); }

  /// One scalar observation y of signal n at the phase whose basis values are in phi_.
  void fold(Eigen::Index n, Scalar y, Scalar r) noexcept {
    auto root = root_block(n);
    // The small products are coefficient-based (lazyProduct): Eigen's general matrix–vector
    // kernel costs more than the work at m = 20.
    x_.noalias() = root.transpose().lazyProduct(phi_);          // v = Rᵀ φ
    s_.noalias() = root.lazyProduct(x_);                        // s = S_n φ = R v
    const Scalar c = r + x_.squaredNorm();                      // innovation variance of the e-part, φᵀ S φ + r
    us_.noalias() = k_block(n).transpose().lazyProduct(phi_);  // q = K_nᵀ φ
    // Λ ← Λ + q qᵀ / c
    us_scaled_ = us_ * (Scalar(1) / c);
    lambda_.block(0, group(n) * d_, d_, d_).noalias() += us_scaled_ * us_.transpose();
    // g_n and t_n = S_n g_n (with the updated S_n)
    auto gn = segment(g_, n);
    const Scalar delta = y - phi_.dot(segment(model_->mean_weights(), n));
    sum_d2r_ += delta * delta / r;
    sum_logc_ += std::log(c);
    gn += phi_ * (delta / r);
    segment(t_, n) += s_ * (delta / r - s_.dot(gn) / c);
    // Potter: S_n ← S_n − s sᵀ / c  as  R ← R − β s vᵀ,  β = 1 / (c + √(r c))
    w_ = s_ * (Scalar(1) / (c + std::sqrt(r * c)));
    root.noalias() -= w_ * x_.transpose();
    // K_n ← K_n − s qᵀ / c
    k_block(n).noalias() -= s_ * us_scaled_.transpose();
    dirty_ = true;
    ++count_;
  }

  /// Recomputes Λ's factor, the latent mean and the posterior mean weights if stale.
  [[nodiscard]] Status refresh() const noexcept {
    if (!dirty_) return valid_ ? Status::ok : Status::numerical_failure;
    latent_.setZero();
    for (Eigen::Index n = 0; n < n_; ++n) latent_.col(group(n)).noalias() += k_block(n).transpose().lazyProduct(segment(g_, n));
    lambda_chol_ = lambda_;
    for (Eigen::Index g = 0; g < groups_; ++g) {
      auto lc = lambda_chol_.block(0, g * d_, d_, d_);
      if (!detail::cholesky_in_place(lc)) {
        valid_ = false;
        dirty_ = false;
        return Status::numerical_failure;
      }
      auto col = latent_.col(g);
      detail::cholesky_solve_in_place(lc, col);
    }
    wmean_ = model_->mean_weights() + t_;
    if (groups_ == 1) {
      wmean_.noalias() += k_ * latent_.col(0);
    } else {
      for (Eigen::Index n = 0; n < n_; ++n) segment(wmean_, n).noalias() += k_block(n) * latent_.col(n);
    }
    valid_ = detail::all_finite(wmean_);
    dirty_ = false;
    return valid_ ? Status::ok : Status::numerical_failure;
  }

  /// φᵀ S_n φ for the phase in phi_.
  [[nodiscard]] Scalar own_variance(Eigen::Index n) const noexcept {
    x_.noalias() = root_block(n).transpose().lazyProduct(phi_);
    return x_.squaredNorm();
  }

  /// L_Λ⁻¹ K_nᵀ φ for the phase in phi_ (its squared norm is the latent part of the variance).
  [[nodiscard]] const Vector& latent_column(Eigen::Index n) const noexcept {
    us_.noalias() = k_block(n).transpose().lazyProduct(phi_);
    lambda_chol_.block(0, group(n) * d_, d_, d_).template triangularView<Eigen::Lower>().solveInPlace(us_);
    return us_;
  }

  const Model* model_;
  Eigen::Index n_, m_, d_, groups_;
  Eigen::Matrix<Scalar, Bases, Eigen::Dynamic> root_;  ///< m × N·m: square roots R_n, S_n = R_n R_nᵀ.
  Matrix k_;                                          ///< N·m × L: K_n blocks.
  Vector g_, t_;                                      ///< N·m: g_n and S_n g_n.
  mutable Vector wmean_;                              ///< N·m: cached posterior mean weights.
  Matrix lambda_;                                     ///< L × L·groups: Λ per group.
  mutable Matrix lambda_chol_;
  mutable Matrix latent_;                             ///< L × groups: latent posterior means.
  mutable BasisVector phi_, s_, x_, w_;
  mutable Vector us_, us_scaled_;
  mutable Matrix cov_scratch_;
  Vector noise_;  ///< N: the noise of observe(z, y).
  mutable bool dirty_ = false;
  mutable bool valid_ = true;
  Eigen::Index count_ = 0;
  Scalar sum_d2r_ = 0, sum_logc_ = 0;  ///< Σ δ²/r and Σ log c over the folded observations (log_marginal()).
};

}  // namespace prescient

static_assert(prescient::TrajectoryPredictor<prescient::ProMPConditioner<double>>);
static_assert(prescient::TrajectoryPredictor<prescient::ProMPConditioner<double, 20>>);
