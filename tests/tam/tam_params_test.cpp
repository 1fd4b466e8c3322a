// TAM parameters: validation messages, strict JSON (unknown keys and wrong types named), the
// canonical JSON round trip and the parameter hash the cache keys on.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "core/diagnostics.h"
#include "tam/tam.h"

namespace inkpass::tam {
namespace {

using nlohmann::json;

// The message of the Failure that parsing `j` throws ("" when it does not throw).
std::string parse_error(const json& j) {
  try {
    tam_params_from_json(j);
  } catch (const Failure& f) {
    EXPECT_EQ(f.exit_code(), ExitCode::usage);
    EXPECT_EQ(f.diagnostic().code, "tam-param");
    const std::string text = f.what();
    EXPECT_EQ(text.find('\n'), std::string::npos) << "one line: " << text;
    return text;
  }
  return "";
}

TEST(TamParams, DefaultsAreValidAndDocumented) {
  const TamParams p;
  EXPECT_TRUE(tam_param_errors(p).empty());
  EXPECT_EQ(p.tones, 6);
  EXPECT_EQ(p.sizes, (std::vector<int>{32, 64, 128, 256}));
  const auto targets = resolved_tone_targets(p);
  ASSERT_EQ(targets.size(), 6u);
  EXPECT_DOUBLE_EQ(targets.front(), 0.10);
  EXPECT_DOUBLE_EQ(targets.back(), 0.75);
  EXPECT_NEAR(targets[1] - targets[0], targets[5] - targets[4], 1e-12);  // evenly spaced
}

TEST(TamParams, BadValuesAreNamed) {
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"tones", 1}}, "tones must be 2.."},
      {{{"sizes", {64, 32}}}, "sizes must increase"},
      {{{"sizes", {32, 48}}}, "powers of two"},
      {{{"sizes", json::array()}}, "at least one level"},
      {{{"width_px", 0}}, "width_px must be > 0"},
      {{{"width_px", -1.5}}, "width_px must be > 0"},
      {{{"length_min", 0.5}, {"length_max", 0.2}}, "stroke lengths"},
      {{{"length_max", 1.5}}, "stroke lengths"},
      {{{"style", "crayon"}}, "'style' must be \"hatch\" or \"stipple\", got \"crayon\""},
      {{{"pool", "grid"}}, "'pool'"},
      {{{"order", "bottom-up"}}, "'order'"},
      {{{"tone_targets", {0.2, 0.1, 0.3, 0.4, 0.5, 0.6}}}, "tone_targets must increase"},
      {{{"tone_targets", {0.2, 0.3}}}, "one value per tone"},
      {{{"tone_targets", {0.2, 0.3, 0.4, 0.5, 0.6, 0.99}}}, "tone_targets must be in (0, 0.95]"},
      {{{"candidates", 0}}, "candidates must be"},
      {{{"style", "stipple"}, {"radius_min_px", 2}, {"radius_max_px", 1}}, "dot radii"},
      {{{"tones", "six"}}, "'tones' must be an integer, got \"six\""},
      {{{"pyramid", 1}}, "'pyramid' must be true or false"},
      {{{"family_fitness", "yes"}}, "'family_fitness' must be true or false"},
      {{{"seed", -3}}, "'seed' must be a non-negative integer"},
  };
  for (const auto& [j, expected] : cases) {
    const std::string message = parse_error(j);
    EXPECT_NE(message.find(expected), std::string::npos) << j.dump() << " -> " << message;
  }
}

TEST(TamParams, UnknownKeysAreNamed) {
  const std::string one = parse_error({{"widht_px", 2}});
  EXPECT_NE(one.find("unknown key 'widht_px'"), std::string::npos) << one;
  const std::string two = parse_error({{"tones", 4}, {"colour", "red"}, {"brush", 3}});
  EXPECT_NE(two.find("unknown keys 'brush', 'colour'"), std::string::npos) << two;
  EXPECT_NE(parse_error(json::array()).find("must be a JSON object"), std::string::npos);
}

TEST(TamParams, JsonRoundTripAndPartialObjects) {
  TamParams p;
  p.tones = 4;
  p.sizes = {16, 32, 64};
  p.style = StrokeStyle::stipple;
  p.pool = CandidatePool::random;
  p.order = GenerationOrder::fine_first;
  p.pyramid = false;
  p.family_fitness = false;
  p.tone_targets = {0.1, 0.2, 0.4, 0.6};
  p.seed = 1234567890123ull;
  EXPECT_EQ(tam_params_from_json(tam_params_to_json(p)), p);
  const TamParams partial = tam_params_from_json({{"width_px", 2.0}, {"seed", 9}});
  TamParams expected;
  expected.width_px = 2.0;
  expected.seed = 9;
  EXPECT_EQ(partial, expected);
  EXPECT_EQ(tam_params_from_json(json::object()), TamParams{});
}

TEST(TamParams, HashFollowsEveryParameter) {
  const TamParams base;
  EXPECT_EQ(tam_params_hash(base), tam_params_hash(TamParams{}));
  std::vector<TamParams> changed(6, base);
  changed[0].seed = 2;
  changed[1].width_px = 1.75;
  changed[2].sizes = {32, 64, 128};
  changed[3].pool = CandidatePool::random;
  changed[4].tone_targets = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
  changed[5].cross_angle_deg = 45;
  for (const auto& c : changed) EXPECT_NE(tam_params_hash(c), tam_params_hash(base));
}

TEST(TamParams, GenerateValidatesToo) {
  TamParams p;
  p.tones = 1;
  EXPECT_THROW(generate_tam(p), Failure);
  EXPECT_THROW(cached_tam(p), Failure);
}

}  // namespace
}  // namespace inkpass::tam
