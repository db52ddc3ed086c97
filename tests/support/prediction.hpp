// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The anchored prediction error of a conditioned ProMP, shared by the ProMP tests.
#pragma once

#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/demonstration.hpp>

#include <catch2/catch.hpp>
#include <Eigen/Core>
#include <cmath>

namespace prescient::test {

/// RMS over signals and samples k ≥ from of the anchored prediction of a conditioner that saw
/// the samples before `from` (at the demo's own duration) against the demo: the last seen sample
/// plus the posterior's predicted displacement from it.
inline double anchored_rms_after(const ProMP<double>& model, const Demonstration& d, Eigen::Index from) {
  ProMPConditioner<double> c(model);
  const double duration = d.duration_s();
  for (Eigen::Index k = 0; k < from; ++k)
    REQUIRE(c.observe(d.time_s(k) / duration, d.values.row(k).transpose()) == Status::ok);
  const Eigen::Index n = model.signals();
  Eigen::VectorXd at_cut(n), out(n);
  REQUIRE(c.mean_at(d.time_s(from - 1) / duration, at_cut) == Status::ok);
  const Eigen::VectorXd offset = d.values.row(from - 1).transpose() - at_cut;
  double sq = 0;
  for (Eigen::Index k = from; k < d.samples(); ++k) {
    REQUIRE(c.mean_at(d.time_s(k) / duration, out) == Status::ok);
    sq += (out + offset - d.values.row(k).transpose()).squaredNorm();
  }
  return std::sqrt(sq / double(n * (d.samples() - from)));
}

}  // namespace prescient::test
