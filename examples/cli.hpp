// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Strict parsing of the examples' command-line values: numbers and name lists.
///
/// The whole text must be the number ("5abc", "", "1e3" for an integer are errors), it must be
/// finite and lie in the given closed range. Errors are prescient::Error with the flag, the
/// expected range and the text given, e.g. "--trials: expected an integer from 1 to 10000,
/// got 'abc'".
///
/// It also warns of demonstrations whose time column is likely not in seconds.
#pragma once

#include <prescient/promp/demonstration.hpp>
#include <prescient/status.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <new>
#include <string>
#include <vector>

namespace prescient::cli {

/// `v` as printf's %g: 10, 0.75, 1e+06.
inline std::string shortest(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

/// `text` as a real number in [lo, hi]; throws Error naming `flag` otherwise.
inline double parse_real(const std::string& flag, const std::string& text, double lo, double hi) {
  const auto bad = [&] {
    std::string range = "a number";
    if (std::isfinite(lo) && std::isfinite(hi)) range = "a number from " + shortest(lo) + " to " + shortest(hi);
    else if (std::isfinite(lo)) range = "a number >= " + shortest(lo);
    else if (std::isfinite(hi)) range = "a number <= " + shortest(hi);
    return Error(flag + ": expected " + range + ", got '" + text + "'");
  };
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v)) throw bad();
  if (!(v >= lo && v <= hi)) throw bad();
  return v;
}

/// `text` as a base-10 integer in [lo, hi]; throws Error naming `flag` otherwise.
inline long parse_integer(const std::string& flag, const std::string& text, long lo, long hi) {
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || v < lo || v > hi)
    throw Error(flag + ": expected an integer from " + std::to_string(lo) + " to " + std::to_string(hi) + ", got '" + text +
                "'");
  return v;
}

/// `text` split at commas into names ("x,y" → {"x", "y"}); throws Error naming `flag` for an
/// empty name ("x,,y", "x,", "").
inline std::vector<std::string> parse_names(const std::string& flag, const std::string& text) {
  std::vector<std::string> out;
  for (std::size_t start = 0;;) {
    const std::size_t comma = text.find(',', start);
    out.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (out.back().empty()) throw Error(flag + ": empty name in '" + text + "'");
    if (comma == std::string::npos) return out;
    start = comma + 1;
  }
}

/// What a tool prints for an exception that ends its run: the Error's message, or for
/// std::bad_alloc (which the library passes on: a model's and its conditioners' size grows with
/// signals × basis functions) what ran out and what to try, not just "std::bad_alloc".
inline std::string failure_message(const std::exception& e, const char* advice) {
  if (dynamic_cast<const std::bad_alloc*>(&e))
    return std::string("out of memory (") + e.what() + "): " + advice;
  return e.what();
}

/// Durations outside which a teleoperated motion's time column is likely not in seconds.
inline constexpr double plausible_min_duration_s = 0.1;
inline constexpr double plausible_max_duration_s = 120.0;

/// Warns on stderr, once per task, when the median duration of a task's demonstrations lies
/// outside [0.1 s, 120 s]: a time column in milliseconds reads as motions of an hour, which the
/// reader cannot tell from seconds (every file agrees), and the 100 Hz loop would then step
/// through the motion a thousand times too slowly. Returns the number of tasks warned about.
inline int warn_unusual_durations(const char* tool, const std::vector<Task>& tasks) {
  int warned = 0;
  for (const Task& task : tasks) {
    std::vector<double> d;
    for (const Demonstration& demo : task.demonstrations)
      if (demo.time_s.size() >= 2) d.push_back(demo.time_s(demo.time_s.size() - 1) - demo.time_s(0));
    if (d.empty()) continue;
    std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
    const double median = d[d.size() / 2];
    if (median >= plausible_min_duration_s && median <= plausible_max_duration_s) continue;
    std::fprintf(stderr,
                 "%s: warning: the demonstrations of task '%s' last %g s (median); the 't' column is read in seconds%s\n",
                 tool, task.name.c_str(), median,
                 median > plausible_max_duration_s ? ": is it in milliseconds?" : ": is it in another unit?");
    ++warned;
  }
  return warned;
}

}  // namespace prescient::cli
