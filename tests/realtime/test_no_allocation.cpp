// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Proves that the real-time paths allocate nothing after setup.
///
/// Built as its own executable with EIGEN_RUNTIME_NO_MALLOC (so every translation unit sees the
/// same Eigen configuration) and a heap-allocation counter.
#include "../support/allocation_counter.hpp"

#include <prescient/anticipation/prediction_composer.hpp>
#include <prescient/anticipation/soft_anticipation.hpp>
#include <prescient/pipeline/retimed_posterior.hpp>
#include <prescient/pipeline/sample_history.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>
#include <prescient/recognition/motion_monitor.hpp>

#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <random>
#include <utility>

using namespace prescient;

namespace {
/// Runs `body` with Eigen's malloc guard and the counter on; returns the allocations seen.
template <typename F>
long allocations_in(F&& body) {
  test::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  body();
  Eigen::internal::set_is_malloc_allowed(true);
  return scope.count();
}
}  // namespace

TEST_CASE("the allocation counter sees allocations", "[realtime]") {
  const long n = allocations_in([] {
    auto* v = new std::vector<double>(100);
    delete v;
  });
  CHECK(n >= 2);
}

TEMPLATE_TEST_CASE_SIG("folding observations in and predicting allocates nothing", "[realtime]", ((int M), M), 20,
                       Eigen::Dynamic) {
  const auto demos = test::correlated_demos(8, 12, 99);
  for (const Coupling coupling : {Coupling::full, Coupling::per_signal}) {
    LearningSettings s;
    s.bases = 20;
    s.coupling = coupling;
    const auto promp = learn_promp<double, M>(demos, s);
    ProMPConditioner<double, M> rt(promp);
    Eigen::VectorXd y(12), mean(12), var(12), noise = promp.noise_variance();
    Eigen::MatrixXd cov(12, 12);
    bool all_ok = true;
    const long count = allocations_in([&] {
      for (int tick = 0; tick < 500; ++tick) {
        if (tick == 250) rt.reset();
        const double z = (tick % 250) / 250.0;
        y = demos[3].values.row(tick % demos[3].samples()).transpose();
        all_ok &= rt.observe(z, y) == Status::ok;
        all_ok &= rt.observe(z, y, noise) == Status::ok;
        all_ok &= rt.observe_signal(tick % 12, z, y(0), 1e-3) == Status::ok;
        all_ok &= rt.mean_at(z, mean) == Status::ok;
        all_ok &= rt.mean_at(z + 0.01, mean) == Status::ok;
        all_ok &= rt.variance_at(z + 0.01, var) == Status::ok;
        all_ok &= rt.covariance_at(z + 0.01, cov) == Status::ok;
        all_ok &= rt.set_sample_spacing(tick % 2 ? 0.004 : 1.0) == Status::ok;
      }
    });
    CAPTURE(M, int(coupling));
    CHECK(all_ok);
    CHECK(count == 0);
  }
}

#include <prescient/anticipation/jump_absorber.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>

namespace {
/// Four synthetic tasks of 6 signals, 5 demonstrations each, for the predictor's tests.
TaskSet<double> four_shapes() {
  std::vector<ProMP<double>> models;
  std::vector<std::string> names;
  for (int k = 0; k < 4; ++k) {
    models.push_back(learn_promp(test::shape_demos(k, 5, 50 + k, 2.0, 3.0, 6)));
    names.push_back("shape" + std::to_string(k));
  }
  return TaskSet<double>(std::move(models), names);
}

/// Streams a 2.5 s performance of shape 2 (6 signals) into `predictor` through a 0.5 s channel
/// with 10 % loss and 10 % duplicates, for twice its length: the allocations seen, and the ticks
/// whose reference used the prediction.
template <typename Predictor>
std::pair<long, long> stream_shape(Predictor& predictor) {
  DelayModel m = DelayModel::paper(0.5);
  m.loss_probability = 0.1;
  m.duplicate_probability = 0.1;
  DelayedChannel<double> channel(m, 3, 512, 6);
  const auto demo = test::shape_demos(2, 1, 999, 2.5, 2.5, 6)[0];
  Eigen::VectorXd y(6), reference(Eigen::VectorXd::Zero(6));
  long predicting = 0;
  const long count = allocations_in([&] {
    for (long k = 0; k < 2 * demo.samples(); ++k) {
      const double now = 0.01 * double(k);
      y = demo.values.row(std::min(k, demo.samples() - 1)).transpose();
      static_cast<void>(channel.send(now, y));
      channel.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); });
      predicting += predictor.tick(now, reference) == Status::ok;
    }
  });
  return {count, predicting};
}
}  // namespace

TEST_CASE("a whole predictor tick (receive + recognise + condition + blend) allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  const bool spaced = GENERATE(false, true);
  const int timing = GENERATE(0, 1, 2);  // the fit, the predictive score (default), the likelihood
  // Both off; velocity matching alone; the defaults (the continuation's blend and velocity matching).
  const auto [continuation, velocity] = GENERATE(std::pair{0.0, 0.0}, std::pair{0.0, 0.25}, std::pair{0.4, 0.25});
  PredictorSettings ps;
  ps.continuation_weight = continuation;
  ps.velocity_horizon_s = velocity;
  ps.sample_spacing = spaced;
  ps.grid_timing = timing > 0;
  if (timing == 2) ps.marginal_timing = MarginalTimingSettings{};
  PrescientPredictor<double> predictor(tasks, ps);
  const auto [count, predicting] = stream_shape(predictor);
  CAPTURE(spaced, timing, continuation, velocity);
  CHECK(predicting > 50);  // the loop really recognised and predicted
  CHECK(count == 0);
}

TEST_CASE("a predictor with the paper's parts (Eq. (10) in the pipeline) allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  PredictorSettings ps = PredictorSettings::paper();
  ps.retime_interval_s = GENERATE(std::numeric_limits<double>::infinity(), 0.1);  // fixed, re-estimated
  PrescientPredictor<double, Eigen::Dynamic, PaperPredictorParts<double>> predictor(tasks, ps);
  const auto [count, predicting] = stream_shape(predictor);
  CAPTURE(ps.retime_interval_s);
  CHECK(predicting > 50);
  CHECK(count == 0);
}

TEST_CASE("falling back from a failed decision and re-deciding allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  PrescientPredictor<double> predictor(tasks);  // the defaults
  DelayedChannel<double> channel(DelayModel::paper(0.5), 3, 512, 6);
  const auto demo = test::shape_demos(2, 1, 999, 2.5, 2.5, 6)[0];
  // The operator starts as the demonstrations, then leaves them at the range of the motion per
  // second: the decided task diverges while the operator keeps moving, so it is ruled out and
  // the recognizer catches up (PredictorSettings::recognition_catch_up) to decide again.
  const double range = (demo.values.colwise().maxCoeff() - demo.values.colwise().minCoeff()).maxCoeff();
  const Eigen::Index leave = demo.samples() / 2;
  Eigen::VectorXd y(6), reference(Eigen::VectorXd::Zero(6));
  bool excluded = false;
  const long count = allocations_in([&] {
    for (long k = 0; k < 2 * demo.samples(); ++k) {
      const double now = 0.01 * double(k);
      y = demo.values.row(std::min(k, leave)).transpose();
      if (k > leave) y.array() += range * 0.01 * double(k - leave);
      static_cast<void>(channel.send(now, y));
      channel.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); });
      static_cast<void>(predictor.tick(now, reference));
      for (Eigen::Index t = 0; t < tasks.tasks(); ++t) excluded = excluded || predictor.recognizer().excluded(t);
    }
  });
  CHECK(excluded);  // the loop really ruled a decided task out
  CHECK(predictor.state().fallbacks >= 1);
  CHECK(count == 0);
}

TEST_CASE("following an operator side that restarts its packet numbering allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  PrescientPredictor<double> predictor(tasks);  // the defaults
  // The first sender until mid-motion, then a new one numbering from 0; both deliver.
  DelayedChannel<double> before(DelayModel::paper(0.5), 3, 512, 6), after(DelayModel::paper(0.5), 4, 512, 6);
  const auto demo = test::shape_demos(2, 1, 999, 2.5, 2.5, 6)[0];
  Eigen::VectorXd y(6), reference(Eigen::VectorXd::Zero(6));
  long predicting_after = 0;
  const long count = allocations_in([&] {
    for (long k = 0; k < 2 * demo.samples(); ++k) {
      const double now = 0.01 * double(k);
      y = demo.values.row(std::min(k, demo.samples() - 1)).transpose();
      static_cast<void>((k < demo.samples() / 2 ? before : after).send(now, y));
      const auto deliver = [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); };
      before.receive(now, deliver);
      after.receive(now, deliver);
      const bool ok = predictor.tick(now, reference) == Status::ok;
      predicting_after += ok && predictor.receiver().restarts() > 0;
    }
  });
  CHECK(predictor.receiver().restarts() == 1);
  CHECK(predicting_after > 20);  // the loop went on predicting after the restart
  CHECK(count == 0);
}

TEST_CASE("a long rest, then packets arriving in bursts after outages, allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  PredictorSettings ps;  // the defaults, and with jump absorption (which the bursts exercise)
  ps.jump_time_constant_s = GENERATE(0.0, 0.1);
  PrescientPredictor<double> predictor(tasks, ps);
  DelayedChannel<double> channel(DelayModel::paper(0.5), 5, 512, 6);
  const auto demo = test::shape_demos(2, 1, 999, 2.5, 2.5, 6)[0];
  const double rest = 45.0;  // longer than the 4096-sample history: it is trimmed before the onset
  std::vector<Packet<double>> held(256, Packet<double>{0, 0, 0, Eigen::VectorXd::Zero(6)});
  std::size_t n_held = 0;
  Eigen::VectorXd y(6), reference(Eigen::VectorXd::Zero(6));
  long predicting = 0, bursts = 0;
  const long count = allocations_in([&] {
    for (long k = 0; k < long(rest * 100) + 2 * demo.samples(); ++k) {
      const double now = 0.01 * double(k), t = now - rest;  // t: time in the motion
      const long j = std::clamp<long>(long(std::lround(t * 100)), 0, demo.samples() - 1);
      y = demo.values.row(j).transpose();
      static_cast<void>(channel.send(now, y));
      // Outages: what arrives in [0.1, 0.7) s and [1.2, 1.8) s of the motion is held, then delivered at once.
      const bool out = (t >= 0.1 && t < 0.7) || (t >= 1.2 && t < 1.8);
      if (!out && n_held > 0) {
        for (std::size_t i = 0; i < n_held; ++i) static_cast<void>(predictor.receive(held[i], now));
        n_held = 0;
        ++bursts;
      }
      channel.receive(now, [&](const Packet<double>& p) {
        if (out && n_held < held.size()) {
          held[n_held].sequence = p.sequence;
          held[n_held].send_time_s = p.send_time_s;
          held[n_held].values = p.values;
          ++n_held;
        } else {
          static_cast<void>(predictor.receive(p, now));
        }
      });
      predicting += predictor.tick(now, reference) == Status::ok && t > 1.8;
    }
  });
  CAPTURE(ps.jump_time_constant_s);
  CHECK(bursts == 2);
  CHECK(predicting > 20);  // the loop went on predicting after the second burst
  CHECK(count == 0);
}

TEST_CASE("jump absorption on its own allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  JumpAbsorber<double> jumps(JumpAbsorber<double>::speed_limits(tasks, 2.0), 0.05, 3.0);
  Eigen::VectorXd r(tasks.signals()), out(tasks.signals());
  long moved = 0;
  const long count = allocations_in([&] {
    for (long k = 0; k < 1000; ++k) {
      r.setConstant(k % 200 == 0 ? 10.0 * double(k / 200) : 0.001 * double(k));  // a jump every 2 s
      static_cast<void>(jumps.step(0.01 * double(k), r, out));
      moved += (out - r).cwiseAbs().maxCoeff() > 1e-6;
      if (k == 500) jumps.reset();
    }
  });
  CHECK(moved > 100);  // the offsets were real
  CHECK(count == 0);
}

TEST_CASE("composing the prediction allocates nothing", "[realtime]") {
  const Eigen::Index n = 20;
  PredictionComposer<double> c(n, {true, 0.4, 0.25, 0.5});
  const auto mean = [](double t, Eigen::VectorXd& out) {
    out.setLinSpaced(-t, t);
    return true;
  };
  const auto displacement = [](double t, Eigen::VectorXd& out) { out.setConstant(0.5 * t); };
  const auto variance = [](double t, Eigen::VectorXd& out) { out.setConstant(1.0 / (1.0 + t)); };
  Eigen::VectorXd y = Eigen::VectorXd::Ones(n), yo = Eigen::VectorXd::Zero(n), out(n);
  Eigen::MatrixXd buffer(n, 8);
  bool all_ok = true;
  const long count = allocations_in([&] {
    for (long k = 1; k < 1000; ++k) {
      const double t = 0.01 * double(k);
      c.begin(t, y, k % 2 == 0, mean, displacement, variance);
      all_ok &= c.match_velocity(t - 0.1, 0.1, yo, mean, displacement);
      all_ok &= c.at(t + 0.5, mean, displacement, variance, out);
      for (Eigen::Index j = 0; j < buffer.cols(); ++j) all_ok &= c.at(t + 0.01 * double(j), mean, displacement, variance, buffer.col(j));
    }
  });
  CHECK(all_ok);
  CHECK(count == 0);
}

TEST_CASE("the sample history and soft anticipation allocate nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  SampleHistory<double> history(tasks.signals(), 300);
  SoftAnticipation<double> soft(tasks, 0.05);
  HypothesisScores<double> scores(tasks, 8);
  for (std::size_t h = 0; h < 8; ++h) REQUIRE(scores.set(h, Eigen::Index(h / 2), 2.0 + 0.5 * double(h % 2)) == Status::ok);
  Eigen::VectorXd y(tasks.signals()), d(tasks.signals());
  bool all_ok = true;
  const long count = allocations_in([&] {
    for (long k = 0; k < 1000; ++k) {
      const double t = 0.01 * double(k % 300);
      y.setConstant(std::sin(t));
      if (!history.store(k % 7 == 0 ? t - 0.05 : t, y)) {
        history.sort_by_time();
        history.forget_before(history.time(history.by_time(150)));
        all_ok &= history.store(t, y);
      }
      all_ok &= scores.add(t, y) == Status::ok;
      all_ok &= soft.displacement(scores, [](Eigen::Index j) { return j == 3; }, t + 0.5, t, d);
      if (k == 500) history.clear();
    }
  });
  CHECK(all_ok);
  CHECK(count == 0);
}

TEST_CASE("folding and re-timing the decided task posterior and swapping it allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  SampleHistory<double> history(tasks.signals(), 2000);
  RetimingSettings rs;
  rs.sample_spacing = true;
  RetimedPosterior<double> posterior(tasks, rs);
  Eigen::VectorXd y(tasks.signals()), mean(tasks.signals());
  long swaps = 0;
  bool all_ok = true;
  const long count = allocations_in([&] {
    for (long k = 0; k < 1500; ++k) {
      const double now = 0.01 * double(k), t = now - 0.2;  // the motion starts 0.2 s in
      if (k % 500 == 0) {  // a new decision every 5 s
        history.clear();
        posterior.clear();
        posterior.select(k / 500 % tasks.tasks());
        posterior.start(2.5, history, now);
      }
      y.setConstant(std::sin(t));
      all_ok &= history.store(now, y);
      posterior.observe_newest(history.size(), t, y);
      posterior.build(history, 0.2);
      // The estimate alternates between two durations 20 % apart: a rebuild after each request.
      swaps += posterior.retime(now, history, 0.2, [&] { return k / 20 % 2 ? 3.0 : 2.5; });
      all_ok &= posterior.posterior().mean_at(0.5, mean) == Status::ok || posterior.built() == 0;
    }
  });
  CHECK(all_ok);
  CHECK(swaps > 10);
  CHECK(count == 0);
}

TEST_CASE("watching the operator for a stop and a divergence allocates nothing", "[realtime]") {
  const TaskSet<double> tasks = four_shapes();
  MotionMonitor<double> monitor(tasks);
  Eigen::VectorXd y(tasks.signals());
  long stops = 0;
  bool diverged = false;
  const long count = allocations_in([&] {
    for (long k = 0; k < 1000; ++k) {
      const double t = 0.01 * double(k % 250);
      if (k % 250 == 0) monitor.reset();
      y.setConstant(t < 1.5 ? 3.0 * t : 4.5);  // moving, then still
      monitor.track(t, y);
      monitor.observe(k / 250 % tasks.tasks(), t, 2.0, y);
      stops += monitor.stopped(t);
      diverged |= monitor.diverged();
    }
  });
  CHECK(stops > 0);
  CHECK(monitor.divergence() > 0);
  CHECK(diverged);  // a constant far from every task's mean
  CHECK(count == 0);
}

TEST_CASE("aligning and continuing the demonstrations allocates nothing", "[realtime]") {
  // Full coupling (one alignment) and per-signal (one per signal, with the joint cost).
  LearningSettings ls;
  ls.coupling = GENERATE(Coupling::full, Coupling::per_signal);
  const TaskSet<double> tasks({learn_promp(test::correlated_demos(6, 12, 5), ls), learn_promp(test::correlated_demos(4, 12, 6), ls)},
                              {"a", "b"});
  DemonstrationContinuation<double> c(tasks);
  REQUIRE(c.per_signal() == (ls.coupling == Coupling::per_signal));
  const auto demo = test::correlated_demos(1, 12, 77)[0];
  Eigen::VectorXd y(12), d(12);
  bool all_ok = true;
  const long count = allocations_in([&] {
    for (const Eigen::Index task : {Eigen::Index(0), Eigen::Index(1)}) {
      all_ok &= c.set_task(task) == Status::ok;
      for (Eigen::Index k = 0; k < demo.samples(); ++k) {
        y = demo.values.row(k).transpose();
        all_ok &= c.observe(demo.time_s(k) - demo.time_s(0), y) == Status::ok;
        all_ok &= c.displacement_at(demo.time_s(k) - demo.time_s(0) + 0.3, d) == Status::ok;
      }
      c.reset();
    }
  });
  CHECK(all_ok);
  CHECK(c.aligned() == 0);
  CHECK(count == 0);
}

TEST_CASE("estimating the clock offset allocates nothing", "[realtime]") {
  // Through the best-exchange phase, the weighted line and many rings of 256 exchanges.
  std::mt19937 rng(8);
  std::normal_distribution<double> one_way(0.05, 0.01);
  std::vector<std::array<double, 4>> exchanges;
  for (int i = 0; i < 2000; ++i) {
    const double t1 = 0.5 * i, t2 = t1 + std::max(0.0, one_way(rng)) + 7.0 + 3e-5 * t1;
    exchanges.push_back({t1, t2, t2 + 0.001, t2 + 0.001 - 7.0 - 3e-5 * t1 + std::max(0.0, one_way(rng))});
  }
  ClockOffsetEstimator best;
  DriftingClockOffsetEstimator<> line;
  double worst = 0;
  const long count = allocations_in([&] {
    for (const auto& e : exchanges) {
      best.add_exchange(e[0], e[1], e[2], e[3]);
      line.add_exchange(e[0], e[1], e[2], e[3]);
      worst = std::max(worst, std::abs(line.offset_at(e[3]) - (7.0 + 3e-5 * e[3])));
    }
  });
  CHECK(worst < 0.05);  // 10 ms of jitter each way; the best exchange, then the line from 64 exchanges on
  CHECK(std::abs(best.offset_s - 7.0) < 0.1);
  CHECK(count == 0);
}

#include <prescient/channel/packet_queue.hpp>

#include <thread>

TEST_CASE("handing packets from a network thread to the control thread allocates nothing on either", "[realtime]") {
  // The threads start (which allocates) before the count and end after it; the counter is
  // global, so it sees both threads' allocations.
  PacketQueue<double> queue(8, 20);
  std::atomic<int> phase{0};  // 1: the producer is ready; 2: go; 3: the producer is done
  long received = 0, wrong = 0;
  std::thread producer([&] {
    Eigen::VectorXd y(20);
    phase.store(1);
    while (phase.load() == 1) std::this_thread::yield();
    for (std::uint64_t s = 0; s < 20000; ++s) {
      y.setConstant(double(s));
      while (queue.push(s, 0.01 * double(s), 0.01 * double(s) + 0.5, y) == Status::capacity_exceeded)
        std::this_thread::yield();
    }
    phase.store(3);
  });
  while (phase.load() == 0) std::this_thread::yield();
  const long count = allocations_in([&] {
    phase.store(2);
    const auto take = [&](const Packet<double>& p) noexcept {
      wrong += p.values(19) != double(p.sequence) || p.sequence != std::uint64_t(received);
      ++received;
    };
    while (phase.load() != 3)
      if (queue.drain(take) == 0) std::this_thread::yield();
    queue.drain(take);
  });
  producer.join();
  CHECK(received == 20000);
  CHECK(wrong == 0);
  CHECK(count == 0);
}

#include <prescient/hqp/hierarchical_qp.hpp>

TEST_CASE("building and solving the hierarchical QP allocates nothing", "[realtime]") {
  auto qp = std::make_unique<HierarchicalQP<16, 64, 6>>(12);  // the workspace is allocated here
  std::mt19937 rng(2);
  std::normal_distribution<double> g;
  Eigen::MatrixXd j1 = Eigen::MatrixXd::NullaryExpr(6, 12, [&] { return g(rng); });
  Eigen::MatrixXd j2 = Eigen::MatrixXd::NullaryExpr(4, 12, [&] { return g(rng); });
  Eigen::MatrixXd c = Eigen::MatrixXd::NullaryExpr(3, 12, [&] { return g(rng); });
  Eigen::VectorXd t1 = Eigen::VectorXd::Zero(6), t2 = Eigen::VectorXd::Zero(4), x(12);
  const Eigen::VectorXd lo = Eigen::VectorXd::Constant(12, -0.3), hi = -lo, clo = Eigen::VectorXd::Constant(3, -1e30),
                        chi = Eigen::VectorXd::Constant(3, 0.1);
  int ok = 0;
  const long count = allocations_in([&] {
    for (int tick = 0; tick < 300; ++tick) {
      t1.setConstant(std::sin(0.05 * tick));
      t2.setConstant(2.0 * std::cos(0.07 * tick));
      qp->clear();
      const int a = qp->add_level(), b = qp->add_level(), d = qp->add_level();
      ok += qp->add_bounds(a, lo, hi) == Status::ok;
      ok += qp->add_inequality(a, c, clo, chi) == Status::ok;
      ok += qp->add_task(b, j1, t1) == Status::ok;
      ok += qp->add_task(d, j2, t2, 0.5) == Status::ok;
      ok += is_success(qp->solve(x));
    }
  });
  CHECK(ok == 5 * 300);
  CHECK(count == 0);
}

#include <prescient/retarget/retargeting.hpp>

TEST_CASE("retargeting the operator's joints, hands and CoM allocates nothing", "[realtime]") {
  JointRetargeter joints(icub::model(), xsens_to_icub_map(), 66, icub::deg);
  CartesianRetargeter hand;
  ComOffsetRetargeter com;
  Eigen::VectorXd h = Eigen::VectorXd::Zero(66), q(32);
  Eigen::Vector3d p(0.3, -0.1, 1.2), p_robot;
  Eigen::Matrix<double, 6, 1> c;
  c << 0.0, 0.0, 0.0, -0.15, 0.0, 0.15;
  Eigen::Vector2d c_robot;
  REQUIRE(joints.start(icub::standing_posture(), h) == Status::ok);
  REQUIRE(hand.start(Eigen::Vector3d(0.1, 0.2, 0.3), p) == Status::ok);
  REQUIRE(com.set_robot_feet({0.0, -0.07}, {0.0, 0.07}) == Status::ok);
  REQUIRE(com.start(Eigen::Vector2d::Zero(), c) == Status::ok);
  int ok = 0;
  const long count = allocations_in([&] {
    for (int tick = 0; tick < 500; ++tick) {
      const double s = std::sin(0.01 * tick);
      h.setConstant(20 * s);
      p.x() = 0.3 + 0.2 * s;
      c(1) = 0.1 * s;
      ok += is_success(joints.map(h, q));
      ok += is_success(hand.map(p, p_robot));
      ok += is_success(com.map(c, c_robot));
    }
  });
  CHECK(ok == 3 * 500);
  CHECK(q.allFinite());
  CHECK(count == 0);
}

#include <prescient/retarget/mvn_body.hpp>

#include <string>
#include <vector>

TEST_CASE("reading the operator's points and joint angles from MVN segment poses allocates nothing", "[realtime]") {
  std::vector<std::string> names;
  for (const char* s : MvnSegmentPoses<double>::segment_names())
    for (const char* v : {"_px", "_py", "_pz", "_qw", "_qx", "_qy", "_qz"}) names.push_back(std::string(s) + v);
  for (const char* s : {"L5", "L3", "T12", "T8", "Neck", "RightShoulder", "LeftShoulder"})  // the others are above
    for (const char* v : {"_qw", "_qx", "_qy", "_qz"}) names.push_back(std::string(s) + v);
  const MvnSegmentPoses<double> poses(names);
  Eigen::VectorXd sample = Eigen::VectorXd::Zero(Eigen::Index(names.size()));
  for (Eigen::Index i = 0; i < sample.size(); ++i) sample(i) = 0.01 * double(i % 7) + 0.1 * double(i / 7);
  for (std::size_t s = 0; s < MvnSegmentPoses<double>::segment_count; ++s) {
    sample(Eigen::Index(7 * s + 3)) = 1;  // w = 1, x = y = z = 0: the identity
    sample.segment(Eigen::Index(7 * s + 4), 3).setZero();
  }
  const Eigen::Index extra = Eigen::Index(7 * MvnSegmentPoses<double>::segment_count);
  for (Eigen::Index g = 0; g < 7; ++g) sample.segment(extra + 4 * g, 4) << 1, 0, 0, 0;
  OperatorPoints<double> p, local;
  REQUIRE(poses.has_upper_body());
  Eigen::VectorXd angles(42);
  int ok = 0;
  const long count = allocations_in([&] {
    for (int tick = 0; tick < 500; ++tick) {
      const double yaw = 0.002 * tick;
      sample(3) = std::cos(yaw / 2);  // the pelvis turns
      sample(6) = std::sin(yaw / 2);
      ok += poses.points(sample, p) == Status::ok;
      local = HeadingFrame<double>::of(p).to_local(p);
      ok += poses.upper_body_angles(sample, angles) == Status::ok;
    }
  });
  CHECK(ok == 1000);
  CHECK(angles.allFinite());
  CHECK(std::abs(angles(1)) > 0);  // the pelvis's turn is jL5S1's twist
  CHECK(local.com.allFinite());
  CHECK(count == 0);
}
