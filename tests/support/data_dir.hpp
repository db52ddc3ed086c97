// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Where the recorded datasets are (tests that use them skip when absent).
#pragma once

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace prescient::test {
/// `$PRESCIENT_DATA_DIR`, else the `../shared/data` folder beside the source tree.
inline std::filesystem::path data_dir() {
  if (const char* env = std::getenv("PRESCIENT_DATA_DIR")) return env;
#ifdef PRESCIENT_DEFAULT_DATA_DIR
  return PRESCIENT_DEFAULT_DATA_DIR;
#else
  return "../shared/data";
#endif
}
}  // namespace prescient::test

/// First statement of a test that needs the recorded data: when it is absent the test prints
/// the PRESCIENT_SKIP marker (CTest then reports it as skipped) and returns.
#define PRESCIENT_REQUIRE_DATA()                                                                            \
  do {                                                                                                      \
    if (!std::filesystem::is_directory(::prescient::test::data_dir())) {                                    \
      std::printf("PRESCIENT_SKIP: recorded data not found at %s\n", ::prescient::test::data_dir().c_str()); \
      return;                                                                                               \
    }                                                                                                       \
  } while (false)
