// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The Table 2 protocol of prescient-eval: stream each held-out demonstration through the
/// delayed channel at 100 Hz and compare the forward-compensated reference and the newest
/// received sample with the operator's current sample (see docs/evaluation.md).
#pragma once

#include "table1.hpp"

#include <prescient/pipeline/prescient_predictor.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

namespace prescient::eval {

struct Table2Options {
  double delay_s = 0.75;
  double jitter_s = 0.3;  ///< = 3σ of the forward delay (the paper's convention)
  std::uint64_t seed = 1;
  double loss = 0;
  double duplicates = 0;
  double rate_hz = 100;
  /// Blending ramp of Eq. (20), ticks per signal unit for every signal (PredictorSettings::
  /// ticks_per_unit); 0: the library default, 1 tick per unit (per mm in the paper's rule).
  double ticks_per_unit = 0;
};

struct Table2Trial {
  std::string task, demo;
  double compensation = 0, no_compensation = 0;
  double compensated_fraction = 0;  ///< Fraction of ticks whose reference used the prediction.
};

struct Table2 {
  double compensation = 0, no_compensation = 0, ratio = 0;
  int trials = 0;
  std::vector<Table2Trial> per_trial;
};

/// The predictor's settings for the protocol: Settings::predictor (PredictorSettings::paper()
/// with Settings::paper_method()), with forward compensation (Table 2) at the stream's period.
inline PredictorSettings stream_settings(const Settings& s, const Table2Options& o, Eigen::Index signals) {
  PredictorSettings ps = s.predictor;
  if (o.ticks_per_unit > 0) ps.ticks_per_unit = Eigen::VectorXd::Constant(signals, o.ticks_per_unit);
  ps.compensation = Compensation::forward;  // Table 2: forward delay only
  ps.period_s = 1.0 / o.rate_hz;
  // The receiver rejects packets later than max_delay_s (30 s by default); the channel's delays
  // reach mean + 2 jitter (6 σ) only once in about 10^9 packets.
  ps.max_delay_s = std::max(ps.max_delay_s, o.delay_s + 2 * o.jitter_s + 1.0);
  return ps;
}

/// stream_trial() with the predictor type `Predictor` (its parts).
template <typename Predictor>
Table2Trial stream_trial_with(const TaskSet<double>& tasks, const Settings& s, const Table2Options& o,
                              const Demonstration& d, std::uint64_t seed, const std::filesystem::path& write_to) {
  DelayModel model = DelayModel::with_jitter(o.delay_s, o.jitter_s);
  model.loss_probability = o.loss;
  model.duplicate_probability = o.duplicates;
  const double period = 1.0 / o.rate_hz;
  const double duration = d.duration_s();
  const auto capacity = std::size_t(std::ceil((o.delay_s + 4 * o.jitter_s + 1.0) * o.rate_hz)) * 2 + 16;
  DelayedChannel<double> channel(model, seed, capacity, d.signals());
  Predictor predictor(tasks, stream_settings(s, o, tasks.signals()));
  Eigen::VectorXd y(d.signals()), truth(d.signals()), reference(d.signals());
  Eigen::ArrayXd comp = Eigen::ArrayXd::Zero(d.signals()), delayed = comp;
  long ticks = 0, compensated = 0;
  // The scored ticks, kept for `write_to`: time, operator, received, reference, predicting.
  std::vector<double> trace;
  const Eigen::Index n = d.signals();
  const long sends = long(std::floor(duration / period + 1e-9)) + 1;
  bool any_arrived = false;
  for (long k = 0;; ++k) {
    // Every packet sent has arrived (or been lost): the last scored tick was the last arrival's.
    if (k >= sends && channel.in_flight() == 0 && any_arrived) break;
    const double now = double(k) * period;
    if (k < sends) {
      d.value_at(now, y);
      if (is_error(channel.send(now, y))) throw Error("channel capacity exceeded");
    }
    channel.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); });
    const Status st = predictor.tick(now, reference);
    if (predictor.receiver().has_sample()) {
      any_arrived = true;
      d.value_at(now, truth);  // the operator's current sample (held after the end)
      comp += (reference - truth).array().square();
      delayed += (predictor.receiver().newest() - truth).array().square();
      compensated += st == Status::ok;
      ++ticks;
      if (!write_to.empty()) {
        trace.push_back(now);
        trace.insert(trace.end(), truth.data(), truth.data() + n);
        trace.insert(trace.end(), predictor.receiver().newest().data(), predictor.receiver().newest().data() + n);
        trace.insert(trace.end(), reference.data(), reference.data() + n);
        trace.push_back(st == Status::ok ? 1.0 : 0.0);
      }
    }
    if (k > sends + long(o.rate_hz * (o.delay_s + 10 * o.jitter_s + 5))) break;  // every packet lost
  }
  Table2Trial r;
  r.demo = d.source;
  if (ticks == 0) throw Error(d.source + ": no packet arrived (loss probability too high?)");
  if (!write_to.empty()) {
    std::vector<std::string> columns = d.names;
    for (const char* suffix : {"_received", "_reference"})
      for (const auto& name : d.names) columns.push_back(name + suffix);
    columns.push_back("predicting");
    const Eigen::Index width = 3 * n + 2;
    write_csv(write_to, columns, 0, ticks, [&](Eigen::Index k, Eigen::VectorXd& values) {
      values = Eigen::Map<const Eigen::VectorXd>(trace.data() + k * width + 1, width - 1);
      return trace[std::size_t(k * width)];
    });
  }
  r.compensation = finite_rms((comp / double(ticks)).sqrt().mean(), d);
  r.no_compensation = finite_rms((delayed / double(ticks)).sqrt().mean(), d);
  r.compensated_fraction = double(compensated) / double(ticks);
  return r;
}

/// Streams one demonstration; returns the two RMS errors and the compensated fraction. A
/// non-empty `write_to` gets every scored tick (`--predictions`): `t` (seconds since the stream
/// started), the operator's current sample `<signal>`, the newest received `<signal>_received`,
/// the predictor's `<signal>_reference` and `predicting` (1 where the reference used the
/// prediction, else 0). These are the values the trial's figures are computed from. With
/// Settings::paper the predictor runs the paper's method (PaperPredictorParts,
/// PredictorSettings::paper()).
inline Table2Trial stream_trial(const TaskSet<double>& tasks, const Settings& s, const Table2Options& o,
                                const Demonstration& d, std::uint64_t seed, const std::filesystem::path& write_to = {}) {
  if (s.paper)
    return stream_trial_with<PrescientPredictor<double, Eigen::Dynamic, PaperPredictorParts<double>>>(tasks, s, o, d, seed, write_to);
  return stream_trial_with<PrescientPredictor<double>>(tasks, s, o, d, seed, write_to);
}

/// Throws Error if the options are not a channel the protocol can stream through.
inline void check(const Table2Options& o) {
  if (!(o.delay_s >= 0) || !(o.jitter_s >= 0)) throw Error("--delay and --jitter must be >= 0 (seconds)");
  if (o.delay_s > 60 || o.jitter_s > 60) throw Error("--delay and --jitter above 60 s are not a teleoperation channel");
  if (!(o.loss >= 0 && o.loss < 1) || !(o.duplicates >= 0 && o.duplicates < 1))
    throw Error("--loss and --duplicates must be probabilities in [0, 1)");
  if (!(o.ticks_per_unit >= 0 && o.ticks_per_unit <= 1e6))
    throw Error("--ticks-per-unit must be in (0, 1e6] (1000 for metres, 572.96 for radians, 10 for degrees)");
}

/// The Table 2 protocol over every demonstration of `test`. A non-empty `predictions` folder
/// gets every trial's ticks as `<task>/<demo stem>.csv` (stream_trial()).
inline Table2 table2(const std::vector<Task>& train, const std::vector<Task>& test, const Settings& s,
                     const Table2Options& o, const std::filesystem::path& predictions = {}) {
  check(o);
  const auto tasks = learn_task_set(train, s.learning);
  Table2 out;
  std::uint64_t index = 0;
  for (const auto& task : test) {
    static_cast<void>(training_index(tasks, task.name));
    if (!predictions.empty()) make_folder(predictions / task.name);
    for (std::size_t i = 0; i < task.demonstrations.size(); ++i) {
      const auto& d = task.demonstrations[i];
      const std::filesystem::path file = predictions.empty() ? std::filesystem::path{} : predictions / task.name / (demo_stem(d, i) + ".csv");
      auto r = stream_trial(tasks, s, o, d, o.seed * 1000003u + index++, file);
      r.task = task.name;
      out.compensation += r.compensation;
      out.no_compensation += r.no_compensation;
      ++out.trials;
      out.per_trial.push_back(r);
    }
  }
  if (out.trials == 0) throw Error("no test demonstration");
  out.compensation /= out.trials;
  out.no_compensation /= out.trials;
  // With no delay there is nothing to compensate: no_compensation is 0 and the ratio undefined
  // (NaN, printed as null), not 0, which would read as a perfect prediction.
  out.ratio = out.no_compensation > 0 ? out.compensation / out.no_compensation : std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace prescient::eval
