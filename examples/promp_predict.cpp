// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Learns a coupled ProMP from recorded demonstrations (CSV), saves it, then streams each
/// held-out demonstration through the real-time conditioner and prints how well it predicts the
/// rest of the motion after seeing 1/4 and 1/2 of it.
///
/// Usage: promp_predict [--data DIR] [--train N] [--model FILE]
///   DIR   a folder of demonstrations `<demo>.csv` (header `t,<signal>...`); default: the
///         Xsens put-aside-box joint angles in ../shared/data
///   N     how many demonstrations (in natural file order) to learn from; the rest are tested
///   FILE  where to save the learned model (default: promp_model.txt)
#include "cli.hpp"

#include <prescient/prescient.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

using namespace prescient;

const char* const usage = "usage: promp_predict [--data DIR] [--train N] [--model FILE]\n";

int main(int argc, char** argv) {
  std::string data = std::string(PRESCIENT_DEFAULT_DATA_DIR) + "/promp-putasidebox/joint_angles";
  std::string model_path = "promp_model.txt";
  std::size_t train_count = 6;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    try {
      const bool known = arg == "--data" || arg == "--train" || arg == "--model";
      if (!known) throw Error("unknown option " + arg);
      if (i + 1 >= argc) throw Error(arg + " needs a value");
      if (arg == "--data") data = argv[++i];
      else if (arg == "--train") train_count = std::size_t(cli::parse_integer(arg, argv[++i], 1, 100000));
      else model_path = argv[++i];
    } catch (const Error& e) {
      std::fprintf(stderr, "promp_predict: %s\n%s", e.what(), usage);
      return 2;
    }
  }
  try {
    const Task task = read_task_folder(data);
    cli::warn_unusual_durations("promp_predict", {task});
    if (task.demonstrations.size() <= train_count)
      throw Error(data + ": " + std::to_string(task.demonstrations.size()) + " demonstrations, need more than --train " +
                  std::to_string(train_count));
    const std::vector<Demonstration> train(task.demonstrations.begin(), task.demonstrations.begin() + long(train_count));
    const auto t0 = std::chrono::steady_clock::now();
    const auto promp = learn_promp(train);  // full coupling, 20 basis functions
    const double learn_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    save_promp(model_path, promp);
    const auto model = load_promp(model_path);  // what a robot would load at start-up
    std::printf("task '%s': %td signals, learned from %zu demonstrations in %.1f ms, saved to %s\n", task.name.c_str(),
                model.signals(), train.size(), learn_ms, model_path.c_str());
    std::printf("mean demonstrated duration %.2f s\n\n", model.mean_duration_s());
    std::printf("RMS prediction error of the rest of the motion (data units, mean over signals)\n");
    std::printf("| %-12s | %8s | %10s | %10s | %12s |\n", "demo", "no obs", "after 1/4", "after 1/2", "update [us]");
    std::printf("|--------------|----------|------------|------------|--------------|\n");

    ProMPConditioner<double> rt(model);  // allocates here, never in the loop
    Eigen::VectorXd y(model.signals()), mean(model.signals());
    for (std::size_t i = train_count; i < task.demonstrations.size(); ++i) {
      const Demonstration& demo = task.demonstrations[i];
      const auto phase = [&](Eigen::Index k) { return (demo.time_s(k) - demo.time_s(0)) / demo.duration_s(); };
      double err[3] = {0, 0, 0};
      double update_us = 0;
      for (int c = 0; c < 3; ++c) {
        const Eigen::Index cut = c == 0 ? 0 : demo.samples() * c / 4;
        rt.reset();
        for (Eigen::Index k = 0; k < cut; ++k) {
          y = demo.values.row(k).transpose();
          const auto a = std::chrono::steady_clock::now();
          if (rt.observe(phase(k), y) != Status::ok) throw Error(demo.source + ": observation rejected");
          update_us += std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - a).count();
        }
        Eigen::ArrayXd sq = Eigen::ArrayXd::Zero(model.signals());
        for (Eigen::Index k = cut; k < demo.samples(); ++k) {
          if (rt.mean_at(phase(k), mean) != Status::ok) throw Error("prediction failed");
          sq += (mean - demo.values.row(k).transpose()).array().square();
        }
        err[c] = (sq / double(demo.samples() - cut)).sqrt().mean();
      }
      const double updates = double(demo.samples() / 4 + demo.samples() / 2);
      std::printf("| %-12s | %8.3f | %10.3f | %10.3f | %12.1f |\n",
                  std::filesystem::path(demo.source).filename().string().c_str(), err[0], err[1], err[2],
                  update_us / updates);
    }
    std::printf("\nThe time modulation here is the true duration of each demo; prescient-eval estimates it.\n");
  } catch (const std::exception& e) {  // an Error, or what the library passes on (std::bad_alloc)
    std::fprintf(stderr, "promp_predict: %s\n",
                 cli::failure_message(e, "the coupled ProMP of these signals and its conditioner do not fit").c_str());
    return 1;
  }
  return 0;
}
