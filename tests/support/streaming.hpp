// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Three synthetic tasks and a motion streamed through a delayed channel into a
/// predictor, tick by tick: the tests that compare whole runs share them.
#pragma once

#include <prescient/channel/delayed_channel.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/learn.hpp>

#include "synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace prescient::test {

/// Shapes 0, 1 and 2 of shape_demos() (4 signals, 5 demonstrations of 2–3 s each), learned.
template <typename Scalar = double>
TaskSet<Scalar> three_shape_tasks() {
  std::vector<ProMP<Scalar>> models;
  for (int k = 0; k < 3; ++k) models.push_back(learn_promp<Scalar>(shape_demos(k, 5, 40 + k, 2.0, 3.0, 4)));
  return TaskSet<Scalar>(std::move(models), {"a", "b", "c"});
}

/// The operator's 2.5 s performance of `shape` (4 signals, 100 Hz) that stream_motion() sends.
inline Demonstration performance(int shape) { return shape_demos(shape, 1, 999, 2.5, 2.5, 4)[0]; }

/// The sample the operator sends at tick k: the performance, held at its end.
template <typename Scalar = double>
Eigen::Matrix<Scalar, Eigen::Dynamic, 1> operator_sample(const Demonstration& demo, long k) {
  return demo.values.row(std::min<Eigen::Index>(k, demo.samples() - 1)).transpose().template cast<Scalar>();
}

template <typename Scalar>
struct StreamedRun {
  std::vector<Eigen::Matrix<Scalar, Eigen::Dynamic, 1>> references;  ///< every tick's
  long predicting = 0;  ///< ticks that returned ok
  long invalid = 0;     ///< ticks that returned invalid_input
  long sent = 0;        ///< packets the channel took
  long rejected = 0;    ///< packets the receiver rejected
};

/// Streams performance(shape) at 100 Hz for twice its length through a DelayedChannel(`model`,
/// `seed`) into a new default predictor of `tasks`, every time from `origin_s` on; each packet
/// is received at its arrival time.
template <typename Scalar = double>
StreamedRun<Scalar> stream_motion(const TaskSet<Scalar>& tasks, int shape, const DelayModel& model, std::uint64_t seed,
                                  double origin_s = 0.0) {
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;
  const Demonstration demo = performance(shape);
  PrescientPredictor<Scalar> predictor(tasks);
  DelayedChannel<Scalar> channel(model, seed, 1024, 4);
  StreamedRun<Scalar> r;
  Vector reference = Vector::Zero(4);
  for (long k = 0; k < 2 * demo.samples(); ++k) {
    const Scalar now = Scalar(origin_s + 0.01 * double(k));
    r.sent += channel.send(now, operator_sample<Scalar>(demo, k)) == Status::ok;
    channel.receive(now, [&](const Packet<Scalar>& p) { static_cast<void>(predictor.receive(p, p.arrival_time_s)); });
    const Status st = predictor.tick(now, reference);
    r.predicting += st == Status::ok;
    r.invalid += st == Status::invalid_input;
    r.references.push_back(reference);
  }
  r.rejected = predictor.receiver().rejected();
  return r;
}

/// Ticks whose references differ in any bit.
template <typename V>
long differing_ticks(const std::vector<V>& a, const std::vector<V>& b) {
  long n = 0;
  for (std::size_t k = 0; k < std::min(a.size(), b.size()); ++k) n += a[k] != b[k];
  return n + long(std::max(a.size(), b.size()) - std::min(a.size(), b.size()));
}

/// RMS over ticks of the references' norm, and of their difference.
template <typename V>
double rms(const std::vector<V>& a) {
  double s = 0;
  for (const V& v : a) s += double(v.squaredNorm());
  return std::sqrt(s / double(a.size()));
}
template <typename V>
double rms_difference(const std::vector<V>& a, const std::vector<V>& b) {
  double s = 0;
  for (std::size_t k = 0; k < a.size(); ++k) s += double((a[k] - b[k]).squaredNorm());
  return std::sqrt(s / double(a.size()));
}

}  // namespace prescient::test
