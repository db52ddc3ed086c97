// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A learned ProMP over N signals (Eq. (3)–(8)) and the dense trajectory distribution.
#pragma once

#include <prescient/detail/linalg.hpp>
#include <prescient/promp/basis.hpp>
#include <prescient/status.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace prescient {

/// How the signals of one ProMP share information.
enum class Coupling {
  full,        ///< One weight covariance over all signals: observing the hands informs the torso.
  per_signal,  ///< Block-diagonal covariance: exactly the paper's N independent ProMPs.
};

/// One time-stamped observation used by the batch (offline) conditioning.
///
/// `signals` lists the observed signal indices (empty means all N, in order); `value` has one
/// entry per observed signal; `noise_variance` (Σ*_y of Eq. (11), one variance per value) may be
/// empty to use the model's default observation noise.
template <typename Scalar = double>
struct Observation {
  Scalar phase{};
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> value;
  std::vector<Eigen::Index> signals;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> noise_variance;
};

namespace detail {

/// Adds the ridge λ of Eq. (7) to the Gram matrix ΦᵀΦ of a least-squares fit onto the basis,
/// raised where needed so that the condition number of ΦᵀΦ + λ I is at most `max_condition`
/// (> 1; +∞ keeps λ = `ridge`). Wide basis functions make ΦᵀΦ nearly singular: the fit then
/// puts weights far larger than the data (opposite signs on neighbouring functions) in
/// directions the trajectory barely shows, and the covariance of Eq. (8) inherits them. The
/// raised ridge shrinks exactly those directions. Returns λ. Setup path (allocates).
template <typename Matrix>
typename Matrix::Scalar regularise_gram(Matrix& gram, typename Matrix::Scalar ridge,
                                        typename Matrix::Scalar max_condition) {
  using Scalar = typename Matrix::Scalar;
  Scalar lambda = ridge;
  if (std::isfinite(max_condition) && gram.rows() > 1) {
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(gram, Eigen::EigenvaluesOnly);
    if (eig.info() != Eigen::Success) throw Error("the eigenvalues of the basis regression's Gram matrix failed");
    const Scalar lo = eig.eigenvalues()(0);
    const Scalar hi = eig.eigenvalues()(gram.rows() - 1);
    if (hi + lambda > max_condition * (lo + lambda)) lambda = (hi - max_condition * lo) / (max_condition - Scalar(1));
  }
  gram.diagonal().array() += lambda;
  return lambda;
}

/// The default condition limit of a fit onto the basis: LearningSettings::max_condition's
/// default, and the limit of the phase variability's fit of μ'δ (ProMP::phase_factor).
inline constexpr double default_max_condition = 1e4;

}  // namespace detail

/// A Gaussian over ProMP weights with a dense covariance, for the setup path and for checks.
///
/// Weights are signal-major: w = [w₁; …; w_N], w_n ∈ ℝᵐ, and y_n(z) = φ(z)ᵀ w_n (Eq. (3)).
/// Every method allocates; the real-time path is ProMPConditioner.
template <typename Scalar_ = double, int Bases = Eigen::Dynamic>
class TrajectoryDistribution {
 public:
  using Scalar = Scalar_;
  using Basis = NormalisedGaussianBasis<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  TrajectoryDistribution(Basis basis, Eigen::Index signals, Vector mean, Matrix covariance, Vector noise_variance)
      : basis_(std::move(basis)),
        signals_(signals),
        mean_(std::move(mean)),
        covariance_(std::move(covariance)),
        noise_(std::move(noise_variance)) {
    const Eigen::Index n = signals_ * basis_.size();
    if (signals_ < 1 || mean_.size() != n || covariance_.rows() != n || covariance_.cols() != n ||
        noise_.size() != signals_)
      throw Error("TrajectoryDistribution: sizes do not match " + std::to_string(signals_) + " signals x " +
                  std::to_string(basis_.size()) + " basis functions");
  }

  [[nodiscard]] const Basis& basis() const noexcept { return basis_; }
  [[nodiscard]] Eigen::Index signals() const noexcept { return signals_; }
  [[nodiscard]] const Vector& mean_weights() const noexcept { return mean_; }
  [[nodiscard]] const Matrix& weight_covariance() const noexcept { return covariance_; }
  [[nodiscard]] const Vector& noise_variance() const noexcept { return noise_; }

  /// Observation matrix H(z) of Eq. (3) for all signals: N × N·m, block-diagonal φ(z)ᵀ.
  [[nodiscard]] Matrix observation_matrix(Scalar z) const {
    const Eigen::Index m = basis_.size();
    Matrix h = Matrix::Zero(signals_, signals_ * m);
    const auto phi = basis_(z);
    for (Eigen::Index n = 0; n < signals_; ++n) h.block(n, n * m, 1, m) = phi.transpose();
    return h;
  }

  /// Mean of the N signals at phase z: H(z) μ_w, block by block.
  [[nodiscard]] Vector mean_at(Scalar z) const {
    const Eigen::Index m = basis_.size();
    const auto phi = basis_(z);
    Vector out(signals_);
    for (Eigen::Index n = 0; n < signals_; ++n) out(n) = phi.dot(mean_.segment(n * m, m));
    return out;
  }

  /// N × N covariance of the signals at phase z (weight uncertainty only, no observation noise):
  /// H(z) Σ_w H(z)ᵀ, entry (n, n') = φᵀ Σ_w[n, n'] φ from the m × m blocks of Σ_w, O(N² m²)
  /// instead of the O(N³ m²) of the product with the dense H(z).
  [[nodiscard]] Matrix covariance_at(Scalar z) const {
    const Eigen::Index m = basis_.size();
    const auto phi = basis_(z);
    Matrix right(signals_ * m, signals_);  // Σ_w H(z)ᵀ: column n' is Σ_w[:, n'] φ
    for (Eigen::Index n = 0; n < signals_; ++n) right.col(n).noalias() = covariance_.middleCols(n * m, m) * phi;
    Matrix out(signals_, signals_);
    for (Eigen::Index n = 0; n < signals_; ++n) out.row(n).noalias() = phi.transpose() * right.middleRows(n * m, m);
    return Scalar(0.5) * (out + out.transpose());
  }

  /// Posterior given observations, Eq. (11)–(14) in batch form with a Cholesky solve of the
  /// innovation covariance. Throws Error on bad sizes, non-finite values or non-positive noise.
  [[nodiscard]] TrajectoryDistribution condition(const std::vector<Observation<Scalar>>& observations) const {
    const Eigen::Index m = basis_.size();
    const Eigen::Index nw = signals_ * m;
    Eigen::Index rows = 0;
    for (const auto& o : observations) rows += o.signals.empty() ? signals_ : Eigen::Index(o.signals.size());
    Matrix h = Matrix::Zero(rows, nw);
    Vector y(rows), r(rows);
    Eigen::Index row = 0;
    for (std::size_t k = 0; k < observations.size(); ++k) {
      const auto& o = observations[k];
      const Eigen::Index count = o.signals.empty() ? signals_ : Eigen::Index(o.signals.size());
      const std::string where = "observation " + std::to_string(k);
      if (o.value.size() != count)
        throw Error("condition: " + where + " has " + std::to_string(o.value.size()) + " values, expected " +
                    std::to_string(count));
      if (o.noise_variance.size() != 0 && o.noise_variance.size() != count)
        throw Error("condition: " + where + " has " + std::to_string(o.noise_variance.size()) +
                    " noise variances, expected " + std::to_string(count) + " or none");
      if (!std::isfinite(o.phase) || !detail::all_finite(o.value))
        throw Error("condition: " + where + " has a non-finite phase or value");
      const auto phi = basis_(o.phase);
      for (Eigen::Index i = 0; i < count; ++i) {
        const Eigen::Index n = o.signals.empty() ? i : o.signals[std::size_t(i)];
        if (n < 0 || n >= signals_)
          throw Error("condition: " + where + " names signal " + std::to_string(n) + ", the model has " +
                      std::to_string(signals_));
        const Scalar noise = o.noise_variance.size() ? o.noise_variance(i) : noise_(n);
        if (!(noise > Scalar(0)) || !std::isfinite(noise))
          throw Error("condition: " + where + " has a non-positive or non-finite noise variance");
        h.block(row, n * m, 1, m) = phi.transpose();
        y(row) = o.value(i);
        r(row) = noise;
        ++row;
      }
    }
    if (rows == 0) return *this;
    const Matrix sigma_ht = covariance_ * h.transpose();  // Σ Φ
    Matrix innovation = h * sigma_ht;                     // Φᵀ Σ Φ
    innovation.diagonal() += r;                           // + Σ*_y
    const Eigen::LLT<Matrix> llt(innovation);
    if (llt.info() != Eigen::Success) throw Error("condition: innovation covariance is not positive definite");
    const Matrix gain_t = llt.solve(sigma_ht.transpose());  // Lᵀ of Eq. (14)
    Vector mean = mean_ + gain_t.transpose() * (y - h * mean_);           // Eq. (12)
    Matrix cov = covariance_ - sigma_ht * gain_t;                          // Eq. (13)
    cov = Scalar(0.5) * (cov + cov.transpose()).eval();
    return TrajectoryDistribution(basis_, signals_, std::move(mean), std::move(cov), noise_);
  }

 private:
  Basis basis_;
  Eigen::Index signals_;
  Vector mean_;
  Matrix covariance_;
  Vector noise_;
};

/// A learned Probabilistic Movement Primitive over N signals (Eq. (3)–(8)).
///
/// The weight distribution is p(w) = N(μ_w, Σ_w) with μ_w the mean of the D demonstration
/// weights and (Eq. (8), maximum likelihood, divided by D)
///
///     Σ_w = U Uᵀ + V Vᵀ + a aᵀ + F,   U = [w₁ − μ_w, …, w_D − μ_w] / √D,   F = diag(f_n ⊗ 1_m),
///
/// where f_n > 0 is the covariance floor of signal n that keeps Σ_w positive definite with one or
/// two demonstrations (see LearningSettings). With Coupling::per_signal the cross-signal blocks
/// of U Uᵀ, V Vᵀ and a aᵀ are dropped: Σ_w is block-diagonal, the paper's independent ProMPs. In
/// between, a coupling shrinkage λ (Parameters::shrinkage) scales those blocks by 1 − λ.
///
/// V (N·m × r) is the phase variability, zero columns unless Parameters::phase_sigma > 0: the
/// covariance of the mean trajectory performed with a small smooth time warp, μ(z + δ(z)) ≈
/// μ(z) + μ'(z) δ(z), where δ is a Gaussian process in phase with standard deviation σ_δ and
/// squared-exponential correlation of length ℓ, shared by all signals. Its columns are the
/// least-squares weights of μ'(z) times the leading eigenvectors of δ's covariance, tabulated
/// on max(201, 4 m + 1) phases; eigenvalues below 10⁻⁶ of the largest are dropped. A handful of
/// demonstrations spans only D − 1 directions of variation; this adds the one every human
/// repetition has, doing the same thing a little earlier or later, so that conditioning can
/// explain an observed lead or lag as timing instead of as a change of shape.
///
/// a (N·m, one column, none unless Parameters::amplitude_sigma > 0) is the amplitude
/// variability: the mean trajectory performed larger or smaller by a common factor 1 + ε,
/// ε ~ N(0, σ_a²), about its value at the pivot phase z* (amplitude_pivot()):
/// y(z) = μ(z*) + (1 + ε)(μ(z) − μ(z*)), so a_n = σ_a (μ_{w,n} − μ_n(z*) 1_m) (the basis is
/// normalised, so the constant μ_n(z*) has the weights μ_n(z*) 1_m). z* is the end of the motion,
/// 0 or 1, where the demonstrations agree more closely: the smaller of
/// s(z) = Σ_n ‖φ(z)ᵀ U_n‖² / (‖U_n‖²_F / m) over the signals that vary, the start on a tie. A
/// motion towards a shared goal (LASA) scales about its end, one from a shared rest posture
/// about its start. It adds the direction "the same motion, bigger", which a handful of
/// demonstrations spans only by chance.
///
/// The model is immutable; ProMPConditioner is the real-time workspace that conditions it.
template <typename Scalar_ = double, int Bases = Eigen::Dynamic>
class ProMP {
 public:
  using Scalar = Scalar_;
  using Basis = NormalisedGaussianBasis<Scalar, Bases>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Distribution = TrajectoryDistribution<Scalar, Bases>;

  /// Everything that defines a model; this is what a model file stores.
  struct Parameters {
    Basis basis;
    std::vector<std::string> names;   ///< N signal names.
    Matrix demo_weights;              ///< N·m × D: the weights w_i of Eq. (7), one column a demo.
    Vector floor_variance;            ///< N: f_n > 0.
    Vector noise_variance;            ///< N: default observation noise Σ*_y > 0 (Eq. (11)).
    std::vector<Scalar> durations_s;  ///< D: demonstration durations in seconds.
    Coupling coupling = Coupling::full;
    /// λ of Eq. (7) asked for when learning (kept for provenance); learn_promp() raises it for a
    /// demonstration whose regression would pass LearningSettings::max_condition.
    Scalar ridge = Scalar(1e-12);
    Scalar phase_sigma = Scalar(0);   ///< σ_δ ≥ 0 of the phase variability, in phase units (0: none).
    Scalar phase_length = Scalar(1);  ///< ℓ > 0, its correlation length in phase units.
    /// Coupling shrinkage λ ∈ [0, 1] (Coupling::full only; 0 with Coupling::per_signal): the
    /// cross-signal blocks of [U V a][U V a]ᵀ are scaled by 1 − λ, the diagonal blocks kept. 0 is
    /// full coupling, 1 the covariance of independent ProMPs.
    Scalar shrinkage = Scalar(0);
    /// σ_a ≥ 0 of the amplitude variability, a relative standard deviation (0: none).
    Scalar amplitude_sigma = Scalar(0);
  };

  explicit ProMP(Parameters p) : p_(std::move(p)) {
    const Eigen::Index m = p_.basis.size();
    const Eigen::Index n = Eigen::Index(p_.names.size());
    const Eigen::Index d = p_.demo_weights.cols();
    if (n < 1) throw Error("ProMP: no signals");
    if (d < 1) throw Error("ProMP: no demonstrations");
    if (p_.demo_weights.rows() != n * m)
      throw Error("ProMP: demo weights have " + std::to_string(p_.demo_weights.rows()) + " rows, expected " +
                  std::to_string(n * m) + " (" + std::to_string(n) + " signals x " + std::to_string(m) + " bases)");
    if (p_.floor_variance.size() != n || p_.noise_variance.size() != n)
      throw Error("ProMP: floor and noise variances need one value per signal (" + std::to_string(n) + ")");
    if (Eigen::Index(p_.durations_s.size()) != d)
      throw Error("ProMP: " + std::to_string(p_.durations_s.size()) + " durations for " + std::to_string(d) +
                  " demonstrations");
    if (!detail::all_finite(p_.demo_weights)) throw Error("ProMP: demo weights are not finite");
    for (Eigen::Index i = 0; i < n; ++i) {
      if (!(p_.floor_variance(i) > 0) || !std::isfinite(p_.floor_variance(i)))
        throw Error("ProMP: floor variance of signal '" + p_.names[std::size_t(i)] + "' must be positive and finite");
      if (!(p_.noise_variance(i) > 0) || !std::isfinite(p_.noise_variance(i)))
        throw Error("ProMP: noise variance of signal '" + p_.names[std::size_t(i)] + "' must be positive and finite");
    }
    mean_duration_ = 0;
    for (Scalar t : p_.durations_s) {
      if (!(t > 0) || !std::isfinite(t)) throw Error("ProMP: demonstration durations must be positive and finite");
      mean_duration_ += t;
    }
    mean_duration_ /= Scalar(d);
    if (!(p_.phase_sigma >= 0) || !std::isfinite(p_.phase_sigma))
      throw Error("ProMP: phase_sigma must be >= 0 and finite");
    if (!(p_.phase_length > 0) || !std::isfinite(p_.phase_length))
      throw Error("ProMP: phase_length must be > 0 and finite");
    if (!(p_.shrinkage >= 0 && p_.shrinkage <= 1))
      throw Error("ProMP: coupling shrinkage must be in [0, 1]");
    if (p_.coupling == Coupling::per_signal && p_.shrinkage != 0)
      throw Error("ProMP: coupling shrinkage applies to full coupling only (per_signal needs 0)");
    if (!(p_.amplitude_sigma >= 0) || !std::isfinite(p_.amplitude_sigma))
      throw Error("ProMP: amplitude_sigma must be >= 0 and finite");
    mean_ = p_.demo_weights.rowwise().mean();  // Eq. (8)
    const Matrix v = phase_factor();
    const Eigen::Index amplitude_columns = p_.amplitude_sigma > 0 ? 1 : 0;
    deviations_.resize(n * m, d + v.cols() + amplitude_columns);
    deviations_.leftCols(d) = (p_.demo_weights.colwise() - mean_) / std::sqrt(Scalar(d));  // Eq. (8)
    deviations_.middleCols(d, v.cols()) = v;
    pivot_ = amplitude_pivot_phase();
    if (amplitude_columns > 0) deviations_.col(d + v.cols()) = amplitude_factor();
    // Σ_w = (1 − λ) [U V a][U V a]ᵀ + blockdiag(λ [U V a]_n [U V a]_nᵀ + f_n I): a shared factor and,
    // per signal, the lower Cholesky factor of the own block.
    shared_ = std::sqrt(Scalar(1) - p_.shrinkage) * deviations_;
    own_root_.resize(m, n * m);
    for (Eigen::Index s = 0; s < n; ++s) {
      const auto un = deviations_.middleRows(s * m, m);
      Matrix own = p_.shrinkage * (un * un.transpose());
      own.diagonal().array() += p_.floor_variance(s);
      const Eigen::LLT<Matrix> llt(own);
      if (llt.info() != Eigen::Success) throw Error("ProMP: a signal's covariance block is not positive definite");
      own_root_.middleCols(s * m, m) = llt.matrixL();
    }
  }

  [[nodiscard]] const Parameters& parameters() const noexcept { return p_; }
  [[nodiscard]] const Basis& basis() const noexcept { return p_.basis; }
  [[nodiscard]] Eigen::Index signals() const noexcept { return Eigen::Index(p_.names.size()); }
  [[nodiscard]] Eigen::Index bases() const noexcept { return p_.basis.size(); }
  [[nodiscard]] Eigen::Index demonstrations() const noexcept { return p_.demo_weights.cols(); }
  [[nodiscard]] Coupling coupling() const noexcept { return p_.coupling; }
  [[nodiscard]] const std::vector<std::string>& names() const noexcept { return p_.names; }
  [[nodiscard]] const std::vector<Scalar>& durations_s() const noexcept { return p_.durations_s; }
  /// Mean demonstrated duration T̄ in seconds (the duration of the unmodulated ProMP).
  [[nodiscard]] Scalar mean_duration_s() const noexcept { return mean_duration_; }
  /// μ_w (N·m).
  [[nodiscard]] const Vector& mean_weights() const noexcept { return mean_; }
  /// [U V a] (N·m × L): the demonstrations' deviations, then the phase and the amplitude
  /// variability; Σ_w = [U V a][U V a]ᵀ + F in full coupling.
  [[nodiscard]] const Matrix& deviations() const noexcept { return deviations_; }
  /// √(1 − λ) [U V a] (N·m × L): the part of the deviations shared by coupled signals (all of
  /// them with Coupling::per_signal, where each signal has its own latent).
  [[nodiscard]] const Matrix& shared_deviations() const noexcept { return shared_; }
  /// m × N·m: block n is the lower Cholesky factor of signal n's own covariance,
  /// λ [U V a]_n [U V a]_nᵀ + f_n I (√f_n I without shrinkage).
  [[nodiscard]] const Matrix& own_root() const noexcept { return own_root_; }
  /// Coupling shrinkage λ (Parameters::shrinkage).
  [[nodiscard]] Scalar shrinkage() const noexcept { return p_.shrinkage; }
  /// The amplitude variability's pivot phase z*, 0 or 1 (see the class comment; computed even
  /// when Parameters::amplitude_sigma is 0).
  [[nodiscard]] Scalar amplitude_pivot() const noexcept { return pivot_; }
  /// L = D + r (+ 1 with amplitude variability), the number of latent directions (columns of
  /// deviations()).
  [[nodiscard]] Eigen::Index latent_dimension() const noexcept { return deviations_.cols(); }
  [[nodiscard]] const Vector& floor_variance() const noexcept { return p_.floor_variance; }
  [[nodiscard]] const Vector& noise_variance() const noexcept { return p_.noise_variance; }

  /// Index of a signal by name, or −1.
  [[nodiscard]] Eigen::Index signal_index(const std::string& name) const noexcept {
    for (std::size_t i = 0; i < p_.names.size(); ++i)
      if (p_.names[i] == name) return Eigen::Index(i);
    return -1;
  }

  /// Dense Σ_w (N·m × N·m). Allocates; for checks and the offline path.
  [[nodiscard]] Matrix weight_covariance() const {
    const Eigen::Index m = bases();
    Matrix s = Matrix::Zero(mean_.size(), mean_.size());
    if (p_.coupling == Coupling::full) {
      s = shared_ * shared_.transpose();
    } else {
      for (Eigen::Index n = 0; n < signals(); ++n) {
        const auto un = shared_.middleRows(n * m, m);
        s.block(n * m, n * m, m, m) = un * un.transpose();
      }
    }
    for (Eigen::Index n = 0; n < signals(); ++n) {
      const auto r = own_root_.middleCols(n * m, m);
      s.block(n * m, n * m, m, m) += r * r.transpose();
    }
    return s;
  }

  /// The prior as a dense distribution.
  [[nodiscard]] Distribution distribution() const {
    return Distribution(p_.basis, signals(), mean_, weight_covariance(), p_.noise_variance);
  }

  /// Mean of the N signals at phase z, allocation-free given scratch φ (m values).
  void mean_at(Scalar z, Eigen::Ref<Vector> out, Eigen::Ref<typename Basis::Vector> phi) const noexcept {
    PRESCIENT_ASSERT(out.size() == signals(), "mean_at output has the wrong size");
    p_.basis.evaluate(z, phi);
    const Eigen::Index m = bases();
    for (Eigen::Index n = 0; n < signals(); ++n) out(n) = phi.dot(mean_.segment(n * m, m));
  }

  /// Mean of the N signals at phase z (allocates).
  [[nodiscard]] Vector mean_at(Scalar z) const {
    Vector out(signals());
    typename Basis::Vector phi(bases());
    mean_at(z, out, phi);
    return out;
  }

  /// N × N covariance of the signals at phase z (weight uncertainty only, no observation noise),
  /// H(z) Σ_w H(z)ᵀ from the factors of Σ_w: with s_n = shared_nᵀ φ(z) (one value per latent
  /// direction) and r_n = own_root_nᵀ φ(z), entry (n, n') is s_n · s_n' (n = n' only with
  /// Coupling::per_signal) plus ‖r_n‖² on the diagonal. O(N m (L + m) + N² L), where
  /// distribution().covariance_at(z) needs the dense Σ_w and O(N² m²). Allocates (offline path).
  [[nodiscard]] Matrix covariance_at(Scalar z) const {
    const Eigen::Index m = bases(), n = signals();
    const typename Basis::Vector phi = p_.basis(z);
    Matrix s(shared_.cols(), n);  // column k: shared_kᵀ φ
    Vector own(n);
    for (Eigen::Index k = 0; k < n; ++k) {
      s.col(k).noalias() = shared_.middleRows(k * m, m).transpose() * phi;
      own(k) = (own_root_.middleCols(k * m, m).transpose() * phi).squaredNorm();
    }
    Matrix out(n, n);
    if (p_.coupling == Coupling::full) {
      out.noalias() = s.transpose() * s;
    } else {
      out = s.colwise().squaredNorm().transpose().asDiagonal();
    }
    out.diagonal() += own;
    return out;
  }

  /// Phase of time t [s] since the motion start for a motion lasting `duration_s`,
  /// z = t / duration, clamped to [0, 1]. With duration = T̄ / α this is the time modulation
  /// of Eq. (10): z = α t / T̄.
  [[nodiscard]] static Scalar phase(Scalar t_s, Scalar duration_s) noexcept {
    if (!(duration_s > 0)) return Scalar(0);
    const Scalar z = t_s / duration_s;
    return std::isnan(z) ? Scalar(0) : std::clamp(z, Scalar(0), Scalar(1));
  }

 private:
  /// z* of the class comment: the end, 0 or 1, where the demonstrations agree more closely.
  [[nodiscard]] Scalar amplitude_pivot_phase() const {
    const Eigen::Index m = bases();
    const auto u = deviations_.leftCols(demonstrations());
    const typename Basis::Vector first = p_.basis(Scalar(0)), last = p_.basis(Scalar(1));
    Scalar s0 = 0, s1 = 0;
    for (Eigen::Index n = 0; n < signals(); ++n) {
      const auto un = u.middleRows(n * m, m);
      const Scalar v = un.squaredNorm() / Scalar(m);
      if (!(v > 0)) continue;
      s0 += (first.transpose() * un).squaredNorm() / v;
      s1 += (last.transpose() * un).squaredNorm() / v;
    }
    return s1 < s0 ? Scalar(1) : Scalar(0);
  }

  /// a of the class comment (N·m).
  [[nodiscard]] Vector amplitude_factor() const {
    const Eigen::Index m = bases();
    const typename Basis::Vector phi = p_.basis(pivot_);
    Vector a(mean_.size());
    for (Eigen::Index n = 0; n < signals(); ++n) {
      const auto w = mean_.segment(n * m, m);
      a.segment(n * m, m) = p_.amplitude_sigma * (w.array() - phi.dot(w)).matrix();
    }
    return a;
  }

  /// V of the class comment (N·m × r; r = 0 without phase variability).
  [[nodiscard]] Matrix phase_factor() const {
    const Eigen::Index m = bases();
    const Eigen::Index n = signals();
    if (!(p_.phase_sigma > 0)) return Matrix(n * m, 0);
    const Eigen::Index g = std::max<Eigen::Index>(201, 4 * m + 1);  // ≥ 4 phases per basis spacing
    Matrix phi(g, m), slope(g, m);
    typename Basis::Vector b(m), db(m);
    for (Eigen::Index i = 0; i < g; ++i) {
      p_.basis.evaluate_with_slope(Scalar(i) / Scalar(g - 1), b, db);
      phi.row(i) = b.transpose();
      slope.row(i) = db.transpose();
    }
    // Least-squares weights of a function tabulated on the grid, as Eq. (7) fits a demonstration.
    Matrix gram = phi.transpose() * phi;
    detail::regularise_gram(gram, Scalar(1e-12) * gram.trace(), Scalar(detail::default_max_condition));
    const Matrix to_weights = gram.ldlt().solve(phi.transpose());  // m × g
    Matrix k(g, g);
    const Scalar inv_two_l2 = Scalar(1) / (Scalar(2) * p_.phase_length * p_.phase_length);
    for (Eigen::Index i = 0; i < g; ++i)
      for (Eigen::Index j = 0; j < g; ++j) {
        const Scalar dz = Scalar(i - j) / Scalar(g - 1);
        k(i, j) = p_.phase_sigma * p_.phase_sigma * std::exp(-dz * dz * inv_two_l2);
      }
    const Eigen::SelfAdjointEigenSolver<Matrix> eig(k);
    if (eig.info() != Eigen::Success) throw Error("ProMP: the phase variability's eigen-decomposition failed");
    const Vector& lambda = eig.eigenvalues();  // ascending
    Eigen::Index r = 0;
    while (r < std::min(g, m) && lambda(g - 1 - r) > Scalar(1e-6) * lambda(g - 1)) ++r;
    Matrix root(g, r);  // δ = root · ξ, ξ ~ N(0, I_r)
    for (Eigen::Index c = 0; c < r; ++c) root.col(c) = eig.eigenvectors().col(g - 1 - c) * std::sqrt(lambda(g - 1 - c));
    Matrix v(n * m, r);
    Vector rate(g);
    for (Eigen::Index s = 0; s < n; ++s) {
      rate = slope * mean_.segment(s * m, m);  // μ_s'(z) on the grid
      v.middleRows(s * m, m) = to_weights * (rate.asDiagonal() * root);
    }
    return v;
  }

  Parameters p_;
  Vector mean_;
  Matrix deviations_, shared_, own_root_;
  Scalar pivot_ = Scalar(0);
  Scalar mean_duration_{};
};

}  // namespace prescient
