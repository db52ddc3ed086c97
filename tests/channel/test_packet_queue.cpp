// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the single-producer single-consumer packet queue, on one thread against a
/// model queue and on two threads (also built with ThreadSanitizer where it runs).
#include <prescient/channel/packet_queue.hpp>

#include "../support/streaming.hpp"

#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <deque>
#include <random>
#include <string>
#include <thread>
#include <vector>

using namespace prescient;

namespace {
/// The values a test packet numbered `sequence` carries: every one differs, so a torn copy shows.
Eigen::VectorXd values_of(std::uint64_t sequence, Eigen::Index signals) {
  Eigen::VectorXd v(signals);
  for (Eigen::Index i = 0; i < signals; ++i) v(i) = double(sequence) * 1000.0 + double(i);
  return v;
}

bool carries_its_values(const Packet<double>& p) {
  return p.values == values_of(p.sequence, p.values.size()) && p.send_time_s == 0.01 * double(p.sequence) &&
         p.arrival_time_s == p.send_time_s + 0.5;
}
}  // namespace

TEST_CASE("the packet queue passes packets on in order, refuses them when full and copies their values",
          "[channel][queue]") {
  PacketQueue<double> q(3, 2);
  CHECK(q.capacity() == 3);
  CHECK(q.signals() == 2);
  CHECK(q.size() == 0);
  Eigen::VectorXd y = values_of(0, 2);
  for (std::uint64_t s = 0; s < 3; ++s) {
    y = values_of(s, 2);
    REQUIRE(q.push(s, 0.01 * double(s), 0.01 * double(s) + 0.5, y) == Status::ok);
  }
  y.setConstant(-7);  // the queue holds copies
  CHECK(q.push(3, 0.03, 0.53, values_of(3, 2)) == Status::capacity_exceeded);
  CHECK(q.dropped() == 1);
  CHECK(q.size() == 3);

  std::vector<std::uint64_t> got;
  const auto take = [&](const Packet<double>& p) noexcept {
    CHECK(carries_its_values(p));
    got.push_back(p.sequence);
  };
  CHECK(q.drain(take, 2) == 2);
  CHECK(got == std::vector<std::uint64_t>{0, 1});
  // The two freed slots take new packets; the dropped one never comes.
  Packet<double> p;
  p.sequence = 4, p.send_time_s = 0.04, p.arrival_time_s = 0.54, p.values = values_of(4, 2);
  CHECK(q.push(p) == Status::ok);
  CHECK(q.drain(take) == 2);
  CHECK(got == std::vector<std::uint64_t>{0, 1, 2, 4});
  CHECK(q.drain(take) == 0);
  CHECK(q.size() == 0);
}

TEST_CASE("the packet queue refuses packets of the wrong size and bad capacities", "[channel][queue]") {
  PacketQueue<double> q(4, 3);
  CHECK(q.push(0, 0.0, 0.5, Eigen::VectorXd::Zero(2)) == Status::invalid_input);
  CHECK(q.push(0, 0.0, 0.5, Eigen::VectorXd::Zero(4)) == Status::invalid_input);
  CHECK(q.rejected() == 2);
  CHECK(q.dropped() == 0);
  CHECK(q.size() == 0);
  CHECK_THROWS_WITH((PacketQueue<double>(0, 3)), Catch::Contains("capacity must be in [1, "));
  CHECK_THROWS_WITH((PacketQueue<double>(PacketQueue<double>::max_capacity + 1, 3)), Catch::Contains("got 4194305"));
  CHECK_THROWS_WITH((PacketQueue<double>(4, 0)), Catch::Contains("at least one signal, got 0"));
}

TEST_CASE("the packet queue matches a model queue through many wrap-arounds", "[channel][queue]") {
  const std::size_t capacity = GENERATE(1, 2, 5, 16);
  PacketQueue<double> q(capacity, 4);
  std::deque<std::uint64_t> model;
  std::uint64_t next = 0, dropped = 0;
  std::mt19937 rng(17 + unsigned(capacity));
  std::uniform_int_distribution<int> pushes(0, 2 * int(capacity)), drains(0, 2 * int(capacity));
  for (int round = 0; round < 2000; ++round) {
    for (int k = pushes(rng); k > 0; --k, ++next) {
      const Status s = q.push(next, 0.01 * double(next), 0.01 * double(next) + 0.5, values_of(next, 4));
      if (model.size() < capacity) {
        REQUIRE(s == Status::ok);
        model.push_back(next);
      } else {
        REQUIRE(s == Status::capacity_exceeded);
        ++dropped;
      }
    }
    REQUIRE(q.size() == model.size());
    const std::size_t want = std::size_t(drains(rng));
    std::size_t seen = 0;
    bool good = true;
    const std::size_t n = q.drain(
        [&](const Packet<double>& p) noexcept {
          good = good && !model.empty() && p.sequence == model.front() && carries_its_values(p);
          if (!model.empty()) model.pop_front();
          ++seen;
        },
        want);
    CAPTURE(capacity, round);
    REQUIRE(good);
    REQUIRE(n == seen);
    REQUIRE(n == std::min(want, n + model.size()));
  }
  CHECK(q.dropped() == dropped);
  CHECK(dropped > 0);
}

TEST_CASE("two threads: every packet pushed is passed on once, in order, with its values intact",
          "[channel][queue][threads]") {
  const bool retry = GENERATE(true, false);  // the producer waits for room, or drops
  constexpr std::uint64_t total = 100000;
  constexpr Eigen::Index signals = 16;
  PacketQueue<double> q(8, signals);  // small, so that both sides meet at every wrap
  std::uint64_t dropped = 0;  // packets the producer gave up (without retry)
  std::atomic<bool> finished{false};
  std::thread producer([&] {
    Eigen::VectorXd y(signals);
    for (std::uint64_t s = 0; s < total; ++s) {
      y = values_of(s, signals);
      Status st;
      while ((st = q.push(s, 0.01 * double(s), 0.01 * double(s) + 0.5, y)) == Status::capacity_exceeded && retry)
        std::this_thread::yield();
      dropped += st != Status::ok;
    }
    finished.store(true, std::memory_order_release);
  });
  std::vector<std::uint64_t> got;
  got.reserve(total);
  bool intact = true, ordered = true;
  std::uint64_t last = 0;
  const auto take = [&](const Packet<double>& p) noexcept {
    intact = intact && carries_its_values(p);
    ordered = ordered && (got.empty() || p.sequence > last);
    last = p.sequence;
    got.push_back(p.sequence);
  };
  while (!finished.load(std::memory_order_acquire))
    if (q.drain(take) == 0) std::this_thread::yield();
  q.drain(take);  // what the producer pushed last
  producer.join();
  CAPTURE(retry, got.size(), dropped, q.dropped());
  CHECK(intact);
  CHECK(ordered);
  CHECK(got.size() + dropped == total);
  CHECK(q.dropped() >= dropped);  // every refusal, also those retried
  if (retry) {
    CHECK(dropped == 0);
    CHECK(got.size() == total);
    CHECK(got.back() == total - 1);
  } else {
    CHECK(q.dropped() == dropped);
  }
  CHECK(q.size() == 0);
}

TEST_CASE("a predictor fed through the queue from a network thread gives the references of one fed directly",
          "[channel][queue][threads]") {
  const TaskSet<double> tasks = test::three_shape_tasks();
  DelayModel m = DelayModel::paper(0.75);
  m.loss_probability = 0.05;
  m.duplicate_probability = 0.05;
  // One thread: the channel delivers to the predictor directly.
  const auto direct = test::stream_motion(tasks, 1, m, 5);
  REQUIRE(direct.predicting > 50);  // the run really recognised and predicted
  const auto demo = test::performance(1);
  const long ticks = 2 * demo.samples();
  const auto n_ticks = std::size_t(ticks);

  // Two threads: the network thread runs the channel ahead and pushes what arrives; the control
  // thread takes, at tick k, exactly the packets that had arrived by then (the network thread
  // publishes their count), so the run is the one above, whatever the scheduling.
  PacketQueue<double> queue(16, 4);  // smaller than a burst: the network thread must wait for room
  std::vector<std::atomic<long>> arrived_by(n_ticks);
  for (auto& a : arrived_by) a.store(-1);
  std::atomic<long> pushed_so_far{0};  // published after every push
  std::thread network([&] {
    DelayedChannel<double> channel(m, 5, 1024, 4);
    long pushed = 0;
    for (long k = 0; k < ticks; ++k) {
      const double now = 0.01 * double(k);
      static_cast<void>(channel.send(now, test::operator_sample(demo, k)));
      channel.receive(now, [&](const Packet<double>& p) {
        while (queue.push(p) == Status::capacity_exceeded) std::this_thread::yield();
        pushed_so_far.store(++pushed, std::memory_order_release);
      });
      arrived_by[std::size_t(k)].store(pushed, std::memory_order_release);
    }
  });
  std::vector<Eigen::VectorXd> queued(n_ticks);
  {
    PrescientPredictor<double> predictor(tasks);
    Eigen::VectorXd reference = Eigen::VectorXd::Zero(4);
    long taken = 0;
    for (long k = 0; k < ticks; ++k) {
      while (true) {
        // Read in this order: if tick k is still unfinished after `so_far` was read, every packet
        // it counts was pushed in tick k or before (a push of tick k + 1 comes after arrived_by[k]
        // is published), so it may be taken now, which frees the room the network thread may be
        // waiting for. Taking up to a bound read the other way round could take a packet of
        // tick k + 1 (the test hung so once, under ThreadSanitizer on a loaded machine).
        const long so_far = pushed_so_far.load(std::memory_order_acquire);
        const long due = arrived_by[std::size_t(k)].load(std::memory_order_acquire);
        if (due >= 0 && taken == due) break;
        REQUIRE(taken <= (due >= 0 ? due : so_far));
        taken += long(queue.drain(
            [&](const Packet<double>& p) noexcept { static_cast<void>(predictor.receive(p, p.arrival_time_s)); },
            std::size_t((due >= 0 ? due : so_far) - taken)));
        if (due < 0) std::this_thread::yield();
      }
      static_cast<void>(predictor.tick(0.01 * double(k), reference));
      queued[std::size_t(k)] = reference;
    }
  }
  network.join();
  CHECK(test::differing_ticks(queued, direct.references) == 0);
}
