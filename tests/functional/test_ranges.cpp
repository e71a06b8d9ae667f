// The range property test (docs/numerics.md): the whole core on the host HAL (manual joystick,
// simulated CR10 in lockstep), adversarial operator input for CR10_RANGES_TICKS ticks, every
// signal of control/signal_ranges.hpp checked against its declared bound on every tick. Also:
// docs/numerics.md shows exactly that table, and every division of the listed files is in it.
//
// Built twice: test_ranges, and test_ranges_no_gain_clamp with control/src/shaping.cpp compiled
// with CR10_TEST_NO_GAIN_CLAMP, where the same check must trip (the test can fail).
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <sstream>
#include <string>

#include "config/teleop_config.hpp"
#include "control/ik.hpp"
#include "control/kinematics.hpp"
#include "control/signal_ranges.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "manual_joystick.hpp"
#include "test_files.hpp"

#ifndef CR10_RANGES_TICKS
#define CR10_RANGES_TICKS 1000000
#endif

namespace {

namespace ctl = cr10::control;
namespace rg = cr10::control::ranges;
using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;
using rg::Signal;

constexpr std::int64_t kPeriodNs = 8'000'000;

using cr10::test::ManualJoystick;

std::uint64_t ticks_to_run() {
  if (const char* e = std::getenv("CR10_RANGES_TICKS"); e != nullptr && *e != '\0') {
    return std::strtoull(e, nullptr, 10);
  }
  return CR10_RANGES_TICKS;
}

//! Per-signal violation counts and the worst excursion seen.
struct Checker {
  std::array<std::uint64_t, rg::kSignalCount> violations{};
  std::array<double, rg::kSignalCount> seen_lo{};
  std::array<double, rg::kSignalCount> seen_hi{};
  std::array<std::uint64_t, rg::kSignalCount> samples{};
  Checker() {
    seen_lo.fill(std::numeric_limits<double>::infinity());
    seen_hi.fill(-std::numeric_limits<double>::infinity());
  }
  void check(Signal s, double v) {
    const auto i = static_cast<std::size_t>(s);
    const rg::SignalRange& r = rg::range(s);
    const double tol = 1e-9 * std::max(1.0, std::max(std::abs(r.lo), std::abs(r.hi)));
    ++samples[i];
    seen_lo[i] = std::min(seen_lo[i], v);
    seen_hi[i] = std::max(seen_hi[i], v);
    if (!std::isfinite(v) || v < r.lo - tol || v > r.hi + tol) {
      ++violations[i];
    }
  }
  [[nodiscard]] std::uint64_t total() const {
    std::uint64_t n = 0;
    for (std::uint64_t v : violations) {
      n += v;
    }
    return n;
  }
  [[nodiscard]] std::string report() const {
    std::ostringstream os;
    for (std::size_t i = 0; i < rg::kSignalCount; ++i) {
      const rg::SignalRange& r = rg::kSignalRanges[i];
      os << r.name << " [" << r.lo << ", " << r.hi << "]: seen [" << seen_lo[i] << ", "
         << seen_hi[i] << "] over " << samples[i] << ", violations " << violations[i] << "\n";
    }
    return os.str();
  }
};

struct RunResult {
  Checker checker;
  std::uint64_t active_ticks = 0;
  std::array<std::uint64_t, 4> active_per_mode{};
  std::uint64_t faults = 0;
};

//! Drives the core with adversarial input for n ticks and checks the table on every tick.
RunResult run_adversarial(std::uint64_t n, std::uint32_t seed) {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  config.core.startup_release_required = false;
  // The table is for the product defaults: fail loudly if they moved.
  REQUIRE(config.core.period_s == rg::kPeriodS);
  REQUIRE(config.core.k_v_mps == rg::kKvMps);
  REQUIRE(std::min(config.core.speed_max_mps, config.model.tcp_speed_max_mps) == rg::kTcpCapMps);
  REQUIRE(config.core.task.max_correction_mps == rg::kHoldZMps);
  REQUIRE(config.core.task.max_correction_radps == rg::kHoldWRadps);
  REQUIRE(config.core.dls.lambda_min == rg::kLambdaMin);
  REQUIRE(config.core.dls.lambda_max == rg::kLambdaMax);
  REQUIRE(config.core.shaping.gain_max == rg::kShaping.gain_max);
  REQUIRE(config.core.shaping.input_limit == rg::kShaping.input_limit);
  REQUIRE(config.core.path.lag_max_m == rg::kPath.lag_max_m);
  const ctl::JointLimits& lim = config.model.limits;
  REQUIRE(lim.qd_max_radps.maxCoeff() <= rg::kQdMaxRadps);
  REQUIRE(lim.qdd_max_radps2.maxCoeff() <= rg::kQddMaxRadps2);
  REQUIRE(lim.qddd_max_radps3.maxCoeff() <= rg::kQdddMaxRadps3);
  REQUIRE(lim.q_max_rad.maxCoeff() <= rg::kQMaxRad);

  ManualJoystick joy;
  cr10::hal::Cr10PlantParams pp;
  pp.seed = seed;
  cr10::hal::JointArray q0{};
  for (int i = 0; i < 6; ++i) {
    q0[static_cast<std::size_t>(i)] = config.start_q_rad[i];
  }
  cr10::hal::SimRobotLink link(config.model, pp, q0);
  std::string e;
  REQUIRE(link.init(e));
  REQUIRE(cr10::hal::activate_and_wait(link, e));
  auto ring = std::make_unique<RecordRing>();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);

  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_real_distribution<double> stick(-1.0, 1.0);
  RunResult res;
  Checker& ck = res.checker;
  std::int64_t now = 1'000'000'000;
  std::int64_t last = now - kPeriodNs;
  int kind = 0;
  int left = 0;
  double a = 0.5, b = 0.3, phase = 0.0, omega = 2.0;
  bool deadman = true;
  int release_left = 0;
  int fault_left = 0;
  int nan_left = 0;
  CoreState prev_state = CoreState::kIdle;
  ctl::Pose hold = ctl::Pose::Identity();
  ctl::Vec6 q_prev = config.start_q_rad;
  ctl::Vec6 qdd_prev = ctl::Vec6::Zero();
  bool clamped_prev = false;
  for (std::uint64_t t = 0; t < n; ++t) {
    // Operator: a new segment every 0.1-2 s.
    if (left <= 0) {
      kind = static_cast<int>(u01(rng) * 7.0);
      left = 12 + static_cast<int>(u01(rng) * 240.0);
      a = stick(rng);
      b = stick(rng);
      omega = 0.5 + 12.0 * u01(rng);
      if (u01(rng) < 0.02) {
        nan_left = 1 + static_cast<int>(u01(rng) * 5.0);  // NaN burst
      }
      if (u01(rng) < 0.03) {
        release_left = 1 + static_cast<int>(u01(rng) * 60.0);  // deadman released
      }
      if (u01(rng) < 0.01) {
        fault_left = 5 + static_cast<int>(u01(rng) * 20.0);
        const double f = u01(rng);
        if (f < 0.4) {
          link.inject_alarm_at(now);
        } else if (f < 0.7) {
          link.inject_disconnect_at(now);
        } else {
          joy.connected = false;
        }
      }
    }
    --left;
    phase += omega * 0.008;
    double vx = 0.0;
    double vy = 0.0;
    switch (kind) {
      case 0:  // held random step
        vx = a;
        vy = b;
        break;
      case 1:  // reversals
        vx = (left / 8) % 2 == 0 ? a : -a;
        vy = (left / 8) % 2 == 0 ? b : -b;
        break;
      case 2:  // cusp: along a line through zero and back
        vx = a * std::cos(phase);
        vy = b * std::cos(phase);
        break;
      case 3:  // tremor at the Nyquist rate on a slow stroke
        vx = 0.4 * std::cos(0.3 * phase) + ((t % 2) == 0 ? 0.05 : -0.05);
        vy = 0.4 * std::sin(0.3 * phase) + ((t % 2) == 0 ? -0.05 : 0.05);
        break;
      case 4:  // ellipse at a random rate
        vx = a * std::cos(phase);
        vy = b * std::sin(phase);
        break;
      case 5:  // uniform noise every tick, sometimes beyond the stick
        vx = 1.6 * stick(rng);
        vy = 1.6 * stick(rng);
        break;
      default:  // near the deadband
        vx = 0.025 * std::cos(phase);
        vy = 0.025 * std::sin(phase);
        break;
    }
    if (nan_left > 0) {
      --nan_left;
      vx = std::numeric_limits<double>::quiet_NaN();
    }
    joy.vx = static_cast<float>(vx);
    joy.vy = static_cast<float>(vy);
    // Buttons: deadman (released now and then: stop, re-arm), mode cycle, rarely stop.
    if (release_left > 0) {
      --release_left;
      deadman = false;
    } else {
      deadman = true;
    }
    std::uint32_t buttons = deadman ? cr10::hal::kButtonDeadman : 0U;
    if (u01(rng) < 0.002) {
      buttons |= cr10::hal::kButtonModeCycle;
    }
    if (u01(rng) < 0.0002) {
      buttons |= cr10::hal::kButtonStop;
    }
    joy.buttons = buttons;
    if (fault_left > 0 && --fault_left == 0) {
      link.clear_injections();
      joy.connected = true;
      release_left = 3;  // re-arm: release, then press
    }
    // dt jitter through the tick times: mostly the period, sometimes early, late or far late.
    const double j = u01(rng);
    std::int64_t step = kPeriodNs;
    if (j < 0.05) {
      step = static_cast<std::int64_t>(static_cast<double>(kPeriodNs) * (0.2 + 5.0 * u01(rng)));
    } else if (j < 0.06) {
      step = kPeriodNs / 8;
    }
    now += step;
    core.tick(now, step > kPeriodNs ? static_cast<std::uint32_t>(step / kPeriodNs - 1) : 0U);
    TickRecord r;
    while (ring->try_pop(r)) {
    }
    const TickRecord& rec = core.last_record();
    const double dt =
        std::clamp(static_cast<double>(now - last) * 1e-9, 0.5 * rg::kPeriodS, 4.0 * rg::kPeriodS);
    last = now;
    if (rec.state == CoreState::kFault && prev_state != CoreState::kFault) {
      ++res.faults;
    }

    // ---- The table, every tick. ----
    ck.check(Signal::kJoyAxis, static_cast<double>(rec.joy_vx));
    ck.check(Signal::kJoyAxis, static_cast<double>(rec.joy_vy));
    ck.check(Signal::kTickDt, dt);
    const ctl::ShaperState<double> ss = core.shaper().state();
    ck.check(Signal::kFilterF1, ss.f1_x);
    ck.check(Signal::kFilterF1, ss.f1_y);
    ck.check(Signal::kFilterF2, ss.f2_x);
    ck.check(Signal::kFilterF2, ss.f2_y);
    ck.check(Signal::kAccelEstimate, ss.acc_x);
    ck.check(Signal::kAccelEstimate, ss.acc_y);
    ck.check(Signal::kHeadingRate, ss.heading_rate);
    ck.check(Signal::kSpeedLevel, ss.speed_level);
    ck.check(Signal::kGain, ss.gain);
    ck.check(Signal::kGainRate, ss.gain_rate);
    ck.check(Signal::kCurvatureRef, ss.curvature_ref);
    const bool active = rec.state == CoreState::kActive;
    const auto mode = static_cast<ctl::ShapingMode>(rec.mode);
    if (active) {
      ++res.active_ticks;
      ++res.active_per_mode[rec.mode & 3U];
    }
    if (mode != ctl::ShapingMode::kPath) {
      // The shaper's own quantities (in path mode the record's gain is |v_path|/|v_op|).
      ck.check(Signal::kGain, rec.gain);
      ck.check(Signal::kCurvature, rec.curvature * rg::kKvMps);
      ck.check(Signal::kShapedSpeed, std::hypot(rec.cmd_vx_mps, rec.cmd_vy_mps) / rg::kKvMps);
    }
    ck.check(Signal::kRecordCurvature, rec.curvature);
    ck.check(Signal::kTaskSpeed, std::hypot(rec.cmd_vx_mps, rec.cmd_vy_mps));
    ctl::Vec6 q_cmd;
    ctl::Vec6 qd;
    for (int i = 0; i < 6; ++i) {
      q_cmd[i] = rec.q_cmd_rad[static_cast<std::size_t>(i)];
      qd[i] = rec.qd_cmd_radps[static_cast<std::size_t>(i)];
    }
    if (active) {
      // The twist of stage 4: the same pure function on the same inputs (the commanded pose
      // before this tick's step, the hold taken at activation from the measured joints).
      if (prev_state != CoreState::kActive) {
        ctl::Vec6 qm;
        for (int i = 0; i < 6; ++i) {
          qm[i] = rec.q_rad[static_cast<std::size_t>(i)];
        }
        q_prev = qm.cwiseMax(lim.q_min_rad).cwiseMin(lim.q_max_rad);
        hold = ctl::tcp_pose(config.model, q_prev);
      }
      const ctl::Vec6 tw = ctl::planar_task_twist(ctl::tcp_pose(config.model, q_prev), hold,
                                                  rec.cmd_vx_mps, rec.cmd_vy_mps, config.core.task);
      ck.check(Signal::kTaskSpeed, std::hypot(tw[0], tw[1]));
      ck.check(Signal::kTwistLinearZ, tw[2]);
      ck.check(Signal::kTwistAngular, tw.tail<3>().norm());
    }
    ck.check(Signal::kLambda, rec.lambda);
    if (rec.lambda != 0.0 && rec.lambda < rg::kLambdaMin * (1.0 - 1e-9)) {
      ck.check(Signal::kLambda, -1.0);  // nonzero lambda below lambda_min: a violation
    }
    const ctl::Vec6 qdd = core.limiter().qdd_cmd_radps2();
    for (int i = 0; i < 6; ++i) {
      ck.check(Signal::kJointSpeed, qd[i]);
      ck.check(Signal::kJointAccel, qdd[i]);
      ck.check(Signal::kJointJerk, (qdd[i] - qdd_prev[i]) / dt);
      ck.check(Signal::kQCmd, q_cmd[i]);
      if (q_cmd[i] < lim.q_min_rad[i] - 1e-9 || q_cmd[i] > lim.q_max_rad[i] + 1e-9) {
        ck.check(Signal::kQCmd, 1e9);  // per-joint limit: a violation
      }
    }
    if (mode == ctl::ShapingMode::kPath && active) {
      ck.check(Signal::kPathLag, rec.lag_m);
      ck.check(Signal::kPathLagTime, rec.lag_s);
      ck.check(Signal::kPathSigma, rec.ref_s_m);
      ck.check(Signal::kPathCurvature, rec.path_curvature_per_m);
      ck.check(Signal::kPathK, core.path_shaper().gain_k());
      ck.check(Signal::kPathRefSpeed, core.path_shaper().reference_speed_mps());
      // A hard lag clamp sets v = dsigma/dt (may exceed speed_max); the next tick brakes it
      // back beyond accel_max. Both ticks are exempt (docs/numerics.md: a finding).
      const bool clamped = (rec.path_flags & ctl::kPathPositionClamped) != 0U;
      if (!clamped && !clamped_prev) {
        ck.check(Signal::kPathRefAccel, core.path_shaper().reference_accel_mps2());
      }
    }
    clamped_prev = (rec.path_flags & ctl::kPathPositionClamped) != 0U;
    q_prev = q_cmd;
    qdd_prev = qdd;
    prev_state = rec.state;
  }
  return res;
}

#ifndef CR10_TEST_NO_GAIN_CLAMP

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

//! The range and division tables as Markdown: the block docs/numerics.md must contain.
std::string render_tables() {
  std::string s =
      "| signal | unit | declared bound | guard or derivation | observed by | Q16.16 |\n";
  s += "|---|---|---|---|---|---|\n";
  for (const rg::SignalRange& r : rg::kSignalRanges) {
    s += "| ";
    s += r.name;
    s += " | ";
    s += r.unit;
    s += " | [";
    s += fmt(r.lo);
    s += ", ";
    s += fmt(r.hi);
    s += "] | ";
    s += r.guard;
    s += " | ";
    s += r.observe;
    s += " | ";
    s += r.q16;
    s += " |\n";
  }
  s += "\n| file | division | count | why the divisor is not zero |\n|---|---|---|---|\n";
  for (const rg::Division& d : rg::kDivisions) {
    s += "| `";
    s += d.file;
    s += "` | `";
    s += d.expr;
    s += "` | ";
    s += std::to_string(d.count);
    s += " | ";
    s += d.why;
    s += " |\n";
  }
  return s;
}

//! The source with comments and string/char literals blanked out.
std::string code_only(const std::string& src) {
  std::string out;
  out.reserve(src.size());
  for (std::size_t i = 0; i < src.size(); ++i) {
    if (src.compare(i, 2, "//") == 0) {
      while (i < src.size() && src[i] != '\n') {
        ++i;
      }
      out += '\n';
    } else if (src.compare(i, 2, "/*") == 0) {
      i = src.find("*/", i + 2);
      if (i == std::string::npos) {
        break;
      }
      ++i;
      out += ' ';
    } else if (src[i] == '"' || src[i] == '\'') {
      const char q = src[i];
      for (++i; i < src.size() && src[i] != q; ++i) {
        if (src[i] == '\\') {
          ++i;
        }
      }
      out += "\"\"";
    } else if (src.compare(i, 8, "#include") == 0) {
      while (i < src.size() && src[i] != '\n') {
        ++i;
      }
      out += '\n';
    } else {
      out += src[i];
    }
  }
  return out;
}

int count_divisions(const std::string& code) {
  int n = 0;
  for (std::size_t i = 0; i < code.size(); ++i) {
    if (code[i] == '/' && (i + 1 >= code.size() || code[i + 1] != '=')) {
      ++n;
    }
  }
  for (const char* call : {"fix16_sdiv(", "q16::div(", "ratio_q16(", "q16::ratio("}) {
    for (std::size_t p = code.find(call); p != std::string::npos; p = code.find(call, p + 1)) {
      ++n;
    }
  }
  return n;
}

#endif  // CR10_TEST_NO_GAIN_CLAMP

}  // namespace

#ifndef CR10_TEST_NO_GAIN_CLAMP

TEST_CASE("every tick signal stays inside its declared range under adversarial input",
          "[ranges][core]") {
  const std::uint64_t n = ticks_to_run();
  const RunResult r = run_adversarial(n, 20261216u);
  INFO(r.checker.report());
  WARN("ranges: " << n << " ticks, " << r.active_ticks << " ACTIVE (direct " << r.active_per_mode[0]
                  << ", paper " << r.active_per_mode[1] << ", humanized " << r.active_per_mode[2]
                  << ", path " << r.active_per_mode[3] << "), " << r.faults << " faults\n"
                  << r.checker.report());
  CHECK(r.checker.total() == 0U);
  // The run covered what it claims: motion in every mode, faults, re-arms.
  CHECK(r.active_ticks > n / 10);
  for (std::uint64_t m : r.active_per_mode) {
    CHECK(m > n / 100);
  }
  // About one fault per 2000 ticks is scheduled: at least one per 4000, and more than 10 in a
  // full run (the sanitizer and Debug builds run 2e4 ticks).
  CHECK(r.faults > std::min<std::uint64_t>(10U, n / 4000U));
}

TEST_CASE("docs/numerics.md shows the code's range and division tables", "[ranges][docs]") {
  const std::string doc_path = std::string(CR10_SOURCE_DIR) + "/docs/numerics.md";
  const std::string table = render_tables();
  const char* begin = "<!-- ranges:begin (generated by test_ranges; CR10_WRITE_NUMERICS=1) -->\n";
  const char* end = "<!-- ranges:end -->";
  std::string doc = cr10::test::slurp(doc_path);
  const std::size_t b = doc.find(begin);
  const std::size_t e = doc.find(end);
  REQUIRE(b != std::string::npos);
  REQUIRE(e != std::string::npos);
  const std::size_t from = b + std::char_traits<char>::length(begin);
  if (const char* w = std::getenv("CR10_WRITE_NUMERICS"); w != nullptr && *w == '1') {
    doc.replace(from, e - from, table);
    std::ofstream(doc_path, std::ios::binary) << doc;
  }
  CHECK(doc.substr(from, e - from) == table);
}

TEST_CASE("every division of the shaping and the tick is in the division table", "[ranges][docs]") {
  for (const char* file :
       {rg::kShapingCpp, rg::kShapingQ16Cpp, rg::kCoreCpp, rg::kPathCpp, rg::kPathImpl,
        rg::kPathQ16Cpp, rg::kQ16Cpp, rg::kQ16Hpp, rg::kPathHpp, rg::kPathQ16Hpp}) {
    const std::string code =
        code_only(cr10::test::slurp(std::string(CR10_SOURCE_DIR) + "/" + file));
    REQUIRE(!code.empty());
    int listed = 0;
    for (const rg::Division& d : rg::kDivisions) {
      if (std::string(d.file) == file) {
        INFO(file << ": " << d.expr);
        CHECK(code.find(d.expr) != std::string::npos);
        listed += d.count;
      }
    }
    INFO(file);
    CHECK(count_divisions(code) == listed);
  }
}

#else

TEST_CASE("without the gain clamp the range check trips", "[ranges][core][no_gain_clamp]") {
  const RunResult r = run_adversarial(std::min<std::uint64_t>(ticks_to_run(), 200000), 20261216u);
  INFO(r.checker.report());
  WARN("no gain clamp:\n" << r.checker.report());
  CHECK(r.checker.violations[static_cast<std::size_t>(Signal::kGain)] > 0U);
}

#endif
