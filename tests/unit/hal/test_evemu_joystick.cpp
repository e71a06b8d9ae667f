// EvemuJoystick: evemu format parsing, replay timing, and the bundled gamepad recording.
#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "hal_codec/joystick_spec.hpp"
#include "hal_host/evemu_joystick.hpp"

using cr10::hal::DeviceStatus;
using cr10::hal::EvemuJoystick;
using cr10::hal::EvemuRecording;
using cr10::hal::EvemuReplayOptions;
using cr10::hal::JoystickState;

namespace {

const char* const kHeader =
    "# EVEMU 1.3\n"
    "# Input device name: \"Test pad\"\n"
    "N: Test pad # with a hash\n"
    "I: 0003 045e 028e 0114\n"
    "P: 00 00 00 00 00 00 00 00\n"
    "B: 00 0b 00 00 00 00 00 00 00\n"
    "B: 01 00 00 00 00 00 00 00 00\n"
    "B: 01 00 00 00 00 00 00 00 00\n"
    "B: 01 00 00 00 00 00 00 00 00\n"
    "B: 01 00 00 00 00 00 00 00 00\n"
    "B: 01 00 00 00 00 00 00 db 7c\n"
    "B: 03 3f 00 03 00 00 00 00 00\n"
    "A: 00 -32768 32767 16 128 0\n"
    "A: 01 -32768 32767 16 128 0 # ABS_Y\n"
    "A: 05 0 1023 0 0\n";

bool parse(const std::string& text, EvemuRecording& rec, std::string& error) {
  std::istringstream in(text);
  return cr10::hal::parse_evemu(in, "pad.evemu", rec, error);
}

EvemuReplayOptions options() {
  EvemuReplayOptions o;
  o.mapping.deadzone = 0.0F;
  return o;
}

}  // namespace

TEST_CASE("the evemu description and events parse with their fields", "[evemu]") {
  EvemuRecording rec;
  std::string error;
  REQUIRE(parse(std::string(kHeader) +
                    "E: 0.000001 0001 0137 0001\t# EV_KEY / BTN_TR 1\n"
                    "E: 0.000001 0000 0000 0000\t# ------------ SYN_REPORT (0) ---------- +0ms\n"
                    "\r\n"
                    "E: 1.250000 0003 0000 -001\n"
                    "E: 1.250000 0000 0000 0000\n",
                rec, error));
  CHECK(error.empty());
  CHECK(rec.name == "Test pad # with a hash");
  CHECK(rec.bustype == 0x3);
  CHECK(rec.vendor == 0x45e);
  CHECK(rec.product == 0x28e);
  CHECK(rec.version == 0x114);
  CHECK(rec.axes[ABS_X].minimum == -32768);
  CHECK(rec.axes[ABS_X].maximum == 32767);
  CHECK(rec.axes[ABS_X].fuzz == 16);
  CHECK(rec.axes[ABS_X].flat == 128);
  CHECK(rec.axes[ABS_RZ].maximum == 1023);  // 1.1 format: no resolution field
  CHECK(rec.axes[ABS_Z].maximum == 0);      // absent
  const std::vector<int> keys = {BTN_SOUTH,  BTN_EAST,  BTN_NORTH, BTN_WEST,   BTN_TL,    BTN_TR,
                                 BTN_SELECT, BTN_START, BTN_MODE,  BTN_THUMBL, BTN_THUMBR};
  CHECK(rec.keys == keys);
  REQUIRE(rec.events.size() == 4U);
  CHECK(rec.events[0].time_ns == 1000);
  CHECK(rec.events[0].type == EV_KEY);
  CHECK(rec.events[0].code == BTN_TR);
  CHECK(rec.events[0].value == 1);
  CHECK(rec.events[2].time_ns == 1'250'000'000);
  CHECK(rec.events[2].value == -1);
}

TEST_CASE("evemu parse errors name the source and the line", "[evemu]") {
  struct Case {
    std::string text;
    std::string where;
    std::string what;
  };
  const std::string h(kHeader);  // 15 lines
  const std::vector<Case> cases = {
      {h + "E: 0.1 0003 0000\n", "pad.evemu:16:", "needs 'sec.usec type code value'"},
      {h + "E: x.000001 0003 0000 5\n", "pad.evemu:16:", "time"},
      {h + "E: 0.000001 00zz 0000 5\n", "pad.evemu:16:", "type"},
      {h + "E: 0.000001 0003 0000 five\n", "pad.evemu:16:", "value"},
      {h + "E: 0.500000 0003 0000 5\nE: 0.400000 0000 0000 0\n", "pad.evemu:17:", "backwards"},
      {h + "E: 0.500000 0003 0000 5\nA: 02 0 255 0 0 0\n", "pad.evemu:17:", "after the first"},
      {h + "Q: what\n", "pad.evemu:16:", "unknown line type"},
      {h + "garbage\n", "pad.evemu:16:", "expected"},
      {"N: pad\nI: 0003 045e\n", "pad.evemu:2:", "I: needs 4"},
      {"N: pad\nI: 0003 045e 028e 0114\nA: 00 10 5 0 0 0\n", "pad.evemu:3:", "below minimum"},
      {"N: pad\nI: 0003 045e 028e 0114\nA: 00 -1 1 0\n", "pad.evemu:3:", "A: needs"},
      {"N: pad\nI: 0003 045e 028e 0114\nB: 01 00 00\n", "pad.evemu:3:", "B: needs 9"},
      {"N: pad\nE: 0.000001 0000 0000 0\n", "pad.evemu:2:", "before the N: and I:"},
      {"# EVEMU 1.3\nI: 0003 045e 028e 0114\n", "pad.evemu:3:", "missing 'N:'"},
      {h, "pad.evemu:16:", "no events"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.text);
    EvemuRecording rec;
    std::string error;
    CHECK_FALSE(parse(c.text, rec, error));
    CAPTURE(error);
    CHECK(error.rfind(c.where, 0) == 0);
    CHECK(error.find(c.what) != std::string::npos);
  }
  EvemuRecording rec;
  std::string error;
  CHECK_FALSE(cr10::hal::load_evemu_file("/nonexistent/pad.evemu", rec, error));
  CHECK(error.find("cannot open") != std::string::npos);
}

TEST_CASE("replay feeds each event when its time since the first read has come", "[evemu]") {
  EvemuRecording rec;
  std::string error;
  REQUIRE(parse(std::string(kHeader) + "E: 0.000001 0001 0137 0001\n"
                                       "E: 0.000001 0000 0000 0000\n"
                                       "E: 0.100001 0003 0000 32767\n"
                                       "E: 0.100001 0000 0000 0000\n"
                                       "E: 0.250001 0003 0000 -32768\n"
                                       "E: 0.250001 0000 0000 0000\n",
                rec, error));
  EvemuReplayOptions o = options();
  o.heartbeat_ns = 0;
  EvemuJoystick joy(rec, "evemu:test", o);
  REQUIRE(joy.init(error));
  const std::int64_t t0 = 5'000'000'000;
  JoystickState s;
  REQUIRE(joy.read(t0, s) == DeviceStatus::kOk);
  CHECK(s.buttons == cr10::hal::kButtonDeadman);
  CHECK(s.vx == 0.0F);
  CHECK(s.receive_time_ns == t0);
  CHECK(s.sequence == 1U);
  CHECK(s.connected);
  REQUIRE(joy.read(t0 + 99'999'999, s) == DeviceStatus::kOk);
  CHECK(s.vx == 0.0F);
  CHECK(s.sequence == 1U);
  REQUIRE(joy.read(t0 + 100'000'000, s) == DeviceStatus::kOk);
  CHECK(s.vx == Approx(1.0F));
  CHECK(s.receive_time_ns == t0 + 100'000'000);
  CHECK(s.sequence == 2U);
  CHECK_FALSE(joy.finished());
  // A late tick catches up on everything due, in order.
  REQUIRE(joy.read(t0 + 900'000'000, s) == DeviceStatus::kOk);
  CHECK(s.vx == Approx(-1.0F));
  CHECK(s.receive_time_ns == t0 + 250'000'000);
  CHECK(joy.finished());
  CHECK(joy.duration_ns() == 250'000'000);
  CHECK(std::string(joy.name()) == "evemu:test");
}

TEST_CASE("replay republishes a silent state at the heartbeat period", "[evemu]") {
  EvemuRecording rec;
  std::string error;
  REQUIRE(parse(std::string(kHeader) + "E: 0.000001 0001 0137 0001\n"
                                       "E: 0.000001 0000 0000 0000\n"
                                       "E: 2.000001 0001 0137 0000\n"
                                       "E: 2.000001 0000 0000 0000\n",
                rec, error));
  EvemuReplayOptions o = options();
  o.heartbeat_ns = 50'000'000;
  EvemuJoystick joy(rec, "evemu:test", o);
  REQUIRE(joy.init(error));
  JoystickState s;
  std::uint64_t last_seq = 0;
  std::int64_t max_age = 0;
  for (std::int64_t t = 0; t < 1'900'000'000; t += 8'000'000) {
    REQUIRE(joy.read(t, s) == DeviceStatus::kOk);
    CHECK(s.sequence >= last_seq);
    last_seq = s.sequence;
    max_age = std::max(max_age, t - s.receive_time_ns);
    CHECK(s.receive_time_ns <= t);
  }
  CHECK(max_age < 50'000'000);
  CHECK(last_seq > 30U);
}

TEST_CASE("a looped replay starts over after the last event", "[evemu]") {
  EvemuRecording rec;
  std::string error;
  REQUIRE(parse(std::string(kHeader) + "E: 0.000001 0003 0000 32767\n"
                                       "E: 0.000001 0000 0000 0000\n"
                                       "E: 0.200001 0003 0000 -32768\n"
                                       "E: 0.200001 0000 0000 0000\n",
                rec, error));
  EvemuReplayOptions o = options();
  o.loop = true;
  o.heartbeat_ns = 0;
  EvemuJoystick joy(rec, "evemu:test", o);
  REQUIRE(joy.init(error));
  JoystickState s;
  REQUIRE(joy.read(0, s) == DeviceStatus::kOk);
  CHECK(s.vx == Approx(1.0F));
  REQUIRE(joy.read(250'000'000, s) == DeviceStatus::kOk);
  CHECK(s.vx == Approx(-1.0F));
  // Period = duration 0.2 s + 0.1 s gap.
  REQUIRE(joy.read(300'000'000, s) == DeviceStatus::kOk);
  CHECK(s.vx == Approx(1.0F));
  CHECK(s.receive_time_ns == 300'000'000);
  CHECK_FALSE(joy.finished());
}

TEST_CASE("the bundled recording decodes to a closed loop drawn with the deadman held", "[evemu]") {
  const std::string path = std::string(CR10_SOURCE_DIR) + "/data/gamepad/xbox_ellipse.evemu";
  std::string error;
  auto joy = cr10::hal::make_evemu_joystick("evemu:" + path, cr10::hal::GamepadMapping{}, error);
  REQUIRE(joy);
  REQUIRE(joy->init(error));
  CHECK(std::string(joy->name()).find("X-Box") != std::string::npos);
  auto& replay = dynamic_cast<EvemuJoystick&>(*joy);
  REQUIRE(replay.recording().axes[ABS_X].flat == 128);
  REQUIRE(replay.recording().axes[ABS_Z].maximum == 1023);

  std::vector<JoystickState> moving;
  bool deadman_released_while_moving = false;
  JoystickState s;
  std::size_t allocations = 0;
  const std::int64_t tick = 8'000'000;
  for (std::int64_t t = 0; t < replay.duration_ns() + 200'000'000; t += tick) {
    cr10::test::AllocationScope scope;
    const DeviceStatus st = joy->read(t, s);
    allocations += scope.allocations();
    REQUIRE(st == DeviceStatus::kOk);
    CHECK(t - s.receive_time_ns < 50'000'000);
    if (std::hypot(s.vx, s.vy) > 0.3F) {
      moving.push_back(s);
      if ((s.buttons & cr10::hal::kButtonDeadman) == 0U) {
        deadman_released_while_moving = true;
      }
    }
  }
  CHECK(allocations == 0U);
  CHECK(replay.finished());
  CHECK_FALSE(deadman_released_while_moving);
  // Released at the end, stick centred.
  CHECK(s.buttons == 0U);
  CHECK(s.vx == 0.0F);
  CHECK(s.vy == 0.0F);

  REQUIRE(moving.size() > 300U);
  // Counter-clockwise with stick up = +vy: the heading angle grows by two full turns.
  double turned = 0.0;
  double prev = std::atan2(moving.front().vy, moving.front().vx);
  float max_vx = 0.0F;
  float max_vy = 0.0F;
  for (const JoystickState& m : moving) {
    const double a = std::atan2(m.vy, m.vx);
    double d = a - prev;
    d -= 2.0 * std::numbers::pi * std::round(d / (2.0 * std::numbers::pi));
    turned += d;
    prev = a;
    max_vx = std::max(max_vx, std::fabs(m.vx));
    max_vy = std::max(max_vy, std::fabs(m.vy));
  }
  CHECK(turned == Approx(4.0 * std::numbers::pi).margin(0.3));
  // Closed: the loop ends where it started.
  const JoystickState& a = moving.front();
  const JoystickState& b = moving.back();
  CHECK(std::hypot(a.vx - b.vx, a.vy - b.vy) < 0.1F);
  // Ellipse semi-axes 0.8 and 0.5 before the default 0.1 deadzone rescale.
  CHECK(max_vx == Approx((0.8F - 0.1F) / 0.9F).margin(0.02));
  CHECK(max_vy == Approx((0.5F - 0.1F) / 0.9F).margin(0.02));
}

TEST_CASE("evemu specs build replay joysticks, other specs are refused", "[evemu]") {
  std::string error;
  CHECK(cr10::hal::make_evemu_joystick("evdev:/dev/input/event0", {}, error) == nullptr);
  CHECK(error.find("evemu:FILE") != std::string::npos);
  CHECK(cr10::hal::make_evemu_joystick("evemu:", {}, error) == nullptr);
  cr10::hal::GamepadMapping bad;
  bad.deadzone = -1.0F;
  CHECK(cr10::hal::make_evemu_joystick("evemu:x.evemu", bad, error) == nullptr);
  CHECK(error.find("deadzone") != std::string::npos);
  auto missing = cr10::hal::make_evemu_joystick("evemu:/nonexistent.evemu", {}, error);
  REQUIRE(missing);
  CHECK_FALSE(missing->init(error));
  CHECK(error.find("/nonexistent.evemu") != std::string::npos);
  CHECK(cr10::hal::classify_joystick_spec("evemu:x") == cr10::hal::JoystickSpecKind::kEvemu);
}
