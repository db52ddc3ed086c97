// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the re-timed posterior: folding within its budget against a conditioner fed
/// directly, the newest sample, the background rebuild and its swap, the sample spacing, and
/// bad settings.
#include <prescient/pipeline/retimed_posterior.hpp>

#include "../support/shape_tasks.hpp"

#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>
#include <vector>

using namespace prescient;

namespace {

TaskSet<double> retimed_tasks() { return test::shape_tasks(3, 80, 3); }

/// A conditioner of task k fed directly, at phase t / duration, the samples of `h` sent at or
/// after onset_s (spacing: set_sample_spacing(mean interval / duration) first).
ProMPConditioner<double> directly_conditioned(const TaskSet<double>& tasks, Eigen::Index k,
                                              const SampleHistory<double>& h, double onset_s, double duration,
                                              bool spacing = false) {
  ProMPConditioner<double> c(tasks.model(k));
  c.reset();
  if (spacing) REQUIRE(c.set_sample_spacing(h.mean_interval(0.01) / duration) == Status::ok);
  for (Eigen::Index i = 0; i < h.size(); ++i) {
    const double t = h.time(i) - onset_s;
    if (t >= 0) REQUIRE(c.observe(ProMP<double>::phase(t, duration), h.values(i)) == Status::ok);
  }
  return c;
}

/// The largest difference of the two posteriors' means over the phase.
double posterior_mean_gap(const ProMPConditioner<double>& a, const ProMPConditioner<double>& b) {
  Eigen::VectorXd ya(a.signals()), yb(b.signals());
  double gap = 0;
  for (int i = 0; i <= 20; ++i) {
    REQUIRE(a.mean_at(0.05 * i, ya) == Status::ok);
    REQUIRE(b.mean_at(0.05 * i, yb) == Status::ok);
    gap = std::max(gap, (ya - yb).cwiseAbs().maxCoeff());
  }
  return gap;
}

/// Stores the performance's samples sent in [from, to) s (100 Hz; the motion starts at 1 s).
void store_motion_between(SampleHistory<double>& h, const Demonstration& demo, double from, double to) {
  for (long k = long(std::lround(from * 100)); k < long(std::lround(to * 100)); ++k) {
    const Eigen::Index j = std::clamp<Eigen::Index>(k - 100, 0, demo.samples() - 1);
    REQUIRE(h.store(0.01 * double(k), demo.values.row(j).transpose()));
  }
}

}  // namespace

TEST_CASE("the re-timed posterior folds the stored samples within its budget, as a conditioner fed directly", "[pipeline]") {
  const TaskSet<double> tasks = retimed_tasks();
  const Demonstration demo = test::shape_demos(1, 1, 7, 2.5, 2.5, 3)[0];
  SampleHistory<double> h(tasks.signals(), 1000);
  store_motion_between(h, demo, 0.5, 2.0);  // 50 samples before the onset at 1 s, 100 after
  const double onset = 1.0, duration = tasks.model(1).mean_duration_s();
  RetimingSettings rs;
  rs.refold_per_tick = 7;
  RetimedPosterior<double> post(tasks, rs);
  post.select(1);
  post.start(duration, h, 0.0);
  CHECK(post.duration() == duration);
  CHECK(post.built() == 0);
  int calls = 0;
  Eigen::Index before = 0;
  while (post.built() < h.size()) {
    post.build(h, onset);
    ++calls;
    // Each call folds at most 7 samples; the ones before the onset are skipped, not counted.
    Eigen::Index folded = 0;
    for (Eigen::Index i = before; i < post.built(); ++i) folded += h.time(i) >= onset;
    CHECK(folded <= 7);
    CHECK((folded == 7 || post.built() == h.size()));
    before = post.built();
  }
  CHECK(calls == (100 + 6) / 7);  // the 50 skipped samples cost nothing
  CHECK(posterior_mean_gap(post.posterior(), directly_conditioned(tasks, 1, h, onset, duration)) < 1e-12);

  // A sample stored once caught up is folded at once; one stored while behind waits for build().
  store_motion_between(h, demo, 2.0, 2.01);
  post.observe_newest(h.size(), h.time(h.size() - 1) - onset, h.values(h.size() - 1));
  CHECK(post.built() == h.size());
  CHECK(posterior_mean_gap(post.posterior(), directly_conditioned(tasks, 1, h, onset, duration)) < 1e-12);
  store_motion_between(h, demo, 2.01, 2.03);
  post.observe_newest(h.size(), h.time(h.size() - 1) - onset, h.values(h.size() - 1));
  CHECK(post.built() == h.size() - 2);
  post.build(h, onset);
  CHECK(post.built() == h.size());
  CHECK(posterior_mean_gap(post.posterior(), directly_conditioned(tasks, 1, h, onset, duration)) < 1e-12);

  // clear(): nothing folded; a new start() begins from scratch at another task.
  post.clear();
  CHECK(post.built() == 0);
  post.select(2);
  post.start(2.0, h, 5.0);
  while (post.built() < h.size()) post.build(h, onset);
  CHECK(posterior_mean_gap(post.posterior(), directly_conditioned(tasks, 2, h, onset, 2.0)) < 1e-12);
}

TEST_CASE("the re-timed posterior rebuilds at a new duration in the background and swaps once caught up", "[pipeline]") {
  const TaskSet<double> tasks = retimed_tasks();
  const Demonstration demo = test::shape_demos(0, 1, 9, 2.5, 2.5, 3)[0];
  for (const bool spacing : {false, true}) {
    CAPTURE(spacing);
    SampleHistory<double> h(tasks.signals(), 1000);
    store_motion_between(h, demo, 1.0, 2.2);
    const double onset = 1.0, t1 = 2.4, t2 = 2.9;
    RetimingSettings rs;
    rs.refold_per_tick = 10;
    rs.retime_interval_s = 0.1;
    rs.retime_tolerance = 0.02;
    rs.sample_spacing = spacing;
    RetimedPosterior<double> post(tasks, rs);
    post.select(0);
    post.start(t1, h, 3.0);
    while (post.built() < h.size()) post.build(h, onset);
    const ProMPConditioner<double> at_t1 = directly_conditioned(tasks, 0, h, onset, t1, spacing);
    CHECK(posterior_mean_gap(post.posterior(), at_t1) < 1e-12);

    int asked = 0;
    double next = t1 * 1.01;  // within the tolerance: no rebuild
    const auto estimate = [&] {
      ++asked;
      return next;
    };
    CHECK_FALSE(post.retime(3.05, h, onset, estimate));  // before the interval: not asked
    CHECK(asked == 0);
    CHECK_FALSE(post.retime(3.1, h, onset, estimate));
    CHECK(asked == 1);
    CHECK_FALSE(post.rebuilding());
    next = t2;
    CHECK_FALSE(post.retime(3.15, h, onset, estimate));  // the interval runs from the last request
    CHECK(asked == 1);
    CHECK_FALSE(post.retime(3.2, h, onset, estimate));
    CHECK(asked == 2);
    REQUIRE(post.rebuilding());
    // While the rebuild runs, the posterior stays the whole one at t1, and nothing is asked.
    const double h_size = double(h.size());
    int ticks = 0;
    bool swapped = false;
    while (!swapped) {
      CHECK(post.duration() == t1);
      CHECK(posterior_mean_gap(post.posterior(), at_t1) < 1e-12);
      swapped = post.retime(3.3 + 0.01 * ticks, h, onset, estimate);
      ++ticks;
      REQUIRE(ticks < 100);
    }
    CHECK(asked == 2);
    CHECK(ticks == int(std::ceil(h_size / 10)));
    CHECK_FALSE(post.rebuilding());
    CHECK(post.duration() == t2);
    CHECK(post.built() == h.size());
    CHECK(posterior_mean_gap(post.posterior(), directly_conditioned(tasks, 0, h, onset, t2, spacing)) < 1e-12);
    CHECK(posterior_mean_gap(post.posterior(), at_t1) > 1e-3);  // the durations differ by a fifth

    // A sample stored during a rebuild reaches the rebuild once it has caught up.
    next = t1;
    CHECK_FALSE(post.retime(5.0, h, onset, estimate));
    REQUIRE(post.rebuilding());
    while (post.rebuilding()) {
      store_motion_between(h, demo, 0.01 * double(h.size()) + 1.0, 0.01 * double(h.size()) + 1.01);
      post.observe_newest(h.size(), h.time(h.size() - 1) - onset, h.values(h.size() - 1));
      static_cast<void>(post.retime(5.01, h, onset, estimate));
    }
    CHECK(post.duration() == t1);
    CHECK(post.built() == h.size());
    // With the spacing on, the rebuild took the history's mean interval when it began: the same
    // 10 ms up to rounding.
    CHECK(posterior_mean_gap(post.posterior(), directly_conditioned(tasks, 0, h, onset, t1, spacing)) < (spacing ? 1e-9 : 1e-12));
  }
}

TEST_CASE("the re-timed posterior refuses bad settings", "[pipeline]") {
  const TaskSet<double> tasks = retimed_tasks();
  const auto make = [&](auto change) {
    RetimingSettings s;
    change(s);
    return RetimedPosterior<double>(tasks, s);
  };
  CHECK_THROWS_AS(make([](RetimingSettings& s) { s.refold_per_tick = 0; }), Error);
  CHECK_THROWS_AS(make([](RetimingSettings& s) { s.retime_interval_s = 0; }), Error);
  CHECK_THROWS_AS(make([](RetimingSettings& s) { s.retime_interval_s = std::nan(""); }), Error);
  CHECK_THROWS_AS(make([](RetimingSettings& s) { s.retime_tolerance = -0.1; }), Error);
  CHECK_THROWS_AS(make([](RetimingSettings& s) { s.period_s = 0; }), Error);
  CHECK_THROWS_AS(make([](RetimingSettings& s) { s.period_s = INFINITY; }), Error);
  CHECK_NOTHROW(make([](RetimingSettings& s) { s.retime_interval_s = INFINITY; }));  // never asks
  CHECK_NOTHROW(make([](RetimingSettings& s) { s.retime_tolerance = INFINITY; }));   // never rebuilds
}
