// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Learned task sets of the synthetic shapes, for unit tests.
#pragma once

#include <prescient/promp/learn.hpp>
#include <prescient/recognition/task_set.hpp>

#include "synthetic.hpp"

#include <string>
#include <vector>

namespace prescient::test {

/// Shapes 0 … count − 1 of shape_demos() (5 demonstrations of 2–3 s each of `signals` signals,
/// shape k from seed + k), learned, named "a", "b", ….
inline TaskSet<double> shape_tasks(int count, std::uint32_t seed, int signals) {
  std::vector<ProMP<double>> models;
  std::vector<std::string> names;
  for (int k = 0; k < count; ++k) {
    models.push_back(learn_promp(shape_demos(k, 5, seed + std::uint32_t(k), 2.0, 3.0, signals)));
    names.emplace_back(1, char('a' + k));
  }
  return TaskSet<double>(std::move(models), std::move(names));
}

}  // namespace prescient::test
