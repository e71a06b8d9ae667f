#pragma once
// A joystick the functional tests drive by hand: stick, buttons and connection are plain fields,
// each read() returns them stamped with the tick's time. Header-only, shared by the tests that run
// the core on the host HAL.
#include <cstdint>
#include <string>

#include "hal/joystick.hpp"

namespace cr10::test {

class ManualJoystick final : public hal::Joystick {
 public:
  float vx = 0.0F;  //!< stick [-1, 1]
  float vy = 0.0F;
  std::uint32_t buttons = 0;  //!< hal::ButtonBit mask
  bool connected = true;      //!< false: read() reports kDisconnected
  bool init(std::string& /*error*/) override { return true; }
  hal::DeviceStatus read(std::int64_t now_ns, hal::JoystickState& out) noexcept override {
    out.vx = vx;
    out.vy = vy;
    out.buttons = buttons;
    out.receive_time_ns = now_ns;
    out.sequence = ++seq_;
    out.connected = connected;
    return connected ? hal::DeviceStatus::kOk : hal::DeviceStatus::kDisconnected;
  }
  void shutdown() noexcept override {}
  [[nodiscard]] const char* name() const noexcept override { return "manual"; }

 private:
  std::uint64_t seq_ = 0;
};

}  // namespace cr10::test
