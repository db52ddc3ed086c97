// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Learning and conditioning on the recorded datasets (Xsens put-aside-box, LASA).
#include <prescient/io/csv.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/data_dir.hpp"

#include <catch2/catch.hpp>

using namespace prescient;

namespace {
/// RMS error (per signal, averaged over signals) of the prior and of the posterior after
/// observing the first half of `test` at its true duration.
std::pair<double, double> half_errors(const ProMP<double>& promp, const Demonstration& test) {
  ProMPConditioner<double> rt(promp);
  const Eigen::Index half = test.samples() / 2;
  for (Eigen::Index k = 0; k < half; ++k)
    REQUIRE(rt.observe((test.time_s(k) - test.time_s(0)) / test.duration_s(), test.values.row(k).transpose()) == Status::ok);
  Eigen::VectorXd out(promp.signals());
  Eigen::ArrayXd prior = Eigen::ArrayXd::Zero(promp.signals()), post = prior;
  for (Eigen::Index k = half; k < test.samples(); ++k) {
    const double z = (test.time_s(k) - test.time_s(0)) / test.duration_s();
    REQUIRE(rt.mean_at(z, out) == Status::ok);
    post += (out - test.values.row(k).transpose()).array().square();
    prior += (promp.mean_at(z) - test.values.row(k).transpose()).array().square();
  }
  const double count = double(test.samples() - half);
  return {(prior / count).sqrt().mean(), (post / count).sqrt().mean()};
}
}  // namespace

TEST_CASE("put-aside-box: a coupled 66-signal ProMP learned from 6 demos predicts the 4 others", "[data]") {
  const auto task = read_task_folder(test::data_dir() / "promp-putasidebox" / "joint_angles");
  REQUIRE(task.demonstrations.size() == 10);
  REQUIRE(task.demonstrations[0].signals() == 66);
  const std::vector<Demonstration> train(task.demonstrations.begin(), task.demonstrations.begin() + 6);
  const auto promp = learn_promp(train);
  CHECK(promp.signals() == 66);
  for (std::size_t i = 6; i < 10; ++i) {
    const auto [prior, post] = half_errors(promp, task.demonstrations[i]);
    CAPTURE(i, prior, post);
    CHECK(post < prior);
  }
}

TEST_CASE("LASA: conditioning on half a shape improves the prediction of the rest", "[data]") {
  for (const char* shape : {"Angle", "Sshape", "WShape"}) {
    const auto task = read_task_folder(test::data_dir() / "lasa-handwriting" / shape, {"x", "y"});
    REQUIRE(task.demonstrations.size() == 7);
    const auto promp = learn_promp(std::vector<Demonstration>(task.demonstrations.begin(), task.demonstrations.begin() + 5));
    for (std::size_t i = 5; i < 7; ++i) {
      const auto [prior, post] = half_errors(promp, task.demonstrations[i]);
      CAPTURE(shape, i, prior, post);
      CHECK(post < prior);
    }
  }
}
