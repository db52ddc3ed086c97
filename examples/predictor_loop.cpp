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
///                    [--clock-offset S] [--clock-drift PPM] [--ticks-per-unit K] [--real-time]
///                    [--save-models FILE] [--models FILE]
///
/// DIR defaults to the repository's tiny synthetic set, the signals to all its columns, N
/// (1-based) to each task's last demonstration, the delay to 0.75 s with the paper's jitter of
/// 2/5 of it. With --clock-offset or --clock-drift the operator's clock is not the robot's: it
/// is S seconds behind and runs PPM parts per million slow. The operator stamps its packets
/// with its own clock; the robot asks it for the time every 0.5 s through the same network
/// (request/response exchanges, from 40 s before the first trial on) and adds the offset that
/// a DriftingClockOffsetEstimator gives to every stamp.
///
/// With --real-time the loop runs on the wall clock, as it would on a robot: a network thread
/// sends the operator's samples every 10 ms, polls the simulated network every millisecond and
/// hands what has arrived, stamped with the robot clock (std::chrono::steady_clock), to the
/// control thread through a PacketQueue; the control thread wakes every 10 ms, drains the
/// queue into the predictor and ticks it. The program then also prints how late the control
/// thread woke and what the queue refused. It takes as long as the motions do.
///
/// --save-models FILE saves the learned task set (save_task_set()); --models FILE loads one
/// instead of learning (load_task_set(), what a robot does at start-up). It must hold the data's
/// tasks in their order, over the same signals; the held-out demonstrations are still streamed.
#include "cli.hpp"

#include <prescient/prescient.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <numeric>
#include <random>
#include <string>
#include <thread>
#include <vector>

using namespace prescient;

namespace {

struct Options {
  std::string data = PRESCIENT_TINY_DATA_DIR;
  std::vector<std::string> signals;  // empty: all
  long test_demo = 0;  // 0: the last of each task
  double delay_s = 0.75;
  long seed = 1;
  double clock_offset_s = 0;    // robot − operator clock at robot time 0
  double clock_drift_ppm = 0;   // how much slower the operator's clock runs
  double ticks_per_unit = 0;    // blending ramp (Eq. 20) for every signal; 0: the library default
  bool real_time = false;       // a network thread and a control thread on the wall clock
  std::string models;           // a saved task set to load instead of learning
  std::string save_models;      // where to save the task set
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

/// One trial's score: the robot's command against what the operator does now, tick by tick, and
/// the predictor's changes of mode as they happen.
class TrialScore {
 public:
  TrialScore(const TaskSet<double>& tasks, const Demonstration& op)
      : tasks_(tasks), op_(op), now_value_(tasks.signals()),
        sq_predicted_(Eigen::ArrayXd::Zero(tasks.signals())), sq_delayed_(sq_predicted_) {}

  /// One tick at robot time `now`, motion time `t`, that gave `reference`.
  void add(const PrescientPredictor<double>& predictor, double t, double now, const Eigen::VectorXd& reference) {
    const PredictorState& s = predictor.state();
    if (s.mode != mode_ || s.soft != soft_) {
      std::printf("  %6.2f s  %s", now, mode_name(s.mode));
      if (s.soft) std::printf(", anticipating from the task posterior");
      if (s.task >= 0) std::printf(": task '%s', duration %.2f s", tasks_.name(s.task).c_str(), s.duration_s);
      std::printf("\n");
      mode_ = s.mode;
      soft_ = s.soft;
      if (decided_ < 0 && s.task >= 0) decided_ = s.task;
    }
    op_.value_at(t, now_value_);  // what the operator does now
    sq_predicted_ += (reference - now_value_).array().square();
    sq_delayed_ += (predictor.receiver().newest() - now_value_).array().square();
    ++ticks_;
  }
  [[nodiscard]] long ticks() const noexcept { return ticks_; }
  [[nodiscard]] Eigen::Index decided() const noexcept { return decided_; }
  /// RMS per signal, averaged over the signals: with the predictor, and of the newest sample.
  [[nodiscard]] double with_predictor() const { return (sq_predicted_ / double(ticks_)).sqrt().mean(); }
  [[nodiscard]] double delayed() const { return (sq_delayed_ / double(ticks_)).sqrt().mean(); }

 private:
  const TaskSet<double>& tasks_;
  const Demonstration& op_;
  Eigen::VectorXd now_value_;
  Eigen::ArrayXd sq_predicted_, sq_delayed_;
  long ticks_ = 0;
  Eigen::Index decided_ = -1;
  PredictorMode mode_ = PredictorMode::waiting;
  bool soft_ = false;
};

/// What the loops measure besides the score.
struct LoopFigures {
  double tick_sum_us = 0, tick_max_us = 0;
  long timed = 0;
  double clock_error_sum_s = 0, clock_error_max_s = 0;
  long clock_errors = 0;
  std::vector<double> late_ms;  // --real-time: how late the control thread woke, per period
  std::uint64_t refused = 0;    // --real-time: packets the queue refused (full)

  void add_tick(double us) {
    tick_sum_us += us, tick_max_us = std::max(tick_max_us, us);
    ++timed;
  }
  void add_clock_error(double e) {
    clock_error_sum_s += std::abs(e), clock_error_max_s = std::max(clock_error_max_s, std::abs(e));
    ++clock_errors;
  }
};

/// Everything a trial needs.
struct Trial {
  const TaskSet<double>& tasks;
  const Demonstration& op;
  PrescientPredictor<double>& predictor;
  OperatorClock& clock;
  DelayedChannel<double>& channel;
  double session_s;  // robot time at the trial's start
};

/// The loop on simulated time: at each period the operator sends, then the robot takes in what
/// has arrived and ticks. Returns the periods it ran.
long run_simulated(Trial& trial, TrialScore& score, LoopFigures& figures) {
  const double period = trial.predictor.settings().period_s;
  const Eigen::Index signals = trial.tasks.signals();
  Eigen::VectorXd command(signals), reference(signals);
  const long sends = long(std::floor(trial.op.duration_s() / period)) + 1;
  long i = 0;
  for (; i < sends || trial.channel.in_flight() > 0; ++i) {
    const double t = double(i) * period, now = trial.session_s + t;  // the motion's time; the robot's clock
    // Operator side: send the current sample, stamped with its own clock.
    if (i < sends) {
      trial.op.value_at(t, command);
      if (is_error(trial.channel.send(trial.clock.at(now), command))) throw Error("the simulated network is full");
    }
    // Robot side, once per control period: take in every packet that has arrived, then tick.
    const auto start = std::chrono::steady_clock::now();
    const double offset = trial.clock.unsynchronised() ? trial.clock.offset_estimate(now) : 0.0;
    trial.channel.receive(trial.clock.at(now),
                          [&](const Packet<double>& p) { static_cast<void>(trial.predictor.receive(p, now, offset)); });
    const Status status = trial.predictor.tick(now, reference);
    figures.add_tick(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - start).count());
    if (status == Status::warming_up) continue;  // nothing has arrived yet: hold the robot still
    // ... send `reference` to the whole-body controller here ...
    if (trial.clock.unsynchronised()) figures.add_clock_error(offset - trial.clock.offset(now));
    score.add(trial.predictor, t, now, reference);
  }
  return i;
}

/// The loop on the wall clock, on two threads. The network thread sends the operator's sample
/// every period into the simulated network, polls it every millisecond and pushes each packet
/// that has arrived, stamped with the robot clock, into the queue. The control thread wakes
/// every period, drains the queue into the predictor (each packet at its arrival time) and
/// ticks. Only the control thread touches the predictor. Returns the periods it ran.
long run_real_time(Trial& trial, TrialScore& score, LoopFigures& figures, PacketQueue<double>& queue) {
  using clock = std::chrono::steady_clock;
  const double period = trial.predictor.settings().period_s;
  const Eigen::Index signals = trial.tasks.signals();
  const long sends = long(std::floor(trial.op.duration_s() / period)) + 1;
  const auto seconds = [](clock::duration d) { return std::chrono::duration<double>(d).count(); };
  const auto after = [](double s) { return std::chrono::duration_cast<clock::duration>(std::chrono::duration<double>(s)); };
  const clock::time_point start = clock::now() + std::chrono::milliseconds(20);  // both threads start together
  std::atomic<bool> done{false}, full{false};
  std::atomic<std::uint64_t> refused{0};

  // The network thread: the operator's side and the network. It uses the channel and the
  // clock's const at() alone; the control thread never touches the channel.
  std::thread network([&] {
    Eigen::VectorXd command(signals);
    long sent = 0;
    for (long poll = 0;; ++poll) {
      std::this_thread::sleep_until(start + std::chrono::milliseconds(poll));
      const double t = seconds(clock::now() - start), now = trial.session_s + t;
      for (; sent < sends && double(sent) * period <= t; ++sent) {  // every sample due by now
        const double sample_t = double(sent) * period;
        trial.op.value_at(sample_t, command);
        if (is_error(trial.channel.send(trial.clock.at(trial.session_s + sample_t), command))) full = true;
      }
      trial.channel.receive(trial.clock.at(now), [&](const Packet<double>& p) {
        if (queue.push(p.sequence, p.send_time_s, now, p.values) == Status::capacity_exceeded) ++refused;
      });
      if (sent == sends && trial.channel.in_flight() == 0) break;
    }
    done.store(true, std::memory_order_release);
  });

  Eigen::VectorXd reference(signals);
  long k = 0;
  for (;; ++k) {
    std::this_thread::sleep_until(start + after(double(k) * period));
    const clock::time_point woke = clock::now();
    figures.late_ms.push_back(1e3 * (seconds(woke - start) - double(k) * period));
    const double t = seconds(woke - start), now = trial.session_s + t;
    const bool finished = done.load(std::memory_order_acquire);  // then the drain below sees every packet
    const double offset = trial.clock.unsynchronised() ? trial.clock.offset_estimate(now) : 0.0;
    queue.drain([&](const Packet<double>& p) noexcept {
      static_cast<void>(trial.predictor.receive(p, p.arrival_time_s, offset));
    });
    const Status status = trial.predictor.tick(now, reference);
    figures.add_tick(std::chrono::duration<double, std::micro>(clock::now() - woke).count());
    if (status != Status::warming_up) {
      // ... send `reference` to the whole-body controller here ...
      if (trial.clock.unsynchronised()) figures.add_clock_error(offset - trial.clock.offset(now));
      score.add(trial.predictor, t, now, reference);
    }
    if (finished) break;
  }
  network.join();
  if (full) throw Error("the simulated network is full");  // as on simulated time (not thrown on the thread)
  figures.refused += refused.load();
  return k + 1;
}

}  // namespace

const char* const usage =
    "usage: predictor_loop [--data DIR] [--signals a,b,...] [--test-demo N] [--delay S]\n"
    "                      [--seed N] [--clock-offset S] [--clock-drift PPM] [--ticks-per-unit K]\n"
    "                      [--real-time] [--save-models FILE] [--models FILE]\n";

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    try {
      if (a == "--real-time") {
        o.real_time = true;
        continue;
      }
      if (a != "--data" && a != "--signals" && a != "--test-demo" && a != "--delay" && a != "--seed" &&
          a != "--clock-offset" && a != "--clock-drift" && a != "--ticks-per-unit" && a != "--models" &&
          a != "--save-models")
        throw Error("unknown option " + a);
      if (i + 1 >= argc) throw Error(a + " needs a value");
      const std::string v = argv[++i];
      if (a == "--data") o.data = v;
      else if (a == "--models") o.models = v;
      else if (a == "--save-models") o.save_models = v;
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
    // --models: the task set learned and saved before (--save-models), as a robot loads it at
    // start-up; it must hold the data's tasks, in their order, over the same signals.
    const TaskSet<double> tasks = o.models.empty() ? learn_task_set(training) : load_task_set(o.models);
    if (!o.models.empty()) {
      std::vector<std::string> names;
      for (const Task& task : training) names.push_back(task.name);
      const auto listed = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& n : v) s += (s.empty() ? "'" : ", '") + n + "'";
        return s;
      };
      if (tasks.names() != names)
        throw Error("--models " + o.models + ": its tasks are " + listed(tasks.names()) + ", the data's " + listed(names));
      if (tasks.model(0).names() != operators.front().names)
        throw Error("--models " + o.models + ": its signals are " + listed(tasks.model(0).names()) + ", the data's " +
                    listed(operators.front().names));
    }
    if (!o.save_models.empty()) {
      save_task_set(o.save_models, tasks);
      std::printf("task set saved to %s\n", o.save_models.c_str());
    }
    const Eigen::Index signals = tasks.signals();

    // Setup: everything the loop uses is allocated here.
    PredictorSettings settings;
    settings.compensation = Compensation::forward;  // command what the operator does now (Eq. 17)
    if (o.ticks_per_unit > 0) settings.ticks_per_unit = Eigen::VectorXd::Constant(signals, o.ticks_per_unit);
    PrescientPredictor<double> predictor(tasks, settings);
    const double period = settings.period_s;
    const DelayModel network = DelayModel::paper(o.delay_s);
    const auto capacity = std::size_t(std::ceil((o.delay_s + 1.0) * 2.0 / period)) + 64;
    OperatorClock clock(o, network, std::uint64_t(o.seed) * 1000 + 999);
    PacketQueue<double> queue(256, signals);  // --real-time: 2.5 s of packets, should the control loop stall
    LoopFigures figures;
    if (o.real_time) {
      double longest_s = 0;
      for (const Demonstration& op : operators) longest_s = std::max(longest_s, op.duration_s());
      figures.late_ms.reserve(operators.size() * std::size_t((longest_s + o.delay_s + 2.0) / period));
    }
    double session_s = 0;  // robot time at a trial's start (with one clock, every trial starts at 0)

    int recognised = 0;
    double sum_ratio = 0;
    int ratios = 0;
    for (std::size_t k = 0; k < operators.size(); ++k) {
      const Demonstration& op = operators[k];
      DelayedChannel<double> channel(network, std::uint64_t(o.seed) * 1000 + k, capacity, signals);
      predictor.reset();
      std::printf("%s (%.2f s, task '%s'):\n", op.source.c_str(), op.duration_s(), tasks.name(Eigen::Index(k)).c_str());
      TrialScore score(tasks, op);
      Trial trial{tasks, op, predictor, clock, channel, session_s};
      const long periods = o.real_time ? run_real_time(trial, score, figures, queue) : run_simulated(trial, score, figures);
      if (clock.unsynchronised()) session_s += double(periods) * period + 1.0;  // the clocks go on; 1 s between trials
      if (score.ticks() == 0) throw Error(op.source + ": no packet arrived");
      const double with = score.with_predictor(), without = score.delayed();
      recognised += score.decided() == Eigen::Index(k);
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
                  o.clock_offset_s, o.clock_drift_ppm,
                  1e3 * figures.clock_error_sum_s / double(std::max<long>(1, figures.clock_errors)),
                  1e3 * figures.clock_error_max_s);
    std::printf("receive + tick: mean %.1f us, worst %.1f us over %ld ticks (%zu tasks, %td signals, %td basis functions)\n",
                figures.tick_sum_us / double(std::max<long>(1, figures.timed)), figures.tick_max_us, figures.timed,
                operators.size(), signals, tasks.model(0).bases());
    if (o.real_time) {
      std::vector<double>& late = figures.late_ms;
      std::sort(late.begin(), late.end());
      const auto missed = std::count_if(late.begin(), late.end(), [&](double ms) { return ms > 1e3 * period; });
      std::printf("real time: the control thread woke %.2f ms late on average, %.2f ms at the 99th percentile, "
                  "%.2f ms at worst; %td of %zu periods missed; the queue refused %llu packets\n",
                  late.empty() ? 0.0 : std::accumulate(late.begin(), late.end(), 0.0) / double(late.size()),
                  late.empty() ? 0.0 : late[std::min(late.size() - 1, std::size_t(0.99 * double(late.size())))],
                  late.empty() ? 0.0 : late.back(), missed, late.size(), static_cast<unsigned long long>(figures.refused));
    }
  } catch (const std::exception& e) {  // an Error, or what the library passes on (std::bad_alloc)
    std::fprintf(stderr, "predictor_loop: %s\n",
                 cli::failure_message(e, "the ProMPs of these signals and their predictor do not fit; try --signals").c_str());
    return 1;
  }
  return 0;
}
