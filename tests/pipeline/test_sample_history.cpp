// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the predictor's sample history: store order and capacity, the first and last
/// send times, forgetting, the send order of reordered samples, and bad sizes.
#include <prescient/pipeline/sample_history.hpp>

#include <catch2/catch.hpp>
#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

using namespace prescient;

TEST_CASE("the sample history stores in arrival order up to its capacity", "[history]") {
  SampleHistory<double> h(2, 5);
  CHECK(h.capacity() == 5);
  CHECK(h.size() == 0);
  CHECK(h.mean_interval(0.01) == 0.01);  // fewer than 2 samples: the fallback
  const double times[] = {1.0, 1.2, 1.1, 1.5, 1.3, 1.4};  // 1.1 and 1.3 arrive late
  for (int i = 0; i < 6; ++i) {
    const bool stored = h.store(times[i], Eigen::Vector2d(times[i], -times[i]));
    CHECK(stored == (i < 5));
  }
  CHECK(h.full());
  REQUIRE(h.size() == 5);
  for (Eigen::Index i = 0; i < 5; ++i) {
    CHECK(h.time(i) == times[i]);
    CHECK(h.values(i)(0) == times[i]);
    CHECK(h.values(i)(1) == -times[i]);
  }
  CHECK(h.first_time() == 1.0);
  CHECK(h.last_time() == 1.5);
  CHECK(h.mean_interval(0.01) == Approx(0.5 / 4));
  // Forgetting keeps the rest in store order and recomputes the first and last times.
  h.forget_before(1.2);  // a sample sent at 1.2 is kept
  REQUIRE(h.size() == 3);
  CHECK(h.time(0) == 1.2);
  CHECK(h.time(1) == 1.5);
  CHECK(h.time(2) == 1.3);
  CHECK(h.values(2)(1) == -1.3);
  CHECK(h.first_time() == 1.2);
  CHECK(h.last_time() == 1.5);
  CHECK_FALSE(h.full());
  CHECK(h.store(1.6, Eigen::Vector2d(0, 0)));
  h.forget_before(2.0);  // everything
  CHECK(h.size() == 0);
  CHECK(h.store(3.0, Eigen::Vector2d(1, 2)));
  CHECK(h.first_time() == 3.0);
  CHECK(h.last_time() == 3.0);
  h.clear();
  CHECK(h.size() == 0);
}

TEST_CASE("the sample history's send order matches a stable sort", "[history]") {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> jitter(0.0, 0.05);
  SampleHistory<double> h(1, 400);
  std::vector<double> t;
  for (int i = 0; i < 400; ++i) {
    // Nearly sorted, with reordering and repeated stamps.
    const double ti = i % 17 == 0 ? 0.01 * double(i - 3) : 0.01 * double(i / 2 * 2) + jitter(rng) * (i % 5 == 0);
    t.push_back(ti);
    REQUIRE(h.store(ti, Eigen::Matrix<double, 1, 1>(double(i))));
  }
  std::vector<Eigen::Index> order(t.size());
  std::iota(order.begin(), order.end(), Eigen::Index(0));
  std::stable_sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return t[std::size_t(a)] < t[std::size_t(b)]; });
  h.sort_by_time();
  for (std::size_t i = 0; i < order.size(); ++i) {
    CAPTURE(i);
    CHECK(h.by_time(Eigen::Index(i)) == order[i]);
  }
}

TEST_CASE("the sample history rejects empty sizes", "[history]") {
  CHECK_THROWS_AS(SampleHistory<double>(0, 10), Error);
  CHECK_THROWS_WITH(SampleHistory<double>(3, 0), Catch::Contains("at least 1 sample"));
}
