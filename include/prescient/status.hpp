// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Library-wide status codes, the setup-path error type, the bound on signal values and the
/// debug assertion.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace prescient {

/// Result of a real-time (hot-path) call.
///
/// Sign convention: `ok` is zero, positive values are non-error states (the call did its job but
/// the caller should know something), negative values are errors (the component kept its last
/// valid output).
enum class Status : int {
  ok = 0,
  warming_up = 1,       ///< Not enough data yet (e.g. no observation, no motion onset).
  fallback = 2,         ///< A safe fallback was used (e.g. the delayed command).
  unknown_task = 3,     ///< Recognition found no task that explains the observations.
  saturated = 4,        ///< A value was clamped to its documented range.
  infeasible_relaxed = 5,  ///< Contradictory hard constraints: least-squares compromise returned.
  invalid_input = -1,      ///< NaN/Inf, wrong size, out-of-range index or time going backwards.
  numerical_failure = -2,  ///< A factorisation failed (matrix not positive definite).
  infeasible = -3,         ///< No solution satisfies the constraints.
  capacity_exceeded = -4,  ///< More data than the preallocated workspace holds.
  iteration_limit = -5,    ///< An iterative solver hit its iteration cap.
  not_initialised = -6,    ///< The component was not set up (reserve()/init() missing).
};

/// True for the negative (error) statuses.
[[nodiscard]] constexpr bool is_error(Status s) noexcept { return static_cast<int>(s) < 0; }

/// True for `ok` and the positive (non-error) statuses.
[[nodiscard]] constexpr bool is_success(Status s) noexcept { return !is_error(s); }

/// Human-readable name of a status, for logs and test messages.
[[nodiscard]] constexpr const char* to_string(Status s) noexcept {
  switch (s) {
    case Status::ok: return "ok";
    case Status::warming_up: return "warming_up";
    case Status::fallback: return "fallback";
    case Status::unknown_task: return "unknown_task";
    case Status::saturated: return "saturated";
    case Status::infeasible_relaxed: return "infeasible_relaxed";
    case Status::invalid_input: return "invalid_input";
    case Status::numerical_failure: return "numerical_failure";
    case Status::infeasible: return "infeasible";
    case Status::capacity_exceeded: return "capacity_exceeded";
    case Status::iteration_limit: return "iteration_limit";
    case Status::not_initialised: return "not_initialised";
  }
  return "unknown_status";
}

/// Error thrown on the setup path (constructors, learning, file loading).
///
/// The message says what went wrong, where (file:line for files) and what was expected.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The largest magnitude a signal value may have: the cube root of Scalar's largest (5.6 · 10¹⁰²
/// for double, 7 · 10¹² for float). The conditioning squares the values and multiplies them once
/// more, so a finite value beyond it can overflow to infinity. learn_promp() refuses
/// demonstrations beyond it and PacketReceiver rejects packets beyond it.
template <typename Scalar>
[[nodiscard]] inline Scalar largest_value() noexcept {
  return std::cbrt(std::numeric_limits<Scalar>::max());
}

namespace detail {
[[noreturn]] inline void assert_fail(const char* cond, const char* msg, const char* file, int line) noexcept {
  std::fprintf(stderr, "prescient: assertion `%s` failed at %s:%d: %s\n", cond, file, line, msg);
  std::abort();
}
}  // namespace detail

}  // namespace prescient

/// Programming-error check, compiled out with NDEBUG.
#ifdef NDEBUG
#define PRESCIENT_ASSERT(cond, msg) static_cast<void>(0)
#else
#define PRESCIENT_ASSERT(cond, msg) \
  ((cond) ? static_cast<void>(0) : ::prescient::detail::assert_fail(#cond, msg, __FILE__, __LINE__))
#endif
