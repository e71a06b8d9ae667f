// EvdevJoystick and device enumeration. The end-to-end cases need /dev/uinput (a virtual gamepad)
// and report SKIPPED where it is missing; they are tagged [uinput] and run by their own CTest
// entry (test_evdev_joystick:uinput), which CTest marks as skipped then.
#include <libevdev/libevdev-uinput.h>
#include <libevdev/libevdev.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cerrno>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "hal_codec/joystick_spec.hpp"
#include "hal_linux/evdev_joystick.hpp"
#include "hal_linux/input_devices.hpp"

using cr10::hal::DeviceStatus;
using cr10::hal::EvdevJoystick;
using cr10::hal::EvdevOptions;
using cr10::hal::JoystickState;

namespace {

bool uinput_available() {
  return ::access("/dev/uinput", R_OK | W_OK) == 0;
}

// A virtual Xbox-like pad created through uinput.
class VirtualPad {
 public:
  explicit VirtualPad(const std::string& name) {
    libevdev* dev = libevdev_new();
    libevdev_set_name(dev, name.c_str());
    libevdev_set_id_bustype(dev, BUS_USB);
    libevdev_set_id_vendor(dev, 0x045e);
    libevdev_set_id_product(dev, 0x028e);
    input_absinfo stick{0, -32768, 32767, 0, 0, 0};
    input_absinfo trig{0, 0, 1023, 0, 0, 0};
    libevdev_enable_event_type(dev, EV_ABS);
    libevdev_enable_event_code(dev, EV_ABS, ABS_X, &stick);
    libevdev_enable_event_code(dev, EV_ABS, ABS_Y, &stick);
    libevdev_enable_event_code(dev, EV_ABS, ABS_RZ, &trig);
    libevdev_enable_event_type(dev, EV_KEY);
    for (unsigned k : {BTN_SOUTH, BTN_EAST, BTN_TR, BTN_SELECT}) {
      libevdev_enable_event_code(dev, EV_KEY, k, nullptr);
    }
    rc_ = libevdev_uinput_create_from_device(dev, LIBEVDEV_UINPUT_OPEN_MANAGED, &ui_);
    libevdev_free(dev);
  }
  ~VirtualPad() { destroy(); }
  VirtualPad(const VirtualPad&) = delete;
  VirtualPad& operator=(const VirtualPad&) = delete;

  [[nodiscard]] bool ok() const { return rc_ == 0 && ui_ != nullptr; }
  [[nodiscard]] std::string devnode() const {
    const char* n = ui_ != nullptr ? libevdev_uinput_get_devnode(ui_) : nullptr;
    return n != nullptr ? n : "";
  }
  void emit(unsigned type, unsigned code, int value) {
    (void)libevdev_uinput_write_event(ui_, type, code, value);
  }
  void syn() { emit(EV_SYN, SYN_REPORT, 0); }
  void destroy() {
    if (ui_ != nullptr) {
      libevdev_uinput_destroy(ui_);
      ui_ = nullptr;
    }
  }

 private:
  libevdev_uinput* ui_ = nullptr;
  int rc_ = -1;
};

template <typename Pred>
bool wait_for(EvdevJoystick& joy, JoystickState& s, DeviceStatus& st, Pred pred,
              std::chrono::milliseconds timeout = std::chrono::milliseconds(3000)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    st = joy.read(0, s);
    if (pred()) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

std::string unique_name() {
  return "cr10 test pad " + std::to_string(::getpid());
}

}  // namespace

TEST_CASE("evdev specs build joysticks, other specs and bad mappings are refused", "[evdev]") {
  std::string error;
  CHECK(cr10::hal::make_evdev_joystick("evdev:/dev/input/event3", {}, error) != nullptr);
  CHECK(cr10::hal::make_evdev_joystick("auto", {}, error) != nullptr);
  CHECK(cr10::hal::make_evdev_joystick("evdev:name=Xbox", {}, error) != nullptr);
  CHECK(cr10::hal::make_evdev_joystick("evemu:pad.evemu", {}, error) == nullptr);
  CHECK(error.find("evdev:/dev/input/eventN") != std::string::npos);
  CHECK(cr10::hal::make_evdev_joystick("evdev:", {}, error) == nullptr);
  cr10::hal::GamepadMapping bad;
  bad.button_deadman = -1;
  bad.trigger_deadman = -1;
  CHECK(cr10::hal::make_evdev_joystick("auto", bad, error) == nullptr);
  CHECK(error.find("deadman") != std::string::npos);
}

TEST_CASE("opening a missing or non-input device fails with an operator message", "[evdev]") {
  std::string error;
  EvdevOptions o;
  o.device = "/nonexistent/event99";
  EvdevJoystick missing(o);
  CHECK_FALSE(missing.init(error));
  CHECK(error.find("/nonexistent/event99") != std::string::npos);
  CHECK(error.find("cr10-joy list") != std::string::npos);
  JoystickState s;
  CHECK(missing.read(0, s) == DeviceStatus::kNoData);

  o.device = "/dev/null";
  EvdevJoystick not_input(o);
  CHECK_FALSE(not_input.init(error));
  CHECK(error.find("not") != std::string::npos);

  o.device = "auto";
  o.input_dir = "/nonexistent/input";
  EvdevJoystick none(o);
  CHECK_FALSE(none.init(error));
  CHECK(error.find("/nonexistent/input") != std::string::npos);
  none.shutdown();
  none.shutdown();  // idempotent
}

TEST_CASE("permission errors tell the operator about the input group and the udev rule",
          "[evdev]") {
  const std::string msg = cr10::hal::input_open_error("/dev/input/event5", EACCES);
  CHECK(msg.find("/dev/input/event5") != std::string::npos);
  CHECK(msg.find("'input' group") != std::string::npos);
  CHECK(msg.find("udev") != std::string::npos);
  std::string error;
  const auto list = cr10::hal::list_input_devices("/nonexistent/input", error);
  CHECK(list.empty());
  CHECK(error.find("/nonexistent/input") != std::string::npos);
  const auto d = cr10::hal::describe_input_device("/dev/null");
  CHECK_FALSE(d.suitable);
  CHECK_FALSE(d.reason.empty());
}

TEST_CASE("uinput gamepad: axes and buttons arrive through the reader thread", "[.][uinput]") {
  if (!uinput_available()) {
    WARN("SKIPPED: /dev/uinput not available (no virtual gamepad can be created here)");
    SUCCEED();
    return;
  }
  VirtualPad pad(unique_name());
  REQUIRE(pad.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // udev creates the node
  EvdevOptions o;
  o.device = pad.devnode();
  o.mapping.deadzone = 0.0F;
  o.mapping.trigger_deadman = ABS_RZ;
  o.heartbeat_ns = 20'000'000;
  EvdevJoystick joy(o);
  std::string error;
  REQUIRE(joy.init(error));
  JoystickState s;
  DeviceStatus st = DeviceStatus::kNoData;
  REQUIRE(wait_for(joy, s, st, [&] { return st == DeviceStatus::kOk; }));
  CHECK(s.connected);
  pad.emit(EV_ABS, ABS_X, 32767);
  pad.emit(EV_ABS, ABS_Y, -32768);
  pad.emit(EV_KEY, BTN_TR, 1);
  pad.syn();
  CHECK(wait_for(joy, s, st, [&] {
    return s.vx > 0.6F && s.vy > 0.6F && (s.buttons & cr10::hal::kButtonDeadman) != 0U;
  }));
  pad.emit(EV_KEY, BTN_TR, 0);
  pad.emit(EV_ABS, ABS_RZ, 1023);
  pad.emit(EV_KEY, BTN_EAST, 1);
  pad.syn();
  CHECK(wait_for(joy, s, st, [&] {
    return s.buttons == (cr10::hal::kButtonDeadman | cr10::hal::kButtonStop);
  }));
  // Heartbeat: a resting device keeps publishing.
  const std::uint64_t seq = s.sequence;
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  REQUIRE(joy.read(0, s) == DeviceStatus::kOk);
  CHECK(s.sequence > seq + 2);
  CHECK(joy.stats().heartbeats > 2U);
  joy.shutdown();
}

TEST_CASE("uinput gamepad: unplugging reports disconnected and replugging reconnects",
          "[.][uinput]") {
  if (!uinput_available()) {
    WARN("SKIPPED: /dev/uinput not available (no virtual gamepad can be created here)");
    SUCCEED();
    return;
  }
  const std::string name = unique_name() + " hotplug";
  auto pad = std::make_unique<VirtualPad>(name);
  REQUIRE(pad->ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EvdevOptions o;
  o.device = "name=" + name;
  o.reconnect_period_ns = 20'000'000;
  EvdevJoystick joy(o);
  std::string error;
  REQUIRE(joy.init(error));
  JoystickState s;
  DeviceStatus st = DeviceStatus::kNoData;
  REQUIRE(wait_for(joy, s, st, [&] { return st == DeviceStatus::kOk; }));
  pad->emit(EV_KEY, BTN_TR, 1);
  pad->syn();
  REQUIRE(wait_for(joy, s, st, [&] { return s.buttons == cr10::hal::kButtonDeadman; }));

  pad->destroy();
  REQUIRE(wait_for(joy, s, st, [&] { return st == DeviceStatus::kDisconnected; }));
  CHECK_FALSE(s.connected);
  CHECK(s.buttons == 0U);
  CHECK(s.vx == 0.0F);
  const std::uint64_t gone_seq = s.sequence;

  pad = std::make_unique<VirtualPad>(name);
  REQUIRE(pad->ok());
  REQUIRE(wait_for(joy, s, st, [&] { return st == DeviceStatus::kOk; }));
  CHECK(s.connected);
  CHECK(s.sequence > gone_seq);
  CHECK(s.buttons == 0U);  // the new device starts released: the core re-arms
  CHECK(joy.stats().disconnects == 1U);
  CHECK(joy.stats().reconnects == 1U);
  pad->emit(EV_KEY, BTN_TR, 1);
  pad->syn();
  CHECK(wait_for(joy, s, st, [&] { return s.buttons == cr10::hal::kButtonDeadman; }));
  joy.shutdown();
}

TEST_CASE("uinput gamepad: auto finds the virtual pad and list describes it", "[.][uinput]") {
  if (!uinput_available()) {
    WARN("SKIPPED: /dev/uinput not available (no virtual gamepad can be created here)");
    SUCCEED();
    return;
  }
  const std::string name = unique_name() + " list";
  VirtualPad pad(name);
  REQUIRE(pad.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::string error;
  const auto list = cr10::hal::list_input_devices("/dev/input", error);
  bool found = false;
  for (const auto& d : list) {
    if (d.name == name) {
      found = true;
      CHECK(d.suitable);
      CHECK(d.vendor == 0x045e);
      CHECK(d.axis_table[ABS_X].maximum == 32767);
      CHECK(d.buttons.size() == 4U);
    }
  }
  CHECK(found);
}
