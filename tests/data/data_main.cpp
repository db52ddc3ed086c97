// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Main of the tests on recorded data: exits with 77 (CTest "skipped") when the data is absent.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "../support/data_dir.hpp"

#include <cstdio>
#include <cstring>
#include <filesystem>

int main(int argc, char** argv) {
  bool listing = false;
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--list", 6) == 0) listing = true;
  if (!listing && !std::filesystem::is_directory(prescient::test::data_dir())) {
    std::printf("recorded data not found at %s: skipped\n", prescient::test::data_dir().string().c_str());
    return 77;
  }
  return Catch::Session().run(argc, argv);
}
