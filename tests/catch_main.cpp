// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Catch2 main for the unit tests.
#define CATCH_CONFIG_MAIN
#include <catch2/catch.hpp>
