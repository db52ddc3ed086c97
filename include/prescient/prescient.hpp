// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Umbrella header: the whole prescient library.
#pragma once

#include <prescient/concepts.hpp>
#include <prescient/io/csv.hpp>
#include <prescient/io/model_file.hpp>
#include <prescient/promp/basis.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/demonstration.hpp>
#include <prescient/promp/learn.hpp>
#include <prescient/promp/promp.hpp>
#include <prescient/status.hpp>
