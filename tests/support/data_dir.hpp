// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Where the recorded datasets are (tests that use them skip when absent).
#pragma once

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
