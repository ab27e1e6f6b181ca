// Parsing and validation of config/robot.json. Every error names the file and the JSON path
// of the offending field, because a config mistake is found by whoever edits the file.
#include "telerobot/arm/robot_config.hpp"

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "telerobot/error.hpp"

namespace telerobot::arm {
namespace {

using nlohmann::json;

constexpr std::array<const char*, kJoints> kExpectedAxes = {"yaw", "pitch", "pitch"};

// Reads typed fields out of one JSON object and reports errors as "<source>: field '<path>' ...".
class FieldReader {
 public:
  FieldReader(const json& object, std::string source, std::string path)
      : object_(object), source_(std::move(source)), path_(std::move(path)) {}

  [[noreturn]] void fail(const std::string& field, const std::string& problem) const {
    throw Error(ErrorKind::invalid, "invalid_config", source_ + ": field '" + full(field) + "' " + problem);
  }

  const json& get(const std::string& field) const {
    const auto it = object_.find(field);
    if (it == object_.end()) fail(field, "is missing");
    return *it;
  }

  FieldReader object(const std::string& field) const {
    const json& value = get(field);
    if (!value.is_object()) fail(field, "must be an object");
    return FieldReader(value, source_, full(field));
  }

  FieldReader element(const std::string& field, const json& value, std::size_t index) const {
    const std::string path = full(field) + "[" + std::to_string(index) + "]";
    if (!value.is_object()) {
      throw Error(ErrorKind::invalid, "invalid_config", source_ + ": field '" + path + "' must be an object");
    }
    return FieldReader(value, source_, path);
  }

  double number(const std::string& field) const {
    const json& value = get(field);
    if (!value.is_number()) fail(field, "must be a number");
    return value.get<double>();
  }

  double positive(const std::string& field) const {
    const double value = number(field);
    if (!(value > 0.0)) fail(field, "must be > 0 (is " + json(value).dump() + ")");
    return value;
  }

  double non_negative(const std::string& field) const {
    const double value = number(field);
    if (!(value >= 0.0)) fail(field, "must be >= 0 (is " + json(value).dump() + ")");
    return value;
  }

  int64_t integer(const std::string& field, int64_t min, int64_t max) const {
    const json& value = get(field);
    if (!value.is_number_integer()) fail(field, "must be an integer");
    const auto result = value.get<int64_t>();
    if (result < min || result > max) {
      fail(field, "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "] (is " +
                      std::to_string(result) + ")");
    }
    return result;
  }

  std::string text(const std::string& field) const {
    const json& value = get(field);
    if (!value.is_string()) fail(field, "must be a string");
    return value.get<std::string>();
  }

  // An array of exactly kJoints numbers, each checked to be >= 0 (or > 0 when `strict`).
  JointArray joints(const std::string& field, bool strict) const {
    const json& value = get(field);
    if (!value.is_array() || value.size() != kJoints) {
      fail(field, "must be an array of " + std::to_string(kJoints) + " numbers");
    }
    JointArray result{};
    for (std::size_t i = 0; i < kJoints; ++i) {
      const std::string item = field + "[" + std::to_string(i) + "]";
      if (!value[i].is_number()) fail(item, "must be a number");
      result[i] = value[i].get<double>();
      if (strict && !(result[i] > 0.0)) fail(item, "must be > 0");
      if (!strict && !(result[i] >= 0.0)) fail(item, "must be >= 0");
    }
    return result;
  }

  std::string full(const std::string& field) const { return path_.empty() ? field : path_ + "." + field; }

 private:
  const json& object_;
  std::string source_;
  std::string path_;
};

JointConfig read_joint(const FieldReader& reader, std::size_t index) {
  JointConfig joint;
  joint.name = reader.text("name");
  joint.axis = reader.text("axis");
  if (joint.axis != kExpectedAxes[index]) {
    reader.fail("axis", std::string("must be \"") + kExpectedAxes[index] + "\" (the arm is yaw-pitch-pitch)");
  }
  joint.min = reader.number("min");
  joint.max = reader.number("max");
  if (!(joint.min < joint.max)) reader.fail("max", "must be greater than min");
  joint.max_velocity = reader.positive("max_velocity");
  joint.max_acceleration = reader.positive("max_acceleration");
  return joint;
}

void read_joints(const FieldReader& root, RobotConfig& config) {
  const json& joints = root.get("joints");
  if (!joints.is_array() || joints.size() != kJoints) {
    root.fail("joints",
              "must be an array of " + std::to_string(kJoints) + " joints (waist, shoulder, elbow)");
  }
  for (std::size_t i = 0; i < kJoints; ++i)
    config.joints[i] = read_joint(root.element("joints", joints[i], i), i);

  const json& home = root.get("home");
  if (!home.is_array() || home.size() != kJoints) root.fail("home", "must be an array of 3 numbers");
  for (std::size_t i = 0; i < kJoints; ++i) {
    const std::string item = "home[" + std::to_string(i) + "]";
    if (!home[i].is_number()) root.fail(item, "must be a number");
    config.home[i] = home[i].get<double>();
    const JointConfig& joint = config.joints[i];
    if (config.home[i] < joint.min || config.home[i] > joint.max) {
      root.fail(item, "is outside the range of joint '" + joint.name + "'");
    }
  }
}

DynamicsConfig read_dynamics(const FieldReader& reader) {
  DynamicsConfig dynamics;
  dynamics.upper_arm_mass_kg = reader.positive("upper_arm_mass_kg");
  dynamics.forearm_mass_kg = reader.positive("forearm_mass_kg");
  dynamics.payload_mass_kg = reader.non_negative("payload_mass_kg");
  dynamics.link_radius_m = reader.positive("link_radius_m");
  dynamics.armature_kg_m2 = reader.joints("armature_kg_m2", false);
  dynamics.joint_damping_n_m_s = reader.joints("joint_damping_n_m_s", false);
  dynamics.joint_friction_n_m = reader.joints("joint_friction_n_m", false);
  dynamics.torque_limit_n_m = reader.joints("torque_limit_n_m", true);
  dynamics.physics_substeps = static_cast<int>(reader.integer("physics_substeps", 1, 1000));
  return dynamics;
}

ServoConfig read_servo(const FieldReader& reader) {
  ServoConfig servo;
  servo.encoder_counts_per_rev = reader.integer("encoder_counts_per_rev", 1, int64_t{1} << 40);
  // 31 bits keep the largest code within int32_t.
  servo.dac_bits = static_cast<int>(reader.integer("dac_bits", 2, 31));
  servo.dac_full_scale_rad_s = reader.positive("dac_full_scale_rad_s");
  servo.amplifier_velocity_gain_n_m_s = reader.joints("amplifier_velocity_gain_n_m_s", true);
  servo.amplifier_integral_gain_n_m_per_rad = reader.joints("amplifier_integral_gain_n_m_per_rad", false);
  servo.kp_per_s = reader.joints("kp_per_s", false);
  servo.ki_per_s2 = reader.joints("ki_per_s2", false);
  servo.integral_limit_rad_s = reader.non_negative("integral_limit_rad_s");
  servo.acceleration_feedforward_s = reader.joints("acceleration_feedforward_s", false);
  servo.command_timeout_periods = static_cast<int>(reader.integer("command_timeout_periods", 1, 1000000));
  return servo;
}

Vec3 read_point(const FieldReader& reader, const std::string& field) {
  const json& value = reader.get(field);
  if (!value.is_array() || value.size() != 3) reader.fail(field, "must be [x, y, z] in metres");
  Vec3 p;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!value[i].is_number()) reader.fail(field, "must be [x, y, z] in metres");
    p[static_cast<int>(i)] = value[i].get<double>();
  }
  return p;
}

core::ZoneBox read_box(const FieldReader& reader, std::string name) {
  core::ZoneBox box{std::move(name), read_point(reader, "min"), read_point(reader, "max")};
  for (int i = 0; i < 3; ++i) {
    if (!(box.min[i] < box.max[i])) reader.fail("max", "must be greater than min on every axis");
  }
  return box;
}

core::SafetyZones read_safety(const FieldReader& reader, const json& section) {
  core::SafetyZones zones;
  zones.enabled = true;
  zones.workspace = read_box(reader.object("workspace"), "workspace");
  zones.margin_m = reader.positive("margin_m");
  if (const auto it = section.find("keep_out"); it != section.end()) {
    if (!it->is_array()) reader.fail("keep_out", "must be an array of boxes");
    if (it->size() > 8) reader.fail("keep_out", "may hold at most 8 boxes");
    for (std::size_t i = 0; i < it->size(); ++i) {
      const FieldReader box = reader.element("keep_out", (*it)[i], i);
      zones.keep_out.push_back(read_box(box, box.text("name")));
    }
  }
  return zones;
}

RobotConfig parse(const std::string& text, const std::string& source) {
  json document;
  try {
    document = json::parse(text);
  } catch (const json::parse_error& e) {
    throw Error(ErrorKind::invalid, "invalid_config", source + ": not valid JSON: " + e.what());
  }
  if (!document.is_object()) {
    throw Error(ErrorKind::invalid, "invalid_config", source + ": the top level must be an object");
  }
  const FieldReader root(document, source, "");
  RobotConfig config;
  config.name = root.text("name");
  config.control_period_s = root.positive("control_period_s");
  const FieldReader links = root.object("links");
  // The shoulder may sit at the base (height 0) but not below it.
  config.shoulder_height_m = links.non_negative("shoulder_height_m");
  config.upper_arm_m = links.positive("upper_arm_m");
  config.forearm_m = links.positive("forearm_m");
  read_joints(root, config);
  config.dynamics = read_dynamics(root.object("dynamics"));
  config.servo = read_servo(root.object("servo"));
  if (const auto it = document.find("safety"); it != document.end()) {
    config.safety = read_safety(root.object("safety"), *it);
    if (config.safety.keep_out.size() > 8) root.fail("safety.keep_out", "may hold at most 8 boxes");
  }
  return config;
}

}  // namespace

JointArray RobotConfig::max_velocity() const {
  JointArray result{};
  for (std::size_t i = 0; i < kJoints; ++i) result[i] = joints[i].max_velocity;
  return result;
}

JointArray RobotConfig::max_acceleration() const {
  JointArray result{};
  for (std::size_t i = 0; i < kJoints; ++i) result[i] = joints[i].max_acceleration;
  return result;
}

JointArray RobotConfig::joint_min() const {
  JointArray result{};
  for (std::size_t i = 0; i < kJoints; ++i) result[i] = joints[i].min;
  return result;
}

JointArray RobotConfig::joint_max() const {
  JointArray result{};
  for (std::size_t i = 0; i < kJoints; ++i) result[i] = joints[i].max;
  return result;
}

RobotConfig RobotConfig::load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error(ErrorKind::invalid, "invalid_config", file.string() + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse(text.str(), file.string());
}

RobotConfig RobotConfig::from_json_text(const std::string& text) {
  return parse(text, "robot config");
}

}  // namespace telerobot::arm
