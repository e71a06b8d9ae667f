// GamepadDecoder: normalization, deadzone, mapping, buttons, triggers, hats, frames, SYN_DROPPED.
#include <fcntl.h>
#include <linux/input.h>
#include <poll.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "hal_codec/gamepad_decoder.hpp"
#include "hal_codec/joystick_spec.hpp"

using cr10::hal::AxisInfo;
using cr10::hal::AxisTable;
using cr10::hal::FeedResult;
using cr10::hal::GamepadDecoder;
using cr10::hal::GamepadMapping;
using cr10::hal::InputEvent;
using cr10::hal::JoystickState;

namespace {

AxisTable pad_axes(int min, int max, int flat = 0, int fuzz = 0) {
  AxisTable t{};
  t[ABS_X] = AxisInfo{min, max, flat, fuzz, 0};
  t[ABS_Y] = AxisInfo{min, max, flat, fuzz, 0};
  t[ABS_RX] = AxisInfo{min, max, flat, fuzz, 0};
  t[ABS_RY] = AxisInfo{min, max, flat, fuzz, 0};
  t[ABS_Z] = AxisInfo{0, 1023, 0, 0, 0};
  t[ABS_RZ] = AxisInfo{0, 1023, 0, 0, 0};
  t[ABS_HAT0X] = AxisInfo{-1, 1, 0, 0, 0};
  t[ABS_HAT0Y] = AxisInfo{-1, 1, 0, 0, 0};
  return t;
}

GamepadMapping no_deadzone() {
  GamepadMapping m;
  m.deadzone = 0.0F;
  return m;
}

struct Feeder {
  GamepadDecoder& dec;
  std::int64_t t_ns = 0;
  FeedResult abs(std::uint16_t code, std::int32_t v) {
    return dec.feed(InputEvent{t_ns, EV_ABS, code, v});
  }
  FeedResult key(std::uint16_t code, std::int32_t v) {
    return dec.feed(InputEvent{t_ns, EV_KEY, code, v});
  }
  FeedResult syn() {
    t_ns += 4'000'000;
    return dec.feed(InputEvent{t_ns, EV_SYN, SYN_REPORT, 0});
  }
  FeedResult dropped() { return dec.feed(InputEvent{t_ns, EV_SYN, SYN_DROPPED, 0}); }
  const JoystickState& stick(std::int32_t x, std::int32_t y) {
    abs(ABS_X, x);
    abs(ABS_Y, y);
    syn();
    return dec.state();
  }
};

}  // namespace

TEST_CASE("axes normalize to [-1, 1] around the absinfo centre for asymmetric ranges",
          "[gamepad_decoder]") {
  struct Range {
    int min, max;
  };
  const Range ranges[] = {{0, 255}, {-32768, 32767}, {0, 1023}, {-512, 511}};
  std::mt19937 rng(1234);
  for (const Range& r : ranges) {
    CAPTURE(r.min, r.max);
    GamepadDecoder dec;
    GamepadMapping m = no_deadzone();
    m.invert_vy = false;
    REQUIRE(dec.configure(m, pad_axes(r.min, r.max)));
    Feeder f{dec};
    const JoystickState& lo = f.stick(r.min, r.min);
    CHECK(lo.vx == Approx(-std::sqrt(0.5F)).margin(1e-6));  // limited to the unit circle
    CHECK(lo.vy == Approx(-std::sqrt(0.5F)).margin(1e-6));
    f.stick(r.max, 0);
    CHECK(dec.normalized_axis(ABS_X) == Approx(1.0F).margin(1e-6));
    f.stick(r.min, 0);
    CHECK(dec.normalized_axis(ABS_X) == Approx(-1.0F).margin(1e-6));
    const double centre = 0.5 * (r.min + r.max);
    const double half = 0.5 * (r.max - r.min);
    std::uniform_int_distribution<int> pick(r.min, r.max);
    for (int i = 0; i < 200; ++i) {
      const int v = pick(rng);
      f.stick(v, static_cast<std::int32_t>(std::lround(centre)));
      CHECK(dec.normalized_axis(ABS_X) == Approx((v - centre) / half).margin(1e-5));
      // One axis alone: the output equals the normalized value (no deadzone).
      CHECK(dec.state().vx == Approx((v - centre) / half).margin(1e-5));
    }
    // Out-of-range raw values clamp.
    f.stick(r.max + 1000, 0);
    CHECK(dec.normalized_axis(ABS_X) == Approx(1.0F));
  }
}

TEST_CASE("the deadzone is cut out and the rest rescaled continuously to full deflection",
          "[gamepad_decoder]") {
  for (auto shape : {cr10::hal::DeadzoneShape::kRadial, cr10::hal::DeadzoneShape::kPerAxis}) {
    CAPTURE(static_cast<int>(shape));
    GamepadDecoder dec;
    GamepadMapping m;
    m.deadzone = 0.2F;
    m.deadzone_shape = shape;
    m.invert_vy = false;
    REQUIRE(dec.configure(m, pad_axes(0, 1023)));
    Feeder f{dec};
    float prev = 0.0F;
    float max_step = 0.0F;
    for (int v = 512; v <= 1023; ++v) {
      const float out = f.stick(v, 512).vx;
      const float n = dec.normalized_axis(ABS_X);
      if (n <= 0.2F) {
        CHECK(out == Approx(0.0F).margin(1e-5));
      } else {
        CHECK(out == Approx((n - 0.2F) / 0.8F).margin(1e-5));
      }
      max_step = std::max(max_step, std::fabs(out - prev));
      prev = out;
    }
    CHECK(prev == Approx(1.0F));
    // One raw count is 1/511.5 normalized; after rescaling by 1/(1 - 0.2) a step stays below
    // 1.5 counts: no jump at the deadzone edge.
    CHECK(max_step < 1.5F / (511.5F * 0.8F));
  }
}

TEST_CASE("the radial deadzone keeps the stick direction, the per-axis one snaps to the axis",
          "[gamepad_decoder]") {
  GamepadDecoder radial;
  GamepadDecoder per_axis;
  GamepadMapping m;
  m.deadzone = 0.2F;
  m.invert_vy = false;
  REQUIRE(radial.configure(m, pad_axes(-32768, 32767)));
  m.deadzone_shape = cr10::hal::DeadzoneShape::kPerAxis;
  REQUIRE(per_axis.configure(m, pad_axes(-32768, 32767)));
  Feeder fr{radial};
  Feeder fp{per_axis};
  // Mostly right with a small upward component: angle atan2(0.1, 0.8).
  const auto x = static_cast<std::int32_t>(0.8 * 32767.5);
  const auto y = static_cast<std::int32_t>(0.1 * 32767.5);
  const JoystickState& r = fr.stick(x, y);
  CHECK(std::atan2(r.vy, r.vx) == Approx(std::atan2(0.1, 0.8)).margin(1e-3));
  CHECK(std::hypot(r.vx, r.vy) == Approx((std::hypot(0.8, 0.1) - 0.2) / 0.8).margin(1e-3));
  const JoystickState& p = fp.stick(x, y);
  CHECK(p.vy == 0.0F);
  CHECK(p.vx == Approx(0.75F).margin(1e-3));
}

TEST_CASE("flat and fuzz from absinfo widen the deadzone", "[gamepad_decoder]") {
  GamepadDecoder dec;
  GamepadMapping m;
  m.deadzone = 0.01F;
  REQUIRE(dec.configure(m, pad_axes(0, 255, 32, 4)));  // flat 32/127.5 = 0.25
  Feeder f{dec};
  CHECK(f.stick(127 + 31, 128).vx == 0.0F);
  CHECK(f.stick(127 + 36, 128).vx > 0.0F);
}

TEST_CASE("axis mapping and inversion follow the mapping, stick up is +vy by default",
          "[gamepad_decoder]") {
  GamepadDecoder dec;
  REQUIRE(dec.configure(no_deadzone(), pad_axes(-32768, 32767)));
  Feeder f{dec};
  const JoystickState& up = f.stick(0, -32768);
  CHECK(up.vy == Approx(1.0F).margin(1e-4));
  CHECK(up.vx == Approx(0.0F).margin(1e-4));
  const JoystickState& right = f.stick(32767, 0);
  CHECK(right.vx == Approx(1.0F).margin(1e-4));

  GamepadMapping m = no_deadzone();
  m.axis_vx = ABS_RX;
  m.axis_vy = ABS_RY;
  m.invert_vx = true;
  m.invert_vy = false;
  REQUIRE(dec.configure(m, pad_axes(-32768, 32767)));
  f.abs(ABS_X, 32767);  // unmapped now
  f.abs(ABS_RX, 32767);
  f.abs(ABS_RY, 16384);
  f.syn();
  CHECK(dec.state().vx == Approx(-0.894F).margin(2e-3));
  CHECK(dec.state().vy == Approx(0.447F).margin(2e-3));
}

TEST_CASE("mapped buttons set their logical bits, autorepeat counts as held", "[gamepad_decoder]") {
  GamepadDecoder dec;
  REQUIRE(dec.configure(GamepadMapping{}, pad_axes(-32768, 32767)));
  Feeder f{dec};
  f.key(BTN_TR, 1);
  f.syn();
  CHECK(dec.state().buttons == cr10::hal::kButtonDeadman);
  f.key(BTN_SELECT, 1);
  f.key(BTN_EAST, 1);
  f.key(BTN_SOUTH, 1);  // unmapped
  f.syn();
  CHECK(dec.state().buttons ==
        (cr10::hal::kButtonDeadman | cr10::hal::kButtonModeCycle | cr10::hal::kButtonStop));
  f.key(BTN_TR, 2);
  f.key(BTN_SELECT, 0);
  f.key(BTN_EAST, 0);
  f.syn();
  CHECK(dec.state().buttons == cr10::hal::kButtonDeadman);
  f.key(BTN_TR, 0);
  f.syn();
  CHECK(dec.state().buttons == 0U);
}

TEST_CASE("an analog trigger holds the deadman above its threshold, with hysteresis",
          "[gamepad_decoder]") {
  for (int code : {ABS_RZ, ABS_GAS, ABS_BRAKE, ABS_Z}) {
    CAPTURE(code);
    GamepadDecoder dec;
    GamepadMapping m;
    m.trigger_deadman = code;
    m.trigger_threshold = 0.5F;
    AxisTable axes = pad_axes(-32768, 32767);
    axes[static_cast<std::size_t>(code)] = AxisInfo{0, 1023, 0, 0, 0};
    REQUIRE(dec.configure(m, axes));
    Feeder f{dec};
    const auto at = [&](double frac) {
      f.abs(static_cast<std::uint16_t>(code), static_cast<std::int32_t>(frac * 1023.0));
      f.syn();
      return (dec.state().buttons & cr10::hal::kButtonDeadman) != 0U;
    };
    CHECK_FALSE(at(0.0));
    CHECK_FALSE(at(0.49));
    CHECK(at(0.52));
    CHECK(at(0.47));  // inside the hysteresis band: still held
    CHECK_FALSE(at(0.44));
    CHECK_FALSE(at(0.49));
    CHECK(at(1.0));
    // The button deadman still works alongside the trigger.
    at(0.0);
    f.key(BTN_TR, 1);
    f.syn();
    CHECK((dec.state().buttons & cr10::hal::kButtonDeadman) != 0U);
  }
}

TEST_CASE("hats and d-pad buttons drive vx/vy digitally while the stick is idle",
          "[gamepad_decoder]") {
  GamepadDecoder dec;
  GamepadMapping m;
  m.hat_speed = 0.5F;
  REQUIRE(dec.configure(m, pad_axes(-32768, 32767)));
  Feeder f{dec};
  f.abs(ABS_HAT0Y, -1);  // up
  f.syn();
  CHECK(dec.state().vy == Approx(0.5F));
  CHECK(dec.state().vx == 0.0F);
  f.abs(ABS_HAT0X, 1);  // up-right: length stays hat_speed
  f.syn();
  CHECK(std::hypot(dec.state().vx, dec.state().vy) == Approx(0.5F));
  CHECK(dec.state().vx > 0.0F);
  f.abs(ABS_HAT0X, 0);
  f.abs(ABS_HAT0Y, 0);
  f.key(BTN_DPAD_LEFT, 1);
  f.syn();
  CHECK(dec.state().vx == Approx(-0.5F));
  // The stick wins over the hat.
  f.stick(32767, 0);
  CHECK(dec.state().vx == Approx(1.0F).margin(1e-3));
  m.hat_axes = false;
  REQUIRE(dec.configure(m, pad_axes(-32768, 32767)));
  f.abs(ABS_HAT0X, 1);
  f.syn();
  CHECK(dec.state().vx == 0.0F);
}

TEST_CASE("state changes only on SYN_REPORT, with the report's time and a new sequence",
          "[gamepad_decoder]") {
  GamepadDecoder dec;
  REQUIRE(dec.configure(no_deadzone(), pad_axes(-32768, 32767)));
  Feeder f{dec};
  CHECK(dec.state().sequence == 0U);
  CHECK(f.abs(ABS_X, 32767) == FeedResult::kPending);
  CHECK(f.key(BTN_TR, 1) == FeedResult::kPending);
  CHECK(dec.state().vx == 0.0F);
  CHECK(dec.state().buttons == 0U);
  CHECK(f.syn() == FeedResult::kCommitted);
  CHECK(dec.state().vx == Approx(1.0F));
  CHECK(dec.state().buttons == cr10::hal::kButtonDeadman);
  CHECK(dec.state().sequence == 1U);
  CHECK(dec.state().receive_time_ns == f.t_ns);
  CHECK(dec.state().connected);
  f.syn();
  CHECK(dec.state().sequence == 2U);
  CHECK(f.dec.feed(InputEvent{0, EV_MSC, MSC_SCAN, 7}) == FeedResult::kDiscarded);
}

TEST_CASE("SYN_DROPPED discards the frame up to the next SYN_REPORT, then resync recovers",
          "[gamepad_decoder]") {
  GamepadDecoder dec;
  REQUIRE(dec.configure(no_deadzone(), pad_axes(-32768, 32767)));
  Feeder f{dec};
  f.stick(16384, 0);
  const float before = dec.state().vx;
  const std::uint64_t seq = dec.state().sequence;
  f.abs(ABS_X, -32768);  // partial frame, lost
  CHECK(f.dropped() == FeedResult::kDropped);
  CHECK(dec.dropping());
  CHECK(f.abs(ABS_X, 32767) == FeedResult::kDiscarded);
  CHECK(f.key(BTN_TR, 1) == FeedResult::kDiscarded);
  CHECK(f.syn() == FeedResult::kDiscarded);
  CHECK_FALSE(dec.dropping());
  CHECK(dec.state().vx == before);
  CHECK(dec.state().sequence == seq);
  CHECK(dec.dropped_count() == 1U);
  // The backend resyncs from the device state.
  dec.seed_axis(ABS_X, 32767);
  dec.seed_key(BTN_TR, true);
  dec.commit(123);
  CHECK(dec.state().vx == Approx(1.0F));
  CHECK(dec.state().buttons == cr10::hal::kButtonDeadman);
  CHECK(dec.state().receive_time_ns == 123);
  // Normal frames afterwards.
  f.stick(0, 0);
  CHECK(dec.state().vx == Approx(0.0F).margin(1e-4));
  // libevdev path: discard_frame() and the sync deltas as ordinary events.
  f.abs(ABS_X, 100);
  dec.discard_frame();
  f.abs(ABS_Y, -32768);
  f.syn();
  CHECK(dec.normalized_axis(ABS_X) == Approx(0.0F).margin(1e-4));
  CHECK(dec.state().vy == Approx(1.0F).margin(1e-4));
}

TEST_CASE("software fuzz holds small changes like the kernel's filter", "[gamepad_decoder]") {
  GamepadDecoder dec;
  GamepadMapping m = no_deadzone();
  m.software_fuzz = true;
  REQUIRE(dec.configure(m, pad_axes(-1000, 1000, 0, 40)));
  Feeder f{dec};
  f.stick(500, 0);
  f.stick(510, 0);  // within fuzz/2: held
  CHECK(dec.normalized_axis(ABS_X) == Approx(0.5F));
  f.stick(600, 0);  // beyond 2*fuzz: taken as is
  CHECK(dec.normalized_axis(ABS_X) == Approx(0.6F));
}

TEST_CASE("mapping validation names the offending field", "[gamepad_decoder]") {
  using cr10::hal::validate_mapping;
  GamepadMapping m;
  CHECK(validate_mapping(m) == nullptr);
  m.deadzone = 1.5F;
  REQUIRE(validate_mapping(m) != nullptr);
  CHECK(std::strncmp(validate_mapping(m), "deadzone", 8) == 0);
  m = GamepadMapping{};
  m.deadzone = std::nanf("");
  CHECK(validate_mapping(m) != nullptr);
  m = GamepadMapping{};
  m.axis_vy = m.axis_vx;
  CHECK(std::strncmp(validate_mapping(m), "axis_vy", 7) == 0);
  m = GamepadMapping{};
  m.trigger_deadman = 200;
  CHECK(std::strncmp(validate_mapping(m), "trigger_deadman", 15) == 0);
  GamepadDecoder dec;
  const char* err = nullptr;
  AxisTable no_y = pad_axes(0, 255);
  no_y[ABS_Y] = AxisInfo{};
  CHECK_FALSE(dec.configure(GamepadMapping{}, no_y, &err));
  REQUIRE(err != nullptr);
  CHECK(std::strncmp(err, "axis_vy", 7) == 0);
}

TEST_CASE("gamepad code names resolve both ways and specs classify by prefix",
          "[gamepad_decoder]") {
  int code = -1;
  CHECK(cr10::hal::gamepad_code_from_name("BTN_TR", code));
  CHECK(code == BTN_TR);
  CHECK(cr10::hal::gamepad_code_from_name("BTN_B", code));
  CHECK(code == BTN_EAST);
  CHECK(cr10::hal::gamepad_code_from_name("ABS_GAS", code));
  CHECK(code == ABS_GAS);
  CHECK_FALSE(cr10::hal::gamepad_code_from_name("BTN_NOPE", code));
  CHECK(std::string(cr10::hal::gamepad_code_name(BTN_SOUTH, false)) == "BTN_SOUTH");
  CHECK(std::string(cr10::hal::gamepad_code_name(ABS_RZ, true)) == "ABS_RZ");
  using cr10::hal::classify_joystick_spec;
  using cr10::hal::JoystickSpecKind;
  CHECK(classify_joystick_spec("evdev:/dev/input/event3") == JoystickSpecKind::kEvdev);
  CHECK(classify_joystick_spec("auto") == JoystickSpecKind::kEvdev);
  CHECK(classify_joystick_spec("evemu:pad.evemu") == JoystickSpecKind::kEvemu);
  CHECK(classify_joystick_spec("pattern:ellipse") == JoystickSpecKind::kOther);
}

TEST_CASE("a synthetic event stream through a pipe decodes like the device reader would",
          "[gamepad_decoder]") {
  int fds[2];
  REQUIRE(::pipe2(fds, O_NONBLOCK | O_CLOEXEC) == 0);
  // An ellipse drawn with the deadman held, as struct input_event records on the fd.
  std::vector<input_event> stream;
  const auto push = [&](std::int64_t t_us, std::uint16_t type, std::uint16_t code,
                        std::int32_t value) {
    input_event e{};
    e.input_event_sec = static_cast<decltype(e.input_event_sec)>(t_us / 1000000);
    e.input_event_usec = static_cast<decltype(e.input_event_usec)>(t_us % 1000000);
    e.type = type;
    e.code = code;
    e.value = value;
    stream.push_back(e);
  };
  std::mt19937 rng(42);
  std::normal_distribution<double> noise(0.0, 30.0);
  const int frames = 500;
  std::vector<double> want_x;
  std::vector<double> want_y;
  push(0, EV_KEY, BTN_TR, 1);
  push(0, EV_SYN, SYN_REPORT, 0);
  for (int i = 0; i < frames; ++i) {
    const double a = 2.0 * std::numbers::pi * i / frames;
    const double x = 0.8 * std::cos(a);
    const double y = 0.5 * std::sin(a);
    const std::int64_t t = 4000 * (i + 1);
    push(t, EV_ABS, ABS_X, static_cast<std::int32_t>(std::lround(x * 32767 + noise(rng))));
    push(t, EV_ABS, ABS_Y, static_cast<std::int32_t>(std::lround(-y * 32767 + noise(rng))));
    push(t, EV_MSC, MSC_SCAN, 0x90001);
    push(t, EV_SYN, SYN_REPORT, 0);
    want_x.push_back(x);
    want_y.push_back(y);
  }
  push(4000 * (frames + 1), EV_KEY, BTN_TR, 0);
  push(4000 * (frames + 1), EV_SYN, SYN_REPORT, 0);

  GamepadDecoder dec;
  GamepadMapping m;
  m.deadzone = 0.05F;
  REQUIRE(dec.configure(m, pad_axes(-32768, 32767, 128, 16)));
  const auto* bytes = reinterpret_cast<const char*>(stream.data());
  const std::size_t total = stream.size() * sizeof(input_event);
  std::size_t written = 0;
  std::vector<JoystickState> samples;
  std::size_t partial = 0;
  std::array<char, 7 * sizeof(input_event)> buf{};  // odd size: records straddle reads
  while (samples.size() < static_cast<std::size_t>(frames + 2)) {
    if (written < total) {
      // Write in uneven chunks as a device would deliver them.
      const std::size_t chunk = std::min<std::size_t>(total - written, 333);
      const ssize_t n = ::write(fds[1], bytes + written, chunk);
      REQUIRE(n > 0);
      written += static_cast<std::size_t>(n);
    }
    pollfd p{fds[0], POLLIN, 0};
    REQUIRE(::poll(&p, 1, 1000) == 1);
    const ssize_t n = ::read(fds[0], buf.data() + partial, buf.size() - partial);
    REQUIRE(n > 0);
    partial += static_cast<std::size_t>(n);
    std::size_t off = 0;
    for (; off + sizeof(input_event) <= partial; off += sizeof(input_event)) {
      input_event e{};
      std::memcpy(&e, buf.data() + off, sizeof e);
      const InputEvent ev{(static_cast<std::int64_t>(e.input_event_sec) * 1000000 +
                           static_cast<std::int64_t>(e.input_event_usec)) *
                              1000,
                          e.type, e.code, e.value};
      if (dec.feed(ev) == FeedResult::kCommitted) {
        samples.push_back(dec.state());
      }
    }
    std::memmove(buf.data(), buf.data() + off, partial - off);
    partial -= off;
  }
  ::close(fds[0]);
  ::close(fds[1]);

  REQUIRE(samples.size() == static_cast<std::size_t>(frames + 2));
  CHECK(samples.front().buttons == cr10::hal::kButtonDeadman);
  CHECK(samples.back().buttons == 0U);
  double max_err = 0.0;
  for (int i = 0; i < frames; ++i) {
    const JoystickState& s = samples[static_cast<std::size_t>(i + 1)];
    CHECK(s.buttons == cr10::hal::kButtonDeadman);
    CHECK(s.receive_time_ns == 4'000'000LL * (i + 1));
    // Expected: radial rescale of the noiseless point.
    const double r =
        std::hypot(want_x[static_cast<std::size_t>(i)], want_y[static_cast<std::size_t>(i)]);
    const double k = (r - 0.05) / 0.95 / r;
    max_err = std::max(
        {max_err, std::fabs(static_cast<double>(s.vx) - want_x[static_cast<std::size_t>(i)] * k),
         std::fabs(static_cast<double>(s.vy) - want_y[static_cast<std::size_t>(i)] * k)});
  }
  CHECK(max_err < 0.01);  // noise of 30 counts is ~0.001 normalized
}

TEST_CASE("feeding events allocates nothing", "[gamepad_decoder]") {
  GamepadDecoder dec;
  GamepadMapping m;
  m.trigger_deadman = ABS_RZ;
  REQUIRE(dec.configure(m, pad_axes(-32768, 32767, 128, 16)));
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::int32_t> v(-32768, 32767);
  std::uint64_t commits = 0;
  cr10::test::AllocationScope scope;
  for (int i = 0; i < 20000; ++i) {
    dec.feed(InputEvent{i, EV_ABS, ABS_X, v(rng)});
    dec.feed(InputEvent{i, EV_ABS, ABS_Y, v(rng)});
    dec.feed(InputEvent{i, EV_ABS, ABS_RZ, v(rng) & 1023});
    dec.feed(InputEvent{i, EV_KEY, BTN_TR, i & 1});
    if (i % 977 == 0) {
      dec.feed(InputEvent{i, EV_SYN, SYN_DROPPED, 0});
    }
    if (dec.feed(InputEvent{i, EV_SYN, SYN_REPORT, 0}) == FeedResult::kCommitted) {
      ++commits;
    }
  }
  CHECK(scope.allocations() == 0U);
  CHECK(commits > 19000U);
  CHECK(std::isfinite(dec.state().vx));
}
