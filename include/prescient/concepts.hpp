// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The C++20 concepts the pipeline's components model.
///
/// Each concept states its semantic requirements in its doc block; the syntactic part is checked
/// by the compiler. Hot-path operations are required `noexcept`, so a model cannot silently
/// break the real-time contract. Every model header ends with a static_assert of its concept.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <concepts>

namespace prescient {

namespace detail {
/// A prvalue of type T for unevaluated noexcept checks (like std::declval, but a prvalue, so it
/// initialises a by-value parameter by guaranteed elision: only the callee's own exception
/// specification is tested, not the non-noexcept copy constructor of Eigen::Ref).
template <typename T>
T prvalue() noexcept;
}  // namespace detail

/// A set of m basis functions on the phase z ∈ [0, 1].
///
/// Semantics: `evaluate(z, out)` writes the m values φ(z) into `out` without allocating; phases
/// outside [0, 1] are clamped; the values are finite for any input, including NaN.
template <typename B>
concept PhaseBasis = requires(const B& b, typename B::Scalar z) {
  typename B::Scalar;
  typename B::Vector;
  { b.size() } noexcept -> std::convertible_to<Eigen::Index>;
  { b.evaluate(z, detail::prvalue<Eigen::Ref<typename B::Vector>>()) } noexcept;
};

/// A distribution over trajectories of N signals that is conditioned on streamed observations
/// and queried at phases: the real-time face of a ProMP.
///
/// Semantics: `reset()` returns to the prior; `observe(z, y)` folds in a sample of all N signals
/// at phase z and returns invalid_input, leaving the state unchanged, on bad sizes or non-finite
/// values; `mean_at` / `variance_at` write the posterior mean / variance of the N signals at a
/// phase. None of them allocates; observing then predicting is order-independent in the sense
/// that folding the same samples in any order gives the same posterior.
template <typename P>
concept TrajectoryPredictor = requires(P& p, const P& cp, typename P::Scalar z,
                                       const Eigen::Ref<const typename P::Vector>& y) {
  typename P::Scalar;
  typename P::Vector;
  { cp.signals() } noexcept -> std::convertible_to<Eigen::Index>;
  { p.reset() } noexcept;
  { p.observe(z, y) } noexcept -> std::same_as<Status>;
  { cp.mean_at(z, detail::prvalue<Eigen::Ref<typename P::Vector>>()) } noexcept -> std::same_as<Status>;
  { cp.variance_at(z, detail::prvalue<Eigen::Ref<typename P::Vector>>()) } noexcept -> std::same_as<Status>;
};

}  // namespace prescient
