// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief A bounded lock-free single-producer single-consumer queue that hands packets from a
/// network thread to the control thread.
#pragma once

#include <prescient/channel/delayed_channel.hpp>
#include <prescient/status.hpp>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace prescient {

/// Packets from one producer thread (the network side, which receives and decodes them) to one
/// consumer thread (the control loop, which feeds them to the predictor).
///
/// PrescientPredictor is not thread-safe: receive() and tick() must be called from one thread.
/// When packets arrive on another, the network thread push()es each one here, stamped with the
/// robot clock at its arrival, and the control thread drain()s the queue once per period before
/// its tick, passing that stamp as receive()'s `now_s`:
///
///     queue.drain([&](const Packet<double>& p) noexcept { static_cast<void>(predictor.receive(p, p.arrival_time_s)); });
///     status = predictor.tick(now_s, reference);
///
/// so that the measured forward delay (Eq. (15)) is the network's, not the network's plus the
/// wait in the queue.
///
/// Lock-free and wait-free on both sides: push() and drain() never block, never allocate (the
/// slots are sized at construction) and are noexcept. A full queue refuses the packet
/// (capacity_exceeded, counted in dropped()): the producer never waits for the control loop,
/// and the loss looks to the predictor like a network loss. Values are copied into the slot, so
/// the caller's buffer may be reused at once. push() checks only the size, which a slot must
/// match; the predictor's receiver rejects non-finite or out-of-range content and absurd delays.
///
/// One producer and one consumer at a time; which threads they are may change only with a
/// synchronisation in between (a thread join, a mutex).
template <typename Scalar = double>
class PacketQueue {
 public:
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  using PacketType = Packet<Scalar>;

  /// The largest capacity accepted (packets): more than an hour of packets at 1 kHz.
  static constexpr std::size_t max_capacity = std::size_t(1) << 22;

  /// Room for `capacity` packets of `signals` values each, all allocated here. At 100 Hz a
  /// capacity of 256 rides out a control loop stalled for 2.5 s.
  PacketQueue(std::size_t capacity, Eigen::Index signals) {
    if (signals < 1) throw Error("PacketQueue: need at least one signal, got " + std::to_string(signals));
    if (capacity < 1 || capacity > max_capacity)
      throw Error("PacketQueue: capacity must be in [1, " + std::to_string(max_capacity) + "] packets, got " +
                  std::to_string(capacity));
    slots_.resize(capacity);
    for (auto& s : slots_) s.values = Vector::Zero(signals);
  }

  PacketQueue(const PacketQueue&) = delete;
  PacketQueue& operator=(const PacketQueue&) = delete;

  /// Producer: enqueues a copy of `p` (its arrival_time_s should be the robot clock when it
  /// arrived). invalid_input if its size is not signals() (counted in rejected()),
  /// capacity_exceeded if the queue is full (counted in dropped()); the packet is then not
  /// queued, and the producer may drop it or try again.
  [[nodiscard]] Status push(const Packet<Scalar>& p) noexcept {
    return push(p.sequence, p.send_time_s, p.arrival_time_s, p.values);
  }

  /// Producer: the same from its parts, for a decoder that fills its own buffer.
  [[nodiscard]] Status push(std::uint64_t sequence, Scalar send_time_s, Scalar arrival_time_s,
                            const Eigen::Ref<const Vector>& values) noexcept {
    if (values.size() != signals()) {
      rejected_.fetch_add(1, std::memory_order_relaxed);
      return Status::invalid_input;
    }
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail - head_seen_ == slots_.size()) {
      head_seen_ = head_.load(std::memory_order_acquire);  // the consumer is done with these slots
      if (tail - head_seen_ == slots_.size()) {
        dropped_.fetch_add(1, std::memory_order_relaxed);
        return Status::capacity_exceeded;
      }
    }
    Packet<Scalar>& slot = slots_[tail % slots_.size()];
    slot.sequence = sequence;
    slot.send_time_s = send_time_s;
    slot.arrival_time_s = arrival_time_s;
    slot.values = values;  // same size: no allocation
    tail_.store(tail + 1, std::memory_order_release);  // publishes the slot
    return Status::ok;
  }

  /// Consumer: calls `on_packet(const Packet&)` for the packets queued when the call starts, at
  /// most `max_packets`, in push order, and frees each slot after its call. Returns how many it
  /// passed on. Packets pushed meanwhile wait for the next call, so one call's work is bounded.
  /// `on_packet` must not throw (this function is noexcept) nor call drain().
  template <typename F>
  std::size_t drain(F&& on_packet, std::size_t max_packets = std::numeric_limits<std::size_t>::max()) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    const std::size_t tail = tail_.load(std::memory_order_acquire);  // the slots up to it are written
    const std::size_t n = std::min(tail - head, max_packets);
    for (std::size_t i = 0; i < n; ++i) {
      on_packet(static_cast<const Packet<Scalar>&>(slots_[(head + i) % slots_.size()]));
      head_.store(head + i + 1, std::memory_order_release);  // the producer may reuse the slot
    }
    return n;
  }

  /// Packets queued (exact from either side when the other is idle, a snapshot otherwise).
  [[nodiscard]] std::size_t size() const noexcept {
    const std::size_t head = head_.load(std::memory_order_acquire);
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    return tail >= head ? tail - head : 0;
  }
  [[nodiscard]] std::size_t capacity() const noexcept { return slots_.size(); }
  [[nodiscard]] Eigen::Index signals() const noexcept { return slots_.front().values.size(); }
  /// push() calls refused because the queue was full (either thread may read it). A producer
  /// that tries the same packet again counts each refusal.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  /// Packets pushed with the wrong number of values (either thread may read it).
  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }

 private:
  // The two indices count every packet ever pushed / passed on (2⁶⁴ never wraps in practice);
  // each is written by one side only and on its own cache line, so the sides do not contend.
  std::vector<Packet<Scalar>> slots_;
  alignas(64) std::atomic<std::size_t> tail_{0};  // written by the producer
  std::size_t head_seen_ = 0;                     // the producer's last look at head_
  alignas(64) std::atomic<std::size_t> head_{0};  // written by the consumer
  alignas(64) std::atomic<std::uint64_t> dropped_{0};
  std::atomic<std::uint64_t> rejected_{0};
};

}  // namespace prescient
