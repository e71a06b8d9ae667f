#include "config/gamepad_config.hpp"

#include <string>

#include "config/parameters.hpp"

namespace cr10::config {
namespace {

// A code given by name ("BTN_TR"), or -1 for "none". `axis` selects ABS_* or BTN_* names.
int read_code(const YamlReader& s, std::string_view key, bool axis, int fallback) {
  if (!s.has(key)) {
    return fallback;
  }
  const std::string name = s.get_string(key);
  if (name == "none") {
    return -1;
  }
  int code = -1;
  const bool known = hal::gamepad_code_from_name(name, code);
  const bool right_kind = known && (name.rfind(axis ? "ABS_" : "BTN_", 0) == 0);
  if (!right_kind) {
    s.fail("'" + name + "' is not a known " +
               std::string(axis ? "axis (ABS_X, ABS_RZ, ABS_GAS, ...)"
                                : "button (BTN_TR, BTN_SOUTH, BTN_SELECT, ...)") +
               " or none",
           key);
  }
  return code;
}

}  // namespace

hal::GamepadMapping load_gamepad_mapping(const YamlReader& s) {
  hal::GamepadMapping m;
  // The numbers, flags and choices from the table (config/parameters.hpp, joystick.gamepad);
  // the device codes by name here.
  read_parameters(s, gamepad_section(), m);
  m.axis_vx = read_code(s, "axis_vx", true, m.axis_vx);
  m.axis_vy = read_code(s, "axis_vy", true, m.axis_vy);
  if (m.axis_vx < 0) {
    s.fail("a stick axis is required", "axis_vx");
  }
  if (m.axis_vy < 0) {
    s.fail("a stick axis is required", "axis_vy");
  }
  m.button_deadman = read_code(s, "button_deadman", false, m.button_deadman);
  m.button_mode_cycle = read_code(s, "button_mode_cycle", false, m.button_mode_cycle);
  m.button_stop = read_code(s, "button_stop", false, m.button_stop);
  m.trigger_deadman = read_code(s, "trigger_deadman", true, m.trigger_deadman);
  s.finish();
  if (const char* why = hal::validate_mapping(m)) {
    // Messages start with the field name: "trigger_deadman: must differ from the stick axes".
    s.fail(why);
  }
  return m;
}

}  // namespace cr10::config
