#pragma once
// Enumeration and description of Linux input devices (/dev/input/event*), for device selection
// and for the cr10-joy tool. Configuration-time only: allocates, opens files.
#include <string>
#include <vector>

#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::hal {

//! One absolute axis of a device.
struct InputAxisDescription {
  int code = 0;      //!< ABS_* code
  std::string name;  //!< "ABS_X"
  AxisInfo info{};   //!< absinfo
  int value = 0;     //!< current raw value
};

//! One key/button of a device in the gamepad and joystick ranges.
struct InputButtonDescription {
  int code = 0;      //!< BTN_* code
  std::string name;  //!< "BTN_SOUTH"
};

//! What a device node is and whether it can drive the arm.
struct InputDeviceDescription {
  std::string path;     //!< "/dev/input/event3"
  bool opened = false;  //!< false: `error` says why (permission denied, ...)
  std::string error;    //!< open failure message for the operator, with a hint
  std::string name;     //!< device name reported by the kernel
  std::string phys;     //!< physical path ("usb-0000:00:14.0-2/input0"), may be empty
  std::string uniq;     //!< unique id (serial, Bluetooth address), may be empty
  int bustype = 0;      //!< BUS_USB (0x03), BUS_BLUETOOTH (0x05), ...
  int vendor = 0;       //!< USB vendor id
  int product = 0;      //!< USB product id
  int version = 0;      //!< device version
  std::vector<InputAxisDescription> axes;       //!< absolute axes with absinfo
  std::vector<InputButtonDescription> buttons;  //!< gamepad/joystick buttons
  bool suitable = false;   //!< usable as a gamepad: ABS_X/ABS_Y + gamepad or joystick buttons
  std::string reason;      //!< why not suitable (empty if suitable)
  AxisTable axis_table{};  //!< absinfo indexed by code (absent axes have max <= min)
};

//! Opens `path` read-only and describes it. Always returns a description; `opened` tells whether
//! it could be read.
[[nodiscard]] InputDeviceDescription describe_input_device(const std::string& path);

//! Describes every /dev/input/event* node in `dir`, sorted by event number.
//! `error` is set if the directory cannot be read (and the result is empty).
[[nodiscard]] std::vector<InputDeviceDescription> list_input_devices(const std::string& dir,
                                                                     std::string& error);

//! Operator message for an open(2) failure on an input node, with the usual fix.
[[nodiscard]] std::string input_open_error(const std::string& path, int err);

}  // namespace cr10::hal
