// shaping.arithmetic q16 on the whole core (docs/numerics.md): the tick runs ShaperQ16 in stage 3
// (checked against a ShaperQ16 of its own on the same samples), matches the float core on the ten
// study patterns (commanded velocity within the bound derived from the shaper's quantization
// bound; executed beta and TCP path where the joint limiter does not amplify differences), faults
// and stops on a rejected input like the float path, and the configuration key with its
// file:line errors. Also checks that the study-pattern fixture of
// tests/unit/control/test_shaping_q16.cpp is the study's stick input.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/motion_set.hpp"
#include "analysis/run_log.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "control/limits.hpp"
#include "control/path_shaping_q16.hpp"
#include "control/shaping_q16.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "manual_joystick.hpp"
#include "test_files.hpp"

namespace {

using cr10::control::ShapingMode;
using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::ShapingArithmetic;
using cr10::firmware::TickRecord;
namespace hal = cr10::hal;
namespace ctl = cr10::control;
namespace q16 = ctl::q16;

constexpr std::int64_t kPeriodNs = 8'000'000;
constexpr double kPeriodS = 0.008;
// The shaper's documented quantization bound (docs/numerics.md, test_shaping_q16.cpp): each
// output axis of ShaperQ16 within 0.01 units/s of Shaper<double> on every sample.
constexpr double kOutTolUnits = 0.01;
// ... except in the first 0.2 s of a stroke (the stick ramping up from the deadband), where it is
// 0.12 units/s (the estimator's seed is ill-conditioned there in both arithmetics).
constexpr int kStrokeStartTicks = 25;
constexpr double kStartOutTolUnits = 0.12;
// The seed of cr10-study's scripted runs (its --seed default): operator input and plant.
constexpr std::uint64_t kStudySeed = 1;
const std::string kFixture =
    std::string(CR10_SOURCE_DIR) + "/tests/unit/control/data/study_patterns_q16.txt";

hal::JointArray to_array(const ctl::Vec6& v) {
  hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

//! The core on a hand-driven joystick and the simulated CR10, ticked by hand.
struct Rig {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  cr10::test::ManualJoystick joy;
  std::unique_ptr<hal::SimRobotLink> link;
  std::unique_ptr<RecordRing> ring = std::make_unique<RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;

  explicit Rig(ShapingArithmetic arithmetic, ShapingMode mode = ShapingMode::kHumanized) {
    config.core.startup_release_required = false;
    config.core.shaping.mode = mode;
    config.core.shaping_arithmetic = arithmetic;
    hal::Cr10PlantParams p;
    p.seed = 7;
    link = std::make_unique<hal::SimRobotLink>(config.model, p, to_array(config.start_q_rad));
    std::string e;
    REQUIRE(link->init(e));
    REQUIRE(cr10::hal::activate_and_wait(*link, e));
  }
  void start() {
    REQUIRE(config.core.validate() == nullptr);
    core = std::make_unique<ControlCore>(config.model, config.core, joy, *link, *ring, nullptr);
  }
  const TickRecord& tick() {
    now_ns += kPeriodNs;
    core->tick(now_ns, 0);
    TickRecord r;
    while (ring->try_pop(r)) {
    }
    return core->last_record();
  }
};

struct CoreRun {
  cr10::app::RunSummary summary;
  cr10::analysis::RunLog log;
};

//! One study pattern through app::run_session (--link sim, lockstep), as cr10-study runs it.
//! k_pos_scale multiplies the path shaper's position gain (a control run: 1 + 1e-9).
CoreRun run_pattern(const cr10::analysis::MotionSpec& spec, ShapingMode mode,
                    ShapingArithmetic arithmetic, const std::string& log_path,
                    double k_pos_scale = 1.0) {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  config.core.path.k_pos_per_s *= k_pos_scale;
  config.core.shaping.mode = mode;
  config.core.shaping_arithmetic = arithmetic;
  std::string error;
  cr10::app::LinkSource ls;
  REQUIRE(cr10::app::make_link("sim", config, kStudySeed, ls, error));
  cr10::app::JoystickSource js;
  REQUIRE(cr10::app::make_joystick(cr10::analysis::resolve_joystick_spec(spec, CR10_SOURCE_DIR),
                                   config, kStudySeed, ls, js, error));
  cr10::app::RunOptions opt;
  opt.session_end_s = js.session_end_s;
  opt.measure_compute = false;
  opt.log_path = log_path;
  CoreRun r;
  r.summary = cr10::app::run_session(config, *js.joystick, *ls.link, opt);
  js.joystick->shutdown();
  REQUIRE(r.summary.error.empty());
  REQUIRE(cr10::analysis::load_run_log(log_path, r.log, error));
  std::remove(log_path.c_str());
  return r;
}

//! A float and a q16 run of one pattern: both moved (ACTIVE ticks), neither ended in FAULT, the
//! q16 one never faulted numeric, and both have an executed beta.
void check_clean_pair(const CoreRun& f, const CoreRun& q, std::size_t active) {
  CHECK(active > 300);
  CHECK(f.summary.final_state != CoreState::kFault);
  CHECK(q.summary.final_state != CoreState::kFault);
  CHECK((q.summary.fault_causes_seen & cr10::firmware::kFaultNumeric) == 0U);
  REQUIRE(f.summary.beta_ok);
  REQUIRE(q.summary.beta_ok);
}

//! The stick stream of a study pattern as the core samples it in lockstep (one read per 8 ms
//! tick from the first), converted to Q16.16 as the tick converts it, while the source lasts.
std::vector<std::pair<ctl::q16_t, ctl::q16_t>> study_stick_q16(
    const cr10::analysis::MotionSpec& spec) {
  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  std::string error;
  cr10::app::JoystickSource js;
  REQUIRE(cr10::app::make_joystick(cr10::analysis::resolve_joystick_spec(spec, CR10_SOURCE_DIR),
                                   config, kStudySeed, js, error));
  REQUIRE(js.session_end_s > 0.0);
  std::vector<std::pair<ctl::q16_t, ctl::q16_t>> out;
  const auto n = static_cast<std::size_t>(std::llround(js.session_end_s / kPeriodS));
  for (std::size_t k = 0; k < n; ++k) {
    hal::JoystickState s{};
    const std::int64_t now = 1'000'000'000 + static_cast<std::int64_t>(k) * kPeriodNs;
    REQUIRE(js.joystick->read(now, s) == hal::DeviceStatus::kOk);
    out.emplace_back(q16::from_double(static_cast<double>(s.vx)),
                     q16::from_double(static_cast<double>(s.vy)));
  }
  js.joystick->shutdown();
  return out;
}

std::string error_of(const std::string& yaml) {
  try {
    (void)cr10::config::load_teleop_config_text(yaml, "t.yaml", CR10_SOURCE_DIR "/config");
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("arithmetic q16 runs ShaperQ16 in the tick, sample for sample", "[q16_core]") {
  Rig rig(ShapingArithmetic::kQ16);
  rig.start();
  rig.joy.buttons = hal::kButtonDeadman;
  for (int i = 0; i < 30; ++i) {
    (void)rig.tick();
  }
  REQUIRE(rig.core->state() == CoreState::kActive);
  // The same samples into a ShaperQ16 and a Shaper<double> of the test's own, started together
  // with the core's stroke (the first deflected sample after the activation's reset).
  ShapingMode mode = rig.config.core.shaping.mode;
  ctl::ShapingParams<double> p = rig.config.core.shaping;
  p.mode = mode;
  ctl::ShaperQ16 ref_q(p);
  ctl::Shaper<double> ref_d(p);
  const double k_v = rig.config.core.k_v_mps;
  int compared = 0;
  int differs_from_double = 0;
  double max_dv_double = 0.0;
  for (int k = 0; k < 750; ++k) {
    // A circle at 0.4 units/s (0.08 m/s), 3 s per lap: gain <= 2.5 stays under the TCP cap.
    const double th = 2.0 * 3.141592653589793 * kPeriodS * k / 3.0;
    rig.joy.vx = static_cast<float>(-0.4 * std::sin(th));
    rig.joy.vy = static_cast<float>(0.4 * std::cos(th));
    const TickRecord& r = rig.tick();
    REQUIRE(r.state == CoreState::kActive);
    const ctl::ShapingOutputQ16 oq =
        ref_q.step(q16::from_double(static_cast<double>(rig.joy.vx)),
                   q16::from_double(static_cast<double>(rig.joy.vy)), q16::from_double(kPeriodS));
    const ctl::ShapingOutput<double> od =
        ref_d.step(static_cast<double>(rig.joy.vx), static_cast<double>(rig.joy.vy), kPeriodS);
    INFO("tick " << k);
    // Bit for bit: the record carries the Q16 gain and K_v times the Q16 output.
    REQUIRE(r.gain == q16::to_double(oq.gain));
    REQUIRE(r.shape_flags == oq.flags);
    REQUIRE(r.cmd_vx_mps == k_v * q16::to_double(oq.vx));
    REQUIRE(r.cmd_vy_mps == k_v * q16::to_double(oq.vy));
    ++compared;
    differs_from_double += r.gain != od.gain ? 1 : 0;
    max_dv_double = std::max(max_dv_double, std::abs(r.cmd_vx_mps - k_v * od.vx));
  }
  WARN("q16 tick vs Shaper<double>: " << differs_from_double << " of " << compared
                                      << " gains differ, max |dvx| " << max_dv_double << " m/s");
  // Not the double shaper in disguise, yet within the quantization bound of it.
  CHECK(differs_from_double > compared / 2);
  CHECK(max_dv_double <= k_v * kOutTolUnits);
}

TEST_CASE("a shaper-rejected input faults and stops the arm in both arithmetics", "[q16_core]") {
  for (const ShapingArithmetic a : {ShapingArithmetic::kFloat, ShapingArithmetic::kQ16}) {
    INFO(cr10::firmware::to_string(a));
    Rig rig(a);
    // The shaper's own input limit below the core's stick check (1.5), so that stage 3 sees it.
    rig.config.core.shaping.input_limit = 1.0;
    rig.start();
    rig.joy.buttons = hal::kButtonDeadman;
    for (int i = 0; i < 30; ++i) {
      (void)rig.tick();
    }
    REQUIRE(rig.core->state() == CoreState::kActive);
    rig.joy.vx = 0.9F;
    for (int i = 0; i < 100; ++i) {
      (void)rig.tick();
    }
    REQUIRE(rig.core->state() == CoreState::kActive);
    rig.joy.vx = 1.2F;
    const TickRecord& r = rig.tick();
    CHECK(r.state == CoreState::kFault);
    CHECK((r.faults & cr10::firmware::kFaultNumeric) != 0U);
    CHECK((r.shape_flags & ctl::kShapeInputRejected) != 0U);
    CHECK(r.cmd_vx_mps == 0.0);
    CHECK(r.gain == 0.0);
    // Controlled stop from the commanded state, then at rest.
    int ticks = 0;
    while (!rig.core->at_rest() && ticks < 1000) {
      CHECK(rig.tick().state == CoreState::kFault);
      ++ticks;
    }
    CHECK(rig.core->at_rest());
    CHECK(ticks > 1);  // it was moving: a deceleration, not a jump
  }
}

TEST_CASE("arithmetic q16: the mode button cycles through every mode, path included",
          "[q16_core]") {
  for (const ShapingArithmetic a : {ShapingArithmetic::kFloat, ShapingArithmetic::kQ16}) {
    Rig rig(a, ShapingMode::kDirect);
    rig.start();
    std::vector<ShapingMode> seen;
    for (int press = 0; press < 4; ++press) {
      rig.joy.buttons = hal::kButtonModeCycle;
      (void)rig.tick();
      seen.push_back(rig.core->mode());
      rig.joy.buttons = 0;
      (void)rig.tick();
    }
    CHECK(seen == std::vector<ShapingMode>{ShapingMode::kPaper, ShapingMode::kHumanized,
                                           ShapingMode::kPath, ShapingMode::kDirect});
  }
}

TEST_CASE("shaping.arithmetic: float by default, q16 on request, errors with file and line",
          "[q16_core][config]") {
  const cr10::config::TeleopConfig shipped =
      cr10::config::load_teleop_config(CR10_SOURCE_DIR "/config/cr10_teleop.yaml");
  CHECK(shipped.core.shaping_arithmetic == ShapingArithmetic::kFloat);
  CHECK(cr10::config::default_teleop_config().core.shaping_arithmetic == ShapingArithmetic::kFloat);
  const cr10::config::TeleopConfig q = cr10::config::load_teleop_config_text(
      "shaping:\n  mode: paper\n  arithmetic: q16\n", "t.yaml", CR10_SOURCE_DIR "/config");
  CHECK(q.core.shaping_arithmetic == ShapingArithmetic::kQ16);
  CHECK(q.core.shaping.mode == ShapingMode::kPaper);
  const cr10::config::TeleopConfig qp = cr10::config::load_teleop_config_text(
      "shaping:\n  mode: path\n  arithmetic: q16\n", "t.yaml", CR10_SOURCE_DIR "/config");
  CHECK(qp.core.shaping.mode == ShapingMode::kPath);
  CHECK(qp.core.shaping_arithmetic == ShapingArithmetic::kQ16);
  // A path parameter the double law accepts but whose Q16.16 store would not fit (cm/s^3).
  CHECK(error_of("path:\n  jerk_max_mps3: 400\n") == "(no error)");
  CHECK_THAT(error_of("shaping:\n  arithmetic: q16\npath:\n  jerk_max_mps3: 400\n"),
             Catch::Matchers::StartsWith("t.yaml:4: path.jerk_max_mps3:"));
  CHECK_THAT(error_of("shaping:\n  arithmetic: fixed\n"),
             Catch::Matchers::StartsWith("t.yaml:2: shaping.arithmetic:"));
  // Parameters valid for the double shaper whose derived bounds do not fit Q16.16.
  CHECK(error_of("shaping:\n  input_limit: 100\n") == "(no error)");
  CHECK_THAT(error_of("shaping:\n  arithmetic: q16\n  input_limit: 100\n"),
             Catch::Matchers::StartsWith("t.yaml:3: shaping.input_limit:"));
  // The same rules in CoreConfig::validate() (a configuration built in code, a --mode override).
  cr10::firmware::CoreConfig c = shipped.core;
  c.shaping_arithmetic = ShapingArithmetic::kQ16;
  CHECK(c.validate() == nullptr);
  c.shaping.mode = ShapingMode::kPath;
  CHECK(c.validate() == nullptr);
  c.path.jerk_max_mps3 = 400.0;
  CHECK(c.validate() != nullptr);
  c.shaping_arithmetic = ShapingArithmetic::kFloat;
  CHECK(c.validate() == nullptr);
}

TEST_CASE("arithmetic q16 matches float on the whole core for every study pattern",
          "[q16_core][study]") {
  const cr10::config::TeleopConfig defaults = cr10::config::default_teleop_config();
  const double k_v = defaults.core.k_v_mps;
  const double deadband = defaults.core.shaping.deadband;
  // Derived from the shaper's bound: the commanded task velocity (stage 3 and the TCP cap, both
  // 1-Lipschitz) differs by at most K_v * sqrt(2) * 0.01 m/s per tick (0.0028 m/s), 0.034 m/s in
  // a stroke's first 0.2 s; the workspace box brakes by position, so its ticks are left out. If
  // IK and the limiter passed differences on unamplified, the TCP would differ by at most that
  // bound integrated over the time moving.
  const double v_tol = k_v * std::sqrt(2.0) * kOutTolUnits;
  const double v_tol_start = k_v * std::sqrt(2.0) * kStartOutTolUnits;
  // They do so on the steady operators (the study's quick set: Ellipse 1, Infinity 1,
  // Sinusoidal 1). With tremor and pace variation (and the human scribble) the joint limiter
  // runs on its acceleration and jerk limits for most ticks and amplifies any difference: mode
  // direct, where the two arithmetics differ only by the stick's rounding to Q16 (at most
  // 7.6e-6 units/s), ends up to 45 mm apart (Arbitrary 1) with beta 0.0015 apart (Ellipse 3).
  // There the check is on the commanded velocity, with beta within kNoisyBetaTol.
  constexpr double kNoisyBetaTol = 0.025;
  std::vector<ShapingMode> modes = {ShapingMode::kDirect, ShapingMode::kPaper,
                                    ShapingMode::kHumanized};
  if (CR10_SLOW_BUILD != 0) {
    modes = {ShapingMode::kHumanized};
  }
  for (const cr10::analysis::MotionSpec& spec : cr10::analysis::paper_motion_set()) {
    for (const ShapingMode mode : modes) {
      const CoreRun f = run_pattern(spec, mode, ShapingArithmetic::kFloat, "q16_core_float.csv");
      const CoreRun q = run_pattern(spec, mode, ShapingArithmetic::kQ16, "q16_core_q16.csv");
      REQUIRE(f.log.size() == q.log.size());
      double max_dv = 0.0;        // more than kStrokeStartTicks into a stroke
      double max_dv_start = 0.0;  // in the first kStrokeStartTicks of a stroke
      int since_deadband = 0;
      double max_dp = 0.0;
      double max_dp_ratio = 0.0;  // |dp| / the integrated velocity bound at that row
      double moving_s = 0.0;
      std::size_t active = 0;
      for (std::size_t i = 0; i < f.log.size(); ++i) {
        REQUIRE(f.log.active[i] == q.log.active[i]);
        if (f.log.active[i] != 0U) {
          ++active;
          moving_s += kPeriodS;
          const double dv = std::hypot(f.log.cmd_vx_mps[i] - q.log.cmd_vx_mps[i],
                                       f.log.cmd_vy_mps[i] - q.log.cmd_vy_mps[i]);
          const bool centred = std::hypot(f.log.joy_vx[i], f.log.joy_vy[i]) < deadband;
          since_deadband = centred ? 0 : since_deadband + 1;
          const bool box = ((f.log.limit_flags[i] | q.log.limit_flags[i]) &
                            static_cast<std::uint32_t>(ctl::kLimitWorkspace)) != 0U;
          double& worst = since_deadband > kStrokeStartTicks ? max_dv : max_dv_start;
          worst = box ? worst : std::max(worst, dv);
        }
        const double dp =
            std::hypot(f.log.tcp_x_m[i] - q.log.tcp_x_m[i], f.log.tcp_y_m[i] - q.log.tcp_y_m[i]);
        max_dp = std::max(max_dp, dp);
        // At least 1 um: the log's resolution and the sensor noise's rounding.
        max_dp_ratio = std::max(max_dp_ratio, dp / std::max(v_tol * moving_s, 1e-6));
      }
      const double db = q.summary.beta - f.summary.beta;
      INFO(spec.name << " " << ctl::to_string(mode) << ": beta float " << f.summary.beta << " q16 "
                     << q.summary.beta << " (diff " << db << "), max |dv| " << max_dv
                     << " m/s (bound " << v_tol << "; stroke starts " << max_dv_start << ", bound "
                     << v_tol_start << "), max |dp| " << max_dp * 1e3 << " mm (bound "
                     << v_tol * moving_s * 1e3 << " mm over " << moving_s << " s), worst dp/bound "
                     << max_dp_ratio);
      WARN(spec.id << " " << ctl::to_string(mode) << " beta " << f.summary.beta << " / "
                   << q.summary.beta << " diff " << db << " max|dv| " << max_dv << " (start "
                   << max_dv_start << ") m/s max|dp| " << max_dp * 1e3 << " mm, dp/bound "
                   << max_dp_ratio);
      check_clean_pair(f, q, active);
      CHECK(max_dv <= v_tol);
      CHECK(max_dv_start <= v_tol_start);
      if (spec.quick) {
        CHECK(std::abs(db) <= 0.005);
        CHECK(max_dp_ratio <= 1.0);
      } else {
        CHECK(std::abs(db) <= kNoisyBetaTol);
      }
      if (mode != ShapingMode::kDirect) {
        CHECK(max_dv > 0.0);  // the two runs did use different shapers
      }
    }
  }
}

TEST_CASE("arithmetic q16 in mode path matches float on the whole core for every study pattern",
          "[q16_core][study][path]") {
  // The Q16.16 path shaper (control/path_shaping_q16.hpp) in the tick, through app::run_session
  // as cr10-study runs the patterns. The control run shows how well the float law is
  // conditioned: float again with the position gain changed by 1e-9. Since the path is
  // smoothed, 8 of the 10 patterns are well conditioned (beta moves by less than 1e-6; not the
  // scribble, nor Ellipse 3, where the lag bound acts and its guards switch on different ticks);
  // there the executed beta of Q16 is within 0.005 of float on Ellipse 1 (the must-show) and
  // within 0.01 on the others (the quantization moves the reference along the path by up to
  // 2 mm over a session: the lag has no restoring force between its bounds). On the scribble the
  // Q16 beta must lie within 1.5 times the control's difference (at least kNoisyBetaTol). On
  // every pattern: no fault and both runs active on the same ticks (the lag bound on every tick
  // of the Q16 shaper: test_path_shaping_q16).
  constexpr double kNoisyBetaTol = 0.025;
  constexpr double kBetaTol = 0.01;
  std::vector<double> noisy_db;
  double control_max = 0.0;
  std::size_t well_conditioned = 0;
  for (const cr10::analysis::MotionSpec& spec : cr10::analysis::paper_motion_set()) {
    if (CR10_SLOW_BUILD != 0 && !spec.quick) {
      continue;
    }
    const CoreRun f =
        run_pattern(spec, ShapingMode::kPath, ShapingArithmetic::kFloat, "q16_path_float.csv");
    const CoreRun q =
        run_pattern(spec, ShapingMode::kPath, ShapingArithmetic::kQ16, "q16_path_q16.csv");
    // The control: float again, its position gain changed by 1e-9 (relative).
    const CoreRun c = run_pattern(spec, ShapingMode::kPath, ShapingArithmetic::kFloat,
                                  "q16_path_control.csv", 1.0 + 1e-9);
    REQUIRE(f.log.size() == q.log.size());
    double max_dv = 0.0;
    double max_dp = 0.0;
    std::size_t active = 0;
    for (std::size_t i = 0; i < f.log.size(); ++i) {
      REQUIRE(f.log.active[i] == q.log.active[i]);
      active += f.log.active[i] != 0U ? 1U : 0U;
      max_dv = std::max(max_dv, std::hypot(f.log.cmd_vx_mps[i] - q.log.cmd_vx_mps[i],
                                           f.log.cmd_vy_mps[i] - q.log.cmd_vy_mps[i]));
      max_dp = std::max(max_dp, std::hypot(f.log.tcp_x_m[i] - q.log.tcp_x_m[i],
                                           f.log.tcp_y_m[i] - q.log.tcp_y_m[i]));
    }
    const double db = q.summary.beta - f.summary.beta;
    const double db_control = c.summary.beta - f.summary.beta;
    WARN(spec.id << " path beta float " << f.summary.beta << " q16 " << q.summary.beta << " diff "
                 << db << " (float with k_pos*(1+1e-9): " << db_control << "), max |dv| " << max_dv
                 << " m/s, max |dp| " << max_dp * 1e3 << " mm");
    check_clean_pair(f, q, active);
    CHECK(max_dv > 0.0);  // the two runs did use different shapers
    if (spec.quick) {
      CHECK(std::abs(db_control) < 1e-6);  // the steady operators are well conditioned
    }
    if (std::string(spec.id) == "ellipse-1") {
      CHECK(std::abs(db) <= 0.005);
    }
    if (std::abs(db_control) < 1e-6) {
      ++well_conditioned;
      CHECK(std::abs(db) <= kBetaTol);
    } else {
      noisy_db.push_back(db);
      control_max = std::max(control_max, std::abs(db_control));
    }
  }
  const double bound = std::max(kNoisyBetaTol, 1.5 * control_max);
  INFO("noisy patterns: largest beta difference of the control " << control_max << ", bound "
                                                                 << bound);
  for (const double db : noisy_db) {
    CHECK(std::abs(db) <= bound);
  }
  if (CR10_SLOW_BUILD == 0) {
    CHECK(well_conditioned >= 8u);
  }
}

TEST_CASE("the study-pattern fixture of test_shaping_q16 is the study's stick input",
          "[q16_core][fixture]") {
  // Format: "pattern <id> <rows>", then one "<vx> <vy>" line per 8 ms tick in Q16.16 integers.
  std::string text =
      "# The stick input of the ten study patterns (analysis::paper_motion_set(), seed 1) as the\n"
      "# core samples it every 8 ms in lockstep, in Q16.16 (value * 65536). Generated by\n"
      "# CR10_WRITE_Q16_FIXTURE=1 test_q16_core \"[fixture]\"; read by test_shaping_q16.\n";
  for (const cr10::analysis::MotionSpec& spec : cr10::analysis::paper_motion_set()) {
    const auto rows = study_stick_q16(spec);
    text += "pattern " + std::string(spec.id) + " " + std::to_string(rows.size()) + "\n";
    for (const auto& [vx, vy] : rows) {
      text += std::to_string(vx) + " " + std::to_string(vy) + "\n";
    }
  }
  if (std::getenv("CR10_WRITE_Q16_FIXTURE") != nullptr) {
    std::ofstream(kFixture, std::ios::binary) << text;
  }
  INFO("regenerate with CR10_WRITE_Q16_FIXTURE=1 test_q16_core \"[fixture]\"");
  CHECK(cr10::test::slurp(kFixture) == text);
}
