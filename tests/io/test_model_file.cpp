// SPDX-License-Identifier: BSD-3-Clause
/// @file
/// @brief Tests of the versioned model file: exact round trips and clear errors on bad files.
#include <prescient/io/model_file.hpp>
#include <prescient/promp/conditioner.hpp>
#include <prescient/promp/learn.hpp>

#include "../support/mutation.hpp"
#include "../support/synthetic.hpp"

#include <catch2/catch.hpp>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

using namespace prescient;

TEST_CASE("save then load reproduces the model exactly", "[model_file]") {
  auto demos = test::correlated_demos(4, 3, 71);
  demos[0].names = {"r hand x", "r_hand_y", "com.z"};  // names with spaces and punctuation
  for (auto& d : demos) d.names = demos[0].names;
  const std::pair<Coupling, double> cases[] = {{Coupling::full, 0.0}, {Coupling::per_signal, 0.0}, {Coupling::full, 0.35}};
  for (const auto& [coupling, shrinkage] : cases) {
    LearningSettings s;
    s.bases = 13;
    s.width = 0.0731;
    s.ridge = 3e-9;
    s.coupling = coupling;
    s.coupling_shrinkage = shrinkage;
    s.phase_sigma = 0.0137;
    s.phase_length = 0.61;
    s.amplitude_sigma = 0.083;
    const auto promp = learn_promp(demos, s);
    const auto path = std::filesystem::temp_directory_path() / "prescient_model_roundtrip.txt";
    save_promp(path, promp);
    const auto back = load_promp(path);
    std::filesystem::remove(path);
    const auto& a = promp.parameters();
    const auto& b = back.parameters();
    CHECK(b.basis == a.basis);
    CHECK(b.names == a.names);
    CHECK(b.demo_weights == a.demo_weights);
    CHECK(b.floor_variance == a.floor_variance);
    CHECK(b.noise_variance == a.noise_variance);
    CHECK(b.durations_s == a.durations_s);
    CHECK(b.coupling == a.coupling);
    CHECK(b.ridge == a.ridge);
    CHECK(b.phase_sigma == a.phase_sigma);
    CHECK(b.phase_length == a.phase_length);
    CHECK(b.shrinkage == a.shrinkage);
    CHECK(b.amplitude_sigma == a.amplitude_sigma);
    CHECK(back.deviations() == promp.deviations());
    CHECK(back.weight_covariance() == promp.weight_covariance());
    CHECK(back.mean_at(0.37) == promp.mean_at(0.37));
    CHECK(format_promp(back) == format_promp(promp));
  }
}

TEST_CASE("bad model files give an error naming the line and problem", "[model_file][errors]") {
  const auto promp = learn_promp(test::correlated_demos(2, 2, 1), LearningSettings{4});
  const std::string good = format_promp(promp);
  const auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const auto at = s.find(from);
    REQUIRE(at != std::string::npos);
    return s.replace(at, from.size(), to);
  };
  using Catch::Contains;
  CHECK_NOTHROW(parse_promp(good, "m.txt"));
  CHECK_THROWS_WITH(parse_promp("", "m.txt"), Contains("m.txt") && Contains("unexpected end of file"));
  CHECK_THROWS_WITH(parse_promp("hello 1\n", "m.txt"), Contains("m.txt:1") && Contains("not a prescient model file"));
  const std::string header = "prescient-promp " + std::to_string(model_file_version);
  CHECK_THROWS_WITH(parse_promp(replaced(header, "prescient-promp 7"), "m.txt"),
                    Contains("m.txt:1") && Contains("unsupported model file version 7"));
  CHECK_THROWS_WITH(parse_promp(replaced("phase_variability ", "phase_variability -"), "m.txt"),
                    Contains("m.txt") && Contains("phase_sigma must be >= 0"));
  CHECK_THROWS_WITH(parse_promp(replaced("phase_variability", "phase_variety"), "m.txt"),
                    Contains("m.txt:6") && Contains("phase_variability <sigma> <length>"));
  CHECK_THROWS_WITH(parse_promp(replaced("amplitude_variability ", "amplitude_variability -1"), "m.txt"),
                    Contains("m.txt") && Contains("amplitude_sigma must be >= 0"));
  CHECK_THROWS_WITH(parse_promp(replaced("amplitude_variability", "amplitude"), "m.txt"),
                    Contains("m.txt:7") && Contains("amplitude_variability <sigma>"));
  CHECK_THROWS_WITH(parse_promp(replaced("coupling full", "coupling weird"), "m.txt"), Contains("m.txt:2") && Contains("unknown coupling"));
  CHECK_THROWS_WITH(parse_promp(replaced("coupling_shrinkage 0", "coupling_shrinkage 1.5"), "m.txt"),
                    Contains("m.txt") && Contains("shrinkage must be in [0, 1]"));
  CHECK_THROWS_WITH(parse_promp(replaced("coupling_shrinkage 0", "coupling_strength 0"), "m.txt"),
                    Contains("m.txt:3") && Contains("coupling_shrinkage <lambda>"));
  CHECK_THROWS_WITH(parse_promp(replaced("normalised_gaussian 4", "normalised_gaussian x"), "m.txt"),
                    Contains("m.txt:4") && Contains("'x' is not an integer"));
  CHECK_THROWS_WITH(parse_promp(replaced("signals 2", "signals 3"), "m.txt"), Contains("expected 'signal <name>'"));
  CHECK_THROWS_WITH(parse_promp(replaced("floor_variance", "floor_variance 1"), "m.txt"),
                    Contains("expected 'floor_variance' with 2 values"));
  CHECK_THROWS_WITH(parse_promp(replaced("demonstrations 2", "demonstrations 3"), "m.txt"),
                    Contains("m.txt:16") && Contains("expected 'demo' with 9 values"));
  CHECK_THROWS_WITH(parse_promp(good.substr(0, good.size() - 4), "m.txt"), Contains("unexpected end of file"));
  // Sizes no file of this length could hold are refused before anything is allocated for them
  // (a basis of 4 · 10⁹ functions, or 2 · 10¹² demonstrations, was a std::bad_alloc).
  CHECK_THROWS_WITH(parse_promp(replaced("normalised_gaussian 4", "normalised_gaussian 4000000000"), "m.txt"),
                    Contains("m.txt:4") && Contains("basis of 4000000000 functions") && Contains("cut short or corrupted"));
  CHECK_THROWS_WITH(parse_promp(replaced("demonstrations 2", "demonstrations 2000000000000"), "m.txt"),
                    Contains("m.txt:13") && Contains("2000000000000 demonstrations of 9 values each cannot fit"));
  std::string negative = good;
  const auto at = negative.find("noise_variance ") + std::string("noise_variance ").size();
  negative.insert(at, "-");
  CHECK_THROWS_WITH(parse_promp(negative, "m.txt"), Contains("m.txt") && Contains("noise variance"));
  CHECK_THROWS_WITH(load_promp("/nonexistent/model.txt"), Contains("cannot open model file"));
}

namespace model_file_test {

/// A current model file rewritten as an older version: the header's version replaced, and the
/// lines that start with each of `keys` removed.
std::string as_version(std::string text, int version, const std::vector<std::string>& keys) {
  const std::string header = "prescient-promp " + std::to_string(model_file_version);
  REQUIRE(text.rfind(header, 0) == 0);
  text.replace(0, header.size(), "prescient-promp " + std::to_string(version));
  for (const auto& key : keys) {
    const auto at = text.find("\n" + key + " ");
    REQUIRE(at != std::string::npos);
    text.erase(at + 1, text.find('\n', at + 1) - at);
  }
  return text;
}

}  // namespace model_file_test

TEST_CASE("a version 1 model file loads as the plain ProMP, without phase variability", "[model_file]") {
  LearningSettings s;
  s.bases = 6;
  s.phase_sigma = 0.02;
  const auto with = learn_promp(test::correlated_demos(3, 2, 5), s);
  s.phase_sigma = 0.0;
  const auto plain = learn_promp(test::correlated_demos(3, 2, 5), s);
  const std::string text = model_file_test::as_version(format_promp(with), 1, {"coupling_shrinkage", "phase_variability", "amplitude_variability"});
  const auto old = parse_promp(text, "v1.txt");
  CHECK(old.parameters().phase_sigma == 0.0);
  CHECK(old.latent_dimension() == 3);
  CHECK(old.weight_covariance() == plain.weight_covariance());
  CHECK(with.latent_dimension() > 3);
}

TEST_CASE("a version 2 model file loads with full coupling and no shrinkage", "[model_file]") {
  LearningSettings s;
  s.bases = 6;
  const auto plain = learn_promp(test::correlated_demos(3, 2, 8), s);
  const std::string text = model_file_test::as_version(format_promp(plain), 2, {"coupling_shrinkage", "amplitude_variability"});
  const auto old = parse_promp(text, "v2.txt");
  CHECK(old.parameters().shrinkage == 0.0);
  CHECK(old.weight_covariance() == plain.weight_covariance());
  // A version 2 file has no shrinkage line; a current file without one is an error.
  const std::string current = model_file_test::as_version(format_promp(plain), model_file_version, {"coupling_shrinkage"});
  CHECK_THROWS_WITH(parse_promp(current, "v3.txt"), Catch::Contains("coupling_shrinkage <lambda>"));
}

TEST_CASE("a version 3 model file loads without amplitude variability", "[model_file]") {
  LearningSettings s;
  s.bases = 6;
  const auto plain = learn_promp(test::correlated_demos(3, 2, 9), s);
  s.amplitude_sigma = 0.1;
  const auto with = learn_promp(test::correlated_demos(3, 2, 9), s);
  const auto old = parse_promp(model_file_test::as_version(format_promp(with), 3, {"amplitude_variability"}), "v3.txt");
  CHECK(old.parameters().amplitude_sigma == 0.0);
  CHECK(old.weight_covariance() == plain.weight_covariance());
  CHECK(with.latent_dimension() == plain.latent_dimension() + 1);
  // A current file without the line is an error.
  const std::string current =
      model_file_test::as_version(format_promp(with), model_file_version, {"amplitude_variability"});
  CHECK_THROWS_WITH(parse_promp(current, "v4.txt"), Catch::Contains("amplitude_variability <sigma>"));
}

TEST_CASE("mutated model files are loaded or refused with an Error, and what is loaded conditions to finite values",
          "[model_file][errors]") {
  LearningSettings s;
  s.bases = 6;
  const auto promp = learn_promp(test::correlated_demos(3, 2, 7), s);
  const std::string good = format_promp(promp);
  test::TextMutator mutate(23, "0123456789.-+e \n");
  int loaded = 0, refused = 0, conditioned = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const std::string text = mutate(good);
    const auto model = test::read_or_refused(
        [](const std::string& t, const std::string& source) { return parse_promp(t, source); }, text, "mutant.promp", refused);
    if (!model) continue;
    ++loaded;
    CAPTURE(trial, text);
    REQUIRE(model->weight_covariance().allFinite());
    REQUIRE(model->mean_at(0.5).allFinite());
    // Conditioning either works, to finite values, or says why not (on as many signals as the
    // mutant declares: a signal line repeated with its count is another model).
    ProMPConditioner<double> c(*model);
    const Eigen::VectorXd y = model->mean_at(0.3) + Eigen::VectorXd::Constant(model->signals(), 0.05);
    Eigen::VectorXd out(model->signals());
    const Status observed = c.observe(0.3, y);
    if (is_error(observed)) continue;
    if (const Status predicted = c.mean_at(0.8, out); !is_error(predicted)) {
      ++conditioned;
      REQUIRE(out.allFinite());
    }
  }
  CHECK(loaded > 100);  // the mutants reach both outcomes
  CHECK(refused > 500);
  CHECK(conditioned > 50);
}
