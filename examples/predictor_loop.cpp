// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The prescient predictor in a 100 Hz control loop, on your own demonstrations.
///
/// Learns one ProMP per task folder (DIR/<task>/<demo>.csv, header t,<signal>,...), holding one
/// demonstration of each task out. Each held-out demonstration then plays the operator: it is
/// sent at 100 Hz through a simulated delayed network, and the robot side receives what has
/// arrived and ticks the predictor. The program prints what the predictor does (recognition,
/// blending in, falling back), how far the robot's command is from what the operator does now,
/// with the predictor and with the newest received sample alone, and what a tick costs.
///
///     predictor_loop [--data DIR] [--signals a,b,...] [--test-demo N] [--delay S] [--seed N]
///
/// DIR defaults to the repository's tiny synthetic set, the signals to all its columns, N
/// (1-based) to each task's last demonstration, the delay to 0.75 s with the paper's jitter of
/// 2/5 of it.
#include "cli.hpp"

#include <prescient/prescient.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace prescient;

namespace {

const char* mode_name(PredictorMode m) {
  switch (m) {
    case PredictorMode::waiting: return "waiting";
    case PredictorMode::delayed: return "delayed";
    case PredictorMode::preparing: return "preparing";
    case PredictorMode::blending_in: return "blending in";
    case PredictorMode::predicting: return "predicting";
    case PredictorMode::falling_back: return "falling back";
  }
  return "?";
}

struct Options {
  std::string data = PRESCIENT_TINY_DATA_DIR;
  std::vector<std::string> signals;  // empty: all
  long test_demo = 0;  // 0: the last of each task
  double delay_s = 0.75;
  long seed = 1;
};

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    try {
      if (a != "--data" && a != "--signals" && a != "--test-demo" && a != "--delay" && a != "--seed")
        throw Error("unknown option " + a);
      if (i + 1 >= argc) throw Error(a + " needs a value");
      const std::string v = argv[++i];
      if (a == "--data") o.data = v;
      else if (a == "--signals") o.signals = cli::parse_names(a, v);
      else if (a == "--test-demo") o.test_demo = cli::parse_integer(a, v, 1, 100000);
      else if (a == "--delay") o.delay_s = cli::parse_real(a, v, 0, 10);
      else o.seed = cli::parse_integer(a, v, 0, 1000000);
    } catch (const Error& e) {
      std::fprintf(stderr, "predictor_loop: %s\nusage: predictor_loop [--data DIR] [--signals a,b,...] [--test-demo N] [--delay S]\n"
                   "                      [--seed N]\n",
                   e.what());
      return 2;
    }
  }
  try {
    // Offline: one ProMP per task from all its demonstrations but the held-out one.
    std::vector<Task> training = read_task_set(o.data, o.signals);
    std::vector<Demonstration> operators;  // the held-out demonstration of each task
    for (Task& task : training) {
      const long n = long(task.demonstrations.size());
      if (n < 2) throw Error("task '" + task.name + "' needs two demonstrations: one to learn from, one to stream");
      const long held = o.test_demo > 0 ? o.test_demo : n;
      if (held > n) throw Error("--test-demo " + std::to_string(held) + ": task '" + task.name + "' has " + std::to_string(n));
      operators.push_back(task.demonstrations[std::size_t(held - 1)]);
      task.demonstrations.erase(task.demonstrations.begin() + (held - 1));
    }
    const TaskSet<double> tasks = learn_task_set(training);
    const Eigen::Index signals = tasks.signals();

    // Setup: everything the loop uses is allocated here.
    PredictorSettings settings;
    settings.compensation = Compensation::forward;  // command what the operator does now (Eq. 17)
    PrescientPredictor<double> predictor(tasks, settings);
    const double period = settings.period_s;
    const DelayModel network = DelayModel::paper(o.delay_s);
    const auto capacity = std::size_t(std::ceil((o.delay_s + 1.0) * 2.0 / period)) + 64;
    Eigen::VectorXd command(signals), reference(signals), now_value(signals);

    int recognised = 0;
    double sum_ratio = 0, tick_sum_us = 0, tick_max_us = 0;
    long timed = 0;
    for (std::size_t k = 0; k < operators.size(); ++k) {
      const Demonstration& op = operators[k];
      DelayedChannel<double> channel(network, std::uint64_t(o.seed) * 1000 + k, capacity, signals);
      predictor.reset();
      std::printf("%s (%.2f s, task '%s'):\n", op.source.c_str(), op.duration_s(), tasks.name(Eigen::Index(k)).c_str());
      Eigen::ArrayXd sq_predicted = Eigen::ArrayXd::Zero(signals), sq_delayed = sq_predicted;
      long ticks = 0;
      Eigen::Index decided = -1;
      PredictorMode mode = PredictorMode::waiting;
      bool soft = false;
      const long sends = long(std::floor(op.duration_s() / period)) + 1;
      for (long i = 0; i < sends || channel.in_flight() > 0; ++i) {
        const double now = double(i) * period;
        // Operator side: send the current sample, stamped with its time.
        if (i < sends) {
          op.value_at(now, command);
          if (is_error(channel.send(now, command))) throw Error("the simulated network is full");
        }
        // Robot side, once per control period: take in every packet that has arrived, then tick.
        const auto start = std::chrono::steady_clock::now();
        channel.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); });
        const Status status = predictor.tick(now, reference);
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count();
        tick_sum_us += us;
        tick_max_us = std::max(tick_max_us, us);
        ++timed;
        if (status == Status::warming_up) continue;  // nothing has arrived yet: hold the robot still
        // ... send `reference` to the whole-body controller here ...

        const PredictorState& s = predictor.state();
        if (s.mode != mode || s.soft != soft) {
          std::printf("  %6.2f s  %s", now, mode_name(s.mode));
          if (s.soft) std::printf(", anticipating from the task posterior");
          if (s.task >= 0) std::printf(": task '%s', duration %.2f s", tasks.name(s.task).c_str(), s.duration_s);
          std::printf("\n");
          mode = s.mode;
          soft = s.soft;
          if (decided < 0 && s.task >= 0) decided = s.task;
        }
        op.value_at(now, now_value);  // what the operator does now
        sq_predicted += (reference - now_value).array().square();
        sq_delayed += (predictor.receiver().newest() - now_value).array().square();
        ++ticks;
      }
      if (ticks == 0) throw Error(op.source + ": no packet arrived");
      const double with = (sq_predicted / double(ticks)).sqrt().mean();
      const double without = (sq_delayed / double(ticks)).sqrt().mean();
      const double ratio = without > 0 ? with / without : 0.0;
      recognised += decided == Eigen::Index(k);
      sum_ratio += ratio;
      std::printf("  RMS error to the operator now: %.4g with the predictor, %.4g delayed (ratio %.3f)\n", with, without,
                  ratio);
    }
    std::printf("%d of %zu recognised, mean ratio %.3f (%.2f s mean forward delay, jitter %.2f s)\n", recognised,
                operators.size(), sum_ratio / double(operators.size()), network.mean_s, 3 * network.sigma_s);
    std::printf("receive + tick: mean %.1f us, worst %.1f us over %ld ticks (%zu tasks, %td signals, %td basis functions)\n",
                tick_sum_us / double(std::max<long>(1, timed)), tick_max_us, timed, operators.size(), signals,
                tasks.model(0).bases());
  } catch (const Error& e) {
    std::fprintf(stderr, "predictor_loop: %s\n", e.what());
    return 1;
  }
  return 0;
}
