#pragma once
// Shared helpers of the evdev sources (private to hal_linux).
#include <libevdev/libevdev.h>

#include <string>
#include <vector>

#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::hal::detail {

//! Absinfo of every axis the device has.
[[nodiscard]] AxisTable read_axis_table(const libevdev* dev);

//! Key codes of the joystick, gamepad, d-pad and extra-button ranges.
[[nodiscard]] const std::vector<unsigned>& gamepad_key_codes();

//! Empty if the device can drive the arm, else a short reason.
[[nodiscard]] std::string unsuitable_reason(const libevdev* dev);

//! Paths of `dir`/event<N>, sorted by N. False with `error` if `dir` cannot be read.
[[nodiscard]] bool event_nodes(const std::string& dir, std::vector<std::string>& paths,
                               std::string& error);

}  // namespace cr10::hal::detail
