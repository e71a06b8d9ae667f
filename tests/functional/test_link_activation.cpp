// Re-activation of a robot link during a run does not stall the tick: app::LinkActivator runs
// the blocking RobotLink::activate() on a thread of its own while the core keeps its period in
// FAULT, sends no motion, and arms again only after the link reports active and the operator
// releases and presses the deadman.
//
// The run is real time (run_session with the monotonic clock): the slow link's activate() takes
// 2 s *of tick time*, i.e. it returns only once the tick thread has run on for 2 s. Were the
// activation called on the tick thread (the old run loop), no tick would run meanwhile and the
// activation would give up after its wall-clock guard: the ticks counted during it would be 0.
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <thread>

#include "app/link_activator.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"

namespace {

using cr10::hal::DeviceStatus;
using cr10::hal::JointArray;

constexpr std::int64_t kNsPerS = 1'000'000'000;

//! Deadman and stick by time since the first read: held 0-3 s, released 3-3.5 s, pressed
//! 3.5-6 s (the press that asks for the re-activation), released 6-6.5 s, pressed from 6.5 s
//! (the press that re-arms). Stick +x at half deflection whenever the deadman is held.
class TimedJoystick final : public cr10::hal::Joystick {
 public:
  bool init(std::string& e) override {
    e.clear();
    return true;
  }
  DeviceStatus read(std::int64_t now_ns, cr10::hal::JoystickState& out) noexcept override {
    if (t0_ns_ < 0) {
      t0_ns_ = now_ns;
    }
    const double t = static_cast<double>(now_ns - t0_ns_) * 1e-9;
    const bool held = t < 3.0 || (t >= 3.5 && t < 6.0) || t >= 6.5;
    out = cr10::hal::JoystickState{};
    out.buttons = held ? cr10::hal::kButtonDeadman : 0U;
    out.vx = held ? 0.5F : 0.0F;
    out.receive_time_ns = now_ns;
    out.sequence = ++seq_;
    out.connected = true;
    return DeviceStatus::kOk;
  }
  void shutdown() noexcept override {}
  const char* name() const noexcept override { return "timed"; }

 private:
  std::int64_t t0_ns_ = -1;
  std::uint64_t seq_ = 0;
};

//! An ideal servo (measured = last accepted command) whose connection drops at 2 s; its
//! activate() blocks until the tick thread's time has advanced 2 s past the activation's start.
class SlowActivationLink final : public cr10::hal::RobotLink {
 public:
  explicit SlowActivationLink(const JointArray& q0) : q_(q0) {}

  bool init(std::string& e) override {
    e.clear();
    return true;
  }
  bool activate(std::string& e) override {
    if (activations_.fetch_add(1) == 0) {
      active_.store(true);  // the first activation, before the loop: immediate
      return true;
    }
    const std::int64_t start_ns = now_ns_.load();
    const std::uint64_t ticks_before = ticks_.load();
    activation_start_s_.store(static_cast<double>(start_ns - t0_ns_.load()) * 1e-9);
    activating_.store(true);
    const auto guard = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (now_ns_.load() < start_ns + 2 * kNsPerS) {
      if (std::chrono::steady_clock::now() > guard) {
        e = "no tick ran during the activation";
        return false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ticks_during_activation_.store(ticks_.load() - ticks_before);
    activating_.store(false);
    lost_.store(false);
    active_.store(true);
    return true;
  }
  bool activation_blocks() const noexcept override { return true; }

  DeviceStatus read(std::int64_t now_ns, cr10::hal::RobotFeedback& out) noexcept override {
    if (t0_ns_.load() < 0) {
      t0_ns_.store(now_ns);
    }
    now_ns_.store(now_ns);
    ticks_.fetch_add(1);
    if (!dropped_ && now_ns - t0_ns_.load() >= 2 * kNsPerS) {
      dropped_ = true;
      lost_.store(true);
      active_.store(false);
    }
    out = cr10::hal::RobotFeedback{};
    out.q_rad = q_;
    out.receive_time_ns = now_ns;
    out.sequence = ++seq_;
    out.mode = cr10::hal::RobotMode::kEnable;
    if (lost_.load()) {
      out.link_fault = cr10::hal::LinkFault::kLinkLost;
      return DeviceStatus::kDisconnected;
    }
    return DeviceStatus::kOk;
  }
  DeviceStatus write(const cr10::hal::ServoCommand& cmd) noexcept override {
    double step = 0.0;
    for (std::size_t i = 0; i < q_.size(); ++i) {
      step = std::max(step, std::abs(cmd.q_rad[i] - q_[i]));
    }
    if (!active_.load()) {
      // The controlled stop after the drop still commands a deceleration; once the activation
      // runs (the arm long at rest) only a hold may be sent.
      if (activating_.load() && step > 1e-9) {
        ++motion_while_inactive_;
      }
      return DeviceStatus::kNotReady;
    }
    if (activations_.load() > 1 && step > 1e-9) {
      ++moves_after_reactivation_;
    }
    q_ = cmd.q_rad;
    return DeviceStatus::kOk;
  }
  void deactivate() noexcept override { active_.store(false); }
  void shutdown() noexcept override {}
  cr10::hal::LinkFault fault() const noexcept override {
    return lost_.load() ? cr10::hal::LinkFault::kLinkLost : cr10::hal::LinkFault::kNone;
  }
  std::string last_error() const override { return lost_.load() ? "connection dropped" : ""; }
  const char* name() const noexcept override { return "slow-activation"; }

  std::atomic<int> activations_{0};
  std::atomic<std::uint64_t> ticks_during_activation_{0};
  std::atomic<double> activation_start_s_{-1.0};
  std::uint64_t ticks() const { return ticks_.load(); }
  int motion_while_inactive_ = 0;     // tick thread only
  int moves_after_reactivation_ = 0;  // tick thread only

 private:
  JointArray q_;
  std::atomic<std::int64_t> t0_ns_{-1};
  std::atomic<std::int64_t> now_ns_{0};
  std::atomic<std::uint64_t> ticks_{0};
  std::atomic<bool> active_{false};
  std::atomic<bool> lost_{false};
  std::atomic<bool> activating_{false};
  bool dropped_ = false;  // tick thread only
  std::uint64_t seq_ = 0;
};

}  // namespace

TEST_CASE("a 2 s re-activation runs beside the tick; the core stays stopped until it is done",
          "[app][activation]") {
  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  TimedJoystick joy;
  JointArray q0{};
  for (std::size_t i = 0; i < q0.size(); ++i) {
    q0[i] = config.start_q_rad[i];
  }
  SlowActivationLink link(q0);
  std::string e;
  REQUIRE(joy.init(e));
  REQUIRE(link.init(e));

  cr10::app::RunOptions opt;
  opt.realtime = true;
  opt.duration_s = 8.0;
  opt.session_end_s = 8.0;  // scripted input: no start-up release needed
  opt.measure_compute = false;
  const cr10::app::RunSummary s = cr10::app::run_session(config, joy, link, opt);
  REQUIRE(s.error.empty());

  // One re-activation, asked for by the press at 3.5 s (not by the fault at 2 s itself).
  CHECK(link.activations_.load() == 2);
  CHECK(link.activation_start_s_.load() >= 3.5 - 0.05);
  CHECK(link.activation_start_s_.load() < 4.0);
  // The tick ran on during the 2 s activation: at least half the periods (the bound leaves
  // room for a preempted VM; the blocking loop ran none).
  const double periods = 2.0 / config.core.period_s;
  INFO("ticks during the activation: " << link.ticks_during_activation_.load() << " of "
                                       << periods);
  CHECK(static_cast<double>(link.ticks_during_activation_.load()) >= 0.5 * periods);
  // Nothing but a hold reached the link while it was activated; after it, the re-arm moved.
  CHECK(link.motion_while_inactive_ == 0);
  CHECK(link.moves_after_reactivation_ > 0);
  CHECK((s.fault_causes_seen & cr10::firmware::kFaultLink) != 0U);
  CHECK(s.final_state == cr10::firmware::CoreState::kIdle);
  CHECK(s.stop_error.empty());
}

namespace {

//! A link whose activate() fails, counting calls (for the activator's own rules).
class FailingLink final : public cr10::hal::RobotLink {
 public:
  bool init(std::string&) override { return true; }
  bool activate(std::string& e) override {
    calls.fetch_add(1);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    e = "controller refused EnableRobot()";
    return false;
  }
  bool activation_blocks() const noexcept override { return true; }
  DeviceStatus read(std::int64_t, cr10::hal::RobotFeedback&) noexcept override {
    return DeviceStatus::kDisconnected;
  }
  DeviceStatus write(const cr10::hal::ServoCommand&) noexcept override {
    return DeviceStatus::kDisconnected;
  }
  void deactivate() noexcept override {}
  void shutdown() noexcept override {}
  cr10::hal::LinkFault fault() const noexcept override { return cr10::hal::LinkFault::kLinkLost; }
  std::string last_error() const override { return "controller refused EnableRobot()"; }
  const char* name() const noexcept override { return "failing"; }
  std::atomic<int> calls{0};
};

}  // namespace

TEST_CASE("the activator runs one activation per request and reports its result once",
          "[app][activation]") {
  FailingLink link;
  cr10::app::LinkActivator act(link, nullptr);
  CHECK(act.poll() == cr10::app::LinkActivator::Result::kIdle);
  act.request();
  act.request();  // while one runs: the same request
  cr10::app::LinkActivator::Result r = act.poll();
  const auto guard = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (r == cr10::app::LinkActivator::Result::kBusy && std::chrono::steady_clock::now() < guard) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    r = act.poll();
  }
  CHECK(r == cr10::app::LinkActivator::Result::kFailed);
  CHECK(act.last_error() == "controller refused EnableRobot()");
  CHECK(act.poll() == cr10::app::LinkActivator::Result::kIdle);  // reported once
  CHECK(link.calls.load() == 1);
  act.request();  // a new request after the result was taken: a second attempt
  r = act.poll();
  while (r == cr10::app::LinkActivator::Result::kBusy && std::chrono::steady_clock::now() < guard) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    r = act.poll();
  }
  CHECK(r == cr10::app::LinkActivator::Result::kFailed);
  CHECK(link.calls.load() == 2);
}
