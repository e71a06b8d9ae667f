#pragma once
// Classification of a joystick source string ("evdev:/dev/input/event3", "evemu:pad.evemu", ...).
// Pure string logic, so a composition root can pick the backend without knowing the backends.
#include <cstdint>
#include <string_view>

namespace cr10::hal {

//! Which backend a joystick spec names.
enum class JoystickSpecKind : std::uint8_t {
  kEvdev,  //!< "evdev:/dev/input/eventN", "evdev:name=Xbox", "evdev:auto" or "auto"
  kEvemu,  //!< "evemu:FILE" (replay of an evemu-record file)
  kOther,  //!< anything else (scripted patterns, CSV replay, ...): not a gamepad source
};

//! Classifies a spec by its prefix. Pure, constexpr.
[[nodiscard]] constexpr JoystickSpecKind classify_joystick_spec(std::string_view spec) noexcept {
  if (spec == "auto" || spec.starts_with("evdev:")) {
    return JoystickSpecKind::kEvdev;
  }
  if (spec.starts_with("evemu:")) {
    return JoystickSpecKind::kEvemu;
  }
  return JoystickSpecKind::kOther;
}

}  // namespace cr10::hal
