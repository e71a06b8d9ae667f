#include "hal_host/evemu_joystick.hpp"

#include <fstream>

#include "hal_codec/text.hpp"

namespace cr10::hal {
namespace {

constexpr std::int64_t kLoopGapNs = 100'000'000;  // pause between loops of a looped replay

[[nodiscard]] std::vector<std::string_view> split(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) {
      ++i;
    }
    const std::size_t b = i;
    while (i < s.size() && s[i] != ' ' && s[i] != '\t') {
      ++i;
    }
    if (i > b) {
      out.push_back(s.substr(b, i - b));
    }
  }
  return out;
}

// "sec.usec" as written by evemu ("%lu.%06u") -> ns.
[[nodiscard]] bool parse_time(std::string_view s, std::int64_t& ns) {
  const std::size_t dot = s.find('.');
  if (dot == std::string_view::npos || dot == 0 || dot + 1 >= s.size() || s.size() - dot - 1 > 6) {
    return false;
  }
  std::int64_t sec = 0;
  std::int64_t usec = 0;
  if (!text::parse_integer(s.substr(0, dot), sec, 10) ||
      !text::parse_integer(s.substr(dot + 1), usec, 10) || sec < 0 || usec < 0 ||
      sec > 1'000'000'000) {
    return false;
  }
  ns = sec * 1'000'000'000 + usec * 1000;
  return true;
}

}  // namespace

bool parse_evemu(std::istream& in, const std::string& source, EvemuRecording& out,
                 std::string& error) {
  out = EvemuRecording{};
  std::string line;
  int line_no = 0;
  bool have_name = false;
  bool have_id = false;
  int key_bytes = 0;  // bytes of EV_KEY bits seen so far (B: 01 lines accumulate)
  const auto fail = [&](const std::string& why) {
    error = source + ":" + std::to_string(line_no) + ": " + why;
    return false;
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
    }
    std::string_view s(line);
    const std::size_t first = s.find_first_not_of(" \t");
    if (first == std::string_view::npos || s[first] == '#') {
      continue;
    }
    s.remove_prefix(first);
    if (s.size() < 2 || s[1] != ':') {
      return fail("expected '<letter>: ...' or a '#' comment, got '" + std::string(s) + "'");
    }
    const char kind = s[0];
    std::string_view rest = s.substr(2);
    if (kind == 'N') {
      // The name keeps any '#': comments are not recognized on this line (evemu rule).
      const std::size_t b = rest.find_first_not_of(" \t");
      out.name = b == std::string_view::npos ? std::string{} : std::string(rest.substr(b));
      have_name = true;
      continue;
    }
    if (const std::size_t hash = rest.find('#'); hash != std::string_view::npos) {
      rest = rest.substr(0, hash);
    }
    const std::vector<std::string_view> f = split(rest);
    if (kind != 'E' && !out.events.empty()) {
      return fail(std::string("description line '") + kind + ":' after the first event");
    }
    switch (kind) {
      case 'I': {
        int v[4] = {};
        if (f.size() != 4) {
          return fail("I: needs 4 hex fields (bus vendor product version), got " +
                      std::to_string(f.size()));
        }
        for (std::size_t i = 0; i < 4; ++i) {
          if (!text::parse_integer(f[i], v[i], 16) || v[i] < 0 || v[i] > 0xffff) {
            return fail("I: field " + std::to_string(i + 1) + " '" + std::string(f[i]) +
                        "' is not a 16-bit hex number");
          }
        }
        out.bustype = v[0];
        out.vendor = v[1];
        out.product = v[2];
        out.version = v[3];
        have_id = true;
        break;
      }
      case 'P':
      case 'B': {
        const std::size_t want = kind == 'P' ? 8 : 9;
        if (f.size() != want) {
          return fail(std::string(1, kind) + ": needs " + std::to_string(want) +
                      " hex fields, got " + std::to_string(f.size()));
        }
        unsigned bytes[9] = {};
        for (std::size_t i = 0; i < want; ++i) {
          if (!text::parse_integer(f[i], bytes[i], 16) || bytes[i] > 0xff) {
            return fail(std::string(1, kind) + ": '" + std::string(f[i]) + "' is not a hex byte");
          }
        }
        if (kind == 'B' && bytes[0] == EV_KEY) {
          for (int byte = 0; byte < 8; ++byte) {
            for (int bit = 0; bit < 8; ++bit) {
              if ((bytes[1 + byte] >> bit) & 1U) {
                out.keys.push_back((key_bytes + byte) * 8 + bit);
              }
            }
          }
          key_bytes += 8;
        }
        break;
      }
      case 'A': {
        if (f.size() != 5 && f.size() != 6) {
          return fail("A: needs 'code min max fuzz flat [resolution]', got " +
                      std::to_string(f.size()) + " fields");
        }
        unsigned code = 0;
        if (!text::parse_integer(f[0], code, 16) || code >= kAbsAxisCount) {
          return fail("A: axis code '" + std::string(f[0]) + "' is not a hex ABS_* code");
        }
        int v[5] = {};
        for (std::size_t i = 1; i < f.size(); ++i) {
          if (!text::parse_integer(f[i], v[i - 1], 10)) {
            return fail("A: field " + std::to_string(i + 1) + " '" + std::string(f[i]) +
                        "' is not a decimal integer");
          }
        }
        if (v[1] < v[0]) {
          return fail("A: maximum " + std::to_string(v[1]) + " below minimum " +
                      std::to_string(v[0]));
        }
        out.axes[code] = AxisInfo{v[0], v[1], v[3], v[2], v[4]};  // file order: fuzz, flat
        break;
      }
      case 'L':
      case 'S': {
        unsigned code = 0;
        int state = 0;
        if (f.size() != 2 || !text::parse_integer(f[0], code, 16) ||
            !text::parse_integer(f[1], state, 10)) {
          return fail(std::string(1, kind) + ": needs 'code state'");
        }
        break;
      }
      case 'E': {
        if (!have_name || !have_id) {
          return fail("event before the N: and I: device lines");
        }
        if (f.size() != 4) {
          return fail("E: needs 'sec.usec type code value', got " + std::to_string(f.size()) +
                      " fields");
        }
        std::int64_t t = 0;
        unsigned type = 0;
        unsigned code = 0;
        std::int32_t value = 0;
        if (!parse_time(f[0], t)) {
          return fail("E: time '" + std::string(f[0]) + "' is not sec.usec");
        }
        if (!text::parse_integer(f[1], type, 16) || type > 0xffff) {
          return fail("E: type '" + std::string(f[1]) + "' is not a hex event type");
        }
        if (!text::parse_integer(f[2], code, 16) || code > 0xffff) {
          return fail("E: code '" + std::string(f[2]) + "' is not a hex event code");
        }
        if (!text::parse_integer(f[3], value, 10)) {
          return fail("E: value '" + std::string(f[3]) + "' is not a decimal integer");
        }
        if (!out.events.empty() && t < out.events.back().time_ns) {
          return fail("E: time " + std::string(f[0]) + " goes backwards");
        }
        out.events.push_back(InputEvent{t, static_cast<std::uint16_t>(type),
                                        static_cast<std::uint16_t>(code), value});
        break;
      }
      default:
        return fail(std::string("unknown line type '") + kind + ":'");
    }
  }
  if (!have_name) {
    ++line_no;
    return fail("missing 'N:' device name line");
  }
  if (!have_id) {
    ++line_no;
    return fail("missing 'I:' device id line");
  }
  if (out.events.empty()) {
    ++line_no;
    return fail("no events ('E:' lines): a description without a recording");
  }
  return true;
}

bool load_evemu_file(const std::string& path, EvemuRecording& out, std::string& error) {
  std::ifstream f(path);
  if (!f) {
    error = "cannot open evemu recording '" + path + "'";
    return false;
  }
  return parse_evemu(f, path, out, error);
}

EvemuJoystick::EvemuJoystick(std::string path, EvemuReplayOptions options)
    : path_(std::move(path)), label_("evemu:" + path_), options_(options) {}

EvemuJoystick::EvemuJoystick(EvemuRecording recording, std::string label,
                             EvemuReplayOptions options)
    : label_(std::move(label)), options_(options), rec_(std::move(recording)), loaded_(true) {}

bool EvemuJoystick::init(std::string& error) {
  if (!path_.empty()) {
    loaded_ = false;
    if (!load_evemu_file(path_, rec_, error)) {
      return false;
    }
    loaded_ = true;
    label_ = "evemu:" + path_ + " (" + rec_.name + ")";
  }
  if (!loaded_ || rec_.events.empty()) {
    error = label_ + ": no events to replay";
    return false;
  }
  const char* why = nullptr;
  if (!decoder_.configure(options_.mapping, rec_.axes, &why)) {
    error = label_ + ": mapping does not fit the recorded device: " + why;
    return false;
  }
  next_ = 0;
  started_ = false;
  sequence_ = 0;
  last_ = JoystickState{};
  first_ns_ = rec_.events.front().time_ns;
  return true;
}

bool EvemuJoystick::finished() const noexcept {
  return !options_.loop && loaded_ && next_ >= rec_.events.size();
}

std::int64_t EvemuJoystick::duration_ns() const noexcept {
  return rec_.events.empty() ? 0 : rec_.events.back().time_ns - rec_.events.front().time_ns;
}

DeviceStatus EvemuJoystick::read(std::int64_t now_ns, JoystickState& out) noexcept {
  if (!loaded_ || rec_.events.empty()) {
    out = JoystickState{};
    return DeviceStatus::kNoData;
  }
  if (!started_) {
    started_ = true;
    t0_ns_ = now_ns;
  }
  const std::size_t n = rec_.events.size();
  for (;;) {
    const std::int64_t rel = now_ns - t0_ns_;
    while (next_ < n && rec_.events[next_].time_ns - first_ns_ <= rel) {
      InputEvent e = rec_.events[next_];
      e.time_ns = t0_ns_ + (e.time_ns - first_ns_);
      if (decoder_.feed(e) == FeedResult::kCommitted) {
        last_ = decoder_.state();
        last_.sequence = ++sequence_;
      }
      ++next_;
    }
    const std::int64_t period = duration_ns() + kLoopGapNs;
    if (options_.loop && next_ >= n && rel >= period) {
      t0_ns_ += period;
      next_ = 0;
      continue;
    }
    break;
  }
  const std::int64_t hb = options_.heartbeat_ns;
  if (hb > 0 && last_.sequence != 0 && now_ns - last_.receive_time_ns >= hb) {
    // Liveness like the live backend: the latest heartbeat instant not after now.
    last_.receive_time_ns += ((now_ns - last_.receive_time_ns) / hb) * hb;
    last_.sequence = ++sequence_;
  }
  out = last_;
  return last_.sequence == 0 ? DeviceStatus::kNoData : DeviceStatus::kOk;
}

std::unique_ptr<Joystick> make_evemu_joystick(std::string_view spec, const GamepadMapping& mapping,
                                              std::string& error, bool loop) {
  if (!spec.starts_with("evemu:") || spec.size() == 6) {
    error = "not an evemu joystick spec: '" + std::string(spec) + "' (expected evemu:FILE)";
    return nullptr;
  }
  if (const char* why = validate_mapping(mapping)) {
    error = std::string("gamepad mapping: ") + why;
    return nullptr;
  }
  EvemuReplayOptions o;
  o.mapping = mapping;
  o.loop = loop;
  return std::make_unique<EvemuJoystick>(std::string(spec.substr(6)), o);
}

}  // namespace cr10::hal
