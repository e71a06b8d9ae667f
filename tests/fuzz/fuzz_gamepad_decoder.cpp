// libFuzzer harness: the gamepad event decoder on random device ranges, mappings and sequences
// of input_event records.
// Invariants: an invalid mapping is refused by configure(); state() changes only on a committed
// SYN_REPORT, whose time it carries, with the sequence and frame count up by one; the frame rules
// (SYN_DROPPED discards up to and including the next SYN_REPORT) match an independent model of
// pending and committed values; vx, vy are finite, in [-1, 1] and |(vx, vy)| <= 1; buttons hold
// only ButtonBit bits and match the model's keys; normalized axes lie in [-1, 1], triggers in
// [0, 1], and an axis (without the software fuzz filter) equals (v - centre) / half range.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>

#include "fuzz_check.hpp"
#include "hal_codec/gamepad_decoder.hpp"

using namespace cr10::hal;

namespace {

using cr10::fuzz::Bytes;

// Codes a gamepad sends; the fuzzer picks among them most of the time so mapped inputs move.
constexpr int kKeys[] = {BTN_TR,        BTN_TL,         BTN_SELECT,  BTN_START,
                         BTN_EAST,      BTN_SOUTH,      BTN_DPAD_UP, BTN_DPAD_DOWN,
                         BTN_DPAD_LEFT, BTN_DPAD_RIGHT, BTN_THUMBL,  -1};
constexpr int kAxes[] = {ABS_X,  ABS_Y,   ABS_RX,    ABS_RY,    ABS_Z,
                         ABS_RZ, ABS_GAS, ABS_BRAKE, ABS_HAT0X, ABS_HAT0Y};

int pick_key(Bytes& in) {
  const auto b = in.take<std::uint8_t>();
  if (b < 240) {
    return kKeys[b % std::size(kKeys)];
  }
  return static_cast<int>(in.take<std::uint16_t>() % (kKeyCodeCount + 8)) - 4;
}

int pick_axis(Bytes& in, bool allow_none) {
  const auto b = in.take<std::uint8_t>();
  if (allow_none && b % 4 == 0) {
    return -1;
  }
  if (b < 224) {
    return kAxes[b % std::size(kAxes)];
  }
  return static_cast<int>(b % 72) - 4;
}

float unit_float(Bytes& in, float lo, float hi) {
  const auto b = in.take<std::uint8_t>();
  if (b == 255) {  // now and then a value that is not a number at all
    float f = 0.0F;
    const auto raw = in.take<std::uint32_t>();
    std::memcpy(&f, &raw, sizeof(f));
    return f;
  }
  return lo + (hi - lo) * static_cast<float>(b) / 254.0F;
}

std::int32_t pick_value(Bytes& in) {
  const auto b = in.take<std::uint8_t>();
  switch (b % 8) {
    case 0:
      return std::numeric_limits<std::int32_t>::min();
    case 1:
      return std::numeric_limits<std::int32_t>::max();
    case 2:
      return static_cast<std::int32_t>(in.take<std::int8_t>());
    default:
      return in.take<std::int32_t>() >> (b % 24);
  }
}

// What the decoder should hold, kept independently of it.
struct Model {
  std::array<std::int32_t, kAbsAxisCount> raw{};
  std::array<std::int32_t, kAbsAxisCount> committed{};
  std::array<bool, kKeyCodeCount> keys{};
  std::array<bool, kKeyCodeCount> committed_keys{};
  bool dropping = false;

  [[nodiscard]] bool key(int code) const {
    return code >= 0 && code < static_cast<int>(kKeyCodeCount) &&
           committed_keys[static_cast<std::size_t>(code)];
  }
};

bool present(const AxisInfo& a) {
  return a.maximum > a.minimum;
}

void check_state(const GamepadDecoder& d, const GamepadMapping& m, const AxisTable& axes,
                 const Model& model) {
  const JoystickState& s = d.state();
  CR10_FUZZ_CHECK(std::isfinite(s.vx) && std::isfinite(s.vy));
  CR10_FUZZ_CHECK(s.vx >= -1.0F && s.vx <= 1.0F && s.vy >= -1.0F && s.vy <= 1.0F);
  CR10_FUZZ_CHECK(std::hypot(static_cast<double>(s.vx), static_cast<double>(s.vy)) <= 1.0 + 1e-6);
  CR10_FUZZ_CHECK((s.buttons & ~(kButtonDeadman | kButtonModeCycle | kButtonStop)) == 0U);
  CR10_FUZZ_CHECK(((s.buttons & kButtonModeCycle) != 0U) == model.key(m.button_mode_cycle));
  CR10_FUZZ_CHECK(((s.buttons & kButtonStop) != 0U) == model.key(m.button_stop));
  if (m.trigger_deadman < 0) {
    CR10_FUZZ_CHECK(((s.buttons & kButtonDeadman) != 0U) == model.key(m.button_deadman));
  } else if (model.key(m.button_deadman)) {
    CR10_FUZZ_CHECK((s.buttons & kButtonDeadman) != 0U);
  }
  CR10_FUZZ_CHECK(s.connected);
  for (std::size_t c = 0; c < kAbsAxisCount; ++c) {
    const auto code = static_cast<std::uint16_t>(c);
    const float n = d.normalized_axis(code);
    const float t = d.normalized_trigger(code);
    CR10_FUZZ_CHECK(std::isfinite(n) && n >= -1.0F && n <= 1.0F);
    CR10_FUZZ_CHECK(std::isfinite(t) && t >= 0.0F && t <= 1.0F);
    if (!present(axes[c])) {
      CR10_FUZZ_CHECK(n == 0.0F && t == 0.0F);
    } else if (!m.software_fuzz) {
      const double lo = axes[c].minimum;
      const double hi = axes[c].maximum;
      const double want =
          std::clamp((model.committed[c] - 0.5 * (lo + hi)) / (0.5 * (hi - lo)), -1.0, 1.0);
      CR10_FUZZ_CHECK(std::fabs(static_cast<double>(n) - want) <= 1e-6);
    }
  }
  // A stick at rest inside the configured deadzone (the decoder's is at least as large) with the
  // hat idle commands nothing. The margin keeps float rounding at the edge out of it.
  const double nx = static_cast<double>(d.normalized_axis(static_cast<std::uint16_t>(m.axis_vx)));
  const double ny = static_cast<double>(d.normalized_axis(static_cast<std::uint16_t>(m.axis_vy)));
  const double dz = 0.999 * static_cast<double>(m.deadzone);
  const bool at_rest = m.deadzone_shape == DeadzoneShape::kRadial
                           ? std::hypot(nx, ny) <= dz
                           : (std::fabs(nx) <= dz && std::fabs(ny) <= dz);
  const bool hat_idle =
      !m.hat_axes || (model.committed[ABS_HAT0X] == 0 && model.committed[ABS_HAT0Y] == 0 &&
                      !model.key(BTN_DPAD_UP) && !model.key(BTN_DPAD_DOWN) &&
                      !model.key(BTN_DPAD_LEFT) && !model.key(BTN_DPAD_RIGHT));
  if (!m.software_fuzz && at_rest && hat_idle) {
    CR10_FUZZ_CHECK(s.vx == 0.0F && s.vy == 0.0F);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  GamepadMapping m;
  const auto flags = in.take<std::uint8_t>();
  m.axis_vx = pick_axis(in, false);
  m.axis_vy = pick_axis(in, false);
  m.invert_vx = (flags & 1U) != 0;
  m.invert_vy = (flags & 2U) != 0;
  m.deadzone = unit_float(in, 0.0F, 0.95F);
  m.deadzone_shape = (flags & 4U) != 0 ? DeadzoneShape::kPerAxis : DeadzoneShape::kRadial;
  m.button_deadman = pick_key(in);
  m.button_mode_cycle = pick_key(in);
  m.button_stop = pick_key(in);
  m.trigger_deadman = pick_axis(in, true);
  m.trigger_threshold = unit_float(in, 0.0F, 1.05F);
  m.hat_axes = (flags & 8U) != 0;
  m.hat_speed = unit_float(in, 0.0F, 1.05F);
  m.software_fuzz = (flags & 16U) != 0;

  AxisTable axes{};
  const std::size_t n_axes = in.take<std::uint8_t>() % 8;
  for (std::size_t i = 0; i < n_axes + 2; ++i) {
    // The stick axes first, so that most inputs configure; then others, the trigger among them.
    const int code = i == 0 ? m.axis_vx : i == 1 ? m.axis_vy : pick_axis(in, false);
    if (code < 0 || code >= static_cast<int>(kAbsAxisCount)) {
      continue;
    }
    AxisInfo& a = axes[static_cast<std::size_t>(code)];
    a.minimum = pick_value(in);
    a.maximum = pick_value(in);
    a.flat = pick_value(in);
    a.fuzz = pick_value(in);
    a.resolution = in.take<std::uint8_t>();
  }

  GamepadDecoder d;
  const char* error = nullptr;
  const bool configured = d.configure(m, axes, &error);
  const bool mapping_ok = validate_mapping(m) == nullptr;
  CR10_FUZZ_CHECK(configured == (mapping_ok && present(axes[static_cast<std::size_t>(m.axis_vx)]) &&
                                 present(axes[static_cast<std::size_t>(m.axis_vy)])));
  CR10_FUZZ_CHECK(configured == (error == nullptr));
  if (!configured) {
    return 0;
  }
  CR10_FUZZ_CHECK(std::isfinite(m.deadzone) && m.deadzone >= 0.0F && m.deadzone <= 0.9F);
  CR10_FUZZ_CHECK(d.state().sequence == 0 && d.frame_count() == 0);

  // configure() leaves every axis at rest: sticks and hats centred, other axes at their minimum.
  Model model;
  for (std::size_t c = 0; c < kAbsAxisCount; ++c) {
    const AxisInfo& a = axes[c];
    const bool stick = static_cast<int>(c) == m.axis_vx || static_cast<int>(c) == m.axis_vy ||
                       (c >= ABS_HAT0X && c <= ABS_HAT1Y);
    const std::int64_t centre = (std::int64_t{a.minimum} + std::int64_t{a.maximum}) / 2;
    model.raw[c] = !present(a) ? 0 : stick ? static_cast<std::int32_t>(centre) : a.minimum;
  }
  model.committed = model.raw;
  std::int64_t t_ns = 0;
  std::uint64_t commits = 0;
  std::uint64_t drops = 0;
  while (in.left() > 0) {
    InputEvent ev;
    const auto kind = in.take<std::uint8_t>();
    t_ns += static_cast<std::int64_t>(in.take<std::uint8_t>()) * 1'000'000;
    ev.time_ns = t_ns;
    switch (kind % 8) {
      case 0:
      case 1:
        ev.type = EV_SYN;
        ev.code =
            kind < 8 ? SYN_DROPPED : (kind < 16 ? static_cast<std::uint16_t>(kind) : SYN_REPORT);
        break;
      case 2:
      case 3:
      case 4:
        ev.type = EV_ABS;
        ev.code = static_cast<std::uint16_t>(kind < 248 ? kAxes[kind % std::size(kAxes)]
                                                        : in.take<std::uint16_t>());
        ev.value = pick_value(in);
        break;
      case 5:
      case 6:
        ev.type = EV_KEY;
        ev.code = static_cast<std::uint16_t>(pick_key(in));
        ev.value = in.take<std::uint8_t>() % 3;
        break;
      default:
        ev.type = in.take<std::uint16_t>();
        ev.code = in.take<std::uint16_t>();
        ev.value = in.take<std::int32_t>();
        break;
    }
    const JoystickState before = d.state();
    const FeedResult r = d.feed(ev);

    // The model of the frame rules.
    FeedResult want = FeedResult::kDiscarded;
    if (ev.type == EV_SYN && ev.code == SYN_DROPPED) {
      model.raw = model.committed;
      model.keys = model.committed_keys;
      model.dropping = true;
      want = FeedResult::kDropped;
    } else if (ev.type == EV_SYN && ev.code == SYN_REPORT) {
      if (model.dropping) {
        model.dropping = false;
        model.raw = model.committed;
        model.keys = model.committed_keys;
      } else {
        model.committed = model.raw;
        model.committed_keys = model.keys;
        want = FeedResult::kCommitted;
      }
    } else if (!model.dropping && ev.type == EV_ABS && ev.code < kAbsAxisCount) {
      model.raw[ev.code] = ev.value;
      want = FeedResult::kPending;
    } else if (!model.dropping && ev.type == EV_KEY && ev.code < kKeyCodeCount) {
      model.keys[ev.code] = ev.value != 0;
      want = FeedResult::kPending;
    }
    CR10_FUZZ_CHECK(r == want);
    CR10_FUZZ_CHECK(d.dropping() == model.dropping);
    if (r == FeedResult::kCommitted) {
      ++commits;
      CR10_FUZZ_CHECK(d.state().sequence == before.sequence + 1);
      CR10_FUZZ_CHECK(d.state().receive_time_ns == ev.time_ns);
      check_state(d, m, axes, model);
    } else {
      const JoystickState& now = d.state();
      CR10_FUZZ_CHECK(std::memcmp(&now.vx, &before.vx, sizeof(float)) == 0 &&
                      std::memcmp(&now.vy, &before.vy, sizeof(float)) == 0 &&
                      now.buttons == before.buttons &&
                      now.receive_time_ns == before.receive_time_ns &&
                      now.sequence == before.sequence && now.connected == before.connected);
    }
    if (r == FeedResult::kDropped) {
      ++drops;
    }
    CR10_FUZZ_CHECK(d.frame_count() == commits && d.dropped_count() == drops);
  }
  // A device resync: seed values, commit, and the same bounds hold.
  d.discard_frame();
  d.seed_axis(static_cast<std::uint16_t>(m.axis_vx), std::numeric_limits<std::int32_t>::max());
  d.seed_axis(static_cast<std::uint16_t>(m.axis_vy), std::numeric_limits<std::int32_t>::min());
  d.seed_key(static_cast<std::uint16_t>(BTN_DPAD_LEFT), true);
  d.commit(t_ns + 1);
  CR10_FUZZ_CHECK(d.frame_count() == commits + 1 && d.state().receive_time_ns == t_ns + 1);
  const JoystickState& s = d.state();
  CR10_FUZZ_CHECK(std::isfinite(s.vx) && std::isfinite(s.vy) && std::fabs(s.vx) <= 1.0F &&
                  std::fabs(s.vy) <= 1.0F);
  return 0;
}
