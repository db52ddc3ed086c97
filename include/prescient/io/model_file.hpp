// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Versioned text files for learned ProMPs and task sets; saving then loading reproduces
/// the model exactly.
#pragma once

#include <prescient/promp/promp.hpp>
#include <prescient/recognition/task_set.hpp>
#include <prescient/status.hpp>

#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <new>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace prescient {

/// Current model file format version (2 adds the phase variability, 3 the coupling shrinkage,
/// 4 the amplitude variability; older files still load, without what they lack).
inline constexpr int model_file_version = 4;
/// Current task set file format version.
inline constexpr int task_set_file_version = 1;

namespace detail {

inline std::string format_double(double v) {
  char buf[64];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);  // shortest exact round trip
  return std::string(buf, ptr);
}

/// The whole of the file at `path`; Error "<path>: cannot open <what>" if it cannot be read.
inline std::string read_text(const std::filesystem::path& path, const char* what) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open " + what);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

/// Writes `text` to the file at `path`, replacing it; Error if it cannot be opened or written.
inline void write_text(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw Error(path.string() + ": cannot open for writing");
  out << text;
  if (!out) throw Error(path.string() + ": write failed");
}

class LineReader {
 public:
  LineReader(std::string text, std::string source) : text_(std::move(text)), source_(std::move(source)) {}
  /// Next non-empty line split into whitespace-separated tokens; throws at end of file.
  std::vector<std::string> next(const char* expected) {
    while (pos_ < text_.size()) {
      const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
      std::string line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      last_ = line;
      std::istringstream ss(line);
      std::vector<std::string> tok;
      for (std::string t; ss >> t;) tok.push_back(t);
      if (!tok.empty()) return tok;
    }
    throw Error(source_ + ": unexpected end of file, expected " + expected);
  }
  /// Characters not yet read: a bound on how many values the rest can hold (two characters
  /// each at least, a digit and a separator), checked before a size read from the file is used
  /// to allocate.
  [[nodiscard]] std::size_t remaining() const noexcept { return pos_ < text_.size() ? text_.size() - pos_ : 0; }
  /// The raw text after the first token of the last line (for names with spaces).
  [[nodiscard]] std::string rest_of_last_line() const {
    const std::size_t first = last_.find_first_not_of(" \t");
    const std::size_t space = last_.find_first_of(" \t", first);
    if (space == std::string::npos) return {};
    const std::size_t start = last_.find_first_not_of(" \t", space);
    return start == std::string::npos ? std::string() : last_.substr(start);
  }
  [[nodiscard]] Error error(const std::string& what) const {
    return Error(source_ + ":" + std::to_string(line_) + ": " + what);
  }
  double number(const std::string& tok) const {
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || ptr != tok.data() + tok.size()) throw error("'" + tok + "' is not a number");
    return v;
  }
  long integer(const std::string& tok) const {
    long v = 0;
    const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (ec != std::errc() || ptr != tok.data() + tok.size()) throw error("'" + tok + "' is not an integer");
    return v;
  }
  std::vector<std::string> expect(const char* key, std::size_t count, const char* form) {
    auto tok = next(form);
    if (tok.front() != key || tok.size() != count) throw error(std::string("expected '") + form + "'");
    return tok;
  }

 private:
  std::string text_, source_, last_;
  std::size_t pos_ = 0, line_ = 0;
};

}  // namespace detail

/// Writes a model as versioned text. All numbers use the shortest decimal form that reads back
/// to the identical double, so save → load reproduces the model bit for bit.
template <typename Scalar, int Bases>
std::string format_promp(const ProMP<Scalar, Bases>& model) {
  const auto& p = model.parameters();
  std::string s;
  s += "prescient-promp " + std::to_string(model_file_version) + "\n";
  s += std::string("coupling ") + (p.coupling == Coupling::full ? "full" : "per_signal") + "\n";
  s += "coupling_shrinkage " + detail::format_double(double(p.shrinkage)) + "\n";
  s += "basis normalised_gaussian " + std::to_string(p.basis.size()) + " " + detail::format_double(double(p.basis.width())) + "\n";
  s += "ridge " + detail::format_double(double(p.ridge)) + "\n";
  s += "phase_variability " + detail::format_double(double(p.phase_sigma)) + " " +
       detail::format_double(double(p.phase_length)) + "\n";
  s += "amplitude_variability " + detail::format_double(double(p.amplitude_sigma)) + "\n";
  s += "signals " + std::to_string(p.names.size()) + "\n";
  for (const auto& n : p.names) {
    if (n.empty() || n.find('\n') != std::string::npos) throw Error("format_promp: signal names must be non-empty single lines");
    s += "signal " + n + "\n";
  }
  const auto row = [&](const char* key, const auto& v) {
    s += key;
    for (Eigen::Index i = 0; i < Eigen::Index(v.size()); ++i) s += " " + detail::format_double(double(v[std::size_t(i)]));
    s += "\n";
  };
  row("floor_variance", std::vector<Scalar>(p.floor_variance.data(), p.floor_variance.data() + p.floor_variance.size()));
  row("noise_variance", std::vector<Scalar>(p.noise_variance.data(), p.noise_variance.data() + p.noise_variance.size()));
  s += "demonstrations " + std::to_string(p.demo_weights.cols()) + "\n";
  for (Eigen::Index i = 0; i < p.demo_weights.cols(); ++i) {
    s += "demo " + detail::format_double(double(p.durations_s[std::size_t(i)]));
    for (Eigen::Index k = 0; k < p.demo_weights.rows(); ++k) s += " " + detail::format_double(double(p.demo_weights(k, i)));
    s += "\n";
  }
  s += "end\n";
  return s;
}

/// Saves a model to a file (see format_promp()).
template <typename Scalar, int Bases>
void save_promp(const std::filesystem::path& path, const ProMP<Scalar, Bases>& model) {
  detail::write_text(path, format_promp(model));
}

namespace detail {

/// Reads one model from `r`, from its 'prescient-promp <version>' line to its 'end' (errors as
/// parse_promp's; `source` names the file).
template <typename Scalar, int Bases>
[[nodiscard]] ProMP<Scalar, Bases> read_promp(LineReader& r, const std::string& source) {
  auto tok = r.next("'prescient-promp <version>'");
  if (tok.size() != 2 || tok[0] != "prescient-promp") throw r.error("not a prescient model file (expected 'prescient-promp <version>')");
  const long version = r.integer(tok[1]);
  if (version < 1 || version > model_file_version)
    throw r.error("unsupported model file version " + tok[1] + " (this build reads 1 to " +
                  std::to_string(model_file_version) + ")");
  tok = r.expect("coupling", 2, "coupling full|per_signal");
  Coupling coupling;
  if (tok[1] == "full") coupling = Coupling::full;
  else if (tok[1] == "per_signal") coupling = Coupling::per_signal;
  else throw r.error("unknown coupling '" + tok[1] + "'");
  double shrinkage = 0;  // versions 1 and 2: no coupling shrinkage
  if (version >= 3) {
    tok = r.expect("coupling_shrinkage", 2, "coupling_shrinkage <lambda>");
    shrinkage = r.number(tok[1]);
  }
  tok = r.expect("basis", 4, "basis normalised_gaussian <m> <width>");
  if (tok[1] != "normalised_gaussian") throw r.error("unknown basis '" + tok[1] + "'");
  const long m = r.integer(tok[2]);
  const double width = r.number(tok[3]);
  if (m < 2 || !(width > 0)) throw r.error("basis needs m >= 2 and width > 0");
  if (double(m) > double(r.remaining()) / 2)  // every demo line holds at least m values
    throw r.error("basis of " + tok[2] + " functions: the rest of the file (" + std::to_string(r.remaining()) +
                  " characters) cannot hold a demonstration's weights; cut short or corrupted?");
  typename ProMP<Scalar, Bases>::Basis basis = [&] {
    try {
      return typename ProMP<Scalar, Bases>::Basis(m, Scalar(width));
    } catch (const Error& e) {
      throw r.error(e.what());
    }
  }();
  tok = r.expect("ridge", 2, "ridge <lambda>");
  const double ridge = r.number(tok[1]);
  double phase_sigma = 0, phase_length = 1;  // version 1 files: no phase variability
  if (version >= 2) {
    tok = r.expect("phase_variability", 3, "phase_variability <sigma> <length>");
    phase_sigma = r.number(tok[1]);
    phase_length = r.number(tok[2]);
  }
  double amplitude_sigma = 0;  // versions 1 to 3: no amplitude variability
  if (version >= 4) {
    tok = r.expect("amplitude_variability", 2, "amplitude_variability <sigma>");
    amplitude_sigma = r.number(tok[1]);
  }
  tok = r.expect("signals", 2, "signals <N>");
  const long n = r.integer(tok[1]);
  if (n < 1) throw r.error("need at least one signal");
  std::vector<std::string> names;
  for (long i = 0; i < n; ++i) {
    tok = r.next("'signal <name>'");
    if (tok[0] != "signal" || tok.size() < 2) throw r.error("expected 'signal <name>'");
    names.push_back(r.rest_of_last_line());
  }
  const auto values = [&](const char* key, std::size_t count) {
    auto t = r.next(key);
    if (t[0] != key || t.size() != count + 1)
      throw r.error(std::string("expected '") + key + "' with " + std::to_string(count) + " values");
    typename ProMP<Scalar, Bases>::Vector v(static_cast<Eigen::Index>(count));
    for (std::size_t i = 0; i < count; ++i) v(Eigen::Index(i)) = Scalar(r.number(t[i + 1]));
    return v;
  };
  auto floor = values("floor_variance", std::size_t(n));
  auto noise = values("noise_variance", std::size_t(n));
  tok = r.expect("demonstrations", 2, "demonstrations <D>");
  const long d = r.integer(tok[1]);
  if (d < 1) throw r.error("need at least one demonstration");
  if (double(d) * double(n * m + 1) > double(r.remaining()) / 2)
    throw r.error(std::to_string(d) + " demonstrations of " + std::to_string(n * m + 1) +
                  " values each cannot fit in the rest of the file (" + std::to_string(r.remaining()) +
                  " characters); cut short or corrupted?");
  typename ProMP<Scalar, Bases>::Matrix w(n * m, d);
  std::vector<Scalar> durations;
  for (long i = 0; i < d; ++i) {
    auto v = values("demo", std::size_t(n * m + 1));
    durations.push_back(v(0));
    w.col(i) = v.tail(n * m);
  }
  tok = r.next("'end'");
  if (tok[0] != "end") throw r.error("expected 'end' after " + std::to_string(d) + " demonstrations");
  try {
    return ProMP<Scalar, Bases>(
        typename ProMP<Scalar, Bases>::Parameters{basis, names, w, floor, noise, durations, coupling, Scalar(ridge),
                                                  Scalar(phase_sigma), Scalar(phase_length), Scalar(shrinkage),
                                                  Scalar(amplitude_sigma)});
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  } catch (const std::bad_alloc&) {  // sizes the file can hold, a weight covariance memory cannot
    throw Error(source + ": not enough memory for a model of " + std::to_string(n) + (n == 1 ? " signal x " : " signals x ") +
                std::to_string(m) + " basis functions (a weight covariance of " + std::to_string(n * m) + "^2 values)");
  }
}

}  // namespace detail

/// Parses a model file's text. Throws Error "source:line: problem" on any malformed content,
/// an unsupported version, or values that do not make a valid model.
template <typename Scalar = double, int Bases = Eigen::Dynamic>
[[nodiscard]] ProMP<Scalar, Bases> parse_promp(std::string text, const std::string& source) {
  detail::LineReader r(std::move(text), source);
  return detail::read_promp<Scalar, Bases>(r, source);
}

/// Loads a model saved by save_promp().
template <typename Scalar = double, int Bases = Eigen::Dynamic>
[[nodiscard]] ProMP<Scalar, Bases> load_promp(const std::filesystem::path& path) {
  return parse_promp<Scalar, Bases>(detail::read_text(path, "model file"), path.string());
}

/// Writes a task set as one versioned text file: its table size, then each task's name and
/// model (format_promp()) in the set's order. Loading it (load_task_set()) gives the same task
/// set, so a predictor built on it predicts to the bit as one built on the original: learn
/// offline, save, and load on the robot at start-up.
template <typename Scalar, int Bases>
std::string format_task_set(const TaskSet<Scalar, Bases>& tasks) {
  std::string s = "prescient-task-set " + std::to_string(task_set_file_version) + "\n";
  s += "table_size " + std::to_string(tasks.table_size()) + "\n";
  s += "tasks " + std::to_string(tasks.tasks()) + "\n";
  for (Eigen::Index k = 0; k < tasks.tasks(); ++k) {
    const std::string& name = tasks.name(k);
    if (name.empty() || name.find_first_of("\n\r") != std::string::npos || name.front() == ' ' || name.front() == '\t' ||
        name.back() == ' ' || name.back() == '\t')
      throw Error("format_task_set: task names must be non-empty single lines without surrounding blanks (task " +
                  std::to_string(k) + ")");
    s += "task " + name + "\n";
    s += format_promp(tasks.model(k));
  }
  return s;
}

/// Saves a task set to a file (see format_task_set()).
template <typename Scalar, int Bases>
void save_task_set(const std::filesystem::path& path, const TaskSet<Scalar, Bases>& tasks) {
  detail::write_text(path, format_task_set(tasks));  // formatted first: a bad name leaves the file as it was
}

/// Parses a task set file's text. Throws Error "source:line: problem" on malformed content, an
/// unsupported version, a task named twice, a model file's errors (with their line in this
/// file), or models that do not make a task set (other signals than the first task's).
template <typename Scalar = double, int Bases = Eigen::Dynamic>
[[nodiscard]] TaskSet<Scalar, Bases> parse_task_set(std::string text, const std::string& source) {
  detail::LineReader r(std::move(text), source);
  auto tok = r.next("'prescient-task-set <version>'");
  if (tok.size() != 2 || tok[0] != "prescient-task-set")
    throw r.error("not a prescient task set file (expected 'prescient-task-set <version>')");
  const long version = r.integer(tok[1]);
  if (version < 1 || version > task_set_file_version)
    throw r.error("unsupported task set file version " + tok[1] + " (this build reads 1 to " +
                  std::to_string(task_set_file_version) + ")");
  tok = r.expect("table_size", 2, "table_size <points>");
  const long table_size = r.integer(tok[1]);
  if (table_size < 2 || table_size > 1000000) throw r.error("table_size must be from 2 to 1000000");
  tok = r.expect("tasks", 2, "tasks <K>");
  const long k = r.integer(tok[1]);
  if (k < 1) throw r.error("need at least one task");
  if (double(k) > double(r.remaining()) / 20)  // every task holds its name and a model
    throw r.error(tok[1] + " tasks cannot fit in the rest of the file; cut short or corrupted?");
  std::vector<ProMP<Scalar, Bases>> models;
  std::vector<std::string> names;
  for (long i = 0; i < k; ++i) {
    tok = r.next("'task <name>'");
    if (tok[0] != "task" || tok.size() < 2) throw r.error("expected 'task <name>' (task " + std::to_string(i + 1) + " of " + std::to_string(k) + ")");
    std::string name = r.rest_of_last_line();
    if (std::find(names.begin(), names.end(), name) != names.end()) throw r.error("task '" + name + "' is named twice");
    models.push_back(detail::read_promp<Scalar, Bases>(r, source + " (task '" + name + "')"));
    names.push_back(std::move(name));
  }
  try {
    return TaskSet<Scalar, Bases>(std::move(models), std::move(names), Eigen::Index(table_size));
  } catch (const Error& e) {
    throw Error(source + ": " + e.what());
  }
}

/// Loads a task set saved by save_task_set().
template <typename Scalar = double, int Bases = Eigen::Dynamic>
[[nodiscard]] TaskSet<Scalar, Bases> load_task_set(const std::filesystem::path& path) {
  return parse_task_set<Scalar, Bases>(detail::read_text(path, "task set file"), path.string());
}

}  // namespace prescient
