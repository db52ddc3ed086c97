// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Pipeline benchmark: one prescient-predictor tick (receive the arrived packets,
/// recognise, time-modulate, condition, anticipate, blend) with 10 tasks of 20 signals × 20
/// basis functions, streamed through a 0.75 s ± 0.3 s channel at 100 Hz; and the same tick
/// with other duration estimates, without the demonstrations' continuation, or without velocity
/// matching; and one exchange into each clock-offset estimator.
#include <prescient/channel/packet_queue.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/learn.hpp>

#include "harness.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>
#include <vector>

using namespace prescient;

namespace {
/// Task k: 20 smooth signals, a task-specific direction and bulge; durations 2–3 s.
std::vector<Demonstration> task_demos(int k, int demos, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Demonstration> out;
  for (int i = 0; i < demos; ++i) {
    const double duration = 2.5 + 0.5 * u(rng), a = 0.1 * u(rng);
    const int t = int(duration * 100) + 1;
    Demonstration d;
    for (int n = 0; n < 20; ++n) d.names.push_back("q" + std::to_string(n));
    d.time_s = Eigen::VectorXd::LinSpaced(t, 0.0, duration);
    d.values.resize(t, 20);
    for (int j = 0; j < t; ++j) {
      const double s = double(j) / (t - 1), e = s * s * (3 - 2 * s);
      for (int n = 0; n < 20; ++n)
        d.values(j, n) = 10 * std::cos(0.6 * k + 0.3 * n) * e * (1 + a) + 3 * std::sin(M_PI * s * (1 + 0.1 * n)) * std::sin(k + n);
    }
    out.push_back(d);
  }
  return out;
}
}  // namespace

int main() {
  std::vector<ProMP<double, 20>> models;
  std::vector<std::string> names;
  for (int k = 0; k < 10; ++k) {
    models.push_back(learn_promp<double, 20>(task_demos(k, 6, 10 + k)));
    names.push_back("task" + std::to_string(k));
  }
  const TaskSet<double, 20> tasks(std::move(models), names);
  // The library default (the predictive score, the demonstrations' continuation blended in), then
  // the marginal likelihood, then the fit alone, then the default without the continuation, then
  // without velocity matching; last the paper's method (PaperPredictorParts,
  // PredictorSettings::paper()) on per-signal ProMPs without phase variability.
  std::vector<double> us[6];
  long predicting = 0, ticks = 0;
  const auto stream = [&](auto& predictor, std::vector<double>& out, bool count) {
    DelayedChannel<double> channel(DelayModel::paper(0.75), 1, 1024, 20);
    Eigen::VectorXd y(20), reference(20);
    for (int motion = 0; motion < 20; ++motion) {
      const auto demo = task_demos(motion % 10, 1, 1000 + motion)[0];
      predictor.reset();
      const double t0 = 100.0 * motion;
      for (Eigen::Index k = 0; k < demo.samples() + 150; ++k) {
        const double now = t0 + 0.01 * double(k);
        y = demo.values.row(std::min(k, demo.samples() - 1)).transpose();
        static_cast<void>(channel.send(now, y));
        const auto a = std::chrono::steady_clock::now();
        channel.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); });
        const bool ok = predictor.tick(now, reference) == Status::ok;
        const auto b = std::chrono::steady_clock::now();
        out.push_back(std::chrono::duration<double, std::micro>(b - a).count());
        if (count) {
          predicting += ok;
          ++ticks;
        }
        bench::keep(reference);
      }
    }
  };
  for (const int timing : {0, 1, 2, 3, 4}) {
    PredictorSettings ps;
    if (timing == 1) ps.marginal_timing = MarginalTimingSettings{};
    if (timing == 2) ps.grid_timing = false;
    if (timing == 3) ps.continuation_weight = 0;
    if (timing == 4) ps.velocity_horizon_s = 0;
    PrescientPredictor<double, 20> predictor(tasks, ps);
    stream(predictor, us[timing], timing == 0);
  }
  {
    LearningSettings paper_learning;
    paper_learning.coupling = Coupling::per_signal;
    paper_learning.phase_sigma = 0;
    std::vector<ProMP<double, 20>> per_signal;
    for (int k = 0; k < 10; ++k) per_signal.push_back(learn_promp<double, 20>(task_demos(k, 6, 10 + k), paper_learning));
    const TaskSet<double, 20> paper_tasks(std::move(per_signal), names);
    PrescientPredictor<double, 20, PaperPredictorParts<double, 20>> predictor(paper_tasks, PredictorSettings::paper());
    stream(predictor, us[5], false);
  }
  // Bursts: the channel's packets are held for 2 s from 1 s into each motion, then delivered
  // at once (about 200 packets); the tick that receives them, and the 50 ticks after it.
  std::vector<double> burst_us, after_us;
  {
    PrescientPredictor<double, 20> predictor(tasks, PredictorSettings{});
    DelayedChannel<double> channel(DelayModel::paper(0.75), 2, 1024, 20);
    std::vector<Packet<double>> held;
    held.reserve(1024);
    Eigen::VectorXd y(20), reference(20);
    for (int motion = 0; motion < 20; ++motion) {
      const auto demo = task_demos(motion % 10, 1, 2000 + motion)[0];
      predictor.reset();
      const double t0 = 100.0 * motion;
      long since = -1;
      for (Eigen::Index k = 0; k < demo.samples() + 150; ++k) {
        const double now = t0 + 0.01 * double(k);
        y = demo.values.row(std::min(k, demo.samples() - 1)).transpose();
        static_cast<void>(channel.send(now, y));
        const bool out = now - t0 >= 1.0 && now - t0 < 3.0;
        const auto a = std::chrono::steady_clock::now();
        channel.receive(now, [&](const Packet<double>& p) {
          if (out) held.push_back(p);
          else static_cast<void>(predictor.receive(p, now));
        });
        const bool released = !out && !held.empty();
        if (released) {
          for (const auto& p : held) static_cast<void>(predictor.receive(p, now));
          held.clear();
        }
        static_cast<void>(predictor.tick(now, reference));
        const auto b = std::chrono::steady_clock::now();
        const double tick_us = std::chrono::duration<double, std::micro>(b - a).count();
        if (released) {
          burst_us.push_back(tick_us);
          since = 0;
        } else if (since >= 0 && ++since <= 50) {
          after_us.push_back(tick_us);
        }
        bench::keep(reference);
      }
    }
  }
  std::printf("Predictor benchmark: 10 tasks x 20 signals x 20 basis functions, 6 demos each,\n"
              "0.75 s +- 0.3 s forward delay, 100 Hz; 20 motions, %ld ticks (%.0f %% of them predicting)\n\n",
              ticks, 100.0 * double(predicting) / double(ticks));
  bench::print_header();
  bench::print_row("tick: receive + recognise + time-modulate + condition + blend", bench::summarise(us[0]));
  bench::print_row("tick, duration by the marginal likelihood instead", bench::summarise(us[1]));
  bench::print_row("tick, duration by the fit alone (grid_timing off)", bench::summarise(us[2]));
  bench::print_row("tick, without the demonstrations' continuation", bench::summarise(us[3]));
  bench::print_row("tick, without velocity matching", bench::summarise(us[4]));
  bench::print_row("tick, the paper's method (PaperPredictorParts, per-signal)", bench::summarise(us[5]));
  bench::print_row("tick receiving a burst of ~200 packets (2 s outage)", bench::summarise(burst_us));
  bench::print_row("the 50 ticks after the burst", bench::summarise(after_us));

  // The clock-offset estimators, one request/response exchange each, through 0.75 s ± 0.1 s
  // each way; the drifting one with its window of 256 exchanges full. The exchanges are drawn
  // before the timing.
  std::mt19937 clock_rng(3);
  std::normal_distribution<double> one_way(0.75, 0.1);
  std::vector<std::array<double, 4>> exchanges(20256);
  for (std::size_t i = 0; i < exchanges.size(); ++i) {
    const double t1 = 0.5 * double(i), t2 = t1 + std::max(0.0, one_way(clock_rng)) + 42.0 + 5e-5 * t1;
    exchanges[i] = {t1, t2, t2 + 0.001, t2 + 0.001 - 42.0 - 5e-5 * t1 + std::max(0.0, one_way(clock_rng))};
  }
  ClockOffsetEstimator best;
  DriftingClockOffsetEstimator<> line;
  for (std::size_t i = 0; i < 256; ++i) line.add_exchange(exchanges[i][0], exchanges[i][1], exchanges[i][2], exchanges[i][3]);
  const auto line_timing = bench::time_each(20000, [&](std::size_t i) {
    const auto& e = exchanges[256 + i];
    line.add_exchange(e[0], e[1], e[2], e[3]);
    bench::keep(line.offset_at(e[3]));
  });
  const auto best_timing = bench::time_each(20000, [&](std::size_t i) {
    const auto& e = exchanges[i];
    best.add_exchange(e[0], e[1], e[2], e[3]);
    bench::keep(best.offset_s);
  });
  bench::print_row("clock offset, one exchange: DriftingClockOffsetEstimator", line_timing);
  bench::print_row("clock offset, one exchange: ClockOffsetEstimator", best_timing);

  // The packet queue between a network thread and the control thread, 20-signal packets: a
  // push and the drain of that packet on one thread; then the time from a push on one thread
  // to the drain's callback on another that spins on drain() (one packet in flight at a time).
  PacketQueue<double> queue(256, 20);
  Eigen::VectorXd values = Eigen::VectorXd::Random(20);
  double sink = 0;
  const auto take = [&](const Packet<double>& p) noexcept { sink += p.values(19); };
  const auto one_thread = bench::time_each(20000, [&](std::size_t i) {
    static_cast<void>(queue.push(i, 0.01 * double(i), 0.01 * double(i) + 0.5, values));
    queue.drain(take);
  });
  using Clock = std::chrono::steady_clock;
  constexpr std::size_t handoffs = 20000;
  std::vector<Clock::time_point> pushed_at(handoffs);
  std::vector<double> handoff_us(handoffs);
  std::atomic<std::size_t> taken{0};
  std::thread consumer([&] {
    const auto time_it = [&](const Packet<double>& p) noexcept {
      handoff_us[p.sequence] = std::chrono::duration<double, std::micro>(Clock::now() - pushed_at[p.sequence]).count();
      taken.store(p.sequence + 1, std::memory_order_release);
    };
    while (taken.load(std::memory_order_relaxed) < handoffs) queue.drain(time_it);
  });
  for (std::size_t i = 0; i < handoffs; ++i) {
    while (taken.load(std::memory_order_acquire) < i) {
    }
    pushed_at[i] = Clock::now();
    static_cast<void>(queue.push(i, 0.01 * double(i), 0.01 * double(i) + 0.5, values));
  }
  consumer.join();
  bench::keep(sink);
  bench::print_row("packet queue: push + drain of one packet, one thread", one_thread);
  bench::print_row("packet queue: push to the callback on another thread", bench::summarise(handoff_us));
  return 0;
}
