#include "config/teleop_config.hpp"

#include <filesystem>
#include <initializer_list>
#include <string_view>
#include <system_error>
#include <utility>

#include "config/can_config.hpp"
#include "config/dobot_config.hpp"
#include "config/gamepad_config.hpp"
#include "config/model_config.hpp"
#include "config/parameters.hpp"
#include "control/kinematics.hpp"

namespace cr10::config {
namespace {

// Concatenation for messages. Built with append: GCC 12 gives a false -Wrestrict on chains of
// string operator+.
std::string cat(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (const std::string_view part : parts) {
    out.append(part);
  }
  return out;
}

// `model_file` (resolved against the configuration's directory) or the inline `model` section.
control::Cr10Model read_model(const YamlReader& root, const std::string& base_dir) {
  const bool from_file = root.has("model_file");
  const bool inline_section = root.has("model");
  if (from_file && inline_section) {
    root.fail("give model_file or model, not both", "model");
  }
  if (inline_section) {
    return load_model(root.map("model"));
  }
  if (!from_file) {
    return control::default_cr10_model();
  }
  std::filesystem::path p = root.get_string("model_file");
  if (p.is_relative()) {
    p = std::filesystem::path(base_dir) / p;
  }
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(p, ec);
  if (!std::filesystem::exists(status)) {
    root.fail(cat({"'", p.string(), "': no such file"}), "model_file");
  }
  if (std::filesystem::is_directory(status)) {
    root.fail(cat({"'", p.string(), "' is a directory, expected a YAML file holding 'model:'"}),
              "model_file");
  }
  return load_model_file(p.string());
}

// `shaping`: the keys of its table, then the rules between them (ShapingParams::validate) and
// those of the Q16 arithmetic (the `path` table's are checked with it).
void read_shaping(const YamlReader& s, TeleopConfig& c) {
  read_parameters(s, teleop_section("shaping"), c);
  s.finish();
  const control::ShapingParams<double>& p = c.core.shaping;
  if (const char* e = p.validate(); e != nullptr) {
    s.fail_validation(e);
  }
  if (c.core.shaping_arithmetic == firmware::ShapingArithmetic::kQ16) {
    if (const char* e = control::validate_q16(p); e != nullptr) {
      s.fail_validation(e);
    }
  }
}

TeleopConfig load(const YamlReader& root, const std::string& base_dir) {
  TeleopConfig c = default_teleop_config();
  c.source = root.source();
  c.model = read_model(root, base_dir);
  firmware::CoreConfig& k = c.core;
  k.speed_max_mps = std::min(k.speed_max_mps, c.model.tcp_speed_max_mps);
  if (auto t = root.optional_map("tick")) {
    read_parameters(*t, teleop_section("tick"), c);
    t->finish();
    // Constraints between keys are reported at the key the file gives (the defaults meet them).
    for (const auto& [key, value] : {std::pair{"input_timeout_s", k.input_timeout_s},
                                     std::pair{"feedback_timeout_s", k.feedback_timeout_s}}) {
      if (value < k.period_s) {
        t->fail(
            cat({format_number(value), " s is below period_s ", format_number(k.period_s), " s"}),
            key);
      }
    }
  }
  if (auto s = root.optional_map("shaping")) {
    read_shaping(*s, c);
  }
  if (auto s = root.optional_map("path")) {
    read_parameters(*s, teleop_section("path"), c);
    s->finish();
    control::PathParams checked = k.path;
    checked.period_s = k.period_s;  // the core runs the shaper at the tick
    if (const char* e = checked.validate(); e != nullptr) {
      s->fail_validation(e);
    }
    // The Q16.16 path shaper stores some of them in centimetres (control::validate_q16).
    if (k.shaping_arithmetic == firmware::ShapingArithmetic::kQ16) {
      if (const char* e = control::validate_q16(checked); e != nullptr) {
        s->fail_validation(e);
      }
    }
  }
  if (auto t = root.optional_map("task")) {
    read_parameters(*t, teleop_section("task"), c);
    t->finish();
    if (const char* e = k.task.validate(); e != nullptr) {
      t->fail_validation(e);
    }
  }
  if (k.speed_max_mps > c.model.tcp_speed_max_mps) {
    root.fail(cat({format_number(k.speed_max_mps), " exceeds the model's tcp_speed_max_mps ",
                   format_number(c.model.tcp_speed_max_mps)}),
              "task.speed_max_mps");
  }
  if (auto t = root.optional_map("ik")) {
    read_parameters(*t, teleop_section("ik"), c);
    t->finish();
    if (const char* e = k.dls.validate(); e != nullptr) {
      t->fail_validation(e);
    }
  }
  if (auto w = root.optional_map("workspace")) {
    read_parameters(*w, teleop_section("workspace"), c);
    w->finish();
    const control::Vec3 side_m = k.workspace.max_m - k.workspace.min_m;
    for (int i = 0; i < 3; ++i) {
      if (!(side_m[i] > 0.0)) {
        const std::string at = cat({"[", std::to_string(i), "]"});
        const std::string min = format_number(k.workspace.min_m[i]);
        const std::string max = format_number(k.workspace.max_m[i]);
        if (w->holds(cat({"min_m", at}))) {
          w->fail(cat({min, " is not below max_m", at, " ", max}), cat({"min_m", at}));
        }
        w->fail(cat({max, " is not above min_m", at, " ", min}), cat({"max_m", at}));
      }
    }
    if (2.0 * k.workspace.margin_m >= side_m.minCoeff()) {
      const std::string why = cat({"margin_m ", format_number(k.workspace.margin_m),
                                   " is not below half the smallest side of the box (",
                                   format_number(side_m.minCoeff()), " m)"});
      w->fail(why, w->holds("margin_m") ? "margin_m" : (w->holds("min_m") ? "min_m" : "max_m"));
    }
    if (const char* e = k.workspace.validate(); e != nullptr) {
      w->fail_validation(e);
    }
  }
  if (auto s = root.optional_map("safety")) {
    read_parameters(*s, teleop_section("safety"), c);
    s->finish();
  }
  if (auto s = root.optional_map("start")) {
    read_parameters(*s, teleop_section("start"), c);
    s->finish();
  }
  for (int i = 0; i < control::kJoints; ++i) {
    if (c.start_q_rad[i] < c.model.limits.q_min_rad[i] ||
        c.start_q_rad[i] > c.model.limits.q_max_rad[i]) {
      const std::string element = cat({"start.q_rad[", std::to_string(i), "]"});
      const std::string why =
          cat({format_number(c.start_q_rad[i]), " is outside the model's position limits of joint",
               std::to_string(i + 1), " [", format_number(c.model.limits.q_min_rad[i]), ", ",
               format_number(c.model.limits.q_max_rad[i]), "]"});
      if (root.holds(element)) {
        root.fail(why, element);
      }
      // The default start pose against the limits of a model the file names.
      root.fail(cat({"default ", element, " ", why, ": give start.q_rad"}),
                root.holds("model") ? "model" : "model_file");
    }
  }
  if (auto s = root.optional_map("sim")) {
    read_parameters(*s, teleop_section("sim"), c);
    s->finish();
  }
  if (auto j = root.optional_map("joystick")) {
    if (auto g = j->optional_map("gamepad")) {
      c.gamepad = load_gamepad_mapping(*g);
    }
    read_parameters(*j, teleop_section("joystick"), c);
    j->finish();
  }
  std::optional<YamlReader> dobot;
  std::optional<YamlReader> can;
  if (auto l = root.optional_map("link")) {
    // dobot: read by load_dobot_link_config (dobot_config.hpp); can: by the CANopen loader
    // (can_config.hpp), both below, once the tick period is known valid.
    read_parameters(*l, teleop_section("link"), c);
    dobot = l->optional_map("dobot");
    can = l->optional_map("can");
    l->finish();
  }
  root.finish();
  if (const char* e = k.validate(); e != nullptr) {
    root.fail_validation(e);
  }
  // Every robot-link section is read and checked now, whichever --link the run uses: an error
  // in link.dobot must not wait for the day the robot is connected.
  c.dobot = dobot ? load_dobot_link_config(*dobot, k.period_s, c.dobot_servo_automatic)
                  : default_dobot_link_config(k.period_s);
  c.can = can ? load_can_config(*can, k.period_s) : default_can_config(k.period_s);
  return c;
}

}  // namespace

TeleopConfig default_teleop_config() {
  TeleopConfig c;
  c.model = control::default_cr10_model();
  for (const Section<control::Cr10Model>& s : model_sections()) {
    apply_defaults(s, c.model);
  }
  for (const Section<TeleopConfig>& s : teleop_sections()) {
    apply_defaults(s, c);
  }
  c.core.speed_max_mps = std::min(c.core.speed_max_mps, c.model.tcp_speed_max_mps);
  c.dobot = default_dobot_link_config(c.core.period_s);
  c.can = default_can_config(c.core.period_s);
  return c;
}

TeleopConfig load_teleop_config(const std::string& file_path) {
  const YamlReader root = YamlReader::from_file(file_path);
  const std::string dir = std::filesystem::path(file_path).parent_path().string();
  return load(root, dir.empty() ? "." : dir);
}

TeleopConfig load_teleop_config_text(const std::string& text, const std::string& source,
                                     const std::string& base_dir) {
  return load(YamlReader::from_string(text, source), base_dir);
}

}  // namespace cr10::config
