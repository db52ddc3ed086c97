// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief The end-to-end prescient teleoperation demo on a kinematic iCub (the paper's Fig. 7 in
/// one process): a synthetic operator, retargeting, training demonstrations executed by the
/// whole-body controller, ProMPs, then teleoperation through a delayed network with the prescient
/// predictor, the controller tracking its references and the robot's state sent back delayed.
///
/// Usage: icub_prescient [--json] [--out DIR] [--trials N] [--delay S] [--jitter S] [--seed N]
///                       [--coupling per-signal|full] [--coupling-shrinkage L] [--train-demos N]
///                       [--timing likelihood|predictive|fit] [--continuation-weight B]
///                       [--velocity-horizon S] [--method prescient|paper] [--xsens DIR]
///                       [--ramp-scale F] [--jump-time S]
///   default: 10 unseen trials at 0.75 s ± 0.3 s, then 0.1, 0.25, 0.5, 1.0 s means (jitter 2/5
///   of the mean); CSV traces of the 0.75 s trials in DIR (default icub_prescient_out); one
///   ProMP per signal (docs/icub.md says why), or `full` for the library's coupled ProMPs, whose
///   cross-signal covariances --coupling-shrinkage scales by 1 − L; 6 training demonstrations of
///   each task, as in the paper's training set. After the task decision the duration is
///   re-estimated by the ProMP's marginal likelihood (PredictorSettings::grid_timing with
///   MarginalTimingSettings{}; the operator's durations vary by ± 1 s, docs/icub.md), with
///   `--timing predictive` by the library's default predictive score, or with `--timing fit` by
///   the fit to the prior mean alone. The demonstrations' continuation is off
///   (PredictorSettings::continuation_weight = 0; `--continuation-weight B` blends it in, the
///   library's default is 0.4): on this synthetic operator it raises the error (docs/promp.md,
///   where the causes ruled out are). Velocity matching is on, as in the library
///   (PredictorSettings::velocity_horizon_s = 0.25 s; `--velocity-horizon 0` turns it off). Ranges: 1 <= N trials <= 10000,
///   0 <= S <= 10 s, seed 0 to 10^6, 1 <= training demonstrations <= 100, 0 <= L, B <= 1;
///   anything else is an error. `--method paper` runs the paper's method in the same pipeline
///   (PaperPredictorParts, PredictorSettings::paper(); ProMPs without phase or amplitude
///   variability) and takes none of --timing, --continuation-weight, --velocity-horizon.
///   `--xsens DIR` replaces the synthetic operator by recordings of one task, a folder of CSVs of
///   Xsens MVN segment poses (`t,<Segment>_px,...`, such as
///   ../shared/data/promp-putasidebox/segment_poses): the first --train-demos recordings (in natural
///   order) are learned from, the others are the unseen trials (so --trials does not go with it).
///   Their hands, centre of mass, feet, pelvis and upper-body joint angles are retargeted
///   (MvnSegmentPoses, demo::RecordedOperator). `--ramp-scale F` multiplies the blending ramp's length (Eq. (20); default 1,
///   the paper's: one tick per mm of the initial gap, one per 0.1 degree), 0 < F <= 100.
///   `--jump-time S` turns on the predictor's jump absorption with the time constant S
///   (PredictorSettings::jump_time_constant_s; default 0, off), 0 <= S <= 10.
#include "../cli.hpp"
#include "operator.hpp"

#include "../../tests/support/allocation_counter.hpp"

#include <prescient/channel/delayed_channel.hpp>
#include <prescient/control/whole_body_controller.hpp>
#include <prescient/io/csv.hpp>
#include <prescient/pipeline/prescient_predictor.hpp>
#include <prescient/promp/learn.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

using namespace prescient;
using namespace prescient::icub_signals;
namespace fs = std::filesystem;

namespace {

using Signals = Eigen::Matrix<double, count, 1>;

struct Options {
  bool json = false;
  std::string out = "icub_prescient_out";
  int trials = 10;
  double delay = 0.75, jitter = -1;
  unsigned seed = 1;
  Coupling coupling = Coupling::per_signal;
  double shrinkage = 0;
  int train_demos = 6;
  /// The duration estimate after the decision: "likelihood", "predictive" or "fit".
  std::string timing = "likelihood";
  /// PredictorSettings::continuation_weight: 0 here, not the library's 0.4, which raises this
  /// operator's error (docs/promp.md).
  double continuation = 0;
  /// PredictorSettings::velocity_horizon_s, the library's default.
  double velocity_horizon = PredictorSettings{}.velocity_horizon_s;
  /// "prescient" (this library's method) or "paper" (PaperPredictorParts with
  /// PredictorSettings::paper(), ProMPs without phase or amplitude variability).
  std::string method = "prescient";
  bool prediction_options = false;  ///< --timing, --continuation-weight or --velocity-horizon given
  /// A folder of Xsens MVN segment-pose recordings of one task (--xsens): the first
  /// --train-demos are learned from, the others teleoperated. Empty: the synthetic operator.
  std::string xsens;
  bool trials_given = false;
  /// The blending ramp's length (Eq. (20)) × this: 1, the paper's, is one tick per mm of the
  /// initial gap for the Cartesian signals and one per 0.1 degree for the postural ones.
  double ramp_scale = 1;
  double jump_time = 0;  ///< PredictorSettings::jump_time_constant_s (--jump-time; 0: off).
};

/// One teleoperation run of one trial; what the operator sees vs what they command.
struct TrialResult {
  double hands_cm = 0, com_cm = 0, waist_cm = 0, joints_rad = 0;
  double hand_axis_cm[3] = {0, 0, 0};  // right hand x, y, z
  /// Hands error counted only while the operator still sees the initial posture (the first round
  /// trip of the motion): no robot reaction can be shown earlier, so no predictor can remove it.
  double hands_first_round_trip_cm = 0;
  /// The paper's Table 2 protocol: the reference the robot's controller gets vs what the operator
  /// commands at that tick (no backward delay, no tracking error).
  double ref_hands_cm = 0, ref_com_cm = 0, ref_waist_cm = 0, ref_joints_rad = 0;
  /// Its hands error counted only until the first command reaches the robot (the floor of that
  /// protocol).
  double ref_hands_first_delay_cm = 0;
  /// How smoothly the robot moves (finite differences at 100 Hz of what it executed): the larger
  /// hand's peak speed and acceleration, the largest joint acceleration, and the share of ticks
  /// with a joint at its velocity bound (and reversal_share). The same peaks of the reference its controller got,
  /// and of the operator's retargeted commands.
  double hands_peak_speed = 0, hands_peak_accel = 0, joints_peak_accel = 0, velocity_bound_share = 0;
  /// The share of joint-periods whose acceleration changes sign with more than 2 rad/s² on both
  /// sides: a joint oscillating every period counts in each one.
  double reversal_share = 0;
  double ref_hands_peak_speed = 0, ref_hands_peak_accel = 0;
  double command_hands_peak_speed = 0, command_hands_peak_accel = 0;
  /// When the predictor engaged, in seconds from the trial's start (−1: never, and always without
  /// the predictor): the first packet reached the robot, the reference first anticipated (soft
  /// anticipation or the decided task's prediction), the task was decided, and the ramp into the
  /// prediction ended.
  double first_packet_s = -1, anticipating_s = -1, decided_s = -1, predicting_s = -1;
  long qp_failures = 0, ticks = 0;
};

/// Peak speed [m/s] and acceleration [m/s^2] of the faster hand along a trace sampled every
/// `dt` seconds (first and second finite differences).
struct HandPeaks {
  double speed = 0, accel = 0;
};
HandPeaks hand_peaks(const std::vector<Signals>& v, double dt) {
  HandPeaks p;
  for (std::size_t k = 1; k < v.size(); ++k)
    for (const int h : {int(r_hand_x), int(l_hand_x)}) {
      p.speed = std::max(p.speed, (v[k].segment<3>(h) - v[k - 1].segment<3>(h)).norm() / dt);
      if (k + 1 < v.size())
        p.accel = std::max(p.accel, (v[k + 1].segment<3>(h) - 2 * v[k].segment<3>(h) + v[k - 1].segment<3>(h)).norm() / (dt * dt));
    }
  return p;
}

struct Timing {
  std::vector<double> us;  // per control tick: predictor + controller
};

/// The controller's tracking error per task over one demonstration (the paper's supplementary
/// figure of the teleoperation controller's tracking error): RMS over the ticks of each task's
/// error norm (WholeBodyController::tracking_error()), the largest sole displacement and the
/// smallest CoM margin to the support polygon.
struct TaskTracking {
  std::string task;
  int demo = 0;
  double right_hand_cm = 0, left_hand_cm = 0, com_cm = 0, waist_cm = 0, head_rad = 0, torso_rad = 0, arms_rad = 0;
  double feet_max_mm = 0, polygon_margin_min_cm = 1e30;
};

/// Executes a demonstration without delay through the controller and records the references it
/// executed (the retargeted commands: the same signals teleoperation streams later) and the
/// controller's tracking error per task.
template <typename Operator>
Demonstration record_training(const KinematicTree& model, const Operator& op, const std::string& task,
                              const std::string& label, long& qp_failures, TaskTracking& tracking) {
  WholeBodyController robot(model);
  robot.reset(icub::standing_posture());
  demo::IcubRetargeting rt(model);
  rt.start(op.at(0), robot);
  Demonstration d;
  d.source = label;
  for (const char* n : names()) d.names.push_back(n);
  const int ticks = int(op.duration_s() * 100) + 1;
  d.time_s.resize(ticks);
  d.values.resize(ticks, count);
  tracking.task = task;
  double sq[7] = {0, 0, 0, 0, 0, 0, 0};
  for (int k = 0; k < ticks; ++k) {
    const double t = 0.01 * k;
    const Signals command = rt.map(op.at(t));
    qp_failures += is_error(robot.step(command));
    d.time_s(k) = t;
    d.values.row(k) = command.transpose();
    const TrackingError e = robot.tracking_error();
    const double v[7] = {e.right_hand_m, e.left_hand_m, e.com_m, e.waist_m, e.head_rad, e.torso_rad, e.arms_rad};
    for (int i = 0; i < 7; ++i) sq[i] += v[i] * v[i];
    tracking.feet_max_mm = std::max(tracking.feet_max_mm, 1000 * e.feet_m);
    tracking.polygon_margin_min_cm = std::min(tracking.polygon_margin_min_cm, 100 * e.polygon_margin_m);
  }
  const auto rms = [&](int i) { return std::sqrt(sq[i] / double(ticks)); };
  tracking.right_hand_cm = 100 * rms(0);
  tracking.left_hand_cm = 100 * rms(1);
  tracking.com_cm = 100 * rms(2);
  tracking.waist_cm = 100 * rms(3);
  tracking.head_rad = rms(4);
  tracking.torso_rad = rms(5);
  tracking.arms_rad = rms(6);
  return d;
}

/// Median and quartiles (linear interpolation between order statistics) and the maximum.
struct Spread {
  double q1 = 0, median = 0, q3 = 0, max = 0;
};
Spread spread(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const auto at = [&](double f) {
    const double x = f * double(v.size() - 1);
    const std::size_t i = std::size_t(x);
    return i + 1 < v.size() ? v[i] + (x - double(i)) * (v[i + 1] - v[i]) : v[i];
  };
  return {at(0.25), at(0.5), at(0.75), v.back()};
}

/// teleoperate() with the predictor's parts: PredictorParts (this library's method) or
/// PaperPredictorParts (--method paper).
template <typename Parts, typename Operator>
TrialResult teleoperate_with(const KinematicTree& model, const TaskSet<double, 20>& tasks, const Operator& op,
                             const DelayModel& delay, std::uint64_t seed, Compensation mode, Timing& timing,
                             long& allocations, std::ofstream* trace, const Options& o) {
  WholeBodyController robot(model);
  robot.reset(icub::standing_posture());
  demo::IcubRetargeting rt(model);
  rt.start(op.at(0), robot);
  const bool paper = o.method == "paper";
  PredictorSettings ps = paper ? PredictorSettings::paper() : PredictorSettings{};
  ps.compensation = mode;
  ps.jump_time_constant_s = o.jump_time;
  if (!paper) {
    ps.grid_timing = o.timing != "fit";
    // The library's default grid score is the predictive one; this demo's default is the likelihood.
    ps.marginal_timing = o.timing == "predictive" ? MarginalTimingSettings::predictive() : MarginalTimingSettings{};
    ps.continuation_weight = o.continuation;  // this demo's default: 0 (docs/icub.md)
    ps.velocity_horizon_s = o.velocity_horizon;
  }
  ps.ticks_per_unit.resize(count);
  for (int s = 0; s < count; ++s)
    ps.ticks_per_unit(s) = o.ramp_scale * (cartesian(s) ? PolicyBlender<double>::cartesian_m : PolicyBlender<double>::postural_rad);
  PrescientPredictor<double, 20, Parts> predictor(tasks, ps);
  DelayedChannel<double> forward(delay, seed, 1024, count), backward(delay, seed + 7777, 1024, count);
  PacketReceiver<double> view(count);  // the operator's side of the backward channel (video)
  const long ticks = long((op.duration_s() + delay.mean_s * 2 + 1.0) * 100);
  std::vector<Signals> commands(static_cast<std::size_t>(ticks)), seen(static_cast<std::size_t>(ticks)),
      sent(static_cast<std::size_t>(ticks));
  std::vector<char> received(static_cast<std::size_t>(ticks), 0);  // a command has reached the robot
  std::vector<PredictorState> states(trace && mode != Compensation::none ? static_cast<std::size_t>(ticks) : 0);
  std::vector<Signals> executed(static_cast<std::size_t>(ticks));     // the robot's own signals
  Eigen::MatrixXd joints(model.joints(), ticks);                       // its joint angles
  Eigen::VectorXd reference = robot.current_signals(), y(count);
  const Signals initial = robot.current_signals();
  TrialResult r;
  timing.us.reserve(timing.us.size() + std::size_t(ticks));
  // The operator's side (motion capture + retargeting) runs outside the robot's control loop.
  for (long k = 0; k < ticks; ++k) commands[std::size_t(k)] = rt.map(op.at(std::min(0.01 * double(k), op.duration_s())));
  {
    test::AllocationScope scope;  // the robot's loop: receive, predict, control, send back
    for (long k = 0; k < ticks; ++k) {
      const double now = 0.01 * double(k);
      y = commands[std::size_t(k)];
      static_cast<void>(forward.send(now, y));
      const auto t0 = std::chrono::steady_clock::now();
      forward.receive(now, [&](const Packet<double>& p) { static_cast<void>(predictor.receive(p, now)); });
      if (mode != Compensation::none) {
        static_cast<void>(predictor.tick(now, reference));
      } else if (predictor.receiver().has_sample()) {
        reference = predictor.receiver().newest();
      }
      const Status st = robot.step(reference);
      const auto t1 = std::chrono::steady_clock::now();
      if (mode != Compensation::none) {  // the predictor's timeline (TrialResult), outside the timed tick
        const PredictorState& pst = predictor.state();
        if (!states.empty()) states[std::size_t(k)] = pst;  // for the trace
        const bool anticipating = pst.soft || pst.mode == PredictorMode::blending_in || pst.mode == PredictorMode::predicting;
        const auto first = [&](double& at, bool reached) {
          if (at < 0 && reached) at = now;
        };
        first(r.first_packet_s, predictor.receiver().has_sample());
        first(r.anticipating_s, anticipating);
        first(r.decided_s, pst.task >= 0);
        first(r.predicting_s, pst.mode == PredictorMode::predicting);
      }
      timing.us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      r.qp_failures += is_error(st);
      sent[std::size_t(k)] = reference;
      received[std::size_t(k)] = predictor.receiver().has_sample();
      y = robot.current_signals();
      executed[std::size_t(k)] = y;
      joints.col(k) = robot.q();
      static_cast<void>(backward.send(now, y));
      backward.receive(now, [&](const Packet<double>& p) { static_cast<void>(view.receive(p, now)); });
      seen[std::size_t(k)] = view.has_sample() ? Signals(view.newest()) : initial;
    }
    allocations += scope.count();
  }
  // Errors: what the operator sees now vs what they command now.
  Eigen::ArrayXd sq = Eigen::ArrayXd::Zero(count), sq_first = sq, sq_ref = sq, sq_ref_first = sq;
  for (long k = 0; k < ticks; ++k) {
    const Eigen::ArrayXd e2 = (seen[std::size_t(k)] - commands[std::size_t(k)]).array().square();
    sq += e2;
    const Eigen::ArrayXd r2 = (sent[std::size_t(k)] - commands[std::size_t(k)]).array().square();
    sq_ref += r2;
    if (!received[std::size_t(k)]) sq_ref_first += r2;
    if ((seen[std::size_t(k)] - initial).cwiseAbs().maxCoeff() < 1e-6) sq_first += e2;
  }
  r.hands_first_round_trip_cm = 100 * (sq_first / double(ticks)).sqrt().segment(r_hand_x, 6).mean();
  const Eigen::ArrayXd rms = (sq / double(ticks)).sqrt();
  r.hands_cm = 100 * rms.segment(r_hand_x, 6).mean();
  for (int a = 0; a < 3; ++a) r.hand_axis_cm[a] = 100 * rms(r_hand_x + a);
  r.com_cm = 100 * rms.segment(com_x, 2).mean();
  r.waist_cm = 100 * rms(waist_z);
  r.joints_rad = rms.segment(neck_pitch, count - neck_pitch).mean();
  const Eigen::ArrayXd ref = (sq_ref / double(ticks)).sqrt();
  r.ref_hands_cm = 100 * ref.segment(r_hand_x, 6).mean();
  r.ref_com_cm = 100 * ref.segment(com_x, 2).mean();
  r.ref_waist_cm = 100 * ref(waist_z);
  r.ref_joints_rad = ref.segment(neck_pitch, count - neck_pitch).mean();
  r.ref_hands_first_delay_cm = 100 * (sq_ref_first / double(ticks)).sqrt().segment(r_hand_x, 6).mean();
  const HandPeaks robot_peaks = hand_peaks(executed, 0.01), ref_peaks = hand_peaks(sent, 0.01),
                  command_peaks = hand_peaks(commands, 0.01);
  r.hands_peak_speed = robot_peaks.speed;
  r.hands_peak_accel = robot_peaks.accel;
  r.ref_hands_peak_speed = ref_peaks.speed;
  r.ref_hands_peak_accel = ref_peaks.accel;
  r.command_hands_peak_speed = command_peaks.speed;
  r.command_hands_peak_accel = command_peaks.accel;
  // The joints' velocity over (k−1, k) and acceleration at k (second difference), at 100 Hz.
  const double dt = 0.01;
  const auto velocity = [&](int j, long k) { return (joints(j, k) - joints(j, k - 1)) / dt; };
  const auto acceleration = [&](int j, long k) { return (joints(j, k + 1) - 2 * joints(j, k) + joints(j, k - 1)) / (dt * dt); };
  long at_bound = 0, reversals = 0;
  for (long k = 1; k < ticks; ++k) {
    bool bound = false;
    for (int j = 0; j < model.joints(); ++j) {
      bound = bound || std::abs(velocity(j, k)) >= 0.999 * model.joint(j).velocity_rad_s;
      if (k + 1 == ticks) continue;
      const double a = acceleration(j, k);
      r.joints_peak_accel = std::max(r.joints_peak_accel, std::abs(a));
      if (k >= 2) {  // a reversal: the sign changes, with more than 2 rad/s² on both sides
        const double before = acceleration(j, k - 1);
        reversals += before * a < 0 && std::abs(before) > 2 && std::abs(a) > 2;
      }
    }
    at_bound += bound;
  }
  r.velocity_bound_share = ticks > 1 ? double(at_bound) / double(ticks - 1) : 0.0;
  r.reversal_share = ticks > 3 ? double(reversals) / double((ticks - 3) * model.joints()) : 0.0;
  r.ticks = ticks;
  if (trace) {
    for (long k = 0; k < ticks; ++k) {
      *trace << 0.01 * double(k);
      for (const Signals* s : {&commands[std::size_t(k)], &sent[std::size_t(k)], &seen[std::size_t(k)]})
        for (int i = 0; i < count; ++i) *trace << ',' << (*s)(i);
      if (mode == Compensation::none) {  // the predictor does not run
        *trace << ",none,0,0,-1,0,0";
      } else {
        const PredictorState& st = states[std::size_t(k)];
        *trace << ',' << mode_name(st.mode) << ',' << st.blend << ',' << int(st.soft) << ',' << st.task << ','
               << st.duration_s << ',' << st.onset_s;
      }
      *trace << '\n';
    }
  }
  return r;
}

/// Teleoperates one trial through the delayed network. With `mode` round_trip (Eq. (18)) or
/// forward (Eq. (17), the paper's Table 2 protocol) the prescient predictor drives the robot
/// (the paper's method with --method paper); with none the newest received command does.
template <typename Operator>
TrialResult teleoperate(const KinematicTree& model, const TaskSet<double, 20>& tasks, const Operator& op,
                        const DelayModel& delay, std::uint64_t seed, Compensation mode, Timing& timing, long& allocations,
                        std::ofstream* trace, const Options& o) {
  if (o.method == "paper")
    return teleoperate_with<PaperPredictorParts<double, 20>>(model, tasks, op, delay, seed, mode, timing, allocations, trace, o);
  return teleoperate_with<PredictorParts<double, 20>>(model, tasks, op, delay, seed, mode, timing, allocations, trace, o);
}

struct Summary {
  double mean = 0, std = 0;
};
Summary summarise(const std::vector<double>& v) {
  Summary s;
  for (double x : v) s.mean += x / double(v.size());
  for (double x : v) s.std += (x - s.mean) * (x - s.mean) / double(v.size());
  s.std = std::sqrt(s.std);
  return s;
}

std::string fmt(double v, int digits = 3) {
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

void table_header() {
  std::printf("| %-22s | %-19s | %-19s |\n", "signal", "compensation", "no compensation");
  std::printf("|------------------------|---------------------|---------------------|\n");
}

void table_line(const char* name, const Summary& c, const Summary& p, int digits) {
  std::printf("| %-22s | %8s +- %-7s | %8s +- %-7s |\n", name, fmt(c.mean, digits).c_str(), fmt(c.std, digits).c_str(),
              fmt(p.mean, digits).c_str(), fmt(p.std, digits).c_str());
}

}  // namespace

const char* const usage =
    "usage: icub_prescient [--json] [--out DIR] [--trials N] [--delay S] [--jitter S]\n"
    "                      [--seed N] [--coupling per-signal|full] [--coupling-shrinkage L]\n"
    "                      [--train-demos N] [--timing likelihood|predictive|fit]\n"
    "                      [--continuation-weight B] [--velocity-horizon S]\n"
    "                      [--method prescient|paper] [--xsens DIR] [--ramp-scale F]\n"
    "                      [--jump-time S]\n";

int main(int argc, char** argv) try {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(usage, stdout);
      return 0;
    }
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw Error(a + " needs a value");
      return argv[++i];
    };
    try {
      if (a == "--json") o.json = true;
      else if (a == "--out") o.out = value();
      else if (a == "--trials") {
        o.trials = int(cli::parse_integer(a, value(), 1, 10000));
        o.trials_given = true;
      } else if (a == "--xsens") o.xsens = value();
      else if (a == "--ramp-scale") {
        o.ramp_scale = cli::parse_real(a, value(), 0, 100);
        if (!(o.ramp_scale > 0)) throw Error("--ramp-scale: expected a value > 0, got 0");
      }
      else if (a == "--jump-time") o.jump_time = cli::parse_real(a, value(), 0, 10);
      else if (a == "--delay") o.delay = cli::parse_real(a, value(), 0, 10);
      else if (a == "--jitter") o.jitter = cli::parse_real(a, value(), 0, 10);
      else if (a == "--seed") o.seed = unsigned(cli::parse_integer(a, value(), 0, 1000000));
      else if (a == "--coupling") {
        const std::string c = value();
        if (c == "per-signal") o.coupling = Coupling::per_signal;
        else if (c == "full") o.coupling = Coupling::full;
        else throw Error("--coupling: expected per-signal or full, got '" + c + "'");
      } else if (a == "--coupling-shrinkage") o.shrinkage = cli::parse_real(a, value(), 0, 1);
      else if (a == "--train-demos") o.train_demos = int(cli::parse_integer(a, value(), 1, 100));
      else if (a == "--timing") {
        const std::string t = value();
        if (t != "likelihood" && t != "predictive" && t != "fit")
          throw Error("--timing: expected likelihood, predictive or fit, got '" + t + "'");
        o.timing = t;
        o.prediction_options = true;
      } else if (a == "--continuation-weight") {
        o.continuation = cli::parse_real(a, value(), 0, 1);
        o.prediction_options = true;
      } else if (a == "--velocity-horizon") {
        o.velocity_horizon = cli::parse_real(a, value(), 0, 10);
        o.prediction_options = true;
      } else if (a == "--method") {
        o.method = value();
        if (o.method != "prescient" && o.method != "paper")
          throw Error("--method: expected prescient or paper, got '" + o.method + "'");
      } else throw Error("unknown option " + a);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "icub_prescient: %s\n%s", e.what(), usage);
      return 2;
    }
  }
  // The ranges of the numbers were checked while parsing; what is left is their combination.
  if (o.shrinkage != 0 && o.coupling != Coupling::full) {
    std::fprintf(stderr, "icub_prescient: --coupling-shrinkage needs --coupling full\n");
    return 2;
  }
  if (!o.xsens.empty() && o.trials_given) {
    std::fprintf(stderr, "icub_prescient: --trials does not go with --xsens, whose trials are the recordings after the first --train-demos\n");
    return 2;
  }
  if (o.method == "paper" && o.prediction_options) {
    std::fprintf(stderr, "icub_prescient: --method paper takes none of --timing, --continuation-weight, --velocity-horizon\n");
    return 2;
  }
  // The output folder first, so that a bad --out fails before the work, not after it.
  {
    std::error_code ec;
    fs::create_directories(o.out, ec);
    if (ec || !fs::is_directory(o.out)) {
      std::fprintf(stderr, "icub_prescient: cannot create the output folder %s: %s\n", o.out.c_str(),
                   ec ? ec.message().c_str() : "a file of that name exists");
      return 1;
    }
  }
  const auto wall0 = std::chrono::steady_clock::now();
  const KinematicTree model = icub::model();
  // The operators: the synthetic one performing the paper's 11 tasks, or recordings of one task.
  std::vector<std::string> tasks_list = demo::task_names();
  std::vector<demo::RecordedOperator> recorded;
  if (!o.xsens.empty()) {  // errors (a missing folder, too few recordings) reach main's handler: exit 1
    const Task task = read_task_folder(o.xsens);
    if (int(task.demonstrations.size()) <= o.train_demos)
      throw Error(o.xsens + ": " + std::to_string(task.demonstrations.size()) + " recordings; --xsens needs more than --train-demos (" +
                  std::to_string(o.train_demos) + "): those to learn from, and at least one to teleoperate");
    for (const Demonstration& d : task.demonstrations) recorded.emplace_back(d);
    tasks_list = {task.name};
    o.trials = int(recorded.size()) - o.train_demos;
  }
  const int task_count = int(tasks_list.size());
  // A recording the retargeting refuses (feet that coincide) is named in the error.
  const auto naming = [](const demo::RecordedOperator& op, auto&& f) {
    try {
      return f();
    } catch (const Error& e) {
      throw Error(op.source() + ": " + e.what());
    }
  };
  // Calls f with the operator of training demonstration d of task k, or of unseen trial `trial`.
  const auto with_training_operator = [&](int k, int d, auto&& f) {
    if (!recorded.empty()) {
      const demo::RecordedOperator& op = recorded[std::size_t(d)];
      return naming(op, [&] { return f(op, op.source()); });
    }
    return f(demo::SyntheticOperator(k, 1000u * unsigned(k) + unsigned(d)),
             demo::task_names()[std::size_t(k)] + " demo " + std::to_string(1000u * unsigned(k) + unsigned(d)));
  };
  const auto with_trial_operator = [&](int trial, auto&& f) {
    if (!recorded.empty()) {
      const demo::RecordedOperator& op = recorded[std::size_t(o.train_demos + trial)];
      return naming(op, [&] { return f(op); });
    }
    return f(demo::SyntheticOperator(trial % task_count, 777000u + o.seed * 100u + unsigned(trial)));
  };
  // 1. Training: 6 demonstrations of each task (the paper's training set has 6 repetitions of
  // each motion) without delay, executed by the controller. The operator varies each degree of
  // freedom on its own (target shifts per axis, motor noise per joint), so the cross-signal
  // covariance of a few demonstrations is largely chance: by default each signal gets its own
  // ProMP (docs/icub.md has the comparison).
  LearningSettings learning;
  learning.coupling = o.coupling;
  learning.coupling_shrinkage = o.shrinkage;
  if (o.method == "paper") {  // the paper's ProMPs: no phase or amplitude variability
    learning.phase_sigma = 0;
    learning.amplitude_sigma = 0;
  }
  long training_failures = 0;
  std::vector<ProMP<double, 20>> promps;
  std::vector<TaskTracking> training_tracking;
  for (int k = 0; k < task_count; ++k) {
    std::vector<Demonstration> demos;
    for (int d = 0; d < o.train_demos; ++d) {
      TaskTracking& tt = training_tracking.emplace_back();
      tt.demo = d + 1;
      demos.push_back(with_training_operator(k, d, [&](const auto& op, const std::string& label) {
        return record_training(model, op, tasks_list[std::size_t(k)], label, training_failures, tt);
      }));
    }
    promps.push_back(learn_promp<double, 20>(demos, learning));
  }
  {
    std::ofstream csv(fs::path(o.out) / "tracking_error.csv");
    csv << "task,demo,right_hand_cm,left_hand_cm,com_cm,waist_cm,head_rad,torso_rad,arms_rad,feet_max_mm,"
           "polygon_margin_min_cm\n";
    for (const auto& t : training_tracking)
      csv << t.task << ',' << t.demo << ',' << t.right_hand_cm << ',' << t.left_hand_cm << ',' << t.com_cm << ','
          << t.waist_cm << ',' << t.head_rad << ',' << t.torso_rad << ',' << t.arms_rad << ',' << t.feet_max_mm << ','
          << t.polygon_margin_min_cm << '\n';
    if (!csv) {
      std::fprintf(stderr, "icub_prescient: cannot write %s/tracking_error.csv\n", o.out.c_str());
      return 1;
    }
  }
  const TaskSet<double, 20> tasks(std::move(promps), tasks_list);
  // 2. Teleoperation of unseen trials.
  std::vector<double> delays = {o.delay};
  if (o.delay == 0.75) delays = {0.75, 0.1, 0.25, 0.5, 1.0};
  struct Row {
    double delay;
    std::vector<TrialResult> comp, forward, plain;  // round trip (Eq. (18)), forward only (Eq. (17)), none
  };
  std::vector<Row> rows;
  Timing timing;
  long allocations = 0, qp_failures = 0;
  // The controller's own tracking error: the same trials without delay. It is in every error
  // of the operator's view, with compensation or without.
  // Unseen trial `trial`: its operator and the seed of its channels.
  const auto channel_seed = [&](int trial) { return std::uint64_t(o.seed * 31u + unsigned(trial)); };
  std::vector<TrialResult> tracking;
  for (int trial = 0; trial < o.trials; ++trial) {
    Timing untimed;
    tracking.push_back(with_trial_operator(trial, [&](const auto& op) {
      return teleoperate(model, tasks, op, DelayModel::with_jitter(0, 0), channel_seed(trial), Compensation::none, untimed,
                         allocations, nullptr, o);
    }));
    qp_failures += tracking.back().qp_failures;
  }
  for (double mean : delays) {
    const double jitter = o.jitter >= 0 && mean == o.delay ? o.jitter : 0.4 * mean;
    DelayModel dm = DelayModel::with_jitter(mean, jitter);
    Row row{mean, {}, {}, {}};
    for (int trial = 0; trial < o.trials; ++trial) {
      for (const Compensation mode : {Compensation::round_trip, Compensation::forward, Compensation::none}) {
        std::ofstream trace;
        if (mean == o.delay) {
          const char* kind = mode == Compensation::round_trip ? "_compensated" : mode == Compensation::forward ? "_forward" : "_delayed";
          const fs::path file = fs::path(o.out) / ("trial" + std::to_string(trial) + kind + ".csv");
          trace.open(file);
          if (!trace) {
            std::fprintf(stderr, "icub_prescient: cannot write %s\n", file.string().c_str());
            return 1;
          }
          trace << "t";
          for (const char* what : {"command", "robot_reference", "operator_view"})
            for (const char* n : names()) trace << ',' << what << '_' << n;
          trace << ",predictor_mode,predictor_blend,predictor_soft,predictor_task,predictor_duration_s,predictor_onset_s";
          trace << '\n';
        }
        const auto r = with_trial_operator(trial, [&](const auto& op) {
          return teleoperate(model, tasks, op, dm, channel_seed(trial), mode, timing, allocations,
                             trace.is_open() ? &trace : nullptr, o);
        });
        qp_failures += r.qp_failures;
        (mode == Compensation::round_trip ? row.comp : mode == Compensation::forward ? row.forward : row.plain).push_back(r);
      }
    }
    rows.push_back(row);
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  std::vector<double> tick = timing.us;
  std::sort(tick.begin(), tick.end());
  const double tick_mean = std::accumulate(tick.begin(), tick.end(), 0.0) / double(tick.size());
  const double tick_p99 = tick[std::min(tick.size() - 1, std::size_t(0.99 * double(tick.size())))];
  const double tick_max = tick.back();
  const auto field = [](const std::vector<TrialResult>& v, double TrialResult::*m) {
    std::vector<double> x;
    for (const auto& r : v) x.push_back(r.*m);
    return summarise(x);
  };
  // The mean over the trials that reached a moment of the predictor's timeline (−1: none did),
  // and how many did.
  const auto when = [](const std::vector<TrialResult>& v, double TrialResult::*m) {
    double sum = 0;
    int reached = 0;
    for (const auto& r : v)
      if (r.*m >= 0) sum += r.*m, ++reached;
    return std::pair<double, int>{reached > 0 ? sum / reached : -1.0, reached};
  };
  const Row& main_row = rows.front();
  if (o.json) {
    const auto pair_of = [&](const std::vector<TrialResult>& comp, double TrialResult::*m) {
      return "{\"compensation\": " + fmt(field(comp, m).mean, 4) + ", \"no_compensation\": " + fmt(field(main_row.plain, m).mean, 4) + "}";
    };
    const auto pair = [&](double TrialResult::*m) { return pair_of(main_row.comp, m); };
    const auto ref_pair = [&](double TrialResult::*m) { return pair_of(main_row.forward, m); };
    const auto one = [&](double TrialResult::*m) { return fmt(field(tracking, m).mean, 4); };
    const std::string zero = "{\"hands_cm\": " + one(&TrialResult::hands_cm) + ", \"com_cm\": " + one(&TrialResult::com_cm) +
                             ", \"waist_cm\": " + one(&TrialResult::waist_cm) + ", \"joints_rad\": " + one(&TrialResult::joints_rad) + "}";
    const std::string table2 = "{\"hands_cm\": " + ref_pair(&TrialResult::ref_hands_cm) + ", \"com_cm\": " +
                               ref_pair(&TrialResult::ref_com_cm) + ", \"waist_cm\": " + ref_pair(&TrialResult::ref_waist_cm) +
                               ", \"joints_rad\": " + ref_pair(&TrialResult::ref_joints_rad) + "}";
    const auto peak = [&](double TrialResult::*m, double TrialResult::*ref, double TrialResult::*command) {
      return "{\"robot\": " + pair(m) + ", \"reference\": " + pair(ref) + ", \"operator\": " +
             fmt(field(main_row.plain, command).mean, 4) + "}";
    };
    const std::string smooth =
        "{\"hands_peak_speed_m_s\": " +
        peak(&TrialResult::hands_peak_speed, &TrialResult::ref_hands_peak_speed, &TrialResult::command_hands_peak_speed) +
        ", \"hands_peak_accel_m_s2\": " +
        peak(&TrialResult::hands_peak_accel, &TrialResult::ref_hands_peak_accel, &TrialResult::command_hands_peak_accel) +
        ", \"joints_peak_accel_rad_s2\": " + pair(&TrialResult::joints_peak_accel) +
        ", \"velocity_bound_share\": " + pair(&TrialResult::velocity_bound_share) +
        ", \"acceleration_reversal_share\": " + pair(&TrialResult::reversal_share) + "}";
    const std::string timeline = "{\"first_packet\": " + fmt(when(main_row.comp, &TrialResult::first_packet_s).first, 2) +
                                 ", \"anticipating\": " + fmt(when(main_row.comp, &TrialResult::anticipating_s).first, 2) +
                                 ", \"decided\": " + fmt(when(main_row.comp, &TrialResult::decided_s).first, 2) +
                                 ", \"predicting\": " + fmt(when(main_row.comp, &TrialResult::predicting_s).first, 2) +
                                 ", \"trials_predicting\": " + std::to_string(when(main_row.comp, &TrialResult::predicting_s).second) + "}";
    std::printf("{\"delay_s\": %g, \"jitter_s\": %g, \"hands_cm\": %s, \"com_cm\": %s, \"waist_cm\": %s, \"joints_rad\": %s, "
                "\"hands_first_round_trip_cm\": %s, \"timeline_s\": %s, \"tracking_without_delay\": %s, \"table2_protocol\": %s, \"smoothness\": %s, \"tick_mean_us\": %.1f, \"tick_p99_us\": %.1f, \"qp_failures\": %ld, \"allocations\": %ld, \"trials\": %d, \"train_demos\": %d}\n",
                main_row.delay, o.jitter >= 0 ? o.jitter : 0.4 * main_row.delay, pair(&TrialResult::hands_cm).c_str(),
                pair(&TrialResult::com_cm).c_str(), pair(&TrialResult::waist_cm).c_str(), pair(&TrialResult::joints_rad).c_str(),
                fmt(field(main_row.plain, &TrialResult::hands_first_round_trip_cm).mean, 4).c_str(), timeline.c_str(), zero.c_str(), table2.c_str(), smooth.c_str(), tick_mean, tick_p99, qp_failures + training_failures, allocations, o.trials, o.train_demos);
    return 0;
  }
  std::printf("prescient teleoperation of a kinematic iCub (32 DoF, 100 Hz)%s\n",
              o.method == "paper" ? ", the paper's method (--method paper: Eq. 9 at T-bar, Eq. 10 once, posterior mean)" : "");
  std::printf("%d tasks x %d training demonstrations executed by the controller; ProMPs of 23 signals x 20 basis functions,\n"
              "%s\n",
              task_count, o.train_demos,
              o.coupling == Coupling::per_signal ? "one per signal (--coupling full: coupled)"
              : o.shrinkage > 0 ? "coupled across signals, cross-signal covariances x (1 - --coupling-shrinkage)"
                                : "coupled across signals (--coupling full; per-signal is the default)");
  if (!recorded.empty())
    std::printf("operator: %zu recordings of Xsens MVN segment poses in %s (hands, centre of mass, feet,\n"
                "pelvis; torso, neck, elbows and wrists), the first %d learned from, the other %d teleoperated\n",
                recorded.size(), o.xsens.c_str(), o.train_demos, o.trials);
  std::printf("error between what the operator sees (robot state, sent back with the backward delay) and what they\n"
              "command now, RMS over each trial, mean +- std over %d unseen trials\n", o.trials);
  std::printf("the controller's own tracking error (the same trials without delay), part of every such error:\n"
              "hands %.2f cm, com %.2f cm, waist %.2f cm, joints %.4f rad\n\n",
              field(tracking, &TrialResult::hands_cm).mean, field(tracking, &TrialResult::com_cm).mean,
              field(tracking, &TrialResult::waist_cm).mean, field(tracking, &TrialResult::joints_rad).mean);
  for (const auto& row : rows) {
    std::printf("forward and backward delay %.2f s +- %.2f s jitter\n", row.delay, 0.4 * row.delay);
    table_header();
    const auto line = [&](const char* name, double TrialResult::*m, int digits) {
      table_line(name, field(row.comp, m), field(row.plain, m), digits);
    };
    line("hands (mean xyz) [cm]", &TrialResult::hands_cm, 2);
    for (int a = 0; a < 3; ++a) {
      std::vector<double> c, p;
      for (const auto& r : row.comp) c.push_back(r.hand_axis_cm[a]);
      for (const auto& r : row.plain) p.push_back(r.hand_axis_cm[a]);
      const char* nm[3] = {"r. hand x [cm]", "r. hand y [cm]", "r. hand z [cm]"};
      table_line(nm[a], summarise(c), summarise(p), 2);
    }
    line("com x/y [cm]", &TrialResult::com_cm, 2);
    line("waist z [cm]", &TrialResult::waist_cm, 2);
    line("joints (14) [rad]", &TrialResult::joints_rad, 4);
    const double ratio = field(row.comp, &TrialResult::hands_cm).mean / field(row.plain, &TrialResult::hands_cm).mean;
    const double first = field(row.plain, &TrialResult::hands_first_round_trip_cm).mean;
    std::printf("hands ratio compensated / not: %.2f (the first round trip alone, which no prediction can show\n"
                "earlier, is %.2f cm without compensation: a floor of %.2f on this ratio)\n\n",
                ratio, first, first / field(row.plain, &TrialResult::hands_cm).mean);
    const auto [packet_s, packets] = when(row.comp, &TrialResult::first_packet_s);
    const auto [anticipating_s, anticipated] = when(row.comp, &TrialResult::anticipating_s);
    const auto [decided_s, decided] = when(row.comp, &TrialResult::decided_s);
    const auto [predicting_s, predicted] = when(row.comp, &TrialResult::predicting_s);
    std::printf("the predictor's timeline, mean seconds from the trial's start (trials that got there): first packet\n"
                "%.2f (%d), anticipating %.2f (%d), task decided %.2f (%d), blended in, predicting %.2f (%d)\n\n",
                packet_s, packets, anticipating_s, anticipated, decided_s, decided, predicting_s, predicted);
    const auto mean_of = [&](const std::vector<TrialResult>& v, double TrialResult::*m) { return field(v, m).mean; };
    std::printf("smoothness, compensated / not (finite differences at 100 Hz, peaks averaged over the trials): the\n"
                "robot's hands peak at %.2f / %.2f m/s and %.0f / %.0f m/s^2 (the operator's commands: %.2f m/s, %.1f m/s^2;\n"
                "the controller's reference: %.2f / %.2f m/s); its joints peak at %.0f / %.0f rad/s^2 and sit at a velocity\n"
                "bound in %.1f / %.1f %% of the periods; their acceleration reverses (> 2 rad/s^2 either way) in %.2f / %.2f %%\n"
                "of the joint-periods\n\n",
                mean_of(row.comp, &TrialResult::hands_peak_speed), mean_of(row.plain, &TrialResult::hands_peak_speed),
                mean_of(row.comp, &TrialResult::hands_peak_accel), mean_of(row.plain, &TrialResult::hands_peak_accel),
                mean_of(row.plain, &TrialResult::command_hands_peak_speed), mean_of(row.plain, &TrialResult::command_hands_peak_accel),
                mean_of(row.comp, &TrialResult::ref_hands_peak_speed), mean_of(row.plain, &TrialResult::ref_hands_peak_speed),
                mean_of(row.comp, &TrialResult::joints_peak_accel), mean_of(row.plain, &TrialResult::joints_peak_accel),
                100 * mean_of(row.comp, &TrialResult::velocity_bound_share), 100 * mean_of(row.plain, &TrialResult::velocity_bound_share),
                100 * mean_of(row.comp, &TrialResult::reversal_share), 100 * mean_of(row.plain, &TrialResult::reversal_share));
    std::printf("the paper's Table 2 protocol: forward delay only (Eq. (17)), the controller's reference vs the\n"
                "operator's retargeted command now (no backward delay, no tracking error)\n");
    table_header();
    const auto ref_line = [&](const char* name, double TrialResult::*m, int digits) {
      table_line(name, field(row.forward, m), field(row.plain, m), digits);
    };
    ref_line("hands (mean xyz) [cm]", &TrialResult::ref_hands_cm, 2);
    ref_line("com x/y [cm]", &TrialResult::ref_com_cm, 2);
    ref_line("waist z [cm]", &TrialResult::ref_waist_cm, 2);
    ref_line("joints (14) [rad]", &TrialResult::ref_joints_rad, 4);
    const double plain_ref = field(row.plain, &TrialResult::ref_hands_cm).mean;
    if (plain_ref > 0)
      std::printf("hands ratio compensated / not: %.2f (the time before the first command reaches the robot: a floor\n"
                  "of %.2f on this ratio)\n\n",
                  field(row.forward, &TrialResult::ref_hands_cm).mean / plain_ref,
                  field(row.plain, &TrialResult::ref_hands_first_delay_cm).mean / plain_ref);
    else
      std::printf("no hands ratio: with no delay the command reaches the robot at once, and there is nothing to compensate\n\n");
  }
  std::printf("the controller's tracking error per task while executing the %zu training demonstrations (RMS over\n"
              "each demonstration; median [quartiles], max over the demonstrations; %s/tracking_error.csv,\n"
              "boxplots: scripts/plot_tracking.py)\n",
              training_tracking.size(), o.out.c_str());
  std::printf("| %-30s | %-27s | %-9s |\n", "task (priority level, weight)", "median [q1, q3]", "max");
  std::printf("|--------------------------------|-----------------------------|-----------|\n");
  const auto tracking_line = [&](const char* name, double TaskTracking::*m, int digits) {
    std::vector<double> v;
    for (const auto& t : training_tracking) v.push_back(t.*m);
    const Spread sp = spread(v);
    const std::string mid = fmt(sp.median, digits) + " [" + fmt(sp.q1, digits) + ", " + fmt(sp.q3, digits) + "]";
    std::printf("| %-30s | %-27s | %9s |\n", name, mid.c_str(), fmt(sp.max, digits).c_str());
  };
  tracking_line("feet, max [mm] (1)", &TaskTracking::feet_max_mm, 3);
  tracking_line("CoM x/y [cm] (2)", &TaskTracking::com_cm, 3);
  tracking_line("right hand [cm] (3, 1)", &TaskTracking::right_hand_cm, 2);
  tracking_line("left hand [cm] (3, 1)", &TaskTracking::left_hand_cm, 2);
  tracking_line("waist z [cm] (3, 0.65)", &TaskTracking::waist_cm, 2);
  tracking_line("head [rad] (4, 1)", &TaskTracking::head_rad, 3);
  tracking_line("torso [rad] (4, 0.72)", &TaskTracking::torso_rad, 3);
  tracking_line("elbows, wrists [rad] (4, 0.11)", &TaskTracking::arms_rad, 3);
  {
    std::vector<double> v;
    for (const auto& t : training_tracking) v.push_back(t.polygon_margin_min_cm);
    std::printf("CoM ground projection: smallest margin to the support polygon %.2f cm (> 0 inside)\n\n",
                *std::min_element(v.begin(), v.end()));
  }
  std::printf("control tick (prediction + whole-body QP): mean %.1f us, p99 %.1f us, worst %.1f us over %zu ticks\n",
              tick_mean, tick_p99, tick_max, tick.size());
  std::printf("QP failures: %ld (training %ld); heap allocations in the teleoperation loops: %ld\n",
              qp_failures + training_failures, training_failures, allocations);
  std::printf("CSV traces of the %.2f s trials in %s/ (plot: scripts/plot_icub.py %s)\n", o.delay, o.out.c_str(), o.out.c_str());
  std::printf("wall time %.1f s\n", wall);
  return 0;
} catch (const std::exception& e) {  // a recording the retargeting refuses, a file that cannot be written
  std::fflush(stdout);
  std::fprintf(stderr, "icub_prescient: %s\n", e.what());
  return 1;
}
