// The stream hub writes telemetry samples with wire::append_json, not through a json value:
// what a client parses must be what to_json() gives, for any number the loop can produce.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "telerobot/wire/json_io.hpp"

using namespace telerobot;
using nlohmann::json;

namespace {

control::TelemetrySample sample_with(const std::array<double, 13>& v, uint64_t cycle,
                                     control::ControllerState state) {
  control::TelemetrySample s;
  s.cycle = cycle;
  s.t_s = v[0];
  for (std::size_t i = 0; i < 3; ++i) {
    s.q[i] = v[1 + i];
    s.q_ref[i] = v[4 + i];
    s.x[static_cast<Eigen::Index>(i)] = v[7 + i];
    s.x_ref[static_cast<Eigen::Index>(i)] = v[10 + i];
  }
  s.controller = state;
  return s;
}

std::string written(const control::TelemetrySample& s) {
  std::string out = "prefix,";  // appends, and leaves what was there
  wire::append_json(s, out);
  EXPECT_EQ(out.substr(0, 7), "prefix,");
  return out.substr(7);
}

}  // namespace

TEST(TelemetryJson, ParsesToWhatToJsonGivesForRandomSamples) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> uniform(-4.0, 4.0);
  std::uniform_int_distribution<int> exponent(-320, 300);
  const control::ControllerState states[] = {
      control::ControllerState::idle,    control::ControllerState::running,
      control::ControllerState::holding, control::ControllerState::stopping,
      control::ControllerState::estop,   control::ControllerState::fault};
  for (int n = 0; n < 20000; ++n) {
    std::array<double, 13> v{};
    for (double& x : v) {
      // Ordinary values mostly, and now and then any magnitude (subnormals included).
      x = (n % 7 == 0) ? uniform(rng) * std::pow(10.0, exponent(rng)) : uniform(rng);
    }
    const auto s = sample_with(v, rng(), states[n % 6]);
    const json parsed = json::parse(written(s));
    const json expected = wire::to_json(s);
    ASSERT_EQ(parsed, expected) << written(s);
    ASSERT_EQ(parsed.dump(), expected.dump());  // the same types too (no double read back as an integer)
    // Bit for bit, not only equal: the text reads back as the same double.
    ASSERT_EQ(parsed["t"].get<double>(), s.t_s);
    ASSERT_EQ(parsed["x_ref"][2].get<double>(), s.x_ref.z());
  }
}

TEST(TelemetryJson, EdgeNumbersStayValidJson) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const auto s = sample_with({0.0, -0.0, 1.0, 2.0, inf, -inf, nan, 1e-310, std::numeric_limits<double>::max(),
                              std::numeric_limits<double>::lowest(), 5e-324, 123456789.125, -0.001},
                             UINT64_MAX, control::ControllerState::estop);
  const std::string text = written(s);
  const json parsed = json::parse(text);  // throws on invalid JSON
  // As text: to_json() holds the NaN itself (never equal to anything), dump() writes null.
  EXPECT_EQ(parsed.dump(), wire::to_json(s).dump()) << text;
  EXPECT_TRUE(parsed["q_ref"][0].is_null());  // non-finite numbers are null, as to_json().dump() writes them
  EXPECT_TRUE(parsed["q_ref"][2].is_null());
  EXPECT_EQ(parsed["cycle"].get<uint64_t>(), UINT64_MAX);
  EXPECT_EQ(parsed["controller"], "estop");
  EXPECT_TRUE(std::signbit(parsed["q"][0].get<double>()));
  EXPECT_EQ(parsed["x_ref"][0].get<double>(), 5e-324);
  // Doubles are written as doubles, as to_json().dump() writes them.
  EXPECT_NE(text.find(R"("q":[-0.0,1.0,2.0])"), std::string::npos) << text;
  EXPECT_NE(text.find(R"("t":0.0,)"), std::string::npos) << text;
}
