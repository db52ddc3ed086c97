// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Learning and conditioning on the recorded datasets (Xsens put-aside-box, LASA).
#include <prescient/io/csv.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/data_dir.hpp"
#include "eval/table2.hpp"

#include <catch2/catch.hpp>

using namespace prescient;

namespace data_test {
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
}  // namespace data_test

TEST_CASE("put-aside-box: with full coupling, observing the right arm predicts the other joints", "[data]") {
  PRESCIENT_REQUIRE_DATA();
  const auto task = read_task_folder(test::data_dir() / "promp-putasidebox" / "joint_angles");
  REQUIRE(task.demonstrations.size() == 10);
  REQUIRE(task.demonstrations[0].signals() == 66);
  const std::vector<Demonstration> train(task.demonstrations.begin(), task.demonstrations.begin() + 6);
  LearningSettings s;
  const auto full = learn_promp(train, s);
  s.coupling = Coupling::per_signal;
  const auto per = learn_promp(train, s);
  // Right shoulder, elbow and wrist: 9 of the 66 angles (columns 21–29).
  std::vector<Eigen::Index> arm;
  for (Eigen::Index n = 21; n < 30; ++n) arm.push_back(n);
  double prior_err = 0, full_err = 0, per_err = 0;
  for (std::size_t i = 6; i < 10; ++i) {
    const auto& test = task.demonstrations[i];
    ProMPConditioner<double> a(full), b(per);
    for (Eigen::Index k = 0; k < test.samples(); k += 2) {
      const double z = (test.time_s(k) - test.time_s(0)) / test.duration_s();
      for (const auto n : arm) {
        REQUIRE(a.observe_signal(n, z, test.values(k, n), full.noise_variance()(n)) == Status::ok);
        REQUIRE(b.observe_signal(n, z, test.values(k, n), per.noise_variance()(n)) == Status::ok);
      }
    }
    Eigen::VectorXd pa(66), pb(66);
    for (Eigen::Index k = 0; k < test.samples(); ++k) {
      const double z = (test.time_s(k) - test.time_s(0)) / test.duration_s();
      REQUIRE(a.mean_at(z, pa) == Status::ok);
      REQUIRE(b.mean_at(z, pb) == Status::ok);
      const Eigen::VectorXd truth = test.values.row(k).transpose(), prior = full.mean_at(z);
      for (Eigen::Index n = 0; n < 66; ++n) {
        if (n >= 21 && n < 30) continue;  // only the unobserved joints
        prior_err += std::pow(prior(n) - truth(n), 2);
        full_err += std::pow(pa(n) - truth(n), 2);
        per_err += std::pow(pb(n) - truth(n), 2);
      }
    }
  }
  CAPTURE(prior_err, full_err, per_err);
  CHECK(full_err < 0.8 * prior_err);        // the arm informs the torso and legs
  CHECK(per_err == Approx(prior_err).epsilon(1e-9));  // independent ProMPs cannot
}

TEST_CASE("LASA: conditioning on half of each shape improves the prediction of the rest", "[data]") {
  PRESCIENT_REQUIRE_DATA();
  const auto tasks = read_task_set(test::data_dir() / "lasa-handwriting", {"x", "y"});
  REQUIRE(tasks.size() == 18);
  double prior_sum = 0, post_sum = 0;
  for (const auto& task : tasks) {
    REQUIRE(task.demonstrations.size() == 7);
    const auto promp = learn_promp(std::vector<Demonstration>(task.demonstrations.begin(), task.demonstrations.begin() + 5));
    for (std::size_t i = 5; i < 7; ++i) {
      const auto [prior, post] = data_test::half_errors(promp, task.demonstrations[i]);
      prior_sum += prior;
      post_sum += post;
    }
  }
  CAPTURE(prior_sum / 36, post_sum / 36);
  CHECK(post_sum < 0.8 * prior_sum);
}

TEST_CASE("LASA Table 2 at 0.75 s: the paper's method in the predictor, and this library's, on the same channel", "[data]") {
  PRESCIENT_REQUIRE_DATA();
  const auto tasks = read_task_set(test::data_dir() / "lasa-handwriting", {"x", "y"});
  std::vector<Task> train, held_out;
  for (const auto& task : tasks) {
    REQUIRE(task.demonstrations.size() == 7);
    const auto& d = task.demonstrations;
    train.push_back(Task{task.name, std::vector<Demonstration>(d.begin(), d.begin() + 5)});
    held_out.push_back(Task{task.name, std::vector<Demonstration>(d.begin() + 5, d.end())});
  }
  eval::Table2Options o;  // 0.75 s ± 0.3 s, seed 1
  const auto paper = eval::table2(train, held_out, eval::Settings::paper_method(), o);
  const auto library = eval::table2(train, held_out, eval::Settings{}, o);
  CAPTURE(paper.ratio, library.ratio, paper.no_compensation, library.no_compensation);
  REQUIRE(paper.trials == 36);
  REQUIRE(library.trials == 36);
  // The same channel delivers the same packets: the delayed command's error is the same.
  CHECK(paper.no_compensation == library.no_compensation);
  // The paper's method (Eq. (9), (10) once, the posterior mean) removes about a third of it,
  // near the 0.63 a faithful implementation is expected to get; this library's about two thirds.
  CHECK(paper.ratio > 0.55);
  CHECK(paper.ratio < 0.75);
  CHECK(library.ratio < 0.40);
}
