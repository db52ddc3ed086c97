// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Synthetic demonstrations for unit tests (no external data).
#pragma once

#include <prescient/promp/demonstration.hpp>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <string>
#include <vector>

namespace prescient::test {

/// Smooth correlated signals: signal n of demo i is
///   y_n(s) = A_n (1 + a_i) sin(π s (1 + 0.3 n)) + b_n c_i s² + o_n + e_i,   s = phase ∈ [0, 1],
/// with per-demo random amplitude a_i, bend c_i and offset e_i shared by all signals (so the
/// signals are correlated across demos), a random duration in [d_lo, d_hi] and uneven sampling.
inline std::vector<Demonstration> correlated_demos(int demos, int signals, std::uint32_t seed, double d_lo = 2.0,
                                                   double d_hi = 3.0, int samples = 200, bool uneven = true) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> dur(d_lo, d_hi);
  std::vector<Demonstration> out;
  for (int i = 0; i < demos; ++i) {
    const double a = 0.2 * u(rng), c = u(rng), e = 0.3 * u(rng);
    const double duration = dur(rng);
    const int t = samples + int(20 * u(rng));
    Demonstration d;
    d.source = "synthetic demo " + std::to_string(i);
    for (int n = 0; n < signals; ++n) d.names.push_back("s" + std::to_string(n));
    d.time_s.resize(t);
    d.values.resize(t, signals);
    for (int k = 0; k < t; ++k) {
      double s = double(k) / double(t - 1);
      if (uneven && k > 0 && k < t - 1) s += 0.3 / double(t - 1) * u(rng);  // jittered sampling
      d.time_s(k) = 0.5 + s * duration;  // does not start at zero on purpose
      for (int n = 0; n < signals; ++n) {
        const double amp = 1.0 + 0.5 * n;
        d.values(k, n) = amp * (1 + a) * std::sin(M_PI * s * (1 + 0.3 * n)) + (0.5 + 0.1 * n) * c * s * s + 0.2 * n + e;
      }
    }
    out.push_back(std::move(d));
  }
  return out;
}

/// Demonstrations of one of several clearly different 2-D shapes, separable whatever their
/// speed: shape k moves from near the origin in direction θ_k = 2πk/6 with a sideways bulge,
///   p(s) = R(θ_k) [8 e(s) (1 + a_i), 2 sin(π s)] + [e_i, −e_i],   e(s) = smoothstep(s),
/// with per-demo amplitude a_i, offset e_i and a duration in [d_lo, d_hi], sampled at `rate_hz`
/// (extra signals repeat the first two with a scale). Starts and ends at rest.
inline std::vector<Demonstration> shape_demos(int shape, int demos, std::uint32_t seed, double d_lo, double d_hi,
                                              int signals = 2, double rate_hz = 100.0, double noise = 0.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::uniform_real_distribution<double> dur(d_lo, d_hi);
  std::normal_distribution<double> g(0.0, 1.0);
  const double th = 2.0 * M_PI * shape / 6.0;
  std::vector<Demonstration> out;
  for (int i = 0; i < demos; ++i) {
    const double a = 0.1 * u(rng), e = 0.2 * u(rng);
    const double duration = d_lo == d_hi ? d_lo : dur(rng);
    const int t = int(duration * rate_hz) + 1;
    Demonstration d;
    d.source = "shape " + std::to_string(shape) + " demo " + std::to_string(i);
    for (int n = 0; n < signals; ++n) d.names.push_back(std::string("s") + std::to_string(n));
    d.time_s.resize(t);
    d.values.resize(t, signals);
    for (int k = 0; k < t; ++k) {
      const double s = double(k) / double(t - 1);
      const double ease = s * s * (3 - 2 * s);
      const double along = 8 * ease * (1 + a), side = 2 * std::sin(M_PI * s);
      const double x = std::cos(th) * along - std::sin(th) * side + e;
      const double y = std::sin(th) * along + std::cos(th) * side - e;
      d.time_s(k) = s * duration;
      for (int n = 0; n < signals; ++n) d.values(k, n) = (n % 2 == 0 ? x : y) * (1.0 + 0.1 * (n / 2)) + noise * g(rng);
    }
    out.push_back(std::move(d));
  }
  return out;
}

/// A demonstration of the signals `names` sampled at `samples` even times over `duration`:
/// row k is f(z_k) with z_k = k / (samples − 1) (f returns one value per name).
template <typename F>
Demonstration sampled_demo(const std::string& source, const std::vector<std::string>& names, double duration,
                           int samples, F&& f) {
  Demonstration d;
  d.source = source;
  d.names = names;
  d.time_s.resize(samples);
  d.values.resize(samples, Eigen::Index(names.size()));
  for (int k = 0; k < samples; ++k) {
    const double z = double(k) / double(samples - 1);
    d.time_s(k) = z * duration;
    d.values.row(k) = f(z).transpose();
  }
  return d;
}

}  // namespace prescient::test
