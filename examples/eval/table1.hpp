// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The Table 1 protocol of prescient-eval: prediction error after observing the first
/// 1 s, 1/4 and 1/2 of each held-out demonstration (see docs/evaluation.md).
#pragma once

#include <prescient/prescient.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

namespace prescient::eval {

/// Everything the evaluation uses; defaults are the library defaults.
struct Settings {
  LearningSettings learning;
  /// The predictor's settings, the library defaults. table1 takes from them what it uses:
  /// recognition, the duration estimate (timing; with grid_timing marginal_timing, by default its
  /// predictive score), and the prediction of the rest as the predictor anticipates it
  /// (anchor, duration_averaging, prediction_shrinkage, continuation_weight and continuation,
  /// velocity_horizon_s and velocity_window_s, offset_fade, sample_spacing); table2 streams
  /// through a PrescientPredictor with them.
  PredictorSettings predictor;
  /// The paper's method for comparison: independent per-signal ProMPs, recognition by Eq. (9)
  /// at the mean duration only, time modulation by Eq. (10) among the demonstrated α and the
  /// posterior mean at T̂ (PredictorSettings::paper(); table2: PaperPredictorParts).
  bool paper = false;

  [[nodiscard]] static Settings paper_method() {
    Settings s;
    s.paper = true;
    s.predictor = PredictorSettings::paper();
    s.learning.coupling = Coupling::per_signal;
    s.learning.phase_sigma = 0.0;
    s.learning.amplitude_sigma = 0.0;
    // The paper's Eq. (8) has no floor; this one only keeps Σ_w invertible, at the values the
    // method's reference figures (docs/evaluation.md) were measured with.
    s.learning.floor_relative = 1e-2;
    s.learning.floor_range = 1e-2;
    s.learning.noise_range = 1e-3;
    return s;
  }
};

/// Index of the training task a test task is scored against; throws if there is none.
inline Eigen::Index training_index(const TaskSet<double>& tasks, const std::string& name) {
  for (Eigen::Index k = 0; k < tasks.tasks(); ++k)
    if (tasks.name(k) == name) return k;
  throw Error("test task '" + name + "' is not among the training tasks");
}

/// `predict(t_since_start, out)` at every sample [from, end) of a demo, one row per sample.
template <typename F>
Eigen::MatrixXd predictions_after(const Demonstration& d, Eigen::Index from, F&& predict) {
  Eigen::MatrixXd rows(std::max<Eigen::Index>(0, d.samples() - from), d.signals());
  Eigen::VectorXd out(d.signals());
  for (Eigen::Index k = from; k < d.samples(); ++k) {
    predict(d.time_s(k) - d.time_s(0), out);
    rows.row(k - from) = out.transpose();
  }
  return rows;
}

/// RMS over the samples [from, end) of a demo, per signal, then averaged over signals, of the
/// difference between the demo and `predicted` (predictions_after()); 0 if there is none.
/// `rms` itself; throws Error naming `d` if it is not finite. NaN marks a cut that is not scored
/// (table1's trials), so a figure that overflowed must not pass for one.
inline double finite_rms(double rms, const Demonstration& d) {
  if (!std::isfinite(rms))
    throw Error(d.source + ": an RMS error is not finite (values beyond largest_value()? check_demonstration() tells)");
  return rms;
}

inline double rms_of(const Demonstration& d, Eigen::Index from, const Eigen::MatrixXd& predicted) {
  if (from >= d.samples()) return 0.0;
  Eigen::ArrayXd sq = Eigen::ArrayXd::Zero(d.signals());
  for (Eigen::Index k = from; k < d.samples(); ++k) sq += (predicted.row(k - from) - d.values.row(k)).array().square().transpose();
  return finite_rms((sq / double(d.samples() - from)).sqrt().mean(), d);
}

/// rms_of() the predictions `predict(t_since_start, out)`.
template <typename F>
double rms_after(const Demonstration& d, Eigen::Index from, F&& predict) {
  return rms_of(d, from, predictions_after(d, from, std::forward<F>(predict)));
}

/// The file name stem of a demo in the files `--predictions` writes: its CSV file's stem, or
/// `demo<index>` (1-based) for a demo that has none.
inline std::string demo_stem(const Demonstration& d, std::size_t index) {
  const std::string stem = std::filesystem::path(d.source).stem().string();
  return stem.empty() ? "demo" + std::to_string(index + 1) : stem;
}

/// Creates `dir` and its parents if needed; throws Error if that fails or `dir` is a file.
inline void make_folder(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw Error("--predictions: cannot create the folder " + dir.string() + (ec ? ": " + ec.message() : ""));
}

/// Writes a CSV file with the header `t,<columns>...` and the rows `row(k, values)` for k in
/// [from, to): `row` fills `values` (one entry per column) and returns the row's time. Numbers
/// are written as the shortest text that reads back to the same double, so the file reproduces
/// the figures computed from them. Throws Error if the file cannot be written.
template <typename Row>
void write_csv(const std::filesystem::path& file, const std::vector<std::string>& columns, Eigen::Index from,
               Eigen::Index to, Row&& row) {
  std::FILE* f = std::fopen(file.string().c_str(), "w");
  if (!f) throw Error("--predictions: cannot write " + file.string());
  bool ok = std::fputs("t", f) >= 0;
  for (const auto& c : columns) ok = ok && std::fprintf(f, ",%s", c.c_str()) >= 0;
  ok = ok && std::fputs("\n", f) >= 0;
  Eigen::VectorXd values(Eigen::Index(columns.size()));
  for (Eigen::Index k = from; ok && k < to; ++k) {
    const double t = row(k, values);
    ok = std::fputs(detail::format_double(t).c_str(), f) >= 0;
    for (Eigen::Index i = 0; ok && i < values.size(); ++i)
      ok = std::fprintf(f, ",%s", detail::format_double(values(i)).c_str()) >= 0;
    ok = ok && std::fputs("\n", f) >= 0;
  }
  if (std::fclose(f) != 0 || !ok) throw Error("--predictions: cannot write " + file.string());
}

/// Writes the prediction of the rest after a cut (`--predictions`): `t` (seconds since the demo's
/// first sample), the demo's signals and `<signal>_predicted` (the rows of `predicted`, from
/// predictions_after()), at every sample from `from` on. These are the samples and the values
/// the cut's RMS error is computed from.
inline void write_rest(const std::filesystem::path& file, const Demonstration& d, Eigen::Index from,
                       const Eigen::MatrixXd& predicted) {
  std::vector<std::string> columns = d.names;
  for (const auto& n : d.names) columns.push_back(n + "_predicted");
  const Eigen::Index n = d.signals();
  write_csv(file, columns, from, d.samples(), [&](Eigen::Index k, Eigen::VectorXd& values) {
    values.head(n) = d.values.row(k).transpose();
    values.tail(n) = predicted.row(k - from).transpose();
    return d.time_s(k) - d.time_s(0);
  });
}

/// A cut's error is NaN in a trial whose demo has no sample after that cut (a demo shorter than
/// 1 s has none after the recognition cut): the cut is not scored there, and the means leave it
/// out (Table1::scored counts the trials that score each cut).
struct Table1Trial {
  std::string task, demo;
  double no_obs = 0, recognition = 0, quarter = 0, half = 0;
  Eigen::Index recognised_task = -1;
  bool recognised = false;
};

struct Table1 {
  double no_obs = 0, recognition = 0, quarter = 0, half = 0;  ///< a cut no trial scores: NaN
  int recognised = 0, trials = 0;
  int scored[3] = {0, 0, 0};  ///< trials scoring the recognition, 1/4 and 1/2 cuts
  std::vector<Table1Trial> per_trial;
};

/// Recognises, time-modulates and conditions on the samples before `cut` (index), then returns
/// the RMS error of the prediction of the remaining samples; `task_out` gets the recognised task.
/// `continued` (the continuation of the task set's demonstrations, nullptr without it) is reset
/// and fed the samples before the cut. A non-empty `write_to` gets the prediction (write_rest()).
inline double predict_after_cut(const TaskSet<double>& tasks, const Settings& s, const Demonstration& d, Eigen::Index cut,
                                Eigen::Index& task_out, DemonstrationContinuation<double>* continued,
                                const std::filesystem::path& write_to = {}) {
  // Table 1 recognises from every sample before the cut: no early decision.
  RecognitionSettings rs = s.predictor.recognition;
  rs.early_margin = std::numeric_limits<double>::infinity();
  rs.early_probability = std::numeric_limits<double>::infinity();
  TaskRecognizer<double> recognizer(tasks, rs);
  Eigen::VectorXd y(d.signals());
  for (Eigen::Index k = 0; k < cut; ++k) {
    y = d.values.row(k).transpose();
    static_cast<void>(recognizer.observe(d.time_s(k) - d.time_s(0), y));
  }
  recognizer.decide_now();
  const Eigen::Index task = recognizer.result().task;
  task_out = task;
  // Any of the duration estimators, fed every sample before the cut.
  const auto fed = [&](auto&& timing) -> auto& {
    static_cast<void>(timing.set_task(task));
    for (Eigen::Index k = 0; k < cut; ++k) static_cast<void>(timing.observe(d.time_s(k) - d.time_s(0), d.values.row(k).transpose()));
    return timing;
  };
  double duration = 0, log_sigma = 0;
  if (s.paper) {
    duration = fed(DiscreteAlphaEstimator<double>(tasks)).duration_s();
  } else {  // as PrescientPredictor: σ is always the fit's, T̂ the grid's with grid_timing
    const auto e = fed(ContinuousAlphaEstimator<double>(tasks, s.predictor.timing)).estimate();
    duration = s.predictor.grid_timing ? fed(MarginalAlphaEstimator<double>(tasks, s.predictor.marginal_timing)).duration_s() : e.duration_s;
    log_sigma = e.log_sigma;
  }
  ProMPConditioner<double> rt(tasks.model(task));
  if (s.predictor.sample_spacing) {  // the mean sample interval before the cut, in phase
    const double interval = (d.time_s(cut - 1) - d.time_s(0)) / double(cut - 1);
    static_cast<void>(rt.set_sample_spacing(interval / duration));
  }
  for (Eigen::Index k = 0; k < cut; ++k) {
    y = d.values.row(k).transpose();
    if (rt.observe(ProMP<double>::phase(d.time_s(k) - d.time_s(0), duration), y) != Status::ok)
      throw Error(d.source + ": observation rejected");
  }
  // The posterior mean at time t, averaged over the duration posterior as PrescientPredictor does.
  Eigen::VectorXd other(d.signals());
  const auto mean_at = [&](double t, Eigen::VectorXd& out) {
    const auto at = [&](double duration_s, Eigen::VectorXd& v) {
      return rt.mean_at(ProMP<double>::phase(t, duration_s), s.predictor.prediction_shrinkage, v);
    };
    if (!duration_averaged(at, duration, s.predictor.duration_averaging ? log_sigma : 0.0, out, other)) throw Error("prediction failed");
  };
  // The continuation of the demonstrations, fed the samples before the cut.
  const bool continuing = continued && s.predictor.continuation_weight > 0;
  if (continuing) {
    static_cast<void>(continued->set_task(task));  // and reset
    for (Eigen::Index k = 0; k < cut; ++k)
      if (continued->observe(d.time_s(k) - d.time_s(0), d.values.row(k).transpose()) != Status::ok)
        throw Error(d.source + ": observation rejected by the continuation");
  }
  const auto displacement = [&](double t, Eigen::VectorXd& out) { static_cast<void>(continued->displacement_at(t, out)); };
  Eigen::VectorXd prior_mean(d.signals());
  const auto variance = [&](double t, Eigen::VectorXd& out) {
    tasks.prior_at(task, ProMP<double>::phase(t, duration), prior_mean, out);
  };
  const auto mean = [&](double t, Eigen::VectorXd& out) {
    mean_at(t, out);
    return true;
  };
  // The prediction composed as the predictor composes it (PredictionComposer): anchored at the last
  // sample before the cut, blended with the continuation, velocity-matched and faded.
  PredictionComposer<double> composer(d.signals(), {s.predictor.anchor, s.predictor.continuation_weight,
                                                    s.predictor.velocity_horizon_s, s.predictor.offset_fade});
  const double t_last = d.time_s(cut - 1) - d.time_s(0);
  composer.begin(t_last, d.values.row(cut - 1).transpose(), continuing, mean, displacement, variance);
  if (s.predictor.velocity_horizon_s > 0) {
    const Eigen::Index o = velocity_partner([&](Eigen::Index i) { return d.time_s(i); }, 0, cut - 2, d.time_s(cut - 1),
                                            s.predictor.velocity_window_s);
    if (o >= 0)
      static_cast<void>(composer.match_velocity(d.time_s(o) - d.time_s(0), d.time_s(cut - 1) - d.time_s(o),
                                                d.values.row(o).transpose(), mean, displacement));
  }
  const auto prediction = [&](double t, Eigen::VectorXd& out) {
    static_cast<void>(composer.at(t, mean, displacement, variance, out));
  };
  const Eigen::MatrixXd rest = predictions_after(d, cut, prediction);
  if (!write_to.empty()) write_rest(write_to, d, cut, rest);
  return rms_of(d, cut, rest);
}

/// `t` with its means and counts computed from its per-trial figures; each cut's mean is over
/// the trials that score it.
inline Table1 summarised(Table1 t) {
  t.no_obs = 0;
  t.recognised = 0;
  t.trials = int(t.per_trial.size());
  double sums[3] = {0, 0, 0};
  for (int c = 0; c < 3; ++c) t.scored[c] = 0;
  for (const auto& r : t.per_trial) {
    t.no_obs += r.no_obs;
    t.recognised += r.recognised;
    const double errs[3] = {r.recognition, r.quarter, r.half};
    for (int c = 0; c < 3; ++c)
      if (!std::isnan(errs[c])) {
        sums[c] += errs[c];
        ++t.scored[c];
      }
  }
  if (t.trials > 0) t.no_obs /= t.trials;
  double* means[3] = {&t.recognition, &t.quarter, &t.half};
  for (int c = 0; c < 3; ++c) *means[c] = t.scored[c] > 0 ? sums[c] / t.scored[c] : std::numeric_limits<double>::quiet_NaN();
  return t;
}

/// The names of the three cuts, as in the JSON and the files `--predictions` writes.
inline constexpr const char* cut_names[3] = {"recognition", "quarter", "half"};

/// The Table 1 protocol over every demonstration of `test` (task names must match `train`'s).
/// A non-empty `predictions` folder gets, for every trial and every cut it scores,
/// `<task>/<demo stem>.<cut>.csv` (write_rest(); the cut one of cut_names).
inline Table1 table1(const std::vector<Task>& train, const std::vector<Task>& test, const Settings& s,
                     const std::filesystem::path& predictions = {}) {
  const auto tasks = learn_task_set(train, s.learning);
  // One continuation for every cut of every trial: its tables of every demonstration are built once.
  std::optional<DemonstrationContinuation<double>> continued;
  if (s.predictor.continuation_weight > 0) continued.emplace(tasks, s.predictor.continuation);
  Table1 out;
  for (const auto& task : test) {
    const Eigen::Index truth = training_index(tasks, task.name);
    if (!predictions.empty()) make_folder(predictions / task.name);
    for (std::size_t i = 0; i < task.demonstrations.size(); ++i) {
      const auto& d = task.demonstrations[i];
      Table1Trial r;
      r.task = task.name;
      r.demo = d.source;
      const auto& prior = tasks.model(truth);
      r.no_obs = rms_after(d, 0, [&](double t, Eigen::VectorXd& o) { o = prior.mean_at(ProMP<double>::phase(t, prior.mean_duration_s())); });
      Eigen::Index one_s = 0;
      while (one_s < d.samples() && d.time_s(one_s) - d.time_s(0) < 1.0) ++one_s;
      const Eigen::Index cuts[3] = {one_s, d.samples() / 4, d.samples() / 2};
      double* errs[3] = {&r.recognition, &r.quarter, &r.half};
      for (int c = 0; c < 3; ++c) {
        Eigen::Index k = -1;
        const Eigen::Index cut = std::max<Eigen::Index>(cuts[c], 2);
        const bool scored = cut < d.samples();  // else nothing to predict: NaN
        if (!scored && c > 0) {
          *errs[c] = std::numeric_limits<double>::quiet_NaN();
          continue;
        }
        const std::filesystem::path file =
            predictions.empty() || !scored ? std::filesystem::path{}
                                           : predictions / task.name / (demo_stem(d, i) + "." + cut_names[c] + ".csv");
        *errs[c] = predict_after_cut(tasks, s, d, cut, k, continued ? &*continued : nullptr, file);  // 1 s: recognition
        if (!scored) *errs[c] = std::numeric_limits<double>::quiet_NaN();
        if (c == 0) {
          r.recognised_task = k;
          r.recognised = k == truth;
        }
      }
      out.per_trial.push_back(r);
    }
  }
  if (out.per_trial.empty()) throw Error("no test demonstration");
  return summarised(std::move(out));
}

/// The Table 1 protocol on leave-one-out folds of the training demos alone: fold i learns on
/// every task's demos but its i-th and tests on the i-th demos (tasks with fewer than i demos,
/// or with only one, are not tested in that fold). The means are over all tested demos.
inline Table1 table1_leave_one_out(const std::vector<Task>& train, const Settings& s) {
  std::size_t folds = 0;
  for (const auto& t : train) folds = std::max(folds, t.demonstrations.size());
  Table1 out;
  for (std::size_t i = 0; i < folds; ++i) {
    std::vector<Task> learn = train, test;
    for (auto& t : learn) {
      if (t.demonstrations.size() < 2 || i >= t.demonstrations.size()) continue;
      test.push_back(Task{t.name, {t.demonstrations[i]}});
      t.demonstrations.erase(t.demonstrations.begin() + std::ptrdiff_t(i));
    }
    if (test.empty()) continue;
    const Table1 f = table1(learn, test, s);
    out.per_trial.insert(out.per_trial.end(), f.per_trial.begin(), f.per_trial.end());
  }
  if (out.per_trial.empty()) throw Error("leave-one-out (--basis-width auto): no task has two training demonstrations");
  return summarised(std::move(out));
}

/// A setting chosen from the training demos alone: among `values`, the one whose leave-one-out
/// Table 1 error, the mean of the recognition, 1/4 and 1/2 cuts (of those the folds score), is
/// smallest (the first on a tie). `set(settings, value)` applies a candidate.
struct FoldChoice {
  double value = 0;
  std::vector<std::pair<double, Table1>> candidates;  ///< (value, leave-one-out Table 1)
};

template <typename Set>
FoldChoice choose_by_folds(const std::vector<Task>& train, const Settings& s, const std::vector<double>& values, Set&& set) {
  FoldChoice out;
  double best = std::numeric_limits<double>::infinity();
  for (const double v : values) {
    Settings c = s;
    set(c, v);
    const Table1 r = table1_leave_one_out(train, c);
    // The mean of the cuts the folds score (demos shorter than 1 s do not score the first).
    double score = 0;
    int cuts = 0;
    for (const double e : {r.recognition, r.quarter, r.half})
      if (!std::isnan(e)) {
        score += e;
        ++cuts;
      }
    if (cuts == 0) throw Error("leave-one-out: no training demo has a sample after any cut");
    score /= cuts;
    if (score < best) {
      best = score;
      out.value = v;
    }
    out.candidates.emplace_back(v, r);
  }
  return out;
}

/// The basis width chosen from the training demos (`--basis-width auto`): among `factors` × the
/// spacing 1/(m − 1).
inline FoldChoice choose_basis_width(const std::vector<Task>& train, const Settings& s,
                                     const std::vector<double>& factors = {1.0, 1.5, 2.0, 2.5}) {
  std::vector<double> widths;
  for (const double f : factors) widths.push_back(f / double(s.learning.bases - 1));
  return choose_by_folds(train, s, widths, [](Settings& c, double h) { c.learning.width = h; });
}

/// The prediction's shrinkage chosen from the training demos (`--prediction-shrinkage auto`).
inline FoldChoice choose_prediction_shrinkage(const std::vector<Task>& train, const Settings& s,
                                              const std::vector<double>& values = {1.0, 0.9, 0.8, 0.7, 0.6, 0.5}) {
  return choose_by_folds(train, s, values, [](Settings& c, double l) { c.predictor.prediction_shrinkage = l; });
}

/// The weight of the demonstrations' continuation chosen from the training demos
/// (`--continuation-weight auto`).
inline FoldChoice choose_continuation_weight(const std::vector<Task>& train, const Settings& s,
                                             const std::vector<double>& values = {0.0, 0.2, 0.4, 0.6, 0.8, 1.0}) {
  return choose_by_folds(train, s, values, [](Settings& c, double b) { c.predictor.continuation_weight = b; });
}

}  // namespace prescient::eval
