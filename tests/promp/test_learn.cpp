// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of learning a ProMP from demonstrations (Eq. (7)–(8)) and of the covariance floor.
#include <prescient/promp/learn.hpp>

#include "../support/prediction.hpp"
#include "../support/synthetic.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <catch2/catch.hpp>
#include <limits>
#include <random>

using namespace prescient;

namespace learn_test {

/// A demonstration sampled unevenly from y_n(z) = φ(z)ᵀ w_n for known weights.
Demonstration from_weights(const NormalisedGaussianBasis<double>& b, const Eigen::MatrixXd& w, double t0, double duration,
                           int samples, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> z{0.0, 1.0};
  for (int k = 0; k < samples - 2; ++k) z.push_back(u(rng));
  std::sort(z.begin(), z.end());
  Demonstration d;
  d.source = "known-weights";
  for (Eigen::Index n = 0; n < w.cols(); ++n) d.names.push_back("q" + std::to_string(n));
  d.time_s.resize(samples);
  d.values.resize(samples, w.cols());
  for (int k = 0; k < samples; ++k) {
    d.time_s(k) = t0 + z[std::size_t(k)] * duration;
    d.values.row(k) = (w.transpose() * b(z[std::size_t(k)])).transpose();
  }
  return d;
}

}  // namespace learn_test
using namespace learn_test;

TEST_CASE("ridge regression recovers known weights from uneven samples of different lengths", "[learn]") {
  LearningSettings s;
  s.bases = 8;
  const NormalisedGaussianBasis<double> b(8);
  std::mt19937 rng(3);
  std::normal_distribution<double> g;
  std::vector<Eigen::MatrixXd> truth;
  std::vector<Demonstration> demos;
  for (int i = 0; i < 3; ++i) {
    Eigen::MatrixXd w(8, 2);
    for (Eigen::Index k = 0; k < w.size(); ++k) w.data()[k] = g(rng);
    truth.push_back(w);
    demos.push_back(from_weights(b, w, 0.1 * i, 1.5 + 0.7 * i, 60 + 37 * i, 10 + i));
  }
  const auto promp = learn_promp(demos, s);
  REQUIRE(promp.demonstrations() == 3);
  for (int i = 0; i < 3; ++i) {
    const Eigen::VectorXd expected = Eigen::Map<const Eigen::VectorXd>(truth[std::size_t(i)].data(), 16);
    CHECK((promp.parameters().demo_weights.col(i) - expected).cwiseAbs().maxCoeff() < 1e-7);
    CHECK(promp.durations_s()[std::size_t(i)] == Approx(1.5 + 0.7 * i));
  }
  CHECK(promp.mean_duration_s() == Approx((1.5 + 2.2 + 2.9) / 3));
}

TEST_CASE("mean and covariance follow Eq. (8) against an independent least-squares fit", "[learn]") {
  const auto demos = test::correlated_demos(5, 3, 42);
  LearningSettings s;
  s.bases = 10;
  s.floor_relative = 0.0;
  s.floor_range = 0.0;  // leaves only the tiny ε floor: Σ_w ≈ Eq. (8)
  s.phase_sigma = 0.0;  // and no phase variability
  const auto promp = learn_promp(demos, s);
  const NormalisedGaussianBasis<double> b(10);
  Eigen::MatrixXd w(30, 5);
  for (int i = 0; i < 5; ++i) {
    const auto& d = demos[std::size_t(i)];
    Eigen::MatrixXd phi(d.samples(), 10);
    for (Eigen::Index k = 0; k < d.samples(); ++k) phi.row(k) = b((d.time_s(k) - d.time_s(0)) / d.duration_s()).transpose();
    const Eigen::MatrixXd wi = phi.colPivHouseholderQr().solve(d.values);
    for (int n = 0; n < 3; ++n) w.block(n * 10, i, 10, 1) = wi.col(n);
  }
  const Eigen::VectorXd mu = w.rowwise().mean();
  Eigen::MatrixXd sigma = Eigen::MatrixXd::Zero(30, 30);
  for (int i = 0; i < 5; ++i) sigma += (w.col(i) - mu) * (w.col(i) - mu).transpose() / 5.0;
  CHECK((promp.mean_weights() - mu).cwiseAbs().maxCoeff() < 1e-6);
  const Eigen::MatrixXd learned = promp.weight_covariance();
  CHECK((learned - sigma).cwiseAbs().maxCoeff() < 1e-6 * sigma.cwiseAbs().maxCoeff());
}

TEST_CASE("a time-stretched or subsampled demonstration has the same weights", "[learn]") {
  // Data exactly in the span of the basis: every sampling of it must give the same weights,
  // whatever the duration, start time or number of samples (no resampling anywhere).
  const NormalisedGaussianBasis<double> basis(12);
  Eigen::MatrixXd w = Eigen::MatrixXd::Random(12, 2);
  const auto original = from_weights(basis, w, 0.0, 2.0, 300, 1);
  Demonstration stretched = original;
  stretched.time_s = 3.0 + 1.7 * original.time_s.array();
  const auto sparse = from_weights(basis, w, 5.0, 2.0, 40, 2);  // 40 other uneven phases
  LearningSettings s;
  s.bases = 12;
  const auto a = learn_promp({original}, s);
  const auto b = learn_promp({stretched}, s);
  const auto c = learn_promp({sparse}, s);
  CHECK((a.mean_weights() - b.mean_weights()).cwiseAbs().maxCoeff() < 1e-8);
  CHECK((a.mean_weights() - c.mean_weights()).cwiseAbs().maxCoeff() < 1e-7);
  CHECK(b.mean_duration_s() == Approx(1.7 * a.mean_duration_s()));
}

TEST_CASE("one or two demonstrations give a positive-definite model with the documented floor", "[learn]") {
  const auto demos = test::correlated_demos(2, 3, 11);
  LearningSettings s;
  s.bases = 15;
  for (int count : {1, 2}) {
    const std::vector<Demonstration> subset(demos.begin(), demos.begin() + count);
    const auto promp = learn_promp(subset, s);
    const Eigen::LLT<Eigen::MatrixXd> llt(promp.weight_covariance());
    CAPTURE(count);
    CHECK(llt.info() == Eigen::Success);
    for (Eigen::Index n = 0; n < 3; ++n) {
      double lo = 1e300, hi = -1e300;
      for (const auto& d : subset) {
        lo = std::min(lo, d.values.col(n).minCoeff());
        hi = std::max(hi, d.values.col(n).maxCoeff());
      }
      const double v = promp.deviations().leftCols(count).middleRows(n * 15, 15).squaredNorm() / 15.0;
      const double expected = std::max(s.floor_relative * v, std::pow(s.floor_range * (hi - lo), 2));
      CHECK(promp.floor_variance()(n) == Approx(expected).epsilon(1e-12));
      CHECK(promp.noise_variance()(n) >= std::pow(s.noise_range * (hi - lo), 2) * (1 - 1e-12));
    }
  }
}

TEST_CASE("per-signal coupling is block-diagonal, full coupling is not", "[learn]") {
  const auto demos = test::correlated_demos(6, 3, 5);
  LearningSettings s;
  s.bases = 6;
  const auto full = learn_promp(demos, s);
  s.coupling = Coupling::per_signal;
  const auto per = learn_promp(demos, s);
  const Eigen::MatrixXd cf = full.weight_covariance(), cp = per.weight_covariance();
  CHECK(cp.block(0, 6, 6, 12).cwiseAbs().maxCoeff() == 0.0);
  CHECK(cf.block(0, 6, 6, 12).cwiseAbs().maxCoeff() > 1e-3);
  for (int n = 0; n < 3; ++n) CHECK(cf.block(6 * n, 6 * n, 6, 6).isApprox(cp.block(6 * n, 6 * n, 6, 6)));
}

TEST_CASE("the signal covariance from the factors of the weight covariance equals the dense product", "[learn]") {
  const auto demos = test::correlated_demos(5, 4, 21);
  struct Case {
    Coupling coupling;
    double shrinkage, phase_sigma, amplitude_sigma;
  };
  for (const Case c : {Case{Coupling::full, 0.0, 0.0, 0.0}, Case{Coupling::full, 0.0, 0.01, 0.1},
                       Case{Coupling::full, 0.3, 0.01, 0.0}, Case{Coupling::per_signal, 0.0, 0.01, 0.1}}) {
    LearningSettings s;
    s.bases = 9;
    s.coupling = c.coupling;
    s.coupling_shrinkage = c.shrinkage;
    s.phase_sigma = c.phase_sigma;
    s.amplitude_sigma = c.amplitude_sigma;
    const auto model = learn_promp(demos, s);
    const auto dense = model.distribution();
    for (const double z : {0.0, 0.13, 0.5, 0.91, 1.0}) {
      CAPTURE(int(c.coupling), c.shrinkage, c.phase_sigma, c.amplitude_sigma, z);
      // The product with the dense H(z) and Σ_w, against the factors (ProMP) and the m × m
      // blocks of Σ_w (TrajectoryDistribution).
      const Eigen::MatrixXd h = dense.observation_matrix(z);
      const Eigen::MatrixXd slow = h * dense.weight_covariance() * h.transpose();
      const Eigen::MatrixXd fast = model.covariance_at(z), blocks = dense.covariance_at(z);
      CHECK((fast - slow).cwiseAbs().maxCoeff() <= 1e-12 * slow.cwiseAbs().maxCoeff());
      CHECK((blocks - slow).cwiseAbs().maxCoeff() <= 1e-12 * slow.cwiseAbs().maxCoeff());
      CHECK((dense.mean_at(z) - h * dense.mean_weights()).cwiseAbs().maxCoeff() <= 1e-12 * dense.mean_weights().cwiseAbs().maxCoeff());
      if (c.coupling == Coupling::per_signal) CHECK((fast - Eigen::MatrixXd(fast.diagonal().asDiagonal())).cwiseAbs().maxCoeff() == 0.0);
      else CHECK(std::abs(fast(0, 3)) > 1e-6 * fast.diagonal().maxCoeff());
    }
  }
}

TEST_CASE("learning rejects bad demonstrations with a message naming them", "[learn][errors]") {
  auto demos = test::correlated_demos(3, 2, 1);
  SECTION("no demonstrations") { CHECK_THROWS_WITH(learn_promp({}), Catch::Contains("no demonstrations")); }
  SECTION("signals differ") {
    demos[2].names[1] = "other";
    CHECK_THROWS_WITH(learn_promp(demos), Catch::Contains("synthetic demo 2") && Catch::Contains("differ"));
  }
  SECTION("time not increasing") {
    demos[1].time_s(5) = demos[1].time_s(4);
    CHECK_THROWS_WITH(learn_promp(demos), Catch::Contains("synthetic demo 1") && Catch::Contains("strictly increasing"));
  }
  SECTION("NaN value") {
    demos[0].values(3, 1) = std::nan("");
    CHECK_THROWS_WITH(learn_promp(demos), Catch::Contains("synthetic demo 0") && Catch::Contains("not finite"));
  }
  SECTION("a value too large to square") {
    // Up to the cube root of the largest double (5.6e102) a model is learned, and it is the
    // unscaled one scaled; above it, an error names the demo, the sample and the signal.
    auto scaled = demos;
    for (auto& d : scaled) d.values *= 1e100;
    const auto model = learn_promp(scaled), unscaled = learn_promp(demos);
    CHECK(model.mean_weights().allFinite());
    CHECK((model.mean_weights() / 1e100 - unscaled.mean_weights()).norm() <= 1e-9 * unscaled.mean_weights().norm());
    CHECK((model.mean_at(0.5) / 1e100 - unscaled.mean_at(0.5)).norm() <= 1e-9 * unscaled.mean_at(0.5).norm());
    demos[1].values(4, 0) = -1e200;
    CHECK_THROWS_WITH(learn_promp(demos), Catch::Contains("synthetic demo 1") && Catch::Contains("sample 4") &&
                                              Catch::Contains("-1e+200") && Catch::Contains("rescale"));
    demos[1].values(4, 0) = 1e13;  // finite in float, but not its square's square
    CHECK_NOTHROW(learn_promp(demos));
    CHECK_THROWS_WITH(learn_promp<float>(demos), Catch::Contains("sample 4") && Catch::Contains("rescale"));
    // The same check for a demonstration that is predicted, not learned from.
    CHECK_NOTHROW(check_demonstration(demos[1]));
    CHECK_THROWS_WITH(check_demonstration<float>(demos[1]), Catch::Contains("synthetic demo 1") && Catch::Contains("sample 4"));
    demos[1].values(4, 0) = -1e200;
    CHECK_THROWS_WITH(check_demonstration(demos[1]), Catch::Contains("synthetic demo 1") && Catch::Contains("-1e+200"));
    CHECK_NOTHROW(check_demonstration(demos[0]));
  }
  SECTION("a duration far from the task's median") {
    // Milliseconds written for seconds in one file, or a recording cut short: refused with the
    // demo's name; a spread within the factor, or any spread at max_duration_ratio = ∞, is not.
    const double median = demos[1].duration_s();  // the three demos last about the same
    auto ms = demos;
    ms[2].time_s *= 1000.0;
    CHECK_THROWS_WITH(learn_promp(ms), Catch::Contains("synthetic demo 2") && Catch::Contains("times the median") &&
                                           Catch::Contains("max_duration_ratio (10)"));
    auto cut = demos;
    cut[0].time_s = cut[0].time_s(0) + (cut[0].time_s.array() - cut[0].time_s(0)) * (median / 11.0 / cut[0].duration_s());
    CHECK_THROWS_WITH(learn_promp(cut), Catch::Contains("synthetic demo 0") && Catch::Contains("times the median"));
    auto slow = demos;
    slow[2].time_s = slow[2].time_s(0) + (slow[2].time_s.array() - slow[2].time_s(0)) * (9.0 * median / slow[2].duration_s());
    CHECK_NOTHROW(learn_promp(slow));
    LearningSettings any;
    any.max_duration_ratio = std::numeric_limits<double>::infinity();
    CHECK(learn_promp(ms, any).mean_duration_s() > 300 * median);
    for (double r : {1.0, 0.5, std::numeric_limits<double>::quiet_NaN()}) {
      any.max_duration_ratio = r;
      CHECK_THROWS_WITH(learn_promp(demos, any), Catch::Contains("max_duration_ratio must be > 1"));
    }
  }
  SECTION("one sample") {
    demos[0].time_s.conservativeResize(1);
    demos[0].values.conservativeResize(1, 2);
    CHECK_THROWS_WITH(learn_promp(demos), Catch::Contains("at least 2 samples"));
  }
  SECTION("bad settings") {
    LearningSettings s;
    s.ridge = -1;
    CHECK_THROWS_WITH(learn_promp(demos, s), Catch::Contains("ridge"));
    s = {};
    s.bases = 1;
    CHECK_THROWS_WITH(learn_promp(demos, s), Catch::Contains("at least 2 basis"));
    for (double k : {1.0, 0.5, -3.0, std::numeric_limits<double>::quiet_NaN()}) {
      s = {};
      s.max_condition = k;
      CHECK_THROWS_WITH(learn_promp(demos, s), Catch::Contains("max_condition"));
    }
  }
}

namespace learn_test {

/// Eigenvalues of a symmetric matrix, ascending.
Eigen::VectorXd eigenvalues(const Eigen::MatrixXd& a) { return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(a).eigenvalues(); }

}  // namespace learn_test

TEST_CASE("the regression's ridge is raised to meet the condition limit, and only then", "[learn]") {
  std::mt19937 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd r(4, 4);
  for (Eigen::Index i = 0; i < r.size(); ++i) r.data()[i] = g(rng);
  const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(r).householderQ();
  const auto gram_with = [&](const Eigen::Vector4d& e) { return Eigen::MatrixXd(q * e.asDiagonal() * q.transpose()); };

  SECTION("an ill-conditioned matrix ends exactly at the limit") {
    Eigen::MatrixXd gram = gram_with(Eigen::Vector4d(10.0, 3.0, 1e-9, 0.5));
    const double lambda = detail::regularise_gram(gram, 1e-12, 1e4);
    CHECK(lambda == Approx((10.0 - 1e4 * 1e-9) / (1e4 - 1)).epsilon(1e-6));
    const Eigen::VectorXd e = learn_test::eigenvalues(gram);
    CHECK(e(3) / e(0) == Approx(1e4).epsilon(1e-6));
  }
  SECTION("a numerically indefinite one too") {
    Eigen::MatrixXd gram = gram_with(Eigen::Vector4d(10.0, 3.0, -1e-14, 0.5));
    detail::regularise_gram(gram, 1e-12, 1e3);
    const Eigen::VectorXd e = learn_test::eigenvalues(gram);
    CHECK(e(0) > 0);
    CHECK(e(3) / e(0) == Approx(1e3).epsilon(1e-6));
  }
  SECTION("a well-conditioned matrix, or no limit, keeps the given ridge") {
    const Eigen::MatrixXd well = gram_with(Eigen::Vector4d(10.0, 3.0, 0.01, 0.5));
    Eigen::MatrixXd gram = well;
    CHECK(detail::regularise_gram(gram, 1e-12, 1e4) == 1e-12);
    CHECK((gram - well).cwiseAbs().maxCoeff() == Approx(1e-12).margin(1e-15));
    Eigen::MatrixXd bad = gram_with(Eigen::Vector4d(10.0, 3.0, 1e-9, 0.5));
    CHECK(detail::regularise_gram(bad, 1e-12, std::numeric_limits<double>::infinity()) == 1e-12);
  }
}

TEST_CASE("wide basis functions learn weights of the data's size and predict well", "[learn]") {
  // Noisy performances of one 2-D shape (noise σ = 0.01), 301 samples each.
  const auto demos = test::shape_demos(0, 5, 11, 2.0, 2.0, 2, 150.0, 0.01);
  const auto test_demo = test::shape_demos(0, 1, 12, 2.0, 2.0, 2, 150.0, 0.01).front();
  double y_max = 0;
  for (const auto& d : demos) y_max = std::max(y_max, d.values.cwiseAbs().maxCoeff());
  LearningSettings wide;
  wide.width = 2.5 / 19.0;  // 2.5 × the spacing of 20 functions: cond(ΦᵀΦ) ≈ 10¹⁵
  LearningSettings unlimited = wide;
  unlimited.max_condition = std::numeric_limits<double>::infinity();

  const ProMP<double> good = learn_promp(demos, wide);
  const ProMP<double> bad = learn_promp(demos, unlimited);
  const ProMP<double> reference = learn_promp(demos);  // the default width
  // Without the limit the fit puts weights far beyond the data into directions the trajectory
  // barely shows (the failure the limit exists for); with it they stay of the data's size.
  CHECK(bad.parameters().demo_weights.cwiseAbs().maxCoeff() > 100 * y_max);
  CHECK(good.parameters().demo_weights.cwiseAbs().maxCoeff() < 2 * y_max);
  // The fit itself stays as close as the default width's: the learned noise (mean squared
  // residual, or its floor) is no larger.
  CHECK(good.noise_variance().maxCoeff() <= 1.01 * reference.noise_variance().maxCoeff());
  // Predicting the rest of a new performance from its first 40 %.
  const Eigen::Index cut = 120;  // 40 %
  const double e_good = test::anchored_rms_after(good, test_demo, cut);
  const double e_bad = test::anchored_rms_after(bad, test_demo, cut);
  const double e_reference = test::anchored_rms_after(reference, test_demo, cut);
  CHECK(e_good < 1.5 * e_reference + 0.01);
  CHECK(e_bad > 10 * e_good);
}

TEST_CASE("the default basis on even samples is below the condition limit: learning is unchanged", "[learn]") {
  const auto demos = test::shape_demos(1, 4, 13, 2.0, 2.0, 2, 150.0, 0.01);
  for (Eigen::Index m : {5, 20, 60}) {
    LearningSettings limited, unlimited;
    limited.bases = unlimited.bases = m;
    unlimited.max_condition = std::numeric_limits<double>::infinity();
    const ProMP<double> a = learn_promp(demos, limited), b = learn_promp(demos, unlimited);
    CHECK(a.parameters().demo_weights == b.parameters().demo_weights);
    CHECK(a.deviations() == b.deviations());
  }
}

TEST_CASE("a task set learned from tasks holds each task's ProMP under its name", "[learn]") {
  std::vector<Task> tasks;
  for (int k = 0; k < 3; ++k) tasks.push_back({"shape" + std::to_string(k), test::shape_demos(k, 4, 70 + k, 2.0, 3.0)});
  LearningSettings settings;
  settings.bases = 12;
  const TaskSet<double> set = learn_task_set(tasks, settings, 101);
  REQUIRE(set.tasks() == 3);
  for (Eigen::Index k = 0; k < 3; ++k) {
    CHECK(set.name(k) == tasks[std::size_t(k)].name);
    const ProMP<double> alone = learn_promp(tasks[std::size_t(k)].demonstrations, settings);
    CHECK(set.model(k).bases() == 12);
    CHECK(set.model(k).mean_weights() == alone.mean_weights());  // the same learning, bit for bit
    CHECK(set.model(k).deviations() == alone.deviations());
    CHECK(set.model(k).mean_duration_s() == alone.mean_duration_s());
  }
  CHECK_THROWS_WITH(learn_task_set(std::vector<Task>{}), Catch::Contains("no task"));
  tasks[1].demonstrations.clear();
  CHECK_THROWS_WITH(learn_task_set(tasks), Catch::Contains("task 'shape1' has no demonstration"));
}
