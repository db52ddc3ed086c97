// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the task set file: a saved and loaded task set predicts to the bit as the
/// original, and bad files give an error naming the line and the problem.
#include <prescient/io/model_file.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>

#include "../support/mutation.hpp"
#include "../support/streaming.hpp"

#include <catch2/catch.hpp>
#include <filesystem>
#include <optional>
#include <string>

using namespace prescient;

TEST_CASE("a saved and loaded task set predicts to the bit as the original", "[model_file][task_set_file]") {
  const TaskSet<double> tasks = test::three_shape_tasks<double>();
  const auto path = std::filesystem::temp_directory_path() / "prescient_task_set_roundtrip.txt";
  save_task_set(path, tasks);
  const TaskSet<double> back = load_task_set(path);
  std::filesystem::remove(path);
  REQUIRE(back.tasks() == tasks.tasks());
  CHECK(back.names() == tasks.names());
  CHECK(back.table_size() == tasks.table_size());
  for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
    CHECK(format_promp(back.model(k)) == format_promp(tasks.model(k)));
    CHECK(back.effective_signals(k) == tasks.effective_signals(k));
    CHECK(back.inverse_mean_variance(k) == tasks.inverse_mean_variance(k));
  }
  CHECK(format_task_set(back) == format_task_set(tasks));
  // The whole predictor (recognition, timing, conditioning, the demonstrations' continuation)
  // on a streamed motion of each shape, through a jittery channel.
  for (int shape = 0; shape < 3; ++shape) {
    INFO("shape " << shape);
    const auto a = test::stream_motion(tasks, shape, DelayModel::paper(0.5), 17 + std::uint64_t(shape));
    const auto b = test::stream_motion(back, shape, DelayModel::paper(0.5), 17 + std::uint64_t(shape));
    CHECK(a.predicting > 50);
    CHECK(test::differing_ticks(a.references, b.references) == 0);
  }
  // A table size other than the default is kept.
  std::vector<ProMP<double>> models;
  for (Eigen::Index k = 0; k < tasks.tasks(); ++k) models.push_back(tasks.model(k));
  const TaskSet<double> coarse(std::move(models), {"first task", "b", "c"}, 101);  // a name with a space
  const TaskSet<double> coarse_back = parse_task_set(format_task_set(coarse), "coarse.txt");
  CHECK(coarse_back.table_size() == 101);
  CHECK(coarse_back.name(0) == "first task");
}

TEST_CASE("bad task set files give an error naming the line and the problem", "[model_file][task_set_file][errors]") {
  const TaskSet<double> tasks = test::three_shape_tasks<double>();
  const std::string good = format_task_set(tasks);
  const auto replaced = [&](const std::string& from, const std::string& to, std::size_t nth = 0) {
    std::string s = good;
    std::size_t at = s.find(from);
    for (std::size_t i = 0; i < nth && at != std::string::npos; ++i) at = s.find(from, at + 1);
    REQUIRE(at != std::string::npos);
    return s.replace(at, from.size(), to);
  };
  const auto line_of = [&](const std::string& what, std::size_t nth = 0) {
    std::size_t at = good.find(what);
    for (std::size_t i = 0; i < nth; ++i) at = good.find(what, at + 1);
    return "t.txt:" + std::to_string(1 + std::count(good.begin(), good.begin() + std::ptrdiff_t(at), '\n')) + ":";
  };
  using Catch::Contains;
  CHECK_NOTHROW(parse_task_set(good, "t.txt"));
  CHECK_THROWS_WITH(parse_task_set("", "t.txt"), Contains("t.txt") && Contains("unexpected end of file"));
  CHECK_THROWS_WITH(parse_task_set(format_promp(tasks.model(0)), "t.txt"),
                    Contains("t.txt:1:") && Contains("not a prescient task set file"));
  CHECK_THROWS_WITH(parse_task_set(replaced("prescient-task-set 1", "prescient-task-set 2"), "t.txt"),
                    Contains("t.txt:1:") && Contains("unsupported task set file version 2"));
  CHECK_THROWS_WITH(parse_task_set(replaced("table_size 1001", "table_size 1"), "t.txt"),
                    Contains("t.txt:2:") && Contains("table_size must be from 2"));
  CHECK_THROWS_WITH(parse_task_set(replaced("tasks 3", "tasks 0"), "t.txt"), Contains("t.txt:3:") && Contains("at least one task"));
  CHECK_THROWS_WITH(parse_task_set(replaced("tasks 3", "tasks 4"), "t.txt"),
                    Contains("unexpected end of file") && Contains("'task <name>'"));
  CHECK_THROWS_WITH(parse_task_set(replaced("tasks 3", "tasks 300000000"), "t.txt"),
                    Contains("t.txt:3:") && Contains("cannot fit in the rest of the file"));
  CHECK_THROWS_WITH(parse_task_set(replaced("task b", "task a"), "t.txt"),
                    Contains(line_of("task b")) && Contains("task 'a' is named twice"));
  CHECK_THROWS_WITH(parse_task_set(replaced("task b", "tusk b"), "t.txt"),
                    Contains(line_of("task b")) && Contains("expected 'task <name>' (task 2 of 3)"));
  // A model's error names its line in the task set file.
  CHECK_THROWS_WITH(parse_task_set(replaced("coupling full", "coupling weird", 1), "t.txt"),
                    Contains(line_of("coupling full", 1)) && Contains("unknown coupling 'weird'"));
  // A model with other signals than the first task's.
  CHECK_THROWS_WITH(parse_task_set(replaced("signal s1", "signal q1", 2), "t.txt"),
                    Contains("t.txt") && Contains("task 'c' has other signals than task 'a'"));
  CHECK_THROWS_WITH(parse_task_set(good.substr(0, good.size() - 4), "t.txt"), Contains("unexpected end of file"));
  CHECK_THROWS_WITH(load_task_set("/nonexistent/tasks.txt"), Contains("cannot open task set file"));
  // Names that would not read back are refused before the file is touched.
  std::vector<ProMP<double>> models{tasks.model(0)};
  CHECK_THROWS_WITH(format_task_set(TaskSet<double>(models, {"two\nlines"})), Contains("task names must be"));
  CHECK_THROWS_WITH(format_task_set(TaskSet<double>(models, {" padded"})), Contains("task names must be"));
}

TEST_CASE("mutated task set files are loaded or refused with an Error, and a predictor on what is loaded gives finite references",
          "[model_file][task_set_file][errors]") {
  LearningSettings s;
  s.bases = 6;
  std::vector<ProMP<double>> models;
  for (int k = 0; k < 2; ++k) models.push_back(learn_promp(test::shape_demos(k, 3, 60 + k, 1.0, 1.5, 2), s));
  const std::string good = format_task_set(TaskSet<double>(std::move(models), {"a", "b"}, 51));
  test::TextMutator mutate(29, "0123456789.-+e \n");
  int loaded = 0, refused = 0, ticked = 0;
  for (int trial = 0; trial < 800; ++trial) {
    const std::string text = mutate(good);
    const auto tasks = test::read_or_refused(
        [](const std::string& t, const std::string& source) { return parse_task_set(t, source); }, text, "mutant.tasks", refused);
    if (!tasks) continue;
    ++loaded;
    CAPTURE(trial, text);
    const Eigen::Index n = tasks->signals();
    std::optional<PrescientPredictor<double>> predictor;
    try {
      predictor.emplace(*tasks);
    } catch (const Error&) {
      continue;  // a model the predictor's settings cannot use is refused with an Error
    }
    // A short motion along the first task's mean: the references are finite whatever was loaded.
    Eigen::VectorXd reference = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < 150; ++k) {
      const double t = 0.01 * k;
      Packet<double> p{std::uint64_t(k), t, t + 0.2, tasks->model(0).mean_at(std::min(1.0, t / 1.25))};
      if (k >= 20) static_cast<void>(predictor->receive(p, t + 0.2));
      if (!is_error(predictor->tick(t + 0.2, reference))) REQUIRE(reference.allFinite());
    }
    ++ticked;
  }
  CHECK(loaded > 50);  // the mutants reach both outcomes
  CHECK(refused > 300);
  CHECK(ticked > 30);
}
