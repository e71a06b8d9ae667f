#include "hal_codec/gamepad_decoder.hpp"

#include <algorithm>
#include <cmath>

namespace cr10::hal {
namespace {

constexpr auto kMaxDeadzone = static_cast<float>(gamepad_ranges::kDeadzone.max);

// A float field against its declared range, compared in float: the loader stores the file's
// number as a float, and a bound such as 0.06 must admit 0.06F.
[[nodiscard]] bool in_float_range(float v, FieldRange r) noexcept {
  return std::isfinite(v) && v >= static_cast<float>(r.min) && v <= static_cast<float>(r.max);
}

[[nodiscard]] bool valid_axis_code(int code) noexcept {
  return code >= 0 && code < static_cast<int>(kAbsAxisCount);
}

[[nodiscard]] bool valid_key_code(int code) noexcept {
  return code == -1 || (code >= 0 && code < static_cast<int>(kKeyCodeCount));
}

[[nodiscard]] bool present(const AxisInfo& a) noexcept {
  return a.maximum > a.minimum;
}

// The kernel's hysteresis filter on absolute axes (drivers/input/input.c behaviour): values
// within fuzz/2 of the previous are held, within fuzz and 2*fuzz are blended toward it.
[[nodiscard]] std::int32_t defuzz(std::int32_t value, std::int32_t old,
                                  std::int32_t fuzz) noexcept {
  if (fuzz <= 0) {
    return value;
  }
  const std::int64_t v = value;
  const std::int64_t o = old;
  const std::int64_t f = fuzz;
  if (v > o - f / 2 && v < o + f / 2) {
    return old;
  }
  if (v > o - f && v < o + f) {
    return static_cast<std::int32_t>((o * 3 + v) / 4);
  }
  if (v > o - 2 * f && v < o + 2 * f) {
    return static_cast<std::int32_t>((o + v) / 2);
  }
  return value;
}

[[nodiscard]] float half_range(const AxisInfo& a) noexcept {
  return 0.5F * static_cast<float>(static_cast<double>(a.maximum) - static_cast<double>(a.minimum));
}

// Stick value in [-1, 1] from absinfo; 0 for an absent axis.
[[nodiscard]] float stick(const AxisInfo& a, std::int32_t raw) noexcept {
  if (!present(a)) {
    return 0.0F;
  }
  const double centre = 0.5 * (static_cast<double>(a.minimum) + static_cast<double>(a.maximum));
  const double half = 0.5 * (static_cast<double>(a.maximum) - static_cast<double>(a.minimum));
  const double n = (static_cast<double>(raw) - centre) / half;  // half > 0: axis is present
  return static_cast<float>(std::clamp(n, -1.0, 1.0));
}

// Trigger press in [0, 1]: zero at min + flat.
[[nodiscard]] float trigger(const AxisInfo& a, std::int32_t raw) noexcept {
  if (!present(a)) {
    return 0.0F;
  }
  const double zero = static_cast<double>(a.minimum) + std::max(0, a.flat);
  const double span = static_cast<double>(a.maximum) - zero;
  if (span <= 0.0) {
    return raw >= a.maximum ? 1.0F : 0.0F;
  }
  return static_cast<float>(std::clamp((static_cast<double>(raw) - zero) / span, 0.0, 1.0));
}

// Deadzone of one axis relative to its half range: the largest of configured, flat and fuzz.
[[nodiscard]] float axis_deadzone(const AxisInfo& a, float configured) noexcept {
  if (!present(a)) {
    return configured;
  }
  const float half = half_range(a);
  const float flat = static_cast<float>(std::max(0, a.flat)) / half;
  const float fuzz = static_cast<float>(std::max(0, a.fuzz)) / half;
  return std::min(kMaxDeadzone, std::max({configured, flat, fuzz}));
}

[[nodiscard]] float rescale(float n, float dz) noexcept {
  const float mag = std::fabs(n);
  if (mag <= dz) {
    return 0.0F;
  }
  const float out = std::min(1.0F, (mag - dz) / (1.0F - dz));  // dz <= 0.9
  return n < 0.0F ? -out : out;
}

[[nodiscard]] int sign_of(std::int32_t v) noexcept {
  return (v > 0) - (v < 0);
}

struct NamedCode {
  const char* name;
  int code;
};

constexpr NamedCode kKeyNames[] = {
    {"BTN_SOUTH", BTN_SOUTH},
    {"BTN_A", BTN_A},
    {"BTN_EAST", BTN_EAST},
    {"BTN_B", BTN_B},
    {"BTN_C", BTN_C},
    {"BTN_NORTH", BTN_NORTH},
    {"BTN_X", BTN_X},
    {"BTN_WEST", BTN_WEST},
    {"BTN_Y", BTN_Y},
    {"BTN_Z", BTN_Z},
    {"BTN_TL", BTN_TL},
    {"BTN_TR", BTN_TR},
    {"BTN_TL2", BTN_TL2},
    {"BTN_TR2", BTN_TR2},
    {"BTN_SELECT", BTN_SELECT},
    {"BTN_START", BTN_START},
    {"BTN_MODE", BTN_MODE},
    {"BTN_THUMBL", BTN_THUMBL},
    {"BTN_THUMBR", BTN_THUMBR},
    {"BTN_TRIGGER", BTN_TRIGGER},
    {"BTN_THUMB", BTN_THUMB},
    {"BTN_THUMB2", BTN_THUMB2},
    {"BTN_TOP", BTN_TOP},
    {"BTN_TOP2", BTN_TOP2},
    {"BTN_PINKIE", BTN_PINKIE},
    {"BTN_BASE", BTN_BASE},
    {"BTN_BASE2", BTN_BASE2},
    {"BTN_BASE3", BTN_BASE3},
    {"BTN_BASE4", BTN_BASE4},
    {"BTN_BASE5", BTN_BASE5},
    {"BTN_BASE6", BTN_BASE6},
    {"BTN_DPAD_UP", BTN_DPAD_UP},
    {"BTN_DPAD_DOWN", BTN_DPAD_DOWN},
    {"BTN_DPAD_LEFT", BTN_DPAD_LEFT},
    {"BTN_DPAD_RIGHT", BTN_DPAD_RIGHT},
    {"BTN_TRIGGER_HAPPY1", BTN_TRIGGER_HAPPY1},
    {"BTN_TRIGGER_HAPPY2", BTN_TRIGGER_HAPPY2},
    {"BTN_TRIGGER_HAPPY3", BTN_TRIGGER_HAPPY3},
    {"BTN_TRIGGER_HAPPY4", BTN_TRIGGER_HAPPY4},
};

constexpr NamedCode kAxisNames[] = {
    {"ABS_X", ABS_X},
    {"ABS_Y", ABS_Y},
    {"ABS_Z", ABS_Z},
    {"ABS_RX", ABS_RX},
    {"ABS_RY", ABS_RY},
    {"ABS_RZ", ABS_RZ},
    {"ABS_THROTTLE", ABS_THROTTLE},
    {"ABS_RUDDER", ABS_RUDDER},
    {"ABS_WHEEL", ABS_WHEEL},
    {"ABS_GAS", ABS_GAS},
    {"ABS_BRAKE", ABS_BRAKE},
    {"ABS_HAT0X", ABS_HAT0X},
    {"ABS_HAT0Y", ABS_HAT0Y},
    {"ABS_HAT1X", ABS_HAT1X},
    {"ABS_HAT1Y", ABS_HAT1Y},
    {"ABS_HAT2X", ABS_HAT2X},
    {"ABS_HAT2Y", ABS_HAT2Y},
    {"ABS_HAT3X", ABS_HAT3X},
    {"ABS_HAT3Y", ABS_HAT3Y},
};

}  // namespace

const char* validate_mapping(const GamepadMapping& m) noexcept {
  if (!valid_axis_code(m.axis_vx)) {
    return "axis_vx: not an absolute axis code (0..63)";
  }
  if (!valid_axis_code(m.axis_vy)) {
    return "axis_vy: not an absolute axis code (0..63)";
  }
  if (m.axis_vx == m.axis_vy) {
    return "axis_vy: must differ from axis_vx";
  }
  if (!in_float_range(m.deadzone, gamepad_ranges::kDeadzone)) {
    return "deadzone: must be in [0, 0.9]";
  }
  if (!valid_key_code(m.button_deadman)) {
    return "button_deadman: not a key code (-1 or 0..767)";
  }
  if (!valid_key_code(m.button_mode_cycle)) {
    return "button_mode_cycle: not a key code (-1 or 0..767)";
  }
  if (!valid_key_code(m.button_stop)) {
    return "button_stop: not a key code (-1 or 0..767)";
  }
  if (m.trigger_deadman != -1 && !valid_axis_code(m.trigger_deadman)) {
    return "trigger_deadman: not an absolute axis code (-1 or 0..63)";
  }
  if (m.trigger_deadman == m.axis_vx || m.trigger_deadman == m.axis_vy) {
    return "trigger_deadman: must differ from the stick axes";
  }
  static_assert(
      gamepad_ranges::kTriggerThreshold.min > static_cast<double>(kTriggerReleaseHysteresis),
      "a trigger deadman must be able to release");
  if (!in_float_range(m.trigger_threshold, gamepad_ranges::kTriggerThreshold)) {
    return "trigger_threshold: must be in [0.06, 0.99]";
  }
  if (!in_float_range(m.hat_speed, gamepad_ranges::kHatSpeed)) {
    return "hat_speed: must be in [0, 1]";
  }
  if (m.button_deadman == -1 && m.trigger_deadman == -1) {
    return "button_deadman: a deadman button or trigger_deadman is required";
  }
  return nullptr;
}

GamepadDecoder::GamepadDecoder() noexcept {
  (void)configure(GamepadMapping{}, AxisTable{});
}

bool GamepadDecoder::configure(const GamepadMapping& mapping, const AxisTable& axes,
                               const char** error) noexcept {
  const char* msg = validate_mapping(mapping);
  if (msg == nullptr && !present(axes[static_cast<std::size_t>(mapping.axis_vx)])) {
    msg = "axis_vx: the device has no such axis";
  }
  if (msg == nullptr && !present(axes[static_cast<std::size_t>(mapping.axis_vy)])) {
    msg = "axis_vy: the device has no such axis";
  }
  if (error != nullptr) {
    *error = msg;
  }
  if (msg != nullptr) {
    return false;
  }
  mapping_ = mapping;
  axes_ = axes;
  // Rest: sticks at their centre, triggers at their minimum, keys released.
  for (std::size_t i = 0; i < kAbsAxisCount; ++i) {
    const AxisInfo& a = axes_[i];
    const bool is_stick = static_cast<int>(i) == mapping_.axis_vx ||
                          static_cast<int>(i) == mapping_.axis_vy ||
                          (i >= ABS_HAT0X && i <= ABS_HAT1Y);
    if (!present(a)) {
      raw_[i] = 0;
    } else if (is_stick) {
      raw_[i] = static_cast<std::int32_t>(
          (static_cast<std::int64_t>(a.minimum) + static_cast<std::int64_t>(a.maximum)) / 2);
    } else {
      raw_[i] = a.minimum;
    }
  }
  committed_ = raw_;
  keys_ = KeyBits{};
  committed_keys_ = keys_;
  dropping_ = false;
  trigger_held_ = false;
  const std::uint64_t seq = state_.sequence;
  state_ = JoystickState{};
  state_.sequence = seq;
  state_.connected = true;
  return true;
}

bool GamepadDecoder::key(const KeyBits& bits, int code) noexcept {
  if (code < 0 || code >= static_cast<int>(kKeyCodeCount)) {
    return false;
  }
  const auto c = static_cast<std::size_t>(code);
  return ((bits[c / 64] >> (c % 64)) & 1U) != 0;
}

void GamepadDecoder::set_key(KeyBits& bits, int code, bool pressed) noexcept {
  if (code < 0 || code >= static_cast<int>(kKeyCodeCount)) {
    return;
  }
  const auto c = static_cast<std::size_t>(code);
  const std::uint64_t bit = std::uint64_t{1} << (c % 64);
  bits[c / 64] = pressed ? (bits[c / 64] | bit) : (bits[c / 64] & ~bit);
}

FeedResult GamepadDecoder::feed(const InputEvent& ev) noexcept {
  if (ev.type == EV_SYN) {
    if (ev.code == SYN_DROPPED) {
      raw_ = committed_;
      keys_ = committed_keys_;
      dropping_ = true;
      ++dropped_count_;
      return FeedResult::kDropped;
    }
    if (ev.code != SYN_REPORT) {
      return FeedResult::kDiscarded;
    }
    if (dropping_) {
      // The SYN_REPORT that ends a dropped frame is itself part of it.
      dropping_ = false;
      raw_ = committed_;
      keys_ = committed_keys_;
      return FeedResult::kDiscarded;
    }
    committed_ = raw_;
    committed_keys_ = keys_;
    compute(ev.time_ns);
    return FeedResult::kCommitted;
  }
  if (dropping_) {
    return FeedResult::kDiscarded;
  }
  if (ev.type == EV_ABS && ev.code < kAbsAxisCount) {
    const std::size_t c = ev.code;
    raw_[c] = mapping_.software_fuzz ? defuzz(ev.value, raw_[c], axes_[c].fuzz) : ev.value;
    return FeedResult::kPending;
  }
  if (ev.type == EV_KEY && ev.code < kKeyCodeCount) {
    // Value 2 is autorepeat: still held.
    set_key(keys_, ev.code, ev.value != 0);
    return FeedResult::kPending;
  }
  return FeedResult::kDiscarded;
}

void GamepadDecoder::seed_axis(std::uint16_t code, std::int32_t value) noexcept {
  if (code < kAbsAxisCount) {
    raw_[code] = value;
    committed_[code] = value;
  }
}

void GamepadDecoder::seed_key(std::uint16_t code, bool pressed) noexcept {
  set_key(keys_, code, pressed);
  set_key(committed_keys_, code, pressed);
}

void GamepadDecoder::discard_frame() noexcept {
  raw_ = committed_;
  keys_ = committed_keys_;
  dropping_ = false;
}

void GamepadDecoder::commit(std::int64_t time_ns) noexcept {
  committed_ = raw_;
  committed_keys_ = keys_;
  compute(time_ns);
}

float GamepadDecoder::normalized_axis(std::uint16_t code) const noexcept {
  return code < kAbsAxisCount ? stick(axes_[code], committed_[code]) : 0.0F;
}

float GamepadDecoder::normalized_trigger(std::uint16_t code) const noexcept {
  return code < kAbsAxisCount ? trigger(axes_[code], committed_[code]) : 0.0F;
}

void GamepadDecoder::compute(std::int64_t time_ns) noexcept {
  const auto ix = static_cast<std::size_t>(mapping_.axis_vx);
  const auto iy = static_cast<std::size_t>(mapping_.axis_vy);
  const float nx = stick(axes_[ix], committed_[ix]);
  const float ny = stick(axes_[iy], committed_[iy]);
  const float dz = std::max(axis_deadzone(axes_[ix], mapping_.deadzone),
                            axis_deadzone(axes_[iy], mapping_.deadzone));
  float vx = 0.0F;
  float vy = 0.0F;
  if (mapping_.deadzone_shape == DeadzoneShape::kRadial) {
    const float r = std::hypot(nx, ny);
    if (r > dz && r > 0.0F) {
      const float k = rescale(r, dz) / r;
      vx = nx * k;
      vy = ny * k;
    }
  } else {
    vx = rescale(nx, dz);
    vy = rescale(ny, dz);
  }
  // The stick vector never exceeds length 1 (square gates reach ~1.41 at the corners).
  const float len = std::hypot(vx, vy);
  if (len > 1.0F) {
    vx /= len;
    vy /= len;
  }

  if (mapping_.hat_axes && vx == 0.0F && vy == 0.0F) {
    const int hx = sign_of(committed_[ABS_HAT0X]) + (key(committed_keys_, BTN_DPAD_RIGHT) ? 1 : 0) -
                   (key(committed_keys_, BTN_DPAD_LEFT) ? 1 : 0);
    const int hy = sign_of(committed_[ABS_HAT0Y]) + (key(committed_keys_, BTN_DPAD_DOWN) ? 1 : 0) -
                   (key(committed_keys_, BTN_DPAD_UP) ? 1 : 0);
    const float fx = static_cast<float>(std::clamp(hx, -1, 1));
    const float fy = static_cast<float>(std::clamp(hy, -1, 1));
    const float hl = std::hypot(fx, fy);
    if (hl > 0.0F) {
      vx = mapping_.hat_speed * fx / hl;
      vy = mapping_.hat_speed * fy / hl;
    }
  }

  state_.vx = mapping_.invert_vx ? -vx : vx;
  state_.vy = mapping_.invert_vy ? -vy : vy;
  // Avoid -0.0 in logs.
  state_.vx += 0.0F;
  state_.vy += 0.0F;

  std::uint32_t buttons = 0;
  bool deadman = key(committed_keys_, mapping_.button_deadman);
  if (mapping_.trigger_deadman >= 0) {
    const auto it = static_cast<std::size_t>(mapping_.trigger_deadman);
    const float t = trigger(axes_[it], committed_[it]);
    const float release = mapping_.trigger_threshold - kTriggerReleaseHysteresis;
    trigger_held_ = trigger_held_ ? (t > release) : (t > mapping_.trigger_threshold);
    deadman = deadman || trigger_held_;
  }
  if (deadman) {
    buttons |= kButtonDeadman;
  }
  if (key(committed_keys_, mapping_.button_mode_cycle)) {
    buttons |= kButtonModeCycle;
  }
  if (key(committed_keys_, mapping_.button_stop)) {
    buttons |= kButtonStop;
  }
  state_.buttons = buttons;
  state_.receive_time_ns = time_ns;
  state_.sequence += 1;
  state_.connected = true;
  ++frame_count_;
}

bool gamepad_code_from_name(std::string_view name, int& code) noexcept {
  for (const NamedCode& n : kKeyNames) {
    if (name == n.name) {
      code = n.code;
      return true;
    }
  }
  for (const NamedCode& n : kAxisNames) {
    if (name == n.name) {
      code = n.code;
      return true;
    }
  }
  return false;
}

const char* gamepad_code_name(int code, bool is_axis) noexcept {
  if (is_axis) {
    for (const NamedCode& n : kAxisNames) {
      if (n.code == code) {
        return n.name;
      }
    }
    return nullptr;
  }
  for (const NamedCode& n : kKeyNames) {
    if (n.code == code) {
      return n.name;
    }
  }
  return nullptr;
}

}  // namespace cr10::hal
