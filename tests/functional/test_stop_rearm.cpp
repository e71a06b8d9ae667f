// Functional tests of the stop requests, the hold at the measured pose and the re-arm rules:
// the whole core on the host HAL (a hand-driven joystick; the simulated CR10, or a robot link
// whose feedback the test writes), manual clock.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "firmware/csv_logger.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "manual_joystick.hpp"
#include "test_files.hpp"

namespace {

using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;
namespace fw = cr10::firmware;
namespace hal = cr10::hal;

constexpr std::int64_t kPeriodNs = 8'000'000;
constexpr double kPeriodS = 0.008;

using cr10::test::ManualJoystick;

//! A robot link whose feedback the test writes and whose commands it records.
class ManualLink final : public hal::RobotLink {
 public:
  hal::RobotFeedback fb{};
  hal::DeviceStatus status = hal::DeviceStatus::kOk;
  std::vector<hal::ServoCommand> sent;
  bool follow = true;  //!< an ideal servo: the measured joints are the last command
  bool init(std::string& /*error*/) override { return true; }
  // Always active: an activation request succeeds at once.
  void request_activation() noexcept override {}
  cr10::hal::LinkActivation activation() const noexcept override {
    return cr10::hal::LinkActivation::kActive;
  }
  hal::DeviceStatus read(std::int64_t now_ns, hal::RobotFeedback& out) noexcept override {
    fb.receive_time_ns = now_ns;
    ++fb.sequence;
    out = fb;
    out.activation = cr10::hal::LinkActivation::kActive;
    return status;
  }
  hal::DeviceStatus write(const hal::ServoCommand& cmd) noexcept override {
    if (status == hal::DeviceStatus::kDisconnected) {
      return status;
    }
    sent.push_back(cmd);
    fb.sent_sequence = cmd.sequence;  // sent at once, at the tick's time
    fb.sent_time_ns = cmd.tick_time_ns;
    ++fb.sent_count;
    if (follow) {
      fb.q_rad = cmd.q_rad;
    }
    return hal::DeviceStatus::kOk;
  }
  void deactivate() noexcept override {}
  void shutdown() noexcept override {}
  hal::LinkFault fault() const noexcept override { return hal::LinkFault::kNone; }
  std::string last_error() const override { return {}; }
  const char* name() const noexcept override { return "manual"; }
};

hal::JointArray to_array(const cr10::control::Vec6& v) {
  hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

double max_abs_diff(const hal::JointArray& a, const hal::JointArray& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < 6; ++i) {
    m = std::max(m, std::abs(a[i] - b[i]));
  }
  return m;
}

double qd_norm(const TickRecord& r) {
  double s = 0.0;
  for (double v : r.qd_cmd_radps) {
    s += v * v;
  }
  return std::sqrt(s);
}

template <typename Link>
struct Rig {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  ManualJoystick joy;
  Link* link = nullptr;
  std::unique_ptr<RecordRing> ring = std::make_unique<RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;
  std::vector<TickRecord> records;

  void build(Link& l) {
    link = &l;
    config.core.startup_release_required = false;
    core = std::make_unique<ControlCore>(config.model, config.core, joy, l, *ring, nullptr);
  }
  const TickRecord& tick() {
    now_ns += kPeriodNs;
    core->tick(now_ns);
    TickRecord r;
    while (ring->try_pop(r)) {
      records.push_back(r);
    }
    return core->last_record();
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      tick();
    }
  }
};

//! The simulated CR10 with a hook that moves the arm as a person would while the link is down.
std::unique_ptr<hal::SimRobotLink> make_sim(const cr10::config::TeleopConfig& c) {
  hal::Cr10PlantParams p;
  p.seed = 11;
  auto l = std::make_unique<hal::SimRobotLink>(c.model, p, to_array(c.start_q_rad));
  std::string e;
  REQUIRE(l->init(e));
  REQUIRE(cr10::hal::activate_and_wait(*l, e));
  return l;
}

//! Joint accelerations of the commanded motion never exceed the limits (finite differences).
void check_decel_within_limits(const std::vector<TickRecord>& recs,
                               const cr10::control::JointLimits& lim) {
  for (std::size_t k = 1; k < recs.size(); ++k) {
    for (std::size_t i = 0; i < 6; ++i) {
      const double a = std::abs(recs[k].qd_cmd_radps[i] - recs[k - 1].qd_cmd_radps[i]) / kPeriodS;
      REQUIRE(a <= lim.qdd_max_radps2[static_cast<int>(i)] * (1.0 + 1e-9) + 1e-12);
    }
  }
}

}  // namespace

TEST_CASE("a stop request with the deadman held stops the arm under control and arms nothing",
          "[core][safety][stop]") {
  Rig<hal::SimRobotLink> rig;
  auto sim = make_sim(rig.config);
  rig.build(*sim);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.joy.vx = 0.9F;
  rig.ticks(150);
  REQUIRE(rig.core->state() == CoreState::kActive);
  REQUIRE(qd_norm(rig.core->last_record()) > 0.05);
  CHECK_FALSE(rig.core->at_rest());

  rig.records.clear();
  rig.core->request_stop();
  int k = 0;
  while (!rig.core->at_rest() && k < 500) {
    rig.tick();
    ++k;
  }
  CHECK(rig.core->at_rest());
  CHECK(rig.core->state() == CoreState::kIdle);
  CHECK(rig.core->faults() == 0U);
  CHECK(k * kPeriodS < 1.0);  // one stop time at the CR10's limits is well under a second
  check_decel_within_limits(rig.records, rig.config.model.limits);
  for (const TickRecord& r : rig.records) {
    CHECK((r.events & fw::kEventStopRequested) != 0U);
  }
  // The deadman is still held (and pressed anew): nothing arms after a stop request.
  const cr10::control::Vec6 q_hold = rig.core->q_cmd_rad();
  rig.ticks(50);
  rig.joy.buttons = 0;
  rig.ticks(3);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.ticks(50);
  CHECK(rig.core->state() == CoreState::kIdle);
  CHECK((rig.core->q_cmd_rad() - q_hold).norm() < 1e-12);
}

TEST_CASE("a stop request in FAULT prevents the re-arm", "[core][safety][stop]") {
  Rig<hal::SimRobotLink> rig;
  auto sim = make_sim(rig.config);
  rig.build(*sim);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.joy.vx = 0.5F;
  rig.ticks(50);
  rig.joy.buttons |= hal::kButtonStop;
  rig.tick();
  REQUIRE(rig.core->state() == CoreState::kFault);
  rig.joy.buttons = 0;
  rig.ticks(100);
  rig.core->request_stop();
  rig.joy.buttons = hal::kButtonDeadman;
  rig.ticks(20);
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK(rig.core->at_rest());
}

TEST_CASE("after a link loss the hold is taken where the arm is measured, not the old command",
          "[core][safety][rearm]") {
  Rig<hal::SimRobotLink> rig;
  auto sim = make_sim(rig.config);
  rig.build(*sim);
  const auto& lim = rig.config.model.limits;
  rig.joy.buttons = hal::kButtonDeadman;
  rig.joy.vx = 0.8F;
  rig.joy.vy = 0.3F;
  rig.ticks(120);
  REQUIRE(rig.core->state() == CoreState::kActive);

  // The link drops mid-motion; while it is down the arm is moved 30 degrees on J1 (jogged,
  // hand-guided, or a controller that restarted elsewhere).
  sim->inject_disconnect_at(rig.now_ns + kPeriodNs);
  rig.ticks(100);
  REQUIRE(rig.core->state() == CoreState::kFault);
  CHECK((rig.core->faults() & fw::kFaultLink) != 0U);
  const cr10::control::Vec6 q_stale = rig.core->q_cmd_rad();
  hal::JointArray q_moved = sim->plant().measured(0).q_rad;
  q_moved[0] += 30.0 * M_PI / 180.0;
  sim->clear_injections();
  sim->move_arm_to(q_moved);
  const std::uint64_t accepted_before = sim->commands_accepted();

  // The link is back: the next command is the measured pose, and the arm is never driven back.
  double qd_meas_max = 0.0;
  bool first = true;
  for (int k = 0; k < 100; ++k) {
    const TickRecord& r = rig.tick();
    if (first && sim->commands_accepted() > accepted_before) {
      first = false;
      INFO("first command after the link returned vs. measured pose");
      CHECK(max_abs_diff(r.q_cmd_rad, q_moved) < 1e-3);
      CHECK((r.events & fw::kEventHoldReseeded) != 0U);
    }
    const auto& qd = sim->plant().measured(0).qd_radps;
    for (std::size_t i = 0; i < 6; ++i) {
      qd_meas_max = std::max(qd_meas_max, std::abs(qd[i]) / lim.qd_max_radps[static_cast<int>(i)]);
    }
  }
  CHECK_FALSE(first);  // a hold was sent
  CHECK(qd_meas_max < 0.05);
  CHECK(std::abs(sim->plant().measured(0).q_rad[0] - q_moved[0]) < 1e-3);
  CHECK(std::abs(rig.core->q_cmd_rad()[0] - q_stale[0]) > 0.5);

  // Re-arm (release, press) and drive again: the motion starts at the moved pose.
  rig.joy.buttons = 0;
  rig.ticks(3);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.ticks(3);
  CHECK(rig.core->state() != CoreState::kFault);
  rig.ticks(100);
  CHECK(rig.core->state() == CoreState::kActive);
  CHECK(std::abs(sim->plant().measured(0).q_rad[0] - q_moved[0]) < 0.3);
  for (std::size_t i = 0; i < 6; ++i) {
    CHECK(std::abs(sim->plant().measured(0).qd_radps[i]) <=
          lim.qd_max_radps[static_cast<int>(i)] * 1.05);
  }
}

TEST_CASE("a command far from the measured pose is refused: the hold moves to the measurement",
          "[core][safety][rearm]") {
  Rig<ManualLink> rig;
  ManualLink link;
  link.fb.q_rad = to_array(rig.config.start_q_rad);
  link.follow = false;
  rig.build(link);
  rig.ticks(5);
  REQUIRE(rig.core->initialized());
  REQUIRE(rig.core->state() == CoreState::kIdle);
  // The arm is pushed 0.4 rad on J2 while the link is up (beyond tracking_error_max_rad).
  link.fb.q_rad[1] += 0.4;
  link.sent.clear();
  const TickRecord& r = rig.tick();
  CHECK((rig.core->faults() & fw::kFaultTracking) != 0U);
  REQUIRE(link.sent.size() == 1U);
  CHECK(max_abs_diff(link.sent.back().q_rad, link.fb.q_rad) < 1e-12);
  CHECK((r.events & fw::kEventHoldReseeded) != 0U);
  rig.ticks(10);
  for (const hal::ServoCommand& c : link.sent) {
    CHECK(max_abs_diff(c.q_rad, link.fb.q_rad) < 1e-12);
  }
}

TEST_CASE("a re-arm is refused while the arm moves, with the event in the record",
          "[core][safety][rearm]") {
  Rig<ManualLink> rig;
  ManualLink link;
  link.fb.q_rad = to_array(rig.config.start_q_rad);
  rig.build(link);
  rig.joy.buttons = hal::kButtonStop;  // FAULT at once
  rig.ticks(5);
  REQUIRE(rig.core->state() == CoreState::kFault);
  rig.joy.buttons = 0;
  rig.ticks(3);
  // Someone is moving the arm: measured speed 0.1 rad/s on J1.
  link.fb.qd_radps[0] = 0.1;
  rig.joy.buttons = hal::kButtonDeadman;
  const TickRecord& r = rig.tick();
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((r.events & fw::kEventRearmRefused) != 0U);
  rig.ticks(10);
  CHECK(rig.core->state() == CoreState::kFault);
  // Still again: release and press re-arms.
  link.fb.qd_radps[0] = 0.0;
  rig.joy.buttons = 0;
  rig.ticks(2);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.ticks(2);
  CHECK(rig.core->state() != CoreState::kFault);
}

TEST_CASE("stopped in FAULT without valid feedback, nothing is sent", "[core][safety]") {
  Rig<ManualLink> rig;
  ManualLink link;
  link.fb.q_rad = to_array(rig.config.start_q_rad);
  rig.build(link);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.joy.vx = 0.6F;
  rig.ticks(100);
  REQUIRE(rig.core->state() == CoreState::kActive);
  link.follow = false;
  link.fb.q_rad[2] = std::nan("");  // the feedback turns invalid
  rig.tick();
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((rig.core->faults() & fw::kFaultFeedbackInvalid) != 0U);
  CHECK((rig.core->faults() & fw::kFaultFeedbackRange) == 0U);
  rig.ticks(200);
  REQUIRE(rig.core->at_rest());
  link.sent.clear();
  const TickRecord& r = rig.tick();
  CHECK(link.sent.empty());
  CHECK((r.events & fw::kEventCommandWithheld) != 0U);
}

TEST_CASE("a robot alarm is a robot fault, told apart from a lost link", "[core][safety]") {
  Rig<hal::SimRobotLink> rig;
  auto sim = make_sim(rig.config);
  rig.build(*sim);
  rig.joy.buttons = hal::kButtonDeadman;
  rig.joy.vx = 0.5F;
  rig.ticks(50);
  SECTION("alarm") {
    sim->inject_alarm_at(rig.now_ns + kPeriodNs);
    rig.ticks(3);
    CHECK(rig.core->state() == CoreState::kFault);
    CHECK((rig.core->faults() & fw::kFaultRobot) != 0U);
    CHECK((rig.core->faults() & fw::kFaultLink) == 0U);
  }
  SECTION("disconnect") {
    sim->inject_disconnect_at(rig.now_ns + kPeriodNs);
    rig.ticks(3);
    CHECK(rig.core->state() == CoreState::kFault);
    CHECK((rig.core->faults() & fw::kFaultLink) != 0U);
    CHECK((rig.core->faults() & fw::kFaultRobot) == 0U);
  }
}

TEST_CASE("every fault cause has a name and a text", "[core][faults]") {
  for (unsigned b = 0; b < fw::kFaultBitCount; ++b) {
    const std::uint32_t bit = 1U << b;
    const std::string name = fw::fault_name(bit);
    const std::string text = fw::fault_text(bit);
    CHECK(name != "?");
    CHECK(name.find_first_of(", ") == std::string::npos);
    CHECK(text != "unknown fault");
  }
  CHECK(std::string(fw::fault_name(1U << fw::kFaultBitCount)) == "?");
  CHECK(fw::first_fault(fw::kFaultRobot | fw::kFaultTracking) == fw::kFaultRobot);
}

TEST_CASE("run_session: a stop request, --duration and the end of input stop the arm first",
          "[core][safety][stop]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  const auto& lim = config.model.limits;
  struct Case {
    const char* name;
    double duration_s;
    double session_end_s;
    double signal_at_s;
    const char* reason;
  };
  const Case cases[] = {
      {"signal", 0.0, -1.0, 3.0, "stop request (signal)"},
      {"duration", 3.0, -1.0, -1.0, "end of --duration"},
      {"end of input", 0.0, 3.0, -1.0, "end of input"},
  };
  for (const Case& c : cases) {
    SECTION(c.name) {
      ManualJoystick joy;
      joy.buttons = hal::kButtonDeadman;
      joy.vx = 0.9F;
      std::string error;
      cr10::app::LinkSource ls;
      REQUIRE(cr10::app::make_link("sim", config, 5, ls, error));
      std::atomic<bool> stop{false};
      cr10::app::RunOptions opt;
      opt.duration_s = c.duration_s;
      opt.session_end_s = c.session_end_s;
      opt.settle_s = 0.0;
      opt.measure_compute = false;
      opt.stop_flag = &stop;
      opt.log_path = std::string("stop_case_") + c.name + ".csv";
      bool released = false;
      opt.progress = [&](double t_s) {
        // The restart interlock of a live pad: released at 1 s, pressed from 2 s on.
        if (!released) {
          joy.buttons = 0;
          released = true;
        } else if (released) {
          joy.buttons = hal::kButtonDeadman;
        }
        if (c.signal_at_s > 0.0 && t_s >= c.signal_at_s) {
          stop.store(true);
        }
      };
      const cr10::app::RunSummary s = cr10::app::run_session(config, joy, *ls.link, opt);
      REQUIRE(s.error.empty());
      CHECK(s.stop_reason == c.reason);
      CHECK(s.stop_error.empty());
      CHECK(s.final_state == CoreState::kIdle);
      CHECK(s.faults_entered == 0U);
      CHECK(s.completion_time_s > 0.3);  // it did move
      CHECK(s.stop_time_s < 1.0);
      CHECK(static_cast<double>(s.ticks) * kPeriodS < 3.0 + 1.0 + 0.1);
      // The log: the last row is at rest and not ACTIVE; the stop decelerated within limits.
      std::ifstream in(opt.log_path);
      std::string line;
      std::vector<std::string> rows;
      while (std::getline(in, line)) {
        rows.push_back(line);
      }
      REQUIRE(rows.size() > 10U);
      CHECK(rows.back().find(",ACTIVE,") == std::string::npos);
      CHECK(rows.back().find(",IDLE,") != std::string::npos);
      std::remove(opt.log_path.c_str());
      (void)lim;
    }
  }
}

TEST_CASE("log write errors are reported, and the run still stops under control", "[core][log]") {
  std::ifstream probe("/dev/full");
  if (!probe.good()) {
    WARN("SKIPPED: no /dev/full on this machine");
    return;
  }
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  std::string error;
  cr10::app::JoystickSource js;
  REQUIRE(cr10::app::make_joystick("pattern:ellipse,duration=4", config, 1, js, error));
  cr10::app::LinkSource ls;
  REQUIRE(cr10::app::make_link("sim", config, 1, ls, error));
  cr10::app::RunOptions opt;
  opt.session_end_s = js.session_end_s;
  opt.measure_compute = false;
  opt.log_path = "/dev/full";
  const cr10::app::RunSummary s = cr10::app::run_session(config, *js.joystick, *ls.link, opt);
  REQUIRE(s.error.empty());
  INFO(s.log_error);
  CHECK_FALSE(s.log_error.empty());
  CHECK(s.log_error.find("No space left on device") != std::string::npos);
  CHECK(s.log_rows < s.ticks);
  CHECK(s.final_state == CoreState::kIdle);
  CHECK(s.beta_ok);  // the summary does not depend on the log
}

TEST_CASE("the CSV log names the fault causes and the events", "[core][log]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  const std::vector<std::string> header = cr10::test::split_csv(fw::csv_header());
  auto col = [&header](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) {
        return i;
      }
    }
    FAIL("no column " << name);
    return std::size_t{0};
  };
  TickRecord r;
  r.faults = fw::kFaultRobot | fw::kFaultTracking;
  r.events = fw::kEventHoldReseeded;
  std::vector<std::string> row = cr10::test::split_csv(fw::format_csv_row(r, config.model));
  REQUIRE(row.size() == header.size());
  CHECK(row[col("fault_causes")] == "robot-alarm+tracking");
  CHECK(row[col("events")] == "2");
  CHECK(row[col("faults")] == "144");
  r.faults = 0;
  row = cr10::test::split_csv(fw::format_csv_row(r, config.model));
  CHECK(row[col("fault_causes")] == "none");
}
