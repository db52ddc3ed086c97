// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief One task set shared by predictors on several threads (also built with ThreadSanitizer
/// where it runs): the models hold no mutable state.
#include "../support/streaming.hpp"

#include <catch2/catch.hpp>

#include <thread>
#include <vector>

using namespace prescient;

TEST_CASE("predictors on three threads share one task set and predict as each alone", "[pipeline][threads]") {
  const TaskSet<double> tasks = test::three_shape_tasks();
  const DelayModel channel = DelayModel::paper(0.75);
  std::vector<test::StreamedRun<double>> alone, together(3);
  for (int k = 0; k < 3; ++k) alone.push_back(test::stream_motion(tasks, k, channel, 11 + std::uint64_t(k)));
  std::vector<std::thread> threads;
  for (int k = 0; k < 3; ++k)
    threads.emplace_back([&, k] { together[std::size_t(k)] = test::stream_motion(tasks, k, channel, 11 + std::uint64_t(k)); });
  for (auto& t : threads) t.join();
  for (std::size_t k = 0; k < 3; ++k) {
    CAPTURE(k);
    CHECK(alone[k].predicting > 50);  // the run really recognised and predicted
    CHECK(test::differing_ticks(together[k].references, alone[k].references) == 0);
  }
}
