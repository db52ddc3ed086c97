// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the delayed channel, the receiver (Eq. (15)) and the delay estimators.
#include <prescient/channel/delayed_channel.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <limits>
#include <vector>

using namespace prescient;

TEST_CASE("the channel delays packets by N(mean, jitter/3) and reorders them", "[channel]") {
  DelayedChannel<double> ch(DelayModel::paper(0.75), 7, 4096, 1);
  std::vector<double> delays;
  std::vector<std::uint64_t> order;
  Eigen::VectorXd y(1);
  for (int k = 0; k < 3000; ++k) {
    const double now = 0.01 * k;
    y << now;
    REQUIRE(ch.send(now, y) == Status::ok);
    ch.receive(now, [&](const Packet<double>& p) {
      delays.push_back(p.arrival_time_s - p.send_time_s);
      order.push_back(p.sequence);
      CHECK(p.values(0) == p.send_time_s);
      CHECK(p.arrival_time_s <= now + 1e-12);
    });
  }
  double mean = 0, var = 0;
  for (double d : delays) mean += d / double(delays.size());
  for (double d : delays) var += (d - mean) * (d - mean) / double(delays.size());
  CHECK(mean == Approx(0.75).margin(0.01));
  CHECK(std::sqrt(var) == Approx(0.4 * 0.75 / 3).margin(0.01));  // jitter = 2/5 mean = 3σ
  long reordered = 0;
  for (std::size_t i = 1; i < order.size(); ++i) reordered += order[i] < order[i - 1];
  CHECK(reordered > 100);
}

TEST_CASE("loss and duplicates happen at their rates", "[channel]") {
  DelayModel m{0.1, 0.0};
  m.loss_probability = 0.2;
  m.duplicate_probability = 0.1;
  DelayedChannel<double> ch(m, 3, 64, 1);
  long arrived = 0, duplicates = 0;
  std::uint64_t last = ~0ull;
  Eigen::VectorXd y = Eigen::VectorXd::Zero(1);
  for (int k = 0; k < 20000; ++k) {
    REQUIRE(ch.send(0.01 * k, y) == Status::ok);
    ch.receive(0.01 * k, [&](const Packet<double>& p) {
      ++arrived;
      duplicates += p.sequence == last;
      last = p.sequence;
    });
  }
  CHECK(double(arrived - duplicates) / 20000 == Approx(0.8).margin(0.015));
  CHECK(double(duplicates) / double(arrived - duplicates) == Approx(0.1).margin(0.015));
}

TEST_CASE("absurd channel settings are rejected", "[channel][errors]") {
  CHECK_THROWS_WITH(DelayModel({-0.1, 0.0}).validate(), Catch::Contains(">= 0"));
  CHECK_THROWS_WITH(DelayModel({std::nan(""), 0.0}).validate(), Catch::Contains("finite"));
  CHECK_THROWS_WITH(DelayModel({7200, 0.0}).validate(), Catch::Contains("one hour"));
  DelayModel lossy{0.1, 0.0};
  lossy.loss_probability = 1.0;
  CHECK_THROWS_WITH(lossy.validate(), Catch::Contains("probabilities"));
  DelayedChannel<double> ch({0.1, 0.0}, 1, 2, 1);
  const Eigen::VectorXd y = Eigen::VectorXd::Zero(1);
  CHECK(ch.send(0.0, y) == Status::ok);
  CHECK(ch.send(0.0, y) == Status::ok);
  CHECK(ch.send(0.0, y) == Status::capacity_exceeded);
  CHECK(ch.send(0.0, Eigen::VectorXd::Zero(2)) == Status::invalid_input);
}

TEST_CASE("the receiver keeps the newest sample and measures tau_f (Eq. 15)", "[channel]") {
  PacketReceiver<double> rx(2, 5.0);
  const auto packet = [](std::uint64_t seq, double sent, double a) {
    Packet<double> p;
    p.sequence = seq;
    p.send_time_s = sent;
    p.values = Eigen::Vector2d(a, -a);
    return p;
  };
  using V = PacketReceiver<double>::Verdict;
  // Before the first packet there is no sample, and newest() is zeros, not uninitialised memory.
  CHECK_FALSE(rx.has_sample());
  CHECK(rx.newest() == Eigen::Vector2d::Zero());
  CHECK(rx.receive(packet(0, 1.0, 1), 1.7) == V::newest);
  CHECK(rx.newest_delay_s() == Approx(0.7));
  CHECK(rx.receive(packet(2, 1.2, 3), 1.8) == V::newest);   // packet 1 overtaken
  CHECK(rx.receive(packet(1, 1.1, 2), 1.9) == V::stale);    // arrives late: not the newest
  CHECK(rx.receive(packet(2, 1.2, 3), 1.95) == V::duplicate);
  CHECK(rx.newest()(0) == 3.0);
  CHECK(rx.newest_send_time_s() == 1.2);
  CHECK(rx.newest_delay_s() == Approx(0.6));
  CHECK(rx.receive(packet(5, 1.5, 4), 2.0) == V::newest);
  CHECK(rx.lost() == 2);  // 3 and 4 never came
  // Rejected: non-finite value, wrong size, arrival before sending, absurd delay.
  auto bad = packet(6, 1.6, std::nan(""));
  CHECK(rx.receive(bad, 2.0) == V::rejected);
  bad = packet(6, 1.6, 1);
  bad.values = Eigen::Vector3d(1, 2, 3);
  CHECK(rx.receive(bad, 2.0) == V::rejected);
  CHECK(rx.receive(packet(6, 2.5, 1), 2.0) == V::rejected);
  CHECK(rx.receive(packet(6, 1.0, 1), 9.0) == V::rejected);
  CHECK(rx.rejected() == 4);
  CHECK(rx.newest()(0) == 4.0);
  // reset() forgets the sample too.
  PacketReceiver<double> again = rx;
  again.reset();
  CHECK_FALSE(again.has_sample());
  CHECK(again.newest() == Eigen::Vector2d::Zero());
  // Unsynchronised clocks: the offset is applied to the stamps.
  PacketReceiver<double> off(1);
  Packet<double> p;
  p.send_time_s = 100.0;
  p.values = Eigen::VectorXd::Zero(1);
  CHECK(off.receive(p, 3.5, -97.0) == V::newest);
  CHECK(off.newest_delay_s() == Approx(0.5));
}

TEST_CASE("the receiver rejects values outside its bounds", "[channel][errors]") {
  using V = PacketReceiver<double>::Verdict;
  PacketReceiver<double> rx(2);
  const auto packet = [](std::uint64_t seq, double a, double b) {
    Packet<double> p;
    p.sequence = seq;
    p.send_time_s = 0.1 * double(seq);
    p.values = Eigen::Vector2d(a, b);
    return p;
  };
  // By default: ± the cube root of the largest double.
  const double big = PacketReceiver<double>::largest_value();
  CHECK(big == Approx(5.64e102).epsilon(1e-3));
  CHECK(std::isfinite(1e6 * big * big));  // a million squares sum without overflow
  CHECK(rx.receive(packet(0, 1e100, -1e100), 1.0) == V::newest);
  CHECK(rx.receive(packet(1, 1e200, 0), 1.0) == V::rejected);
  CHECK(rx.receive(packet(2, 0, -std::numeric_limits<double>::infinity()), 1.0) == V::rejected);
  CHECK(rx.newest() == Eigen::Vector2d(1e100, -1e100));
  // Narrowed per signal; the bounds themselves are inside; infinite ones are clipped.
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(rx.set_bounds(Eigen::Vector2d(-1, -inf), Eigen::Vector2d(1, 5)) == Status::ok);
  CHECK(rx.lower_bounds()(1) == -big);
  CHECK(rx.receive(packet(3, 1, -1e50), 1.0) == V::newest);
  CHECK(rx.receive(packet(4, 1.5, 0), 1.0) == V::rejected);
  CHECK(rx.receive(packet(5, 0, 5.001), 1.0) == V::rejected);
  CHECK(rx.rejected() == 4);
  CHECK(rx.lost() == 2);  // 4 and 5 were never taken
  // Bad bounds leave them as they were; reset() keeps them.
  CHECK(rx.set_bounds(Eigen::Vector2d(2, 0), Eigen::Vector2d(1, 1)) == Status::invalid_input);
  CHECK(rx.set_bounds(Eigen::Vector2d(0, std::nan("")), Eigen::Vector2d(1, 1)) == Status::invalid_input);
  CHECK(rx.set_bounds(Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones()) == Status::invalid_input);
  rx.reset();
  CHECK(rx.upper_bounds() == Eigen::Vector2d(1, 5));
  CHECK(rx.receive(packet(6, 1.5, 0), 1.0) == V::rejected);
}

TEST_CASE("a sender that restarts its numbering is followed, and its earlier packets in flight are stale", "[channel]") {
  PacketReceiver<double> rx(1, 5.0, 8);  // a duplicate window of 8 sequence numbers
  using V = PacketReceiver<double>::Verdict;
  const auto packet = [](std::uint64_t seq, double sent) {
    Packet<double> p;
    p.sequence = seq;
    p.send_time_s = sent;
    p.values = Eigen::VectorXd::Constant(1, sent);
    return p;
  };
  // The first numbering: packets 0 to 10 every 0.1 s, 8 overtaken, 11 and 12 still in flight when
  // the sender restarts.
  for (std::uint64_t k = 0; k < 11; ++k)
    if (k != 8) CHECK(rx.receive(packet(k, 0.1 * double(k)), 0.1 * double(k) + 0.3) == V::newest);
  // A late packet of the same numbering, numbered and sent before the newest, is stale, not a restart.
  CHECK(rx.receive(packet(8, 0.8), 1.35) == V::stale);
  CHECK(rx.restarts() == 0);
  CHECK(rx.receive(packet(9, 0.9), 1.35) == V::duplicate);
  // The restart: numbered from 0 again, sent after the newest (1.0 s).
  CHECK(rx.receive(packet(0, 1.3), 1.6) == V::newest);
  CHECK(rx.restarts() == 1);
  CHECK(rx.newest()(0) == 1.3);
  CHECK(rx.receive(packet(2, 1.5), 1.75) == V::newest);
  CHECK(rx.receive(packet(1, 1.4), 1.8) == V::stale);      // overtaken within the new numbering
  CHECK(rx.receive(packet(2, 1.5), 1.85) == V::duplicate);  // the window started afresh
  // The first numbering's packets 11 and 12, sent at 1.1 and 1.2, before the restart: stale, though
  // numbered after the newest; and not taken for duplicates of the new numbering's.
  CHECK(rx.receive(packet(11, 1.1), 1.9) == V::stale);
  CHECK(rx.receive(packet(12, 1.2), 1.9) == V::stale);
  CHECK(rx.receive(packet(1, 0.1), 1.9) == V::stale);  // numbered as one the new numbering has sent, not a duplicate
  CHECK(rx.newest()(0) == 1.5);
  CHECK(rx.newest_send_time_s() == 1.5);
  CHECK(rx.restarts() == 1);
  // Losses per numbering: none in the first up to its newest received (0..10), 0 in the second (0..2).
  CHECK(rx.lost() == 0);
  CHECK(rx.receive(packet(6, 1.9), 2.2) == V::newest);  // 3, 4, 5 never come
  CHECK(rx.lost() == 3);
  // A second restart, with a loss of the new numbering's first packet.
  CHECK(rx.receive(packet(1, 2.1), 2.4) == V::newest);
  CHECK(rx.restarts() == 2);
  CHECK(rx.lost() == 3);
  CHECK(rx.receive(packet(0, 2.0), 2.45) == V::stale);  // late, and the lowest of this numbering
  CHECK(rx.lost() == 3);
  // Every arrival counts, in the delay estimates too.
  CHECK(rx.received() == 11 + 7 + 2);
  rx.reset();
  CHECK(rx.restarts() == 0);
  CHECK(rx.lost() == 0);
  CHECK(rx.receive(packet(5, 0.0), 0.2) == V::newest);
  CHECK(rx.lost() == 0);  // counted from the lowest received
}

TEST_CASE("delay estimators: mean, EWMA tracking a change, clock offset", "[channel]") {
  EwmaDelayEstimator e;
  for (int i = 0; i < 500; ++i) e.add(0.5 + 0.01 * std::sin(i));
  CHECK(e.estimate_s() == Approx(0.5).margin(0.01));
  e.add(30.0);  // one absurdly late packet is clipped
  CHECK(e.estimate_s() < 0.51);
  for (int i = 0; i < 1000; ++i) e.add(1.0);
  CHECK(e.estimate_s() == Approx(1.0).margin(0.02));
  ClockOffsetEstimator c;
  // True offset receiver − sender = 42 s; one-way delays vary, the shortest exchange wins.
  for (int i = 0; i < 10; ++i) {
    const double t1 = i, up = 0.05 + 0.01 * (i % 3), down = 0.05 + 0.01 * (i % 3), proc = 0.001;
    const double t2 = t1 + up + 42, t3 = t2 + proc, t4 = t3 - 42 + down;
    c.add_exchange(t1, t2, t3, t4);
  }
  CHECK(c.offset_s == Approx(42.0).margin(1e-9));
}

TEST_CASE("a drifting clock: the offset line follows it, the single best exchange does not", "[channel]") {
  // Real time is the sender's clock. The receiver's clock runs 50 ppm fast and is 42 s ahead:
  // offset(t) = 42 + 5e-5 t. An exchange every 2 s for 20 min; each way 20 ms plus exponential
  // queueing (mean 10 ms), drawn independently both ways.
  const auto truth = [](double t) { return 42.0 + 5e-5 * t; };
  std::mt19937 rng(5);
  std::exponential_distribution<double> queue(100.0);
  // One exchange started at t1 with the receiver's clock stepped by `step`; returns t4.
  const auto exchange = [&](auto& estimator, double t1, double step) {
    const double tau2 = t1 + 0.02 + queue(rng), tau3 = tau2 + 0.001, t4 = tau3 + 0.02 + queue(rng);
    estimator.add_exchange(t1, tau2 + truth(tau2) + step, tau3 + truth(tau3) + step, t4);
    return t4;
  };
  DriftingClockOffsetEstimator<> line;  // 256 exchanges (512 s)
  ClockOffsetEstimator best;
  double worst_line = 0, worst_best = 0, mean_line = 0;
  for (int i = 0; i < 600; ++i) {
    const std::mt19937 state = rng;
    const double t4 = exchange(line, 2.0 * i, 0.0);
    rng = state;  // the same exchange for both
    exchange(best, 2.0 * i, 0.0);
    if (i < 63) continue;  // a line from min_exchanges (64) on
    worst_line = std::max(worst_line, std::abs(line.offset_at(t4) - truth(t4)));
    mean_line += std::abs(line.offset_at(t4) - truth(t4)) / (600 - 63);
    worst_best = std::max(worst_best, std::abs(best.offset_s - truth(t4)));
  }
  CAPTURE(worst_line, mean_line, worst_best, line.drift());
  CHECK(worst_line < 0.006);
  CHECK(mean_line < 0.001);
  CHECK(worst_best > 0.02);  // 50 ppm over 20 min is 60 ms
  CHECK(line.drift() == Approx(5e-5).margin(1e-5));
  CHECK(line.exchanges() == 256);
  // The receiver's clock is stepped by 1 s: after a ring of exchanges the line follows it.
  double t4 = 0;
  for (int i = 600; i < 856; ++i) t4 = exchange(line, 2.0 * i, 1.0);
  CHECK(std::abs(line.offset_at(t4) - (truth(t4) + 1.0)) < 0.002);
  // Bad exchanges are ignored; before any exchange the offset is 0.
  const double before = line.offset_at(t4);
  line.add_exchange(0, 1, 2, std::nan(""));
  line.add_exchange(10, 11, 12, 10.5);  // negative round trip
  CHECK(line.offset_at(t4) == before);
  line.reset();
  CHECK(line.offset_at(5.0) == 0);
  CHECK(line.exchanges() == 0);
}

TEST_CASE("a drifting clock through Gaussian jitter: the weighted line averages it out", "[channel]") {
  // The paper's channel both ways, 0.75 s ± 0.1 s (σ), one exchange every 0.5 s for 20 min. A
  // small round trip says nothing about the offset's error here: for independent Gaussian
  // delays the sum and the difference of the two are independent, so the best exchange of a run
  // is as far off as any (σ / √2 = 71 ms). The second method: the least-squares line through
  // every exchange kept, the best one can do with Gaussian errors.
  const auto truth = [](double t) { return 42.0 + 5e-5 * t; };
  std::mt19937 rng(3);
  std::normal_distribution<double> one_way(0.75, 0.1);
  DriftingClockOffsetEstimator<> line;
  std::vector<std::array<double, 2>> kept;  // midpoint and offset of every exchange
  double mean_line = 0, mean_all = 0, worst_line = 0;
  long scored = 0;
  for (int i = 0; i < 2400; ++i) {
    const double t1 = 0.5 * i, tau2 = t1 + std::max(0.0, one_way(rng)), tau3 = tau2 + 0.001;
    const double t4 = tau3 + std::max(0.0, one_way(rng)), t2 = tau2 + truth(tau2), t3 = tau3 + truth(tau3);
    line.add_exchange(t1, t2, t3, t4);
    kept.push_back({(t1 + t4) / 2, ((t2 - t1) + (t3 - t4)) / 2});
    if (kept.size() > 256) kept.erase(kept.begin());
    if (i < 63) continue;  // a line from min_exchanges (64) on
    double mx = 0, my = 0, sxx = 0, sxy = 0;
    for (const auto& k : kept) mx += k[0] / double(kept.size()), my += k[1] / double(kept.size());
    for (const auto& k : kept) sxx += (k[0] - mx) * (k[0] - mx), sxy += (k[0] - mx) * (k[1] - my);
    const double all = my + sxy / sxx * (t4 - mx), error = std::abs(line.offset_at(t4) - truth(t4));
    mean_line += error, mean_all += std::abs(all - truth(t4)), worst_line = std::max(worst_line, error);
    ++scored;
  }
  mean_line /= double(scored), mean_all /= double(scored);
  CAPTURE(mean_line, mean_all, worst_line, line.drift());
  CHECK(mean_line < 0.015);            // the best exchange of each run: about 30 ms
  CHECK(mean_line < 2.0 * mean_all);   // close to the line through every exchange
  CHECK(worst_line < 0.1);
  // The drift is not resolved here: 71 ms of error per exchange over a 128 s window leaves the
  // slope uncertain by about 10⁻⁴. The line's offset is what the predictor uses, and it holds.
}

TEST_CASE("a drifting clock through bursts of queueing: the delayed exchanges do not count", "[channel]") {
  // 20 ms ± 2 ms each way, one exchange a second for 20 min; with a chance of 2 % per exchange a
  // burst of 10 exchanges starts whose requests queue 0.3 s more. A burst's offsets are 0.15 s
  // off; two bursts can cover most of 16 consecutive exchanges, so no small group of them is
  // sure to hold a clean one.
  const auto truth = [](double t) { return -7.0 - 3e-5 * t; };
  std::mt19937 rng(4);
  std::normal_distribution<double> jitter(0.0, 0.002);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  DriftingClockOffsetEstimator<> line;
  int burst = 0;
  long bursts = 0, scored = 0;
  double mean_line = 0, worst_line = 0;
  for (int i = 0; i < 1200; ++i) {
    if (burst == 0 && uniform(rng) < 0.02) burst = 10, ++bursts;
    const double t1 = double(i), tau2 = t1 + 0.02 + jitter(rng) + (burst > 0 ? 0.3 : 0.0), tau3 = tau2 + 0.001;
    const double t4 = tau3 + 0.02 + jitter(rng);
    burst = std::max(0, burst - 1);
    line.add_exchange(t1, tau2 + truth(tau2), tau3 + truth(tau3), t4);
    if (i < 63) continue;
    const double error = std::abs(line.offset_at(t4) - truth(t4));
    mean_line += error, worst_line = std::max(worst_line, error);
    ++scored;
  }
  mean_line /= double(scored);
  CAPTURE(bursts, mean_line, worst_line, line.drift());
  REQUIRE(bursts > 10);
  CHECK(worst_line < 0.005);
  CHECK(mean_line < 0.001);
  CHECK(line.drift() == Approx(-3e-5).margin(1e-5));
}
