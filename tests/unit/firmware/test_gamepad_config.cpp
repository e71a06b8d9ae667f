// joystick.gamepad configuration section -> hal::GamepadMapping.
#include <catch2/catch.hpp>
#include <string>

#include "config/gamepad_config.hpp"

using cr10::config::ConfigError;
using cr10::config::YamlReader;

namespace {

cr10::hal::GamepadMapping load(const std::string& text) {
  const YamlReader root = YamlReader::from_string(text, "pad.yaml");
  return cr10::config::load_gamepad_mapping(root.map("gamepad"));
}

std::string error_of(const std::string& text) {
  try {
    (void)load(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST_CASE("an empty gamepad section gives the default mapping", "[gamepad_config]") {
  const auto m = load("gamepad: {}\n");
  const cr10::hal::GamepadMapping d;
  CHECK(m.axis_vx == d.axis_vx);
  CHECK(m.axis_vy == d.axis_vy);
  CHECK(m.invert_vy == d.invert_vy);
  CHECK(m.deadzone == d.deadzone);
  CHECK(m.button_deadman == d.button_deadman);
  CHECK(m.trigger_deadman == d.trigger_deadman);
}

TEST_CASE("gamepad codes are read by their kernel names, none disables", "[gamepad_config]") {
  const auto m = load(
      "gamepad:\n"
      "  axis_vx: ABS_RX\n"
      "  axis_vy: ABS_RY\n"
      "  invert_vy: false\n"
      "  deadzone: 0.2\n"
      "  deadzone_shape: per_axis\n"
      "  button_deadman: none\n"
      "  trigger_deadman: ABS_GAS\n"
      "  trigger_threshold: 0.3\n"
      "  button_stop: BTN_B\n"
      "  hat_axes: false\n");
  CHECK(m.axis_vx == ABS_RX);
  CHECK(m.axis_vy == ABS_RY);
  CHECK_FALSE(m.invert_vy);
  CHECK(m.deadzone == Approx(0.2F));
  CHECK(m.deadzone_shape == cr10::hal::DeadzoneShape::kPerAxis);
  CHECK(m.button_deadman == -1);
  CHECK(m.trigger_deadman == ABS_GAS);
  CHECK(m.trigger_threshold == Approx(0.3F));
  CHECK(m.button_stop == BTN_EAST);
  CHECK_FALSE(m.hat_axes);
}

TEST_CASE("gamepad configuration errors name the key path", "[gamepad_config]") {
  CHECK(error_of("gamepad:\n  deadzone: 1.5\n").find("gamepad.deadzone") != std::string::npos);
  CHECK(error_of("gamepad:\n  button_stop: ABS_X\n").find("gamepad.button_stop") !=
        std::string::npos);
  CHECK(error_of("gamepad:\n  axis_vx: BTN_TR\n").find("gamepad.axis_vx") != std::string::npos);
  CHECK(error_of("gamepad:\n  deadmn: BTN_TR\n").find("deadmn") != std::string::npos);
  CHECK(error_of("gamepad:\n  button_deadman: none\n").find("deadman") != std::string::npos);
  CHECK(error_of("gamepad:\n  trigger_deadman: ABS_X\n").find("trigger_deadman") !=
        std::string::npos);
}
