// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The stored samples of one motion, with their send times: the predictor's history.
#pragma once

#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <string>
#include <vector>

namespace prescient {

/// The samples of one motion in the order they were stored, with their send times. Samples are
/// stored as they arrive, so a reordered packet comes after newer ones; sort_by_time() gives the
/// send order without moving them. The capacity is fixed at construction: store() refuses a
/// sample once it is full. Everything but the constructor is noexcept and allocation-free.
template <typename Scalar = double>
class SampleHistory {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;

  /// Room for `capacity` ≥ 1 samples of `signals` ≥ 1 signals. Throws Error otherwise.
  SampleHistory(Eigen::Index signals, std::size_t capacity)
      : values_(signals > 0 ? signals : 0, Eigen::Index(capacity)),
        time_(Eigen::Index(capacity)),
        order_(capacity) {
    if (signals < 1 || capacity < 1)
      throw Error("SampleHistory: expected at least 1 signal and room for at least 1 sample, got " +
                  std::to_string(signals) + " signals and " + std::to_string(capacity) + " samples");
  }

  [[nodiscard]] Eigen::Index signals() const noexcept { return values_.rows(); }
  /// Samples stored.
  [[nodiscard]] Eigen::Index size() const noexcept { return size_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return std::size_t(time_.size()); }
  [[nodiscard]] bool full() const noexcept { return size_ >= time_.size(); }
  /// The send time of stored sample i (store order), 0 ≤ i < size().
  [[nodiscard]] Scalar time(Eigen::Index i) const noexcept { return time_(i); }
  /// The values of stored sample i (store order), 0 ≤ i < size().
  [[nodiscard]] auto values(Eigen::Index i) const noexcept { return values_.col(i); }
  /// The earliest and latest stored send times (0 when empty).
  [[nodiscard]] Scalar first_time() const noexcept { return first_; }
  [[nodiscard]] Scalar last_time() const noexcept { return last_; }
  /// The mean interval between the stored send times, (last − first) / (size − 1); `fallback`
  /// with fewer than 2 samples.
  [[nodiscard]] Scalar mean_interval(Scalar fallback) const noexcept {
    return size_ >= 2 ? (last_ - first_) / Scalar(size_ - 1) : fallback;
  }

  /// Feeds `observe(t − t0, values(i))` the stored samples i from `fed` on, in store order,
  /// skipping those sent before t0: at most `budget` samples fed per call, fewer once `more()`
  /// (asked before each sample) is false. `fed` ends past the last sample visited, so the next
  /// call goes on from there.
  template <typename Observe, typename More>
  void feed(Observe&& observe, Eigen::Index& fed, int budget, Scalar t0, More&& more) const noexcept {
    for (int n = 0; n < budget && fed < size_ && more(); ++fed) {
      const Scalar t = time_(fed) - t0;
      if (t < 0) continue;
      observe(t, values_.col(fed));
      ++n;
    }
  }

  /// Stores sample `y` (size signals()) sent at `t`; false, storing nothing, when full.
  bool store(Scalar t, const Eigen::Ref<const Vector>& y) noexcept {
    if (full()) return false;
    time_(size_) = t;
    values_.col(size_) = y;
    first_ = size_ == 0 ? t : std::min(first_, t);
    last_ = size_ == 0 ? t : std::max(last_, t);
    ++size_;
    return true;
  }

  /// Drops the samples sent before `t`, keeping the others in store order.
  void forget_before(Scalar t) noexcept {
    Eigen::Index kept = 0;
    for (Eigen::Index i = 0; i < size_; ++i) {
      if (time_(i) < t) continue;
      if (kept != i) {
        time_(kept) = time_(i);
        values_.col(kept) = values_.col(i);
      }
      first_ = kept == 0 ? time_(kept) : std::min(first_, time_(kept));
      last_ = kept == 0 ? time_(kept) : std::max(last_, time_(kept));
      ++kept;
    }
    size_ = kept;
  }

  /// Forgets every sample.
  void clear() noexcept { size_ = 0; }

  /// Sorts the indices of the stored samples by send time (stable: equal times keep their store
  /// order), for by_time().
  void sort_by_time() noexcept {
    for (Eigen::Index i = 0; i < size_; ++i) {  // insertion sort: the history is nearly sorted
      Eigen::Index j = i;
      while (j > 0 && time_(order_[std::size_t(j - 1)]) > time_(i)) {
        order_[std::size_t(j)] = order_[std::size_t(j - 1)];
        --j;
      }
      order_[std::size_t(j)] = i;
    }
  }
  /// The store index of the i-th sample in send order, as of the last sort_by_time().
  [[nodiscard]] Eigen::Index by_time(Eigen::Index i) const noexcept { return order_[std::size_t(i)]; }

 private:
  Matrix values_;
  Vector time_;
  std::vector<Eigen::Index> order_;
  Eigen::Index size_ = 0;
  Scalar first_ = 0, last_ = 0;
};

}  // namespace prescient
