// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Deterministic mutations of a text, as a fuzzer makes them, for the readers' tests.
#pragma once

#include <prescient/status.hpp>

#include <catch2/catch.hpp>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <utility>

namespace prescient::test {

/// Mutates a text by one to three edits, each one of: cut it short, replace a character, erase a
/// run of up to 30 characters, insert a run of 1 to 5 copies of a character, or repeat a line.
/// Replaced and inserted characters come from `alphabet` (the digits, signs and separators the
/// format is made of, so that most mutants stay close to valid). Seeded: the same seed gives the
/// same mutants.
class TextMutator {
 public:
  TextMutator(std::uint32_t seed, std::string alphabet) : rng_(seed), alphabet_(std::move(alphabet)) {}

  [[nodiscard]] std::string operator()(std::string text) {
    const int edits = 1 + int(rng_() % 3);
    for (int k = 0; k < edits && !text.empty(); ++k) {
      const std::size_t at = rng_() % text.size();
      switch (rng_() % 5) {
        case 0: text.resize(at); break;
        case 1: text[at] = pick(); break;
        case 2: text.erase(at, std::min<std::size_t>(rng_() % 31, text.size() - at)); break;
        case 3: text.insert(at, std::string(1 + rng_() % 5, pick())); break;
        default: {  // the line holding `at` once more, after itself
          const std::size_t before = at == 0 ? std::string::npos : text.rfind('\n', at - 1);
          const std::size_t begin = before == std::string::npos ? 0 : before + 1;
          const std::size_t end = std::min(text.find('\n', at), text.size());
          text.insert(begin, text.substr(begin, end - begin) + "\n");
        }
      }
    }
    return text;
  }

 private:
  char pick() { return alphabet_[rng_() % alphabet_.size()]; }

  std::mt19937 rng_;
  std::string alphabet_;
};

/// What `read(text, source)` returns, or nothing if it throws an Error, which must then name
/// `source` first (checked); each refusal is counted in `refused`. The readers' fuzz tests call
/// it on every mutant.
template <typename Read>
auto read_or_refused(Read&& read, const std::string& text, const std::string& source, int& refused)
    -> std::optional<decltype(read(text, source))> {
  try {
    return read(text, source);
  } catch (const Error& e) {
    ++refused;
    CHECK_THAT(std::string(e.what()), Catch::StartsWith(source));
    return std::nullopt;
  }
}

}  // namespace prescient::test
