// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Offline learning of a ProMP from demonstrations (ridge regression Eq. (7), MLE Eq. (8)),
/// and of a task set, one ProMP per task.
#pragma once

#include <prescient/promp/demonstration.hpp>
#include <prescient/promp/promp.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace prescient {

/// Settings of learn_promp(). The defaults are used unchanged for every dataset in this project.
struct LearningSettings {
  Eigen::Index bases = 20;              ///< m basis functions per signal.
  double width = 0.0;                   ///< Basis width h in phase units; ≤ 0: 1 / (m − 1).
  double ridge = 1e-12;                 ///< λ of Eq. (7), as in the paper.
  /// Largest condition number of Φᵀ Φ + λ I in Eq. (7), per demonstration: where Φᵀ Φ is worse
  /// conditioned (basis functions much wider than their spacing), λ is raised to meet it
  /// (detail::regularise_gram), which shrinks the weight directions the trajectory barely shows
  /// instead of fitting them to noise. The default basis (width = spacing) on even samples stays
  /// below 9.7 · 10³ at any m, so it is unaffected; +∞ keeps λ = ridge always. docs/promp.md
  /// has the scan.
  double max_condition = detail::default_max_condition;
  Coupling coupling = Coupling::full;   ///< Full cross-signal covariance or per-signal ProMPs.
  /// Coupling shrinkage λ ∈ [0, 1] of ProMP::Parameters::shrinkage (Coupling::full only): the
  /// cross-signal covariances are scaled by 1 − λ. 0 is full coupling.
  double coupling_shrinkage = 0.0;
  /// Covariance floor, per signal n (a variance in the signal's squared unit):
  ///     f_n = max(floor_relative · v_n, (floor_range · R_n)², ε_n),
  /// with v_n = ‖U_n‖²_F / m the mean demonstrated weight variance of the signal, R_n its range
  /// (max − min over all demonstrations) and ε_n = 1e-12 · max(1, max |y_n|²). It keeps Σ_w
  /// positive definite with one or two demonstrations and lets conditioning follow an operator
  /// slightly outside the span of the demonstrations. The defaults (1.732 is √3 to four digits)
  /// give f_n ≈ max(0.03 v_n, 3 (0.01 R_n)², ε_n) and, below, a noise floor of ≈ 3 (0.001 R_n)²;
  /// the leave-one-out scan behind the factor 3 is in docs/promp.md.
  double floor_relative = 3e-2;
  double floor_range = 1.732e-2;
  /// Default observation noise Σ*_y per signal: r_n = max(e_n, (noise_range · R_n)², ε_n),
  /// with e_n the mean squared residual of the regression (7) over all samples of signal n.
  double noise_range = 1.732e-3;
  /// Phase variability σ_δ (ProMP::Parameters::phase_sigma), in phase units: 0.01 is a lead or
  /// lag of 1 % of the motion's duration. 0 gives the plain ProMP of Eq. (8). How it was chosen,
  /// with the scans behind it, is in docs/promp.md.
  double phase_sigma = 0.01;
  /// Its correlation length ℓ in phase units: 1 makes δ nearly a shift plus a change of pace.
  double phase_length = 1.0;
  /// Amplitude variability σ_a (ProMP::Parameters::amplitude_sigma), relative: 0.1 is the same
  /// motion performed 10 % larger or smaller about the end the demonstrations share more
  /// closely. 0 (the default) leaves it out: docs/promp.md has the figures that kept it off.
  double amplitude_sigma = 0.0;
  /// A demonstration lasting more than this factor longer or shorter than the median duration of
  /// its task's demonstrations is refused: it is most likely a unit mistake (milliseconds for
  /// seconds) or a recording cut short, and it would skew T̄ and the prior on the duration that
  /// recognition and time modulation use. > 1; +∞ accepts any spread.
  double max_duration_ratio = 10.0;
};

namespace detail {

/// Throws Error naming the demonstration if it does not fit `names`, has fewer than 2 samples,
/// non-finite or non-increasing times, or a value that is not finite or above `largest` in
/// magnitude.
inline void check_demonstration(const Demonstration& d, const std::vector<std::string>& names, double largest) {
  const std::string where = d.source.empty() ? std::string("demonstration") : d.source;
  if (d.names != names) throw Error(where + ": its signals differ from the first demonstration's");
  if (d.values.cols() != Eigen::Index(names.size()))
    throw Error(where + ": " + std::to_string(d.values.cols()) + " value columns for " +
                std::to_string(names.size()) + " signal names");
  if (d.time_s.size() != d.values.rows())
    throw Error(where + ": " + std::to_string(d.time_s.size()) + " times for " + std::to_string(d.values.rows()) +
                " rows");
  if (d.samples() < 2) throw Error(where + ": needs at least 2 samples, got " + std::to_string(d.samples()));
  for (Eigen::Index k = 0; k < d.samples(); ++k) {
    if (!std::isfinite(d.time_s(k))) throw Error(where + ": sample " + std::to_string(k) + " has a non-finite time");
    if (k > 0 && !(d.time_s(k) > d.time_s(k - 1)))
      throw Error(where + ": time is not strictly increasing at sample " + std::to_string(k));
    for (Eigen::Index n = 0; n < d.values.cols(); ++n)
      if (!std::isfinite(d.values(k, n)))
        throw Error(where + ": sample " + std::to_string(k) + " of signal '" + names[std::size_t(n)] +
                    "' is not finite");
      else if (std::abs(d.values(k, n)) > largest) {
        char text[96];
        std::snprintf(text, sizeof text, "%.6g, above %.3g", d.values(k, n), largest);
        throw Error(where + ": sample " + std::to_string(k) + " of signal '" + names[std::size_t(n)] + "' is " + text +
                    " in magnitude: the covariances of Eq. (8) and the conditioning would overflow; rescale the signal");
      }
  }
}

/// Throws Error naming the first demonstration whose duration is more than `ratio` times longer
/// or shorter than the median of all (LearningSettings::max_duration_ratio).
inline void check_durations(const std::vector<Demonstration>& demos, double ratio) {
  if (demos.size() < 2 || std::isinf(ratio)) return;
  std::vector<double> durations;
  for (const auto& d : demos) durations.push_back(d.duration_s());
  std::sort(durations.begin(), durations.end());
  const std::size_t half = durations.size() / 2;
  const double median = durations.size() % 2 ? durations[half] : 0.5 * (durations[half - 1] + durations[half]);
  for (const auto& d : demos) {
    const double factor = d.duration_s() / median;
    if (factor > ratio || factor * ratio < 1) {
      char text[320];
      std::snprintf(text, sizeof text,
                    "lasts %.6g s, %.3g times the median duration of its task's %zu demonstrations (%.6g s): a unit "
                    "mistake or a recording cut short? LearningSettings::max_duration_ratio (%g) sets how far a "
                    "duration may be from the median",
                    d.duration_s(), factor, demos.size(), median, ratio);
      throw Error((d.source.empty() ? std::string("demonstration") : d.source) + ": " + text);
    }
  }
}

}  // namespace detail

/// Throws Error naming the demonstration if learn_promp() would refuse it taken on its own: value
/// columns that do not match its names, fewer than 2 samples, non-finite or non-increasing
/// times, or a value that is not finite or above largest_value<Scalar>() in magnitude. For
/// demonstrations that are predicted but not learned from, such as held-out test demonstrations.
template <typename Scalar = double>
void check_demonstration(const Demonstration& d) {
  detail::check_demonstration(d, d.names, double(largest_value<Scalar>()));
}

/// Learns a ProMP from demonstrations of one task.
///
/// Each demonstration i is regressed on its own phases z_k = (t_k − t_0) / T_i (Eq. (7),
/// Φᵀ Φ + λ I solved by Cholesky/LDLᵀ, no resampling; λ raised where Φᵀ Φ is ill-conditioned, see
/// LearningSettings::max_condition); μ_w and Σ_w follow Eq. (8) plus the floor
/// of LearningSettings. The durations T_i are kept: they are the time-modulation set S_α of
/// Eq. (10) (α_i = T̄ / T_i). Throws Error naming the demonstration on bad input, a value above
/// largest_value<Scalar>() (5.6 · 10¹⁰² for double, 7 · 10¹² for float) and a duration further
/// from the median than LearningSettings::max_duration_ratio included.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
[[nodiscard]] ProMP<Scalar, Bases> learn_promp(const std::vector<Demonstration>& demos,
                                               const LearningSettings& settings = {}) {
  using Model = ProMP<Scalar, Bases>;
  using Matrix = typename Model::Matrix;
  using Vector = typename Model::Vector;
  if (demos.empty()) throw Error("learn_promp: no demonstrations");
  if (!(settings.ridge >= 0) || !std::isfinite(settings.ridge)) throw Error("learn_promp: ridge must be >= 0");
  if (!(settings.max_condition > 1)) throw Error("learn_promp: max_condition must be > 1 (or infinity)");
  if (!(settings.floor_relative >= 0) || !(settings.floor_range >= 0) || !(settings.noise_range >= 0))
    throw Error("learn_promp: floor and noise settings must be >= 0");
  if (!(settings.coupling_shrinkage >= 0 && settings.coupling_shrinkage <= 1))
    throw Error("learn_promp: coupling_shrinkage must be in [0, 1]");
  if (settings.coupling == Coupling::per_signal && settings.coupling_shrinkage != 0)
    throw Error("learn_promp: coupling_shrinkage applies to Coupling::full only");
  if (!(settings.phase_sigma >= 0) || !std::isfinite(settings.phase_sigma))
    throw Error("learn_promp: phase_sigma must be >= 0 and finite");
  if (!(settings.phase_length > 0) || !std::isfinite(settings.phase_length))
    throw Error("learn_promp: phase_length must be > 0 and finite");
  if (!(settings.amplitude_sigma >= 0) || !std::isfinite(settings.amplitude_sigma))
    throw Error("learn_promp: amplitude_sigma must be >= 0 and finite");
  if (!(settings.max_duration_ratio > 1)) throw Error("learn_promp: max_duration_ratio must be > 1 (or infinity)");
  const std::vector<std::string>& names = demos.front().names;
  if (names.empty()) throw Error("learn_promp: the demonstrations have no signals");
  // The covariances square the values and the conditioning multiplies them once more.
  const double largest = double(largest_value<Scalar>());
  for (const auto& d : demos) detail::check_demonstration(d, names, largest);
  detail::check_durations(demos, settings.max_duration_ratio);

  typename Model::Basis basis(settings.bases, Scalar(settings.width));
  const Eigen::Index m = basis.size();
  const Eigen::Index n_sig = Eigen::Index(names.size());
  const Eigen::Index n_demo = Eigen::Index(demos.size());

  Matrix weights(n_sig * m, n_demo);
  Vector sq_residual = Vector::Zero(n_sig);
  Vector lo = Vector::Constant(n_sig, std::numeric_limits<Scalar>::infinity());
  Vector hi = -lo;
  Vector max_abs = Vector::Zero(n_sig);
  Eigen::Index total_samples = 0;
  std::vector<Scalar> durations;
  durations.reserve(demos.size());

  for (Eigen::Index i = 0; i < n_demo; ++i) {
    const Demonstration& d = demos[std::size_t(i)];
    const Eigen::Index t = d.samples();
    const Scalar t0 = Scalar(d.time_s(0));
    const Scalar duration = Scalar(d.duration_s());
    durations.push_back(duration);
    Matrix phi(t, m);
    for (Eigen::Index k = 0; k < t; ++k) phi.row(k) = basis((Scalar(d.time_s(k)) - t0) / duration).transpose();
    const Matrix y = d.values.template cast<Scalar>();
    Matrix gram = phi.transpose() * phi;
    detail::regularise_gram(gram, Scalar(settings.ridge), Scalar(settings.max_condition));
    const Eigen::LDLT<Matrix> ldlt(gram);
    if (ldlt.info() != Eigen::Success)
      throw Error(d.source + ": the regression of Eq. (7) is singular (too few samples for " + std::to_string(m) +
                  " basis functions?)");
    const Matrix w = ldlt.solve(phi.transpose() * y);  // m × N, column n = w_{i,n}
    if (!detail::all_finite(w))
      throw Error(d.source + ": the regression of Eq. (7) gave non-finite weights (too few samples for " +
                  std::to_string(m) + " basis functions?)");
    for (Eigen::Index n = 0; n < n_sig; ++n) weights.block(n * m, i, m, 1) = w.col(n);
    sq_residual += (y - phi * w).colwise().squaredNorm().transpose();
    lo = lo.cwiseMin(y.colwise().minCoeff().transpose());
    hi = hi.cwiseMax(y.colwise().maxCoeff().transpose());
    max_abs = max_abs.cwiseMax(y.cwiseAbs().colwise().maxCoeff().transpose());
    total_samples += t;
  }

  const Vector mean = weights.rowwise().mean();
  const Matrix u = (weights.colwise() - mean) / std::sqrt(Scalar(n_demo));
  Vector floor(n_sig), noise(n_sig);
  for (Eigen::Index n = 0; n < n_sig; ++n) {
    const Scalar range = hi(n) - lo(n);
    const Scalar eps = Scalar(1e-12) * std::max(Scalar(1), max_abs(n) * max_abs(n));
    const Scalar v = u.middleRows(n * m, m).squaredNorm() / Scalar(m);
    const Scalar fr = Scalar(settings.floor_range) * range;
    floor(n) = std::max({Scalar(settings.floor_relative) * v, fr * fr, eps});
    const Scalar nr = Scalar(settings.noise_range) * range;
    noise(n) = std::max({sq_residual(n) / Scalar(total_samples), nr * nr, eps});
  }

  typename Model::Parameters p{basis,
                               names,
                               weights,
                               floor,
                               noise,
                               durations,
                               settings.coupling,
                               Scalar(settings.ridge),
                               Scalar(settings.phase_sigma),
                               Scalar(settings.phase_length),
                               Scalar(settings.coupling_shrinkage),
                               Scalar(settings.amplitude_sigma)};
  return Model(std::move(p));
}

/// Learns one ProMP per task (learn_promp() with `settings`) and tabulates them into the
/// TaskSet that recognition, time modulation and the predictor use, with the tasks' names in
/// their order (read_task_set() gives them in natural folder order). Throws Error for an empty
/// list, a task without demonstrations, tasks with different signals, or a bad demonstration.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
[[nodiscard]] TaskSet<Scalar, Bases> learn_task_set(const std::vector<Task>& tasks, const LearningSettings& settings = {},
                                                    Eigen::Index table_size = 1001) {
  if (tasks.empty()) throw Error("learn_task_set: no task");
  std::vector<ProMP<Scalar, Bases>> models;
  std::vector<std::string> names;
  models.reserve(tasks.size());
  for (const Task& t : tasks) {
    if (t.demonstrations.empty()) throw Error("task '" + t.name + "' has no demonstration");
    models.push_back(learn_promp<Scalar, Bases>(t.demonstrations, settings));
    names.push_back(t.name);
  }
  return TaskSet<Scalar, Bases>(std::move(models), std::move(names), table_size);
}

}  // namespace prescient
