// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Time modulation: estimating the duration of the current motion (Eq. (10)).
///
/// A duration T maps the time t since the motion start to the phase z = t / T; the paper's
/// time modulation α = T̄ / T relates it to the mean demonstrated duration T̄.
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace prescient {

/// A duration estimate T̂ and its uncertainty, as the time modulation's estimators give it.
template <typename Scalar>
struct DurationEstimate {
  Scalar duration_s;  ///< T̂ (T̄ before any observation).
  /// σ of log T: the spread of the duration posterior the prediction is averaged over
  /// (PredictorSettings::duration_averaging); 0 when the estimator claims none.
  Scalar log_sigma;
};

/// The paper's estimator, Eq. (10): the duration of the demonstration whose α minimises the
/// L1 distance between the observations and the task's prior mean. The estimate is always one of
/// the demonstrated durations.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class DiscreteAlphaEstimator {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  explicit DiscreteAlphaEstimator(const Tasks&&) = delete;
  explicit DiscreteAlphaEstimator(const Tasks& tasks) : tasks_(&tasks), scores_(tasks, max_demos(tasks)) {
    static_cast<void>(set_task(0));
  }

  /// Selects the task whose demonstrated durations are the candidates; scores restart.
  [[nodiscard]] Status set_task(Eigen::Index k) noexcept {
    if (k < 0 || k >= tasks_->tasks()) return Status::invalid_input;
    task_ = k;
    const auto& d = tasks_->model(k).durations_s();
    scores_.resize(0);
    for (std::size_t i = 0; i < d.size(); ++i) static_cast<void>(scores_.set(i, k, d[i]));
    scores_.resize(d.size());
    reset();
    return Status::ok;
  }
  void reset() noexcept { scores_.reset(); }
  [[nodiscard]] Status observe(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept { return scores_.add(t_s, y); }

  /// Estimated duration T̂ in seconds (T̄ before any observation).
  [[nodiscard]] Scalar duration_s() const noexcept {
    if (scores_.observations() == 0) return tasks_->model(task_).mean_duration_s();
    std::size_t best = 0;
    for (std::size_t h = 1; h < scores_.size(); ++h)
      if (scores_.l1(h) < scores_.l1(best)) best = h;
    return scores_.duration_s(best);
  }
  /// α = T̄ / T̂.
  [[nodiscard]] Scalar alpha() const noexcept { return tasks_->model(task_).mean_duration_s() / duration_s(); }
  [[nodiscard]] Eigen::Index task() const noexcept { return task_; }

  using Estimate = DurationEstimate<Scalar>;
  /// T̂ as duration_s(), with no uncertainty (log_sigma 0): the paper predicts at T̂ alone (as
  /// the other estimators' estimate()).
  [[nodiscard]] Estimate estimate() const noexcept { return {duration_s(), Scalar(0)}; }

 private:
  static std::size_t max_demos(const Tasks& tasks) {
    std::size_t m = 1;
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) m = std::max(m, std::size_t(tasks.model(k).demonstrations()));
    return m;
  }
  const Tasks* tasks_;
  HypothesisScores<Scalar, Bases> scores_;
  Eigen::Index task_ = 0;
};

namespace detail {

/// Throws Error unless 3 <= grid <= max_grid and 0 < min_factor < max_factor < ∞: the candidate
/// durations of a time modulation (`who` names it in the message).
inline void check_duration_grid(const char* who, int grid, int max_grid, double min_factor, double max_factor) {
  if (grid < 3 || grid > max_grid || !(min_factor > 0) || !(max_factor > min_factor) || !std::isfinite(max_factor))
    throw Error(std::string(who) + ": need 3 <= grid <= " + std::to_string(max_grid) +
                " and 0 < min_factor < max_factor, finite (got " + std::to_string(grid) + ", " +
                std::to_string(min_factor) + ", " + std::to_string(max_factor) + ")");
}
/// σ of the log-normal prior on a task's duration: the spread of log(T_i / T̄) over its
/// demonstrations and a floor, √(var + floor²).
template <typename Scalar, typename Model>
[[nodiscard]] Scalar log_duration_prior_sigma(const Model& model, double floor) noexcept {
  const Scalar mean = model.mean_duration_s();
  Scalar var = 0;
  for (Scalar d : model.durations_s()) var += std::pow(std::log(d / mean), 2);
  var /= Scalar(model.durations_s().size());
  return std::sqrt(var + Scalar(floor * floor));
}

/// Refines the best point b of a grid uniform in log T (step `step`) by the parabola through it
/// and its neighbours a, c: the factor to apply to the best duration, and σ of log T from the
/// curvature (read as a log-posterior), at most `prior_sigma`; {1, prior_sigma} if the three
/// points are not concave.
template <typename Scalar>
[[nodiscard]] std::pair<Scalar, Scalar> refine_log_duration(Scalar a, Scalar b, Scalar c, Scalar step, Scalar prior_sigma) noexcept {
  const Scalar den = a - 2 * b + c;
  if (!(den < 0) || !std::isfinite(den)) return {Scalar(1), prior_sigma};
  const Scalar shift = std::clamp(Scalar(0.5) * (a - c) / den, Scalar(-0.5), Scalar(0.5));
  return {std::exp(shift * step), std::min(prior_sigma, step / std::sqrt(-den))};
}
}  // namespace detail

/// Settings of ContinuousAlphaEstimator. The defaults are used unchanged for every dataset.
struct TimeModulationSettings {
  double min_factor = 0.6;   ///< Search T ∈ [min_factor, max_factor] · T̄ (bounded 1-D search).
  double max_factor = 1.6;
  int grid = 41;             ///< Log-spaced candidates, refined by a parabola through the best three.
  /// Evidence weight: the observations count as `evidence` × m × (covered phase) × N_eff
  /// independent scalar samples in all, whatever the sampling rate: consecutive samples are
  /// strongly correlated (m basis functions span the motion), and so are the signals of one
  /// motion (N_eff = TaskSet::effective_signals, from 1 when they all move together to N when
  /// they are independent).
  double evidence = 0.1;
  /// Log-normal prior on T around T̄: σ_log² = variance of log(T_i / T̄) over the demos +
  /// prior_floor².
  double prior_floor = 0.05;
};

/// A continuous duration estimate, re-estimated as the motion goes on: maximises over
/// T ∈ [min, max] · T̄ a tempered Gaussian fit of the observations to the task's prior mean,
/// −½ Σ (y − μ(t/T))² / v̄ with v̄ each signal's variance averaged over the phase (a
/// phase-varying variance would bias the fit towards the phases where the demonstrations
/// spread most, i.e. towards short durations), plus a log-normal prior on T learned from the
/// demonstrated durations (the demonstrated α set of Eq. (10) becomes a distribution instead of
/// a list). Scores of all grid candidates are
/// kept up to date with every observation; the estimate refines the best grid point by a
/// parabola in log T. Allocation-free after construction.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class ContinuousAlphaEstimator {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;

  /// The largest grid TimeModulationSettings may ask for.
  static constexpr int max_grid = 10000;

  /// Throws Error for settings out of range, before anything is allocated.
  [[nodiscard]] static TimeModulationSettings checked(TimeModulationSettings settings) {
    detail::check_duration_grid("ContinuousAlphaEstimator", settings.grid, max_grid, settings.min_factor, settings.max_factor);
    if (!(settings.evidence >= 0) || !std::isfinite(settings.evidence) || !(settings.prior_floor > 0) ||
        !std::isfinite(settings.prior_floor))
      throw Error("ContinuousAlphaEstimator: need evidence >= 0 and prior_floor > 0, both finite");
    return settings;
  }

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  ContinuousAlphaEstimator(const Tasks&&, TimeModulationSettings = {}) = delete;
  ContinuousAlphaEstimator(const Tasks& tasks, TimeModulationSettings settings = {})
      : tasks_(&tasks),
        s_(checked(settings)),
        scores_(tasks, std::size_t(s_.grid), HypothesisScores<Scalar, Bases>::Sums::mean_variance_sq),
        objective_(std::size_t(s_.grid)) {
    static_cast<void>(set_task(0));
  }

  [[nodiscard]] Status set_task(Eigen::Index k) noexcept {
    if (k < 0 || k >= tasks_->tasks()) return Status::invalid_input;
    task_ = k;
    mean_ = tasks_->model(k).mean_duration_s();
    prior_sigma_ = detail::log_duration_prior_sigma<Scalar>(tasks_->model(k), s_.prior_floor);
    for (int g = 0; g < s_.grid; ++g)
      static_cast<void>(scores_.set(std::size_t(g), k, mean_ * factor(g)));
    reset();
    return Status::ok;
  }
  void reset() noexcept {
    scores_.reset();
    elapsed_ = 0;
  }
  [[nodiscard]] Status observe(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    const Status s = scores_.add(t_s, y);
    if (is_success(s)) elapsed_ = std::max(elapsed_, t_s);
    return s;
  }

  /// The estimate and its uncertainty, from one pass over the grid. log_sigma is σ of log T when
  /// the objective is read as a log-posterior in log T (a Laplace approximation from its
  /// curvature at the best grid point), at most the prior's; the prior's before any observation
  /// or at a search bound.
  using Estimate = DurationEstimate<Scalar>;
  [[nodiscard]] Estimate estimate() const noexcept {
    if (scores_.observations() == 0) return {mean_, prior_sigma_};
    const int g = best_index();
    if (g == 0 || g == s_.grid - 1) return {mean_ * factor(g), prior_sigma_};  // at the search bound
    const Scalar step = std::log(Scalar(s_.max_factor / s_.min_factor)) / Scalar(s_.grid - 1);
    const auto [f, sigma] = detail::refine_log_duration(objective_[std::size_t(g - 1)], objective_[std::size_t(g)],
                                                        objective_[std::size_t(g + 1)], step, prior_sigma_);
    return {mean_ * factor(g) * f, sigma};
  }
  /// The estimated duration T̂ in seconds (T̄ before any observation).
  [[nodiscard]] Scalar duration_s() const noexcept { return estimate().duration_s; }
  [[nodiscard]] Scalar alpha() const noexcept { return mean_ / duration_s(); }
  /// The uncertainty of T̂ (Estimate::log_sigma).
  [[nodiscard]] Scalar log_duration_sigma() const noexcept { return estimate().log_sigma; }
  [[nodiscard]] Eigen::Index task() const noexcept { return task_; }
  [[nodiscard]] const TimeModulationSettings& settings() const noexcept { return s_; }

 private:
  [[nodiscard]] Scalar factor(int g) const noexcept {
    return Scalar(s_.min_factor) * std::pow(Scalar(s_.max_factor / s_.min_factor), Scalar(g) / Scalar(s_.grid - 1));
  }
  [[nodiscard]] int best_index() const noexcept {
    const Scalar n = Scalar(std::max<long>(1, scores_.observations())) * Scalar(tasks_->signals());
    const Scalar m = Scalar(tasks_->model(task_).bases()), independent = tasks_->effective_signals(task_);
    int best = 0;
    for (int g = 0; g < s_.grid; ++g) {
      const Scalar t = scores_.duration_s(std::size_t(g));
      const Scalar effective = Scalar(s_.evidence) * m * independent * std::min(Scalar(1), elapsed_ / t);
      const Scalar lf = std::log(t / mean_) / prior_sigma_;
      const Scalar fit = -Scalar(0.5) * scores_.mean_variance_sq(std::size_t(g));
      objective_[std::size_t(g)] = effective / n * fit - Scalar(0.5) * lf * lf;
      if (objective_[std::size_t(g)] > objective_[std::size_t(best)]) best = g;
    }
    return best;
  }

  const Tasks* tasks_;
  TimeModulationSettings s_;
  HypothesisScores<Scalar, Bases> scores_;
  mutable std::vector<Scalar> objective_;
  Eigen::Index task_ = 0;
  Scalar mean_ = 1, prior_sigma_ = 0.1, elapsed_ = 0;
};

/// Settings of MarginalAlphaEstimator. The defaults are its marginal-likelihood score (the iCub
/// demo's choice); predictive() gives the predictive score, PredictorSettings' default.
struct MarginalTimingSettings {
  double min_factor = 0.7;  ///< Candidates T ∈ [min_factor, max_factor] · T̄, log-spaced …
  double max_factor = 1.4;
  int grid = 7;             ///< … this many, one conditioner each; a parabola refines the best.
  /// Take a sample only if it is at least this far, as a fraction of T̄, after the last taken
  /// one: the cost no longer grows with the sending rate (0.005: every 30 ms of a 6 s motion).
  double spacing = 0.005;
  double prior_floor = 0.05;  ///< As TimeModulationSettings::prior_floor.
  /// The log-likelihood is multiplied by this (1: the exact likelihood). A few demonstrations'
  /// covariance leaves consecutive samples far from independent, so the exact likelihood is
  /// overconfident. 0.1 was chosen on the iCub demo's default trials and LASA's leave-one-out
  /// Table 2 folds; LASA's Table 1 and put-aside-box's folds want less (docs/evaluation.md).
  /// On a complete motion the estimate leans long at its very end. Candidates shorter than the
  /// motion so far lose their likelihood at once (the samples past their end sit at phase 1),
  /// so the objective at the three grid points around the best is far from a parabola, and the
  /// parabola's vertex lands up to half a grid step (6 % at the default grid) towards the longer
  /// neighbour. A synthetic 2.6 s motion observed to its end gives 2.90 s, while the likelihood
  /// itself peaks at 2.6 s; observed to 80 %, 2.60 s. The predictive score does not lean so
  /// (2.57 s and 2.53 s).
  double tempering = 0.1;
  /// 0: the score of a candidate is the marginal likelihood above. > 0: it is the accuracy of
  /// the candidate's predictions this far ahead, as a fraction of T̄ (the predictive score of
  /// MarginalAlphaEstimator); `tempering` then weighs that score instead.
  double horizon = 0;

  /// The predictive score, the library's default duration estimate after the decision
  /// (PredictorSettings::marginal_timing): 9 candidates, each sample predicted 0.1 T̄ ahead,
  /// tempering 2. Horizon, tempering and grid were chosen on the leave-one-out folds of LASA and
  /// put-aside-box (docs/evaluation.md).
  [[nodiscard]] static MarginalTimingSettings predictive() noexcept {
    MarginalTimingSettings s;
    s.grid = 9;
    s.horizon = 0.1;
    s.tempering = 2.0;
    return s;
  }
};

/// A duration estimate from the ProMP's own likelihood: for each candidate T on a fixed grid
/// around T̄, a conditioner folds the observations at phase t / T, and the estimate maximises
/// log p(y | T) + log p(T), the marginal likelihood of the observations under the task's ProMP
/// (ProMPConditioner::log_marginal()) plus the log-normal prior of ContinuousAlphaEstimator.
///
/// Unlike the fit to the prior mean, the likelihood knows the demonstrated covariance: a
/// motion that is larger than the mean, or offset from it, is explained by the weights, not
/// by a longer or shorter duration, and the information of each phase is weighed by how much
/// the demonstrations agree there. The cost is `grid` conditioner updates per folded sample
/// (MarginalTimingSettings::spacing thins the stream) and `grid` refreshes per estimate().
/// Samples less than the spacing after the last accepted one are skipped, late ones included.
///
/// With MarginalTimingSettings::horizon H > 0 (MarginalTimingSettings::predictive()) the score
/// is instead how well each candidate would have predicted the motion H · T̄ ahead, as the
/// predictor anticipates: every accepted sample y(t) is first predicted from the samples folded
/// so far, anchored at the newest of them, ŷ = y(t_a) + μ_T(t / T) − μ_T(t_a / T) with μ_T the
/// candidate's posterior mean, and only folded once it is H · T̄ old. The estimate maximises
///     − ½ · tempering · N_eff · ē(T) + log p(T),
/// with ē(T) the mean over the predicted samples of Σ_n (ŷ_n − y_n)² / (N v̄_n), v̄_n each
/// signal's prior variance averaged over the phase and N_eff TaskSet::effective_signals. The
/// fit to the prior mean asks which duration makes the motion so far look like the mean; this
/// asks which duration would have anticipated it best, which is what the duration is for.
/// It needs spacing > 0: the samples waiting to be folded are kept in a buffer of
/// ⌈H / spacing⌉ + 2 samples (if it is full, the oldest is folded early).
/// Preallocated per task at construction; everything after is noexcept and allocation-free.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class MarginalAlphaEstimator {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;
  using Estimate = DurationEstimate<Scalar>;

  /// The largest grid MarginalTimingSettings may ask for (one conditioner per candidate and task)
  /// and the most samples the predictive score may hold back (horizon / spacing).
  static constexpr int max_grid = 1000;
  static constexpr long max_pending = 1000000;

  /// Throws Error for settings out of range, before anything is allocated.
  [[nodiscard]] static MarginalTimingSettings checked(MarginalTimingSettings settings) {
    detail::check_duration_grid("MarginalAlphaEstimator", settings.grid, max_grid, settings.min_factor, settings.max_factor);
    if (!(settings.spacing >= 0) || !(settings.prior_floor > 0) || !(settings.tempering > 0) ||
        !std::isfinite(settings.spacing) || !std::isfinite(settings.prior_floor) || !std::isfinite(settings.tempering))
      throw Error("MarginalAlphaEstimator: need spacing >= 0, prior_floor > 0 and tempering > 0, all finite");
    if (!(settings.horizon >= 0 && settings.horizon <= 1) || (settings.horizon > 0 && !(settings.spacing > 0)))
      throw Error("MarginalAlphaEstimator: need a horizon in [0, 1] (a fraction of the mean duration), and spacing > 0 "
                  "with a horizon (got " + std::to_string(settings.horizon) + ")");
    if (settings.horizon > 0 && !(settings.horizon / settings.spacing <= double(max_pending)))
      throw Error("MarginalAlphaEstimator: horizon / spacing would hold more than " + std::to_string(max_pending) +
                  " samples back (horizon " + std::to_string(settings.horizon) + ", spacing " +
                  std::to_string(settings.spacing) + ")");
    return settings;
  }

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  MarginalAlphaEstimator(const Tasks&&, MarginalTimingSettings = {}) = delete;
  MarginalAlphaEstimator(const Tasks& tasks, MarginalTimingSettings settings = {})
      : tasks_(&tasks), s_(checked(settings)), objective_(std::size_t(s_.grid)) {
    conditioners_.reserve(std::size_t(tasks.tasks() * settings.grid));
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k)
      for (int g = 0; g < settings.grid; ++g) conditioners_.emplace_back(tasks.model(k));
    const Eigen::Index n = tasks.signals();
    if (predictive()) {
      const auto capacity = Eigen::Index(std::ceil(settings.horizon / settings.spacing)) + 2;
      pending_time_.resize(capacity);
      pending_values_.resize(n, capacity);
      error_.assign(std::size_t(settings.grid), Scalar(0));
    }
    anchor_.resize(n);
    at_t_.resize(n);
    at_anchor_.resize(n);
    static_cast<void>(set_task(0));
  }

  /// Selects the task; the evidence restarts.
  [[nodiscard]] Status set_task(Eigen::Index k) noexcept {
    if (k < 0 || k >= tasks_->tasks()) return Status::invalid_input;
    task_ = k;
    mean_ = tasks_->model(k).mean_duration_s();
    prior_sigma_ = detail::log_duration_prior_sigma<Scalar>(tasks_->model(k), s_.prior_floor);
    reset();
    return Status::ok;
  }
  void reset() noexcept {
    for (int g = 0; g < s_.grid; ++g) conditioner(g).reset();
    folded_ = accepted_ = predicted_ = 0;
    pending_begin_ = pending_size_ = 0;
    std::fill(error_.begin(), error_.end(), Scalar(0));
    last_ = 0;
  }
  /// Takes the observation y at `t_s` seconds since the motion start, unless it is less than the
  /// spacing after the last accepted one (then ok, skipped): with the likelihood it is folded
  /// into every candidate; with a horizon it is predicted by every candidate, then kept until it
  /// is horizon · T̄ old and folded. invalid_input for a wrong size or a non-finite value.
  [[nodiscard]] Status observe(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    if (y.size() != tasks_->signals() || !std::isfinite(t_s) || !y.allFinite()) return Status::invalid_input;
    if (accepted_ > 0 && t_s < last_ + Scalar(s_.spacing) * mean_) return Status::ok;
    last_ = t_s;
    ++accepted_;
    if (!predictive()) return fold(t_s, y);
    if (folded_ > 0) {
      const auto inv_var = tasks_->inverse_mean_variance(task_);
      for (int g = 0; g < s_.grid; ++g) {
        const Scalar T = candidate(g);
        if (const Status st = conditioner(g).mean_at(ProMP<Scalar, Bases>::phase(t_s, T), at_t_); is_error(st)) return st;
        if (const Status st = conditioner(g).mean_at(ProMP<Scalar, Bases>::phase(anchor_time_, T), at_anchor_); is_error(st))
          return st;
        error_[std::size_t(g)] += ((anchor_ + at_t_ - at_anchor_ - y).array().square() * inv_var.array()).sum();
      }
      ++predicted_;
    }
    const Eigen::Index capacity = pending_time_.size();
    if (pending_size_ == capacity)
      if (const Status st = fold_pending(); is_error(st)) return st;
    const Eigen::Index slot = (pending_begin_ + pending_size_) % capacity;
    pending_time_(slot) = t_s;
    pending_values_.col(slot) = y;
    ++pending_size_;
    while (pending_size_ > 0 && pending_time_(pending_begin_) <= t_s - Scalar(s_.horizon) * mean_)
      if (const Status st = fold_pending(); is_error(st)) return st;
    return Status::ok;
  }
  /// Number of samples folded into the candidates since the last reset().
  [[nodiscard]] long folded() const noexcept { return folded_; }
  /// Number of samples taken (not skipped by the spacing) since the last reset().
  [[nodiscard]] long accepted() const noexcept { return accepted_; }
  /// Whether the score has any evidence yet: a folded sample (likelihood) or a predicted one
  /// (horizon); before that, estimate() is the prior's.
  [[nodiscard]] bool informed() const noexcept { return predictive() ? predicted_ > 0 : folded_ > 0; }

  /// The estimate and its uncertainty (as ContinuousAlphaEstimator::estimate()).
  [[nodiscard]] Estimate estimate() const noexcept {
    if (!informed()) return {mean_, prior_sigma_};
    // −½ N_eff ē: the mean normalised squared prediction error, counted as N_eff signals.
    const Scalar per_error = -Scalar(0.5) * tasks_->effective_signals(task_) /
                             (Scalar(std::max<long>(1, predicted_)) * Scalar(tasks_->signals()));
    int best = -1;
    for (int g = 0; g < s_.grid; ++g) {
      const Scalar lf = std::log(candidate(g) / mean_) / prior_sigma_;
      const Scalar score = predictive() ? per_error * error_[std::size_t(g)] : conditioner(g).log_marginal();
      objective_[std::size_t(g)] = Scalar(s_.tempering) * score - Scalar(0.5) * lf * lf;
      if (std::isfinite(objective_[std::size_t(g)]) && (best < 0 || objective_[std::size_t(g)] > objective_[std::size_t(best)]))
        best = g;
    }
    if (best < 0) return {mean_, prior_sigma_};  // no candidate is numerically valid
    if (best == 0 || best == s_.grid - 1) return {candidate(best), prior_sigma_};
    const auto [f, sigma] = detail::refine_log_duration(objective_[std::size_t(best - 1)], objective_[std::size_t(best)],
                                                        objective_[std::size_t(best + 1)], step(), prior_sigma_);
    return {candidate(best) * f, sigma};
  }
  [[nodiscard]] Scalar duration_s() const noexcept { return estimate().duration_s; }
  [[nodiscard]] Scalar alpha() const noexcept { return mean_ / duration_s(); }
  [[nodiscard]] Scalar log_duration_sigma() const noexcept { return estimate().log_sigma; }
  [[nodiscard]] Eigen::Index task() const noexcept { return task_; }
  [[nodiscard]] const MarginalTimingSettings& settings() const noexcept { return s_; }

 private:
  [[nodiscard]] bool predictive() const noexcept { return s_.horizon > 0; }
  /// Folds y at t_s into every candidate; it becomes the anchor of the predictions.
  [[nodiscard]] Status fold(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    for (int g = 0; g < s_.grid; ++g) {
      const Status st = conditioner(g).observe(ProMP<Scalar, Bases>::phase(t_s, candidate(g)), y);
      if (is_error(st)) return st;
    }
    anchor_time_ = t_s;
    anchor_ = y;
    ++folded_;
    return Status::ok;
  }
  /// Folds the oldest pending sample.
  [[nodiscard]] Status fold_pending() noexcept {
    const Eigen::Index i = pending_begin_;
    pending_begin_ = (pending_begin_ + 1) % pending_time_.size();
    --pending_size_;
    return fold(pending_time_(i), pending_values_.col(i));
  }
  [[nodiscard]] Scalar step() const noexcept { return std::log(Scalar(s_.max_factor / s_.min_factor)) / Scalar(s_.grid - 1); }
  [[nodiscard]] Scalar candidate(int g) const noexcept { return mean_ * Scalar(s_.min_factor) * std::exp(Scalar(g) * step()); }
  [[nodiscard]] ProMPConditioner<Scalar, Bases>& conditioner(int g) noexcept {
    return conditioners_[std::size_t(task_ * s_.grid + g)];
  }
  [[nodiscard]] const ProMPConditioner<Scalar, Bases>& conditioner(int g) const noexcept {
    return conditioners_[std::size_t(task_ * s_.grid + g)];
  }

  const Tasks* tasks_;
  MarginalTimingSettings s_;
  std::vector<ProMPConditioner<Scalar, Bases>> conditioners_;  // task-major, grid per task
  mutable std::vector<Scalar> objective_;
  std::vector<Scalar> error_;                        // per candidate: Σ normalised squared prediction errors
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> pending_time_;  // ring buffer of samples not yet folded
  Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic> pending_values_;
  Vector anchor_, at_t_, at_anchor_;
  Eigen::Index task_ = 0, pending_begin_ = 0, pending_size_ = 0;
  long folded_ = 0, accepted_ = 0, predicted_ = 0;
  Scalar mean_ = 1, prior_sigma_ = 0.1, last_ = 0, anchor_time_ = 0;
};

/// The mean over the duration posterior of a prediction that depends on the duration: a 3-point
/// Gauss–Hermite rule in log T around `duration` with σ = `log_sigma` (nodes log T̂ and
/// log T̂ ± √3 σ, weights 2/3, 1/6, 1/6); σ ≤ 0 gives the prediction at `duration` alone.
/// `at(T, v)` writes the prediction for duration T into v and returns a Status; `scratch` has
/// the size of `out`. Returns false when a query fails. Allocation-free.
template <typename Scalar, typename At, typename Out, typename Scratch>
[[nodiscard]] bool duration_averaged(At&& at, Scalar duration, Scalar log_sigma, Out& out, Scratch& scratch) noexcept {
  if (!is_success(at(duration, out))) return false;
  if (!(log_sigma > Scalar(0))) return true;
  const Scalar spread = std::exp(std::sqrt(Scalar(3)) * log_sigma);
  out *= Scalar(2) / Scalar(3);
  for (const Scalar f : {spread, Scalar(1) / spread}) {
    if (!is_success(at(duration * f, scratch))) return false;
    out += scratch / Scalar(6);
  }
  return true;
}

}  // namespace prescient

static_assert(prescient::UncertainPhaseEstimator<prescient::DiscreteAlphaEstimator<double>>);
static_assert(prescient::UncertainPhaseEstimator<prescient::ContinuousAlphaEstimator<double>>);
static_assert(prescient::UncertainPhaseEstimator<prescient::MarginalAlphaEstimator<double>>);
static_assert(prescient::UncertainPhaseEstimator<prescient::MarginalAlphaEstimator<double, 20>>);
