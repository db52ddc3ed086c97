// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A tiny timing harness: mean, median, p99 and worst of repeated calls.
#pragma once

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <numeric>
#include <string>
#include <vector>

namespace prescient::bench {

struct Timing {
  double mean_us = 0, median_us = 0, p99_us = 0, max_us = 0;
  std::size_t samples = 0;
};

/// Summary statistics of per-call durations in microseconds.
inline Timing summarise(std::vector<double> us) {
  Timing t;
  if (us.empty()) return t;
  std::sort(us.begin(), us.end());
  t.samples = us.size();
  t.mean_us = std::accumulate(us.begin(), us.end(), 0.0) / double(us.size());
  t.median_us = us[us.size() / 2];
  t.p99_us = us[std::min(us.size() - 1, std::size_t(0.99 * double(us.size())))];
  t.max_us = us.back();
  return t;
}

/// Times `call(i)` for i = 0 … n − 1 individually.
template <typename F>
Timing time_each(std::size_t n, F&& call) {
  std::vector<double> us;
  us.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    call(i);
    const auto t1 = std::chrono::steady_clock::now();
    us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  return summarise(std::move(us));
}

inline void print_row(const std::string& what, const Timing& t) {
  std::printf("| %-58s | %9.2f | %9.2f | %9.2f | %9.2f | %7zu |\n", what.c_str(), t.mean_us, t.median_us, t.p99_us,
              t.max_us, t.samples);
}

inline void print_header() {
  std::printf("| %-58s | %9s | %9s | %9s | %9s | %7s |\n", "operation", "mean us", "median us", "p99 us", "max us", "calls");
  std::printf("|%s|%s|%s|%s|%s|%s|\n", std::string(60, '-').c_str(), std::string(11, '-').c_str(),
              std::string(11, '-').c_str(), std::string(11, '-').c_str(), std::string(11, '-').c_str(),
              std::string(9, '-').c_str());
}

/// Keeps a value alive so the optimiser cannot drop the computation.
template <typename T>
inline void keep(const T& value) {
  asm volatile("" : : "g"(&value) : "memory");
}

}  // namespace prescient::bench
