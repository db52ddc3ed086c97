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
///                    [--clock-offset S] [--clock-drift PPM] [--ticks-per-unit K]
///
/// DIR defaults to the repository's tiny synthetic set, the signals to all its columns, N
/// (1-based) to each task's last demonstration, the delay to 0.75 s with the paper's jitter of
/// 2/5 of it. With --clock-offset or --clock-drift the operator's clock is not the robot's: it
/// is S seconds behind and runs PPM parts per million slow. The operator stamps its packets
/// with its own clock; the robot asks it for the time every 0.5 s through the same network
/// (request/response exchanges, from 40 s before the first trial on) and adds the offset that
/// a DriftingClockOffsetEstimator gives to every stamp.
#include "cli.hpp"

#include <prescient/prescient.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <random>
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
  double clock_offset_s = 0;    // robot − operator clock at robot time 0
  double clock_drift_ppm = 0;   // how much slower the operator's clock runs
  double ticks_per_unit = 0;    // blending ramp (Eq. 20) for every signal; 0: the library default
};

/// The operator's clock at robot time `r`, and the robot's side of its time exchanges with the
/// operator: every `interval_s` of robot time a request goes out, the operator stamps it on
/// arrival and answers at once, and the answer comes back; each way takes a delay drawn from
/// the network model. The estimator runs on the robot: its "sender" is the robot.
class OperatorClock {
 public:
  OperatorClock(const Options& o, const DelayModel& network, std::uint64_t seed)
      : behind_s_(o.clock_offset_s), rate_(1.0 - 1e-6 * o.clock_drift_ppm), network_(network), rng_(seed) {
    pending_.reserve(256);
  }
  [[nodiscard]] bool unsynchronised() const noexcept { return behind_s_ != 0 || rate_ != 1; }
  [[nodiscard]] double at(double robot_s) const noexcept { return robot_s * rate_ - behind_s_; }
  /// Robot − operator clock now, as the robot knows it (the exchanges answered by `robot_s`).
  [[nodiscard]] double offset_estimate(double robot_s) noexcept {
    while (next_request_s_ <= robot_s) {  // requests sent by now
      const double t1 = next_request_s_, up = one_way(), t2 = at(t1 + up), t3 = at(t1 + up + 0.001);
      pending_.push_back({t1, t2, t3, t1 + up + 0.001 + one_way()});
      next_request_s_ += interval_s;
    }
    for (;;) {  // answers received by now, in the order they arrived (a jittery network reorders them)
      auto first = std::min_element(pending_.begin(), pending_.end(), [](const auto& a, const auto& b) { return a[3] < b[3]; });
      if (first == pending_.end() || (*first)[3] > robot_s) break;
      estimator_.add_exchange((*first)[0], (*first)[1], (*first)[2], (*first)[3]);
      pending_.erase(first);
    }
    return -estimator_.offset_at(robot_s);  // the estimator's offset is operator − robot
  }
  /// The true robot − operator clock at robot time `robot_s`.
  [[nodiscard]] double offset(double robot_s) const noexcept { return robot_s - at(robot_s); }
  static constexpr double interval_s = 0.5;

 private:
  double one_way() noexcept { return std::max(network_.min_delay_s, network_.mean_s + network_.sigma_s * normal_(rng_)); }
  double behind_s_, rate_;
  DelayModel network_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::vector<std::array<double, 4>> pending_;
  double next_request_s_ = -40.0;
  DriftingClockOffsetEstimator<> estimator_;
};

}  // namespace

const char* const usage =
    "usage: predictor_loop [--data DIR] [--signals a,b,...] [--test-demo N] [--delay S]\n"
    "                      [--seed N] [--clock-offset S] [--clock-drift PPM] [--ticks-per-unit K]\n";

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    try {
      if (a != "--data" && a != "--signals" && a != "--test-demo" && a != "--delay" && a != "--seed" &&
          a != "--clock-offset" && a != "--clock-drift" && a != "--ticks-per-unit")
        throw Error("unknown option " + a);
      if (i + 1 >= argc) throw Error(a + " needs a value");
      const std::string v = argv[++i];
      if (a == "--data") o.data = v;
      else if (a == "--signals") o.signals = cli::parse_names(a, v);
      else if (a == "--test-demo") o.test_demo = cli::parse_integer(a, v, 1, 100000);
      else if (a == "--delay") o.delay_s = cli::parse_real(a, v, 0, 10);
      else if (a == "--clock-offset") o.clock_offset_s = cli::parse_real(a, v, -1e6, 1e6);
      else if (a == "--clock-drift") o.clock_drift_ppm = cli::parse_real(a, v, -1000, 1000);
      else if (a == "--ticks-per-unit") {
        o.ticks_per_unit = cli::parse_real(a, v, 0, 1e6);
        if (!(o.ticks_per_unit > 0)) throw Error("--ticks-per-unit: expected a number above 0, got '" + v + "'");
      }
      else o.seed = cli::parse_integer(a, v, 0, 1000000);
    } catch (const Error& e) {
      std::fprintf(stderr, "predictor_loop: %s\n%s", e.what(), usage);
      return 2;
    }
  }
  try {
    // Offline: one ProMP per task from all its demonstrations but the held-out one.
    std::vector<Task> training = read_task_set(o.data, o.signals);
    cli::warn_unusual_durations("predictor_loop", training);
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
    if (o.ticks_per_unit > 0) settings.ticks_per_unit = Eigen::VectorXd::Constant(signals, o.ticks_per_unit);
    PrescientPredictor<double> predictor(tasks, settings);
    const double period = settings.period_s;
    const DelayModel network = DelayModel::paper(o.delay_s);
    const auto capacity = std::size_t(std::ceil((o.delay_s + 1.0) * 2.0 / period)) + 64;
    Eigen::VectorXd command(signals), reference(signals), now_value(signals);
    OperatorClock clock(o, network, std::uint64_t(o.seed) * 1000 + 999);
    // Robot time at a trial's start (with one clock, every trial starts at 0); the offset's errors.
    double session_s = 0, worst_clock_error_s = 0, sum_clock_error_s = 0;

    int recognised = 0;
    double sum_ratio = 0, tick_sum_us = 0, tick_max_us = 0;
    int ratios = 0;
    long timed = 0, scored = 0;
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
      long i = 0;
      for (; i < sends || channel.in_flight() > 0; ++i) {
        const double t = double(i) * period, now = session_s + t;  // the motion's time; the robot's clock
        // Operator side: send the current sample, stamped with its own clock.
        if (i < sends) {
          op.value_at(t, command);
          if (is_error(channel.send(clock.at(now), command))) throw Error("the simulated network is full");
        }
        // Robot side, once per control period: take in every packet that has arrived, then tick.
        const auto start = std::chrono::steady_clock::now();
        const double offset = clock.unsynchronised() ? clock.offset_estimate(now) : 0.0;
        channel.receive(clock.at(now), [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now, offset)); });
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
        if (clock.unsynchronised()) {
          worst_clock_error_s = std::max(worst_clock_error_s, std::abs(offset - clock.offset(now)));
          sum_clock_error_s += std::abs(offset - clock.offset(now));
        }
        op.value_at(t, now_value);  // what the operator does now
        sq_predicted += (reference - now_value).array().square();
        sq_delayed += (predictor.receiver().newest() - now_value).array().square();
        ++ticks;
        ++scored;
      }
      if (clock.unsynchronised()) session_s += double(i) * period + 1.0;  // the clocks go on; 1 s between trials
      if (ticks == 0) throw Error(op.source + ": no packet arrived");
      const double with = (sq_predicted / double(ticks)).sqrt().mean();
      const double without = (sq_delayed / double(ticks)).sqrt().mean();
      recognised += decided == Eigen::Index(k);
      std::printf("  RMS error to the operator now: %.4g with the predictor, %.4g delayed", with, without);
      if (without > 0) {  // with no delay there is nothing to compensate, and no ratio
        sum_ratio += with / without;
        ++ratios;
        std::printf(" (ratio %.3f)", with / without);
      }
      std::printf("\n");
    }
    std::printf("%d of %zu recognised, ", recognised, operators.size());
    if (ratios > 0) std::printf("mean ratio %.3f", sum_ratio / double(ratios));
    else std::printf("no ratio (nothing delayed)");
    std::printf(" (%.2f s mean forward delay, jitter %.2f s)\n", network.mean_s, 3 * network.sigma_s);
    if (clock.unsynchronised())
      std::printf("operator clock %g s behind, %g ppm slow: the offset's error %.1f ms on average, %.1f ms at worst\n",
                  o.clock_offset_s, o.clock_drift_ppm, 1e3 * sum_clock_error_s / double(std::max<long>(1, scored)),
                  1e3 * worst_clock_error_s);
    std::printf("receive + tick: mean %.1f us, worst %.1f us over %ld ticks (%zu tasks, %td signals, %td basis functions)\n",
                tick_sum_us / double(std::max<long>(1, timed)), tick_max_us, timed, operators.size(), signals,
                tasks.model(0).bases());
  } catch (const std::exception& e) {  // an Error, or what the library passes on (std::bad_alloc)
    std::fprintf(stderr, "predictor_loop: %s\n",
                 cli::failure_message(e, "the ProMPs of these signals and their predictor do not fit; try --signals").c_str());
    return 1;
  }
  return 0;
}
