// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Writes small synthetic Xsens MVN segment-pose recordings for the tests of
/// `icub_prescient --xsens`: DIR/reach/demo1..4.csv, a standing operator reaching forward with
/// the right hand while the trunk bends, and with `--coincident-feet` recordings whose feet
/// coincide (which the CoM retargeting refuses).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

struct Segment {
  const char* name;
  double x, y, z;
  bool bends;  ///< Turns with the trunk (the spine above L5, the neck, the head and the arms).
};

const std::vector<Segment> segments = {
    {"Pelvis", 0, 0, 1.0, false},          {"L5", 0, 0, 1.1, true},              {"L3", 0, 0, 1.2, true},
    {"T12", 0, 0, 1.3, true},              {"T8", 0, 0, 1.4, true},              {"Neck", 0, 0, 1.5, true},
    {"Head", 0, 0, 1.6, true},             {"RightShoulder", 0, -0.05, 1.45, true}, {"RightUpperArm", 0, -0.2, 1.45, true},
    {"RightForeArm", 0, -0.2, 1.15, true}, {"RightHand", 0.25, -0.2, 1.1, true}, {"LeftShoulder", 0, 0.05, 1.45, true},
    {"LeftUpperArm", 0, 0.2, 1.45, true},  {"LeftForeArm", 0, 0.2, 1.15, true},  {"LeftHand", 0.25, 0.2, 1.1, true},
    {"RightUpperLeg", 0, -0.1, 0.95, false}, {"RightLowerLeg", 0, -0.1, 0.5, false}, {"RightFoot", 0, -0.1, 0.1, false},
    {"RightToe", 0.15, -0.1, 0.02, false}, {"LeftUpperLeg", 0, 0.1, 0.95, false}, {"LeftLowerLeg", 0, 0.1, 0.5, false},
    {"LeftFoot", 0, 0.1, 0.1, false},      {"LeftToe", 0.15, 0.1, 0.02, false}};

/// One recording at 50 Hz: the right wrist reaches `reach_m` forward and 0.1 m up (smoothstep),
/// its forearm half as far, and the trunk bends forward by `bend_rad` about the left axis.
bool write(const std::filesystem::path& file, double duration_s, double reach_m, double bend_rad, bool coincident_feet) {
  std::ofstream out(file);
  out << 't';
  for (const Segment& s : segments)
    for (const char* c : {"_px", "_py", "_pz", "_qw", "_qx", "_qy", "_qz"}) out << ',' << s.name << c;
  out << '\n';
  const int samples = int(std::lround(duration_s * 50)) + 1;
  for (int k = 0; k < samples; ++k) {
    const double t = k / 50.0, s = std::min(1.0, t / duration_s), e = s * s * (3 - 2 * s);
    char line[64];
    std::snprintf(line, sizeof line, "%.2f", t);
    out << line;
    for (const Segment& g : segments) {
      double x = g.x, y = g.y, z = g.z;
      const std::string name = g.name;
      if (name == "RightHand") x += reach_m * e, y += 0.05 * std::sin(M_PI * s), z += 0.1 * e;
      if (name == "RightForeArm") x += 0.5 * reach_m * e, z += 0.05 * e;
      if (coincident_feet && name == "LeftFoot") y = -0.1;
      if (coincident_feet && name == "LeftToe") y = -0.1;
      const double a = g.bends ? bend_rad * e / 2 : 0.0;
      std::snprintf(line, sizeof line, ",%.5f,%.5f,%.5f,%.6f,0,%.6f,0", x, y, z, std::cos(a), std::sin(a));
      out << line;
    }
    out << '\n';
  }
  return bool(out);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || argc > 3 || (argc == 3 && std::string(argv[2]) != "--coincident-feet")) {
    std::fprintf(stderr, "usage: write_xsens_poses DIR [--coincident-feet]\n");
    return 2;
  }
  const bool coincident = argc == 3;
  const std::filesystem::path dir = std::filesystem::path(argv[1]) / (coincident ? "put" : "reach");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  const double demos[4][3] = {{1.2, 0.30, 0.30}, {1.3, 0.34, 0.26}, {1.1, 0.28, 0.34}, {1.25, 0.32, 0.28}};
  for (int i = 0; i < 4; ++i)
    if (ec || !write(dir / ("demo" + std::to_string(i + 1) + ".csv"), demos[i][0], demos[i][1], demos[i][2], coincident)) {
      std::fprintf(stderr, "write_xsens_poses: cannot write into %s\n", dir.string().c_str());
      return 1;
    }
  return 0;
}
