// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief ProMP benchmark: the real-time update at full coupling (66 signals × 20 basis
/// functions), the per-signal (paper) mode, a dense Eq. (12)–(14) update for contrast, the
/// demonstrations' continuation (one aligned sample), and learning from 54 demonstrations.
///
/// Uses the Xsens put-aside-box data (66 joint angles) when present, else synthetic data of the
/// same shape. Prints a Markdown table; run it on an idle machine.
#include <prescient/anticipation/continuation.hpp>
#include <prescient/io/csv.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "harness.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <random>

using namespace prescient;

namespace {

std::vector<Demonstration> box_demos(const std::filesystem::path& data, bool& real) {
  const auto dir = data / "promp-putasidebox" / "joint_angles";
  if (std::filesystem::is_directory(dir)) {
    real = true;
    return read_task_folder(dir).demonstrations;
  }
  real = false;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Demonstration> out;
  for (int i = 0; i < 10; ++i) {
    Demonstration d;
    d.source = "synthetic " + std::to_string(i);
    const int t = 300 + 30 * i;
    d.time_s = Eigen::VectorXd::LinSpaced(t, 0.0, 0.01 * (t - 1));
    d.values.resize(t, 66);
    for (int n = 0; n < 66; ++n) {
      d.names.push_back("q" + std::to_string(n));
      const double a = 10 * u(rng), b = 5 * u(rng);
      for (int k = 0; k < t; ++k) d.values(k, n) = a * std::sin(3.0 * k / t + n) + b * k / t;
    }
    out.push_back(d);
  }
  return out;
}

/// Align one 66-dim sample to the demonstrations (DemonstrationContinuation::observe) and predict
/// the displacement 0.5 s ahead; a new motion every pass over the stream.
bench::Timing continuation_update(const TaskSet<double, 20>& tasks, const Demonstration& stream, std::size_t calls) {
  DemonstrationContinuation<double, 20> c(tasks);
  Eigen::VectorXd y(tasks.signals()), ahead(tasks.signals());
  const Eigen::Index t = stream.samples();
  long skipped = 0;
  const auto timing = bench::time_each(calls, [&](std::size_t i) {
    const Eigen::Index k = Eigen::Index(i) % t;
    if (k == 0) c.reset();
    const long before = c.aligned();
    y = stream.values.row(k).transpose();
    static_cast<void>(c.observe(stream.time_s(k) - stream.time_s(0), y));
    skipped += c.aligned() == before;
    static_cast<void>(c.displacement_at(c.newest_time_s() + 0.5, ahead));
    bench::keep(ahead);
  });
  if (skipped > 0) std::printf("(continuation: %ld of %zu samples closer than the spacing, not aligned)\n", skipped, calls);
  return timing;
}

/// Observe one 66-dim sample, predict the current and the next sample: the real-time update.
template <int M>
bench::Timing realtime_update(const ProMP<double, M>& promp, const Demonstration& stream, std::size_t calls) {
  ProMPConditioner<double, M> rt(promp);
  Eigen::VectorXd y(promp.signals()), now(promp.signals()), next(promp.signals());
  const Eigen::Index t = stream.samples();
  const double duration = stream.duration_s();
  int failures = 0;
  const auto timing = bench::time_each(calls, [&](std::size_t i) {
    const Eigen::Index k = Eigen::Index(i) % t;
    if (k == 0) rt.reset();  // a new motion every pass over the demonstration
    y = stream.values.row(k).transpose();
    const double z = (stream.time_s(k) - stream.time_s(0)) / duration;
    failures += rt.observe(z, y) != Status::ok;
    failures += rt.mean_at(z, now) != Status::ok;
    failures += rt.mean_at(z + 0.01 / duration, next) != Status::ok;
    bench::keep(next);
  });
  if (failures) std::printf("!! %d failed calls\n", failures);
  return timing;
}

/// The textbook dense update of Eq. (12)–(14) for one 66-dim observation, for contrast.
bench::Timing dense_update(const ProMP<double>& promp, const Demonstration& stream, std::size_t calls) {
  const Eigen::Index m = promp.bases(), n = promp.signals(), nw = n * m;
  Eigen::VectorXd mu = promp.mean_weights();
  Eigen::MatrixXd sigma = promp.weight_covariance();
  Eigen::MatrixXd sht(nw, n), s(n, n), gain(nw, n);
  Eigen::VectorXd phi(m), innov(n);
  return bench::time_each(calls, [&](std::size_t i) {
    const Eigen::Index k = Eigen::Index(i) % stream.samples();
    promp.basis().evaluate((stream.time_s(k) - stream.time_s(0)) / stream.duration_s(), phi);
    for (Eigen::Index a = 0; a < n; ++a) sht.col(a) = sigma.middleCols(a * m, m) * phi;  // Σ Φ
    for (Eigen::Index a = 0; a < n; ++a) s.col(a) = sht.middleRows(a * m, m).transpose() * phi;
    s.diagonal() += promp.noise_variance();
    for (Eigen::Index a = 0; a < n; ++a) innov(a) = stream.values(k, a) - phi.dot(mu.segment(a * m, m));
    const Eigen::LLT<Eigen::MatrixXd> llt(s);
    gain = llt.solve(sht.transpose()).transpose();
    mu += gain * innov;
    sigma -= gain * sht.transpose();
    bench::keep(mu);
  });
}

}  // namespace

int main(int argc, char** argv) {
  const std::filesystem::path data = argc > 1 ? argv[1] : PRESCIENT_DEFAULT_DATA_DIR;
  bool real = false;
  const auto demos = box_demos(data, real);
  std::printf("ProMP benchmark: %s, %zu demonstrations of %td signals\n\n",
              real ? "Xsens put-aside-box joint angles" : "synthetic data (put-aside-box data not found)", demos.size(),
              demos[0].signals());
  bench::print_header();
  for (const int d : {6, 10}) {
    const std::vector<Demonstration> train(demos.begin(), demos.begin() + d);
    const auto& stream = demos[std::size_t(d == 10 ? 0 : 7)];
    LearningSettings s;  // 20 basis functions
    const auto dyn = learn_promp<double>(train, s);
    const auto fixed = learn_promp<double, 20>(train, s);
    // D demonstrations plus the phase variability's r columns and the amplitude variability's
    // one: L latent directions.
    const std::string shape =
        "66 sig x 20 bf, D=" + std::to_string(d) + " (L=" + std::to_string(fixed.latent_dimension()) + ")";
    bench::print_row("update, full coupling, " + shape + " (fixed m)", realtime_update<20>(fixed, stream, 20000));
    bench::print_row("update, full coupling, " + shape + " (dynamic m)", realtime_update<Eigen::Dynamic>(dyn, stream, 20000));
    s.coupling = Coupling::per_signal;
    s.phase_sigma = 0.0;  // the paper's ProMPs: no phase or amplitude variability, L = D
    s.amplitude_sigma = 0.0;
    const auto per = learn_promp<double, 20>(train, s);
    bench::print_row("update, per-signal (paper), 66 sig x 20 bf, D=" + std::to_string(d) + " (fixed m)",
                     realtime_update<20>(per, stream, 20000));
    if (d == 6) bench::print_row("dense Eq. (12)-(14) update, " + shape, dense_update(dyn, stream, 200));
    if (d == 6) {
      const TaskSet<double, 20> one({fixed}, {"box"});
      bench::print_row("continuation: align to D=6 demonstrations + predict 0.5 s ahead", continuation_update(one, stream, 20000));
    }
  }
  // Learning from 54 demonstrations (the size of the paper's training set): the recorded demos
  // repeated with a little noise.
  std::vector<Demonstration> many;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.5);
  for (int i = 0; i < 54; ++i) {
    Demonstration d = demos[std::size_t(i) % demos.size()];
    d.source = "copy " + std::to_string(i);
    for (Eigen::Index k = 0; k < d.values.size(); ++k) d.values.data()[k] += noise(rng);
    many.push_back(std::move(d));
  }
  bench::print_row("learn 66 sig x 20 bf from 54 demonstrations", bench::time_each(5, [&](std::size_t) {
                     const auto p = learn_promp<double>(many);
                     bench::keep(p);
                   }));
  std::printf("\n'update' = fold one %td-dim observation in + predict the current and the next sample.\n",
              demos[0].signals());
  return 0;
}
