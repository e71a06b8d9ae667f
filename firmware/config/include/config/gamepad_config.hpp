#pragma once
// The gamepad mapping section of the configuration (`joystick.gamepad`), read into
// hal::GamepadMapping. Codes are written by their kernel names (BTN_TR, ABS_RZ); "none" disables.
//
//   joystick:
//     gamepad:
//       axis_vx: ABS_X            # stick axis driving vx
//       axis_vy: ABS_Y            # stick axis driving vy
//       invert_vx: false
//       invert_vy: true           # evdev ABS_Y grows downward: stick up = +vy
//       deadzone: 0.1             # [0, 0.9], rescaled (output ramps 0 -> 1 outside it)
//       deadzone_shape: radial    # radial | per_axis
//       button_deadman: BTN_TR    # or none (then trigger_deadman is required)
//       button_mode_cycle: BTN_SELECT
//       button_stop: BTN_EAST
//       trigger_deadman: none     # ABS_RZ / ABS_Z (xpad), ABS_GAS / ABS_BRAKE, ABS_HAT2X ...
//       trigger_threshold: 0.5    # (0.05, 1)
//       hat_axes: true            # d-pad drives vx/vy while the stick is idle
//       hat_speed: 0.5            # [0, 1]
//       software_fuzz: false
//
// Configuration time only: allocates and throws ConfigError with the key path.
#include "config/yaml_reader.hpp"
#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::config {

//! Reads a gamepad mapping from `section` (a map; every key optional, defaults as in
//! hal::GamepadMapping). Unknown keys, unknown code names and out-of-range values throw
//! ConfigError naming the key path.
[[nodiscard]] hal::GamepadMapping load_gamepad_mapping(const YamlReader& section);

}  // namespace cr10::config
