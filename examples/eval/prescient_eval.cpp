// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief prescient-eval: the Table 1 / Table 2 evaluation of the prescient predictor on
/// recorded demonstrations. Prints exactly one JSON object on stdout; errors go to stderr with a
/// non-zero exit. See docs/evaluation.md for the protocols.
#include "../cli.hpp"
#include "table1.hpp"
#include "table2.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <string>
#include <vector>

using namespace prescient;

namespace {

const char* usage =
    "usage:\n"
    "  prescient-eval table1 --train DIR --test DIR [--signals a,b,...]\n"
    "  prescient-eval table2 --train DIR --test DIR --delay S --jitter S --seed N [--signals a,b,...]\n"
    "                        [--loss P] [--duplicates P] [--ticks-per-unit K]\n"
    "  --ticks-per-unit K                    table2's blending ramp (Eq. 20): K ticks per unit of the\n"
    "                                        gap, every signal (PredictorSettings::ticks_per_unit;\n"
    "                                        default 1: one per mm for data in mm; 1000 for metres,\n"
    "                                        572.96 for radians, 10 for degrees)\n"
    "options for both:\n"
    "  --train-demos L, --test-demos L       use only the demos in L: A, A-B, or a comma list of\n"
    "                                        them, e.g. 1,3-5 (1-based, natural file order)\n"
    "  --phase-sigma S                       the ProMPs' phase variability (LearningSettings::\n"
    "                                        phase_sigma, default 0.01; 0 for the plain ProMP)\n"
    "  --amplitude-sigma S                   the ProMPs' amplitude variability (LearningSettings::\n"
    "                                        amplitude_sigma, default 0: none; 0.1 is +-10 %)\n"
    "  --bases M                             basis functions per signal (LearningSettings::bases,\n"
    "                                        default 20; at least 2)\n"
    "  --basis-width H|auto                  their width in phase units (LearningSettings::width,\n"
    "                                        default 1 / (M - 1)); auto: chosen among 1, 1.5, 2, 2.5 x\n"
    "                                        1 / (M - 1) by leave-one-out table1 on the --train demos\n"
    "                                        alone, reported as \"basis_width\" and \"width_selection\"\n"
    "  --max-condition K                     cap on the condition number of Eq. (7)'s regression\n"
    "                                        (LearningSettings::max_condition, default 1e4; K > 1, or inf)\n"
    "  --max-duration-ratio R                refuse a demonstration more than R times longer or shorter\n"
    "                                        than its task's median (LearningSettings::max_duration_ratio,\n"
    "                                        default 10; R > 1, or inf)\n"
    "  --coupling full|per-signal            the ProMPs' coupling (default full)\n"
    "  --coupling-shrinkage L                with full coupling: cross-signal covariances x (1 - L),\n"
    "                                        L in [0, 1] (LearningSettings::coupling_shrinkage, default 0)\n"
    "  --sample-spacing on|off               weigh samples as one per basis width (default off)\n"
    "  --prediction-shrinkage L|auto         predict the prior mean + L x the conditioning's update\n"
    "                                        (PredictorSettings::prediction_shrinkage, L in [0, 1]; default\n"
    "                                        0.9); auto: chosen among 1, 0.9, ..., 0.5 by leave-one-out\n"
    "                                        table1 on the --train demos alone, reported as\n"
    "                                        \"prediction_shrinkage\" and \"shrinkage_selection\"\n"
    "  --continuation-weight B|auto          blend the demonstrations' continuation into the prediction\n"
    "                                        with weight B in [0, 1] (PredictorSettings::\n"
    "                                        continuation_weight, default 0.4; 0: the ProMP's alone);\n"
    "                                        auto: chosen among 0, 0.2, ..., 1 by leave-one-out table1\n"
    "                                        on the --train demos alone (after the width and the\n"
    "                                        shrinkage), reported as \"continuation_weight\" and\n"
    "                                        \"continuation_selection\"\n"
    "  --velocity-horizon S                  velocity matching's time constant in seconds\n"
    "                                        (PredictorSettings::velocity_horizon_s, default 0.25;\n"
    "                                        0: off), S in [0, 10]\n"
    "  --offset-fade P                       fade the prediction's departure from the posterior mean\n"
    "                                        by the prior's spread to the power P\n"
    "                                        (PredictorSettings::offset_fade, default 0.5; 0: off),\n"
    "                                        P in [0, 10]\n"
    "  --jump-time S                         table2: jump absorption's time constant in seconds\n"
    "                                        (PredictorSettings::jump_time_constant_s, default 0: off),\n"
    "                                        S in [0, 10]\n"
    "  --timing fit|likelihood|predictive    the duration estimate: fit to the prior mean, ProMP marginal\n"
    "                                        likelihood, or predictive score (default predictive)\n"
    "  --per-trial                           add a \"per_trial\" array to the JSON\n"
    "  --save-models FILE                    save the task set learned from the --train demos (after any\n"
    "                                        auto choice of the width) as one file, for load_task_set()\n"
    "                                        or predictor_loop --models; the predictor's settings are not\n"
    "                                        in it\n"
    "  --predictions DIR                     write what each trial's figures are computed from into\n"
    "                                        DIR/<task>/: table1 <demo>.<cut>.csv (each signal and its\n"
    "                                        prediction after the cut), table2 <demo>.csv (operator,\n"
    "                                        received and reference at every scored tick)\n"
    "  --method prescient|paper              this library's method (default) or the paper's\n"
    "                                        (per-signal ProMPs, Eq. 9 at T-bar, Eq. 10; table2: in\n"
    "                                        the predictor, PaperPredictorParts)\n"
    "DIR holds one folder per task, each with one CSV per demonstration (header t,<signal>,...).\n";

double number(const std::map<std::string, std::string>& a, const std::string& key) {
  const auto it = a.find(key);
  if (it == a.end()) throw Error("missing " + key);
  return cli::parse_real(key, it->second, -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity());
}

long integer(const std::map<std::string, std::string>& a, const std::string& key, long lo, long hi) {
  const auto it = a.find(key);
  if (it == a.end()) throw Error("missing " + key);
  return cli::parse_integer(key, it->second, lo, hi);
}

/// Keeps the demos listed in `list` (1-based items A or A-B, comma-separated, no repeats) of
/// every task, in file order.
void select_demos(std::vector<Task>& tasks, const std::string& list, const char* flag) {
  const auto bad = [&] {
    return Error(std::string(flag) + ": expected A, A-B or a comma list of them with 1 <= A <= B, got '" + list + "'");
  };
  std::vector<long> keep;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = list.find(',', start);
    const std::string item = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto dash = item.find('-');
    char* end = nullptr;
    const long a = std::strtol(item.c_str(), &end, 10);
    if (end == item.c_str()) throw bad();
    long b = a;
    if (dash != std::string::npos) {
      if (end != item.c_str() + dash) throw bad();
      const char* second = item.c_str() + dash + 1;
      b = std::strtol(second, &end, 10);
      if (end == second) throw bad();
    }
    if (a < 1 || b < a || *end != '\0') throw bad();
    for (long i = a; i <= b; ++i) {
      if (std::find(keep.begin(), keep.end(), i) != keep.end())
        throw Error(std::string(flag) + ": demo " + std::to_string(i) + " is listed twice in '" + list + "'");
      keep.push_back(i);
    }
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  std::sort(keep.begin(), keep.end());
  for (auto& t : tasks) {
    if (long(t.demonstrations.size()) < keep.back())
      throw Error(std::string(flag) + ": task '" + t.name + "' has only " + std::to_string(t.demonstrations.size()) +
                  (t.demonstrations.size() == 1 ? " demonstration" : " demonstrations"));
    std::vector<Demonstration> chosen;
    for (long i : keep) chosen.push_back(t.demonstrations[std::size_t(i - 1)]);
    t.demonstrations = std::move(chosen);
  }
}

/// Warns on stderr when test demonstrations are also training demonstrations (the same file, as
/// with one folder for both and overlapping --train-demos / --test-demos): their figures are
/// in-sample. Not an error: an in-sample run can be wanted, as a check.
void warn_in_sample(const std::vector<Task>& train, const std::vector<Task>& test) {
  namespace fs = std::filesystem;
  const auto same_file = [](const std::string& a, const std::string& b) {
    std::error_code ec;
    return fs::equivalent(a, b, ec) && !ec;
  };
  std::size_t shared = 0, tested = 0;
  std::string first;
  for (const auto& t : test)
    for (const auto& d : t.demonstrations) {
      ++tested;
      for (const auto& u : train)
        if (u.name == t.name &&
            std::any_of(u.demonstrations.begin(), u.demonstrations.end(),
                        [&](const Demonstration& e) { return same_file(e.source, d.source); })) {
          if (shared++ == 0) first = d.source;
          break;
        }
    }
  if (shared > 0)
    std::fprintf(stderr,
                 "prescient-eval: warning: %zu of the %zu test demonstrations are also training demonstrations "
                 "(first: %s): their figures are in-sample\n",
                 shared, tested, first.c_str());
}

/// A number for the JSON; NaN or ±∞ (a figure that does not exist, e.g. a cut no trial scores)
/// is null.
std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string json_string(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

}  // namespace

int main(int argc, char** argv) {
  bool reading_arguments = true;
  try {
    if (argc < 2) throw Error("missing command (table1 or table2)");
    const std::string command = argv[1];
    if (command == "--help" || command == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    if (command != "table1" && command != "table2") throw Error("unknown command '" + command + "'");
    std::map<std::string, std::string> args;
    bool per_trial = false;
    for (int i = 2; i < argc; ++i) {
      const std::string a = argv[i];
      if (a == "--per-trial") {
        per_trial = true;
        continue;
      }
      if (a.rfind("--", 0) != 0) throw Error("unexpected argument '" + a + "' (options start with --)");
      if (i + 1 >= argc) throw Error(a + " needs a value");
      args[a] = argv[++i];
    }
    static const char* known[] = {"--train", "--test", "--signals", "--delay", "--jitter", "--seed",
                                  "--loss", "--duplicates", "--ticks-per-unit", "--train-demos", "--test-demos", "--method",
                                  "--phase-sigma", "--sample-spacing", "--coupling", "--coupling-shrinkage",
                                  "--timing", "--amplitude-sigma", "--bases", "--basis-width", "--max-condition",
                                  "--max-duration-ratio",
                                  "--prediction-shrinkage", "--continuation-weight", "--velocity-horizon",
                                  "--offset-fade", "--jump-time", "--predictions", "--save-models"};
    for (const auto& [k, v] : args) {
      bool ok = false;
      for (const char* n : known) ok |= k == n;
      if (!ok) throw Error("unknown option '" + k + "'");
    }
    if (!args.count("--train")) throw Error("missing --train DIR");
    if (!args.count("--test")) throw Error("missing --test DIR");
    const std::string method = args.count("--method") ? args["--method"] : "prescient";
    if (method != "prescient" && method != "paper") throw Error("--method: expected prescient or paper, got '" + method + "'");
    eval::Settings settings = method == "paper" ? eval::Settings::paper_method() : eval::Settings{};
    if (args.count("--phase-sigma")) {
      const double sigma = number(args, "--phase-sigma");
      if (sigma < 0) throw Error("--phase-sigma: expected a value >= 0");
      settings.learning.phase_sigma = sigma;
    }
    if (args.count("--amplitude-sigma")) {
      const double sigma = number(args, "--amplitude-sigma");
      if (sigma < 0) throw Error("--amplitude-sigma: expected a value >= 0");
      settings.learning.amplitude_sigma = sigma;
    }
    if (args.count("--bases")) {
      settings.learning.bases = Eigen::Index(integer(args, "--bases", 2, 1000));
    }
    const bool auto_width = args.count("--basis-width") && args["--basis-width"] == "auto";
    if (args.count("--basis-width") && !auto_width) {
      const double h = number(args, "--basis-width");
      if (!(h > 0)) throw Error("--basis-width: expected a value > 0");
      settings.learning.width = h;
    }
    if (args.count("--max-condition")) {
      const double k = args["--max-condition"] == "inf" ? std::numeric_limits<double>::infinity()
                                                        : number(args, "--max-condition");
      if (!(k > 1)) throw Error("--max-condition: expected a value > 1, or inf");
      settings.learning.max_condition = k;
    }
    if (args.count("--max-duration-ratio")) {
      const double r = args["--max-duration-ratio"] == "inf" ? std::numeric_limits<double>::infinity()
                                                             : number(args, "--max-duration-ratio");
      if (!(r > 1)) throw Error("--max-duration-ratio: expected a value > 1, or inf");
      settings.learning.max_duration_ratio = r;
    }
    if (args.count("--coupling")) {
      if (method == "paper") throw Error("--coupling: --method paper fixes per-signal ProMPs");
      const std::string v = args["--coupling"];
      if (v != "full" && v != "per-signal") throw Error("--coupling: expected full or per-signal, got '" + v + "'");
      settings.learning.coupling = v == "full" ? Coupling::full : Coupling::per_signal;
    }
    if (args.count("--coupling-shrinkage")) {
      const double l = number(args, "--coupling-shrinkage");
      if (!(l >= 0 && l <= 1)) throw Error("--coupling-shrinkage: expected a value in [0, 1]");
      if (settings.learning.coupling != Coupling::full)
        throw Error("--coupling-shrinkage: needs full coupling (not --coupling per-signal or --method paper)");
      settings.learning.coupling_shrinkage = l;
    }
    if (args.count("--sample-spacing")) {
      const std::string v = args["--sample-spacing"];
      if (v != "on" && v != "off") throw Error("--sample-spacing: expected on or off, got '" + v + "'");
      settings.predictor.sample_spacing = v == "on";
    }
    // An option of this library's prediction that --method paper does not take: a value in
    // [0, 1] into `out`, or "auto" (true: chosen later on the training demos).
    const auto fraction_or_auto = [&](const std::string& key, double& out) {
      if (!args.count(key)) return false;
      if (method == "paper") throw Error(key + ": --method paper predicts with the posterior mean");
      if (args[key] == "auto") return true;
      const double v = number(args, key);
      if (!(v >= 0 && v <= 1)) throw Error(key + ": expected a value in [0, 1]");
      out = v;
      return false;
    };
    const bool auto_shrinkage = fraction_or_auto("--prediction-shrinkage", settings.predictor.prediction_shrinkage);
    const bool auto_continuation = fraction_or_auto("--continuation-weight", settings.predictor.continuation_weight);
    if (args.count("--velocity-horizon")) {
      if (method == "paper") throw Error("--velocity-horizon: --method paper predicts with the posterior mean");
      const double h = number(args, "--velocity-horizon");
      if (!(h >= 0 && h <= 10)) throw Error("--velocity-horizon: expected a value in [0, 10] (seconds)");
      settings.predictor.velocity_horizon_s = h;
    }
    if (args.count("--offset-fade")) {
      if (method == "paper") throw Error("--offset-fade: --method paper predicts with the posterior mean");
      const double f = number(args, "--offset-fade");
      if (!(f >= 0 && f <= 10)) throw Error("--offset-fade: expected a value in [0, 10]");
      settings.predictor.offset_fade = f;
    }
    if (args.count("--timing")) {
      const std::string v = args["--timing"];
      if (v != "fit" && v != "likelihood" && v != "predictive")
        throw Error("--timing: expected fit, likelihood or predictive, got '" + v + "'");
      if (method == "paper") throw Error("--timing: --method paper uses Eq. (10)");
      settings.predictor.grid_timing = v != "fit";
      settings.predictor.marginal_timing = v == "predictive" ? MarginalTimingSettings::predictive() : MarginalTimingSettings{};
    }
    eval::Table2Options table2_options;
    if (command == "table1")
      for (const char* only : {"--delay", "--jitter", "--seed", "--loss", "--duplicates", "--ticks-per-unit", "--jump-time"})
        if (args.count(only)) throw Error(std::string(only) + " is an option of table2 only");
    if (command == "table2") {
      table2_options.delay_s = number(args, "--delay");
      table2_options.jitter_s = number(args, "--jitter");
      table2_options.seed = std::uint64_t(integer(args, "--seed", 0, std::numeric_limits<long>::max()));
      if (args.count("--loss")) table2_options.loss = number(args, "--loss");
      if (args.count("--duplicates")) table2_options.duplicates = number(args, "--duplicates");
      if (args.count("--jump-time")) {
        const double j = number(args, "--jump-time");
        if (!(j >= 0 && j <= 10)) throw Error("--jump-time: expected a value in [0, 10] (seconds)");
        settings.predictor.jump_time_constant_s = j;
      }
      if (args.count("--ticks-per-unit")) {
        table2_options.ticks_per_unit = number(args, "--ticks-per-unit");
        if (!(table2_options.ticks_per_unit > 0))
          throw Error("--ticks-per-unit must be in (0, 1e6] (1000 for metres, 572.96 for radians, 10 for degrees)");
      }
      eval::check(table2_options);
    }
    const std::vector<std::string> signals =
        args.count("--signals") ? cli::parse_names("--signals", args["--signals"]) : std::vector<std::string>{};
    if (args.count("--predictions") && args["--predictions"].empty()) throw Error("--predictions: expected a folder");
    if (args.count("--save-models") && args["--save-models"].empty()) throw Error("--save-models: expected a file");
    // Every option is read and checked: from here on, errors are about the data.
    reading_arguments = false;
    const std::filesystem::path predictions = args.count("--predictions") ? args["--predictions"] : "";
    if (!predictions.empty()) eval::make_folder(predictions);
    auto train = read_task_set(args["--train"], signals);
    auto test = read_task_set(args["--test"], signals);
    if (args.count("--train-demos")) select_demos(train, args["--train-demos"], "--train-demos");
    if (args.count("--test-demos")) select_demos(test, args["--test-demos"], "--test-demos");
    warn_in_sample(train, test);
    cli::warn_unusual_durations("prescient-eval", train);
    // The test demos are predicted, not learned from: check them as learning checks its demos
    // (a value of 1e200 would overflow every error it enters).
    for (const auto& t : test)
      for (const auto& d : t.demonstrations) check_demonstration(d);
    // Settings chosen on the training demos alone (the width first, then the shrinkage at that
    // width, then the continuation's weight); the test demos play no part in them.
    std::string chosen_json;
    const auto selection = [](const char* key, const eval::FoldChoice& choice) {
      std::string j = std::string(", \"") + key + "_selection\": [";
      for (std::size_t i = 0; i < choice.candidates.size(); ++i) {
        const auto& [v, r] = choice.candidates[i];
        j += std::string(i ? ", " : "") + "{\"" + key + "\": " + json_number(v) + ", \"recognition\": " +
             json_number(r.recognition) + ", \"quarter\": " + json_number(r.quarter) + ", \"half\": " +
             json_number(r.half) + ", \"trials\": " + std::to_string(r.trials) + "}";
      }
      return j + "]";
    };
    if (auto_width) {
      const auto choice = eval::choose_basis_width(train, settings);
      settings.learning.width = choice.value;
      chosen_json += ", \"basis_width\": " + json_number(choice.value) + selection("width", choice);
    }
    if (auto_shrinkage) {
      const auto choice = eval::choose_prediction_shrinkage(train, settings);
      settings.predictor.prediction_shrinkage = choice.value;
      chosen_json += ", \"prediction_shrinkage\": " + json_number(choice.value) + selection("shrinkage", choice);
    }
    if (auto_continuation) {
      const auto choice = eval::choose_continuation_weight(train, settings);
      settings.predictor.continuation_weight = choice.value;
      chosen_json += ", \"continuation_weight\": " + json_number(choice.value) + selection("continuation", choice);
    }
    if (args.count("--save-models")) save_task_set(args["--save-models"], learn_task_set(train, settings.learning));
    std::string json;
    if (command == "table1") {
      const auto r = eval::table1(train, test, settings, predictions);
      json = "{\"no_obs\": " + json_number(r.no_obs) + ", \"recognition\": " + json_number(r.recognition) +
             ", \"quarter\": " + json_number(r.quarter) + ", \"half\": " + json_number(r.half) +
             ", \"recognized\": " + std::to_string(r.recognised) + ", \"trials\": " + std::to_string(r.trials);
      if (r.scored[0] < r.trials || r.scored[1] < r.trials || r.scored[2] < r.trials) {
        // Some demos end before a cut: say so, and how many trials each mean is over.
        json += ", \"scored\": {\"recognition\": " + std::to_string(r.scored[0]) + ", \"quarter\": " +
                std::to_string(r.scored[1]) + ", \"half\": " + std::to_string(r.scored[2]) + "}";
        std::fprintf(stderr,
                     "prescient-eval: test demos with no sample after a cut, left out of its mean: %d of %d at "
                     "1 s, %d at 1/4, %d at 1/2 (\"scored\")\n",
                     r.trials - r.scored[0], r.trials, r.trials - r.scored[1], r.trials - r.scored[2]);
      }
      if (per_trial) {
        json += ", \"per_trial\": [";
        for (std::size_t i = 0; i < r.per_trial.size(); ++i) {
          const auto& t = r.per_trial[i];
          json += std::string(i ? ", " : "") + "{\"task\": " + json_string(t.task) + ", \"demo\": " + json_string(t.demo) +
                  ", \"no_obs\": " + json_number(t.no_obs) + ", \"recognition\": " + json_number(t.recognition) +
                  ", \"quarter\": " + json_number(t.quarter) + ", \"half\": " + json_number(t.half) +
                  ", \"recognized\": " + (t.recognised ? "true" : "false") + "}";
        }
        json += "]";
      }
      json += chosen_json + "}";
    } else {
      const auto r = eval::table2(train, test, settings, table2_options, predictions);
      json = "{\"compensation\": " + json_number(r.compensation) + ", \"no_compensation\": " + json_number(r.no_compensation) +
             ", \"ratio\": " + json_number(r.ratio) + ", \"trials\": " + std::to_string(r.trials);
      if (per_trial) {
        json += ", \"per_trial\": [";
        for (std::size_t i = 0; i < r.per_trial.size(); ++i) {
          const auto& t = r.per_trial[i];
          json += std::string(i ? ", " : "") + "{\"task\": " + json_string(t.task) + ", \"demo\": " + json_string(t.demo) +
                  ", \"compensation\": " + json_number(t.compensation) + ", \"no_compensation\": " + json_number(t.no_compensation) +
                  ", \"compensated_fraction\": " + json_number(t.compensated_fraction) + "}";
        }
        json += "]";
      }
      json += chosen_json + "}";
    }
    std::printf("%s\n", json.c_str());
    return 0;
  } catch (const std::exception& e) {
    // A bad command line gets the usage and exit code 2, bad data or a failed run only its
    // message and exit code 1.
    if (reading_arguments) {
      std::fprintf(stderr, "prescient-eval: %s\n%s", e.what(), usage);
      return 2;
    }
    std::fprintf(stderr, "prescient-eval: %s\n",
                 cli::failure_message(e, "the ProMPs, their conditioners and recognition tables grow with signals x "
                                         "basis functions; try fewer --bases or --signals")
                     .c_str());
    return 1;
  }
}
