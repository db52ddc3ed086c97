// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Motion onset detection and task recognition among K learned tasks (Eq. (9)).
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace prescient {

/// Detects the start of a motion from the received stream: the speed ‖Δy/Δt‖ of the watched
/// signals exceeds `speed_threshold` for `confirm_samples` consecutive samples, or for a run of
/// samples that spans at least `confirm_samples` sending periods. The period is the smallest
/// interval seen between consecutive samples. The second rule matters behind a jittery
/// channel: the newest sample then often jumps ahead by many periods (the packets in between
/// arrive later, out of order), and the speed over such a gap is the mean speed over it. One
/// sample after a gap can therefore confirm the onset. At the iCub demo's 0.75 s ± 0.3 s,
/// waiting for 3 newest samples confirmed it about 0.15 s later. The onset time
/// is back-dated to the last sample at which the speed was below a quarter of the threshold
/// (or the first sample), so a late trigger does not shift the phase of the whole motion.
template <typename Scalar = double>
class MotionOnsetDetector {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  /// @param speed_threshold signal units per second (see from_tasks() for a data-scaled value).
  MotionOnsetDetector(Eigen::Index signals, Scalar speed_threshold, int confirm_samples = 3)
      : previous_(signals), threshold_(speed_threshold), confirm_(confirm_samples) {
    if (signals < 1) throw Error("MotionOnsetDetector: no signals");
    if (!(speed_threshold > 0) || !std::isfinite(speed_threshold))
      throw Error("MotionOnsetDetector: speed threshold must be positive and finite");
    if (confirm_samples < 1) throw Error("MotionOnsetDetector: confirm_samples must be >= 1");
  }

  /// A threshold of `fraction` × the typical peak speed of the demonstrated motions (the mean over
  /// tasks of the peak speed of the prior mean at the mean duration).
  template <int Bases>
  [[nodiscard]] static Scalar typical_peak_speed(const TaskSet<Scalar, Bases>& tasks) {
    Scalar sum = 0;
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
      const auto& m = tasks.model(k);
      Scalar peak = 0;
      auto prev = m.mean_at(Scalar(0));
      for (int g = 1; g <= 200; ++g) {
        const auto cur = m.mean_at(Scalar(g) / 200);
        peak = std::max(peak, Scalar((cur - prev).norm() * 200 / m.mean_duration_s()));
        prev = cur;
      }
      sum += peak;
    }
    return sum / Scalar(tasks.tasks());
  }

  /// Waits for the next motion. The sending period learned so far is kept: it belongs to the
  /// stream, not to the motion.
  void reset() noexcept {
    started_ = has_previous_ = false;
    run_ = 0;
  }

  /// Feeds one received sample; returns ok once the onset is detected (then onset_time_s() is
  /// valid), warming_up before, invalid_input for bad samples or time going backwards.
  [[nodiscard]] Status observe(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    if (y.size() != previous_.size() || !std::isfinite(t_s)) return Status::invalid_input;
    for (Eigen::Index i = 0; i < y.size(); ++i)
      if (!std::isfinite(y(i))) return Status::invalid_input;
    if (started_) return Status::ok;
    if (!has_previous_) {
      previous_ = y;
      previous_t_ = still_t_ = t_s;
      has_previous_ = true;
      return Status::warming_up;
    }
    if (!(t_s > previous_t_)) return Status::invalid_input;
    const Scalar dt = t_s - previous_t_;
    const Scalar speed = (y - previous_).norm() / dt;
    period_ = std::min(period_, dt);
    if (speed < threshold_ / 4) still_t_ = t_s;
    if (speed > threshold_) {
      if (run_ == 0) run_start_t_ = previous_t_;
      ++run_;
    } else {
      run_ = 0;
    }
    previous_ = y;
    previous_t_ = t_s;
    // The span test allows for rounding in the time stamps (a run of exactly confirm_ periods).
    if (run_ >= confirm_ || (run_ > 0 && t_s - run_start_t_ >= Scalar(confirm_) * period_ * Scalar(0.999))) {
      started_ = true;
      onset_t_ = still_t_;
      return Status::ok;
    }
    return Status::warming_up;
  }

  /// Moves the onset of a started motion to t_s, e.g. re-dated from samples that arrived late
  /// (PrescientPredictor does this). Returns invalid_input before the onset or for a non-finite
  /// t_s.
  [[nodiscard]] Status redate(Scalar t_s) noexcept {
    if (!started_ || !std::isfinite(t_s)) return Status::invalid_input;
    onset_t_ = t_s;
    return Status::ok;
  }
  [[nodiscard]] bool started() const noexcept { return started_; }
  /// The motion start t₀ (Eq. (15)), valid once started().
  [[nodiscard]] Scalar onset_time_s() const noexcept { return onset_t_; }
  [[nodiscard]] Scalar threshold() const noexcept { return threshold_; }

 private:
  Vector previous_;
  Scalar threshold_, previous_t_ = 0, still_t_ = 0, onset_t_ = 0, run_start_t_ = 0;
  Scalar period_ = std::numeric_limits<Scalar>::infinity();  ///< Smallest sample interval seen.
  int confirm_, run_ = 0;
  bool started_ = false, has_previous_ = false;
};

/// Settings of TaskRecognizer. The defaults are used unchanged for every dataset.
struct RecognitionSettings {
  /// How hypotheses are ranked: the paper's L1 distance (Eq. (9)) or the Gaussian likelihood.
  enum class Score { distance, likelihood };
  Score score = Score::distance;
  /// Each task is tried at durations f · T̄ for `duration_steps` factors f, log-spaced in
  /// [min_duration_factor, max_duration_factor] (Eq. (9) with time modulation). 1 step: T̄ only.
  double min_duration_factor = 0.7;
  double max_duration_factor = 1.4;
  int duration_steps = 15;
  double min_time_s = 0.15;       ///< No decision before this much motion has been observed.
  double decision_time_s = 1.0;   ///< Decide at this time at the latest (the paper: about 1 s).
  /// Early decision (before decision_time_s), distance score: the best task's lead over the
  /// second, in demonstrated standard deviations per observed value,
  /// (W₂ − W₁) / (observations · N) with W = Σ |y − μ| / σ, is at least early_margin. The
  /// default asks for a clear lead: until the decision the predictor's soft anticipation already
  /// predicts from the mixture of the tasks, so a sure decision is worth more than an early one
  /// (LASA Table 2 ratio at 0.75 s, seeds 1 / 2 / 3: 0.450 / 0.413 / 0.437 with 0.25, 0.423 /
  /// 0.389 / 0.390 with 1.0).
  /// Likelihood score: the best task's posterior probability is at least early_probability
  /// (above 1, e.g. infinity: no early decision).
  double early_margin = 1.0;
  double early_probability = 0.99;
  /// Likelihood tempering for the posterior probabilities (observations are autocorrelated, so
  /// the raw likelihood is overconfident): each observation counts `temperature` times.
  double temperature = 0.05;
  /// "Unknown": the best hypothesis' mean squared normalised residual above this value means the
  /// observations are outside what was demonstrated.
  double unknown_threshold = 25.0;
};

/// Outcome of recognition.
struct Recognition {
  Status status = Status::warming_up;  ///< warming_up (undecided), ok (decided) or unknown_task.
  Eigen::Index task = -1;              ///< Best task so far (decided when status is ok).
  double probability = 0;              ///< Tempered posterior probability of `task`.
  double margin = 0;                   ///< Lead over the second task (see RecognitionSettings).
  double duration_s = 0;               ///< Duration of the best hypothesis.
  double normalised_residual = 0;      ///< Mean squared normalised residual of the best hypothesis.
};

/// Task recognition among the K tasks of a TaskSet (Eq. (9)), jointly over a small grid of
/// durations, from the observations after the motion onset. Keeps scoring after the decision so
/// that a caller can check the decision still holds. Allocation-free after construction.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
class TaskRecognizer {
 public:
  using Tasks = TaskSet<Scalar, Bases>;
  using Vector = typename Tasks::Vector;

  /// The most duration steps RecognitionSettings may ask for (each task keeps one hypothesis per
  /// step).
  static constexpr int max_duration_steps = 10000;

  /// Throws Error for settings out of range, before anything is allocated.
  [[nodiscard]] static RecognitionSettings checked(RecognitionSettings settings) {
    if (settings.duration_steps < 1 || settings.duration_steps > max_duration_steps ||
        !(settings.min_duration_factor > 0) || !(settings.max_duration_factor >= settings.min_duration_factor) ||
        !std::isfinite(settings.max_duration_factor))
      throw Error("TaskRecognizer: need 1 <= duration_steps <= " + std::to_string(max_duration_steps) +
                  " and 0 < min_duration_factor <= max_duration_factor, finite (got " +
                  std::to_string(settings.duration_steps) + ", " + std::to_string(settings.min_duration_factor) + ", " +
                  std::to_string(settings.max_duration_factor) + ")");
    if (!(settings.decision_time_s >= settings.min_time_s) || !(settings.min_time_s >= 0) ||
        !std::isfinite(settings.min_time_s))
      throw Error("TaskRecognizer: need 0 <= min_time_s <= decision_time_s, min_time_s finite");
    if (!(settings.temperature > 0) || !std::isfinite(settings.temperature))
      throw Error("TaskRecognizer: temperature must be finite and > 0");
    // Infinity has a meaning for these three (no early decision; nothing is unknown), NaN none.
    if (!(settings.early_margin >= 0))
      throw Error("TaskRecognizer: early_margin must be >= 0 (infinity: no early decision), got " +
                  std::to_string(settings.early_margin));
    if (!(settings.early_probability >= 0))
      throw Error("TaskRecognizer: early_probability must be >= 0 (above 1: no early decision), got " +
                  std::to_string(settings.early_probability));
    if (!(settings.unknown_threshold > 0))
      throw Error("TaskRecognizer: unknown_threshold must be > 0 (infinity: no task is unknown), got " +
                  std::to_string(settings.unknown_threshold));
    return settings;
  }

  /// Keeps a pointer to its argument: a temporary, which would dangle, does not compile.
  TaskRecognizer(const Tasks&&, RecognitionSettings = {}) = delete;
  TaskRecognizer(const Tasks& tasks, RecognitionSettings settings = {})
      : tasks_(&tasks),
        s_(checked(settings)),
        scores_(tasks, std::size_t(tasks.tasks()) * std::size_t(s_.duration_steps)),
        best_loglik_(std::size_t(tasks.tasks())),
        excluded_(std::size_t(tasks.tasks()), false) {
    std::size_t h = 0;
    for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
      for (int g = 0; g < settings.duration_steps; ++g) {
        const double f = settings.duration_steps == 1
                             ? 1.0
                             : settings.min_duration_factor *
                                   std::pow(settings.max_duration_factor / settings.min_duration_factor,
                                            double(g) / double(settings.duration_steps - 1));
        static_cast<void>(scores_.set(h++, k, Scalar(f) * tasks.model(k).mean_duration_s()));
      }
    }
    reset();
  }

  void reset() noexcept {
    scores_.reset();
    elapsed_ = 0;
    decided_ = false;
    result_ = {};
    std::fill(excluded_.begin(), excluded_.end(), false);
  }

  /// Rules task k out for this motion and reopens the decision among the remaining tasks, with
  /// every observation so far (after a wrong decision was detected). Returns invalid_input for
  /// a bad index; all tasks excluded makes every later outcome unknown_task.
  [[nodiscard]] Status exclude(Eigen::Index k) noexcept {
    if (k < 0 || k >= tasks_->tasks()) return Status::invalid_input;
    excluded_[std::size_t(k)] = true;
    decided_ = false;
    result_.task = -1;
    update();
    return Status::ok;
  }
  [[nodiscard]] bool excluded(Eigen::Index k) const noexcept { return excluded_[std::size_t(k)]; }

  /// Scores one observation taken `t_s` seconds after the motion onset.
  [[nodiscard]] Status observe(Scalar t_s, const Eigen::Ref<const Vector>& y) noexcept {
    const Status s = scores_.add(t_s, y);
    if (is_error(s)) return s;
    elapsed_ = std::max(elapsed_, t_s);
    update();
    return result_.status;
  }

  /// The current outcome. Once decided, the task stays fixed until reset(); the probabilities,
  /// margin and residual keep following the observations.
  [[nodiscard]] const Recognition& result() const noexcept { return result_; }
  /// Forces a decision now (for a fixed observation window such as the evaluation's 1 s cut).
  void decide_now() noexcept {
    decided_ = true;
    update();
  }
  [[nodiscard]] const HypothesisScores<Scalar, Bases>& scores() const noexcept { return scores_; }
  [[nodiscard]] const RecognitionSettings& settings() const noexcept { return s_; }

 private:
  void update() noexcept {
    if (scores_.observations() == 0) return;
    // Best hypothesis per task, by the chosen score; tempered likelihood for probabilities.
    std::size_t best_h = std::size_t(-1), second_task_h = std::size_t(-1);
    std::fill(best_loglik_.begin(), best_loglik_.end(), -std::numeric_limits<Scalar>::infinity());
    const auto better = [&](std::size_t a, std::size_t b) {
      if (b == std::size_t(-1)) return true;
      return s_.score == RecognitionSettings::Score::distance ? scores_.l1(a) < scores_.l1(b)
                                                              : scores_.loglik(a) > scores_.loglik(b);
    };
    for (std::size_t h = 0; h < scores_.size(); ++h) {
      const auto k = std::size_t(scores_.task(h));
      if (excluded_[k]) continue;
      best_loglik_[k] = std::max(best_loglik_[k], scores_.loglik(h));
      if (better(h, best_h)) best_h = h;
    }
    if (best_h == std::size_t(-1)) {  // every task excluded
      result_.task = -1;
      result_.status = Status::unknown_task;
      return;
    }
    const Eigen::Index best_task = decided_ && result_.task >= 0 ? result_.task : scores_.task(best_h);
    if (decided_ && result_.task >= 0) {  // keep following the decided task's best duration
      for (std::size_t h = 0; h < scores_.size(); ++h)
        if (scores_.task(h) == best_task && (scores_.task(best_h) != best_task || better(h, best_h))) best_h = h;
    }
    for (std::size_t h = 0; h < scores_.size(); ++h)
      if (scores_.task(h) != best_task && !excluded_[std::size_t(scores_.task(h))] && better(h, second_task_h))
        second_task_h = h;
    // Tempered posterior over tasks (uniform prior).
    Scalar mx = -std::numeric_limits<Scalar>::infinity();
    for (auto v : best_loglik_) mx = std::max(mx, v);
    Scalar z = 0;
    for (auto v : best_loglik_)
      if (std::isfinite(v)) z += std::exp(Scalar(s_.temperature) * (v - mx));
    const Scalar p = std::exp(Scalar(s_.temperature) * (best_loglik_[std::size_t(best_task)] - mx)) / z;
    Scalar margin = 0;
    if (second_task_h != std::size_t(-1)) {
      margin = s_.score == RecognitionSettings::Score::distance
                   ? (scores_.whitened_l1(second_task_h) - scores_.whitened_l1(best_h)) /
                         Scalar(scores_.observations() * tasks_->signals())
                   : p;
    } else {
      margin = std::numeric_limits<Scalar>::infinity();
    }
    result_.task = best_task;
    result_.probability = double(p);
    result_.margin = double(margin);
    result_.duration_s = double(scores_.duration_s(best_h));
    result_.normalised_residual = double(scores_.mean_normalised_sq(best_h));
    if (!decided_ && elapsed_ >= Scalar(s_.min_time_s)) {
      const bool confident = s_.score == RecognitionSettings::Score::distance ? margin >= Scalar(s_.early_margin)
                                                                              : p >= Scalar(s_.early_probability);
      const bool outside = result_.normalised_residual > s_.unknown_threshold;  // no task explains it
      if (confident || outside || elapsed_ >= Scalar(s_.decision_time_s)) decided_ = true;
    }
    if (!decided_) {
      result_.status = Status::warming_up;
    } else {
      result_.status = result_.normalised_residual > s_.unknown_threshold ? Status::unknown_task : Status::ok;
    }
  }

  const Tasks* tasks_;
  RecognitionSettings s_;
  HypothesisScores<Scalar, Bases> scores_;
  std::vector<Scalar> best_loglik_;
  std::vector<bool> excluded_;
  Scalar elapsed_ = 0;
  bool decided_ = false;
  Recognition result_;
};

}  // namespace prescient

static_assert(prescient::RedatableOnsetDetector<prescient::MotionOnsetDetector<double>>);
static_assert(prescient::ExcludingClassifier<prescient::TaskRecognizer<double>>);
static_assert(prescient::ScoredClassifier<prescient::TaskRecognizer<double>>);
static_assert(prescient::ExcludingClassifier<prescient::TaskRecognizer<double, 20>>);
static_assert(prescient::ScoredClassifier<prescient::TaskRecognizer<double, 20>>);
