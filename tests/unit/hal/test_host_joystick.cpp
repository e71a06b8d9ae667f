#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "hal_host/replay_joystick.hpp"
#include "hal_host/scripted_joystick.hpp"

using cr10::hal::DeviceStatus;
using cr10::hal::JoystickState;
using cr10::hal::kButtonDeadman;
using cr10::hal::kButtonStop;
using cr10::hal::Pattern;
using cr10::hal::PatternParams;
using cr10::hal::ReplayJoystick;
using cr10::hal::ReplayRow;
using cr10::hal::ScriptedJoystick;
using cr10::hal::SpeedProfile;

namespace {

constexpr std::int64_t kMs = 1'000'000;

// An ideal operator: no noise, no quantization, no ramp, so shapes can be checked exactly.
PatternParams ideal(Pattern pattern) {
  PatternParams p;
  p.pattern = pattern;
  p.size_x = 2.0;
  p.size_y = 1.0;
  p.period_s = 4.0;
  p.duration_s = 8.0;
  p.start_delay_s = 0.5;
  p.ramp_s = 0.0;
  p.quantization = 0.0;
  return p;
}

struct Trace {
  double x = 0.0, y = 0.0;  // integral of the stick [stick units * s]
  double min_x = 0.0, max_x = 0.0, min_y = 0.0, max_y = 0.0;
  double min_speed = 1e9, max_speed = 0.0;
};

// Integrates the stick (midpoint rule, 0.5 ms) over the motion window.
Trace integrate(const ScriptedJoystick& js, double from_s, double to_s) {
  Trace tr;
  const double dt = 0.0005;
  for (double t = from_s + 0.5 * dt; t < to_s; t += dt) {
    JoystickState s;
    REQUIRE(js.sample_at(t, s) == DeviceStatus::kOk);
    tr.x += static_cast<double>(s.vx) * dt;
    tr.y += static_cast<double>(s.vy) * dt;
    tr.min_x = std::min(tr.min_x, tr.x);
    tr.max_x = std::max(tr.max_x, tr.x);
    tr.min_y = std::min(tr.min_y, tr.y);
    tr.max_y = std::max(tr.max_y, tr.y);
    const double speed = std::hypot(static_cast<double>(s.vx), static_cast<double>(s.vy));
    tr.min_speed = std::min(tr.min_speed, speed);
    tr.max_speed = std::max(tr.max_speed, speed);
  }
  return tr;
}

std::vector<JoystickState> run(ScriptedJoystick& js, int ticks) {
  std::string error;
  REQUIRE(js.init(error));
  std::vector<JoystickState> out(static_cast<std::size_t>(ticks));
  for (int i = 0; i < ticks; ++i) {
    (void)js.read(1'000 * kMs + i * 8 * kMs, out[static_cast<std::size_t>(i)]);
  }
  return out;
}

bool same(const std::vector<JoystickState>& a, const std::vector<JoystickState>& b) {
  if (a.size() != b.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::memcmp(&a[i].vx, &b[i].vx, sizeof(float)) != 0 ||
        std::memcmp(&a[i].vy, &b[i].vy, sizeof(float)) != 0 || a[i].buttons != b[i].buttons ||
        a[i].sequence != b[i].sequence || a[i].receive_time_ns != b[i].receive_time_ns) {
      return false;
    }
  }
  return true;
}

PatternParams human_like() {
  PatternParams p;
  p.pattern = Pattern::kFigureEight;
  p.speed_variation = 0.2;
  p.tremor_rms = 0.02;
  p.deadzone = 0.05;
  return p;
}

}  // namespace

TEST_CASE("scripted joystick is a deterministic function of seed and time", "[hal][scripted]") {
  ScriptedJoystick a(human_like(), 7);
  ScriptedJoystick b(human_like(), 7);
  ScriptedJoystick c(human_like(), 8);
  const auto ra = run(a, 2000);
  const auto rb = run(b, 2000);
  const auto rc = run(c, 2000);
  CHECK(same(ra, rb));
  CHECK_FALSE(same(ra, rc));
  // read() and sample_at() agree: the first read is t = 0.
  JoystickState s;
  REQUIRE(a.sample_at(0.008 * 1234, s) == DeviceStatus::kOk);
  CHECK(s.vx == ra[1234].vx);
  CHECK(s.vy == ra[1234].vy);
}

TEST_CASE("scripted ellipse at constant speed closes, has the set size and a steady stick",
          "[hal][scripted]") {
  PatternParams p = ideal(Pattern::kEllipse);
  ScriptedJoystick js(p, 1);
  std::string error;
  REQUIRE(js.init(error));
  const double k = js.stick_per_path_rate();
  const Trace tr = integrate(js, p.start_delay_s, js.end_s());
  // Two whole laps: back at the start point.
  CHECK(std::fabs(tr.x) < 1e-4 * k * p.size_x);
  CHECK(std::fabs(tr.y) < 1e-4 * k * p.size_x);
  // Starting at (a, 0) and going counter-clockwise: x spans [-2a, 0], y spans [-b, b].
  CHECK(tr.max_x - tr.min_x == Approx(2.0 * p.size_x * k).epsilon(2e-3));
  CHECK(tr.max_y - tr.min_y == Approx(2.0 * p.size_y * k).epsilon(2e-3));
  CHECK(tr.max_speed == Approx(p.peak_deflection).epsilon(1e-6));
  CHECK(tr.min_speed == Approx(p.peak_deflection).epsilon(1e-6));
}

TEST_CASE("scripted harmonic ellipse follows the one-third power law", "[hal][scripted]") {
  PatternParams p = ideal(Pattern::kEllipse);
  p.speed_profile = SpeedProfile::kHarmonic;
  ScriptedJoystick js(p, 1);
  std::string error;
  REQUIRE(js.init(error));
  const Trace tr = integrate(js, p.start_delay_s, js.end_s());
  CHECK(std::fabs(tr.x) < 1e-4);
  CHECK(tr.max_speed == Approx(p.peak_deflection).epsilon(1e-4));
  // Uniform phase on an ellipse: speed ratio = axis ratio (fast at the flat sides).
  CHECK(tr.max_speed / tr.min_speed == Approx(p.size_x / p.size_y).epsilon(1e-3));
  // v = K * C^(-1/3)  <=>  v^3 * C = v^2 * omega is constant (omega: heading rate of the stick).
  auto v2_omega = [&](double t) {
    const double h = 1e-4;
    JoystickState a0;
    JoystickState a1;
    JoystickState a2;
    REQUIRE(js.sample_at(t - h, a0) == DeviceStatus::kOk);
    REQUIRE(js.sample_at(t, a1) == DeviceStatus::kOk);
    REQUIRE(js.sample_at(t + h, a2) == DeviceStatus::kOk);
    const double vx = static_cast<double>(a1.vx);
    const double vy = static_cast<double>(a1.vy);
    const double ax = (static_cast<double>(a2.vx) - static_cast<double>(a0.vx)) / (2.0 * h);
    const double ay = (static_cast<double>(a2.vy) - static_cast<double>(a0.vy)) / (2.0 * h);
    return std::fabs(vx * ay - vy * ax);  // = |v|^2 * omega
  };
  const double ref = v2_omega(1.0);
  CHECK(ref > 0.0);
  for (const double t : {1.3, 1.7, 2.2, 2.9, 3.6, 5.1}) {
    CHECK(v2_omega(t) == Approx(ref).epsilon(2e-3));
  }
  // The constant-speed ellipse does not: v is constant while the curvature changes.
  PatternParams q = ideal(Pattern::kEllipse);
  ScriptedJoystick flat(q, 1);
  JoystickState f0;
  JoystickState f1;
  REQUIRE(flat.sample_at(0.5 + 0.0001, f0) == DeviceStatus::kOk);
  REQUIRE(flat.sample_at(0.5 + 1.0, f1) == DeviceStatus::kOk);
  CHECK(std::hypot(f0.vx, f0.vy) == Approx(std::hypot(f1.vx, f1.vy)).epsilon(1e-5));
}

TEST_CASE("scripted figure-eight, sinusoid and line have their shapes", "[hal][scripted]") {
  SECTION("figure-eight closes and spans 2a by 2b") {
    PatternParams p = ideal(Pattern::kFigureEight);
    ScriptedJoystick js(p, 1);
    std::string error;
    REQUIRE(js.init(error));
    const double k = js.stick_per_path_rate();
    const Trace tr = integrate(js, p.start_delay_s, js.end_s());
    CHECK(std::fabs(tr.x) < 1e-4 * k);
    CHECK(std::fabs(tr.y) < 1e-4 * k);
    CHECK(tr.max_x - tr.min_x == Approx(2.0 * p.size_x * k).epsilon(2e-3));
    CHECK(tr.max_y - tr.min_y == Approx(2.0 * p.size_y * k).epsilon(2e-3));
    CHECK(tr.min_speed == Approx(p.peak_deflection).epsilon(1e-6));
  }
  SECTION("sinusoid advances one wavelength per period") {
    PatternParams p = ideal(Pattern::kSinusoid);
    ScriptedJoystick js(p, 1);
    std::string error;
    REQUIRE(js.init(error));
    const double k = js.stick_per_path_rate();
    const Trace tr = integrate(js, p.start_delay_s, js.end_s());
    CHECK(tr.x == Approx(2.0 * p.size_x * k).epsilon(1e-4));  // two waves
    CHECK(std::fabs(tr.y) < 1e-4 * k);
    CHECK(tr.max_y - tr.min_y == Approx(2.0 * p.size_y * k).epsilon(2e-3));
  }
  SECTION("line strokes along (a, b) and returns") {
    PatternParams p = ideal(Pattern::kLine);
    ScriptedJoystick js(p, 1);
    std::string error;
    REQUIRE(js.init(error));
    const double k = js.stick_per_path_rate();
    const Trace tr = integrate(js, p.start_delay_s, js.end_s());
    CHECK(std::fabs(tr.x) < 1e-4 * k);
    CHECK(tr.max_x - tr.min_x == Approx(2.0 * p.size_x * k).epsilon(2e-3));
    CHECK(tr.max_y - tr.min_y == Approx(2.0 * p.size_y * k).epsilon(2e-3));
    JoystickState s;
    REQUIRE(js.sample_at(1.0, s) == DeviceStatus::kOk);
    CHECK(static_cast<double>(s.vy) / static_cast<double>(s.vx) ==
          Approx(p.size_y / p.size_x).epsilon(1e-5));
  }
}

TEST_CASE("scripted stop-and-go rests with the deadman held, then moves on", "[hal][scripted]") {
  PatternParams p = ideal(Pattern::kStopAndGo);
  p.stop_fraction = 0.4;
  p.segments_per_lap = 2;
  ScriptedJoystick js(p, 1);
  std::string error;
  REQUIRE(js.init(error));
  // Segment 0 spans [0.5, 4.5] s: moving for 2.4 s, resting for 1.6 s.
  JoystickState s;
  REQUIRE(js.sample_at(0.5 + 1.2, s) == DeviceStatus::kOk);
  CHECK(std::hypot(s.vx, s.vy) > 0.5F);
  REQUIRE(js.sample_at(0.5 + 3.5, s) == DeviceStatus::kOk);
  CHECK(s.vx == 0.0F);
  CHECK(s.vy == 0.0F);
  CHECK((s.buttons & kButtonDeadman) != 0U);
  REQUIRE(js.sample_at(0.5 + 4.0 + 1.2, s) == DeviceStatus::kOk);
  CHECK(std::hypot(s.vx, s.vy) > 0.5F);
  // Two segments make one closed lap of the ellipse.
  const Trace tr = integrate(js, p.start_delay_s, js.end_s());
  CHECK(std::fabs(tr.x) < 1e-4 * js.stick_per_path_rate());
  CHECK(tr.max_speed == Approx(p.peak_deflection).epsilon(1e-3));
}

TEST_CASE("scripted axes are quantized to the configured step", "[hal][scripted]") {
  PatternParams p = human_like();
  p.quantization = 1.0 / 64.0;  // exactly representable, so the check is exact
  ScriptedJoystick js(p, 3);
  const auto samples = run(js, 1500);
  std::size_t nonzero = 0;
  for (const auto& s : samples) {
    CHECK(static_cast<double>(s.vx) * 64.0 == std::nearbyint(static_cast<double>(s.vx) * 64.0));
    CHECK(static_cast<double>(s.vy) * 64.0 == std::nearbyint(static_cast<double>(s.vy) * 64.0));
    nonzero += s.vx != 0.0F ? 1U : 0U;
  }
  CHECK(nonzero > 1000);

  PatternParams g = human_like();  // default: gamepad resolution 1/32767
  ScriptedJoystick gp(g, 3);
  for (const auto& s : run(gp, 1500)) {
    const double steps = static_cast<double>(s.vx) * 32767.0;
    CHECK(std::fabs(steps - std::nearbyint(steps)) < 4e-3);  // float rounding only
  }
}

TEST_CASE("scripted operator model: tremor band and size, deadzone, saturation",
          "[hal][scripted]") {
  SECTION("tremor has the set RMS and a frequency in the 8-12 Hz band") {
    PatternParams clean = ideal(Pattern::kEllipse);
    PatternParams shaky = clean;
    shaky.tremor_rms = 0.03;
    ScriptedJoystick a(clean, 11);
    ScriptedJoystick b(shaky, 11);
    double ss = 0.0;
    int n = 0;
    int crossings = 0;
    double prev = 0.0;
    for (double t = 1.0; t < 8.0; t += 0.001) {
      JoystickState sa;
      JoystickState sb;
      REQUIRE(a.sample_at(t, sa) == DeviceStatus::kOk);
      REQUIRE(b.sample_at(t, sb) == DeviceStatus::kOk);
      const double d = static_cast<double>(sb.vx) - static_cast<double>(sa.vx);
      ss += d * d;
      ++n;
      if (n > 1 && (d > 0.0) != (prev > 0.0)) {
        ++crossings;
      }
      prev = d;
    }
    const double rms = std::sqrt(ss / n);
    CHECK(rms == Approx(0.03).epsilon(0.35));
    const double freq_hz = crossings / 2.0 / 7.0;
    CHECK(freq_hz > 6.0);
    CHECK(freq_hz < 14.0);
  }
  SECTION("a radial deadzone removes small commands and rescales the rest") {
    PatternParams p = ideal(Pattern::kEllipse);
    p.deadzone = 0.2;
    ScriptedJoystick js(p, 1);
    JoystickState s;
    REQUIRE(js.sample_at(2.0, s) == DeviceStatus::kOk);
    CHECK(std::hypot(s.vx, s.vy) == Approx((0.8 - 0.2) / 0.8).epsilon(1e-5));
    p.peak_deflection = 0.15;
    ScriptedJoystick small(p, 1);
    REQUIRE(small.sample_at(2.0, s) == DeviceStatus::kOk);
    CHECK(s.vx == 0.0F);
    CHECK(s.vy == 0.0F);
  }
  SECTION("axes saturate at +-1") {
    PatternParams p = ideal(Pattern::kLine);
    p.size_y = 0.0;
    p.peak_deflection = 1.0;
    p.tremor_rms = 0.1;
    p.speed_variation = 0.5;
    ScriptedJoystick js(p, 5);
    int clipped = 0;
    for (double t = 0.5; t < 8.5; t += 0.004) {
      JoystickState s;
      REQUIRE(js.sample_at(t, s) == DeviceStatus::kOk);
      CHECK(std::fabs(s.vx) <= 1.0F);
      CHECK(std::fabs(s.vy) <= 1.0F);
      clipped += std::fabs(s.vx) == 1.0F ? 1 : 0;
    }
    CHECK(clipped > 0);
  }
  SECTION("speed variation modulates the rate within its bounds") {
    PatternParams p = ideal(Pattern::kEllipse);
    p.speed_variation = 0.25;
    p.duration_s = 20.0;
    ScriptedJoystick js(p, 9);
    const Trace tr = integrate(js, p.start_delay_s, js.end_s());
    CHECK(tr.max_speed <= 0.8 * 1.25 + 1e-9);
    CHECK(tr.min_speed >= 0.8 * 0.75 - 1e-9);
    CHECK(tr.max_speed / tr.min_speed > 1.15);
  }
}

TEST_CASE("scripted events: deadman over the pattern, release, stop press, disconnect",
          "[hal][scripted]") {
  PatternParams p = ideal(Pattern::kEllipse);
  p.ramp_s = 0.3;
  JoystickState s;
  {
    ScriptedJoystick js(p, 1);
    REQUIRE(js.sample_at(0.0, s) == DeviceStatus::kOk);
    CHECK(s.buttons == kButtonDeadman);
    CHECK(s.vx == 0.0F);  // start delay: centred stick
    CHECK(s.connected);
    REQUIRE(js.sample_at(js.end_s() - 0.01, s) == DeviceStatus::kOk);
    CHECK(s.buttons == kButtonDeadman);
    CHECK(std::hypot(s.vx, s.vy) < 0.01F);  // ramped down
    REQUIRE(js.sample_at(js.end_s() + 0.01, s) == DeviceStatus::kOk);
    CHECK(s.buttons == 0U);
    CHECK(s.vx == 0.0F);
    CHECK(s.vy == 0.0F);
  }
  p.release_deadman_at_s = 2.0;
  p.press_stop_at_s = 3.0;
  p.disconnect_at_s = 5.0;
  ScriptedJoystick js(p, 1);
  REQUIRE(js.sample_at(1.99, s) == DeviceStatus::kOk);
  CHECK((s.buttons & kButtonDeadman) != 0U);
  REQUIRE(js.sample_at(2.0, s) == DeviceStatus::kOk);
  CHECK((s.buttons & kButtonDeadman) == 0U);
  CHECK(std::hypot(s.vx, s.vy) > 0.5F);  // the stick is still pushed
  REQUIRE(js.sample_at(3.05, s) == DeviceStatus::kOk);
  CHECK((s.buttons & kButtonStop) != 0U);
  REQUIRE(js.sample_at(3.2, s) == DeviceStatus::kOk);
  CHECK((s.buttons & kButtonStop) == 0U);
  CHECK(js.sample_at(5.0, s) == DeviceStatus::kDisconnected);
  CHECK_FALSE(s.connected);

  // Through read(): times are relative to the first read.
  std::string error;
  REQUIRE(js.init(error));
  const std::int64_t t0 = 77 * kMs;
  REQUIRE(js.read(t0, s) == DeviceStatus::kOk);
  CHECK(s.receive_time_ns == t0);
  CHECK(s.sequence == 1);
  REQUIRE(js.read(t0 + 2'100 * kMs, s) == DeviceStatus::kOk);
  CHECK((s.buttons & kButtonDeadman) == 0U);
  CHECK(s.sequence == 2);
  CHECK(js.read(t0 + 5'000 * kMs, s) == DeviceStatus::kDisconnected);
  js.shutdown();
  CHECK(js.read(t0 + 6'000 * kMs, s) == DeviceStatus::kDisconnected);
}

TEST_CASE("scripted joystick rejects bad parameters at init and names the field",
          "[hal][scripted]") {
  JoystickState s;
  {
    ScriptedJoystick js(ideal(Pattern::kEllipse), 1);
    CHECK(js.read(0, s) == DeviceStatus::kNoData);  // before init
  }
  PatternParams p = ideal(Pattern::kEllipse);
  p.period_s = std::nan("");
  ScriptedJoystick bad(p, 1);
  std::string error;
  CHECK_FALSE(bad.init(error));
  CHECK(error.find("period_s") != std::string::npos);
  p = ideal(Pattern::kEllipse);
  p.peak_deflection = 1.5;
  std::string error2;
  CHECK_FALSE(cr10::hal::validate(p, error2));
  CHECK(error2.find("peak_deflection") != std::string::npos);

  cr10::hal::Pattern pat{};
  CHECK(cr10::hal::parse_pattern_name("figure-eight", pat));
  CHECK(pat == Pattern::kFigureEight);
  CHECK(cr10::hal::parse_pattern_name("stop-and-go", pat));
  CHECK(std::string(cr10::hal::to_string(pat)) == "stop-and-go");
  CHECK_FALSE(cr10::hal::parse_pattern_name("circle", pat));
  SpeedProfile prof{};
  CHECK(cr10::hal::parse_speed_profile("harmonic", prof));
  CHECK(prof == SpeedProfile::kHarmonic);
  CHECK(std::string(ScriptedJoystick(ideal(Pattern::kLine), 1).name()) == "pattern:line");
}

// --- replay -------------------------------------------------------------------------------

TEST_CASE("replay returns the latest row at exact and in-between times", "[hal][replay]") {
  const std::string csv =
      "# recorded session\n"
      "buttons,vy,t_s,extra,vx\n"
      "1,0.0,10.000,a,0.1\n"
      "1,0.5,10.008,b,0.2\n"
      "3,-0.5,10.016,c,-0.3\n"
      "0x1,1.25,10.100,d,0.4\n";
  std::vector<ReplayRow> rows;
  std::string error;
  REQUIRE(cr10::hal::parse_session_csv(csv, "s.csv", rows, error));
  REQUIRE(rows.size() == 4);
  CHECK(rows[0].t_ns == 0);
  CHECK(rows[2].t_ns == 16 * kMs);
  CHECK(rows[3].buttons == 1U);

  ReplayJoystick js(rows);
  js.set_interpolate(false);
  REQUIRE(js.init(error));
  const std::int64_t t0 = 5'000 * kMs;
  JoystickState s;
  struct Case {
    std::int64_t rel_ns;
    float vx;
    std::uint32_t buttons;
    std::uint64_t sequence;
  };
  const Case cases[] = {
      {0, 0.1F, 1, 1},                    // first read: first row
      {7 * kMs, 0.1F, 1, 1},              // between rows 0 and 1
      {8 * kMs, 0.2F, 1, 2},              // exactly row 1
      {8 * kMs + 1, 0.2F, 1, 2},          // just after
      {15'999'999, 0.2F, 1, 2},           // just before row 2
      {16 * kMs, -0.3F, 3, 3},            // exactly row 2
      {99 * kMs, -0.3F, 3, 3},            // long gap
      {100 * kMs, 0.4F, 1, 4},            // last row
      {100 * kMs + 8 * kMs, 0.4F, 1, 4},  // held for one median interval (8 ms)
      {109 * kMs, 0.0F, 0, 5},            // over: released, deadman dropped
      {500 * kMs, 0.0F, 0, 5},
  };
  for (const Case& c : cases) {
    INFO("t = " << c.rel_ns << " ns");
    REQUIRE(js.read(t0 + c.rel_ns, s) == DeviceStatus::kOk);
    CHECK(s.vx == c.vx);
    CHECK(s.buttons == c.buttons);
    CHECK(s.sequence == c.sequence);
    CHECK(s.connected);
  }
  CHECK(js.finished());
  REQUIRE(js.read(t0 + 600 * kMs, s) == DeviceStatus::kOk);
  CHECK(s.receive_time_ns == t0 + 600 * kMs);

  // A fresh replay: recorded receive times are t0 + row time; a value above 1 is kept as is.
  ReplayJoystick again(rows);
  again.set_interpolate(false);
  REQUIRE(again.init(error));
  REQUIRE(again.read(t0, s) == DeviceStatus::kOk);
  REQUIRE(again.read(t0 + 101 * kMs, s) == DeviceStatus::kOk);
  CHECK(s.vy == 1.25F);
  CHECK(s.receive_time_ns == t0 + 100 * kMs);
  again.shutdown();
  CHECK(again.read(t0 + 102 * kMs, s) == DeviceStatus::kDisconnected);
}

TEST_CASE("replay interpolates between close rows and holds across long gaps", "[hal][replay]") {
  // Rows every 8 ms, then a 100 ms gap (a dropout), then one more row.
  const std::vector<ReplayRow> rows = {{0, 0.0F, 0.0F, 1},
                                       {8 * kMs, 0.8F, -0.4F, 1},
                                       {16 * kMs, 0.4F, 0.0F, 1},
                                       {116 * kMs, 0.0F, 0.0F, 1}};
  ReplayJoystick js(rows);
  std::string error;
  REQUIRE(js.init(error));
  const std::int64_t t0 = 1'000 * kMs;
  JoystickState s;
  REQUIRE(js.read(t0, s) == DeviceStatus::kOk);
  CHECK(s.vx == 0.0F);
  REQUIRE(js.read(t0 + 2 * kMs, s) == DeviceStatus::kOk);  // a quarter of the way to row 1
  CHECK(s.vx == Approx(0.2).margin(1e-6));
  CHECK(s.vy == Approx(-0.1).margin(1e-6));
  CHECK(s.receive_time_ns == t0 + 2 * kMs);
  const std::uint64_t seq = s.sequence;
  REQUIRE(js.read(t0 + 12 * kMs, s) == DeviceStatus::kOk);  // half way from row 1 to row 2
  CHECK(s.vx == Approx(0.6).margin(1e-6));
  CHECK(s.sequence > seq);  // every interpolated read is a fresh sample
  REQUIRE(js.read(t0 + 60 * kMs, s) == DeviceStatus::kOk);  // inside the dropout: held
  CHECK(s.vx == 0.4F);
  CHECK(s.receive_time_ns == t0 + 16 * kMs);  // the watchdog sees the gap
}

TEST_CASE("replay validation errors name the line", "[hal][replay]") {
  struct Case {
    const char* text;
    const char* expect;
  };
  const Case cases[] = {
      {"", "s.csv:1: no header"},
      {"t_s,vx,vy\n0,0,0\n", "s.csv:1: header lacks column 'buttons'"},
      {"t_s,vx,vy,buttons\n", "no data rows"},
      {"t_s,vx,vy,buttons\n0,0,0,0\n0.1,abc,0,0\n", "s.csv:3: vx is not a number: 'abc'"},
      {"t_s,vx,vy,buttons\n0,0,0,0\n0.1,nan,0,0\n", "s.csv:3: vx is not finite"},
      {"t_s,vx,vy,buttons\n0,0,0,0\n0.1,0,inf,0\n", "s.csv:3: vy is not finite"},
      {"t_s,vx,vy,buttons\n0,0,0,0\n\n0.1,0,1.6,0\n", "s.csv:4: axis value beyond"},
      {"t_s,vx,vy,buttons\n0,0,0,0\n0.2,0,0,0\n0.2,0,0,0\n", "s.csv:4: t_s 0.2 is not after"},
      {"t_s,vx,vy,buttons\n0,0,0,0\n0.1,0,0\n", "s.csv:3: expected 4 fields, got 3"},
      {"t_s,vx,vy,buttons\n0,0,0,-1\n", "s.csv:2: buttons is not a non-negative integer"},
      {"t_s,vx,vx,vy,buttons\n", "s.csv:1: column 'vx' appears twice"},
  };
  for (const Case& c : cases) {
    std::vector<ReplayRow> rows;
    std::string error;
    INFO(c.text);
    CHECK_FALSE(cr10::hal::parse_session_csv(c.text, "s.csv", rows, error));
    CHECK_THAT(error, Catch::Contains(c.expect));
  }
  ReplayJoystick missing(std::string("/nonexistent/session.csv"));
  std::string error;
  CHECK_FALSE(missing.init(error));
  CHECK_THAT(error, Catch::Contains("cannot open"));
  ReplayJoystick unordered(std::vector<ReplayRow>{{0, 0, 0, 0}, {0, 0, 0, 0}});
  CHECK_FALSE(unordered.init(error));
}

TEST_CASE("replay loads a session file with Windows line ends", "[hal][replay]") {
  const std::string path = "test_host_joystick_session.csv";
  {
    std::ofstream f(path, std::ios::binary);
    f << "t_s,vx,vy,buttons\r\n0.0,0.25,-0.25,1\r\n0.008,0.5,-0.5,1\r\n";
  }
  ReplayJoystick js(path);
  std::string error;
  REQUIRE(js.init(error));
  CHECK(js.rows().size() == 2);
  CHECK(js.last_row_ns() == 8 * kMs);
  CHECK(std::string(js.name()) == "replay:" + path);
  std::remove(path.c_str());
}

TEST_CASE("joystick reads do not allocate", "[hal][alloc]") {
  std::vector<ReplayRow> rows;
  for (int i = 0; i < 1000; ++i) {
    rows.push_back(ReplayRow{i * 8 * kMs, 0.5F, 0.0F, kButtonDeadman});
  }
  ReplayJoystick replay(rows);
  ScriptedJoystick scripted(human_like(), 4);
  std::string error;
  REQUIRE(replay.init(error));
  REQUIRE(scripted.init(error));
  JoystickState s;
  std::uint64_t ok = 0;
  cr10::test::AllocationScope scope;
  for (int i = 0; i < 3000; ++i) {
    ok += replay.read(i * 4 * kMs, s) == DeviceStatus::kOk ? 1U : 0U;
    ok += scripted.read(i * 4 * kMs, s) == DeviceStatus::kOk ? 1U : 0U;
  }
  CHECK(scope.allocations() == 0);
  CHECK(ok == 6000);
}
