// Functional tests of every fault cause (FaultBit), each provoked alone from ACTIVE motion, and of
// the workspace box in the running loop: the whole core on the host HAL (a hand-driven joystick
// that can freeze, the simulated CR10 behind a link double that can freeze, corrupt or cut its
// feedback), manual clock. For each cause: (a) the tick the bit appears, computed from the
// configuration; (b) the controlled stop that follows, from the commands handed to the link; (c)
// the re-arm rules.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "config/teleop_config.hpp"
#include "control/kinematics.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "manual_joystick.hpp"

namespace {

namespace fw = cr10::firmware;
namespace hal = cr10::hal;
namespace ctl = cr10::control;
using cr10::test::ManualJoystick;
using fw::ControlCore;
using fw::CoreState;
using fw::TickRecord;

hal::JointArray to_array(const ctl::Vec6& v) {
  hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

ctl::Vec6 to_vec(const hal::JointArray& a) {
  ctl::Vec6 v;
  for (int i = 0; i < 6; ++i) {
    v[i] = a[static_cast<std::size_t>(i)];
  }
  return v;
}

double max_abs_diff(const hal::JointArray& a, const hal::JointArray& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < 6; ++i) {
    m = std::max(m, std::abs(a[i] - b[i]));
  }
  return m;
}

double max_abs(const hal::JointArray& a) {
  double m = 0.0;
  for (double v : a) {
    m = std::max(m, std::abs(v));
  }
  return m;
}

//! The hand-driven pad behind a switch: while frozen, read() returns the last sample unchanged
//! (same receive time, same sequence), as a reader thread that stopped publishing would.
class FreezableJoystick final : public hal::Joystick {
 public:
  ManualJoystick pad;   //!< what the operator does (invisible to the core while frozen)
  bool frozen = false;  //!< the samples stop updating
  bool init(std::string& error) override { return pad.init(error); }
  hal::DeviceStatus read(std::int64_t now_ns, hal::JoystickState& out) noexcept override {
    if (!frozen || !have_) {
      status_ = pad.read(now_ns, last_);
      have_ = true;
    }
    out = last_;
    return status_;
  }
  void shutdown() noexcept override {}
  [[nodiscard]] const char* name() const noexcept override { return "freezable"; }

 private:
  hal::JoystickState last_{};
  hal::DeviceStatus status_ = hal::DeviceStatus::kNoData;
  bool have_ = false;
};

//! The simulated CR10 seen through a link the test can spoil. The plant always advances to the
//! tick's time; what reaches the core is its feedback, frozen, corrupted or cut as asked.
class TapLink final : public hal::RobotLink {
 public:
  explicit TapLink(hal::SimRobotLink& sim) : sim_(sim) {}
  bool freeze = false;         //!< the feedback stops updating: the last frame again, kOk
  bool cut = false;            //!< the link is down: read and write report kDisconnected
  bool refuse_writes = false;  //!< writes fail (kFault, no robot flags), feedback is fine
  int corrupt_joint = -1;      //!< >= 0: the measured position of this joint is replaced ...
  double corrupt_q_rad = 0.0;  //!< ... by this value (NaN allowed)
  double qd_bias_radps = 0.0;  //!< added to the measured J1 speed: someone moves the arm
  std::uint64_t accepted = 0;  //!< commands handed on to the simulated robot

  bool init(std::string& error) override { return sim_.init(error); }
  void request_activation() noexcept override {
    refused_ = cut;  // a link that is down cannot be activated
    if (!refused_) {
      sim_.request_activation();
    }
  }
  [[nodiscard]] hal::LinkActivation activation() const noexcept override {
    return refused_ ? hal::LinkActivation::kFailed : sim_.activation();
  }
  hal::DeviceStatus read(std::int64_t now_ns, hal::RobotFeedback& out) noexcept override {
    out.activation = activation();
    hal::RobotFeedback fb = last_;
    const hal::DeviceStatus st = sim_.read(now_ns, fb);
    if (cut) {
      return hal::DeviceStatus::kDisconnected;  // out is not updated
    }
    if (freeze && have_) {
      out = last_;
      out.activation = activation();
      return last_status_;
    }
    if (corrupt_joint >= 0) {
      fb.q_rad[static_cast<std::size_t>(corrupt_joint)] = corrupt_q_rad;
    }
    fb.qd_radps[0] += qd_bias_radps;
    last_ = fb;
    last_status_ = st;
    have_ = true;
    out = fb;
    out.activation = activation();
    return st;
  }
  hal::DeviceStatus write(const hal::ServoCommand& cmd) noexcept override {
    if (cut) {
      return hal::DeviceStatus::kDisconnected;
    }
    if (refuse_writes) {
      return hal::DeviceStatus::kFault;
    }
    const hal::DeviceStatus st = sim_.write(cmd);
    if (st == hal::DeviceStatus::kOk) {
      ++accepted;
    }
    return st;
  }
  void deactivate() noexcept override { sim_.deactivate(); }
  void shutdown() noexcept override { sim_.shutdown(); }
  [[nodiscard]] hal::LinkFault fault() const noexcept override {
    return cut ? hal::LinkFault::kLinkLost : sim_.fault();
  }
  [[nodiscard]] std::string last_error() const override {
    return cut ? std::string("link down") : sim_.last_error();
  }
  [[nodiscard]] const char* name() const noexcept override { return "tap"; }

 private:
  hal::SimRobotLink& sim_;
  hal::RobotFeedback last_{};
  hal::DeviceStatus last_status_ = hal::DeviceStatus::kNoData;
  bool have_ = false;
  bool refused_ = false;
};

//! The core on the freezable pad and the tapped simulated CR10 (the configured plant), ticked by
//! hand. Every record is kept, with the command the link accepted on that tick, if any.
struct Rig {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  FreezableJoystick joy;
  std::unique_ptr<hal::SimRobotLink> sim;
  std::unique_ptr<TapLink> link;
  std::unique_ptr<fw::RecordRing> ring = std::make_unique<fw::RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;
  std::vector<TickRecord> records;
  std::vector<std::optional<hal::JointArray>> sent;  //!< per record: the command accepted

  Rig() { config.core.startup_release_required = false; }  // deadman held from the start
  void build() {
    hal::Cr10PlantParams p;
    p.servo_lag_s = config.sim.servo_lag_s;
    p.servo_variation = config.sim.servo_variation;
    p.q_noise_rad = config.sim.q_noise_rad;
    p.qd_noise_radps = config.sim.qd_noise_radps;
    p.tau_noise_nm = config.sim.tau_noise_nm;
    p.seed = 21;
    sim = std::make_unique<hal::SimRobotLink>(config.model, p, to_array(config.start_q_rad));
    link = std::make_unique<TapLink>(*sim);
    std::string e;
    REQUIRE(link->init(e));
    REQUIRE(cr10::hal::activate_and_wait(*link, e));
    REQUIRE(config.core.validate() == nullptr);
    core = std::make_unique<ControlCore>(config.model, config.core, joy, *link, *ring, nullptr);
  }
  [[nodiscard]] std::int64_t period_ns() const {
    return static_cast<std::int64_t>(std::llround(config.core.period_s * 1e9));
  }
  [[nodiscard]] double period_s() const { return config.core.period_s; }
  const TickRecord& tick() {
    now_ns += period_ns();
    const std::uint64_t accepted_before = link->accepted;
    core->tick(now_ns);
    TickRecord r;
    while (ring->try_pop(r)) {
      records.push_back(r);
      sent.emplace_back();
    }
    REQUIRE(!records.empty());
    REQUIRE(records.back().tick == core->last_record().tick);
    if (link->accepted > accepted_before) {
      sent.back() = records.back().q_cmd_rad;
    }
    return records.back();
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) {
      tick();
    }
  }
  [[nodiscard]] std::size_t next_index() const { return records.size(); }
  void deadman(bool held) {
    joy.pad.buttons = held ? (joy.pad.buttons | hal::kButtonDeadman)
                           : (joy.pad.buttons & ~static_cast<std::uint32_t>(hal::kButtonDeadman));
  }
};

//! Moves the arm with the deadman held, stick (vx, vy), for n ticks: ACTIVE at cruise speed.
void drive(Rig& rig, int n, float vx = 0.8F, float vy = 0.3F) {
  rig.deadman(true);
  rig.joy.pad.vx = vx;
  rig.joy.pad.vy = vy;
  rig.ticks(n);
  REQUIRE(rig.core->state() == CoreState::kActive);
  REQUIRE(rig.core->faults() == 0U);
  REQUIRE(max_abs(rig.records.back().qd_cmd_radps) > 0.05);
}

//! First tick whose age check `now - t_sample > timeout` holds, in ticks after the sample's tick:
//! the core compares integer nanoseconds, timeout truncated as it does.
std::size_t watchdog_ticks(double timeout_s, std::int64_t period_ns) {
  const auto timeout_ns = static_cast<std::int64_t>(timeout_s * 1e9);
  return static_cast<std::size_t>(timeout_ns / period_ns + 1);
}

//! (a) The cause appears exactly at record `expected`: before it (from k0 on) ACTIVE without any
//! fault, at it FAULT with exactly `cause` latched.
void check_detected_at(const Rig& rig, std::size_t k0, std::size_t expected, std::uint32_t cause) {
  REQUIRE(rig.records.size() > expected);
  for (std::size_t k = k0; k < expected; ++k) {
    INFO("record " << k << " (provoked at " << k0 << ", expected at " << expected << ")");
    REQUIRE(rig.records[k].faults == 0U);
    REQUIRE(rig.records[k].state == CoreState::kActive);
  }
  INFO("record " << expected << " faults " << rig.records[expected].faults);
  REQUIRE(rig.records[expected].faults == cause);
  REQUIRE(rig.records[expected].state == CoreState::kFault);
}

//! Runs until the commanded motion is at rest in FAULT, then `hold_ticks` more; returns the index
//! of the first record at rest. At most `max_ticks`.
std::size_t run_to_rest(Rig& rig, int hold_ticks, int max_ticks = 1000) {
  std::size_t k_rest = 0;
  for (int k = 0; k < max_ticks && k_rest == 0; ++k) {
    const TickRecord& r = rig.tick();
    if (rig.core->at_rest()) {
      k_rest = rig.records.size() - 1;
      REQUIRE(r.state == CoreState::kFault);
    }
  }
  REQUIRE(k_rest != 0U);
  rig.ticks(hold_ticks);
  return k_rest;
}

//! Once stopped in FAULT nothing but a hold is sent: each accepted command equals the one before
//! it, or, on a tick that took the hold from the measurement, the measured joints.
void check_holds_only(const Rig& rig, std::size_t from) {
  std::optional<hal::JointArray> prev;
  for (std::size_t k = from; k < rig.records.size(); ++k) {
    const TickRecord& r = rig.records[k];
    INFO("record " << k);
    REQUIRE(r.state == CoreState::kFault);
    REQUIRE(max_abs(r.qd_cmd_radps) == 0.0);
    if (!rig.sent[k]) {
      continue;
    }
    const hal::JointArray& q = *rig.sent[k];
    if ((r.events & fw::kEventHoldReseeded) != 0U) {
      REQUIRE(max_abs_diff(q, r.q_rad) < 1e-12);
    } else if (prev) {
      REQUIRE(max_abs_diff(q, *prev) == 0.0);
    }
    prev = q;
  }
}

//! (b) The controlled stop from record k_det on, from the commanded state: every joint's commanded
//! speed falls monotonically to zero, within the deceleration limit (finite differences of the
//! commands the link accepted, and of the recorded commanded speeds), in bounded time; then holds
//! only. Returns the index of the first record at rest.
std::size_t check_controlled_stop(Rig& rig, std::size_t k_det) {
  const ctl::JointLimits& lim = rig.config.model.limits;
  const double dt = rig.period_s();
  const std::size_t k_rest = run_to_rest(rig, 100);
  REQUIRE(k_det >= 2U);
  // Recorded commanded speeds (every tick, sent or not).
  for (std::size_t k = k_det; k <= k_rest; ++k) {
    INFO("record " << k << " (fault at " << k_det << ")");
    for (std::size_t i = 0; i < 6; ++i) {
      const auto j = static_cast<int>(i);
      const double v0 = rig.records[k - 1].qd_cmd_radps[i];
      const double v1 = rig.records[k].qd_cmd_radps[i];
      REQUIRE(std::abs(v1) <= std::abs(v0) + 1e-12);
      REQUIRE(v1 * v0 >= 0.0);  // never reverses
      REQUIRE(std::abs(v1 - v0) / dt <= lim.qdd_max_radps2[j] * (1.0 + 1e-9) + 1e-12);
    }
  }
  // The commands themselves: velocity and acceleration by finite differences over consecutive
  // accepted commands (none exist while the link is down).
  for (std::size_t k = k_det; k <= k_rest; ++k) {
    if (!rig.sent[k] || !rig.sent[k - 1] || !rig.sent[k - 2]) {
      continue;
    }
    INFO("sent command of record " << k << " (fault at " << k_det << ")");
    for (std::size_t i = 0; i < 6; ++i) {
      const auto j = static_cast<int>(i);
      const double v0 = ((*rig.sent[k - 1])[i] - (*rig.sent[k - 2])[i]) / dt;
      const double v1 = ((*rig.sent[k])[i] - (*rig.sent[k - 1])[i]) / dt;
      REQUIRE(std::abs(v1) <= std::abs(v0) + 1e-9);
      REQUIRE(std::abs(v1 - v0) / dt <= lim.qdd_max_radps2[j] * (1.0 + 1e-6) + 1e-9);
    }
  }
  // Stop time: the slowest joint at its deceleration limit, plus the jerk-limited ramp into and
  // out of that deceleration, plus one tick of rounding.
  double t_decel = 0.0;
  for (int j = 0; j < 6; ++j) {
    t_decel = std::max(t_decel,
                       std::abs(rig.records[k_det - 1].qd_cmd_radps[static_cast<std::size_t>(j)]) /
                           lim.qdd_max_radps2[j]);
  }
  const double t_bound =
      t_decel + 2.0 * lim.qdd_max_radps2.maxCoeff() / lim.qddd_max_radps3.minCoeff() + dt;
  CHECK(static_cast<double>(k_rest - k_det + 1) * dt <= t_bound);
  check_holds_only(rig, k_rest);
  // The arm itself has come to rest (or is held by a cut link's robot).
  CHECK(max_abs(rig.sim->plant().qd_radps()) < fw::kStillSpeed_radps);
  return k_rest;
}

//! (b) for the causes found on the command about to be sent (tracking, command step): the command
//! is refused and replaced by a hold at the measured joints on the detection tick, by design
//! (control_core.cpp, stage 7), then holds only.
void check_hold_at_measurement(Rig& rig, std::size_t k_det) {
  const TickRecord& r = rig.records[k_det];
  REQUIRE((r.events & fw::kEventHoldReseeded) != 0U);
  REQUIRE(rig.sent[k_det]);
  CHECK(max_abs_diff(*rig.sent[k_det], r.q_rad) < 1e-12);
  CHECK(max_abs(r.qd_cmd_radps) == 0.0);
  rig.ticks(150);
  check_holds_only(rig, k_det);
  CHECK(max_abs(rig.sim->plant().qd_radps()) < fw::kStillSpeed_radps);
}

//! What the operator can do while the cause is present.
enum class Pad {
  kLive,    //!< the pad works: a release and press reach the core
  kMasked,  //!< the cause is the pad itself: nothing it does reaches the core
};

//! (c) The re-arm rules, the commanded motion at rest in FAULT with `cause` latched.
//! 1. While the cause is present (if `persists`) a release and press re-arm nothing.
//! 2. Once `clear` removed it, with the deadman still held: nothing moves, FAULT stays.
//! 3. Release and press while someone moves the arm: refused, with the event.
//! 4. Release and press with the arm still: IDLE, faults cleared, then motion again.
void check_rearm(Rig& rig, std::uint32_t cause, bool persists, const std::function<void()>& clear) {
  REQUIRE(rig.core->at_rest());
  const ctl::Vec6 q_hold = rig.core->q_cmd_rad();
  auto no_motion = [&rig](std::size_t from) {
    for (std::size_t k = from; k < rig.records.size(); ++k) {
      INFO("record " << k);
      REQUIRE(rig.records[k].state == CoreState::kFault);
      REQUIRE(max_abs(rig.records[k].qd_cmd_radps) == 0.0);
    }
    check_holds_only(rig, from);
  };
  if (persists) {
    const std::size_t k = rig.next_index();
    rig.deadman(false);
    rig.ticks(3);
    rig.deadman(true);
    rig.ticks(30);
    INFO("release and press while the cause is present");
    CHECK(rig.core->state() == CoreState::kFault);
    CHECK(rig.core->faults() == cause);
    no_motion(k);
  }
  clear();
  {
    const std::size_t k = rig.next_index();
    rig.deadman(true);
    rig.ticks(60);
    INFO("cause cleared, deadman held all along");
    CHECK(rig.core->state() == CoreState::kFault);
    no_motion(k);
    // A hold re-taken from the measurement is the only change of the command.
    CHECK((rig.core->q_cmd_rad() - to_vec(rig.records.back().q_rad)).cwiseAbs().maxCoeff() <
          fw::kRearmHoldTolerance_rad);
    (void)q_hold;
  }
  {
    const std::size_t k = rig.next_index();
    rig.link->qd_bias_radps = 5.0 * fw::kStillSpeed_radps;
    rig.deadman(false);
    rig.ticks(3);
    rig.deadman(true);
    const TickRecord& r = rig.tick();
    INFO("release and press while the arm is moved by hand");
    CHECK((r.events & fw::kEventRearmRefused) != 0U);
    rig.ticks(20);
    CHECK(rig.core->state() == CoreState::kFault);
    no_motion(k);
    rig.link->qd_bias_radps = 0.0;
  }
  rig.deadman(false);
  rig.ticks(3);
  CHECK(rig.core->state() == CoreState::kFault);
  rig.deadman(true);
  rig.tick();
  INFO("release and press, the cause cleared, the arm still");
  REQUIRE(rig.core->state() == CoreState::kIdle);
  CHECK(rig.core->faults() == 0U);
  const ctl::Vec6 q_rearm = rig.core->q_cmd_rad();
  rig.ticks(60);
  CHECK(rig.core->state() == CoreState::kActive);
  CHECK((rig.core->q_cmd_rad() - q_rearm).cwiseAbs().maxCoeff() > 1e-3);
}

//! A release and press during the controlled stop, on a working pad, re-arms nothing.
void press_during_stop(Rig& rig) {
  rig.deadman(false);
  rig.tick();
  rig.deadman(true);
  rig.tick();
  REQUIRE(rig.core->state() == CoreState::kFault);
  REQUIRE_FALSE(rig.core->limiter().stopped());
}

}  // namespace

TEST_CASE("input-stale: a joystick sample older than input_timeout_s stops the arm and faults",
          "[core][safety][faults]") {
  for (const double timeout_s : {0.1, 0.044}) {
    DYNAMIC_SECTION("input_timeout_s " << timeout_s) {
      Rig rig;
      rig.config.core.input_timeout_s = timeout_s;
      rig.build();
      drive(rig, 100);
      const std::size_t k0 = rig.next_index();
      rig.joy.frozen = true;  // the reader stops publishing: every read returns tick k0-1's sample
      rig.ticks(static_cast<int>(watchdog_ticks(timeout_s, rig.period_ns())) + 5);
      const std::size_t expected = k0 - 1 + watchdog_ticks(timeout_s, rig.period_ns());
      check_detected_at(rig, k0, expected, fw::kFaultInputStale);
      check_controlled_stop(rig, expected);
      // The operator's release and press never reach the core while the samples are stale.
      check_rearm(rig, fw::kFaultInputStale, true, [&rig] { rig.joy.frozen = false; });
    }
  }
}

TEST_CASE("joystick-lost: a pad that disconnects mid-motion stops the arm and faults",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const std::size_t k0 = rig.next_index();
  rig.joy.pad.connected = false;
  rig.ticks(3);
  check_detected_at(rig, k0, k0, fw::kFaultJoystickLost);
  check_controlled_stop(rig, k0);
  check_rearm(rig, fw::kFaultJoystickLost, true, [&rig] { rig.joy.pad.connected = true; });
}

TEST_CASE("feedback-stale: robot feedback older than feedback_timeout_s stops the arm and faults",
          "[core][safety][faults]") {
  for (const double timeout_s : {0.05, 0.02}) {
    DYNAMIC_SECTION("feedback_timeout_s " << timeout_s) {
      Rig rig;
      rig.config.core.feedback_timeout_s = timeout_s;
      rig.build();
      drive(rig, 100);
      const std::size_t k0 = rig.next_index();
      rig.link->freeze = true;  // every read returns tick k0-1's frame
      rig.ticks(static_cast<int>(watchdog_ticks(timeout_s, rig.period_ns())) + 5);
      const std::size_t expected = k0 - 1 + watchdog_ticks(timeout_s, rig.period_ns());
      check_detected_at(rig, k0, expected, fw::kFaultFeedbackStale);
      press_during_stop(rig);
      check_controlled_stop(rig, expected);
      check_rearm(rig, fw::kFaultFeedbackStale, true, [&rig] { rig.link->freeze = false; });
    }
  }
}

TEST_CASE("link: a link that drops or refuses a command mid-motion stops the arm and faults",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const std::size_t k0 = rig.next_index();
  SECTION("the link drops") {
    rig.link->cut = true;
    rig.ticks(3);
    check_detected_at(rig, k0, k0, fw::kFaultLink);
    press_during_stop(rig);
    check_controlled_stop(rig, k0);
    // While it is down a press asks for a re-activation, which fails; nothing arms.
    check_rearm(rig, fw::kFaultLink, true, [&rig] { rig.link->cut = false; });
  }
  SECTION("a command is refused") {
    rig.link->refuse_writes = true;
    rig.ticks(3);
    check_detected_at(rig, k0, k0, fw::kFaultLink);
    // Found at the write: that tick's command was made in ACTIVE (and never sent); the stop
    // starts on the next tick.
    press_during_stop(rig);
    check_controlled_stop(rig, k0 + 1);
    check_rearm(rig, fw::kFaultLink, true, [&rig] { rig.link->refuse_writes = false; });
  }
}

TEST_CASE("robot-alarm: a robot alarm or a robot that leaves the enabled state faults",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const std::size_t k0 = rig.next_index();
  SECTION("alarm") {
    rig.sim->inject_alarm_at(rig.now_ns + rig.period_ns());
    rig.ticks(3);
    check_detected_at(rig, k0, k0, fw::kFaultRobot);
    press_during_stop(rig);
    check_controlled_stop(rig, k0);
    check_rearm(rig, fw::kFaultRobot, true, [&rig] { rig.sim->clear_injections(); });
  }
  SECTION("left the enabled state") {
    rig.sim->deactivate();
    rig.ticks(3);
    check_detected_at(rig, k0, k0, fw::kFaultRobot);
    press_during_stop(rig);
    check_controlled_stop(rig, k0);
    // A press while it is disabled asks for the activation (the rig runs it, as the run loop
    // does); that clears the cause but arms nothing by itself.
    check_rearm(rig, fw::kFaultRobot, true, [] {});
  }
}

TEST_CASE("numeric: a NaN stick value stops the arm and faults", "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const std::size_t k0 = rig.next_index();
  rig.joy.pad.vx = std::numeric_limits<float>::quiet_NaN();
  rig.ticks(3);
  check_detected_at(rig, k0, k0, fw::kFaultNumeric);
  check_controlled_stop(rig, k0);
  check_rearm(rig, fw::kFaultNumeric, true, [&rig] { rig.joy.pad.vx = 0.8F; });
}

TEST_CASE("stop-button: the stop button stops the arm and faults, no re-arm while it is held",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const std::size_t k0 = rig.next_index();
  rig.joy.pad.buttons |= hal::kButtonStop;
  rig.ticks(3);
  check_detected_at(rig, k0, k0, fw::kFaultStopButton);
  check_controlled_stop(rig, k0);
  check_rearm(rig, fw::kFaultStopButton, true,
              [&rig] { rig.joy.pad.buttons &= ~static_cast<std::uint32_t>(hal::kButtonStop); });
}

TEST_CASE("tracking: an arm knocked further than tracking_error_max_rad from the command faults",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const double thr = rig.config.core.tracking_error_max_rad;
  // Premise: in motion the arm trails its command by far less than 0.05 rad (servo lag).
  double lag_rad = 0.0;
  for (std::size_t k = 50; k < rig.records.size(); ++k) {
    lag_rad = std::max(lag_rad, max_abs_diff(rig.records[k].q_rad, rig.records[k].q_cmd_rad));
  }
  INFO("tracking error in motion " << lag_rad << " rad");
  REQUIRE(lag_rad < 0.05);
  // A knock 0.05 rad short of the bound on J1 is caught by the servos, not a fault.
  hal::JointArray q = rig.sim->plant().q_rad();
  q[0] += thr - 0.05;
  rig.sim->move_arm_to(q);
  rig.ticks(100);
  REQUIRE(rig.core->faults() == 0U);
  REQUIRE(rig.core->state() == CoreState::kActive);
  // A knock 0.05 rad beyond it is found on the next tick.
  q = rig.sim->plant().q_rad();
  q[0] += thr + 0.05;
  rig.sim->move_arm_to(q);
  const std::size_t k0 = rig.next_index();
  rig.tick();
  check_detected_at(rig, k0, k0, fw::kFaultTracking);
  check_hold_at_measurement(rig, k0);
  // The hold at the measured pose removes the cause at once: nothing to wait for.
  check_rearm(rig, fw::kFaultTracking, false, [] {});
}

TEST_CASE("feedback-range: measured joints beyond the position limits stop the arm and fault",
          "[core][safety][faults]") {
  Rig rig;
  // J1 may turn 0.1 rad from the start pose: driving +y brings it to its limit quickly.
  ctl::JointLimits& lim = rig.config.model.limits;
  lim.q_max_rad[0] = rig.config.start_q_rad[0] + 0.1;
  rig.build();
  const double bound_rad = lim.q_max_rad[0] + rig.config.core.feedback_range_margin_rad;
  drive(rig, 20, 0.2F, 1.0F);
  for (int k = 0; k < 500 && rig.core->q_cmd_rad()[0] < lim.q_max_rad[0] - 0.02; ++k) {
    rig.tick();
  }
  REQUIRE(rig.core->q_cmd_rad()[0] >= lim.q_max_rad[0] - 0.02);
  REQUIRE(rig.core->state() == CoreState::kActive);
  // J1 read 5 mm... 5 mrad inside the margin: not a fault.
  rig.link->corrupt_joint = 0;
  rig.link->corrupt_q_rad = bound_rad - 0.005;
  rig.ticks(10);
  REQUIRE(rig.core->faults() == 0U);
  REQUIRE(rig.core->state() == CoreState::kActive);
  // 5 mrad beyond the margin: a fault on that tick.
  rig.link->corrupt_q_rad = bound_rad + 0.005;
  const std::size_t k0 = rig.next_index();
  rig.ticks(3);
  check_detected_at(rig, k0, k0, fw::kFaultFeedbackRange);
  press_during_stop(rig);
  check_controlled_stop(rig, k0);
  check_rearm(rig, fw::kFaultFeedbackRange, true, [&rig] { rig.link->corrupt_joint = -1; });
}

TEST_CASE("feedback-invalid: a NaN in the measured joints stops the arm and faults",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  const std::size_t k0 = rig.next_index();
  rig.link->corrupt_joint = 2;
  rig.link->corrupt_q_rad = std::numeric_limits<double>::quiet_NaN();
  rig.ticks(3);
  check_detected_at(rig, k0, k0, fw::kFaultFeedbackInvalid);
  press_during_stop(rig);
  check_controlled_stop(rig, k0);
  check_rearm(rig, fw::kFaultFeedbackInvalid, true, [&rig] { rig.link->corrupt_joint = -1; });
}

TEST_CASE("command-step: a command beyond the joint speed limit is refused and faults",
          "[core][safety][faults]") {
  Rig rig;
  rig.build();
  drive(rig, 100);
  // The core checks each command against the model's speed limits, independently of the limiter
  // that made it (its own copy): lowering the model's limit under the running limiter is a limiter
  // that no longer honours the limits.
  ctl::JointLimits& lim = rig.config.model.limits;
  const hal::JointArray qd = rig.records.back().qd_cmd_radps;
  std::size_t j = 0;
  for (std::size_t i = 1; i < 6; ++i) {
    if (std::abs(qd[i]) > std::abs(qd[j])) {
      j = i;
    }
  }
  const auto ji = static_cast<int>(j);
  const double qd_max = lim.qd_max_radps[ji];
  // A limit just above what one tick can reach from the current speed: not a fault.
  lim.qd_max_radps[ji] = std::abs(qd[j]) + 2.0 * lim.qdd_max_radps2[ji] * rig.period_s();
  rig.tick();
  REQUIRE(rig.core->faults() == 0U);
  lim.qd_max_radps[ji] = qd_max;
  rig.ticks(5);
  // Half the current speed: the next command steps too far.
  lim.qd_max_radps[ji] = 0.5 * std::abs(rig.records.back().qd_cmd_radps[j]);
  const std::size_t k0 = rig.next_index();
  rig.tick();
  check_detected_at(rig, k0, k0, fw::kFaultCommandStep);
  check_hold_at_measurement(rig, k0);
  check_rearm(rig, fw::kFaultCommandStep, false,
              [&rig, ji, qd_max] { rig.config.model.limits.qd_max_radps[ji] = qd_max; });
}

TEST_CASE("the workspace box holds in the running loop: 20 s against each face, sliding along it",
          "[core][safety][workspace]") {
  // The configured box (config/cr10_teleop.yaml, workspace). The stick moves the TCP in the base
  // x-y plane only (z is held), so the four side faces are the ones an operator can push against.
  // Each is approached the same way: the start pose turned about J1 so that the TCP starts 0.5 m
  // inside the face, then full stick into the face for 20 s with a sine along it.
  struct Face {
    const char* name;
    int axis;            // 0: x, 1: y
    double sign;         // +1: the max face, -1: the min face
    double j1_turn_rad;  // start pose: J1 turned by this
  };
  const Face faces[] = {
      {"+x", 0, 1.0, 0.0},
      {"-x", 0, -1.0, M_PI},
      {"+y", 1, 1.0, M_PI / 2.0},
      {"-y", 1, -1.0, -M_PI / 2.0},
  };
  for (const Face& f : faces) {
    DYNAMIC_SECTION("face " << f.name) {
      Rig rig;
      rig.config.core.shaping.mode = ctl::ShapingMode::kDirect;  // V_out = V_i: a known speed
      rig.config.start_q_rad[0] += f.j1_turn_rad;
      rig.build();
      const ctl::WorkspaceBox& box = rig.config.core.workspace;
      const double face_m = f.sign > 0.0 ? box.max_m[f.axis] : box.min_m[f.axis];
      const double inset_m = face_m - f.sign * box.margin_m;  // where the commanded TCP stops
      const int tang = 1 - f.axis;
      // Tolerance of the measured TCP beyond the inset plane. The command stops at it; each joint
      // servo is critically damped, its error to a speed input has a positive impulse response
      // integrating to the lag, so the arm trails its command and never overshoots it. What is
      // left: the lag differing by +-servo_variation between joints while the TCP slides at up
      // to the TCP cap, and 6 sigma of position noise on all joints with a 1.3 m lever.
      const double tol_m = rig.config.core.speed_max_mps * rig.config.sim.servo_lag_s *
                               rig.config.sim.servo_variation +
                           6.0 * rig.config.sim.q_noise_rad * 1.3 * std::sqrt(6.0);
      INFO("face " << f.name << " at " << face_m << " m, inset plane " << inset_m
                   << " m, tolerance " << tol_m << " m");
      const double amp = 0.6;
      const double period_s = 5.0;
      rig.deadman(true);
      double beyond_cmd_m = -1.0;   // largest excursion past the inset plane, commanded TCP
      double beyond_meas_m = -1.0;  // ... measured TCP
      double outside_m = -1.0;      // largest excursion out of the box, measured TCP
      double tang_min_m = 1e9;
      double tang_max_m = -1e9;
      const int n = static_cast<int>(std::lround(20.0 / rig.period_s()));
      for (int k = 0; k < n; ++k) {
        const double t_s = k * rig.period_s();
        const auto along = static_cast<float>(amp * std::sin(2.0 * M_PI * t_s / period_s));
        const auto into = static_cast<float>(f.sign);
        rig.joy.pad.vx = f.axis == 0 ? into : along;
        rig.joy.pad.vy = f.axis == 0 ? along : into;
        const TickRecord& r = rig.tick();
        REQUIRE(r.state == CoreState::kActive);
        const ctl::Vec3 p_meas = ctl::tcp_pose(rig.config.model, to_vec(r.q_rad)).translation();
        const ctl::Vec3 p_cmd = ctl::tcp_pose(rig.config.model, to_vec(r.q_cmd_rad)).translation();
        beyond_cmd_m = std::max(beyond_cmd_m, f.sign * (p_cmd[f.axis] - inset_m));
        beyond_meas_m = std::max(beyond_meas_m, f.sign * (p_meas[f.axis] - inset_m));
        if (t_s > 5.0) {  // at the face (0.5 m at 0.2 m/s takes 2.5 s)
          tang_min_m = std::min(tang_min_m, p_meas[tang]);
          tang_max_m = std::max(tang_max_m, p_meas[tang]);
          REQUIRE(f.sign * (p_meas[f.axis] - inset_m) > -0.01);  // it stays at the face
        }
        // Outside the box on any axis (z is held near the start height).
        for (int a = 0; a < 3; ++a) {
          outside_m =
              std::max(outside_m, std::max(p_meas[a] - box.max_m[a], box.min_m[a] - p_meas[a]));
        }
      }
      INFO("beyond the inset plane: commanded "
           << beyond_cmd_m << " m, measured " << beyond_meas_m << " m; out of the box " << outside_m
           << " m; along the face " << tang_min_m << " .. " << tang_max_m << " m");
      CHECK(beyond_cmd_m <= 1e-4);
      CHECK(beyond_meas_m <= tol_m);
      CHECK(outside_m <= 0.0);  // never out of the box
      // Motion along the face: the sine at k_v gives 2 * k_v * amp * period / (2 pi) peak to peak.
      const double expected_pp_m = 2.0 * rig.config.core.k_v_mps * amp * period_s / (2.0 * M_PI);
      CHECK(tang_max_m - tang_min_m >= 0.9 * expected_pp_m);
      CHECK(tang_max_m - tang_min_m <= 1.1 * expected_pp_m);
    }
  }
}
