// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief One task set shared by predictors on several threads (also built with ThreadSanitizer
/// where it runs): the models hold no mutable state.
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>

#include <thread>
#include <vector>

using namespace prescient;

namespace {
/// Streams shape `shape` (4 signals) through a 0.75 s channel seeded with `seed` into a
/// predictor of `tasks`: every tick's reference.
std::vector<Eigen::VectorXd> run_on(const TaskSet<double>& tasks, int shape, std::uint64_t seed) {
  const auto demo = test::shape_demos(shape, 1, 900 + unsigned(shape), 2.5, 2.5, 4)[0];
  PrescientPredictor<double> predictor(tasks);
  DelayedChannel<double> channel(DelayModel::paper(0.75), seed, 1024, 4);
  Eigen::VectorXd reference = Eigen::VectorXd::Zero(4);
  std::vector<Eigen::VectorXd> out;
  for (long k = 0; k < 2 * demo.samples(); ++k) {
    const double now = 0.01 * double(k);
    static_cast<void>(channel.send(now, demo.values.row(std::min<Eigen::Index>(k, demo.samples() - 1)).transpose()));
    channel.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, p.arrival_time_s)); });
    static_cast<void>(predictor.tick(now, reference));
    out.push_back(reference);
  }
  return out;
}
}  // namespace

TEST_CASE("predictors on three threads share one task set and predict as each alone", "[pipeline][threads]") {
  std::vector<ProMP<double>> models;
  for (int k = 0; k < 3; ++k) models.push_back(learn_promp(test::shape_demos(k, 5, 60 + k, 2.0, 3.0, 4)));
  const TaskSet<double> tasks(std::move(models), {"a", "b", "c"});
  std::vector<std::vector<Eigen::VectorXd>> alone, together(3);
  for (int k = 0; k < 3; ++k) alone.push_back(run_on(tasks, k, 11 + std::uint64_t(k)));
  std::vector<std::thread> threads;
  for (int k = 0; k < 3; ++k)
    threads.emplace_back([&, k] { together[std::size_t(k)] = run_on(tasks, k, 11 + std::uint64_t(k)); });
  for (auto& t : threads) t.join();
  for (std::size_t k = 0; k < 3; ++k) {
    CAPTURE(k);
    REQUIRE(together[k].size() == alone[k].size());
    long differing = 0;
    for (std::size_t i = 0; i < alone[k].size(); ++i) differing += together[k][i] != alone[k][i];
    CHECK(differing == 0);
    CHECK(alone[k].back() != Eigen::VectorXd::Zero(4));  // the run did something
  }
}
