// The parameter tables (config/parameters.hpp) against everything else that states a range or a
// default: the structs' validate() and in-class defaults, the loader, the shipped YAML files and
// docs/configuration.md. A disagreement anywhere fails here.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "config/parameters.hpp"
#include "config/teleop_config.hpp"
#include "control/cr10_model.hpp"
#include "hal_codec/canopen_config.hpp"
#include "hal_codec/dobot_config.hpp"
#include "hal_codec/gamepad_decoder.hpp"
#include "test_files.hpp"

namespace {

using cr10::config::ConfigError;
using cr10::config::Param;
using cr10::config::ParamType;
using cr10::config::Section;
using cr10::config::TeleopConfig;
using cr10::control::Cr10Model;

const std::string kConfigDir = std::string(CR10_SOURCE_DIR) + "/config";

std::string full_key(std::string_view section, std::string_view key) {
  std::string out(section);
  if (!out.empty()) {
    out += '.';
  }
  out += key;
  return out;
}

// The YAML text that sets `key` of `section` ("model.limits") to `value` (nested maps).
std::string yaml_for(std::string_view section, std::string_view key, const std::string& value) {
  std::string text;
  std::string indent;
  std::size_t begin = 0;
  while (begin < section.size()) {
    const std::size_t dot = section.find('.', begin);
    const std::size_t end = dot == std::string_view::npos ? section.size() : dot;
    text += indent + std::string(section.substr(begin, end - begin)) + ":\n";
    indent += "  ";
    begin = end + 1;
  }
  return text + indent + std::string(key) + ": " + value + "\n";
}

// The value as YAML: a number, or a vector with element `element` replaced.
template <class Target>
std::string yaml_value(const Param<Target>& p, int element, double value) {
  if (p.type != ParamType::kVector) {
    return cr10::config::format_number(value);
  }
  std::string s = "[";
  for (int i = 0; i < p.size; ++i) {
    s += i == 0 ? "" : ", ";
    s += cr10::config::format_number(i == element ? value : p.def[static_cast<std::size_t>(i)]);
  }
  return s + "]";
}

std::string load_error(const std::string& text) {
  try {
    (void)cr10::config::load_teleop_config_text(text, "t.yaml", kConfigDir);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

// Sets every element of the parameter "section.key" (a teleop table) to `value`.
void set_param(TeleopConfig& c, const std::string& path, double value) {
  const std::size_t dot = path.rfind('.');
  const Section<TeleopConfig>& s = cr10::config::teleop_section(path.substr(0, dot));
  const Param<TeleopConfig>& p = cr10::config::param(s, path.substr(dot + 1));
  for (int i = 0; i < p.size; ++i) {
    p.set(c, i, value);
  }
}

// Other values that the rules between keys need for a range endpoint to be valid:
// "section.key@min" / "@max" -> the parameters to set first. Anything not listed must be valid
// with every other parameter at its default.
const std::map<std::string, std::vector<std::pair<std::string, double>>>& endpoint_partners() {
  static const std::map<std::string, std::vector<std::pair<std::string, double>>> partners = {
      {"tick.input_timeout_s@min", {{"tick.period_s", 0.001}}},
      {"tick.feedback_timeout_s@min", {{"tick.period_s", 0.001}}},
      {"shaping.curvature_min@max",
       {{"shaping.curvature_max", 1e6}, {"shaping.curvature_ref", 1e5}}},
      {"shaping.curvature_max@min",
       {{"shaping.curvature_min", 1e-6}, {"shaping.curvature_ref", 1e-6}}},
      {"shaping.curvature_ref@min", {{"shaping.curvature_min", 1e-6}}},
      {"shaping.curvature_ref@max", {{"shaping.curvature_max", 1e6}}},
      {"shaping.dt_min_s@max", {{"shaping.dt_max_s", 1.0}}},
      {"shaping.dt_max_s@min", {{"shaping.dt_min_s", 1e-6}}},
      {"path.k_pos_per_s@max", {{"path.dt_max_s", 0.01}}},
      {"path.curvature_min_per_m@max",
       {{"path.curvature_max_per_m", 1e6}, {"path.curvature_ref_per_m", 1e5}}},
      {"path.curvature_max_per_m@min",
       {{"path.curvature_min_per_m", 1e-6}, {"path.curvature_ref_per_m", 1e-6}}},
      {"path.curvature_ref_per_m@min", {{"path.curvature_min_per_m", 1e-6}}},
      {"path.curvature_ref_per_m@max", {{"path.curvature_max_per_m", 1e6}}},
      {"path.input_limit_mps@min", {{"path.deadband_mps", 1e-4}}},
      {"path.input_limit_mps@max", {{"path.dt_max_s", 0.03}}},
      {"path.dt_min_s@max",
       {{"path.dt_max_s", 0.1},
        {"path.k_pos_per_s", 5.0},
        {"path.input_limit_mps", 0.5},
        {"tick.period_s", 0.05}}},
      {"path.dt_max_s@min", {{"tick.period_s", 0.001}}},
      {"path.dt_max_s@max", {{"path.k_pos_per_s", 5.0}, {"path.input_limit_mps", 0.5}}},
      {"ik.lambda_min@max", {{"ik.lambda_max", 1.0}}},
      {"ik.lambda_max@min", {{"ik.lambda_min", 0.0}}},
      {"workspace.min_m@max", {{"workspace.max_m", 3.0}}},
      {"workspace.max_m@min", {{"workspace.min_m", -3.0}}},
  };
  return partners;
}

// Sections whose every range the structs' validate() checks (CoreConfig::validate and the
// control parameter structs it calls).
bool validated(std::string_view section) {
  for (const char* s : {"tick", "shaping", "path", "task", "ik", "workspace", "safety"}) {
    if (section == s) {
      return true;
    }
  }
  return false;
}

bool ranged(ParamType t) {
  return t == ParamType::kReal || t == ParamType::kInteger || t == ParamType::kVector;
}

double just_outside(ParamType t, double endpoint, double direction) {
  if (t == ParamType::kInteger) {
    return endpoint + direction;
  }
  return std::nextafter(endpoint, direction * std::numeric_limits<double>::infinity());
}

// The values of a default-constructed struct, for the parameters that have one.
TeleopConfig struct_defaults() {
  TeleopConfig c;
  c.model = cr10::control::default_cr10_model();
  c.core = cr10::firmware::CoreConfig{};
  c.sim = cr10::config::SimSettings{};
  c.joystick_grab = false;
  return c;
}

template <class Target>
void check_values(const Section<Target>& s, const Target& t, const std::vector<std::string>& skip,
                  const char* what) {
  for (const Param<Target>& p : s.params) {
    const std::string key = full_key(s.path, p.key);
    if (p.type == ParamType::kCustom || std::find(skip.begin(), skip.end(), key) != skip.end()) {
      continue;
    }
    for (int i = 0; i < p.size; ++i) {
      INFO(what << ": " << key << "[" << i << "]");
      CHECK(p.get(t, i) == p.def[static_cast<std::size_t>(i)]);
    }
  }
}

}  // namespace

TEST_CASE("the tables' defaults are those of the structs and of default_teleop_config",
          "[config][parameters]") {
  const TeleopConfig structs = struct_defaults();
  const TeleopConfig defaults = cr10::config::default_teleop_config();
  // WorkspaceBox's own default is a unit box and the start pose has no struct: both are the
  // configuration's choices.
  const std::vector<std::string> no_struct = {"workspace.min_m", "workspace.max_m", "start.q_rad"};
  for (const Section<TeleopConfig>& s : cr10::config::teleop_sections()) {
    check_values(s, structs, no_struct, "struct");
    check_values(s, defaults, {}, "default_teleop_config");
  }
  for (const Section<Cr10Model>& s : cr10::config::model_sections()) {
    check_values(s, cr10::control::default_cr10_model(), {}, "default_cr10_model");
  }
}

TEST_CASE("the shipped files write the tables' defaults", "[config][parameters]") {
  const TeleopConfig shipped = cr10::config::load_teleop_config(kConfigDir + "/cr10_teleop.yaml");
  // The shipped file is the defaults, written out: what the study, the range table
  // (docs/numerics.md) and the tests measured is what an installation runs.
  for (const Section<TeleopConfig>& s : cr10::config::teleop_sections()) {
    check_values(s, shipped, {}, "config/cr10_teleop.yaml");
  }
  for (const Section<Cr10Model>& s : cr10::config::model_sections()) {
    check_values(s, shipped.model, {}, "config/cr10_model.yaml");
  }
}

TEST_CASE("every range endpoint is valid and the values just outside are refused",
          "[config][parameters]") {
  int endpoints = 0;
  std::map<std::string, bool> partners_used;
  for (const Section<TeleopConfig>& s : cr10::config::teleop_sections()) {
    for (const Param<TeleopConfig>& p : s.params) {
      if (!ranged(p.type)) {
        continue;
      }
      const std::string key = full_key(s.path, p.key);
      for (const auto& [end, value, direction] :
           {std::tuple{"min", p.range.min, -1.0}, std::tuple{"max", p.range.max, 1.0}}) {
        for (int i = 0; i < p.size; ++i) {
          const std::string at =
              key + (p.type == ParamType::kVector ? "[" + std::to_string(i) + "]" : std::string());
          INFO(at << " at its " << end << " " << value);
          const double outside = just_outside(p.type, value, direction);
          // The loader refuses the value just outside with the table's range.
          CHECK_THAT(load_error(yaml_for(s.path, p.key, yaml_value(p, i, outside))),
                     Catch::Matchers::Contains(at + ": " + cr10::config::format_number(outside) +
                                               " is out of range [" +
                                               cr10::config::format_number(p.range.min) + ", " +
                                               cr10::config::format_number(p.range.max) + "]"));
          if (!validated(s.path)) {
            continue;
          }
          // validate() accepts the endpoint (with the partners its rules need) ...
          TeleopConfig c = cr10::config::default_teleop_config();
          const auto partners = endpoint_partners().find(key + "@" + end);
          if (partners != endpoint_partners().end()) {
            partners_used[partners->first] = true;
            for (const auto& [other, v] : partners->second) {
              set_param(c, other, v);
            }
          }
          p.set(c, i, value);
          const char* accepted = c.core.validate();
          CHECK(accepted == nullptr);
          if (accepted != nullptr) {
            UNSCOPED_INFO("validate(): " << accepted);
          }
          // ... and refuses the value just outside.
          TeleopConfig bad = cr10::config::default_teleop_config();
          p.set(bad, i, outside);
          CHECK(bad.core.validate() != nullptr);
          ++endpoints;
        }
      }
    }
  }
  CHECK(endpoints > 100);
  for (const auto& [name, unused] : endpoint_partners()) {
    INFO("stale entry in endpoint_partners(): " << name);
    CHECK(partners_used.count(name) == 1);
  }
}

TEST_CASE("the model's endpoints load and the values just outside are refused",
          "[config][parameters]") {
  for (const Section<Cr10Model>& s : cr10::config::model_sections()) {
    for (const Param<Cr10Model>& p : s.params) {
      if (!ranged(p.type)) {
        continue;
      }
      for (const auto& [value, direction] :
           {std::pair{p.range.min, -1.0}, std::pair{p.range.max, 1.0}}) {
        const std::string key = full_key(s.path, p.key);
        INFO(key << " at " << value);
        const std::string at = key + (p.type == ParamType::kVector ? "[0]" : "");
        CHECK(load_error(yaml_for(s.path, p.key, yaml_value(p, 0, value))) == "(no error)");
        const double outside = just_outside(p.type, value, direction);
        CHECK_THAT(load_error(yaml_for(s.path, p.key, yaml_value(p, 0, outside))),
                   Catch::Matchers::Contains(at + ": " + cr10::config::format_number(outside) +
                                             " is out of range"));
      }
    }
  }
}

TEST_CASE("every key of the tables loads at its default and choices follow the enums",
          "[config][parameters]") {
  for (const Section<TeleopConfig>& s : cr10::config::teleop_sections()) {
    for (const Param<TeleopConfig>& p : s.params) {
      if (p.type == ParamType::kCustom || s.path.empty()) {
        continue;
      }
      std::string value = yaml_value(p, -1, 0.0);
      if (p.type == ParamType::kBool) {
        value = p.def[0] != 0.0 ? "true" : "false";
      } else if (p.type == ParamType::kChoice) {
        value = std::string(p.choices[static_cast<std::size_t>(p.def[0])]);
      } else if (p.type != ParamType::kVector) {
        value = cr10::config::format_number(p.def[0]);
      }
      INFO(full_key(s.path, p.key) << ": " << value);
      CHECK(load_error(yaml_for(s.path, p.key, value)) == "(no error)");
    }
  }
  // The index a choice is stored as is the enum's value.
  TeleopConfig c = cr10::config::default_teleop_config();
  const auto& shaping = cr10::config::teleop_section("shaping");
  const auto& mode = cr10::config::param(shaping, "mode");
  for (std::size_t i = 0; i < 4; ++i) {
    mode.set(c, 0, static_cast<double>(i));
    CHECK(cr10::control::to_string(c.core.shaping.mode) == mode.choices[i]);
  }
  const auto& arithmetic = cr10::config::param(shaping, "arithmetic");
  for (std::size_t i = 0; i < 2; ++i) {
    arithmetic.set(c, 0, static_cast<double>(i));
    CHECK(cr10::firmware::to_string(c.core.shaping_arithmetic) == arithmetic.choices[i]);
  }
  const auto& plan = cr10::config::param(cr10::config::teleop_section("path"), "plan");
  for (std::size_t i = 0; i < 2; ++i) {
    plan.set(c, 0, static_cast<double>(i));
    CHECK(cr10::control::to_string(c.core.path.plan) == plan.choices[i]);
  }
}

TEST_CASE("docs/configuration.md holds the tables generated from the parameters",
          "[config][parameters][docs]") {
  const std::string doc =
      cr10::test::slurp(std::string(CR10_SOURCE_DIR) + "/docs/configuration.md");
  const std::size_t begin = doc.find(cr10::config::kDocsBeginMarker);
  const std::size_t end_marker = doc.find(cr10::config::kDocsEndMarker);
  REQUIRE(begin != std::string::npos);
  REQUIRE(end_marker != std::string::npos);
  const std::size_t end = end_marker + cr10::config::kDocsEndMarker.size() + 1;  // + newline
  std::ostringstream generated;
  cr10::config::write_parameter_docs(generated);
  INFO(
      "docs/configuration.md is stale: regenerate its tables with `cmake -DTELEOP=build/bin/"
      "cr10-teleop -P firmware/config/update_parameter_docs.cmake`");
  CHECK(doc.substr(begin, end - begin) == generated.str());
}

TEST_CASE("write_changed_parameters lists only the values away from the defaults",
          "[config][parameters]") {
  std::ostringstream none;
  cr10::config::write_changed_parameters(none, cr10::config::default_teleop_config());
  CHECK(none.str().empty());
  const TeleopConfig c = cr10::config::load_teleop_config_text(
      "tick: {period_s: 0.004}\nshaping: {mode: path}\nworkspace: {margin_m: 0.05}\n"
      "link: {can: {heartbeat_period_ms: 10}}\njoystick: {gamepad: {deadzone: 0.2}}\n",
      "t.yaml", kConfigDir);
  std::ostringstream changed;
  cr10::config::write_changed_parameters(changed, c);
  CHECK(changed.str() ==
        "  tick.period_s = 0.004 s (default 0.008, range [0.001, 0.05])\n"
        "  shaping.mode = path (default humanized, range direct, paper, humanized, path)\n"
        "  workspace.margin_m = 0.05 m (default 0.02, range [0, 0.5])\n"
        "  joystick.gamepad.deadzone = 0.2 (default 0.1, range [0, 0.9])\n"
        "  link.can.heartbeat_period_ms = 10 ms (default 20, range [5, 1000])\n");
}

namespace {

// The device and link sections (joystick.gamepad, link.dobot, link.can): their structs live
// with the codecs, which declare the ranges once for their own validate(). The table must agree
// with the struct's defaults, with what default_teleop_config() holds, with the loader (the
// value just outside each endpoint is refused with the table's range) and with validate() (the
// endpoint accepted, with the partners its rules between keys need; the value just outside
// refused).
template <class Target>
using Partners = std::map<std::string, std::function<void(Target&)>>;

template <class Target, class Valid>
int check_device_section(const Section<Target>& s, const Target& loaded_default,
                         const Partners<Target>& partners, Valid&& valid) {
  check_values(s, Target{}, {}, "struct");
  check_values(s, loaded_default, {}, "default_teleop_config");
  int endpoints = 0;
  for (const Param<Target>& p : s.params) {
    if (p.type == ParamType::kCustom) {
      continue;
    }
    const std::string key = full_key(s.path, p.key);
    // Every key loads at its default.
    std::string def = cr10::config::format_number(p.def[0]);
    if (p.type == ParamType::kBool) {
      def = p.def[0] != 0.0 ? "true" : "false";
    } else if (p.type == ParamType::kChoice) {
      def = std::string(p.choices[static_cast<std::size_t>(p.def[0])]);
    }
    INFO(key << ": " << def);
    CHECK(load_error(yaml_for(s.path, p.key, def)) == "(no error)");
    if (!ranged(p.type)) {
      continue;
    }
    for (const auto& [end, value, direction] :
         {std::tuple{"min", p.range.min, -1.0}, std::tuple{"max", p.range.max, 1.0}}) {
      INFO(key << " at its " << end << " " << value);
      double outside = just_outside(p.type, value, direction);
      CHECK_THAT(load_error(yaml_for(s.path, p.key, cr10::config::format_number(outside))),
                 Catch::Matchers::Contains(key + ": " + cr10::config::format_number(outside) +
                                           " is out of range [" +
                                           cr10::config::format_number(p.range.min) + ", " +
                                           cr10::config::format_number(p.range.max) + "]"));
      Target good = loaded_default;
      if (const auto it = partners.find(key + "@" + end); it != partners.end()) {
        it->second(good);
      }
      p.set(good, 0, value);
      CHECK(valid(good));
      Target bad = loaded_default;
      if (const auto it = partners.find(key + "@" + end); it != partners.end()) {
        it->second(bad);
      }
      p.set(bad, 0, outside);
      if (p.get(bad, 0) == value) {  // a float field: the next float beyond the endpoint
        outside = static_cast<double>(
            std::nextafter(static_cast<float>(value), static_cast<float>(direction) * HUGE_VALF));
        p.set(bad, 0, outside);
      }
      CHECK_FALSE(valid(bad));
      ++endpoints;
    }
  }
  return endpoints;
}

}  // namespace

TEST_CASE("the gamepad and link tables agree with their structs and the loader and validate()",
          "[config][parameters]") {
  namespace co = cr10::hal::canopen;
  const TeleopConfig d = cr10::config::default_teleop_config();
  int endpoints = check_device_section(
      cr10::config::gamepad_section(), d.gamepad, Partners<cr10::hal::GamepadMapping>{},
      [](const cr10::hal::GamepadMapping& m) { return cr10::hal::validate_mapping(m) == nullptr; });
  const Partners<cr10::hal::DobotLinkConfig> dobot_partners = {
      // motion_port is the V3 dialect's (V3 also needs ServoJ t >= 0.02 s: 3 ticks of 8 ms).
      {"link.dobot.motion_port@min",
       [](cr10::hal::DobotLinkConfig& c) {
         c.dialect = cr10::hal::DobotLinkConfig::kV3;
         c.servo_every_n_ticks = 3;
       }},
      {"link.dobot.motion_port@max",
       [](cr10::hal::DobotLinkConfig& c) {
         c.dialect = cr10::hal::DobotLinkConfig::kV3;
         c.servo_every_n_ticks = 3;
       }},
      {"link.dobot.reconnect_backoff_min_s@max",
       [](cr10::hal::DobotLinkConfig& c) { c.reconnect_backoff_max_s = 600.0; }},
      {"link.dobot.reconnect_backoff_max_s@min",
       [](cr10::hal::DobotLinkConfig& c) { c.reconnect_backoff_min_s = 0.001; }},
  };
  endpoints += check_device_section(cr10::config::dobot_section(), d.dobot, dobot_partners,
                                    [](const cr10::hal::DobotLinkConfig& c) {
                                      std::string e;
                                      return cr10::hal::validate(c, e);
                                    });
  const Partners<co::CanopenConfig> can_partners = {
      {"link.can.heartbeat_timeout_s@min", [](co::CanopenConfig& c) { c.heartbeat_period_ms = 5; }},
      {"link.can.heartbeat_period_ms@max",
       [](co::CanopenConfig& c) { c.heartbeat_timeout_s = 1.5; }},
      {"link.can.pdo_timeout_s@min", [](co::CanopenConfig& c) { c.tick_period_s = 0.001; }},
      {"link.can.sync_every_n_ticks@max", [](co::CanopenConfig& c) { c.pdo_timeout_s = 0.2; }},
  };
  endpoints += check_device_section(cr10::config::can_section(), d.can, can_partners,
                                    [](const co::CanopenConfig& c) {
                                      std::string e;
                                      return co::validate(c, e);
                                    });
  CHECK(endpoints > 30);
  // The enums behind the choices, in the tables' order.
  const auto& shape = cr10::config::param(cr10::config::gamepad_section(), "deadzone_shape");
  cr10::hal::GamepadMapping m;
  shape.set(m, 0, 1.0);
  CHECK(m.deadzone_shape == cr10::hal::DeadzoneShape::kPerAxis);
  const auto& dialect = cr10::config::param(cr10::config::dobot_section(), "dialect");
  cr10::hal::DobotLinkConfig c;
  dialect.set(c, 0, 0.0);
  CHECK(c.dialect == cr10::hal::DobotLinkConfig::kV3);
}
