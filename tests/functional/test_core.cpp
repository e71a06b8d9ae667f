// Functional tests: the whole control core on the host HAL (scripted or programmable joystick,
// simulated CR10 in lockstep), manual clock, N simulated ticks.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>

#include "alloc_counter.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/scripted_joystick.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "manual_joystick.hpp"
#include "platform/clock.hpp"
#include "platform/periodic_timer.hpp"
#include "test_files.hpp"

namespace {

using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;

constexpr std::int64_t kPeriodNs = 8'000'000;

using cr10::test::ManualJoystick;

cr10::hal::JointArray to_array(const cr10::control::Vec6& v) {
  cr10::hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

//! The core on a manual joystick and the simulated CR10, ticked by hand.
struct Rig {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  ManualJoystick joy;
  std::unique_ptr<cr10::hal::SimRobotLink> link;
  std::unique_ptr<RecordRing> ring = std::make_unique<RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;

  Rig() {
    config.core.startup_release_required = false;  // a scripted operator, deadman held at start
    build();
  }
  void build() {
    cr10::hal::Cr10PlantParams p;
    p.seed = 7;
    link = std::make_unique<cr10::hal::SimRobotLink>(config.model, p, to_array(config.start_q_rad));
    std::string e;
    REQUIRE(link->init(e));
    REQUIRE(cr10::hal::activate_and_wait(*link, e));
    core = std::make_unique<ControlCore>(config.model, config.core, joy, *link, *ring, nullptr);
  }
  //! One tick; returns its record (the ring is drained so it never fills).
  const TickRecord& tick(std::uint32_t missed = 0) {
    now_ns += kPeriodNs;
    core->tick(now_ns, missed);
    TickRecord r;
    while (ring->try_pop(r)) {
    }
    return core->last_record();
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      tick();
    }
  }
  double cmd_speed_norm() const { return core->last_record().cmd_vx_mps; }
};

double qd_norm(const TickRecord& r) {
  double s = 0.0;
  for (double v : r.qd_cmd_radps) {
    s += v * v;
  }
  return std::sqrt(s);
}

std::string read_file(const std::string& path) {
  return cr10::test::slurp(path);
}

cr10::app::RunSummary run_pattern(const std::string& spec, cr10::control::ShapingMode mode,
                                  std::uint64_t seed, const std::string& log) {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  config.core.shaping.mode = mode;
  std::string error;
  cr10::app::JoystickSource js;
  REQUIRE(cr10::app::make_joystick(spec, config, seed, js, error));
  cr10::app::LinkSource ls;
  REQUIRE(cr10::app::make_link("sim", config, seed, ls, error));
  cr10::app::RunOptions opt;
  opt.session_end_s = js.session_end_s;
  opt.measure_compute = false;
  opt.log_path = log;
  return cr10::app::run_session(config, *js.joystick, *ls.link, opt);
}

}  // namespace

TEST_CASE("two lockstep runs with the same seed write byte-identical logs", "[core][determinism]") {
  const std::string a = "core_determinism_a.csv";
  const std::string b = "core_determinism_b.csv";
  const std::string c = "core_determinism_c.csv";
  const std::string spec = "pattern:figure-eight,tremor=0.01,speed_variation=0.2,duration=6";
  const auto sa = run_pattern(spec, cr10::control::ShapingMode::kHumanized, 42, a);
  const auto sb = run_pattern(spec, cr10::control::ShapingMode::kHumanized, 42, b);
  const auto sc = run_pattern(spec, cr10::control::ShapingMode::kHumanized, 43, c);
  const std::string la = read_file(a);
  REQUIRE(la.size() > 100000);
  CHECK(sa.ticks == sb.ticks);
  CHECK(la == read_file(b));
  CHECK(la != read_file(c));  // the seed matters (operator model and plant noise)
  std::remove(a.c_str());
  std::remove(b.c_str());
  std::remove(c.c_str());
}

TEST_CASE("deadman release stops within the configured deceleration, never beyond it",
          "[core][safety]") {
  Rig rig;
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vx = 0.9F;
  rig.ticks(150);  // 1.2 s: at cruise speed
  REQUIRE(rig.core->state() == CoreState::kActive);
  const double qd0 = qd_norm(rig.core->last_record());
  REQUIRE(qd0 > 0.05);

  rig.joy.buttons = 0;
  const auto& lim = rig.config.model.limits;
  cr10::hal::JointArray prev = rig.core->last_record().qd_cmd_radps;
  int ticks_to_stop = 0;
  for (int k = 0; k < 400 && rig.core->state() != CoreState::kIdle; ++k) {
    const TickRecord& r = rig.tick();
    for (std::size_t i = 0; i < 6; ++i) {
      const double a = std::abs(r.qd_cmd_radps[i] - prev[i]) / 0.008;
      CHECK(a <= lim.qdd_max_radps2[static_cast<int>(i)] * (1.0 + 1e-9) + 1e-12);
    }
    prev = r.qd_cmd_radps;
    ++ticks_to_stop;
  }
  CHECK(rig.core->state() == CoreState::kIdle);
  CHECK(qd_norm(rig.core->last_record()) < 1e-6);
  // Stopping time bounded by the slowest joint at its deceleration limit, plus the jerk ramp.
  double t_max = 0.0;
  for (int i = 0; i < 6; ++i) {
    const double v = std::abs(prev[static_cast<std::size_t>(i)]);
    t_max = std::max(t_max, v / lim.qdd_max_radps2[i]);
  }
  const double t_bound = qd0 / lim.qdd_max_radps2.minCoeff() +
                         2.0 * lim.qdd_max_radps2.maxCoeff() / lim.qddd_max_radps3.minCoeff() +
                         0.05;
  CHECK(ticks_to_stop * 0.008 <= t_bound);
  CHECK(rig.core->faults() == 0U);
}

TEST_CASE("joystick disconnect: controlled stop, FAULT, motion only after re-arm",
          "[core][safety]") {
  Rig rig;
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vy = -0.8F;
  rig.ticks(100);
  REQUIRE(rig.core->state() == CoreState::kActive);
  rig.joy.connected = false;
  rig.tick();
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((rig.core->faults() & cr10::firmware::kFaultJoystickLost) != 0U);
  rig.ticks(200);  // the controlled stop completes
  CHECK(qd_norm(rig.core->last_record()) < 1e-6);

  // The pad comes back with the deadman still held: no motion, still FAULT.
  rig.joy.connected = true;
  const cr10::control::Vec6 q_hold = rig.core->q_cmd_rad();
  rig.ticks(50);
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((rig.core->q_cmd_rad() - q_hold).norm() < 1e-12);

  // Re-arm: release, press.
  rig.joy.buttons = 0;
  rig.ticks(2);
  CHECK(rig.core->state() == CoreState::kFault);
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.tick();
  CHECK(rig.core->state() == CoreState::kIdle);
  CHECK(rig.core->faults() == 0U);
  rig.ticks(60);
  CHECK(rig.core->state() == CoreState::kActive);
  CHECK((rig.core->q_cmd_rad() - q_hold).norm() > 1e-3);  // moving again
}

TEST_CASE("stale robot feedback stops the arm and faults", "[core][safety]") {
  Rig rig;
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vx = -0.7F;
  rig.ticks(80);
  REQUIRE(rig.core->state() == CoreState::kActive);
  rig.link->inject_stale_feedback_from(rig.now_ns + kPeriodNs);
  int k = 0;
  while (rig.core->state() == CoreState::kActive && k < 100) {
    rig.tick();
    ++k;
  }
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((rig.core->faults() & cr10::firmware::kFaultFeedbackStale) != 0U);
  // It took the feedback timeout (plus one tick) to notice.
  CHECK(k * 0.008 <= rig.config.core.feedback_timeout_s + 0.0161);
  rig.ticks(200);
  CHECK(qd_norm(rig.core->last_record()) < 1e-6);
}

TEST_CASE("a robot alarm and the stop button both fault the core", "[core][safety]") {
  Rig rig;
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vx = 0.5F;
  rig.ticks(50);
  SECTION("alarm") {
    rig.link->inject_alarm_at(rig.now_ns + kPeriodNs);
    rig.ticks(2);
    CHECK(rig.core->state() == CoreState::kFault);
    CHECK((rig.core->faults() & (cr10::firmware::kFaultLink | cr10::firmware::kFaultRobot)) != 0U);
  }
  SECTION("stop button") {
    rig.joy.buttons |= cr10::hal::kButtonStop;
    rig.tick();
    CHECK(rig.core->state() == CoreState::kFault);
    CHECK((rig.core->faults() & cr10::firmware::kFaultStopButton) != 0U);
  }
}

TEST_CASE("NaN on the joystick is rejected at the boundary and faults", "[core][safety]") {
  Rig rig;
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vx = 0.5F;
  rig.ticks(50);
  rig.joy.vx = std::nanf("");
  const TickRecord& r = rig.tick();
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((r.faults & cr10::firmware::kFaultNumeric) != 0U);
  for (double q : r.q_cmd_rad) {
    CHECK(std::isfinite(q));
  }
}

TEST_CASE("an overrun is counted and skipped, with no burst of catch-up ticks", "[core][timing]") {
  Rig rig;
  cr10::platform::ManualClock clock(rig.now_ns);
  cr10::platform::PeriodicTimer timer(clock, kPeriodNs);
  timer.start(rig.now_ns + kPeriodNs);
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vx = 0.6F;
  std::int64_t prev_deadline = 0;
  for (int k = 0; k < 200; ++k) {
    if (k == 100) {
      clock.inject_next_wake_delay_ns(5 * kPeriodNs + kPeriodNs / 2);  // a 44 ms stall
    }
    const cr10::platform::TickInfo info = timer.wait_next();
    const bool was_initialized = rig.core->initialized();
    const cr10::control::Vec6 q_before = rig.core->q_cmd_rad();
    rig.core->tick(info.wake_ns, static_cast<std::uint32_t>(info.missed));
    TickRecord r;
    while (rig.ring->try_pop(r)) {
    }
    if (prev_deadline != 0) {
      CHECK(info.deadline_ns - prev_deadline ==
            static_cast<std::int64_t>(info.missed + 1) * kPeriodNs);
    }
    prev_deadline = info.deadline_ns;
    // The commanded step stays bounded by the speed limit over the guarded dt (4 periods max).
    const double step = (rig.core->q_cmd_rad() - q_before).cwiseAbs().maxCoeff();
    if (was_initialized) {
      CHECK(step <= rig.config.model.limits.qd_max_radps.maxCoeff() * 4 * 0.008 + 1e-12);
    }
  }
  CHECK(timer.overruns() >= 1U);
  CHECK(rig.core->stats().missed_periods == timer.missed_total());
  CHECK(rig.core->stats().missed_periods >= 5U);
  CHECK(rig.core->stats().ticks == 200U);  // 200 wake-ups, 200 ticks: nothing replayed
  CHECK(rig.core->state() == CoreState::kActive);
}

TEST_CASE("position limits are never exceeded while driving into them", "[core][limits]") {
  Rig rig;
  // Tight limits around the start pose, so that a straight stroke reaches them quickly.
  auto& lim = rig.config.model.limits;
  for (int i = 0; i < 6; ++i) {
    lim.q_min_rad[i] = rig.config.start_q_rad[i] - 0.15;
    lim.q_max_rad[i] = rig.config.start_q_rad[i] + 0.15;
  }
  rig.config.core.workspace.min_m = cr10::control::Vec3(-3, -3, -3);
  rig.config.core.workspace.max_m = cr10::control::Vec3(3, 3, 3);
  rig.config.core.tracking_error_max_rad = 0.5;
  rig.build();
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  for (float dir : {1.0F, -1.0F}) {
    rig.joy.vx = dir;
    rig.joy.vy = 0.3F * dir;
    for (int k = 0; k < 800; ++k) {
      const TickRecord& r = rig.tick();
      for (std::size_t i = 0; i < 6; ++i) {
        REQUIRE(r.q_cmd_rad[i] <= lim.q_max_rad[static_cast<int>(i)]);
        REQUIRE(r.q_cmd_rad[i] >= lim.q_min_rad[static_cast<int>(i)]);
      }
    }
  }
  CHECK(rig.core->state() == CoreState::kActive);
}

TEST_CASE("the tick allocates nothing over 1e5 ticks (1e4 in slow builds)", "[core][alloc]") {
  constexpr int kTicks = CR10_SLOW_BUILD ? 10000 : 100000;
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  cr10::hal::PatternParams p;
  p.pattern = cr10::hal::Pattern::kFigureEight;
  p.duration_s = 1000.0;
  p.tremor_rms = 0.01;
  cr10::hal::ScriptedJoystick joy(p, 3);
  std::string e;
  REQUIRE(joy.init(e));
  cr10::hal::Cr10PlantParams pp;
  cr10::hal::SimRobotLink link(config.model, pp, to_array(config.start_q_rad));
  REQUIRE(link.init(e));
  REQUIRE(cr10::hal::activate_and_wait(link, e));
  auto ring = std::make_unique<RecordRing>();
  cr10::platform::ManualClock stage_clock;
  config.core.startup_release_required = false;  // the scripted operator holds the deadman at start
  ControlCore core(config.model, config.core, joy, link, *ring, &stage_clock);
  std::int64_t now = 1'000'000'000;
  core.tick(now);  // first tick initializes from feedback
  std::size_t allocations = 0;
  {
    cr10::test::AllocationScope scope;
    TickRecord r;
    for (int k = 0; k < kTicks; ++k) {
      now += kPeriodNs;
      core.tick(now);
      while (ring->try_pop(r)) {
      }
    }
    allocations = scope.allocations();
  }
  CHECK(core.state() == CoreState::kActive);
  CHECK(core.stats().ticks == kTicks + 1U);
  CHECK(allocations == 0U);
}

TEST_CASE("with the plant in the loop, humanized mode gives beta -1/3 on the ellipse",
          "[core][shaping]") {
  const std::string spec = "pattern:ellipse,duration=16";
  const auto h = run_pattern(spec, cr10::control::ShapingMode::kHumanized, 1, "");
  const auto d = run_pattern(spec, cr10::control::ShapingMode::kDirect, 1, "");
  INFO("humanized beta " << h.beta << " (R2 " << h.beta_r2 << ", N " << h.beta_n << ")");
  INFO("direct beta " << d.beta << " (R2 " << d.beta_r2 << ", N " << d.beta_n << ")");
  REQUIRE(h.beta_ok);
  REQUIRE(d.beta_ok);
  CHECK(h.beta == Approx(-1.0 / 3.0).margin(0.03));
  CHECK(d.beta == Approx(0.0).margin(0.03));
  CHECK(h.final_state == CoreState::kIdle);
  CHECK(h.faults_entered == 0U);
  WARN("executed-path beta: humanized " << h.beta << ", direct " << d.beta << "; completion "
                                        << h.completion_time_s << " s vs " << d.completion_time_s
                                        << " s");
}

TEST_CASE("a deadman held when the core starts moves nothing until released and pressed again",
          "[core][safety][interlock]") {
  Rig rig;
  rig.config.core.startup_release_required = true;
  SECTION("held from the first sample") {
    rig.build();
  }
  SECTION("held while the pad comes up") {
    rig.joy.connected = false;
    rig.build();
    rig.ticks(5);
    rig.joy.connected = true;
  }
  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.joy.vx = 0.8F;
  rig.joy.vy = 0.3F;
  rig.tick();
  const cr10::control::Vec6 q0 = rig.core->q_cmd_rad();
  rig.ticks(150);
  CHECK(rig.core->state() != CoreState::kActive);
  CHECK((rig.core->q_cmd_rad() - q0).norm() < 1e-12);
  CHECK(qd_norm(rig.core->last_record()) == 0.0);

  rig.joy.buttons = 0;
  rig.ticks(2);
  CHECK(rig.core->state() != CoreState::kActive);
  CHECK((rig.core->q_cmd_rad() - q0).norm() < 1e-12);

  rig.joy.buttons = cr10::hal::kButtonDeadman;
  rig.ticks(3);
  CHECK(rig.core->state() == CoreState::kActive);
  rig.ticks(60);
  CHECK((rig.core->q_cmd_rad() - q0).norm() > 1e-3);
}

TEST_CASE("run_session gives a live joystick the restart interlock, a scripted one not",
          "[core][safety][interlock]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  auto run = [&config](double session_end_s) {
    ManualJoystick joy;
    joy.buttons = cr10::hal::kButtonDeadman;
    joy.vx = 0.7F;
    std::string error;
    cr10::app::LinkSource ls;
    REQUIRE(cr10::app::make_link("sim", config, 5, ls, error));
    cr10::app::RunOptions opt;
    opt.duration_s = 2.0;
    opt.session_end_s = session_end_s;
    opt.measure_compute = false;
    return cr10::app::run_session(config, joy, *ls.link, opt);
  };
  const auto live = run(-1.0);
  const auto scripted = run(2.0);
  REQUIRE(live.error.empty());
  REQUIRE(scripted.error.empty());
  INFO("completion time: live " << live.completion_time_s << " s, scripted "
                                << scripted.completion_time_s << " s");
  CHECK(live.completion_time_s == 0.0);
  CHECK(scripted.completion_time_s > 0.5);
  CHECK(live.faults_entered == 0U);
}
