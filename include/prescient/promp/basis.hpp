// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Normalised Gaussian radial basis on the phase z ∈ [0, 1] (Eq. (5)).
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

namespace prescient {

/// Normalised Gaussian basis functions on the phase z ∈ [0, 1], Eq. (5).
///
/// Width convention (the only one used in this library): with m functions the centres are
/// c_j = j / (m − 1), j = 0 … m − 1, and
///
///     b_j(z) = exp(−(z − c_j)² / (2 h²)),   φ_j(z) = b_j(z) / Σ_k b_k(z),
///
/// where h is the standard deviation of each Gaussian in phase units. The default is
/// h = 1 / (m − 1), one centre spacing. Eq. (5) of the paper prints the exponent without a
/// width; this class makes it explicit. Conversions: a "variance" v used as exp(−d²/(2v)) is
/// h = √v; a bandwidth b used as exp(−d²/b) is h = √(b/2).
///
/// Phases outside [0, 1] are clamped, so the basis holds the boundary value.
/// @tparam Size number of functions m, or Eigen::Dynamic.
template <typename Scalar_ = double, int Size = Eigen::Dynamic>
class NormalisedGaussianBasis {
 public:
  using Scalar = Scalar_;
  using Vector = Eigen::Matrix<Scalar, Size, 1>;
  static constexpr int size_at_compile_time = Size;

  /// The default width h = 1 / (m − 1).
  [[nodiscard]] static Scalar default_width(Eigen::Index size) { return Scalar(1) / Scalar(size - 1); }

  /// @param size  number of functions m ≥ 2 (must equal Size when Size is fixed).
  /// @param width Gaussian standard deviation h in phase units, h > 0; ≤ 0 selects the default.
  explicit NormalisedGaussianBasis(Eigen::Index size = (Size == Eigen::Dynamic ? 20 : Size), Scalar width = Scalar(0))
      : size_(size) {
    if (size < 2)
      throw Error("NormalisedGaussianBasis: need at least 2 basis functions, got " + std::to_string(size));
    if (Size != Eigen::Dynamic && size != Size)
      throw Error("NormalisedGaussianBasis: size " + std::to_string(size) + " differs from the compile-time size " +
                  std::to_string(Size));
    if (!std::isfinite(width)) throw Error("NormalisedGaussianBasis: width is not finite");
    width_ = width > Scalar(0) ? width : default_width(size);
    inv_two_h2_ = Scalar(1) / (Scalar(2) * width_ * width_);
  }

  /// Number of functions m.
  [[nodiscard]] Eigen::Index size() const noexcept { return size_; }
  /// Gaussian standard deviation h in phase units.
  [[nodiscard]] Scalar width() const noexcept { return width_; }
  /// Centre of function j, j / (m − 1).
  [[nodiscard]] Scalar center(Eigen::Index j) const noexcept { return Scalar(j) / Scalar(size_ - 1); }

  /// Writes φ(z) (m values, summing to one) into `out`. z is clamped to [0, 1]; NaN gives the
  /// value at z = 0. Allocation-free.
  void evaluate(Scalar z, Eigen::Ref<Vector> out) const noexcept {
    PRESCIENT_ASSERT(out.size() == size_, "basis output has the wrong size");
    z = std::isnan(z) ? Scalar(0) : std::clamp(z, Scalar(0), Scalar(1));
    // Subtract the exponent of the nearest centre so that the largest term is exp(0) = 1 and
    // nothing underflows to an all-zero vector, however narrow the width.
    const Scalar step = Scalar(size_ - 1);
    const Scalar nearest = std::round(z * step) / step;
    const Scalar d0 = (z - nearest) * (z - nearest);
    Scalar sum = Scalar(0);
    for (Eigen::Index j = 0; j < size_; ++j) {
      const Scalar d = z - center(j);
      const Scalar b = std::exp(-(d * d - d0) * inv_two_h2_);
      out(j) = b;
      sum += b;
    }
    out /= sum;
  }

  /// Writes φ(z) into `out` and its derivative dφ/dz into `slope`, for z in [0, 1] (clamped as
  /// evaluate() does). With b_j the Gaussians and φ_j = b_j / Σ b_k,
  /// dφ_j/dz = φ_j (Σ_k φ_k (z − c_k) − (z − c_j)) / h². Allocation-free.
  void evaluate_with_slope(Scalar z, Eigen::Ref<Vector> out, Eigen::Ref<Vector> slope) const noexcept {
    PRESCIENT_ASSERT(slope.size() == size_, "basis slope output has the wrong size");
    evaluate(z, out);
    z = std::isnan(z) ? Scalar(0) : std::clamp(z, Scalar(0), Scalar(1));
    Scalar mean_offset = Scalar(0);
    for (Eigen::Index j = 0; j < size_; ++j) mean_offset += out(j) * (z - center(j));
    const Scalar two = Scalar(2) * inv_two_h2_;  // 1 / h²
    for (Eigen::Index j = 0; j < size_; ++j) slope(j) = out(j) * (mean_offset - (z - center(j))) * two;
  }

  /// Returns φ(z) by value (allocates for dynamic sizes; for the setup path and tests).
  [[nodiscard]] Vector operator()(Scalar z) const {
    Vector v(size_);
    evaluate(z, v);
    return v;
  }

  friend bool operator==(const NormalisedGaussianBasis& a, const NormalisedGaussianBasis& b) noexcept {
    return a.size_ == b.size_ && a.width_ == b.width_;
  }

 private:
  Eigen::Index size_;
  Scalar width_{};
  Scalar inv_two_h2_{};
};

}  // namespace prescient

static_assert(prescient::PhaseBasis<prescient::NormalisedGaussianBasis<double>>);
static_assert(prescient::PhaseBasis<prescient::NormalisedGaussianBasis<double, 20>>);
