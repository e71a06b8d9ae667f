// Functional tests: the control core driving six simulated CiA 402 drives through CanopenLink
// over a socketpair CAN transport, in lockstep on a manual clock; fault cases end in a
// controlled stop and FAULT. One threaded case runs the link's I/O thread in real time.
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <cmath>
#include <memory>
#include <string>
#include <thread>

#include <time.h>

#include "alloc_counter.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_codec/canopen_config.hpp"
#include "hal_host/cia402_drive_sim.hpp"
#include "hal_host/scripted_joystick.hpp"
#include "hal_linux/canopen_link.hpp"
#include "hal_linux/socketcan_transport.hpp"

namespace {

using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;
using cr10::hal::CanopenLink;
using cr10::hal::Cia402DriveSim;
using cr10::hal::LinkFault;
namespace co = cr10::hal::canopen;

constexpr std::int64_t kPeriodNs = 8'000'000;

cr10::hal::JointArray to_array(const cr10::control::Vec6& v) {
  cr10::hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

double qd_norm(const TickRecord& r) {
  double s = 0.0;
  for (double v : r.qd_cmd_radps) {
    s += v * v;
  }
  return std::sqrt(s);
}

cr10::hal::PatternParams ellipse(double duration_s) {
  cr10::hal::PatternParams p;
  p.pattern = cr10::hal::Pattern::kEllipse;
  p.duration_s = duration_s;
  p.period_s = 3.0;
  p.start_delay_s = 0.3;
  p.tremor_rms = 0.005;
  return p;
}

//! A ScriptedJoystick whose deadman reads released for the first 0.1 s: the core's restart
//! interlock arms only on a release followed by a press.
class OperatorJoystick final : public cr10::hal::Joystick {
 public:
  OperatorJoystick(const cr10::hal::PatternParams& p, std::uint64_t seed) : inner_(p, seed) {}
  bool init(std::string& error) override { return inner_.init(error); }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::JoystickState& out) noexcept override {
    if (t0_ns_ < 0) {
      t0_ns_ = now_ns;
    }
    const cr10::hal::DeviceStatus s = inner_.read(now_ns, out);
    if (now_ns - t0_ns_ < 100'000'000) {
      out.buttons &= ~static_cast<std::uint32_t>(cr10::hal::kButtonDeadman);
    }
    return s;
  }
  void shutdown() noexcept override { inner_.shutdown(); }
  const char* name() const noexcept override { return inner_.name(); }

 private:
  cr10::hal::ScriptedJoystick inner_;
  std::int64_t t0_ns_ = -1;
};

//! Core + ScriptedJoystick + CanopenLink (lockstep) + Cia402DriveSim on one socketpair.
struct CanRig {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  co::CanopenConfig bus{};
  std::unique_ptr<OperatorJoystick> joy;
  std::unique_ptr<cr10::hal::SocketpairTransport> drives_end;
  std::unique_ptr<Cia402DriveSim> drives;
  std::unique_ptr<CanopenLink> link;
  std::unique_ptr<RecordRing> ring = std::make_unique<RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;

  explicit CanRig(const cr10::hal::PatternParams& pattern, std::uint64_t seed = 5) {
    bus.tick_period_s = static_cast<double>(kPeriodNs) * 1e-9;
    std::string error;
    auto [master, slave] = cr10::hal::make_socketpair_transports(error);
    REQUIRE(master != nullptr);
    drives_end = std::move(slave);
    cr10::hal::Cr10PlantParams p;
    p.seed = seed;
    drives = std::make_unique<Cia402DriveSim>(config.model, p, bus, *drives_end,
                                              to_array(config.start_q_rad));
    link = std::make_unique<CanopenLink>(bus, std::move(master), CanopenLink::Mode::kLockstep);
    link->set_pump([this] {
      now_ns += kPeriodNs;
      drives->service(now_ns);
      return now_ns;
    });
    REQUIRE(link->init(error));
    const bool ok = cr10::hal::activate_and_wait(*link, error);
    INFO(error);
    REQUIRE(ok);
    joy = std::make_unique<OperatorJoystick>(pattern, seed);
    REQUIRE(joy->init(error));
    core = std::make_unique<ControlCore>(config.model, config.core, *joy, *link, *ring, nullptr);
  }

  //! One tick of the core, then the drives answer; the ring is drained.
  const TickRecord& tick() {
    now_ns += kPeriodNs;
    core->tick(now_ns);
    drives->service(now_ns);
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
  //! Largest |q_plant - q_cmd| over the joints [rad].
  double tracking_error(std::size_t skip_joint = 99) const {
    const auto q = drives->plant().q_rad();
    const auto& c = core->q_cmd_rad();
    double e = 0.0;
    for (std::size_t j = 0; j < 6; ++j) {
      if (j != skip_joint) {
        e = std::max(e, std::abs(q[j] - c[static_cast<int>(j)]));
      }
    }
    return e;
  }
  //! Runs until the commanded motion has stopped (or n ticks); checks the deceleration bound.
  int stop_and_check(int max_ticks) {
    const auto& lim = config.model.limits;
    cr10::hal::JointArray prev = core->last_record().qd_cmd_radps;
    int k = 0;
    for (; k < max_ticks; ++k) {
      const TickRecord& r = tick();
      for (std::size_t i = 0; i < 6; ++i) {
        const double a = std::abs(r.qd_cmd_radps[i] - prev[i]) / 0.008;
        CHECK(a <= lim.qdd_max_radps2[static_cast<int>(i)] * (1.0 + 1e-9) + 1e-12);
      }
      prev = r.qd_cmd_radps;
      if (qd_norm(r) < 1e-9) {
        break;
      }
    }
    return k;
  }
};

}  // namespace

TEST_CASE("the core streams CSP targets to six simulated CiA 402 drives and the arm follows",
          "[canopen][core]") {
  CanRig rig(ellipse(3.0));
  REQUIRE(rig.link->armed());
  for (std::size_t j = 0; j < 6; ++j) {
    CHECK(rig.drives->state(j) == co::State402::kOperationEnabled);
    CHECK(rig.drives->nmt_state(j) == co::NmtState::kOperational);
  }
  const auto q_start = rig.drives->plant().q_rad();
  double max_err = 0.0;
  double max_tau = 0.0;
  double moved = 0.0;
  int active = 0;
  for (int k = 0; k < 450; ++k) {  // 3.6 s
    const TickRecord& r = rig.tick();
    active += r.state == CoreState::kActive ? 1 : 0;
    max_err = std::max(max_err, rig.tracking_error());
    for (std::size_t j = 0; j < 6; ++j) {
      max_tau = std::max(max_tau, std::abs(r.tau_nm[j]));
      moved = std::max(moved, std::abs(r.q_rad[j] - q_start[j]));
    }
    REQUIRE(rig.core->faults() == 0U);
  }
  CHECK(active > 300);
  // The servo lag (30 ms) at the commanded speeds bounds the tracking error.
  CHECK(max_err < 0.02);
  CHECK(moved > 0.01);  // the measured joints left the start pose
  // Torque comes from 0x6077, which only the configured TPDO maps (the factory TPDO does not):
  // the SDO mapping took effect.
  CHECK(max_tau > 1.0);
  const auto st = rig.link->stats();
  CHECK(st.syncs >= 450);
  CHECK(st.feedbacks + 2 >= st.syncs - 10);
  CHECK(st.error_frames == 0);
  CHECK(rig.link->fault() == LinkFault::kNone);
}

TEST_CASE("the arm moves along the commanded path: measured joints equal the drives' positions",
          "[canopen][core]") {
  CanRig rig(ellipse(2.0));
  rig.ticks(200);
  const TickRecord& r = rig.core->last_record();
  const auto q_plant = rig.drives->plant().q_rad();
  double path = 0.0;
  for (std::size_t j = 0; j < 6; ++j) {
    // One count is 0.5 µrad; the feedback is one SYNC old and carries sensor noise.
    CHECK(std::abs(r.q_rad[j] - q_plant[j]) < 0.01);
    path += std::abs(r.q_cmd_rad[j] - rig.config.start_q_rad[static_cast<int>(j)]);
  }
  CHECK(path > 0.01);  // the arm left its start pose
}

TEST_CASE("a master late with its SYNC blames no node, a node silent after a SYNC is a PDO timeout",
          "[canopen][fault]") {
  CanRig rig(ellipse(6.0));
  rig.ticks(50);
  REQUIRE(rig.link->fault() == LinkFault::kNone);
  // The master is late: no write() (hence no SYNC) for 4 PDO timeouts, while read() and the
  // drives (heartbeats) go on. No SYNC went unanswered: no node may be blamed.
  cr10::hal::RobotFeedback fb;
  const auto late_ticks = static_cast<int>(4.0 * rig.bus.pdo_timeout_s / 0.008);
  for (int k = 0; k < late_ticks; ++k) {
    rig.now_ns += kPeriodNs;
    (void)rig.link->read(rig.now_ns, fb);
    rig.drives->service(rig.now_ns);
  }
  INFO(rig.link->last_error());
  CHECK(rig.link->fault() == LinkFault::kNone);
  // The SYNCs resume and the drives answer them: still healthy.
  rig.ticks(20);
  CHECK(rig.link->fault() == LinkFault::kNone);
  // A node that leaves a SYNC unanswered beyond the timeout is caught.
  rig.drives->inject_silence(4, true);
  for (int k = 0; k < 20 && rig.link->fault() == LinkFault::kNone; ++k) {
    rig.tick();
  }
  CHECK(rig.link->fault() == LinkFault::kLinkLost);
  CHECK(rig.link->fault_node() == rig.bus.joints[4].node_id);
}

TEST_CASE("a drive that stops answering: PDO timeout, controlled stop, FAULT", "[canopen][fault]") {
  CanRig rig(ellipse(6.0));
  rig.ticks(190);
  REQUIRE(rig.core->state() == CoreState::kActive);
  REQUIRE(qd_norm(rig.core->last_record()) > 0.01);
  rig.drives->inject_silence(2, true);
  int to_fault = 0;
  while (rig.core->state() != CoreState::kFault && to_fault < 100) {
    rig.tick();
    ++to_fault;
  }
  CHECK(rig.core->state() == CoreState::kFault);
  // Detected by the feedback age or the link's PDO watchdog, both within the timeouts.
  CHECK(to_fault * 0.008 <= rig.bus.pdo_timeout_s + 0.02);
  CHECK((rig.core->faults() & (cr10::firmware::kFaultLink | cr10::firmware::kFaultFeedbackStale)) !=
        0U);
  const int stop_ticks = rig.stop_and_check(400);
  CHECK(stop_ticks < 400);
  rig.ticks(20);
  CHECK(rig.link->fault() == LinkFault::kLinkLost);
  CHECK(rig.link->fault_node() == rig.bus.joints[2].node_id);
  const std::string text = rig.link->last_error();
  INFO(text);
  CHECK(text.find("TPDO timeout") != std::string::npos);
  CHECK(text.find("joint 3)") != std::string::npos);
  // The healthy drives executed the controlled stop: they sit on the commanded stop pose.
  CHECK(rig.tracking_error(2) < 0.01);
  CHECK(rig.core->state() == CoreState::kFault);
}

TEST_CASE("a drive fault (EMCY, statusword Fault): controlled stop, FAULT, reset on re-activate",
          "[canopen][fault]") {
  CanRig rig(ellipse(8.0));
  rig.ticks(190);
  REQUIRE(rig.core->state() == CoreState::kActive);
  rig.drives->inject_drive_fault(1, 0x2310);
  rig.ticks(2);
  CHECK(rig.core->state() == CoreState::kFault);
  // The drive's own fault is the robot's, told apart from a lost bus.
  CHECK((rig.core->faults() & cr10::firmware::kFaultRobot) != 0U);
  CHECK((rig.core->faults() & cr10::firmware::kFaultLink) == 0U);
  CHECK(rig.link->fault() == LinkFault::kDriveFault);
  CHECK(cr10::hal::robot_side(rig.link->fault()));
  CHECK(rig.link->fault_node() == rig.bus.joints[1].node_id);
  CHECK(rig.drives->state(1) == co::State402::kFault);
  CHECK(rig.stop_and_check(400) < 400);
  CHECK(rig.tracking_error(1) < 0.01);

  // Re-activation resets the fault with a rising edge of controlword bit 7.
  std::string error;
  const bool ok = cr10::hal::activate_and_wait(*rig.link, error);
  INFO(error);
  REQUIRE(ok);
  CHECK(rig.drives->fault_resets() == 1U);
  CHECK(rig.drives->state(1) == co::State402::kOperationEnabled);
  CHECK(rig.link->fault() == LinkFault::kNone);
  CHECK(rig.link->last_error().empty());
  cr10::hal::RobotFeedback fb;
  CHECK(rig.link->read(rig.now_ns, fb) == cr10::hal::DeviceStatus::kOk);
  CHECK(fb.fault_flags == 0U);
}

TEST_CASE("a bus-off error frame: link disconnected, controlled stop, FAULT", "[canopen][fault]") {
  CanRig rig(ellipse(6.0));
  rig.ticks(190);
  REQUIRE(rig.core->state() == CoreState::kActive);
  rig.drives->inject_bus_off();
  rig.drives->service(rig.now_ns);
  rig.tick();
  CHECK(rig.core->state() == CoreState::kFault);
  CHECK((rig.core->faults() & cr10::firmware::kFaultLink) != 0U);
  CHECK(rig.link->fault() == LinkFault::kLinkLost);
  CHECK(rig.link->last_error().find("bus off") != std::string::npos);
  cr10::hal::RobotFeedback fb;
  CHECK(rig.link->read(rig.now_ns, fb) == cr10::hal::DeviceStatus::kDisconnected);
  CHECK(fb.link_fault == LinkFault::kLinkLost);
  CHECK(rig.link->stats().error_frames == 1U);
  CHECK(rig.stop_and_check(400) < 400);
}

TEST_CASE("bring-up names the node and the step when a drive does not answer",
          "[canopen][bringup]") {
  CanRig rig(ellipse(1.0));
  rig.link->deactivate();
  CHECK_FALSE(rig.link->armed());
  rig.drives->inject_silence(4, true);
  std::string error;
  CHECK_FALSE(cr10::hal::activate_and_wait(*rig.link, error));
  CHECK(error.find("node 5 (joint 5)") != std::string::npos);
  CHECK(error.find("boot-up") != std::string::npos);
  rig.drives->clear_injections();
  const bool ok = cr10::hal::activate_and_wait(*rig.link, error);
  INFO(error);
  CHECK(ok);
}

TEST_CASE("bring-up fails with the SDO abort when a drive refuses the PDO mapping",
          "[canopen][bringup]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  co::CanopenConfig master_cfg;
  std::string error;
  auto [master, slave] = cr10::hal::make_socketpair_transports(error);
  REQUIRE(master != nullptr);
  // The drives are built for RPDO2 only; the master asks for RPDO1's objects on RPDO3.
  co::CanopenConfig drive_cfg = master_cfg;
  master_cfg.rpdo_number = 3;
  master_cfg.rpdo_cob_base = 0x400;
  Cia402DriveSim drives(config.model, cr10::hal::Cr10PlantParams{}, drive_cfg, *slave,
                        to_array(config.start_q_rad));
  CanopenLink link(master_cfg, std::move(master), CanopenLink::Mode::kLockstep);
  std::int64_t now = 0;
  link.set_pump([&] {
    now += kPeriodNs;
    drives.service(now);
    return now;
  });
  REQUIRE(link.init(error));
  CHECK_FALSE(cr10::hal::activate_and_wait(link, error));
  CHECK(error.find("node 1 (joint 1): SDO download 1402:01 aborted: 0x06020000") !=
        std::string::npos);
}

TEST_CASE("lockstep ticks through CanopenLink allocate nothing", "[canopen][alloc]") {
  CanRig rig(ellipse(4.0));
  rig.ticks(50);
  cr10::test::AllocationScope scope;
  rig.ticks(300);
  CHECK(scope.allocations() == 0U);
  CHECK(rig.core->faults() == 0U);
}

TEST_CASE("threaded CanopenLink: I/O thread brings the drives up and streams in real time",
          "[canopen][threaded]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  co::CanopenConfig bus;
  std::string error;
  auto [master, slave] = cr10::hal::make_socketpair_transports(error);
  REQUIRE(master != nullptr);
  Cia402DriveSim drives(config.model, cr10::hal::Cr10PlantParams{}, bus, *slave,
                        to_array(config.start_q_rad));
  std::atomic<bool> run{true};
  // The drives answer as soon as frames arrive (a poll loop, like a real bus peer). The longest
  // gap between two of its passes is kept: a peer starved by the machine for longer than the
  // PDO timeout is rightly reported silent by the link.
  std::atomic<std::int64_t> peer_gap_ns{0};
  std::thread bus_thread([&] {
    std::int64_t prev = -1;
    while (run.load()) {
      timespec ts{};
      clock_gettime(CLOCK_MONOTONIC, &ts);
      const std::int64_t now = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
      drives.service(now);
      if (prev >= 0 && now - prev > peer_gap_ns.load()) {
        peer_gap_ns.store(now - prev);
      }
      prev = now;
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  CanopenLink link(bus, std::move(master), CanopenLink::Mode::kThreaded);
  REQUIRE(link.init(error));
  const bool ok = cr10::hal::activate_and_wait(link, error);
  INFO(error);
  REQUIRE(ok);
  CHECK(std::string(link.name()) == "can:socketpair:master");
  const auto start = to_array(config.start_q_rad);
  cr10::hal::ServoCommand cmd;
  cmd.q_rad = start;
  std::uint64_t seq = 0;
  cr10::hal::RobotFeedback fb;
  cr10::hal::DeviceStatus last = cr10::hal::DeviceStatus::kNoData;
  int writes_refused = 0;
  for (int k = 0; k < 60; ++k) {  // ~0.5 s: joint 0 ramps by 0.05 rad
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const std::int64_t now = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
    cmd.q_rad[0] = start[0] + 0.05 * std::min(1.0, k / 40.0);
    cmd.tick_time_ns = now;
    cmd.sequence = ++seq;
    writes_refused += link.write(cmd) == cr10::hal::DeviceStatus::kOk ? 0 : 1;
    last = link.read(now, fb);
    std::this_thread::sleep_for(std::chrono::milliseconds(8));
  }
  const double gap_s = static_cast<double>(peer_gap_ns.load()) * 1e-9;
  if (link.fault() == LinkFault::kLinkLost && gap_s > bus.pdo_timeout_s) {
    // The machine starved the simulated drives' thread beyond the PDO timeout: the link's
    // watchdog was right (a starved master blames no node: see the lockstep test above).
    WARN("SKIPPED the streaming checks: the drives' thread was not scheduled for "
         << gap_s * 1e3 << " ms (> pdo_timeout_s " << bus.pdo_timeout_s * 1e3
         << " ms) and the link reported it: " << link.last_error());
  } else {
    INFO("link: " << link.last_error() << "; longest gap of the drives' thread " << gap_s * 1e3
                  << " ms");
    CHECK(writes_refused == 0);
    CHECK(last == cr10::hal::DeviceStatus::kOk);
    CHECK(std::abs(fb.q_rad[0] - (start[0] + 0.05)) < 0.01);
    CHECK(link.stats().syncs > 40);
  }
  link.deactivate();
  CHECK_FALSE(link.armed());
  link.shutdown();
  run.store(false);
  bus_thread.join();
}
