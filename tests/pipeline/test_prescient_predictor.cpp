// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief End-to-end tests of the prescient predictor on synthetic operators through the channel.
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/streaming.hpp"
#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <string>

using namespace prescient;

namespace pipeline_test {

struct Run {
  double comp_rms = 0, delayed_rms = 0;
  long ok_ticks = 0, ticks = 0;
  std::vector<PredictorMode> modes;
  Eigen::VectorXd last_reference, last_delayed;
};

/// Streams `operator_at(t, y)` for `duration` s at 100 Hz through `channel` into `p`; errors are
/// taken against `truth_at(t + lead)` (lead = 0: forward compensation).
Run stream(PrescientPredictor<double>& p, DelayedChannel<double>& channel, double duration,
           const std::function<void(double, Eigen::VectorXd&)>& operator_at, double lead = 0.0,
           double settle_after = 0.0) {
  Run r;
  const Eigen::Index n = p.receiver().newest().size();
  Eigen::VectorXd y(n), truth(n), ref(Eigen::VectorXd::Zero(n));
  double sc = 0, sd = 0;
  for (long k = 0; k < long(duration * 100) + 150; ++k) {
    const double now = 0.01 * k;
    if (now <= duration) {
      operator_at(now, y);
      REQUIRE(is_success(channel.send(now, y)));
    }
    channel.receive(now, [&](const Packet<double>& pk) { static_cast<void>(p.receive(pk, now)); });
    const Status st = p.tick(now, ref);
    REQUIRE(ref.allFinite());
    r.modes.push_back(p.state().mode);
    if (!p.receiver().has_sample() || now < settle_after || now > duration) continue;
    operator_at(std::min(duration, now + lead), truth);
    sc += (ref - truth).squaredNorm();
    operator_at(now, truth);
    sd += (p.receiver().newest() - truth).squaredNorm();
    r.ok_ticks += st == Status::ok;
    ++r.ticks;
  }
  r.comp_rms = std::sqrt(sc / std::max<long>(1, r.ticks));
  r.delayed_rms = std::sqrt(sd / std::max<long>(1, r.ticks));
  r.last_reference = ref;
  r.last_delayed = p.receiver().newest();
  return r;
}

/// One robot tick at `now`: the operator's sample y is sent, the packets that arrived are
/// received, and the predictor writes its reference into `ref`.
Status tick(PrescientPredictor<double>& p, DelayedChannel<double>& ch, double now, const Eigen::VectorXd& y,
            Eigen::VectorXd& ref) {
  REQUIRE(is_success(ch.send(now, y)));
  ch.receive(now, [&](const Packet<double>& pk) { static_cast<void>(p.receive(pk, now)); });
  return p.tick(now, ref);
}

/// A task whose demonstrations are all exactly `f` over `duration` seconds.
TaskSet<double> exact_task(const std::function<void(double, Eigen::VectorXd&)>& f, double duration) {
  std::vector<Demonstration> demos;
  for (int i = 0; i < 3; ++i) {
    Demonstration d;
    d.names = {"a", "b"};
    const int t = int(duration * 100) + 1;
    d.time_s = Eigen::VectorXd::LinSpaced(t, 0.0, duration);
    d.values.resize(t, 2);
    Eigen::VectorXd y(2);
    for (int k = 0; k < t; ++k) {
      f(d.time_s(k), y);
      d.values.row(k) = y.transpose();
    }
    demos.push_back(d);
  }
  return TaskSet<double>({learn_promp(demos)}, {"exact"});
}

/// The packets a predictor received: send time and values, in arrival order.
using Received = std::vector<std::pair<double, Eigen::VectorXd>>;

/// Streams `demo` (held at its last sample) for 4 s at 100 Hz through a constant 0.5 s forward
/// delay: `deliver(packet, now)` for every packet that arrives, then `tick(now)`, each robot tick.
void stream_demo(const Demonstration& demo, const std::function<void(const Packet<double>&, double)>& deliver,
                 const std::function<void(double)>& tick) {
  DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
  Eigen::VectorXd y(2);
  for (long k = 0; k <= 400; ++k) {
    const double now = 0.01 * double(k);
    y = demo.values.row(std::min<Eigen::Index>(demo.samples() - 1, k)).transpose();
    REQUIRE(is_success(ch.send(now, y)));
    ch.receive(now, [&](const Packet<double>& pk) { deliver(pk, now); });
    tick(now);
  }
}

/// Streams `demo` as stream_demo() into `p`, and calls `check(state, reference)` on every tick in
/// the predicting mode whose reference came from the posterior (not from the buffer of following
/// samples). `received`, if given, gets every packet as it arrives.
void on_predicting_ticks(PrescientPredictor<double>& p, const Demonstration& demo,
                         const std::function<void(const PredictorState&, const Eigen::VectorXd&)>& check,
                         Received* received = nullptr) {
  Eigen::VectorXd ref(Eigen::VectorXd::Zero(2));
  stream_demo(
      demo,
      [&](const Packet<double>& pk, double now) {
        static_cast<void>(p.receive(pk, now));
        if (received) received->emplace_back(pk.send_time_s, pk.values);
      },
      [&](double now) {
        static_cast<void>(p.tick(now, ref));
        if (p.state().mode == PredictorMode::predicting && !p.state().used_buffer) check(p.state(), ref);
      });
}

void smooth_motion(double t, Eigen::VectorXd& y) {
  const double s = std::clamp(t / 3.0, 0.0, 1.0);
  const double e = s * s * (3 - 2 * s);  // smoothstep: starts and ends at rest
  y << 40 * e, 20 * std::sin(M_PI * e);
}

}  // namespace pipeline_test
using namespace pipeline_test;

TEST_CASE("anticipation is exact on a known trajectory with a known delay", "[pipeline]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  for (const auto c : {Compensation::forward, Compensation::round_trip}) {
    PredictorSettings s;
    s.compensation = c;
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);  // constant 0.5 s forward delay
    const double lead = c == Compensation::round_trip ? 0.5 : 0.0;  // τ̂_b = mean τ_f = 0.5
    const auto r = stream(p, ch, 3.0, smooth_motion, lead, 1.2);
    CAPTURE(int(c), r.comp_rms, r.delayed_rms);
    CHECK(p.state().backward_delay_s == Approx(0.5).margin(0.01));  // received on 10 ms ticks
    CHECK(r.ok_ticks == r.ticks);              // predicting throughout the checked window
    CHECK(r.comp_rms < 0.02 * r.delayed_rms);  // the delay is essentially removed
  }
}

TEST_CASE("lost, reordered and duplicated packets are handled", "[pipeline]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  PrescientPredictor<double> p(tasks, [] {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    return s;
  }());
  DelayModel m = DelayModel::paper(0.75);
  m.loss_probability = 0.3;
  m.duplicate_probability = 0.3;
  DelayedChannel<double> ch(m, 9, 1024, 2);
  const auto r = stream(p, ch, 3.0, smooth_motion, 0.0, 1.5);
  CHECK(p.receiver().duplicates() > 10);
  CHECK(p.receiver().stale() > 10);
  CHECK(p.receiver().lost() > 30);
  CHECK(r.comp_rms < 0.2 * r.delayed_rms);
}

TEST_CASE("an operator side that restarts mid-motion, numbering its packets from 0 again, is followed", "[pipeline]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  PredictorSettings s;
  s.compensation = Compensation::forward;
  PrescientPredictor<double> p(tasks, s);
  // The sender's first numbering until 1.5 s; a new sender, numbering from 0, from 1.5 s. The
  // first one's packets still in flight then arrive too.
  DelayedChannel<double> before({0.5, 0.0}, 1, 1024, 2), after({0.5, 0.0}, 2, 1024, 2);
  Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2)), truth(2);
  double sc = 0, sd = 0;
  long checked = 0, predicting = 0;
  for (long k = 0; k <= 300; ++k) {
    const double now = 0.01 * double(k);
    smooth_motion(now, y);
    REQUIRE(is_success((now < 1.5 ? before : after).send(now, y)));
    const auto deliver = [&](const Packet<double>& pk) { static_cast<void>(p.receive(pk, now)); };
    before.receive(now, deliver);
    after.receive(now, deliver);
    static_cast<void>(p.tick(now, ref));
    REQUIRE(ref.allFinite());
    if (now < 2.2) continue;  // from 0.2 s after the new sender's first packet arrives
    CHECK(p.receiver().newest_send_time_s() >= now - 0.5 - 0.0101);  // at most a tick behind (rounding)
    smooth_motion(now, truth);
    sc += (ref - truth).squaredNorm();
    sd += (p.receiver().newest() - truth).squaredNorm();
    predicting += p.state().mode == PredictorMode::predicting;
    ++checked;
  }
  CHECK(p.receiver().restarts() == 1);
  CHECK(p.receiver().lost() == 0);
  CHECK(predicting == checked);
  CHECK(std::sqrt(sc / double(checked)) < 0.02 * std::sqrt(sd / double(checked)));
}

TEST_CASE("the onset is re-dated from packets that arrive late, before the decision", "[pipeline]") {
  // The stream starts with the motion, behind a jittery channel: the first newest sample is
  // often already 0.05-0.2 s into the motion, and the packets before it arrive later.
  const auto tasks = exact_task(smooth_motion, 3.0);
  int late_without = 0;
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    double onset[2] = {0, 0};
    for (const bool redating : {false, true}) {
      PredictorSettings s;
      s.compensation = Compensation::forward;
      s.redate_interval_s = redating ? 0.05 : 0.0;
      s.recognition.min_time_s = s.recognition.decision_time_s = 5.0;  // no decision in this test
      PrescientPredictor<double> p(tasks, s);
      DelayedChannel<double> ch(DelayModel::paper(0.75), seed, 1024, 2);
      Eigen::VectorXd y(2), ref = Eigen::VectorXd::Zero(2);
      for (long k = 0; k <= 150; ++k) {
        smooth_motion(0.01 * double(k), y);
        static_cast<void>(tick(p, ch, 0.01 * double(k), y, ref));
      }
      REQUIRE(p.state().task < 0);
      REQUIRE(p.state().mode == PredictorMode::delayed);
      onset[redating] = p.state().onset_s;
    }
    CAPTURE(seed, onset[0], onset[1]);
    CHECK(onset[1] == Approx(0.0).margin(0.03));  // the motion starts at 0
    CHECK(onset[1] <= onset[0] + 0.015);  // never later by more than a sending period
    late_without += onset[0] > 0.05;
  }
  CHECK(late_without >= 2);  // the case re-dating is for does occur with these seeds
}

TEST_CASE("a switch to an undemonstrated motion falls back to delayed teleoperation", "[pipeline]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  PrescientPredictor<double> p(tasks, [] {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    return s;
  }());
  DelayedChannel<double> ch({0.3, 0.0}, 1, 1024, 2);
  const auto switching = [](double t, Eigen::VectorXd& y) {
    smooth_motion(std::min(t, 1.5), y);
    if (t > 1.5) y(1) -= 60 * (t - 1.5);  // heads somewhere never demonstrated
  };
  const auto r = stream(p, ch, 3.0, switching);
  const auto seen = [&](PredictorMode m) { return std::find(r.modes.begin(), r.modes.end(), m) != r.modes.end(); };
  CHECK(seen(PredictorMode::predicting));
  CHECK(seen(PredictorMode::falling_back));
  CHECK(p.state().fallbacks >= 1);
  CHECK(r.modes.back() == PredictorMode::delayed);
  CHECK(r.last_reference.isApprox(r.last_delayed));
}

TEST_CASE("a failed decision is re-decided among the other tasks, the recognizer caught up", "[pipeline]") {
  // Tasks a and b share their first half, up to the offsets of their demonstrations' first
  // signal (a: -1, 0, 1; b: -0.5, 0.5, 1.5); the operator performs b at offset 0, so a is the
  // nearer task at the decision (1 s of motion). b's second half then leaves a, the predictor
  // falls back, rules a out and decides b. Meanwhile the recognizer was not fed (prediction of
  // a): before b is decided it catches up from the history, so its scores equal those of a
  // recognizer fed every received sample.
  const auto half = [](double t, Eigen::VectorXd& y) {
    smooth_motion(t, y);
    const double s = std::clamp((t / 3.0 - 0.5) / 0.5, 0.0, 1.0);
    y(1) -= 40 * s * s * (3 - 2 * s);  // b: from half-way on, towards (40, -40)
  };
  const auto learned = [](const std::function<void(double, Eigen::VectorXd&)>& f, double first_offset) {
    std::vector<Demonstration> demos;
    for (int i = 0; i < 3; ++i) {
      Demonstration d;
      d.names = {"a", "b"};
      d.time_s = Eigen::VectorXd::LinSpaced(301, 0.0, 3.0);
      d.values.resize(301, 2);
      Eigen::VectorXd y(2);
      for (int k = 0; k < 301; ++k) {
        f(d.time_s(k), y);
        y(0) += first_offset + double(i - 1);
        d.values.row(k) = y.transpose();
      }
      demos.push_back(d);
    }
    return learn_promp(demos);
  };
  const TaskSet<double> tasks({learned(smooth_motion, 0.0), learned(half, 0.5)}, {"a", "b"});
  for (const int budget : {64, 3}) {  // 3: a catch-up over many ticks
    PredictorSettings s;
    s.compensation = Compensation::forward;
    s.recognition_catch_up = budget;
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.3, 0.03}, 7, 1024, 2);  // jittery: packets arrive out of order
    Received received;
    Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2));
    std::vector<Eigen::Index> decided;  // the sequence of decided tasks
    bool compared = false;
    long predicting_b = 0, undecided = 0;  // undecided: ticks between a's failure and b's decision
    double step = 0, delayed_step = 0;  // the largest change of the reference, of the delayed command, in a tick
    Eigen::VectorXd previous(2), previous_delayed(2);
    for (long k = 0; k <= 450; ++k) {
      const double now = 0.01 * double(k);
      half(std::min(now, 3.0), y);
      REQUIRE(is_success(ch.send(now, y)));
      ch.receive(now, [&](const Packet<double>& pk) {
        static_cast<void>(p.receive(pk, now));
        received.emplace_back(pk.send_time_s, pk.values);
      });
      static_cast<void>(p.tick(now, ref));
      REQUIRE(ref.allFinite());
      if (k > 0) {
        step = std::max(step, (ref - previous).cwiseAbs().maxCoeff());
        delayed_step = std::max(delayed_step, (p.receiver().newest() - previous_delayed).cwiseAbs().maxCoeff());
      }
      previous = ref;
      previous_delayed = p.receiver().newest();
      const Eigen::Index task = p.state().task;
      if (task >= 0 && (decided.empty() || decided.back() != task)) decided.push_back(task);
      predicting_b += task == 1 && p.state().mode == PredictorMode::predicting;
      undecided += task < 0 && decided.size() == 1;
      if (task == 1 && !compared) {  // the re-decision: every received sample scored, in order
        compared = true;
        TaskRecognizer<double> fresh(tasks);
        for (const auto& [t, v] : received)
          if (t >= p.state().onset_s) static_cast<void>(fresh.observe(t - p.state().onset_s, v));
        const auto& a = p.recognizer().scores();
        const auto& b = fresh.scores();
        REQUIRE(a.observations() == b.observations());
        for (std::size_t h = 0; h < a.size(); ++h) {
          CHECK(a.l1(h) == b.l1(h));
          CHECK(a.loglik(h) == b.loglik(h));
        }
        CHECK(p.recognizer().excluded(0));
        CHECK_FALSE(p.recognizer().excluded(1));
      }
    }
    CAPTURE(budget, decided.size(), predicting_b, undecided, p.state().fallbacks, step, delayed_step);
    // 64: the missed samples are scored at once, b decided the next tick; 3: over many ticks.
    if (budget == 64) CHECK(undecided <= 2);
    else CHECK(undecided >= 10);
    CHECK(step <= 1.5 * delayed_step + 1.0);  // no jump beyond the delayed command's own
    REQUIRE(decided.size() == 2);
    CHECK(decided[0] == 0);
    CHECK(decided[1] == 1);
    CHECK(compared);
    CHECK(p.state().fallbacks >= 1);
    CHECK(predicting_b > 20);
  }
  PredictorSettings bad;
  bad.recognition_catch_up = 1;  // never gains on one packet per tick
  CHECK_THROWS_AS(PrescientPredictor<double>(tasks, bad), Error);
}

TEST_CASE("an operator who stops mid-motion gets the delayed command back", "[pipeline]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  PrescientPredictor<double> p(tasks);
  DelayedChannel<double> ch({0.3, 0.0}, 1, 1024, 2);
  const auto stopping = [](double t, Eigen::VectorXd& y) { smooth_motion(std::min(t, 1.4), y); };
  const auto r = stream(p, ch, 3.0, stopping);
  CHECK(std::find(r.modes.begin(), r.modes.end(), PredictorMode::falling_back) != r.modes.end());
  CHECK(r.last_reference.isApprox(r.last_delayed));
}

TEST_CASE("an operator who rests for a long time before moving is predicted as one who moves at once", "[pipeline]") {
  // Before the onset, every received sample is stored. Resting for 10 s used to leave the
  // builders of the posterior wading through 1000 samples of rest, 6 per tick; resting for
  // more than the 4096-sample history left no room for the motion (the error grew 5-fold).
  const auto tasks = exact_task(smooth_motion, 3.0);
  PredictorSettings s;
  s.compensation = Compensation::forward;
  const auto run = [&](double rest) {
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
    const auto resting = [rest](double t, Eigen::VectorXd& y) { smooth_motion(t - rest, y); };
    return stream(p, ch, rest + 3.0, resting, 0.0, rest + 1.2);
  };
  const auto at_once = run(0.0);
  for (const double rest : {10.0, 60.0}) {
    const auto r = run(rest);
    CAPTURE(rest, r.comp_rms, at_once.comp_rms, r.delayed_rms);
    CHECK(r.ok_ticks == r.ticks);
    CHECK(r.comp_rms < 1.1 * at_once.comp_rms);
    CHECK(r.comp_rms < 0.02 * r.delayed_rms);
  }
}

TEST_CASE("packets that arrive together after an outage are folded over the following ticks", "[pipeline]") {
  // The channel holds every packet sent in [hold_from, hold_from + 0.8 s) and delivers them at
  // once, with the packet due at the end of the outage: about 80 packets in one tick. Before
  // the decision (hold_from 0.2 s: the onset is confirmed inside the burst) and after it (1 s).
  const auto tasks = exact_task(smooth_motion, 3.0);
  PredictorSettings s;
  s.compensation = Compensation::forward;
  s.retime_tolerance = 1e9;  // one posterior throughout: its observation count is comparable
  for (const double hold_from : {0.2, 1.0}) {
    Eigen::VectorXd last_ref[2];
    Eigen::Index last_count[2] = {0, 0};
    for (const int budget : {s.receive_budget, 1 << 20}) {  // the default, and no budget
      PredictorSettings sb = s;
      sb.receive_budget = budget;
      PrescientPredictor<double> p(tasks, sb);
      DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
      std::vector<Packet<double>> held;
      Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2)), truth(2);
      long burst = 0, scored_growth = 0, folded_growth = 0, after = 0;
      double sc = 0, sd = 0;
      for (long k = 0; k <= 295; ++k) {  // to the end of the motion
        const double now = 0.01 * double(k);
        smooth_motion(now, y);
        REQUIRE(is_success(ch.send(now, y)));
        const long scored = p.recognizer().scores().observations();
        const Eigen::Index folded = p.state().task >= 0 ? p.posterior().observations() : 0;
        long n = 0;
        ch.receive(now, [&](const Packet<double>& pk) {
          const bool out = pk.send_time_s >= hold_from - 1e-9 && pk.send_time_s < hold_from + 0.8 - 1e-9;
          if (out && now < hold_from + 1.3 - 1e-9) {
            held.push_back(pk);
            return;
          }
          for (const auto& h : held) static_cast<void>(p.receive(h, now));
          n += long(held.size()) + 1;
          held.clear();
          static_cast<void>(p.receive(pk, now));
        });
        burst = std::max(burst, n);
        static_cast<void>(p.tick(now, ref));
        REQUIRE(ref.allFinite());
        // Work per tick: the recognizer scores at most the budget of packets and its catch-up,
        // the posterior folds at most the budget and the builder's refold_per_tick.
        if (budget == s.receive_budget) {
          scored_growth = std::max(scored_growth, p.recognizer().scores().observations() - scored);
          if (p.state().task >= 0 && folded > 0) {
            folded_growth = std::max<long>(folded_growth, long(p.posterior().observations() - folded) / 2);  // 2 signals
          }
        }
        if (now >= hold_from + 1.5 - 1e-9) {  // from 0.2 s after the burst
          sc += (ref - (smooth_motion(now, truth), truth)).squaredNorm();
          sd += (p.receiver().newest() - truth).squaredNorm();
          after += p.state().mode == PredictorMode::predicting;
        }
      }
      const int b = budget == s.receive_budget ? 0 : 1;
      last_ref[b] = ref;
      last_count[b] = p.state().task >= 0 ? p.posterior().observations() : -1;
      CAPTURE(hold_from, budget, burst, scored_growth, folded_growth, sc, sd, after);
      CHECK(burst >= 80);
      CHECK(p.state().task == 0);
      CHECK(after > 0);
      CHECK(std::sqrt(sc) < 0.05 * std::sqrt(sd));  // the delay is compensated once caught up
      if (b == 0) {
        CHECK(scored_growth <= long(s.receive_budget + s.recognition_catch_up));
        CHECK(folded_growth <= long(s.receive_budget + s.refold_per_tick));
      }
    }
    // Once caught up, the budget has changed nothing: the same samples folded, the same reference.
    CHECK(last_count[0] == last_count[1]);
    CAPTURE(last_ref[0].transpose(), last_ref[1].transpose());
    CHECK((last_ref[0] - last_ref[1]).norm() < 1e-6 * (1 + last_ref[1].norm()));
  }
}

TEST_CASE("the history holds the longest task's motion by default, and samples past a full one are counted", "[pipeline]") {
  // A 60 s task: a fixed 4096-sample history fills after 41 s, and the posterior, the duration
  // estimates and the continuation then stop learning from the motion.
  auto demos = test::correlated_demos(7, 2, 5, 54.0, 66.0, 6000, false);
  const Demonstration op = demos.back();
  demos.pop_back();
  const TaskSet<double> tasks({learn_promp(demos)}, {"long"});
  PredictorSettings s;
  s.compensation = Compensation::forward;
  const std::size_t need = PrescientPredictor<double>::history_for(tasks, s);
  const double longest = tasks.model(0).mean_duration_s();
  CHECK(double(need) >= (2 * s.timing.max_factor * longest + s.pre_onset_keep_s) / s.period_s);
  // Short tasks keep the floor of 4096; a control period that is not positive gets 0 (and the
  // constructor throws).
  CHECK(PrescientPredictor<double>::history_for(exact_task(smooth_motion, 3.0), s) == 4096);
  PredictorSettings bad = s;
  bad.period_s = 0;
  CHECK(PrescientPredictor<double>::history_for(tasks, bad) == 0);

  struct Result {
    std::vector<Eigen::VectorXd> refs;
    long unstored = 0;
    std::size_t capacity = 0;
    PredictorMode mode = PredictorMode::waiting;
  };
  const auto run = [&](std::size_t history) {
    PredictorSettings sh = s;
    sh.history = history;
    PrescientPredictor<double> p(tasks, sh);
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
    Result r;
    r.capacity = p.history_capacity();
    CHECK(p.settings().history == r.capacity);
    Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2));
    const double t0 = op.time_s(0);
    for (long k = 0; 0.01 * double(k) <= op.duration_s(); ++k) {
      const double now = 0.01 * double(k);
      op.value_at(t0 + now, y);
      const Status st = tick(p, ch, now, y, ref);
      if (st != Status::warming_up) r.refs.push_back(ref);  // before the first packet it is left as it was
    }
    r.unstored = p.state().unstored;
    r.mode = p.state().mode;
    return r;
  };
  const Result automatic = run(0), large = run(1 << 16), fixed = run(4096);
  CHECK(automatic.capacity == need);
  CHECK(large.capacity == std::size_t(1 << 16));
  CHECK(automatic.mode == PredictorMode::predicting);
  CHECK(automatic.unstored == 0);
  CHECK(large.unstored == 0);
  // Every sample of the motion was stored: the references of a far larger history (within
  // rounding: the two histories' arrays are laid out differently).
  REQUIRE(automatic.refs.size() == large.refs.size());
  REQUIRE(fixed.refs.size() == large.refs.size());
  double differs = 0, fixed_differs = 0;
  for (std::size_t i = 0; i < large.refs.size(); ++i) {
    differs = std::max(differs, (automatic.refs[i] - large.refs[i]).cwiseAbs().maxCoeff());
    fixed_differs = std::max(fixed_differs, (fixed.refs[i] - large.refs[i]).cwiseAbs().maxCoeff());
  }
  CHECK(differs < 1e-8);
  // The fixed history missed the last 18 s or so of packets, counted, and predicted otherwise.
  CAPTURE(fixed.unstored, fixed_differs);
  CHECK(fixed.unstored > 1500);
  CHECK(fixed_differs > 1e-4);
}

TEST_CASE("bad predictor input gives a clear status or error", "[pipeline][errors]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  PrescientPredictor<double> p(tasks);
  Eigen::VectorXd wrong(3), ref(Eigen::VectorXd::Zero(2));
  CHECK(p.tick(0.0, wrong) == Status::invalid_input);
  CHECK(p.tick(0.0, ref) == Status::warming_up);
  Packet<double> pk;
  pk.values = Eigen::Vector2d(std::nan(""), 0);
  CHECK(p.receive(pk, 0.1) == Status::invalid_input);
  pk.values = Eigen::Vector2d(1, 2);
  pk.send_time_s = 100.0;  // arrives before it was sent
  CHECK(p.receive(pk, 0.1) == Status::invalid_input);
  PredictorSettings s;
  s.ticks_per_unit = Eigen::VectorXd::Ones(5);
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, s), Catch::Contains("ticks_per_unit"));
  PredictorSettings keep;
  keep.pre_onset_keep_s = std::nan("");
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, keep), Catch::Contains("pre_onset_keep_s"));
  PredictorSettings none;
  none.receive_budget = 0;
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, none), Catch::Contains("receive_budget"));
  none = {};
  none.timing_catch_up = 1;
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, none), Catch::Contains("timing_catch_up"));
}

TEST_CASE("settings that would switch a safeguard off unasked or exhaust memory are refused at construction", "[pipeline][errors]") {
  const auto tasks = exact_task(smooth_motion, 3.0);
  const double nan = std::nan(""), inf = std::numeric_limits<double>::infinity();
  struct Bad {
    const char* what;
    std::function<void(PredictorSettings&)> set;
  };
  const std::vector<Bad> bad = {
      // NaN compares false, so each of these silently turned a check off (the stop, the
      // divergence fallback, the early decision's margin, the unknown-task test).
      {"stop_fraction", [&](PredictorSettings& s) { s.stop_fraction = nan; }},
      {"stop_fraction", [&](PredictorSettings& s) { s.stop_fraction = -0.1; }},
      {"stop_fraction", [&](PredictorSettings& s) { s.stop_fraction = inf; }},
      {"divergence_threshold", [&](PredictorSettings& s) { s.divergence_threshold = nan; }},
      {"divergence_threshold", [&](PredictorSettings& s) { s.divergence_threshold = 0; }},
      {"early_margin", [&](PredictorSettings& s) { s.recognition.early_margin = nan; }},
      {"early_margin", [&](PredictorSettings& s) { s.recognition.early_margin = -1; }},
      {"early_probability", [&](PredictorSettings& s) { s.recognition.early_probability = nan; }},
      {"early_probability", [&](PredictorSettings& s) { s.recognition.early_probability = -0.5; }},
      {"unknown_threshold", [&](PredictorSettings& s) { s.recognition.unknown_threshold = nan; }},
      {"unknown_threshold", [&](PredictorSettings& s) { s.recognition.unknown_threshold = 0; }},
      // Infinite factors, periods and weights have no meaning.
      {"period_s", [&](PredictorSettings& s) { s.period_s = inf; }},
      {"max_duration_factor", [&](PredictorSettings& s) { s.recognition.max_duration_factor = inf; }},
      {"temperature", [&](PredictorSettings& s) { s.recognition.temperature = inf; }},
      {"min_time_s", [&](PredictorSettings& s) { s.recognition.min_time_s = inf; }},
      {"ContinuousAlphaEstimator", [&](PredictorSettings& s) { s.timing.max_factor = inf; }},
      {"ContinuousAlphaEstimator", [&](PredictorSettings& s) { s.timing.evidence = inf; }},
      {"ContinuousAlphaEstimator", [&](PredictorSettings& s) { s.timing.prior_floor = inf; }},
      {"MarginalAlphaEstimator", [&](PredictorSettings& s) { s.marginal_timing.max_factor = inf; }},
      {"MarginalAlphaEstimator", [&](PredictorSettings& s) { s.marginal_timing.prior_floor = inf; }},
      {"MarginalAlphaEstimator", [&](PredictorSettings& s) { s.marginal_timing.tempering = inf; }},
      {"MarginalAlphaEstimator", [&](PredictorSettings& s) { s.marginal_timing.spacing = inf; }},
      // Sizes that would exhaust memory (10⁹ recognition hypotheses per task was killed by the
      // kernel; a horizon of 10³⁰⁰ overflowed the buffer's size) or mean nothing.
      {"duration_steps", [&](PredictorSettings& s) { s.recognition.duration_steps = 1000000000; }},
      {"ContinuousAlphaEstimator", [&](PredictorSettings& s) { s.timing.grid = 1000000000; }},
      {"MarginalAlphaEstimator", [&](PredictorSettings& s) { s.marginal_timing.grid = 1000000000; }},
      {"horizon in [0, 1]", [&](PredictorSettings& s) { s.marginal_timing.horizon = 1e300; }},
      {"hold more than", [&](PredictorSettings& s) { s.marginal_timing.spacing = 1e-300; }},
      {"DemonstrationContinuation", [&](PredictorSettings& s) { s.continuation.grid = 1000000000; }},
      {"horizon must be in [0,", [&](PredictorSettings& s) { s.horizon = -3; }},
      {"horizon must be in [0,", [&](PredictorSettings& s) { s.horizon = Eigen::Index(1) << 40; }},
      {"history must be at most", [&](PredictorSettings& s) { s.history = std::size_t(1) << 40; }},
  };
  for (const auto& b : bad) {
    PredictorSettings s;
    b.set(s);
    CAPTURE(b.what);
    CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, s), Catch::Contains(b.what));
    // The predictor's own settings are checked by PredictorSettings::check(), which a caller may
    // run before constructing anything; its parts' settings by the parts.
    const std::string what = b.what;
    if (what == "period_s" || what.rfind("horizon must", 0) == 0 || what.rfind("history must", 0) == 0)
      CHECK_THROWS_WITH(s.check(), Catch::Contains(b.what));
  }
  CHECK_NOTHROW(PredictorSettings{}.check());
  CHECK_NOTHROW(PredictorSettings::paper().check());
  // What the settings document as "off" is still accepted, and the predictor still predicts.
  PredictorSettings off;
  off.stop_fraction = 0;
  off.stop_time_s = inf;
  off.divergence_threshold = inf;
  off.recognition.early_margin = inf;
  off.recognition.unknown_threshold = inf;
  off.recognition.decision_time_s = inf;
  off.recognition.early_probability = inf;
  off.horizon = 0;
  off.marginal_timing.horizon = 1;
  PrescientPredictor<double> p(tasks, off);
  DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
  const Run r = stream(p, ch, 3.0, smooth_motion);
  CHECK(std::count(r.modes.begin(), r.modes.end(), PredictorMode::predicting) > 50);
  CHECK(r.comp_rms < r.delayed_rms);
}

TEST_CASE("a hostile stream never gives a non-finite reference, and a clean motion after it is predicted", "[pipeline][errors]") {
  // 20 s of packets of every bad kind mixed with reordered, duplicated, renumbered and
  // off-demonstration ones, and ticks with a NaN time; then a rest and one clean motion.
  const auto tasks = exact_task(smooth_motion, 3.0);
  PredictorSettings s;
  s.compensation = Compensation::forward;
  for (const unsigned seed : {1u, 2u, 3u}) {
    CAPTURE(seed);
    PrescientPredictor<double> p(tasks, s);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2));
    std::uint64_t seq = 0;
    long invalid = 0, refused = 0, nan_ticks = 0, error_ticks = 0, finite_refs = 0;
    double now = 0;
    for (long k = 0; k < 2000; ++k) {
      now = 0.01 * double(k);
      smooth_motion(std::fmod(now, 4.0), y);  // a motion every 4 s, restarting abruptly
      Packet<double> pk;
      pk.sequence = seq++;
      pk.send_time_s = now - 0.5 - 0.3 * u(rng);
      pk.values = y;
      bool bad = true;
      switch (rng() % 20) {
        case 0: pk.send_time_s = std::nan(""); break;
        case 1: pk.values(long(rng() % 2)) = std::numeric_limits<double>::infinity(); break;
        case 2: pk.values(long(rng() % 2)) = -1e200; break;            // finite, but its square's square is not
        case 3: pk.values = Eigen::VectorXd::Ones(3); break;            // wrong size
        case 4: pk.send_time_s = now + 1 + 10 * u(rng); break;          // from the future
        case 5: pk.send_time_s = now - 1e6; break;                      // far later than max_delay_s
        default: bad = false;
      }
      if (!bad) switch (rng() % 10) {
          case 0: pk.sequence = rng() % (seq + 5); break;                  // reordered, duplicated or ahead
          case 1: pk.sequence = seq + 1000000; break;                      // a jump in the numbering
          case 2: pk.values += 20 * Eigen::VectorXd::Random(2); break;     // far from every demonstration
          case 3: seq = 0; pk.sequence = 0; break;                         // the operator side restarts
          default: break;
        }
      const Status r = p.receive(pk, now);
      invalid += bad;
      refused += bad && r == Status::invalid_input;
      const bool nan_tick = u(rng) < 0.01;
      nan_ticks += nan_tick;
      const Status st = p.tick(nan_tick ? std::nan("") : now, ref);
      error_ticks += is_error(st);
      if (!is_error(st)) {
        REQUIRE(ref.allFinite());
        ++finite_refs;
      }
    }
    CHECK(refused == invalid);  // every bad packet refused, none taken
    CHECK(invalid > 400);
    CHECK(error_ticks == nan_ticks);  // only the ticks with a NaN time fail, and they say so
    CHECK(nan_ticks > 5);
    CHECK(finite_refs == 2000 - nan_ticks);
    // The same predictor, 3 s of rest, then one clean motion through a constant 0.5 s delay.
    DelayedChannel<double> ch({0.5, 0.0}, seed, 1024, 2);
    const double start = now + 0.01;
    double sc = 0, sd = 0;
    long scored = 0, predicting = 0;
    Eigen::VectorXd truth(2);
    for (long k = 0; k <= 700; ++k) {
      now = start + 0.01 * double(k);
      const double t = 0.01 * double(k) - 3.0;  // the motion starts 3 s into the rest
      smooth_motion(std::max(0.0, t), y);
      REQUIRE(is_success(ch.send(now, y)));
      ch.receive(now, [&](const Packet<double>& pk) { static_cast<void>(p.receive(pk, now)); });
      const Status st = p.tick(now, ref);
      REQUIRE(!is_error(st));
      REQUIRE(ref.allFinite());
      if (t < 1.5 || t > 3.0) continue;
      smooth_motion(t, truth);
      sc += (ref - truth).squaredNorm();
      sd += (p.receiver().newest() - truth).squaredNorm();
      predicting += p.state().mode == PredictorMode::predicting;
      ++scored;
    }
    CAPTURE(std::sqrt(sc / double(scored)), std::sqrt(sd / double(scored)), predicting, scored);
    CHECK(predicting == scored);
    CHECK(sc < 0.02 * 0.02 * sd);  // as exact as without the hostile stream before it (above)
  }
}

TEST_CASE("a glitched packet outside the bounds is rejected as if it had been lost", "[pipeline][errors]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 700, 2.5, 2.5)[0];
  // Signal 0 of the packet sent at 1.5 s, mid-motion, becomes `glitch`; or that packet is lost.
  struct Result {
    std::vector<Eigen::VectorXd> refs;
    long predicting = 0, rejected = 0;
  };
  const auto run = [&](const PredictorSettings& s, double glitch, bool lost) {
    PrescientPredictor<double> p(tasks, s);
    Result r;
    Eigen::VectorXd ref = Eigen::VectorXd::Zero(2);
    stream_demo(
        demo,
        [&](const Packet<double>& pk, double now) {
          if (pk.sequence != 150) {
            static_cast<void>(p.receive(pk, now));
          } else if (!lost) {
            Packet<double> g = pk;
            g.values(0) = glitch;
            r.rejected += p.receive(g, now) == Status::invalid_input;
          }
        },
        [&](double now) {
          static_cast<void>(p.tick(now, ref));
          r.refs.push_back(ref);
          r.predicting += now > 2.0 && p.state().mode == PredictorMode::predicting;
        });
    CHECK(p.receiver().rejected() == r.rejected);
    return r;
  };
  const auto same = [](const Result& a, const Result& b) {
    for (std::size_t k = 0; k < a.refs.size(); ++k)
      if (!(a.refs[k] == b.refs[k])) return false;
    return a.refs.size() == b.refs.size();
  };
  const auto finite = [](const Result& a) {
    return std::all_of(a.refs.begin(), a.refs.end(), [](const Eigen::VectorXd& v) { return v.allFinite(); });
  };
  PredictorSettings defaults;
  const Result lost = run(defaults, 0, true);
  REQUIRE(lost.predicting > 20);  // the glitch arrives while the prediction runs
  // By default a value the conditioning cannot square is rejected: the references are those of
  // the lost packet to the bit. A finite glitch within the bound is taken (and fallen back from);
  // the references stay finite.
  const Result huge = run(defaults, 1e200, false), large = run(defaults, 1e6, false);
  CHECK(huge.rejected == 1);
  CHECK(same(huge, lost));
  CHECK(large.rejected == 0);
  CHECK(!same(large, lost));
  CHECK(finite(large));
  // With the caller's bounds (the shape's workspace), the same glitch is rejected.
  PredictorSettings bounded;
  bounded.lower_bounds = Eigen::Vector2d(-100, -100);
  bounded.upper_bounds = Eigen::Vector2d(100, 100);
  const Result kept_out = run(bounded, 1e6, false);
  CHECK(kept_out.rejected == 1);
  CHECK(same(kept_out, lost));
  // One side alone is a bound on that side; the other stays at the default.
  PredictorSettings upper;
  upper.upper_bounds = Eigen::Vector2d(100, 100);
  CHECK(run(upper, 1e6, false).rejected == 1);
  CHECK(run(upper, -1e6, false).rejected == 0);
  // Bad bounds: a clear error.
  PredictorSettings bad;
  bad.lower_bounds = Eigen::Vector3d::Zero();
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("lower_bounds"));
  bad = {};
  bad.lower_bounds = Eigen::Vector2d(0, 1);
  bad.upper_bounds = Eigen::Vector2d(1, 0);
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("lower <= upper"));
  bad.upper_bounds = Eigen::Vector2d(1, std::nan(""));
  CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("lower <= upper"));
}

TEST_CASE("unsynchronised clocks: with the estimated offset the predictor predicts as with one clock", "[pipeline]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 700, 2.5, 2.5)[0];
  // The operator's clock is 1024 s behind the robot's. The robot ticks at 128 Hz, so that every
  // time of either clock, and their difference, is exact in binary: the stamps moved to the
  // robot's clock are then the one-clock stamps to the bit, and so must the references be.
  const double behind = 1024.0, period = 1.0 / 128;
  // The offset (robot − operator) from four request/response exchanges with one-way delays of
  // 47 to 70 ms, the same both ways (the NTP formula's assumption).
  ClockOffsetEstimator clock;
  for (int i = 0; i < 4; ++i) {
    const double t1 = 0.25 * i, one_way = period * (6 + i), t2 = t1 + one_way + behind, t3 = t2 + period / 4;
    clock.add_exchange(t1, t2, t3, t3 - behind + one_way);
  }
  REQUIRE(clock.offset_s == behind);
  PredictorSettings s;
  s.period_s = period;
  struct Result {
    std::vector<Eigen::VectorXd> refs;
    std::vector<PredictorMode> modes;
    long rejected = 0;
  };
  const auto run = [&](double stamp_shift, double offset) {
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
    Result r;
    Eigen::VectorXd y(2), ref = Eigen::VectorXd::Zero(2);
    for (long k = 0; k <= 512; ++k) {
      const double now = period * double(k);
      y = demo.values.row(std::min<Eigen::Index>(demo.samples() - 1, k)).transpose();
      REQUIRE(is_success(ch.send(now - stamp_shift, y)));  // stamped by the operator's clock
      ch.receive(now - stamp_shift, [&](const Packet<double>& pk) {
        r.rejected += p.receive(pk, now, offset) == Status::invalid_input;
      });
      static_cast<void>(p.tick(now, ref));
      r.refs.push_back(ref);
      r.modes.push_back(p.state().mode);
    }
    return r;
  };
  const Result one_clock = run(0, 0), offset = run(behind, clock.offset_s), ignored = run(behind, 0);
  REQUIRE(std::count(one_clock.modes.begin(), one_clock.modes.end(), PredictorMode::predicting) > 50);
  CHECK(offset.rejected == 0);
  CHECK(offset.modes == one_clock.modes);
  long same = 0;
  for (std::size_t k = 0; k < one_clock.refs.size(); ++k) same += offset.refs[k] == one_clock.refs[k];
  CHECK(same == long(one_clock.refs.size()));
  // Without the offset every packet seems 1024 s late: all rejected, the predictor keeps waiting.
  CHECK(ignored.rejected == long(one_clock.refs.size()) - 64);  // 0.5 s of packets still in flight
  CHECK(std::all_of(ignored.modes.begin(), ignored.modes.end(), [](PredictorMode m) { return m == PredictorMode::waiting; }));
}

TEST_CASE("times from any origin predict alike, and times the scalar cannot resolve are refused", "[pipeline][errors]") {
  const DelayModel channel = DelayModel::paper(0.75);
  SECTION("double: a Unix time as the origin") {
    const TaskSet<double> tasks = test::three_shape_tasks<double>();
    const auto zero = test::stream_motion(tasks, 1, channel, 5), unix_time = test::stream_motion(tasks, 1, channel, 5, 1.7e9);
    REQUIRE(zero.predicting > 50);
    CHECK(unix_time.invalid == 0);
    CHECK(unix_time.rejected == 0);
    CHECK(std::abs(unix_time.predicting - zero.predicting) <= 2);
    // Stamps round at 2.4e-7 s there, so a threshold on a time (an interval, an arrival) may be
    // crossed a tick apart: the references differ at a few ticks, not in the whole.
    CHECK(test::rms_difference(zero.references, unix_time.references) < 0.01 * test::rms(zero.references));
  }
  SECTION("float: from 1 000 s as from 0; a Unix time refused at every packet and tick") {
    const TaskSet<float> tasks = test::three_shape_tasks<float>();
    const auto zero = test::stream_motion(tasks, 1, channel, 5), late = test::stream_motion(tasks, 1, channel, 5, 1000.0),
               unix_time = test::stream_motion(tasks, 1, channel, 5, 1.7e9);
    REQUIRE(zero.predicting > 50);
    CHECK(std::abs(late.predicting - zero.predicting) <= 2);
    CHECK(late.rejected == 0);
    CHECK(test::rms_difference(zero.references, late.references) < 0.01 * test::rms(zero.references));
    CHECK(unix_time.predicting == 0);
    CHECK(unix_time.invalid == long(unix_time.references.size()));
    CHECK(unix_time.rejected == unix_time.sent);
    CHECK(unix_time.references.back().isZero());  // the caller's reference is left as it was
  }
  CHECK(PacketReceiver<float>::resolvable(8000.0f));
  CHECK_FALSE(PacketReceiver<float>::resolvable(9000.0f));
  CHECK(PacketReceiver<double>::resolvable(1.7e9));
  CHECK_FALSE(PacketReceiver<double>::resolvable(1e13));
}

TEST_CASE("anchoring makes the prediction continuous with the newest received sample", "[pipeline]") {
  // Zero delay and forward compensation: the anticipated time is the newest sample's own time, so
  // the anchored reference must be that sample exactly, however well the posterior fits it; the
  // posterior mean alone is not (the operator deviates from the identical demonstrations).
  const auto tasks = exact_task(smooth_motion, 3.0);
  const auto deviating = [](double t, Eigen::VectorXd& y) {
    smooth_motion(t, y);
    const double u = std::clamp((t - 1.4) / 0.2, 0.0, 1.0);
    y(0) += 0.8 * u * u * (3 - 2 * u);  // an offset that appears mid-motion and persists
  };
  for (const bool anchor : {false, true}) {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    s.anchor = anchor;
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.0, 0.0}, 1, 1024, 2);
    Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2));
    double worst = 0;
    long predicting = 0;
    for (long k = 0; k <= 300; ++k) {
      const double now = 0.01 * double(k);
      deviating(now, y);
      static_cast<void>(tick(p, ch, now, y, ref));
      if (p.state().mode != PredictorMode::predicting) continue;
      ++predicting;
      worst = std::max(worst, (ref - p.receiver().newest()).cwiseAbs().maxCoeff());
    }
    CAPTURE(anchor, worst, predicting);
    CHECK(predicting > 100);
    if (anchor)
      CHECK(worst < 1e-9);
    else
      CHECK(worst > 1e-3);
  }
}

TEST_CASE("soft anticipation predicts before the decision, continuously, from the task posterior", "[pipeline]") {
  // Two tasks that share x and mirror y; the decision is held back to 1 s of motion, so the
  // window between the onset and the decision is long. Soft anticipation must beat the delayed
  // command there, without jumps; switched off, the reference is the delayed command itself.
  const auto mirrored = [](double t, Eigen::VectorXd& y) {
    smooth_motion(t, y);
    y(1) = -y(1);
  };
  const auto a = exact_task(smooth_motion, 3.0), b = exact_task(mirrored, 3.0);
  const TaskSet<double> tasks({a.model(0), b.model(0)}, {"up", "down"});
  double hard_worst_step = 0;  // the largest per-tick step of the paper's blending alone
  for (const bool soft : {false, true}) {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    s.soft_anticipation = soft;
    s.recognition.early_margin = 1e9;  // decide at decision_time_s only
    s.recognition.decision_time_s = 1.0;
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
    Eigen::VectorXd y(2), truth(2), ref(Eigen::VectorXd::Zero(2)), previous(2);
    double sc = 0, sd = 0, worst_step = 0, worst_delayed_gap = 0;
    long window = 0, soft_ticks = 0;
    bool has_previous = false;
    for (long k = 0; k <= 400; ++k) {
      const double now = 0.01 * double(k);
      smooth_motion(std::min(now, 3.0), y);
      if (tick(p, ch, now, y, ref) == Status::warming_up) continue;
      REQUIRE(ref.allFinite());
      if (has_previous) worst_step = std::max(worst_step, (ref - previous).cwiseAbs().maxCoeff());
      previous = ref;
      has_previous = true;
      soft_ticks += p.state().soft;
      if (p.state().task >= 0 || p.state().mode != PredictorMode::delayed || now < 0.8) continue;
      ++window;  // after the onset and the soft ramp, before the decision
      smooth_motion(std::min(now, 3.0), truth);
      sc += (ref - truth).squaredNorm();
      sd += (p.receiver().newest() - truth).squaredNorm();
      worst_delayed_gap = std::max(worst_delayed_gap, (ref - p.receiver().newest()).cwiseAbs().maxCoeff());
    }
    CAPTURE(soft, window, soft_ticks, std::sqrt(sc / double(window)), std::sqrt(sd / double(window)), worst_step);
    REQUIRE(window > 30);
    if (soft) {
      CHECK(worst_step <= 1.05 * hard_worst_step);  // no step beyond what Eq. (20)'s ramps take anyway
      CHECK(soft_ticks > window);
      CHECK(sc < 0.25 * sd);  // RMS error below half the delayed command's
    } else {
      CHECK(soft_ticks == 0);
      CHECK(worst_delayed_gap == 0.0);
      hard_worst_step = worst_step;
      CHECK(hard_worst_step < 5.0);
    }
  }
}

TEST_CASE("duration averaging anticipates the mean over the duration posterior", "[pipeline]") {
  // Demonstrations of different durations make T̂ uncertain. With averaging on, the reference
  // in the predicting mode must equal the 3-point Gauss–Hermite mean over log T of the anchored
  // prediction, recomputed here from the posterior; at T̂ alone it differs.
  const auto tasks = TaskSet<double>({learn_promp(test::shape_demos(2, 6, 21, 2.5, 3.5))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 777, 3.2, 3.2)[0];
  for (const bool averaging : {false, true}) {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    s.duration_averaging = averaging;
    s.continuation_weight = 0;  // the ProMP's prediction alone (the blend has its own test)
    s.velocity_horizon_s = 0;  // velocity matching has its own test
    PrescientPredictor<double> p(tasks, s);
    Eigen::VectorXd mean(2), other(2);
    long checked = 0;
    double worst = 0, worst_central = 0, sigma = 0;
    on_predicting_ticks(p, demo, [&](const PredictorState& st, const Eigen::VectorXd& ref) {
      const double t_ref = st.reference_time_s, t_new = p.receiver().newest_send_time_s() - st.onset_s;
      const double d = st.duration_s, spread = std::exp(std::sqrt(3.0) * st.duration_log_sigma);
      sigma = std::max(sigma, st.duration_log_sigma);
      // Gauss–Hermite mean of the displacement, and the displacement at T̂ alone.
      Eigen::VectorXd disp = Eigen::VectorXd::Zero(2), central(2);
      const std::pair<double, double> nodes[3] = {{1.0, 2.0 / 3.0}, {spread, 1.0 / 6.0}, {1.0 / spread, 1.0 / 6.0}};
      for (const auto& [f, w] : nodes) {
        REQUIRE(is_success(p.posterior().mean_at(ProMP<double>::phase(t_ref, d * f), s.prediction_shrinkage, mean)));
        REQUIRE(is_success(p.posterior().mean_at(ProMP<double>::phase(t_new, d * f), s.prediction_shrinkage, other)));
        disp += w * (mean - other);
        if (f == 1.0) central = mean - other;
      }
      const Eigen::VectorXd expected = p.receiver().newest() + (averaging ? disp : central);
      worst = std::max(worst, (ref - expected).cwiseAbs().maxCoeff());
      worst_central = std::max(worst_central, (disp - central).cwiseAbs().maxCoeff());
      ++checked;
    });
    CAPTURE(averaging, checked, worst, worst_central, sigma);
    REQUIRE(checked > 50);
    CHECK(sigma > 0.005);              // the durations are uncertain …
    CHECK(worst_central > 1e-3);       // … so averaging changes the reference,
    CHECK(worst < 1e-9);               // and the predictor computes exactly the chosen rule
  }
}

TEST_CASE("prediction shrinkage anticipates the prior mean plus lambda times the posterior's update", "[pipeline]") {
  // With λ the reference is y_newest + d(t_ref) − d(t_newest), d = μ_prior + λ (μ_post − μ_prior),
  // recomputed here from the posterior and the prior ProMP; λ = 1 is the posterior's displacement.
  const auto tasks = TaskSet<double>({learn_promp(test::shape_demos(2, 6, 21, 2.5, 3.5))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 778, 3.0, 3.0)[0];
  const auto& prior = tasks.model(0);
  for (const double lambda : {1.0, 0.6, 0.0}) {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    s.duration_averaging = false;
    s.prediction_shrinkage = lambda;
    s.continuation_weight = 0;
    s.velocity_horizon_s = 0;  // velocity matching has its own test
    PrescientPredictor<double> p(tasks, s);
    Eigen::VectorXd post_ref(2), post_new(2);
    long checked = 0;
    double worst = 0, update = 0;
    on_predicting_ticks(p, demo, [&](const PredictorState& st, const Eigen::VectorXd& ref) {
      const double z_ref = ProMP<double>::phase(st.reference_time_s, st.duration_s);
      const double z_new = ProMP<double>::phase(p.receiver().newest_send_time_s() - st.onset_s, st.duration_s);
      REQUIRE(is_success(p.posterior().mean_at(z_ref, post_ref)));
      REQUIRE(is_success(p.posterior().mean_at(z_new, post_new)));
      const Eigen::VectorXd prior_disp = prior.mean_at(z_ref) - prior.mean_at(z_new);
      const Eigen::VectorXd post_disp = post_ref - post_new;
      const Eigen::VectorXd expected = p.receiver().newest() + prior_disp + lambda * (post_disp - prior_disp);
      worst = std::max(worst, (ref - expected).cwiseAbs().maxCoeff());
      update = std::max(update, (post_disp - prior_disp).cwiseAbs().maxCoeff());
      ++checked;
    });
    CAPTURE(lambda, checked, worst, update);
    REQUIRE(checked > 50);
    CHECK(update > 1e-3);  // the observations move the posterior, so λ matters …
    CHECK(worst < 1e-9);   // … and the predictor computes exactly the shrunk displacement
  }
  PredictorSettings bad;
  for (const double l : {-0.1, 1.5, std::nan("")}) {
    bad.prediction_shrinkage = l;
    CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("prediction_shrinkage"));
  }
}

TEST_CASE("the demonstrations' continuation is blended into the prediction with weight beta", "[pipeline]") {
  // The reference is (1 − β) (y_newest + m(t_ref) − m(t_newest)) + β (y_newest + d(t_ref) − d(t_newest)),
  // m the shrunk posterior mean and d the continuation, recomputed here; and the predictor's
  // continuation is the one a DemonstrationContinuation fed the received samples gives.
  const auto tasks = TaskSet<double>({learn_promp(test::shape_demos(2, 6, 21, 2.5, 3.5))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 779, 3.0, 3.0)[0];
  for (const double beta : {0.4, 1.0}) {
    PredictorSettings s;
    s.compensation = Compensation::forward;
    s.duration_averaging = false;
    s.continuation_weight = beta;
    s.velocity_horizon_s = 0;  // velocity matching has its own test
    PrescientPredictor<double> p(tasks, s);
    REQUIRE(p.continuation() != nullptr);
    Received received;
    Eigen::VectorXd m_ref(2), m_new(2), d_ref(2), d_new(2);
    long checked = 0;
    double worst = 0, gap = 0;
    on_predicting_ticks(p, demo, [&](const PredictorState& st, const Eigen::VectorXd& ref) {
      const double t_ref = st.reference_time_s, t_new = p.receiver().newest_send_time_s() - st.onset_s;
      const double lambda = s.prediction_shrinkage;
      REQUIRE(is_success(p.posterior().mean_at(ProMP<double>::phase(t_ref, st.duration_s), lambda, m_ref)));
      REQUIRE(is_success(p.posterior().mean_at(ProMP<double>::phase(t_new, st.duration_s), lambda, m_new)));
      const auto* c = p.continuation();
      REQUIRE(c->aligned() > 0);
      REQUIRE(is_success(c->displacement_at(t_ref, d_ref)));
      REQUIRE(is_success(c->displacement_at(t_new, d_new)));
      const Eigen::VectorXd promp = p.receiver().newest() + m_ref - m_new;
      const Eigen::VectorXd continued = p.receiver().newest() + d_ref - d_new;
      const Eigen::VectorXd expected = (1 - beta) * promp + beta * continued;
      worst = std::max(worst, (ref - expected).cwiseAbs().maxCoeff());
      gap = std::max(gap, (promp - continued).cwiseAbs().maxCoeff());
      const bool recheck = checked == 0 || checked == 150;
      ++checked;
      if (recheck) {  // the same alignment from the received samples
        DemonstrationContinuation<double> again(tasks);
        for (const auto& [sent, values] : received)
          if (sent >= st.onset_s) static_cast<void>(again.observe(sent - st.onset_s, values));
        CHECK(again.aligned() == c->aligned());
        for (Eigen::Index i = 0; i < again.demonstrations(); ++i) {
          CHECK(again.weight(i) == Approx(c->weight(i)));
          CHECK(again.reached_time_s(i) == Approx(c->reached_time_s(i)));
        }
      }
    }, &received);
    CAPTURE(beta, checked, worst, gap);
    REQUIRE(checked > 50);
    CHECK(gap > 1e-3);    // the two predictions differ, so β matters …
    CHECK(worst < 1e-9);  // … and the predictor computes exactly the blend
  }
  PredictorSettings off;
  off.continuation_weight = 0;
  CHECK(PrescientPredictor<double>(tasks, off).continuation() == nullptr);
  PredictorSettings bad;
  for (const double b : {-0.1, 1.5, std::nan("")}) {
    bad.continuation_weight = b;
    CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("continuation_weight"));
  }
}

TEST_CASE("velocity matching adds the gap to the observed velocity, relaxing with the horizon", "[pipeline]") {
  // The reference is the blend above, P(t_ref), plus g · h (1 − e^(−(t_ref − t_new) / h)), with
  // g = (P(t_o) − y(t_o)) / (t_new − t_o) at the received sample nearest 0.1 s before the newest,
  // all recomputed here from the posterior, the continuation and the received samples.
  const auto tasks = TaskSet<double>({learn_promp(test::shape_demos(2, 6, 21, 2.5, 3.5))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 780, 3.0, 3.0)[0];
  const double beta = 0.4, h = 0.25;
  PredictorSettings s;
  s.compensation = Compensation::forward;
  s.duration_averaging = false;
  s.continuation_weight = beta;
  s.velocity_horizon_s = h;
  s.velocity_window_s = 0.1;

  SECTION("the reference is the blended prediction plus the matched term") {
    PrescientPredictor<double> p(tasks, s);
    Received received;
    Eigen::VectorXd m(2), m_new(2), d(2), d_new(2);
    long checked = 0;
    double worst = 0, worst_gap = 0, largest_gap = 0, largest_term = 0;
    on_predicting_ticks(p, demo, [&](const PredictorState& st, const Eigen::VectorXd& reference) {
      const double newest = p.receiver().newest_send_time_s(), t_new = newest - st.onset_s;
      const auto* c = p.continuation();
      REQUIRE(c != nullptr);
      REQUIRE(is_success(p.posterior().mean_at(ProMP<double>::phase(t_new, st.duration_s), s.prediction_shrinkage, m_new)));
      REQUIRE(is_success(c->displacement_at(t_new, d_new)));
      const auto blended = [&](double t) {  // P(t): the anchored, blended prediction without matching
        REQUIRE(is_success(p.posterior().mean_at(ProMP<double>::phase(t, st.duration_s), s.prediction_shrinkage, m)));
        REQUIRE(is_success(c->displacement_at(t, d)));
        return Eigen::VectorXd((1 - beta) * (p.receiver().newest() + m - m_new) + beta * (p.receiver().newest() + d - d_new));
      };
      REQUIRE(st.velocity_partner_s >= 0);  // 100 Hz packets: there is always one
      CHECK(newest - st.velocity_partner_s == Approx(0.1).margin(1e-9));
      const Eigen::VectorXd* y_o = nullptr;
      for (const auto& [sent, values] : received)
        if (sent == st.velocity_partner_s) y_o = &values;
      REQUIRE(y_o != nullptr);
      const Eigen::VectorXd gap = (blended(st.velocity_partner_s - st.onset_s) - *y_o) / (newest - st.velocity_partner_s);
      const double ramp = h * (1 - std::exp(-(st.reference_time_s - t_new) / h));
      const Eigen::VectorXd expected = blended(st.reference_time_s) + gap * ramp;
      worst = std::max(worst, (reference - expected).cwiseAbs().maxCoeff());
      worst_gap = std::max(worst_gap, (p.velocity_gap() - gap).cwiseAbs().maxCoeff());
      largest_gap = std::max(largest_gap, gap.cwiseAbs().maxCoeff());
      largest_term = std::max(largest_term, (gap * ramp).cwiseAbs().maxCoeff());
      ++checked;
    }, &received);
    CAPTURE(checked, worst, worst_gap, largest_gap, largest_term);
    REQUIRE(checked > 50);
    CHECK(largest_term > 1e-3);  // the prediction's velocity differs from the observed, so matching matters …
    CHECK(worst < 1e-9);         // … and the predictor adds exactly the matched term
    CHECK(worst_gap < 1e-9);
  }
  SECTION("without an earlier sample in the window there is no matching") {
    PredictorSettings wide = s;
    wide.velocity_window_s = 50.0;  // no sample 25 to 75 s before the newest
    PrescientPredictor<double> q(tasks, wide);
    long predicting = 0;
    on_predicting_ticks(q, demo, [&](const PredictorState& st, const Eigen::VectorXd&) {
      ++predicting;
      CHECK(st.velocity_partner_s == -1);
      CHECK(q.velocity_gap().isZero(0.0));
    });
    CHECK(predicting > 50);
  }
  SECTION("bad settings throw") {
    for (const double bad_h : {-0.1, std::nan(""), std::numeric_limits<double>::infinity()}) {
      PredictorSettings bad;
      bad.velocity_horizon_s = bad_h;
      CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("velocity_horizon_s"));
    }
    for (const double bad_w : {0.0, -1.0, std::nan("")}) {
      PredictorSettings bad;
      bad.velocity_window_s = bad_w;
      CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("velocity_window_s"));
    }
    PredictorSettings off;
    off.velocity_horizon_s = 0;
    off.velocity_window_s = 0;  // unused when off
    CHECK_NOTHROW(PrescientPredictor<double>(tasks, off));
  }
}

/// Demonstrations that start apart and end together at (0, 8), like handwriting towards a target:
/// p(s) = (1 − e(s)) p0_i + e(s) (0, 8) + 3 (1 + a_i) sin(π s) (1, 0), e = smoothstep, durations
/// in [2.5, 3.5] s at 100 Hz.
std::vector<Demonstration> converging_demos(int demos, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Demonstration> out;
  for (int i = 0; i < demos; ++i) {
    const double x0 = 2 * u(rng), y0 = 2 * u(rng), a = 0.2 * u(rng), duration = 3.0 + 0.5 * u(rng);
    out.push_back(test::sampled_demo("converging " + std::to_string(i), {"x", "y"}, duration, int(duration * 100) + 1,
                                     [&](double s) {
                                       const double e = s * s * (3 - 2 * s);
                                       return Eigen::Vector2d((1 - e) * x0 + 3 * (1 + a) * std::sin(M_PI * s), (1 - e) * y0 + 8 * e);
                                     }));
  }
  return out;
}

TEST_CASE("the offset fade returns the prediction to the posterior mean where the demonstrations agree", "[pipeline]") {
  // The reference is m + f (P − m): P the prediction without the fade (a twin predictor with
  // offset_fade 0, fed the same packets, whose state is the same), m the posterior mean at
  // t_ref, f = min(1, s(t_ref) / s(t_newest))^p per signal, s the prior standard deviation.
  const auto tasks = TaskSet<double>({learn_promp(converging_demos(6, 31))}, {"converging"});
  const auto demo = converging_demos(1, 977)[0];
  PredictorSettings s;
  s.compensation = Compensation::forward;
  s.duration_averaging = false;  // m is the posterior mean at T̂
  PredictorSettings off = s;
  off.offset_fade = 0;
  CHECK(s.offset_fade == 0.5);  // the default
  PrescientPredictor<double> p(tasks, s), q(tasks, off);
  Eigen::VectorXd ref(Eigen::VectorXd::Zero(2)), ref_off(Eigen::VectorXd::Zero(2)), m(2), mean(2), var_new(2), var_ref(2);
  long checked = 0, faded = 0;
  double worst = 0, moved = 0;
  bool shrunk = true;
  stream_demo(
      demo,
      [&](const Packet<double>& pk, double now) {
        static_cast<void>(p.receive(pk, now));
        static_cast<void>(q.receive(pk, now));
      },
      [&](double now) {
        static_cast<void>(p.tick(now, ref));
        static_cast<void>(q.tick(now, ref_off));
        const auto& st = p.state();
        REQUIRE(st.mode == q.state().mode);
        if (st.mode != PredictorMode::predicting || st.used_buffer || q.state().used_buffer) return;
        const double t_new = p.receiver().newest_send_time_s() - st.onset_s;
        REQUIRE(is_success(
            p.posterior().mean_at(ProMP<double>::phase(st.reference_time_s, st.duration_s), s.prediction_shrinkage, m)));
        tasks.prior_at(0, ProMP<double>::phase(t_new, st.duration_s), mean, var_new);
        tasks.prior_at(0, ProMP<double>::phase(st.reference_time_s, st.duration_s), mean, var_ref);
        const Eigen::ArrayXd f = (var_ref.array() / var_new.array()).sqrt().min(1.0).pow(s.offset_fade);
        const Eigen::VectorXd expected = m.array() + f * (ref_off - m).array();
        worst = std::max(worst, (ref - expected).cwiseAbs().maxCoeff());
        faded += (f < 0.9).any();
        ++checked;
        moved = std::max(moved, (ref - ref_off).cwiseAbs().maxCoeff());
        if (f.maxCoeff() < 1) {  // each signal's departure is scaled down, none scaled up
          const Eigen::ArrayXd was = (ref_off - m).array().abs(), now_d = (ref - m).array().abs();
          shrunk &= (now_d <= was + 1e-12).all();
        }
      });
  CAPTURE(checked, faded, worst, moved);
  REQUIRE(checked > 50);
  CHECK(faded > 20);     // the demonstrations converge, so the fade matters …
  CHECK(moved > 1e-3);
  CHECK(worst < 1e-9);   // … and it is exactly m + f (P − m)
  CHECK(shrunk);

  SECTION("bad settings throw") {
    for (const double bad : {-0.1, std::nan(""), std::numeric_limits<double>::infinity()}) {
      PredictorSettings b;
      b.offset_fade = bad;
      CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, b), Catch::Contains("offset_fade"));
    }
  }
}

TEST_CASE("with sample spacing on, the posterior weighs the samples by the measured packet interval", "[pipeline]") {
  // The operator sends every 20 ms while the robot ticks every 10 ms: the posterior's noise must
  // be Σ*_y · h T̂ / 0.02 s, from the measured interval, not from the control period; with the
  // setting off it is Σ*_y.
  const auto tasks = TaskSet<double>({learn_promp(test::shape_demos(2, 6, 21, 2.5, 3.5))}, {"shape"});
  const auto demo = test::shape_demos(2, 1, 778, 3.0, 3.0)[0];
  for (const bool spaced : {false, true}) {
    PredictorSettings s;
    s.sample_spacing = spaced;
    PrescientPredictor<double> p(tasks, s);
    DelayedChannel<double> ch({0.3, 0.0}, 5, 1024, 2);
    Eigen::VectorXd y(2), ref(Eigen::VectorXd::Zero(2));
    long checked = 0;
    double worst = 0;
    for (long k = 0; k <= 400; ++k) {
      const double now = 0.01 * double(k);
      y = demo.values.row(std::min<Eigen::Index>(demo.samples() - 1, Eigen::Index(std::lround(now * 100)))).transpose();
      if (k % 2 == 0) REQUIRE(is_success(ch.send(now, y)));
      ch.receive(now, [&](const Packet<double>& pk) { static_cast<void>(p.receive(pk, now)); });
      static_cast<void>(p.tick(now, ref));
      if (p.state().mode != PredictorMode::predicting) continue;
      const double h = p.posterior().model().basis().width();
      const double factor = spaced ? std::max(1.0, h * p.state().duration_s / 0.02) : 1.0;
      const Eigen::VectorXd expected = p.posterior().model().noise_variance() * factor;
      worst = std::max(worst, ((p.posterior().sample_noise() - expected).array() / expected.array()).abs().maxCoeff());
      ++checked;
    }
    CAPTURE(spaced, checked, worst);
    REQUIRE(checked > 50);
    CHECK(worst < 1e-9);
  }
}

TEST_CASE("jump absorption takes a burst's jump at the signals' speed limits and fades the rest", "[pipeline]") {
  // Two predictors get the same packets: one without jump absorption (its reference r* is the
  // other's input, as the absorption does not feed back), one with it. The channel holds what
  // is sent in [1.0, 1.4) s and delivers it with the packet due next, after the decision: the
  // newest sample, and r* with it, jumps by 0.4 s of motion in one tick. With τ = 0.1 s the
  // offset's exponential fade is below the limit; with τ = 0.01 s the limit caps it.
  const auto tasks = exact_task(smooth_motion, 3.0);
  const double tau = GENERATE(0.1, 0.01);
  PredictorSettings off;
  PredictorSettings on = off;
  on.jump_time_constant_s = tau;
  PrescientPredictor<double> p_off(tasks, off), p_on(tasks, on);
  // The limits: twice the prior mean's peak speed, which is the demonstrations' (a: 40 · 1.5 / 3
  // units/s at mid-motion; b by finite differences of the motion on a fine grid).
  Eigen::VectorXd y(2), y0(2), ref_off(Eigen::VectorXd::Zero(2)), ref_on(ref_off), prev_off(2), prev_on(2);
  double peak_b = 0;
  smooth_motion(0, y0);
  for (int g = 1; g <= 30000; ++g) {
    smooth_motion(3.0 * g / 30000, y);
    peak_b = std::max(peak_b, std::abs(y(1) - y0(1)) * 10000);
    y0 = y;
  }
  CAPTURE(tau, p_on.jump_speed_limits().transpose(), peak_b);
  CHECK(p_on.jump_speed_limits()(0) == Approx(2 * 20.0).epsilon(0.03));
  CHECK(p_on.jump_speed_limits()(1) == Approx(2 * peak_b).epsilon(0.03));
  const Eigen::VectorXd limit = p_on.jump_speed_limits() * 0.01;  // per tick
  for (int pass = 0; pass < 2; ++pass) {  // the second after reset(): the same again
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
    std::vector<Packet<double>> held;
    bool started = false, identical = true, clamped = false;
    double jump_off = 0, step_on = 0, excess = 0, offset = 0;
    long predicting = 0;
    for (long k = 0; k <= 500; ++k) {
      const double now = 0.01 * double(k);
      smooth_motion(now, y);
      REQUIRE(is_success(ch.send(now, y)));
      ch.receive(now, [&](const Packet<double>& pk) {
        if (pk.send_time_s >= 1.0 - 1e-9 && pk.send_time_s < 1.4 - 1e-9) {
          held.push_back(pk);
          return;
        }
        for (const auto& h : held)
          for (auto* p : {&p_off, &p_on}) static_cast<void>(p->receive(h, now));
        held.clear();
        for (auto* p : {&p_off, &p_on}) static_cast<void>(p->receive(pk, now));
      });
      const Status s_off = p_off.tick(now, ref_off), s_on = p_on.tick(now, ref_on);
      REQUIRE(s_off == s_on);  // the absorption changes the reference only
      REQUIRE(ref_on.allFinite());
      if (s_on == Status::warming_up) continue;
      predicting += p_on.state().mode == PredictorMode::predicting;
      if (started) {
        const Eigen::ArrayXd d_off = (ref_off - prev_off).array().abs(), d_on = (ref_on - prev_on).array().abs();
        // Until r* first moves faster than a limit, the reference is r* itself.
        clamped = clamped || (d_off > limit.array()).any();
        if (!clamped) identical = identical && ref_on == ref_off;
        jump_off = std::max(jump_off, (d_off / limit.array()).maxCoeff());
        step_on = std::max(step_on, (d_on / limit.array()).maxCoeff());
        // Per tick the reference moves at most the limit plus the fade of the offset it had:
        // (1 − e^(−0.01 / τ)) |o|, at most the limit (or the fade with T̄ = 3 s, if more).
        const Eigen::ArrayXd o = (prev_on - prev_off).array().abs();
        const Eigen::ArrayXd fade = ((1 - std::exp(-0.01 / tau)) * o).min(limit.array().max((1 - std::exp(-0.01 / 3.0)) * o));
        excess = std::max(excess, (d_on - limit.array() - fade - 1e-9).maxCoeff());
        offset = std::max(offset, (ref_on - ref_off).cwiseAbs().maxCoeff());
        // jump_offset() is the departure from r*; the predictor without absorption has none.
        REQUIRE((p_on.jump_offset() - (ref_on - ref_off)).cwiseAbs().maxCoeff() < 1e-9);
        REQUIRE(p_off.jump_offset().isZero());
      } else {
        CHECK(ref_on == ref_off);  // the first reference is r*
      }
      started = true;
      prev_off = ref_off;
      prev_on = ref_on;
    }
    CAPTURE(pass, jump_off, step_on, excess, offset, predicting);
    CHECK(predicting > 100);
    CHECK(identical);
    CHECK(jump_off > 5);               // r* jumped by more than 5 ticks' worth of a limit …
    CHECK(step_on <= 2 + 1e-6);        // … the reference never moved by more than 2
    CHECK(step_on < 0.6 * jump_off);
    CHECK(excess <= 0);
    CHECK(offset > 1);                 // the offset was real (the signals span 0 to 40) …
    CHECK((ref_on - ref_off).norm() < 1e-6);  // … and faded within the 2 s at rest
    p_off.reset();
    p_on.reset();
  }
  // A signal constant in the demonstrations has the limit 0: what the operator moves it by
  // still reaches the reference, fading with the task's T̄ (3 s).
  {
    const auto flat = exact_task(
        [](double t, Eigen::VectorXd& v) {
          smooth_motion(t, v);
          v(1) = 0;
        },
        3.0);
    PrescientPredictor<double> f_off(flat, off), f_on(flat, on);
    CHECK(f_on.jump_speed_limits()(1) == 0);
    DelayedChannel<double> ch({0.5, 0.0}, 1, 1024, 2);
    double gap_at_2s = 0;
    for (long k = 0; k <= 1200; ++k) {
      const double now = 0.01 * double(k);
      smooth_motion(now, y);
      y(1) = now >= 1.0 ? 5.0 : 0.0;  // the operator moves b, which no demonstration did
      REQUIRE(is_success(ch.send(now, y)));
      ch.receive(now, [&](const Packet<double>& pk) {
        for (auto* p : {&f_off, &f_on}) static_cast<void>(p->receive(pk, now));
      });
      static_cast<void>(f_off.tick(now, ref_off));
      static_cast<void>(f_on.tick(now, ref_on));
      if (k == 200) gap_at_2s = std::abs(ref_on(1) - ref_off(1));
    }
    CAPTURE(gap_at_2s, ref_on.transpose(), ref_off.transpose());
    CHECK(ref_off(1) == Approx(5.0));
    CHECK(gap_at_2s > 0.5);                               // absorbed at first …
    CHECK(std::abs(ref_on(1) - ref_off(1)) < 0.25);       // … then faded: e^(−10.5 / 3) · 5 = 0.15
  }
  // Bad settings are refused at construction.
  for (const auto& [bad_tau, factor] : {std::pair{-0.1, 2.0}, std::pair{std::nan(""), 2.0}, std::pair{HUGE_VAL, 2.0},
                                        std::pair{0.1, 0.0}, std::pair{0.1, -1.0}, std::pair{0.1, std::nan("")}}) {
    PredictorSettings bad;
    bad.jump_time_constant_s = bad_tau;
    bad.jump_speed_factor = factor;
    CAPTURE(bad_tau, factor);
    CHECK_THROWS_WITH(PrescientPredictor<double>(tasks, bad), Catch::Contains("jump_time_constant_s"));
  }
}

TEST_CASE("with grid timing the predictor re-estimates the duration of a time-scaled operator", "[pipeline]") {
  const TaskSet<double> tasks({learn_promp(test::shape_demos(2, 6, 11, 2.0, 3.0))}, {"shape"});
  const double mean = tasks.model(0).mean_duration_s();
  for (const double duration : {2.1, 2.9}) {
    const auto demo = test::shape_demos(2, 1, 700, duration, duration)[0];
    double estimate[3] = {0, 0, 0};  // the fit, the predictive score, the likelihood
    for (const int timing : {0, 1, 2}) {
      PredictorSettings s;
      s.compensation = Compensation::forward;
      s.grid_timing = timing > 0;
      if (timing == 2) s.marginal_timing = MarginalTimingSettings{};
      PrescientPredictor<double> p(tasks, s);
      DelayedChannel<double> ch(DelayModel::paper(0.5), 3, 1024, 2);
      Eigen::VectorXd ref(Eigen::VectorXd::Zero(2));
      for (Eigen::Index k = 0; k < demo.samples(); ++k) {
        static_cast<void>(tick(p, ch, 0.01 * double(k), demo.values.row(k).transpose(), ref));
        if (k == Eigen::Index(0.9 * double(demo.samples()))) estimate[timing] = p.state().duration_s;
      }
    }
    CAPTURE(duration, mean, estimate[0], estimate[1], estimate[2]);
    // Both grid scores moved the estimate away from the fit's, towards the operator's duration;
    // the likelihood to within 0.1 in log T. The predictive score weighs lightly against the
    // prior on T: on these clean motions it stays nearer T̄ than the fit (docs/evaluation.md).
    for (const int timing : {1, 2}) {
      CHECK(estimate[timing] != estimate[0]);
      CHECK(std::abs(std::log(estimate[timing] / duration)) < std::abs(std::log(mean / duration)));
    }
    CHECK(std::abs(std::log(estimate[2] / duration)) < 0.1);
  }
}
