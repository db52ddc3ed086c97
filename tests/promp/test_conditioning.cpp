// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of conditioning (Eq. (11)–(14)): dense batch vs brute force vs the real-time
/// structured update, order independence, PSD, subsets and bad input.
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/synthetic.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <catch2/catch.hpp>
#include <limits>
#include <random>

using namespace prescient;

namespace conditioning_test {

struct Sample {
  double z;
  Eigen::Index signal;  // −1: all signals
  Eigen::VectorXd y;
  Eigen::VectorXd r;
};

/// The observations stacked as y = H w + noise: one row of H per observed (signal, phase).
struct Stacked {
  Eigen::MatrixXd h;
  Eigen::VectorXd y, r;
};
Stacked stacked(const ProMP<double>& p, const std::vector<Sample>& obs) {
  const Eigen::Index m = p.bases(), n = p.signals();
  std::vector<Eigen::VectorXd> rows;
  std::vector<double> y, r;
  for (const auto& o : obs) {
    const Eigen::VectorXd phi = p.basis()(o.z);
    for (Eigen::Index s = 0; s < n; ++s) {
      if (o.signal >= 0 && s != o.signal) continue;
      const Eigen::Index k = o.signal >= 0 ? 0 : s;
      rows.push_back(Eigen::VectorXd::Zero(n * m));
      rows.back().segment(s * m, m) = phi;
      y.push_back(o.y(k));
      r.push_back(o.r(k));
    }
  }
  Stacked out{Eigen::MatrixXd(Eigen::Index(rows.size()), n * m), Eigen::Map<const Eigen::VectorXd>(y.data(), Eigen::Index(y.size())),
              Eigen::Map<const Eigen::VectorXd>(r.data(), Eigen::Index(r.size()))};
  for (std::size_t i = 0; i < rows.size(); ++i) out.h.row(Eigen::Index(i)) = rows[i].transpose();
  return out;
}

/// Brute-force posterior in information form with explicit inverses: Σ' = (Σ⁻¹ + Hᵀ R⁻¹ H)⁻¹.
std::pair<Eigen::VectorXd, Eigen::MatrixXd> brute_force(const ProMP<double>& p, const std::vector<Sample>& obs) {
  const auto [h, y, r] = stacked(p, obs);
  const Eigen::MatrixXd prior_inv = p.weight_covariance().inverse();
  const Eigen::MatrixXd info = prior_inv + h.transpose() * r.cwiseInverse().asDiagonal() * h;
  const Eigen::VectorXd vec = prior_inv * p.mean_weights() + h.transpose() * y.cwiseQuotient(r);
  const Eigen::MatrixXd cov = info.inverse();
  return {cov * vec, cov};
}

std::vector<Observation<double>> as_batch(const std::vector<Sample>& obs) {
  std::vector<Observation<double>> out;
  for (const auto& o : obs) {
    Observation<double> b;
    b.phase = o.z;
    b.value = o.y;
    b.noise_variance = o.r;
    if (o.signal >= 0) b.signals = {o.signal};
    out.push_back(b);
  }
  return out;
}

void fold(ProMPConditioner<double>& c, const std::vector<Sample>& obs) {
  for (const auto& o : obs) {
    const Status s = o.signal >= 0 ? c.observe_signal(o.signal, o.z, o.y(0), o.r(0)) : c.observe(o.z, o.y, o.r);
    REQUIRE(s == Status::ok);
  }
}

/// Observations drawn from a held-out demonstration, a mix of full and single-signal samples.
std::vector<Sample> samples_from(const Demonstration& d, int count, std::uint32_t seed, double noise) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<Eigen::Index> pick(0, d.samples() - 1);
  std::uniform_int_distribution<Eigen::Index> sig(-1, d.signals() - 1);
  std::vector<Sample> out;
  for (int k = 0; k < count; ++k) {
    const Eigen::Index i = pick(rng);
    Sample s;
    s.z = (d.time_s(i) - d.time_s(0)) / d.duration_s();
    s.signal = sig(rng);
    if (s.signal >= 0) {
      s.y = Eigen::VectorXd::Constant(1, d.values(i, s.signal));
      s.r = Eigen::VectorXd::Constant(1, noise * (1 + s.signal));
    } else {
      s.y = d.values.row(i).transpose();
      s.r = Eigen::VectorXd::LinSpaced(d.signals(), noise, 2 * noise);
    }
    out.push_back(s);
  }
  return out;
}

double max_rel(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / std::max(1e-300, b.cwiseAbs().maxCoeff());
}

}  // namespace conditioning_test
using namespace conditioning_test;

TEST_CASE("dense batch, brute force and the real-time update agree on the posterior", "[condition]") {
  const auto demos = test::correlated_demos(7, 3, 21);
  const std::pair<Coupling, double> cases[] = {
      {Coupling::full, 0.0}, {Coupling::full, 0.4}, {Coupling::full, 1.0}, {Coupling::per_signal, 0.0}};
  for (const auto& [coupling, shrinkage] : cases) {
    LearningSettings s;
    s.bases = 7;
    s.coupling = coupling;
    s.coupling_shrinkage = shrinkage;
    const std::vector<Demonstration> train(demos.begin(), demos.begin() + 6);
    const auto promp = learn_promp(train, s);
    const auto obs = samples_from(demos[6], 25, 9, 1e-3);
    const auto [bf_mean, bf_cov] = brute_force(promp, obs);
    const auto dense = promp.distribution().condition(as_batch(obs));
    ProMPConditioner<double> rt(promp);
    fold(rt, obs);
    const auto post = rt.posterior();
    CAPTURE(int(coupling), shrinkage);
    CHECK(max_rel(dense.mean_weights(), bf_mean) < 1e-7);
    CHECK(max_rel(dense.weight_covariance(), bf_cov) < 1e-6);
    CHECK(max_rel(post.mean_weights(), bf_mean) < 1e-7);
    CHECK(max_rel(post.weight_covariance(), bf_cov) < 1e-6);
    // The signal-space queries agree with the dense distribution.
    Eigen::VectorXd mean(3), var(3);
    Eigen::MatrixXd cov(3, 3);
    for (double z : {0.0, 0.3, 0.77, 1.0}) {
      REQUIRE(rt.mean_at(z, mean) == Status::ok);
      REQUIRE(rt.variance_at(z, var) == Status::ok);
      REQUIRE(rt.covariance_at(z, cov) == Status::ok);
      CHECK(max_rel(mean, dense.mean_at(z)) < 1e-8);
      CHECK(max_rel(cov, dense.covariance_at(z)) < 1e-6);
      CHECK(max_rel(var, dense.covariance_at(z).diagonal()) < 1e-6);
    }
  }
}

TEST_CASE("the log marginal likelihood equals the dense Gaussian log density of the observations", "[condition]") {
  const auto demos = test::correlated_demos(7, 3, 21);
  for (const Coupling coupling : {Coupling::full, Coupling::per_signal}) {
    LearningSettings s;
    s.bases = 7;
    s.coupling = coupling;
    const auto promp = learn_promp(std::vector<Demonstration>(demos.begin(), demos.begin() + 6), s);
    const auto obs = samples_from(demos[6], 25, 11, 1e-3);
    // Stacked observations: δ = y − H μ_w, C = H Σ_w Hᵀ + R.
    const auto [h, y, r] = stacked(promp, obs);
    const Eigen::Index count = y.size();
    const Eigen::VectorXd d = y - h * promp.mean_weights();
    Eigen::MatrixXd c = h * promp.weight_covariance() * h.transpose();
    c.diagonal() += r;
    const Eigen::LLT<Eigen::MatrixXd> llt(c);
    REQUIRE(llt.info() == Eigen::Success);
    const double logdet = 2 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
    const double dense = -0.5 * (d.dot(llt.solve(d)) + logdet + double(count) * std::log(2 * M_PI));
    ProMPConditioner<double> rt(promp);
    CHECK(rt.log_marginal() == 0.0);
    fold(rt, obs);
    CAPTURE(int(coupling), dense);
    CHECK(rt.log_marginal() == Approx(dense).epsilon(1e-8));
    // The prior's likelihood of a shifted copy is lower, and reset() forgets it all.
    rt.reset();
    auto shifted = obs;
    for (auto& o : shifted) o.y.array() += 3.0;
    fold(rt, shifted);
    CHECK(rt.log_marginal() < dense - 1);
  }
}

TEST_CASE("coupling shrinkage scales the cross-signal covariance and spans full to per-signal", "[condition]") {
  const auto demos = test::correlated_demos(6, 3, 33);
  const std::vector<Demonstration> train(demos.begin(), demos.begin() + 5);
  LearningSettings s;
  s.bases = 8;
  const auto full = learn_promp(train, s);
  s.coupling_shrinkage = 0.3;
  const auto shrunk = learn_promp(train, s);
  s.coupling_shrinkage = 1.0;
  const auto shrunk_all = learn_promp(train, s);
  s.coupling_shrinkage = 0.0;
  s.coupling = Coupling::per_signal;
  const auto independent = learn_promp(train, s);

  // Σ_w(λ): diagonal blocks as in full coupling, cross-signal blocks × (1 − λ).
  const Eigen::MatrixXd c0 = full.weight_covariance(), c = shrunk.weight_covariance();
  const Eigen::Index m = full.bases();
  for (Eigen::Index a = 0; a < 3; ++a)
    for (Eigen::Index b = 0; b < 3; ++b) {
      const double factor = a == b ? 1.0 : 0.7;
      CAPTURE(a, b);
      CHECK(max_rel(c.block(a * m, b * m, m, m), factor * c0.block(a * m, b * m, m, m)) < 1e-12);
    }
  CHECK(c0.block(0, m, m, m).cwiseAbs().maxCoeff() > 1e-3 * c0.block(0, 0, m, m).cwiseAbs().maxCoeff());
  // λ = 1 is the per-signal prior, and its posterior matches the per-signal conditioner's.
  CHECK(max_rel(shrunk_all.weight_covariance(), independent.weight_covariance()) < 1e-12);
  const auto obs = samples_from(demos[5], 30, 4, 1e-3);
  ProMPConditioner<double> a(shrunk_all), b(independent);
  fold(a, obs);
  fold(b, obs);
  CHECK(max_rel(a.mean_weights(), b.mean_weights()) < 1e-9);
  CHECK(max_rel(a.posterior().weight_covariance(), b.posterior().weight_covariance()) < 1e-8);
  // Shrinkage moves the prediction between the two ends: it differs from both.
  ProMPConditioner<double> mid(shrunk), lo(full);
  fold(mid, obs);
  fold(lo, obs);
  CHECK(max_rel(mid.mean_weights(), lo.mean_weights()) > 1e-6);
  CHECK(max_rel(mid.mean_weights(), b.mean_weights()) > 1e-6);
}

TEST_CASE("coupling shrinkage out of range or with per-signal coupling is rejected", "[condition]") {
  const auto demos = test::correlated_demos(4, 2, 5);
  LearningSettings s;
  s.bases = 6;
  for (const double bad : {-0.1, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    s.coupling_shrinkage = bad;
    CHECK_THROWS_WITH(learn_promp(demos, s), Catch::Contains("coupling_shrinkage must be in [0, 1]"));
  }
  s.coupling_shrinkage = 0.5;
  s.coupling = Coupling::per_signal;
  CHECK_THROWS_WITH(learn_promp(demos, s), Catch::Contains("Coupling::full only"));
  s.coupling = Coupling::full;
  auto p = learn_promp(demos, s).parameters();
  p.shrinkage = 2;
  CHECK_THROWS_WITH(ProMP<double>(p), Catch::Contains("shrinkage must be in [0, 1]"));
}

TEST_CASE("sequential order and batch grouping do not change the posterior", "[condition]") {
  const auto demos = test::correlated_demos(6, 2, 4);
  LearningSettings s;
  s.bases = 9;
  const auto promp = learn_promp({demos.begin(), demos.begin() + 5}, s);
  auto obs = samples_from(demos[5], 40, 2, 1e-2);
  ProMPConditioner<double> a(promp), b(promp);
  fold(a, obs);
  std::shuffle(obs.begin(), obs.end(), std::mt19937(77));
  fold(b, obs);
  CHECK(max_rel(a.mean_weights(), b.mean_weights()) < 1e-9);
  CHECK(max_rel(a.posterior().weight_covariance(), b.posterior().weight_covariance()) < 1e-8);
  // Dense: one batch of all vs two chained batches.
  const auto batch = as_batch(obs);
  const auto once = promp.distribution().condition(batch);
  const auto twice = promp.distribution()
                         .condition({batch.begin(), batch.begin() + 17})
                         .condition({batch.begin() + 17, batch.end()});
  CHECK(max_rel(once.mean_weights(), twice.mean_weights()) < 1e-8);
  CHECK(max_rel(once.weight_covariance(), twice.weight_covariance()) < 1e-7);
}

TEST_CASE("the posterior stays symmetric positive definite and shrinks", "[condition]") {
  const auto demos = test::correlated_demos(4, 2, 8);
  LearningSettings s;
  s.bases = 10;
  const auto promp = learn_promp({demos.begin(), demos.begin() + 3}, s);
  ProMPConditioner<double> rt(promp);
  // 2000 near-noiseless samples: the regime where explicit-inverse updates lose definiteness.
  const auto obs = samples_from(demos[3], 2000, 5, 1e-10);
  Eigen::VectorXd prior_var(2), var(2);
  fold(rt, obs);
  const Eigen::MatrixXd cov = rt.posterior().weight_covariance();
  CHECK((cov - cov.transpose()).cwiseAbs().maxCoeff() == 0.0);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(cov);
  CHECK(eig.eigenvalues().minCoeff() > 0.0);
  ProMPConditioner<double> prior(promp);
  for (double z = 0; z <= 1.0; z += 0.1) {
    REQUIRE(prior.variance_at(z, prior_var) == Status::ok);
    REQUIRE(rt.variance_at(z, var) == Status::ok);
    CHECK((var.array() > 0).all());
    CHECK((var.array() < prior_var.array()).all());
  }
}

TEST_CASE("conditioning reproduces a near-noiseless sample and ignores the prior mean", "[condition]") {
  const auto demos = test::correlated_demos(5, 3, 13);
  LearningSettings s;
  s.bases = 12;
  const auto promp = learn_promp(demos, s);
  ProMPConditioner<double> rt(promp);
  const Eigen::Vector3d y(0.3, -1.2, 2.5);
  REQUIRE(rt.observe(0.4, y, Eigen::Vector3d::Constant(1e-12)) == Status::ok);
  Eigen::VectorXd out(3);
  REQUIRE(rt.mean_at(0.4, out) == Status::ok);
  CHECK((out - y).cwiseAbs().maxCoeff() < 1e-6);
  // Observing exactly the prior mean leaves the mean unchanged everywhere.
  ProMPConditioner<double> same(promp);
  REQUIRE(same.observe(0.65, promp.mean_at(0.65)) == Status::ok);
  for (double z : {0.0, 0.2, 0.65, 0.9}) {
    REQUIRE(same.mean_at(z, out) == Status::ok);
    CHECK((out - promp.mean_at(z)).cwiseAbs().maxCoeff() < 1e-10);
  }
}

TEST_CASE("observing one signal informs the others only with full coupling", "[condition]") {
  const auto demos = test::correlated_demos(8, 3, 17);
  LearningSettings s;
  s.bases = 8;
  const auto full = learn_promp(demos, s);
  s.coupling = Coupling::per_signal;
  const auto per = learn_promp(demos, s);
  for (const auto* model : {&full, &per}) {
    ProMPConditioner<double> rt(*model);
    REQUIRE(rt.observe_signal(0, 0.5, model->mean_at(0.5)(0) + 1.0, 1e-4) == Status::ok);
    Eigen::VectorXd out(3);
    REQUIRE(rt.mean_at(0.8, out) == Status::ok);
    const Eigen::VectorXd moved = out - model->mean_at(0.8);
    if (model == &full) {
      CHECK(std::abs(moved(1)) > 0.1);  // the demos share a common amplitude and offset
      CHECK(std::abs(moved(2)) > 0.1);
    } else {
      CHECK(moved(1) == 0.0);
      CHECK(moved(2) == 0.0);
      CHECK(std::abs(moved(0)) > 0.1);
    }
  }
}

TEST_CASE("conditioning helps: observing the first half predicts the second half better", "[condition]") {
  const auto demos = test::correlated_demos(9, 2, 29);
  LearningSettings s;
  const auto promp = learn_promp({demos.begin(), demos.begin() + 8}, s);
  const auto& test_demo = demos[8];
  ProMPConditioner<double> rt(promp);
  Eigen::VectorXd out(2);
  double err_prior = 0, err_post = 0;
  const Eigen::Index half = test_demo.samples() / 2;
  for (Eigen::Index k = 0; k < half; ++k)
    REQUIRE(rt.observe((test_demo.time_s(k) - test_demo.time_s(0)) / test_demo.duration_s(), test_demo.values.row(k).transpose()) ==
            Status::ok);
  for (Eigen::Index k = half; k < test_demo.samples(); ++k) {
    const double z = (test_demo.time_s(k) - test_demo.time_s(0)) / test_demo.duration_s();
    REQUIRE(rt.mean_at(z, out) == Status::ok);
    err_post += (out - test_demo.values.row(k).transpose()).squaredNorm();
    err_prior += (promp.mean_at(z) - test_demo.values.row(k).transpose()).squaredNorm();
  }
  CHECK(err_post < 0.1 * err_prior);
}

TEST_CASE("bad observations are rejected and leave the posterior unchanged", "[condition][errors]") {
  const auto demos = test::correlated_demos(3, 2, 3);
  const auto promp = learn_promp(demos);
  ProMPConditioner<double> rt(promp);
  REQUIRE(rt.observe(0.2, Eigen::Vector2d(0.1, 0.2)) == Status::ok);
  const Eigen::VectorXd before = rt.mean_weights();
  const double nan = std::nan("");
  CHECK(rt.observe(0.3, Eigen::Vector3d(1, 2, 3)) == Status::invalid_input);
  CHECK(rt.observe(0.3, Eigen::Vector2d(1, nan)) == Status::invalid_input);
  CHECK(rt.observe(nan, Eigen::Vector2d(1, 2)) == Status::invalid_input);
  CHECK(rt.observe(0.3, Eigen::Vector2d(1, 2), Eigen::Vector2d(1e-3, 0.0)) == Status::invalid_input);
  CHECK(rt.observe_signal(2, 0.3, 1.0, 1e-3) == Status::invalid_input);
  CHECK(rt.observe_signal(0, 0.3, 1.0, -1.0) == Status::invalid_input);
  Eigen::VectorXd wrong(3);
  CHECK(rt.mean_at(0.5, wrong) == Status::invalid_input);
  CHECK(rt.observations() == 2);
  CHECK(rt.mean_weights() == before);
  // Batch conditioning throws with the observation's index.
  Observation<double> o{0.5, Eigen::Vector2d(1, nan), {}, {}};
  CHECK_THROWS_WITH(promp.distribution().condition({o}), Catch::Contains("observation 0"));
  o.value = Eigen::Vector2d(1, 2);
  o.signals = {0, 5};
  CHECK_THROWS_WITH(promp.distribution().condition({o}), Catch::Contains("signal 5"));
  rt.reset();
  CHECK(rt.observations() == 0);
  CHECK(rt.mean_weights() == promp.mean_weights());
}

TEST_CASE("the shrunk prediction is the prior mean plus lambda times the dense posterior's update", "[condition]") {
  const auto demos = test::correlated_demos(6, 3, 41);
  const auto promp = learn_promp({demos.begin(), demos.begin() + 5}, LearningSettings{});
  const auto obs = samples_from(demos[5], 12, 7, 1e-3);
  ProMPConditioner<double> rt(promp);
  fold(rt, obs);
  const Eigen::VectorXd post = brute_force(promp, obs).first;  // a second method for E[w]
  Eigen::VectorXd out(3), plain(3);
  for (const double z : {0.0, 0.17, 0.5, 0.93, 1.0}) {
    const Eigen::MatrixXd h = promp.distribution().observation_matrix(z);
    for (const double lambda : {0.0, 0.3, 0.9, 1.0}) {
      REQUIRE(rt.mean_at(z, lambda, out) == Status::ok);
      const Eigen::VectorXd expected = h * (promp.mean_weights() + lambda * (post - promp.mean_weights()));
      CHECK(max_rel(out, expected) < 1e-8);
    }
    REQUIRE(rt.mean_at(z, plain) == Status::ok);
    REQUIRE(rt.mean_at(z, 1.0, out) == Status::ok);
    CHECK(out == plain);  // λ = 1 is the posterior mean, bit for bit
    REQUIRE(rt.mean_at(z, 0.0, out) == Status::ok);
    CHECK(max_rel(out, promp.mean_at(z)) < 1e-12);  // λ = 0 ignores the observations
  }
  for (const double bad : {-0.1, 1.1, std::nan("")}) CHECK(rt.mean_at(0.5, bad, out) == Status::invalid_input);
  Eigen::VectorXd wrong(2);
  CHECK(rt.mean_at(0.5, 0.5, wrong) == Status::invalid_input);
}
