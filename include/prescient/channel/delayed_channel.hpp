// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Time-stamped packets, a stochastic delayed channel (loss, reordering, duplicates) and the
/// receiver side: ordering, forward-delay measurement (Eq. (15)) and backward-delay estimates.
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

namespace prescient {

/// One command sample sent by the operator side.
template <typename Scalar = double>
struct Packet {
  std::uint64_t sequence = 0;  ///< Increasing send order (duplicates share it).
  Scalar send_time_s = 0;      ///< Operator clock at sending (the time stamp of Eq. (15)).
  Scalar arrival_time_s = 0;   ///< Receiver clock at arrival (set by the channel).
  Eigen::Matrix<Scalar, Eigen::Dynamic, 1> values;
};

/// Forward-delay model of the paper ("Hardware and communication setup"): τ_f ~ N(mean, σ)
/// with jitter = 2/5 · mean = 3σ, truncated at `min_delay_s`, plus optional loss and duplicates.
struct DelayModel {
  double mean_s = 0.75;
  double sigma_s = 0.1;          ///< Default: jitter 0.3 s = 3σ for the 0.75 s mean.
  double min_delay_s = 0.0;      ///< Delays are never below this (a network cannot be faster).
  double loss_probability = 0.0;
  double duplicate_probability = 0.0;

  /// The paper's convention for a mean delay: σ = jitter / 3 with jitter = 2/5 · mean.
  [[nodiscard]] static DelayModel paper(double mean_s) { return DelayModel{mean_s, 0.4 * mean_s / 3.0}; }
  /// A mean and an explicit jitter (= 3σ).
  [[nodiscard]] static DelayModel with_jitter(double mean_s, double jitter_s) { return DelayModel{mean_s, jitter_s / 3.0}; }

  /// Throws Error on negative, non-finite or absurd settings (a delay above one hour).
  void validate() const {
    const auto bad = [](double v) { return !std::isfinite(v) || v < 0; };
    if (bad(mean_s) || bad(sigma_s) || bad(min_delay_s))
      throw Error("DelayModel: delays must be finite and >= 0 (mean " + std::to_string(mean_s) + " s, sigma " +
                  std::to_string(sigma_s) + " s)");
    if (mean_s > 3600 || sigma_s > 3600) throw Error("DelayModel: a delay above one hour is not a teleoperation channel");
    if (!(loss_probability >= 0 && loss_probability < 1) || !(duplicate_probability >= 0 && duplicate_probability < 1))
      throw Error("DelayModel: loss and duplicate probabilities must be in [0, 1)");
  }
};

/// A simulated delayed network: packets are sent with a time stamp and delivered after a
/// random forward delay, so they may arrive out of order, twice, or never.
///
/// Preallocated: `reserve(capacity, signals)` sizes the in-flight buffer; send() and receive()
/// never allocate afterwards (send() returns capacity_exceeded when full).
template <typename Scalar = double>
class DelayedChannel {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using PacketType = Packet<Scalar>;

  DelayedChannel(DelayModel model, std::uint64_t seed, std::size_t capacity, Eigen::Index signals)
      : model_(model), rng_(seed) {
    model_.validate();
    if (signals < 1 || capacity < 1) throw Error("DelayedChannel: need at least one signal and a capacity >= 1");
    flight_.resize(capacity);
    for (auto& p : flight_) p.values.resize(signals);
    used_.assign(capacity, false);
  }

  /// Sends a sample stamped `send_time_s`. Returns capacity_exceeded if too many are in flight.
  [[nodiscard]] Status send(Scalar send_time_s, const Eigen::Ref<const Vector>& values) noexcept {
    if (values.size() != flight_.front().values.size() || !std::isfinite(send_time_s)) return Status::invalid_input;
    const std::uint64_t seq = next_sequence_++;
    if (uniform_(rng_) < model_.loss_probability) return Status::ok;  // lost
    const int copies = uniform_(rng_) < model_.duplicate_probability ? 2 : 1;
    for (int c = 0; c < copies; ++c) {
      const std::size_t slot = free_slot();
      if (slot == flight_.size()) return Status::capacity_exceeded;
      Scalar delay = Scalar(model_.mean_s + model_.sigma_s * normal_(rng_));
      delay = std::max(delay, Scalar(model_.min_delay_s));
      auto& p = flight_[slot];
      p.sequence = seq;
      p.send_time_s = send_time_s;
      p.arrival_time_s = send_time_s + delay;
      p.values = values;
      used_[slot] = true;
    }
    return Status::ok;
  }

  /// Calls `on_packet(const Packet&)` for every packet that has arrived by `now_s`, in arrival
  /// order, and removes it from the channel. Allocation-free.
  template <typename F>
  void receive(Scalar now_s, F&& on_packet) noexcept {
    for (;;) {
      std::size_t best = flight_.size();
      for (std::size_t i = 0; i < flight_.size(); ++i)
        if (used_[i] && flight_[i].arrival_time_s <= now_s &&
            (best == flight_.size() || flight_[i].arrival_time_s < flight_[best].arrival_time_s))
          best = i;
      if (best == flight_.size()) return;
      used_[best] = false;
      on_packet(static_cast<const Packet<Scalar>&>(flight_[best]));
    }
  }

  [[nodiscard]] std::size_t in_flight() const noexcept { return std::size_t(std::count(used_.begin(), used_.end(), true)); }
  [[nodiscard]] const DelayModel& model() const noexcept { return model_; }

 private:
  std::size_t free_slot() const noexcept {
    for (std::size_t i = 0; i < used_.size(); ++i)
      if (!used_[i]) return i;
    return used_.size();
  }

  DelayModel model_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  std::vector<Packet<Scalar>> flight_;
  std::vector<bool> used_;
  std::uint64_t next_sequence_ = 0;
};

/// Backward-delay estimator of the paper: τ̂_b = mean of the measured forward delays.
struct MeanDelayEstimator {
  double sum_s = 0;
  long count = 0;
  void reset() noexcept { sum_s = 0, count = 0; }
  void add(double measured_forward_s) noexcept { sum_s += measured_forward_s, ++count; }
  [[nodiscard]] double estimate_s() const noexcept { return count ? sum_s / double(count) : 0.0; }
};

/// Time-varying backward-delay estimator: an exponentially weighted mean of the measured delays
/// with outlier clipping at `clip_sigmas` standard deviations (so one very late packet does not
/// move the estimate). `time_constant_samples` sets the forgetting.
struct EwmaDelayEstimator {
  double time_constant_samples = 100;
  double clip_sigmas = 3;
  double mean_s = 0, var_s2 = 0;
  long count = 0;
  void reset() noexcept { mean_s = 0, var_s2 = 0, count = 0; }
  void add(double d) noexcept {
    if (count == 0) {
      mean_s = d, var_s2 = 0, count = 1;
      return;
    }
    const double a = 1.0 / std::min<double>(double(count + 1), time_constant_samples);
    const double sd = std::sqrt(var_s2);
    if (count > 10 && sd > 0) d = std::clamp(d, mean_s - clip_sigmas * sd, mean_s + clip_sigmas * sd);
    const double e = d - mean_s;
    mean_s += a * e;
    var_s2 = (1 - a) * (var_s2 + a * e * e);
    ++count;
  }
  [[nodiscard]] double estimate_s() const noexcept { return mean_s; }
};

/// The predictor's default τ̂_b: the paper's mean of the measured forward delays, or the
/// time-varying EWMA estimate (PredictorSettings::paper_backward_delay chooses at construction).
/// Both are kept, so that the choice costs nothing per packet.
struct BackwardDelayEstimator {
  bool paper = true;  ///< true: MeanDelayEstimator; false: EwmaDelayEstimator.
  MeanDelayEstimator mean;
  EwmaDelayEstimator recent;
  void reset() noexcept { mean.reset(), recent.reset(); }
  void add(double measured_forward_s) noexcept { mean.add(measured_forward_s), recent.add(measured_forward_s); }
  [[nodiscard]] double estimate_s() const noexcept { return paper ? mean.estimate_s() : recent.estimate_s(); }
};

/// Clock-offset estimate for unsynchronised clocks from request/response time stamps (the NTP
/// formula, keeping the exchange with the smallest round trip): offset = receiver − sender clock.
struct ClockOffsetEstimator {
  double best_round_trip_s = std::numeric_limits<double>::infinity();
  double offset_s = 0;
  /// t1: request sent (sender clock), t2: request received (receiver clock), t3: response sent
  /// (receiver clock), t4: response received (sender clock).
  void add_exchange(double t1, double t2, double t3, double t4) noexcept {
    const double rtt = (t4 - t1) - (t3 - t2);
    if (!(rtt >= 0) || !std::isfinite(rtt)) return;
    if (rtt < best_round_trip_s) {
      best_round_trip_s = rtt;
      offset_s = ((t2 - t1) + (t3 - t4)) / 2;
    }
  }
};

/// Clock offset and drift for unsynchronised clocks that also run at different rates (crystal
/// tolerances of tens of ppm: 50 ppm is 3 ms a minute, which ClockOffsetEstimator's single
/// best exchange does not follow). Keeps the last `Capacity` request/response exchanges, time
/// stamped as ClockOffsetEstimator's. Each gives the NTP offset at its midpoint (t1 + t4) / 2 on
/// the sender clock. offset_at(t) is the weighted least-squares line through them, drift() its
/// slope, with exchange i weighted by
///
///     exp(−(rtt_i − r₀) / s),   s = min(r½ − r₀, 2 (r¼ − r₀)),
///
/// r₀ the smallest round trip kept, r½ the median and r¼ the lower quartile. Queueing that
/// inflates a round trip also skews its offset, so the exchanges near the smallest round trip
/// count most. When every round trip is about the same (Gaussian jitter, no queue to speak of),
/// the weights are near each other and the line averages the jitter out, which the single best
/// exchange cannot: for two independent Gaussian delays the sum and the difference are
/// independent, so a small round trip says nothing of the offset's error. The quartile keeps the
/// scale narrow when more than half of the exchanges are delayed far more than the rest. Before
/// `min_exchanges` are kept, the offset is that of the best exchange, a constant that lags a
/// drifting clock (a line through a few noisy offsets extrapolates their noise). An exchange with
/// a negative or non-finite round trip is ignored. Like the NTP formula it cannot see an
/// asymmetric route: half the difference of the one-way delays stays in the offset. Fixed size,
/// allocation-free; each exchange costs O(Capacity).
template <std::size_t Capacity = 256>
class DriftingClockOffsetEstimator {
  static_assert(Capacity >= 16, "DriftingClockOffsetEstimator: keep at least 16 exchanges");

 public:
  /// Exchanges the line needs; before, the best exchange's offset.
  static constexpr std::size_t min_exchanges = Capacity / 4;

  void reset() noexcept { count_ = next_ = 0, intercept_ = slope_ = centre_ = 0; }

  /// t1: request sent (sender clock), t2: request received (receiver clock), t3: response sent
  /// (receiver clock), t4: response received (sender clock).
  void add_exchange(double t1, double t2, double t3, double t4) noexcept {
    const double rtt = (t4 - t1) - (t3 - t2), offset = ((t2 - t1) + (t3 - t4)) / 2, at = (t1 + t4) / 2;
    if (!(rtt >= 0) || !std::isfinite(rtt) || !std::isfinite(offset) || !std::isfinite(at)) return;
    kept_[next_] = {at, offset, rtt};
    next_ = (next_ + 1) % Capacity;
    count_ = std::min(count_ + 1, Capacity);
    fit();
  }

  /// Receiver − sender clock at sender time `sender_time_s`; 0 before any exchange.
  [[nodiscard]] double offset_at(double sender_time_s) const noexcept {
    return intercept_ + slope_ * (sender_time_s - centre_);
  }
  /// The receiver clock's rate minus the sender's (s per s); 0 before min_exchanges.
  [[nodiscard]] double drift() const noexcept { return slope_; }
  /// Exchanges kept (at most Capacity).
  [[nodiscard]] std::size_t exchanges() const noexcept { return count_; }

 private:
  struct Exchange {
    double at = 0, offset = 0, rtt = 0;
  };
  void fit() noexcept {
    const Exchange* best = &kept_[0];
    for (std::size_t i = 1; i < count_; ++i)
      if (kept_[i].rtt < best->rtt) best = &kept_[i];
    if (count_ < min_exchanges) {  // too short a line: the best exchange's offset
      centre_ = best->at, intercept_ = best->offset, slope_ = 0;
      return;
    }
    double rtt[Capacity];
    for (std::size_t i = 0; i < count_; ++i) rtt[i] = kept_[i].rtt;
    std::nth_element(rtt, rtt + count_ / 2, rtt + count_);
    const double smallest = best->rtt, median = rtt[count_ / 2];
    std::nth_element(rtt, rtt + count_ / 4, rtt + count_ / 2);  // the lower quartile, among the lower half
    const double scale = std::min(median - smallest, 2 * (rtt[count_ / 4] - smallest));
    double* const weight = rtt;  // the round trips' order is no longer needed
    double w_sum = 0, at_sum = 0, offset_sum = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const Exchange& e = kept_[i];
      const double w = scale > 0 ? std::exp(-(e.rtt - smallest) / scale) : (e.rtt == smallest ? 1.0 : 0.0);
      weight[i] = w, w_sum += w, at_sum += w * e.at, offset_sum += w * e.offset;
    }
    centre_ = at_sum / w_sum, intercept_ = offset_sum / w_sum;
    double sxx = 0, sxy = 0;
    for (std::size_t i = 0; i < count_; ++i) {
      const double dx = kept_[i].at - centre_;
      sxx += weight[i] * dx * dx, sxy += weight[i] * dx * (kept_[i].offset - intercept_);
    }
    slope_ = sxx > 0 ? sxy / sxx : 0.0;
  }

  Exchange kept_[Capacity];
  std::size_t count_ = 0, next_ = 0;
  double intercept_ = 0, slope_ = 0, centre_ = 0;
};

/// Receiver side of the channel: keeps the newest sample (by send order), drops duplicates
/// (any packet whose sequence number was seen among the last `window` ones), flags stale packets
/// that arrive after a newer one, measures τ_f = t_robot − t_human (Eq. (15)) and counts losses
/// from sequence gaps. It keeps no estimate of τ̂_b: a DelayEstimator does (the predictor's
/// PredictorParts::BackwardDelay), fed now − send time of every packet whose verdict is newest or
/// stale.
///
/// A sender that restarts numbers its packets from the start again while its clock goes on. A
/// packet numbered below the newest but sent after it is taken as such a restart (restarts()
/// counts them): it becomes the newest, the duplicate window starts afresh, and packets of the
/// earlier numbering still in flight (numbered above the restart's packet, sent before it) are
/// stale; one numbered at or below it cannot be told from a late packet of the new numbering,
/// which is stale too (or a duplicate), but counts in lost() as the new numbering's. Without this
/// every packet after a restart would be stale, and the newest sample would stay the last one
/// before it. Losses are counted per numbering, from the lowest sequence number received.
///
/// A value outside the receiver's bounds is rejected like a non-finite one. The bounds are
/// ± largest_value() unless set_bounds() narrows them (a joint's limits, a workspace): a glitch
/// of 10¹⁵⁰ in one packet is finite, but it would overflow the conditioning's squares.
///
/// Not a buffer of every packet: the caller decides what to keep (the predictor stores the
/// observations it conditions on). Allocation-free after construction.
template <typename Scalar = double>
class PacketReceiver {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using PacketType = Packet<Scalar>;

  /// What receive() did with a packet.
  enum class Verdict { newest, stale, duplicate, rejected };

  explicit PacketReceiver(Eigen::Index signals, double max_delay_s = 30.0, std::size_t window = 4096)
      : newest_(signals), max_delay_s_(max_delay_s), seen_(std::max<std::size_t>(window, 1), ~std::uint64_t(0)) {
    if (signals < 1) throw Error("PacketReceiver: need at least one signal");
    if (!(max_delay_s > 0) || !std::isfinite(max_delay_s)) throw Error("PacketReceiver: max_delay_s must be > 0");
    newest_.setZero();
    lower_ = Vector::Constant(signals, -largest_value());
    upper_ = Vector::Constant(signals, largest_value());
  }

  /// The largest magnitude a value may have: prescient::largest_value<Scalar>() (5.6 · 10¹⁰² for
  /// double), the bound learn_promp() puts on demonstrations.
  [[nodiscard]] static Scalar largest_value() noexcept { return prescient::largest_value<Scalar>(); }

  /// The coarsest spacing of representable times accepted, in seconds.
  static constexpr double max_time_step_s = 1e-3;
  /// Whether Scalar resolves max_time_step_s around time `t_s`: |t| · ε ≤ 1 ms, so up to
  /// 8 389 s in float and 4.5 · 10¹² s in double. Beyond that the stamps of successive packets
  /// round together (float at a Unix time: to 128 s), and the receiver rejects them.
  [[nodiscard]] static bool resolvable(Scalar t_s) noexcept {
    return std::abs(double(t_s)) * double(std::numeric_limits<Scalar>::epsilon()) <= max_time_step_s;
  }

  /// Packets with a value outside [lower, upper] (per signal) are rejected from now on; the
  /// bounds are clipped to ± largest_value(), so infinite ones mean no bound but that. Wrong
  /// sizes, NaN or lower > upper: invalid_input, bounds unchanged. reset() keeps them.
  [[nodiscard]] Status set_bounds(const Eigen::Ref<const Vector>& lower, const Eigen::Ref<const Vector>& upper) noexcept {
    if (lower.size() != newest_.size() || upper.size() != newest_.size()) return Status::invalid_input;
    for (Eigen::Index i = 0; i < lower.size(); ++i)
      if (!(lower(i) <= upper(i))) return Status::invalid_input;  // NaN too
    lower_ = lower.cwiseMax(-largest_value());
    upper_ = upper.cwiseMin(largest_value());
    return Status::ok;
  }
  [[nodiscard]] const Vector& lower_bounds() const noexcept { return lower_; }
  [[nodiscard]] const Vector& upper_bounds() const noexcept { return upper_; }

  void reset() noexcept {
    has_newest_ = restarted_ = false;
    newest_.setZero();
    newest_sequence_ = lowest_sequence_ = restart_sequence_ = 0;
    received_ = stale_ = duplicates_ = rejected_ = restarts_ = 0;
    numbering_received_ = lost_before_ = 0;
    restart_time_s_ = 0;
    std::fill(seen_.begin(), seen_.end(), ~std::uint64_t(0));
  }

  /// Processes one packet that arrived at `now_s` (receiver clock). `clock_offset_s` is added to
  /// the send stamp when the clocks are not synchronised (receiver − sender). A packet with
  /// non-finite content or a value outside the bounds (set_bounds()), wrong size, an arrival
  /// before its send time, a delay above `max_delay_s` or a time that Scalar cannot resolve to
  /// 1 ms (resolvable(): float stamps past 8 389 s; count time from the session's start) is
  /// rejected (counted, never used).
  Verdict receive(const Packet<Scalar>& p, Scalar now_s, Scalar clock_offset_s = 0) noexcept {
    const Scalar sent = p.send_time_s + clock_offset_s;
    const Scalar delay = now_s - sent;
    bool good = p.values.size() == newest_.size() && std::isfinite(sent) && std::isfinite(now_s) &&
                resolvable(p.send_time_s) && resolvable(sent) && resolvable(now_s);
    for (Eigen::Index i = 0; good && i < p.values.size(); ++i) good = p.values(i) >= lower_(i) && p.values(i) <= upper_(i);
    if (!good || delay < Scalar(-1e-9) || delay > Scalar(max_delay_s_)) {
      ++rejected_;
      return Verdict::rejected;
    }
    // Numbered before the newest but sent after it: the sender restarted its numbering.
    if (has_newest_ && p.sequence < newest_sequence_ && sent > newest_time_s_) {
      lost_before_ += lost_in_numbering();
      std::fill(seen_.begin(), seen_.end(), ~std::uint64_t(0));
      numbering_received_ = 0;
      newest_sequence_ = lowest_sequence_ = restart_sequence_ = p.sequence;
      restarted_ = true;
      restart_time_s_ = sent;
      ++restarts_;
    }
    // Numbered after the restart's packet but sent before it: the earlier numbering, still in flight.
    const bool earlier_numbering = restarted_ && sent < restart_time_s_ && p.sequence > restart_sequence_;
    std::uint64_t& slot = seen_[std::size_t(p.sequence % seen_.size())];
    if (slot == p.sequence && !earlier_numbering) {
      ++duplicates_;
      return Verdict::duplicate;
    }
    ++received_;
    if (earlier_numbering) {
      ++stale_;
      return Verdict::stale;
    }
    slot = p.sequence;
    ++numbering_received_;
    if (!has_newest_ || p.sequence < lowest_sequence_) lowest_sequence_ = p.sequence;
    if (has_newest_ && p.sequence < newest_sequence_) {
      ++stale_;
      return Verdict::stale;
    }
    has_newest_ = true;
    newest_sequence_ = p.sequence;
    newest_time_s_ = sent;
    newest_delay_s_ = delay;
    newest_ = p.values;
    return Verdict::newest;
  }

  [[nodiscard]] bool has_sample() const noexcept { return has_newest_; }
  /// The newest sample by send order: y(t − τ_f(t)); zeros before the first one (has_sample()
  /// false, also after reset()).
  [[nodiscard]] const Vector& newest() const noexcept { return newest_; }
  /// Its send time on the receiver clock, t − τ_f(t).
  [[nodiscard]] Scalar newest_send_time_s() const noexcept { return newest_time_s_; }
  /// τ_f(t) of the newest sample, Eq. (15).
  [[nodiscard]] Scalar newest_delay_s() const noexcept { return newest_delay_s_; }
  [[nodiscard]] long received() const noexcept { return received_; }
  [[nodiscard]] long stale() const noexcept { return stale_; }
  [[nodiscard]] long duplicates() const noexcept { return duplicates_; }
  [[nodiscard]] long rejected() const noexcept { return rejected_; }
  /// Packets never seen: the sequence numbers from the lowest received to the newest minus
  /// those received, summed over the sender's numberings (restarts()).
  [[nodiscard]] long lost() const noexcept { return lost_before_ + lost_in_numbering(); }
  /// How many times the sender restarted its numbering (see the class comment).
  [[nodiscard]] long restarts() const noexcept { return restarts_; }

 private:
  Vector newest_, lower_, upper_;
  double max_delay_s_;
  std::vector<std::uint64_t> seen_;  // sequence numbers seen, by sequence modulo the window
  bool has_newest_ = false;
  [[nodiscard]] long lost_in_numbering() const noexcept {
    return has_newest_ ? std::max<long>(0, long(newest_sequence_ - lowest_sequence_) + 1 - numbering_received_) : 0;
  }

  std::uint64_t newest_sequence_ = 0, lowest_sequence_ = 0, restart_sequence_ = 0;
  Scalar newest_time_s_ = 0, newest_delay_s_ = 0, restart_time_s_ = 0;
  bool restarted_ = false;
  long received_ = 0, stale_ = 0, duplicates_ = 0, rejected_ = 0, restarts_ = 0;
  long numbering_received_ = 0, lost_before_ = 0;  // packets of the current numbering; losses of earlier ones
};

}  // namespace prescient

static_assert(prescient::DelayChannel<prescient::DelayedChannel<double>>);
static_assert(prescient::SampleReceiver<prescient::PacketReceiver<double>>);
static_assert(prescient::DelayEstimator<prescient::MeanDelayEstimator>);
static_assert(prescient::DelayEstimator<prescient::EwmaDelayEstimator>);
static_assert(prescient::DelayEstimator<prescient::BackwardDelayEstimator>);
