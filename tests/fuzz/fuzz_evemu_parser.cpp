// libFuzzer harness: the evemu-record text parser, and the replay of what it accepts through the
// gamepad decoder.
// Invariants: parse_evemu either fails with "<source>:<line>: <reason>" or returns a recording
// with a name line, an id line, at least one event, ids of 16 bits, axis ranges with
// max >= min, key codes that are not negative and strictly increasing, and event times that are
// not negative and never go backwards; writing that recording out in the evemu format and parsing
// it again gives the same recording; the replay's samples carry ranges the decoder promises
// ([-1, 1], finite, ButtonBit only), their sequence and receive time never go backwards, and the
// replay finishes once the recording's duration has passed.
#include <cinttypes>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>
#include <string_view>

#include "fuzz_check.hpp"
#include "hal_host/evemu_joystick.hpp"

using namespace cr10::hal;

namespace {

const std::string kSource = "fuzz.evemu";

bool same_axis(const AxisInfo& a, const AxisInfo& b) {
  return a.minimum == b.minimum && a.maximum == b.maximum && a.flat == b.flat && a.fuzz == b.fuzz &&
         a.resolution == b.resolution;
}

// The recording in the evemu text format, as evemu-record writes it.
std::string write_evemu(const EvemuRecording& r) {
  std::string out = "# EVEMU 1.3\nN: " + r.name + "\n";
  char line[160];
  std::snprintf(line, sizeof(line), "I: %04x %04x %04x %04x\n", r.bustype, r.vendor, r.product,
                r.version);
  out += line;
  if (!r.keys.empty()) {
    const auto lines = static_cast<std::size_t>(r.keys.back() / 64 + 1);
    std::string bits(lines * 8, '\0');
    for (const int k : r.keys) {
      bits[static_cast<std::size_t>(k / 8)] =
          static_cast<char>(bits[static_cast<std::size_t>(k / 8)] | (1 << (k % 8)));
    }
    for (std::size_t l = 0; l < lines; ++l) {
      out += "B: 01";
      for (std::size_t b = 0; b < 8; ++b) {
        std::snprintf(line, sizeof(line), " %02x",
                      static_cast<unsigned>(static_cast<unsigned char>(bits[l * 8 + b])));
        out += line;
      }
      out += "\n";
    }
  }
  for (std::size_t c = 0; c < r.axes.size(); ++c) {
    const AxisInfo& a = r.axes[c];
    if (same_axis(a, AxisInfo{})) {
      continue;
    }
    std::snprintf(line, sizeof(line), "A: %02zx %d %d %d %d %d\n", c, a.minimum, a.maximum, a.fuzz,
                  a.flat, a.resolution);
    out += line;
  }
  for (const InputEvent& e : r.events) {
    std::snprintf(line, sizeof(line), "E: %" PRId64 ".%06" PRId64 " %04x %04x %" PRId32 "\n",
                  e.time_ns / 1'000'000'000, (e.time_ns % 1'000'000'000) / 1000,
                  static_cast<unsigned>(e.type), static_cast<unsigned>(e.code), e.value);
    out += line;
  }
  return out;
}

void check_sample(const JoystickState& s) {
  CR10_FUZZ_CHECK(std::isfinite(s.vx) && std::isfinite(s.vy));
  CR10_FUZZ_CHECK(std::fabs(s.vx) <= 1.0F && std::fabs(s.vy) <= 1.0F);
  CR10_FUZZ_CHECK((s.buttons & ~(kButtonDeadman | kButtonModeCycle | kButtonStop)) == 0U);
}

void replay(const EvemuRecording& rec, bool loop) {
  EvemuReplayOptions options;
  options.loop = loop;
  EvemuJoystick joy(rec, "fuzz", options);
  std::string error;
  if (!joy.init(error)) {
    CR10_FUZZ_CHECK(!error.empty());
    return;
  }
  const std::int64_t duration = joy.duration_ns();
  CR10_FUZZ_CHECK(duration >= 0);
  const std::int64_t t0 = 1'000'000'000;
  const std::int64_t step = duration / 16 + 1;
  JoystickState last{};
  for (int k = 0; k <= 40; ++k) {
    const std::int64_t now = t0 + static_cast<std::int64_t>(k) * step;
    JoystickState s;
    const DeviceStatus st = joy.read(now, s);
    CR10_FUZZ_CHECK(st == DeviceStatus::kOk || st == DeviceStatus::kNoData);
    CR10_FUZZ_CHECK((st == DeviceStatus::kOk) == (s.sequence != 0));
    if (st == DeviceStatus::kOk) {
      check_sample(s);
      CR10_FUZZ_CHECK(s.sequence >= last.sequence);
      CR10_FUZZ_CHECK(s.receive_time_ns >= last.receive_time_ns || loop);
      CR10_FUZZ_CHECK(s.receive_time_ns <= now);
      last = s;
    }
    if (!loop && now - t0 >= duration) {
      CR10_FUZZ_CHECK(joy.finished());
    }
    if (loop) {
      CR10_FUZZ_CHECK(!joy.finished());
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::istringstream in(text);
  EvemuRecording rec;
  std::string error;
  if (!parse_evemu(in, kSource, rec, error)) {
    CR10_FUZZ_CHECK(error.rfind(kSource + ":", 0) == 0);
    return 0;
  }
  CR10_FUZZ_CHECK(!rec.events.empty());
  for (const int v : {rec.bustype, rec.vendor, rec.product, rec.version}) {
    CR10_FUZZ_CHECK(v >= 0 && v <= 0xffff);
  }
  for (const AxisInfo& a : rec.axes) {
    CR10_FUZZ_CHECK(a.maximum >= a.minimum);
  }
  for (std::size_t i = 0; i < rec.keys.size(); ++i) {
    CR10_FUZZ_CHECK(rec.keys[i] >= 0 && (i == 0 || rec.keys[i] > rec.keys[i - 1]));
  }
  for (std::size_t i = 0; i < rec.events.size(); ++i) {
    CR10_FUZZ_CHECK(rec.events[i].time_ns >= 0);
    CR10_FUZZ_CHECK(rec.events[i].time_ns % 1000 == 0);  // the file has microseconds
    CR10_FUZZ_CHECK(i == 0 || rec.events[i].time_ns >= rec.events[i - 1].time_ns);
  }

  // Write it out and read it back: the same recording. A name holding a CR is not compared: the
  // reader drops the CR of a CRLF line end, so a name ending in one cannot survive the trip.
  const std::string again = write_evemu(rec);
  std::istringstream in2(again);
  EvemuRecording back;
  std::string error2;
  if (!parse_evemu(in2, kSource, back, error2)) {
    std::fprintf(stderr, "re-parse failed: %s\n", error2.c_str());
    CR10_FUZZ_CHECK(false);
  }
  if (rec.name.find_first_of("\r\n") == std::string::npos) {
    CR10_FUZZ_CHECK(back.name == rec.name);
  }
  CR10_FUZZ_CHECK(back.bustype == rec.bustype && back.vendor == rec.vendor &&
                  back.product == rec.product && back.version == rec.version);
  CR10_FUZZ_CHECK(back.keys == rec.keys);
  for (std::size_t c = 0; c < rec.axes.size(); ++c) {
    CR10_FUZZ_CHECK(same_axis(back.axes[c], rec.axes[c]));
  }
  CR10_FUZZ_CHECK(back.events.size() == rec.events.size());
  for (std::size_t i = 0; i < rec.events.size(); ++i) {
    const InputEvent& a = rec.events[i];
    const InputEvent& b = back.events[i];
    CR10_FUZZ_CHECK(a.time_ns == b.time_ns && a.type == b.type && a.code == b.code &&
                    a.value == b.value);
  }

  replay(rec, false);
  replay(rec, true);
  return 0;
}
