// Loading and validation of config/robot.json.
#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "telerobot/arm/robot_config.hpp"
#include "telerobot/error.hpp"

namespace telerobot::arm {
namespace {

constexpr const char* kConfigFile = TELEROBOT_SOURCE_DIR "/config/robot.json";

nlohmann::json shipped_json() {
  std::ifstream in(kConfigFile);
  return nlohmann::json::parse(in);
}

// The message of the Error that parsing `document` throws; fails the test if none.
std::string error_of(const nlohmann::json& document) {
  try {
    RobotConfig::from_json_text(document.dump());
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::invalid);
    EXPECT_EQ(e.code(), "invalid_config");
    return e.what();
  }
  ADD_FAILURE() << "no error for " << document.dump();
  return {};
}

TEST(RobotConfig, LoadsTheShippedConfig) {
  const RobotConfig config = RobotConfig::load(kConfigFile);
  EXPECT_EQ(config.name, "mk3s-sim");
  EXPECT_DOUBLE_EQ(config.control_period_s, 0.001);
  EXPECT_DOUBLE_EQ(config.shoulder_height_m, 0.25);
  EXPECT_DOUBLE_EQ(config.upper_arm_m, 0.25);
  EXPECT_DOUBLE_EQ(config.forearm_m, 0.25);
  EXPECT_EQ(config.joints[0].name, "waist");
  EXPECT_EQ(config.joints[1].name, "shoulder");
  EXPECT_EQ(config.joints[2].name, "elbow");
  EXPECT_EQ(config.joints[0].axis, "yaw");
  EXPECT_LT(config.joints[2].max, 0.0);  // elbow-up branch only
  EXPECT_DOUBLE_EQ(config.home[1], 1.0471975511965976);
  EXPECT_EQ(config.dynamics.physics_substeps, 4);
  EXPECT_DOUBLE_EQ(config.dynamics.torque_limit_n_m[2], 30.0);
  EXPECT_EQ(config.servo.encoder_counts_per_rev, 819200);
  EXPECT_EQ(config.servo.dac_bits, 16);
  EXPECT_EQ(config.servo.max_dac_code(), 32767);
  EXPECT_DOUBLE_EQ(config.servo.rad_s_per_code(), 2.0 / 32767.0);
  EXPECT_GT(config.servo.amplifier_integral_gain_n_m_per_rad[0], 0.0);
  EXPECT_EQ(config.max_velocity(), (JointArray{1.5, 1.5, 1.5}));
  EXPECT_EQ(config.max_acceleration(), (JointArray{5.0, 5.0, 5.0}));
  EXPECT_EQ(config.joint_min()[1], config.joints[1].min);
  EXPECT_EQ(config.joint_max()[2], config.joints[2].max);
}

TEST(RobotConfig, FromJsonTextMatchesLoad) {
  const RobotConfig a = RobotConfig::load(kConfigFile);
  const RobotConfig b = RobotConfig::from_json_text(shipped_json().dump());
  EXPECT_EQ(a.home, b.home);
  EXPECT_EQ(a.servo.kp_per_s, b.servo.kp_per_s);
  EXPECT_EQ(a.dynamics.armature_kg_m2, b.dynamics.armature_kg_m2);
}

TEST(RobotConfig, MissingFileNamesTheFile) {
  try {
    RobotConfig::load("/nonexistent/robot.json");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::invalid);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/robot.json"), std::string::npos);
  }
}

TEST(RobotConfig, MalformedJsonIsInvalid) {
  EXPECT_THROW(RobotConfig::from_json_text("{\"name\": "), Error);
  EXPECT_THROW(RobotConfig::from_json_text("[1, 2]"), Error);
}

// Every object member of the shipped file, as (JSON pointer, the path the loader reports).
void collect_fields(const nlohmann::json& value, const std::string& pointer, const std::string& dotted,
                    std::vector<std::pair<std::string, std::string>>& out) {
  if (value.is_object()) {
    for (const auto& [key, child] : value.items()) {
      const std::string child_dotted = dotted.empty() ? key : dotted + "." + key;
      out.emplace_back(pointer + "/" + key, child_dotted);
      collect_fields(child, pointer + "/" + key, child_dotted, out);
    }
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      if (value[i].is_object()) {
        collect_fields(value[i], pointer + "/" + std::to_string(i), dotted + "[" + std::to_string(i) + "]",
                       out);
      }
    }
  }
}

// Every field of the shipped file is required: removing any one gives an error naming it.
TEST(RobotConfig, EveryMissingFieldIsNamed) {
  const nlohmann::json shipped = shipped_json();
  std::vector<std::pair<std::string, std::string>> fields;
  collect_fields(shipped, "", "", fields);
  int checked = 0;
  for (const auto& [pointer, dotted] : fields) {
    if (dotted == "description") continue;                            // documentation only
    if (dotted == "safety" || dotted == "safety.keep_out") continue;  // optional: no zones, no keep-outs
    const nlohmann::json::json_pointer path(pointer);
    nlohmann::json document = shipped;
    document.at(path.parent_pointer()).erase(path.back());
    const std::string message = error_of(document);
    EXPECT_NE(message.find("field '" + dotted + "' is missing"), std::string::npos)
        << pointer << ": " << message;
    ++checked;
  }
  EXPECT_GT(checked, 40);
}

TEST(RobotConfig, MissingJointFieldNamesTheJointIndex) {
  nlohmann::json document = shipped_json();
  document["joints"][1].erase("max");
  EXPECT_NE(error_of(document).find("field 'joints[1].max' is missing"), std::string::npos)
      << error_of(document);
}

TEST(RobotConfig, BadTypesAreNamed) {
  struct Case {
    const char* pointer;
    nlohmann::json value;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {"/control_period_s", "fast", "field 'control_period_s' must be a number"},
      {"/links/upper_arm_m", nullptr, "field 'links.upper_arm_m' must be a number"},
      {"/joints/2/min", true, "field 'joints[2].min' must be a number"},
      {"/joints/0/name", 3, "field 'joints[0].name' must be a string"},
      {"/dynamics/physics_substeps", 2.5, "field 'dynamics.physics_substeps' must be an integer"},
      {"/dynamics/armature_kg_m2", nlohmann::json::array({1, 2}),
       "field 'dynamics.armature_kg_m2' must be an array"},
      {"/dynamics/torque_limit_n_m/1", "x", "field 'dynamics.torque_limit_n_m[1]' must be a number"},
      {"/servo/dac_bits", "16", "field 'servo.dac_bits' must be an integer"},
      {"/links", 0.25, "field 'links' must be an object"},
      {"/joints", nlohmann::json::object(), "field 'joints' must be an array of 3 joints"},
      {"/joints/1", 5, "field 'joints[1]' must be an object"},
      {"/home", nlohmann::json::array({0.0, 1.0}), "field 'home' must be an array of 3 numbers"},
  };
  for (const Case& c : cases) {
    nlohmann::json document = shipped_json();
    document[nlohmann::json::json_pointer(c.pointer)] = c.value;
    const std::string message = error_of(document);
    EXPECT_NE(message.find(c.expected), std::string::npos) << c.pointer << ": " << message;
  }
}

TEST(RobotConfig, InsaneValuesAreNamed) {
  struct Case {
    const char* pointer;
    nlohmann::json value;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {"/joints/1/min", 3.0, "field 'joints[1].max' must be greater than min"},
      {"/joints/0/max_velocity", 0.0, "field 'joints[0].max_velocity' must be > 0"},
      {"/joints/2/max_acceleration", -1.0, "field 'joints[2].max_acceleration' must be > 0"},
      {"/control_period_s", 0.0, "field 'control_period_s' must be > 0"},
      {"/links/forearm_m", -0.1, "field 'links.forearm_m' must be > 0"},
      {"/home/2", 0.5, "field 'home[2]' is outside the range of joint 'elbow'"},
      {"/dynamics/torque_limit_n_m/0", 0.0, "field 'dynamics.torque_limit_n_m[0]' must be > 0"},
      {"/dynamics/joint_damping_n_m_s/2", -0.1, "field 'dynamics.joint_damping_n_m_s[2]' must be >= 0"},
      {"/dynamics/physics_substeps", 0, "field 'dynamics.physics_substeps' must be in [1, 1000]"},
      {"/servo/dac_bits", 40, "field 'servo.dac_bits' must be in [2, 31]"},
      {"/servo/encoder_counts_per_rev", 0, "field 'servo.encoder_counts_per_rev' must be in"},
      {"/joints/1/axis", "yaw", "field 'joints[1].axis' must be \"pitch\""},
  };
  for (const Case& c : cases) {
    nlohmann::json document = shipped_json();
    document[nlohmann::json::json_pointer(c.pointer)] = c.value;
    const std::string message = error_of(document);
    EXPECT_NE(message.find(c.expected), std::string::npos) << c.pointer << ": " << message;
  }
}

TEST(RobotConfig, TwoJointsAreRejected) {
  nlohmann::json document = shipped_json();
  document["joints"].erase(2);
  EXPECT_NE(error_of(document).find("field 'joints' must be an array of 3 joints"), std::string::npos);
}

TEST(RobotConfig, SafetyZonesAreOptionalAndABadBoxIsNamed) {
  nlohmann::json document = shipped_json();
  const auto shipped = RobotConfig::from_json_text(document.dump());
  EXPECT_TRUE(shipped.safety.enabled);
  EXPECT_EQ(shipped.safety.keep_out.size(), 1u);
  document.erase("safety");
  EXPECT_FALSE(RobotConfig::from_json_text(document.dump()).safety.enabled);
  document = shipped_json();
  document["safety"]["keep_out"][0]["max"][2] = -1.0;
  EXPECT_NE(error_of(document).find("field 'safety.keep_out[0].max' must be greater than min"),
            std::string::npos)
      << error_of(document);
  document = shipped_json();
  document["safety"]["workspace"]["min"] = {0.0, 0.0};
  EXPECT_NE(error_of(document).find("field 'safety.workspace.min' must be [x, y, z]"), std::string::npos)
      << error_of(document);
}

}  // namespace
}  // namespace telerobot::arm
