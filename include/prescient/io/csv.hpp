// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Reading demonstrations from CSV files (`t,<signal>...`), one file per demonstration.
#pragma once

#include <prescient/promp/demonstration.hpp>
#include <prescient/status.hpp>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace prescient {

namespace detail {

inline std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

inline std::vector<std::string_view> split_commas(std::string_view line) {
  std::vector<std::string_view> cells;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    cells.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

/// Parses a whole cell as a double; false if it is not entirely a number.
inline bool parse_double(std::string_view cell, double& out) noexcept {
  if (!cell.empty() && cell.front() == '+') cell.remove_prefix(1);
  if (cell.empty()) return false;
  const auto [ptr, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), out);
  return ec == std::errc() && ptr == cell.data() + cell.size();
}

/// "demo2" < "demo10": digit runs compare by value, other characters by their code (so "Demo"
/// sorts before "demo").
inline bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (std::isdigit(static_cast<unsigned char>(a[i])) && std::isdigit(static_cast<unsigned char>(b[j]))) {
      std::size_t i2 = i, j2 = j;
      while (i2 < a.size() && std::isdigit(static_cast<unsigned char>(a[i2]))) ++i2;
      while (j2 < b.size() && std::isdigit(static_cast<unsigned char>(b[j2]))) ++j2;
      std::string_view da(a.data() + i, i2 - i), db(b.data() + j, j2 - j);
      while (da.size() > 1 && da.front() == '0') da.remove_prefix(1);
      while (db.size() > 1 && db.front() == '0') db.remove_prefix(1);
      if (da.size() != db.size()) return da.size() < db.size();
      if (da != db) return da < db;
      i = i2;
      j = j2;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

/// A folder entry the readers skip: its name starts with '.' (macOS `._demo1.csv` resource
/// forks, `.ipynb_checkpoints`, `.git`), as directory listings hide such entries.
inline bool hidden_entry(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  return !name.empty() && name.front() == '.';
}

/// `.csv` in any case (`DEMO1.CSV`, as some recorders and FAT volumes write it).
inline bool csv_extension(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".csv";
}

inline std::string join_names(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) s += (i ? "," : "") + names[i];
  return s;
}

/// Puts d's columns in the order of `names` when d has the same signals in another order (names
/// are unique within a file). False, and d unchanged, if the signals differ.
inline bool order_like(Demonstration& d, const std::vector<std::string>& names) {
  if (d.names == names) return true;
  if (d.names.size() != names.size()) return false;
  std::vector<Eigen::Index> from(names.size());
  for (std::size_t n = 0; n < names.size(); ++n) {
    const auto it = std::find(d.names.begin(), d.names.end(), names[n]);
    if (it == d.names.end()) return false;
    from[n] = Eigen::Index(it - d.names.begin());
  }
  Eigen::MatrixXd values(d.values.rows(), d.values.cols());
  for (std::size_t n = 0; n < names.size(); ++n) values.col(Eigen::Index(n)) = d.values.col(from[n]);
  d.values = std::move(values);
  d.names = names;
  return true;
}

}  // namespace detail

/// Parses a demonstration from CSV text. `source` names it in error messages.
///
/// Format: a header `t,<name>,...` (first column `t`, seconds), then one row per sample with the
/// same number of numeric, finite cells and strictly increasing time; at least two rows. Blank
/// lines are ignored; `\r\n` line ends and a leading UTF-8 byte order mark are accepted.
/// `select` picks signal columns by name, in the given order (empty: all; each name at most
/// once). Throws Error "source:line: problem" on any violation.
[[nodiscard]] inline Demonstration parse_demonstration_csv(std::string_view text, const std::string& source,
                                                           const std::vector<std::string>& select = {}) {
  Demonstration demo;
  demo.source = source;
  std::vector<std::string> header;
  std::vector<Eigen::Index> columns;  // header column index of each selected signal
  std::vector<double> times;
  std::vector<double> values;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  double previous_time = 0.0;
  const auto fail = [&](const std::string& what) -> Error {
    return Error(source + ":" + std::to_string(line_no) + ": " + what);
  };
  // A UTF-8 byte order mark (spreadsheet exports write one) is not part of the header.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") pos = 3;
  while (pos <= text.size()) {
    const std::size_t end = text.find('\n', pos);
    std::string_view line = text.substr(pos, end == std::string_view::npos ? std::string_view::npos : end - pos);
    pos = end == std::string_view::npos ? text.size() + 1 : end + 1;
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (detail::trim(line).empty()) continue;
    const auto cells = detail::split_commas(line);
    if (header.empty()) {
      double probe = 0.0;
      if (detail::parse_double(cells.front(), probe))
        throw fail("missing header: expected 't,<signal>,...' but the first line is numeric");
      if (cells.front() != "t") throw fail("the first header column must be 't', got '" + std::string(cells.front()) + "'");
      if (cells.size() < 2) throw fail("the header names no signal after 't'");
      for (const auto c : cells) {
        if (c.empty()) throw fail("empty column name in the header");
        const std::string name(c);
        if (std::find(header.begin(), header.end(), name) != header.end())
          throw fail("duplicate column name '" + name + "' in the header");
        header.push_back(name);
      }
      if (select.empty()) {
        for (std::size_t i = 1; i < header.size(); ++i) columns.push_back(Eigen::Index(i));
      } else {
        for (auto s_it = select.begin(); s_it != select.end(); ++s_it) {
          const std::string& s = *s_it;
          if (std::find(select.begin(), s_it, s) != s_it) throw fail("signal '" + s + "' is selected twice");
          const auto it = std::find(header.begin() + 1, header.end(), s);
          if (it == header.end())
            throw fail("unknown signal '" + s + "' (the file has: " +
                       detail::join_names(std::vector<std::string>(header.begin() + 1, header.end())) + ")");
          columns.push_back(Eigen::Index(it - header.begin()));
        }
      }
      for (const auto c : columns) demo.names.push_back(header[std::size_t(c)]);
      continue;
    }
    if (cells.size() != header.size())
      throw fail("ragged row: " + std::to_string(cells.size()) + " cells, expected " + std::to_string(header.size()));
    std::vector<double> row(cells.size());
    for (std::size_t i = 0; i < cells.size(); ++i) {
      if (!detail::parse_double(cells[i], row[i]))
        throw fail("column '" + header[i] + "': '" + std::string(cells[i]) + "' is not a number");
      if (!std::isfinite(row[i])) throw fail("column '" + header[i] + "': value is not finite (" + std::string(cells[i]) + ")");
    }
    if (!times.empty() && !(row[0] > previous_time))
      throw fail("time " + std::string(cells[0]) + " is not greater than the previous time");
    previous_time = row[0];
    times.push_back(row[0]);
    for (const auto c : columns) values.push_back(row[std::size_t(c)]);
  }
  if (header.empty()) throw Error(source + ": empty file (expected a header 't,<signal>,...' and data rows)");
  if (times.size() < 2)
    throw Error(source + ": needs at least 2 data rows, got " + std::to_string(times.size()));
  const Eigen::Index t = Eigen::Index(times.size());
  const Eigen::Index n = Eigen::Index(columns.size());
  demo.time_s = Eigen::Map<const Eigen::VectorXd>(times.data(), t);
  demo.values = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(values.data(), t, n);
  return demo;
}

/// Reads one demonstration CSV file; see parse_demonstration_csv().
[[nodiscard]] inline Demonstration read_demonstration_csv(const std::filesystem::path& path,
                                                          const std::vector<std::string>& select = {}) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open file");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_demonstration_csv(text, path.string(), select);
}

/// Reads every `*.csv` of a folder (natural order: demo2 before demo10; the extension in any
/// case) as one task named after the folder. Hidden files (a name starting with '.') are skipped.
/// All files must have the same signals, in any order: columns are matched by name and put in the
/// first file's order. Throws on a missing folder, no CSV, or other signals.
[[nodiscard]] inline Task read_task_folder(const std::filesystem::path& dir, const std::vector<std::string>& select = {}) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": not a folder");
  std::vector<std::string> files;
  std::size_t hidden = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || !detail::csv_extension(e.path())) continue;
    if (detail::hidden_entry(e.path())) ++hidden;
    else files.push_back(e.path().filename().string());
  }
  if (files.empty())
    throw Error(dir.string() + ": task folder has no .csv demonstration" +
                (hidden ? " (" + std::to_string(hidden) + " hidden .csv skipped: names starting with '.')" : std::string()));
  std::sort(files.begin(), files.end(), detail::natural_less);
  Task task;
  task.name = dir.filename().string();
  if (task.name.empty()) task.name = dir.parent_path().filename().string();
  for (const auto& f : files) {
    task.demonstrations.push_back(read_demonstration_csv(dir / f, select));
    auto& d = task.demonstrations.back();
    if (!detail::order_like(d, task.demonstrations.front().names))
      throw Error(d.source + ": signals (" + detail::join_names(d.names) + ") differ from " +
                  task.demonstrations.front().source + " (" + detail::join_names(task.demonstrations.front().names) + ")");
  }
  return task;
}

/// Reads a data set laid out as `DIR/<task>/<demo>.csv`: every sub-folder is a task (natural
/// order), except hidden ones (a name starting with '.', such as `.ipynb_checkpoints`, whose
/// copies of the demonstrations would otherwise be read as one more task). All tasks must have the same signals, in any order (matched by name, put in the first
/// task's order). Throws on a missing folder, no task, a task without demonstrations, or other
/// signals.
[[nodiscard]] inline std::vector<Task> read_task_set(const std::filesystem::path& dir,
                                                     const std::vector<std::string>& select = {}) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw Error(dir.string() + ": data folder does not exist");
  std::vector<std::string> subdirs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_directory() && !detail::hidden_entry(e.path())) subdirs.push_back(e.path().filename().string());
  if (subdirs.empty()) throw Error(dir.string() + ": no task folder (expected DIR/<task>/<demo>.csv)");
  std::sort(subdirs.begin(), subdirs.end(), detail::natural_less);
  std::vector<Task> tasks;
  for (const auto& s : subdirs) {
    tasks.push_back(read_task_folder(dir / s, select));
    const auto names = tasks.back().demonstrations.front().names;
    const auto& first = tasks.front().demonstrations.front().names;
    bool same = true;
    for (auto& d : tasks.back().demonstrations) same = same && detail::order_like(d, first);
    if (!same)
      throw Error((dir / s).string() + ": task signals (" + detail::join_names(names) + ") differ from task '" +
                  tasks.front().name + "' (" + detail::join_names(first) + ")");
  }
  return tasks;
}

}  // namespace prescient
