// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief prescient-eval's `--predictions` files hold exactly what the Table 1 / Table 2 figures are computed from.
#include "cli.hpp"
#include "eval/table2.hpp"

#include <catch2/catch.hpp>

#include <prescient/io/csv.hpp>

#include "../support/synthetic.hpp"

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

using namespace prescient;

namespace {

/// Two tasks (shapes 0 and 2): demos 1–4 train, demo 5 tests.
struct Split {
  std::vector<Task> train, test;
};

Split two_shapes() {
  Split s;
  for (const int shape : {0, 2}) {
    auto demos = test::shape_demos(shape, 5, 40u + std::uint32_t(shape), 2.0, 3.0);
    const std::string name = "shape" + std::to_string(shape);
    s.test.push_back(Task{name, {demos.back()}});
    demos.pop_back();
    s.train.push_back(Task{name, demos});
  }
  return s;
}

/// An empty scratch folder of this test run.
std::filesystem::path scratch(const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / ("prescient_eval_outputs_" + name);
  std::filesystem::remove_all(dir);
  return dir;
}

/// RMS of columns b.. minus columns a.. of `f` (n signals each), per signal, averaged.
double rms_columns(const Demonstration& f, Eigen::Index a, Eigen::Index b, Eigen::Index n) {
  double sum = 0;
  for (Eigen::Index j = 0; j < n; ++j) sum += std::sqrt((f.values.col(b + j) - f.values.col(a + j)).squaredNorm() / double(f.samples()));
  return sum / double(n);
}

}  // namespace

TEST_CASE("table1 --predictions: each cut's file is the samples after the cut and reproduces its RMS error", "[eval]") {
  const Split split = two_shapes();
  const auto dir = scratch("table1");
  const eval::Table1 r = eval::table1(split.train, split.test, eval::Settings{}, dir);
  REQUIRE(r.per_trial.size() == 2);
  for (std::size_t i = 0; i < 2; ++i) {
    const Demonstration& d = split.test[i].demonstrations[0];
    const eval::Table1Trial& trial = r.per_trial[i];
    CAPTURE(trial.task);
    Eigen::Index one_s = 0;
    while (one_s < d.samples() && d.time_s(one_s) - d.time_s(0) < 1.0) ++one_s;
    const Eigen::Index cuts[3] = {one_s, d.samples() / 4, d.samples() / 2};
    const double figures[3] = {trial.recognition, trial.quarter, trial.half};
    for (int c = 0; c < 3; ++c) {
      CAPTURE(c);
      const auto file = dir / trial.task / (eval::demo_stem(d, 0) + "." + eval::cut_names[c] + ".csv");
      REQUIRE(std::filesystem::is_regular_file(file));
      const Demonstration f = read_demonstration_csv(file);
      REQUIRE(f.names == std::vector<std::string>{"s0", "s1", "s0_predicted", "s1_predicted"});
      const Eigen::Index rows = d.samples() - cuts[c];
      REQUIRE(f.samples() == rows);
      // The demo's own samples after the cut, to the bit (the numbers round-trip).
      for (Eigen::Index k = 0; k < rows; ++k) REQUIRE(f.time_s(k) == d.time_s(cuts[c] + k) - d.time_s(0));
      REQUIRE(f.values.leftCols(2) == d.values.bottomRows(rows));
      // The prediction departs from the truth, and its RMS is the table's figure.
      REQUIRE(figures[c] > 1e-6);
      REQUIRE(rms_columns(f, 0, 2, 2) == Approx(figures[c]).epsilon(1e-12));
    }
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("table2 --predictions: each trial's file is its scored ticks and reproduces its figures", "[eval]") {
  const Split split = two_shapes();
  const auto dir = scratch("table2");
  eval::Table2Options o;
  o.delay_s = 0.5;
  o.jitter_s = 0.2;
  o.seed = 3;
  const eval::Table2 r = eval::table2(split.train, split.test, eval::Settings{}, o, dir);
  REQUIRE(r.per_trial.size() == 2);
  Eigen::VectorXd y(2);
  for (std::size_t i = 0; i < 2; ++i) {
    const Demonstration& d = split.test[i].demonstrations[0];
    const eval::Table2Trial& trial = r.per_trial[i];
    CAPTURE(trial.task);
    const auto file = dir / trial.task / (eval::demo_stem(d, 0) + ".csv");
    REQUIRE(std::filesystem::is_regular_file(file));
    const Demonstration f = read_demonstration_csv(file);
    REQUIRE(f.names == std::vector<std::string>{"s0", "s1", "s0_received", "s1_received", "s0_reference", "s1_reference",
                                                "predicting"});
    // One row per 10 ms tick from the first arrival on, each with the operator's sample then.
    for (Eigen::Index k = 0; k < f.samples(); ++k) {
      if (k > 0) REQUIRE(f.time_s(k) - f.time_s(k - 1) == Approx(0.01).epsilon(1e-9));
      d.value_at(f.time_s(k), y);
      REQUIRE(f.values.row(k).head(2).transpose() == y);
      REQUIRE((f.values(k, 6) == 0.0 || f.values(k, 6) == 1.0));
    }
    REQUIRE(f.time_s(0) >= o.delay_s - 3 * o.jitter_s);
    REQUIRE(rms_columns(f, 0, 4, 2) == Approx(trial.compensation).epsilon(1e-12));
    REQUIRE(rms_columns(f, 0, 2, 2) == Approx(trial.no_compensation).epsilon(1e-12));
    REQUIRE(f.values.col(6).mean() == Approx(trial.compensated_fraction).epsilon(1e-12));
    REQUIRE(trial.compensated_fraction > 0.5);  // the predictor did predict
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("table1 and table2 --predictions under a file instead of a folder is a clear error", "[eval]") {
  const Split split = two_shapes();
  const auto dir = scratch("not_a_folder");
  std::filesystem::create_directories(dir);
  const auto file = dir / "file";
  { std::FILE* f = std::fopen(file.string().c_str(), "w"); REQUIRE(f); std::fclose(f); }
  REQUIRE_THROWS_WITH(eval::table1(split.train, split.test, eval::Settings{}, file / "sub"),
                      Catch::Contains("--predictions: cannot create the folder"));
  REQUIRE_THROWS_WITH(eval::table2(split.train, split.test, eval::Settings{}, eval::Table2Options{}, file),
                      Catch::Contains("--predictions: cannot create the folder"));
  std::filesystem::remove_all(dir);
}

TEST_CASE("a test demo whose errors overflow is an error naming it, not a cut left out", "[eval][errors]") {
  // Called without prescient-eval's check of the test demos: one value of 1e200 mid-motion makes
  // the squared errors overflow. Before, table1 took the NaN for a cut with no sample after it.
  Split split = two_shapes();
  Demonstration& d = split.test[0].demonstrations[0];
  d.source = "glitched.csv";
  d.values(d.samples() * 3 / 4, 0) = 1e200;
  CHECK_THROWS_WITH(eval::table1(split.train, split.test, eval::Settings{}),
                    Catch::Contains("glitched.csv") && Catch::Contains("not finite"));
  eval::Table2Options o;
  o.delay_s = 0.5;
  o.jitter_s = 0.2;
  o.seed = 1;
  CHECK_THROWS_WITH(eval::table2(split.train, split.test, eval::Settings{}, o),
                    Catch::Contains("glitched.csv") && Catch::Contains("not finite"));
  d.values(d.samples() * 3 / 4, 0) = 1.0;  // a plain value: both run
  CHECK(eval::table1(split.train, split.test, eval::Settings{}).per_trial.size() == 2);
  CHECK(eval::table2(split.train, split.test, eval::Settings{}, o).trials == 2);
}

TEST_CASE("the tools warn of tasks whose demonstrations last implausibly long or short for seconds", "[eval]") {
  Split s = two_shapes();  // 2 to 3 s
  CHECK(cli::warn_unusual_durations("test", s.train) == 0);
  // Task 0's time column in milliseconds: every file agrees, so only the duration tells.
  for (auto& d : s.train[0].demonstrations) d.time_s *= 1000.0;
  CHECK(cli::warn_unusual_durations("test", s.train) == 1);
  // One demonstration in milliseconds among seconds leaves the median plausible (learning
  // refuses that demonstration by its duration ratio instead).
  s.train[1].demonstrations[0].time_s *= 1000.0;
  CHECK(cli::warn_unusual_durations("test", {s.train[1]}) == 0);
  for (auto& d : s.train[1].demonstrations) d.time_s /= 1000.0;  // now 2 to 3 ms, and one 2 to 3 s
  CHECK(cli::warn_unusual_durations("test", {s.train[1]}) == 1);
  CHECK(cli::warn_unusual_durations("test", {}) == 0);
}

TEST_CASE("the tools' message for a run that ends in an exception names running out of memory", "[eval]") {
  const std::string oom = cli::failure_message(std::bad_alloc(), "try fewer --bases");
  CHECK(oom.rfind("out of memory (", 0) == 0);
  CHECK(oom.find("try fewer --bases") != std::string::npos);
  CHECK(cli::failure_message(Error("demo.csv:3: ragged row"), "try fewer --bases") == "demo.csv:3: ragged row");
}

TEST_CASE("table2 --ticks-per-unit: 1 is the default, and longer ramps leave more of the delay's error", "[eval]") {
  const Split split = two_shapes();
  eval::Table2Options o;
  const eval::Table2 base = eval::table2(split.train, split.test, eval::Settings{}, o);
  o.ticks_per_unit = 1;
  const eval::Table2 one = eval::table2(split.train, split.test, eval::Settings{}, o);
  CHECK(one.compensation == base.compensation);
  CHECK(one.no_compensation == base.no_compensation);
  o.ticks_per_unit = 1000;  // every ramp at its cap of 300 ticks (3 s)
  const eval::Table2 slow = eval::table2(split.train, split.test, eval::Settings{}, o);
  CHECK(slow.no_compensation == base.no_compensation);  // the channel is the same
  CHECK(slow.compensation > base.compensation);  // the delayed command's error stays in longer
  o.ticks_per_unit = -1;
  CHECK_THROWS_WITH(eval::table2(split.train, split.test, eval::Settings{}, o), Catch::Contains("--ticks-per-unit"));
}
