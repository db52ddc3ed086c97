// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the CSV demonstration reader: good files, folders and every bad file.
#include <prescient/io/csv.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/mutation.hpp"
#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <string>
#include <vector>

using namespace prescient;
namespace fs = std::filesystem;

namespace csv_test {
struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("prescient_csv_" + std::to_string(std::rand()) + "_" +
                                        std::to_string(reinterpret_cast<std::uintptr_t>(this)));
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  void write(const fs::path& rel, const std::string& text) const {
    fs::create_directories((path / rel).parent_path());
    std::ofstream(path / rel) << text;
  }
};
}  // namespace csv_test
using namespace csv_test;

TEST_CASE("a well-formed CSV demonstration is read with its names and uneven times", "[csv]") {
  const auto d = parse_demonstration_csv("t,x,y\r\n0,1,2\r\n0.5,3,4\n\n1.75,5,+6e-1\n", "mem.csv");
  CHECK(d.names == std::vector<std::string>{"x", "y"});
  REQUIRE(d.samples() == 3);
  CHECK(d.time_s(2) == 1.75);
  CHECK(d.values(2, 1) == 0.6);
  CHECK(d.duration_s() == 1.75);
  const auto sel = parse_demonstration_csv("t,x,y,z\n0,1,2,3\n1,4,5,6\n", "mem.csv", {"z", "x"});
  CHECK(sel.names == std::vector<std::string>{"z", "x"});
  CHECK(sel.values(1, 0) == 6.0);
  CHECK(sel.values(1, 1) == 4.0);
  // A spreadsheet export's UTF-8 byte order mark before the header is skipped.
  const auto bom = parse_demonstration_csv("\xEF\xBB\xBFt,x\r\n0,1\r\n1,2\r\n", "bom.csv");
  CHECK(bom.names == std::vector<std::string>{"x"});
  CHECK(bom.values(1, 0) == 2.0);
}

TEST_CASE("every bad CSV gives an error naming file, line and problem", "[csv][errors]") {
  using Catch::Contains;
  const auto bad = [](const std::string& text) { return parse_demonstration_csv(text, "demo.csv"); };
  CHECK_THROWS_WITH(bad(""), Contains("demo.csv") && Contains("empty file"));
  CHECK_THROWS_WITH(bad("\xEF\xBB\xBF"), Contains("demo.csv") && Contains("empty file"));
  CHECK_THROWS_WITH(bad("t,x\n\xEF\xBB\xBF" "0,1\n1,2\n"), Contains("demo.csv:2") && Contains("is not a number"));
  CHECK_THROWS_WITH(bad("0,1,2\n1,2,3\n"), Contains("demo.csv:1") && Contains("missing header"));
  CHECK_THROWS_WITH(bad("time,x\n0,1\n1,2\n"), Contains("demo.csv:1") && Contains("must be 't'"));
  CHECK_THROWS_WITH(bad("t\n0\n1\n"), Contains("demo.csv:1") && Contains("no signal"));
  CHECK_THROWS_WITH(bad("t,x,x\n0,1,1\n1,2,2\n"), Contains("duplicate column name 'x'"));
  CHECK_THROWS_WITH(bad("t,x,y\n0,1,2\n1,2\n"), Contains("demo.csv:3") && Contains("ragged row: 2 cells, expected 3"));
  CHECK_THROWS_WITH(bad("t,x,y\n0,1,2\n1,abc,3\n"), Contains("demo.csv:3") && Contains("column 'x'") && Contains("'abc' is not a number"));
  CHECK_THROWS_WITH(bad("t,x,y\n0,1,2\n1,,3\n"), Contains("demo.csv:3") && Contains("is not a number"));
  CHECK_THROWS_WITH(bad("t,x,y\n0,1,2\n1,nan,3\n"), Contains("demo.csv:3") && Contains("not finite"));
  CHECK_THROWS_WITH(bad("t,x,y\n0,1,2\n1,inf,3\n"), Contains("demo.csv:3") && Contains("not finite"));
  CHECK_THROWS_WITH(bad("t,x,y\n0,1,2\n"), Contains("demo.csv") && Contains("at least 2 data rows, got 1"));
  CHECK_THROWS_WITH(bad("t,x,y\n"), Contains("at least 2 data rows, got 0"));
  CHECK_THROWS_WITH(bad("t,x\n0,1\n1,2\n1,3\n"), Contains("demo.csv:4") && Contains("not greater than the previous"));
  CHECK_THROWS_WITH(bad("t,x\n0,1\n1,2\n0.5,3\n"), Contains("demo.csv:4") && Contains("not greater"));
  CHECK_THROWS_WITH(parse_demonstration_csv("t,x\n0,1\n1,2\n", "demo.csv", {"y"}),
                    Contains("unknown signal 'y'") && Contains("the file has: x"));
  // A signal selected twice would be learned as two perfectly correlated signals.
  CHECK_THROWS_WITH(parse_demonstration_csv("t,x,y\n0,1,2\n1,2,3\n", "demo.csv", {"y", "x", "y"}),
                    Contains("demo.csv:1") && Contains("signal 'y' is selected twice"));
  CHECK(parse_demonstration_csv("t,x,y\n0,1,2\n1,2,3\n", "demo.csv", {"y", "x"}).names == std::vector<std::string>{"y", "x"});
}

TEST_CASE("task folders are read in natural order and checked for consistent signals", "[csv]") {
  TempDir dir;
  for (int i : {10, 2, 1}) dir.write("set/reach/demo" + std::to_string(i) + ".csv", "t,x,y\n0,1,2\n1," + std::to_string(i) + ",3\n");
  dir.write("set/reach/notes.txt", "ignored");
  dir.write("set/grasp/a.csv", "t,x,y\n0,1,2\n2,3,4\n");
  const auto task = read_task_folder(dir.path / "set/reach");
  CHECK(task.name == "reach");
  REQUIRE(task.demonstrations.size() == 3);
  CHECK(task.demonstrations[0].values(1, 0) == 1.0);
  CHECK(task.demonstrations[1].values(1, 0) == 2.0);
  CHECK(task.demonstrations[2].values(1, 0) == 10.0);
  const auto tasks = read_task_set(dir.path / "set");
  REQUIRE(tasks.size() == 2);
  CHECK(tasks[0].name == "grasp");
  CHECK(tasks[1].name == "reach");

  using Catch::Contains;
  CHECK_THROWS_WITH(read_task_set(dir.path / "missing"), Contains("does not exist"));
  CHECK_THROWS_WITH(read_task_folder(dir.path / "missing"), Contains("not a folder"));
  dir.write("empty/none/readme.txt", "x");
  CHECK_THROWS_WITH(read_task_set(dir.path / "empty"), Contains("none") && Contains("no .csv"));
  dir.write("flat/a.csv", "t,x\n0,1\n1,2\n");
  CHECK_THROWS_WITH(read_task_set(dir.path / "flat"), Contains("no task folder"));
  dir.write("mixed/t1/a.csv", "t,x,y\n0,1,2\n1,2,3\n");
  dir.write("mixed/t1/b.csv", "t,x,z\n0,1,2\n1,2,3\n");
  CHECK_THROWS_WITH(read_task_folder(dir.path / "mixed/t1"), Contains("b.csv") && Contains("differ"));
  dir.write("mixed2/t1/a.csv", "t,x,y\n0,1,2\n1,2,3\n");
  dir.write("mixed2/t2/a.csv", "t,x\n0,1\n1,2\n");
  CHECK_THROWS_WITH(read_task_set(dir.path / "mixed2"), Contains("t2") && Contains("differ from task 't1'"));
  // The same signals in another order are matched by name, in the first file's (task's) order.
  dir.write("order/t1/a.csv", "t,x,y\n0,1,2\n1,2,3\n");
  dir.write("order/t1/b.csv", "t,y,x\n0,20,10\n1,30,40\n");
  dir.write("order/t2/a.csv", "t,y,x\n0,-2,-1\n1,-3,-4\n");
  const auto ordered = read_task_set(dir.path / "order");
  REQUIRE(ordered.size() == 2);
  for (const auto& t : ordered)
    for (const auto& d : t.demonstrations) CHECK(d.names == std::vector<std::string>{"x", "y"});
  CHECK(ordered[0].demonstrations[1].values == (Eigen::MatrixXd(2, 2) << 10, 20, 40, 30).finished());
  CHECK(ordered[1].demonstrations[0].values == (Eigen::MatrixXd(2, 2) << -1, -2, -4, -3).finished());
  dir.write("order3/t1/a.csv", "t,x,y\n0,1,2\n1,2,3\n");
  dir.write("order3/t1/b.csv", "t,y,x,z\n0,1,2,3\n1,2,3,4\n");
  CHECK_THROWS_WITH(read_task_folder(dir.path / "order3/t1"), Contains("b.csv") && Contains("(y,x,z) differ"));
  CHECK_THROWS_WITH(read_demonstration_csv(dir.path / "nofile.csv"), Contains("cannot open"));
  // Column selection applies to every file of the set.
  const auto xs = read_task_set(dir.path / "set", {"y"});
  CHECK(xs[1].demonstrations[0].names == std::vector<std::string>{"y"});
  CHECK_THROWS_WITH(read_task_set(dir.path / "set", {"w"}), Contains("unknown signal 'w'"));
}

TEST_CASE("hidden files and folders are skipped, and .csv is matched in any case", "[csv]") {
  TempDir dir;
  dir.write("set/reach/demo1.csv", "t,x\n0,1\n1,2\n");
  dir.write("set/reach/DEMO2.CSV", "t,x\n0,3\n1,4\n");
  dir.write("set/reach/demo3.Csv", "t,x\n0,5\n1,6\n");
  // A macOS resource fork beside each file (what unzipping an archive made on a Mac leaves), not a CSV.
  dir.write("set/reach/._demo1.csv", std::string("\0\x05\x16\x07\0\x02Mac OS X", 14));
  dir.write("set/grasp/a.csv", "t,x\n0,7\n2,8\n");
  // A notebook's checkpoint folder holds copies of the files: read, it would be a third task.
  dir.write("set/.ipynb_checkpoints/a-checkpoint.csv", "t,x\n0,7\n2,8\n");
  dir.write("set/reach/.ipynb_checkpoints/demo1-checkpoint.csv", "t,x\n0,1\n1,2\n");
  const auto reach = read_task_folder(dir.path / "set/reach");
  REQUIRE(reach.demonstrations.size() == 3);
  // Natural order compares letters by their code, so upper case comes first.
  CHECK(reach.demonstrations[0].values(0, 0) == 3.0);
  CHECK(reach.demonstrations[0].source.find("DEMO2.CSV") != std::string::npos);
  CHECK(reach.demonstrations[1].values(0, 0) == 1.0);
  CHECK(reach.demonstrations[2].values(0, 0) == 5.0);
  const auto tasks = read_task_set(dir.path / "set");
  REQUIRE(tasks.size() == 2);
  CHECK(tasks[0].name == "grasp");
  CHECK(tasks[1].name == "reach");
  CHECK(tasks[1].demonstrations.size() == 3);
  // Only hidden files: the error says they were skipped.
  dir.write("hidden/t1/.a.csv", "t,x\n0,1\n1,2\n");
  CHECK_THROWS_WITH(read_task_set(dir.path / "hidden"),
                    Catch::Contains("t1") && Catch::Contains("no .csv") && Catch::Contains("1 hidden .csv skipped"));
  // Only hidden folders: no task.
  dir.write("hidden2/.t1/a.csv", "t,x\n0,1\n1,2\n");
  CHECK_THROWS_WITH(read_task_set(dir.path / "hidden2"), Catch::Contains("no task folder"));
}

TEST_CASE("a demonstration replays its samples by linear interpolation, held at both ends", "[csv]") {
  // Uneven times from t = 0.5 s, two signals: x = 2 t', y = t'^2 with t' the time since start.
  const Demonstration d = parse_demonstration_csv("t,x,y\n0.5,0,0\n0.6,0.2,0.01\n0.9,0.8,0.16\n1.5,2,1\n", "replay");
  Eigen::VectorXd v(2);
  for (Eigen::Index k = 0; k < d.samples(); ++k) {  // exact at every recorded sample
    d.value_at(d.time_s(k) - d.time_s(0), v);
    CHECK(v(0) == d.values(k, 0));
    CHECK(v(1) == d.values(k, 1));
  }
  // Between samples: x is linear, so interpolation is exact; y is the chord of the parabola.
  d.value_at(0.25, v);  // between 0.1 s and 0.4 s
  CHECK(v(0) == Approx(0.5).margin(1e-12));
  CHECK(v(1) == Approx(0.01 + (0.25 - 0.1) / 0.3 * (0.16 - 0.01)).margin(1e-12));
  d.value_at(-3.0, v);  // before the start: the first sample
  CHECK(v(0) == 0.0);
  d.value_at(7.0, v);  // after the end: the last sample
  CHECK(v(0) == 2.0);
  CHECK(v(1) == 1.0);
  Eigen::VectorXd wrong(3);
  CHECK_THROWS_WITH(d.value_at(0.1, wrong), Catch::Contains("needs 2 entries"));
  CHECK_THROWS_WITH(d.value_at(std::nan(""), v), Catch::Contains("not finite"));
}

TEST_CASE("mutated CSV texts are read or refused with an Error, and what is read keeps the format's promises",
          "[csv][errors]") {
  const auto demos = test::correlated_demos(2, 3, 5, 2.0, 3.0, 60);
  std::ostringstream base_text;
  base_text << std::setprecision(17) << "t,s0,s1,s2\n";
  for (Eigen::Index k = 0; k < demos[0].samples(); ++k)
    base_text << demos[0].time_s(k) << ',' << demos[0].values(k, 0) << ',' << demos[0].values(k, 1) << ','
              << demos[0].values(k, 2) << '\n';
  const std::string base = base_text.str();
  REQUIRE(parse_demonstration_csv(base, "base.csv").values.isApprox(demos[0].values, 1e-15));
  test::TextMutator mutate(11, "0123456789.-+e \t\r\n,stxn");
  int read = 0, refused = 0, learned = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const std::string text = mutate(base);
    const auto parsed = test::read_or_refused(
        [](const std::string& t, const std::string& source) { return parse_demonstration_csv(t, source); }, text, "mutant.csv", refused);
    if (!parsed) continue;
    const Demonstration& d = *parsed;
    ++read;
    CAPTURE(trial, text);
    REQUIRE(d.samples() >= 2);
    REQUIRE(d.values.rows() == d.samples());
    REQUIRE(d.values.cols() == Eigen::Index(d.names.size()));
    REQUIRE(d.time_s.allFinite());
    REQUIRE(d.values.allFinite());
    REQUIRE((d.time_s.tail(d.samples() - 1) - d.time_s.head(d.samples() - 1)).minCoeff() > 0);
    // What is read is learned with a good demonstration, or refused with a reason.
    std::vector<Demonstration> pair{d, demos[1]};
    try {
      const auto model = learn_promp(pair, LearningSettings{8});
      ++learned;
      for (const double z : {0.0, 0.5, 1.0}) REQUIRE(model.mean_at(z).allFinite());
      REQUIRE(model.weight_covariance().allFinite());
    } catch (const Error&) {
    }
  }
  CHECK(read > 200);  // the mutants reach every outcome
  CHECK(refused > 500);
  CHECK(learned > 100);
}
