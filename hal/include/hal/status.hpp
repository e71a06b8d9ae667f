#pragma once
// Status codes returned by every per-tick device call.
#include <cstdint>

namespace cr10::hal {

enum class DeviceStatus : std::uint8_t {
  kOk = 0,            //!< data is valid and fresh enough for the device to vouch for it
  kNoData,            //!< nothing received yet (start-up); not a fault by itself
  kNotReady,          //!< connected but not enabled / not in a state that accepts commands
  kDisconnected,      //!< the device or link is gone; the core stops and faults
  kFault,             //!< the device reports a fault or a protocol error; the core stops and faults
};

[[nodiscard]] constexpr const char* to_string(DeviceStatus s) noexcept {
  switch (s) {
    case DeviceStatus::kOk:
      return "ok";
    case DeviceStatus::kNoData:
      return "no-data";
    case DeviceStatus::kNotReady:
      return "not-ready";
    case DeviceStatus::kDisconnected:
      return "disconnected";
    case DeviceStatus::kFault:
      return "fault";
  }
  return "?";
}

}  // namespace cr10::hal
