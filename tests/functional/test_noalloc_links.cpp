// The no-allocation proof across the whole data path (docs/performance.md, section 3): the real
// ControlCore on a real robot link with the real CSV logger thread writing a file, counted on
// every thread of the process (alloc_counter's ProcessAllocationScope), while an operator model
// drives the core through every fault path the link allows and re-arms after each.
//  - CanopenLink on the socketpair CAN transport, lockstep: the six simulated CiA 402 drives run
//    in a forked child process (so their own allocations are not in this process), stepped by
//    this process over a pipe at the tick's manual time.
//  - DobotTcpLink (its I/O thread) against cr10-sim as a separate process on loopback.
// The peers' processes are started before the counted span opens; restarting cr10-sim inside it
// uses argv and file actions prepared before.
//
// Allocations made by the re-activations the core requests (the re-arm after a link or robot
// fault: a lifecycle step, like init(), which may allocate by contract) are counted separately
// and reported: those of the link's activation thread (DobotTcpLink; it carries the name
// LinkRuntime::kActivationThreadName), and those inside RobotLink::request_activation() on the
// tick's thread (the lockstep CANopen bring-up, which runs inside the call). Every other
// allocation of the process during the span must be zero.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "firmware/csv_logger.hpp"
#include "hal/link_activation.hpp"
#include "hal_codec/canopen_config.hpp"
#include "hal_host/cia402_drive_sim.hpp"
#include "hal_linux/canopen_link.hpp"
#include "hal_linux/dobot_tcp_link.hpp"
#include "hal_linux/link_runtime.hpp"
#include "hal_linux/socketcan_transport.hpp"
#include "platform/clock.hpp"
#include "platform/periodic_timer.hpp"

extern char** environ;

#ifndef CR10_NOALLOC_LINK_TICKS
#define CR10_NOALLOC_LINK_TICKS 100000
#endif

namespace {

using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;
namespace fw = cr10::firmware;
namespace hal = cr10::hal;
namespace co = cr10::hal::canopen;

std::uint64_t link_ticks() {
  if (const char* env = std::getenv("CR10_NOALLOC_LINK_TICKS"); env != nullptr && *env != '\0') {
    return std::strtoull(env, nullptr, 10);
  }
  return CR10_NOALLOC_LINK_TICKS;
}

hal::JointArray to_array(const cr10::control::Vec6& v) {
  hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

//! A temporary directory, removed with its files at the end.
struct TempDir {
  std::string path;
  TempDir() {
    char tmpl[] = "/tmp/cr10-noalloc-XXXXXX";
    const char* p = ::mkdtemp(tmpl);
    REQUIRE(p != nullptr);
    path = p;
  }
  ~TempDir() { (void)!std::system(("rm -rf '" + path + "'").c_str()); }
};

// ---- The operator: a joystick whose faults the scenario switches on and off. ----

//! Stick on a slow circle, deadman and stop button by the scenario; fault modes: stale samples,
//! a lost device, NaN on the stick.
class ScenarioJoystick final : public hal::Joystick {
 public:
  enum class Mode : std::uint8_t { kNormal, kStale, kLost, kNan };
  Mode mode = Mode::kNormal;
  bool deadman = false;
  bool stop = false;
  bool init(std::string& /*error*/) override { return true; }
  hal::DeviceStatus read(std::int64_t now_ns, hal::JoystickState& out) noexcept override {
    const double t = static_cast<double>(now_ns) * 1e-9;
    out.vx = static_cast<float>(0.4 * std::cos(1.3 * t));
    out.vy = static_cast<float>(0.4 * std::sin(1.3 * t));
    out.buttons = (deadman ? hal::kButtonDeadman : 0U) | (stop ? hal::kButtonStop : 0U);
    out.receive_time_ns = now_ns;
    out.sequence = ++seq_;
    out.connected = true;
    switch (mode) {
      case Mode::kNormal:
        break;
      case Mode::kStale:
        out.receive_time_ns = now_ns - 500'000'000;
        break;
      case Mode::kLost:
        out.connected = false;
        return hal::DeviceStatus::kDisconnected;
      case Mode::kNan:
        out.vx = std::numeric_limits<float>::quiet_NaN();
        break;
    }
    return hal::DeviceStatus::kOk;
  }
  void shutdown() noexcept override {}
  [[nodiscard]] const char* name() const noexcept override { return "scenario"; }

 private:
  std::uint64_t seq_ = 0;
};

//! The real link, with feedback the scenario can spoil on its way to the core: the measured-side
//! faults (tracking, range, NaN) that a healthy peer never produces. Forwards everything else.
class TamperLink final : public hal::RobotLink {
 public:
  enum class Mode : std::uint8_t { kNone, kOffset, kOutOfRange, kNanTorque };
  explicit TamperLink(hal::RobotLink& inner) : inner_(inner) {}
  Mode mode = Mode::kNone;
  int reads_left = 0;  //!< reads still spoiled (kOffset is a glitch of a few reads)

  bool init(std::string& error) override { return inner_.init(error); }
  //! Allocations inside request_activation() on the calling thread (the lockstep bring-up).
  std::uint64_t request_allocations = 0;
  void request_activation() noexcept override {
    const cr10::test::AllocationScope own;
    inner_.request_activation();
    request_allocations += own.allocations();
  }
  [[nodiscard]] hal::LinkActivation activation() const noexcept override {
    return inner_.activation();
  }
  hal::DeviceStatus read(std::int64_t now_ns, hal::RobotFeedback& out) noexcept override {
    const hal::DeviceStatus s = inner_.read(now_ns, out);
    if (mode == Mode::kNone || reads_left <= 0) {
      return s;
    }
    --reads_left;
    switch (mode) {
      case Mode::kNone:
        break;
      case Mode::kOffset:
        out.q_rad[0] += 0.3;  // beyond tracking_error_max_rad (0.2), inside the limits
        break;
      case Mode::kOutOfRange:
        out.q_rad[2] = 3.5;  // joint 3 is limited to about ±2.86 rad
        break;
      case Mode::kNanTorque:
        out.tau_nm[1] = std::numeric_limits<double>::quiet_NaN();
        break;
    }
    return s;
  }
  hal::DeviceStatus write(const hal::ServoCommand& cmd) noexcept override {
    return inner_.write(cmd);
  }
  void deactivate() noexcept override { inner_.deactivate(); }
  void shutdown() noexcept override { inner_.shutdown(); }
  [[nodiscard]] hal::LinkFault fault() const noexcept override { return inner_.fault(); }
  [[nodiscard]] std::string last_error() const override { return inner_.last_error(); }
  [[nodiscard]] const char* name() const noexcept override { return inner_.name(); }

 private:
  hal::RobotLink& inner_;
};

//! The faults a link backend adds to the scenario (peer faults). start()/stop() run on the tick's
//! thread inside the counted span: they must not allocate.
class PeerFaults {
 public:
  virtual ~PeerFaults() = default;
  [[nodiscard]] virtual int count() const = 0;
  [[nodiscard]] virtual const char* name(int k) const = 0;
  virtual void start(int k) = 0;
  virtual void stop(int k) = 0;
};

//! Tick-level numbers of the scenario. Plain counters: updating them allocates nothing.
struct ScenarioStats {
  std::uint32_t causes_seen = 0;  //!< union of the core's fault masks
  std::uint64_t injections = 0;   //!< faults injected
  std::uint64_t detected = 0;     //!< injections that brought the core to FAULT
  std::uint64_t missed = 0;       //!< injections the core did not fault on in time
  std::uint64_t rearms = 0;       //!< FAULT -> IDLE transitions
  std::uint64_t activations = 0;  //!< activations the core requested (re-arm after a fault)
  std::uint64_t activation_failures = 0;
  std::uint64_t activate_allocations = 0;  //!< by those activations (counted apart)
  std::uint64_t active_ticks = 0;
  std::uint64_t fault_ticks = 0;
  std::array<std::uint64_t, 16> per_injection{};  //!< detected, by injection index
};

//! The operator's programme: move, inject fault k (the core's own list, then the peer's), wait
//! for FAULT, clear the fault, release, wait until at rest, re-arm (when the link is down the
//! press makes the core request an activation: hold the deadman until the link reports its
//! result, then release and press again), move again; cycling through every fault.
class Scenario {
 public:
  static constexpr int kCoreFaults = 7;  // stop, stale input, lost, NaN, tracking, range, NaN fb

  Scenario(ControlCore& core, ScenarioJoystick& joy, TamperLink& tamper, hal::RobotLink& link,
           PeerFaults& peer, int move_ticks, int timeout_ticks, int peer_min_ticks)
      : core_(core),
        joy_(joy),
        tamper_(tamper),
        link_(link),
        peer_(peer),
        move_ticks_(move_ticks),
        timeout_ticks_(timeout_ticks),
        peer_min_ticks_(peer_min_ticks) {}

  [[nodiscard]] int injection_count() const { return kCoreFaults + peer_.count(); }
  [[nodiscard]] const char* injection_name(int k) const {
    static const char* const kNames[kCoreFaults] = {
        "stop-button", "input-stale", "joystick-lost",   "numeric (NaN stick)",
        "tracking",    "fb-range",    "fb-invalid (NaN)"};
    return k < kCoreFaults ? kNames[k] : peer_.name(k - kCoreFaults);
  }

  //! Call after every tick.
  void after_tick() {
    const CoreState s = core_.state();
    const std::uint32_t events = core_.last_record().events;
    stats_.activations += (events & fw::kEventActivationRequested) != 0U ? 1U : 0U;
    stats_.activation_failures += (events & fw::kEventActivationFailed) != 0U ? 1U : 0U;
    stats_.causes_seen |= core_.faults();
    stats_.active_ticks += s == CoreState::kActive ? 1U : 0U;
    stats_.fault_ticks += s == CoreState::kFault ? 1U : 0U;
    if (prev_ == CoreState::kFault && s == CoreState::kIdle) {
      ++stats_.rearms;
    }
    prev_ = s;
    ++phase_ticks_;
    switch (phase_) {
      case Phase::kStart:  // released first: the restart interlock needs release then press
        joy_.deadman = false;
        if (phase_ticks_ > 20) {
          go(Phase::kRearm);
        }
        break;
      case Phase::kMove:
        joy_.deadman = true;
        if (s == CoreState::kFault) {
          go(Phase::kSettle);  // a fault nobody injected (e.g. the delayed alarm): clear, re-arm
        } else if (phase_ticks_ >= move_ticks_ && s == CoreState::kActive) {
          begin_injection();
          go(Phase::kInject);
        }
        break;
      case Phase::kInject: {
        const bool faulted = s == CoreState::kFault;
        const bool peer = injection_ >= kCoreFaults;
        if (faulted && !detected_) {
          detected_ = true;
          ++stats_.detected;
          ++stats_.per_injection[static_cast<std::size_t>(injection_)];
        }
        if (injection_ == 0 && phase_ticks_ >= 2) {
          joy_.stop = false;  // a press is an edge
        }
        const bool min_done = !peer || phase_ticks_ >= peer_min_ticks_;
        if ((detected_ && min_done) || phase_ticks_ >= timeout_ticks_) {
          if (!detected_) {
            ++stats_.missed;
          }
          end_injection();
          injection_ = (injection_ + 1) % injection_count();
          go(Phase::kSettle);
        }
        break;
      }
      case Phase::kSettle:
        joy_.deadman = false;
        if (phase_ticks_ >= 30 && core_.at_rest()) {
          go(Phase::kRearm);
        }
        break;
      case Phase::kRearm:
        joy_.deadman = true;
        if (s == CoreState::kIdle || s == CoreState::kActive) {
          go(Phase::kMove);
        } else if (phase_ticks_ >= 5 && !core_.activation_pending()) {
          // Still in FAULT after the press, and no activation runs (or the one the press asked
          // for has reported): release and press again.
          go(Phase::kSettle);
        }
        break;
    }
  }

  [[nodiscard]] const ScenarioStats& stats() const { return stats_; }
  ScenarioStats& mutable_stats() { return stats_; }

 private:
  enum class Phase : std::uint8_t { kStart, kMove, kInject, kSettle, kRearm };
  void go(Phase p) {
    phase_ = p;
    phase_ticks_ = 0;
  }
  void begin_injection() {
    ++stats_.injections;
    detected_ = false;
    switch (injection_) {
      case 0:
        joy_.stop = true;
        break;
      case 1:
        joy_.mode = ScenarioJoystick::Mode::kStale;
        break;
      case 2:
        joy_.mode = ScenarioJoystick::Mode::kLost;
        break;
      case 3:
        joy_.mode = ScenarioJoystick::Mode::kNan;
        break;
      case 4:
        tamper_.mode = TamperLink::Mode::kOffset;
        tamper_.reads_left = 2;
        break;
      case 5:
        tamper_.mode = TamperLink::Mode::kOutOfRange;
        tamper_.reads_left = 1 << 30;
        break;
      case 6:
        tamper_.mode = TamperLink::Mode::kNanTorque;
        tamper_.reads_left = 1 << 30;
        break;
      default:
        peer_.start(injection_ - kCoreFaults);
        break;
    }
  }
  void end_injection() {
    joy_.stop = false;
    joy_.mode = ScenarioJoystick::Mode::kNormal;
    tamper_.mode = TamperLink::Mode::kNone;
    tamper_.reads_left = 0;
    if (injection_ >= kCoreFaults) {
      peer_.stop(injection_ - kCoreFaults);
    }
  }

  ControlCore& core_;
  ScenarioJoystick& joy_;
  TamperLink& tamper_;
  hal::RobotLink& link_;
  PeerFaults& peer_;
  int move_ticks_;
  int timeout_ticks_;
  int peer_min_ticks_;
  Phase phase_ = Phase::kStart;
  int phase_ticks_ = 0;
  int injection_ = 0;
  bool detected_ = false;
  CoreState prev_ = CoreState::kIdle;
  ScenarioStats stats_;
};

//! The fault bits every run must have seen, and their names for the report.
struct Expected {
  std::uint32_t bit;
  const char* name;
};
constexpr Expected kCoreExpected[] = {
    {fw::kFaultStopButton, "stop-button"},
    {fw::kFaultInputStale, "input-stale"},
    {fw::kFaultJoystickLost, "joystick-lost"},
    {fw::kFaultNumeric, "numeric"},
    {fw::kFaultTracking, "tracking"},
    {fw::kFaultFeedbackRange, "feedback-range"},
    {fw::kFaultFeedbackInvalid, "feedback-invalid"},
    {fw::kFaultFeedbackStale, "feedback-stale"},
    {fw::kFaultLink, "link"},
    {fw::kFaultRobot, "robot-alarm"},
};

void report_and_check(const char* what, std::uint64_t ticks, std::uint64_t total,
                      const ScenarioStats& st, const Scenario& sc, std::uint64_t log_rows,
                      std::uint64_t record_drops) {
  std::string seen;
  for (const Expected& e : kCoreExpected) {
    if ((st.causes_seen & e.bit) != 0U) {
      if (!seen.empty()) {
        seen += ' ';
      }
      seen += e.name;
    }
  }
  std::string per;
  for (int k = 0; k < sc.injection_count(); ++k) {
    per += sc.injection_name(k);
    per += '=';  // appended piecewise: GCC 12 warns falsely on operator+ chains
    per += std::to_string(st.per_injection[static_cast<std::size_t>(k)]);
    per += ' ';
  }
  const std::uint64_t data_path = total - st.activate_allocations;
  WARN(what << ": " << ticks << " ticks counted on all threads: " << data_path
            << " allocations on the data path (tick, link I/O, CSV logger), "
            << st.activate_allocations << " inside " << st.activations
            << " activations (re-arm; counted apart); injections " << st.injections << ", detected "
            << st.detected << ", missed " << st.missed << ", re-arms " << st.rearms
            << ", activation failures " << st.activation_failures << "; ACTIVE ticks "
            << st.active_ticks << ", FAULT ticks " << st.fault_ticks << "; causes seen: " << seen
            << "; per injection: " << per << "; log rows " << log_rows << ", ring drops "
            << record_drops);
  CHECK(data_path == 0U);
  for (const Expected& e : kCoreExpected) {
    INFO("fault cause " << e.name);
    CHECK((st.causes_seen & e.bit) != 0U);
  }
  CHECK(st.rearms >= st.injections / 2);
  CHECK(st.active_ticks > ticks / 10);
  CHECK(log_rows > 0U);
}

// ---- CANopen: drives in a child process, stepped over a pipe. ----

//! Commands to the drives' process; each is answered by one byte once done.
struct DriveCommand {
  enum Op : std::uint8_t { kService, kSilence, kUnsilence, kDriveFault, kBusOff, kQuit };
  std::uint8_t op = kService;
  std::uint8_t joint = 0;
  std::uint16_t code = 0;
  std::int64_t now_ns = 0;
};

[[noreturn]] void drives_child(std::unique_ptr<hal::SocketpairTransport> end, int cmd_fd,
                               int ack_fd, const cr10::config::TeleopConfig& config,
                               const co::CanopenConfig& bus) {
  hal::Cr10PlantParams p;
  p.seed = 7;
  hal::Cia402DriveSim drives(config.model, p, bus, *end, to_array(config.start_q_rad));
  DriveCommand c;
  for (;;) {
    const ssize_t n = ::read(cmd_fd, &c, sizeof c);
    if (n != static_cast<ssize_t>(sizeof c) || c.op == DriveCommand::kQuit) {
      break;
    }
    switch (c.op) {
      case DriveCommand::kService:
        drives.service(c.now_ns);
        break;
      case DriveCommand::kSilence:
        drives.inject_silence(c.joint, true);
        break;
      case DriveCommand::kUnsilence:
        drives.clear_injections();
        break;
      case DriveCommand::kDriveFault:
        drives.inject_drive_fault(c.joint, c.code);
        break;
      case DriveCommand::kBusOff:
        drives.inject_bus_off();
        break;
      default:
        break;
    }
    const char ack = 1;
    if (::write(ack_fd, &ack, 1) != 1) {
      break;
    }
  }
  ::_exit(0);
}

//! This process's side of the drives' process.
class DrivesProcess {
 public:
  pid_t pid = -1;
  int cmd_fd = -1;
  int ack_fd = -1;
  bool send(DriveCommand::Op op, std::int64_t now_ns = 0, std::uint8_t joint = 0,
            std::uint16_t code = 0) noexcept {
    DriveCommand c;
    c.op = op;
    c.joint = joint;
    c.code = code;
    c.now_ns = now_ns;
    if (::write(cmd_fd, &c, sizeof c) != static_cast<ssize_t>(sizeof c)) {
      return false;
    }
    char ack = 0;
    return ::read(ack_fd, &ack, 1) == 1;
  }
  ~DrivesProcess() {
    if (pid > 0) {
      DriveCommand c;
      c.op = DriveCommand::kQuit;
      (void)!::write(cmd_fd, &c, sizeof c);
      int status = 0;
      ::waitpid(pid, &status, 0);
    }
    if (cmd_fd >= 0) {
      ::close(cmd_fd);
    }
    if (ack_fd >= 0) {
      ::close(ack_fd);
    }
  }
};

class CanPeerFaults final : public PeerFaults {
 public:
  CanPeerFaults(DrivesProcess& d, const std::int64_t& now) : d_(d), now_(now) {}
  [[nodiscard]] int count() const override { return 3; }
  [[nodiscard]] const char* name(int k) const override {
    static const char* const kNames[] = {"drive silent (PDO timeout)", "drive fault (EMCY)",
                                         "bus off"};
    return kNames[k];
  }
  void start(int k) override {
    switch (k) {
      case 0:
        ok_ = d_.send(DriveCommand::kSilence, now_, 2) && ok_;
        break;
      case 1:
        ok_ = d_.send(DriveCommand::kDriveFault, now_, 1, 0x2310) && ok_;
        break;
      default:
        ok_ = d_.send(DriveCommand::kBusOff, now_) && ok_;
        break;
    }
  }
  void stop(int k) override {
    if (k == 0) {
      ok_ = d_.send(DriveCommand::kUnsilence, now_) && ok_;
    }
  }
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  DrivesProcess& d_;
  const std::int64_t& now_;
  bool ok_ = true;
};

// ---- Dobot TCP/IP: cr10-sim as a process. ----

//! cr10-sim on its own ports, restartable without allocating (argv and file actions prepared).
class SimProcess {
 public:
  SimProcess(int base_port, const std::string& dir) {
    const std::string ports[3] = {std::to_string(base_port), std::to_string(base_port + 1),
                                  std::to_string(base_port + 2)};
    // Feedback every 1 ms: the tick below runs at 1 ms in real time.
    std::vector<std::string> common{CR10_SIM_BIN,    "--dashboard-port", ports[0],
                                    "--motion-port", ports[1],           "--feedback-port",
                                    ports[2],        "--period",         "0.001"};
    plain_ = common;
    // The delayed alarm: long enough for the reconnect and the re-arm to finish first.
    alarm_ = common;
    alarm_.insert(alarm_.end(), {"--alarm-after", "2.5"});
    for (std::string& s : plain_) {
      plain_argv_.push_back(s.data());
    }
    plain_argv_.push_back(nullptr);
    for (std::string& s : alarm_) {
      alarm_argv_.push_back(s.data());
    }
    alarm_argv_.push_back(nullptr);
    log_path_ = dir + "/cr10-sim.log";
    posix_spawn_file_actions_init(&fa_);
    posix_spawn_file_actions_addopen(&fa_, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa_, 1, log_path_.c_str(), O_WRONLY | O_CREAT | O_APPEND,
                                     0644);
    posix_spawn_file_actions_adddup2(&fa_, 1, 2);
  }
  ~SimProcess() {
    kill_now();
    posix_spawn_file_actions_destroy(&fa_);
  }
  bool start(bool with_alarm) noexcept {
    char* const* argv = with_alarm ? alarm_argv_.data() : plain_argv_.data();
    return ::posix_spawn(&pid_, argv[0], &fa_, nullptr, argv, environ) == 0;
  }
  void kill_now() noexcept {
    if (pid_ > 0) {
      ::kill(pid_, SIGCONT);
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      pid_ = -1;
    }
  }
  void pause(bool on) noexcept {
    if (pid_ > 0) {
      ::kill(pid_, on ? SIGSTOP : SIGCONT);
    }
  }
  [[nodiscard]] bool running() noexcept {
    int status = 0;
    return pid_ > 0 && ::waitpid(pid_, &status, WNOHANG) == 0;
  }
  [[nodiscard]] const std::string& log_path() const { return log_path_; }

 private:
  std::vector<std::string> plain_, alarm_;
  std::vector<char*> plain_argv_, alarm_argv_;
  std::string log_path_;
  posix_spawn_file_actions_t fa_{};
  pid_t pid_ = -1;
};

class TcpPeerFaults final : public PeerFaults {
 public:
  explicit TcpPeerFaults(SimProcess& sim) : sim_(sim) {}
  [[nodiscard]] int count() const override { return 2; }
  [[nodiscard]] const char* name(int k) const override {
    static const char* const kNames[] = {"peer frozen (SIGSTOP: feedback stale, link drop)",
                                         "peer killed and restarted (link loss, reconnect, "
                                         "robot alarm 2.5 s later)"};
    return kNames[k];
  }
  void start(int k) override {
    if (k == 0) {
      sim_.pause(true);
    } else {
      sim_.kill_now();
      ok_ = sim_.start(true) && ok_;
    }
  }
  void stop(int k) override {
    if (k == 0) {
      sim_.pause(false);
    }
  }
  [[nodiscard]] bool ok() const { return ok_; }

 private:
  SimProcess& sim_;
  bool ok_ = true;
};

bool wait_connect(hal::DobotTcpLink& link, double timeout_s) {
  std::string error;
  for (double t = 0.0; t < timeout_s; t += 0.05) {
    if (link.init(error)) {
      return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  INFO(error);
  return false;
}

}  // namespace

// ---- The counter's positive controls. ----

TEST_CASE("the process-wide counter counts an allocation made on another thread",
          "[alloc][counter]") {
  std::atomic<int> go{0};
  std::atomic<bool> done{false};
  void* volatile p_new = nullptr;
  void* volatile p_malloc = nullptr;
  std::thread other([&] {  // created (and its state allocated) before the scopes open
    while (go.load(std::memory_order_acquire) == 0) {
      std::this_thread::yield();
    }
    p_new = ::operator new(64);
    p_malloc = std::malloc(64);  // NOLINT: the deliberate allocation under test
    done.store(true, std::memory_order_release);
  });
  std::uint64_t process = 0;
  std::size_t own_thread = 0;
  {
    const cr10::test::ProcessAllocationScope all;
    const cr10::test::AllocationScope mine;
    go.store(1, std::memory_order_release);
    while (!done.load(std::memory_order_acquire)) {
      std::this_thread::yield();
    }
    process = all.allocations();
    own_thread = mine.allocations();
  }
  other.join();
  ::operator delete(p_new);
  std::free(p_malloc);  // NOLINT
  // A per-thread counter would report 0 here: the allocations were on the other thread.
  CHECK(process == 2U);
  CHECK(own_thread == 0U);
}

TEST_CASE("the process-wide counter counts an allocation made on the opening thread",
          "[alloc][counter]") {
  std::uint64_t process = 0;
  std::size_t own_thread = 0;
  void* volatile p_new = nullptr;
  void* volatile p_malloc = nullptr;
  {
    const cr10::test::ProcessAllocationScope all;
    const cr10::test::AllocationScope mine;
    p_new = ::operator new(64);
    p_malloc = std::malloc(64);  // NOLINT
    process = all.allocations();
    own_thread = mine.allocations();
  }
  ::operator delete(p_new);
  std::free(p_malloc);  // NOLINT
  CHECK(process == 2U);
  CHECK(own_thread == 2U);
}

TEST_CASE("the counter sees malloc called inside a shared library (libc's strdup)",
          "[alloc][counter]") {
  if (!cr10::test::counts_shared_library_allocations()) {
    WARN(
        "SKIPPED: under a sanitizer malloc belongs to the sanitizer; only --wrap'ed callers "
        "and operator new are counted");
    return;
  }
  char* volatile s = nullptr;
  std::uint64_t process = 0;
  {
    const cr10::test::ProcessAllocationScope all;
    s = ::strdup("counted inside libc");
    process = all.allocations();
  }
  std::free(s);  // NOLINT
  CHECK(process == 1U);
}

TEST_CASE("nothing is counted while no process scope is open", "[alloc][counter]") {
  const std::uint64_t before = cr10::test::process_allocation_count();
  void* p = ::operator new(32);
  ::operator delete(p);
  CHECK(cr10::test::process_allocation_count() == before);
}

// ---- The proof on the real links. ----

TEST_CASE(
    "core + CanopenLink + CSV logger thread allocate nothing on any thread over 1e5 ticks "
    "through every fault path",
    "[alloc][canopen][links]") {
  // Lockstep on a manual clock at the default 8 ms tick: the drives answer each SYNC before the
  // next tick, so 1e5 ticks (800 s of bus time) take seconds of CPU.
  const std::uint64_t n = link_ticks();
  REQUIRE(n > 0U);
  TempDir dir;
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  co::CanopenConfig bus{};
  bus.tick_period_s = config.core.period_s;
  // The link's own watchdogs slower than the core's feedback age (0.05 s): a silent drive then
  // shows first as stale feedback in the core, then as the link's PDO timeout.
  bus.pdo_timeout_s = 0.1;
  bus.heartbeat_timeout_s = 0.2;
  const auto period_ns = static_cast<std::int64_t>(config.core.period_s * 1e9);
  std::string error;
  auto [master, slave] = hal::make_socketpair_transports(error);
  REQUIRE(master != nullptr);
  int cmd_pipe[2];
  int ack_pipe[2];
  REQUIRE(::pipe2(cmd_pipe, O_CLOEXEC) == 0);
  REQUIRE(::pipe2(ack_pipe, O_CLOEXEC) == 0);
  std::fflush(nullptr);
  DrivesProcess drives;
  // This process has no other thread here, so the child may run anything after fork().
  drives.pid = ::fork();
  REQUIRE(drives.pid >= 0);
  if (drives.pid == 0) {
    master.reset();
    ::close(cmd_pipe[1]);
    ::close(ack_pipe[0]);
    drives_child(std::move(slave), cmd_pipe[0], ack_pipe[1], config, bus);
  }
  slave.reset();
  ::close(cmd_pipe[0]);
  ::close(ack_pipe[1]);
  drives.cmd_fd = cmd_pipe[1];
  drives.ack_fd = ack_pipe[0];

  std::int64_t now = 1'000'000'000;
  hal::CanopenLink can(bus, std::move(master), hal::CanopenLink::Mode::kLockstep);
  can.set_pump([&drives, &now, period_ns] {
    now += period_ns;
    (void)drives.send(DriveCommand::kService, now);
    return now;
  });
  REQUIRE(can.init(error));
  {
    const bool ok = cr10::hal::activate_and_wait(can, error);
    INFO(error);
    REQUIRE(ok);
  }
  TamperLink link(can);
  ScenarioJoystick joy;
  auto ring = std::make_unique<RecordRing>();
  fw::CsvLogger logger(*ring, config.model);
  const std::string log_path = dir.path + "/can.csv";
  REQUIRE(logger.open(log_path, error));
  logger.start_thread();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);
  CanPeerFaults peer(drives, now);
  // 2 s of motion between faults; a fault must show within 1 s; peer faults last >= 0.2 s.
  Scenario sc(core, joy, link, can, peer, 250, 125, 25);
  // Warm-up (not counted): 200 ticks, the first fault cycle's code paths are not needed here.
  for (int k = 0; k < 200; ++k) {
    now += period_ns;
    core.tick(now);
    REQUIRE(drives.send(DriveCommand::kService, now));
  }
  std::uint64_t total = 0;
  link.request_allocations = 0;
  {
    const cr10::test::ProcessAllocationScope scope;
    for (std::uint64_t k = 0; k < n; ++k) {
      now += period_ns;
      core.tick(now);
      if (!drives.send(DriveCommand::kService, now)) {
        break;
      }
      sc.after_tick();
    }
    total = scope.allocations();
  }
  // The inline bring-up's allocations are inside the span's figure: take them out, report them.
  sc.mutable_stats().activate_allocations = link.request_allocations;
  logger.stop();
  CHECK(peer.ok());
  CHECK(logger.error().empty());
  report_and_check("CanopenLink (lockstep, drives in a child process)", n, total, sc.stats(), sc,
                   logger.rows_written(), core.stats().record_drops);
  CHECK(core.stats().ticks == n + 200);
  CHECK(sc.stats().missed == 0U);
}

TEST_CASE(
    "core + DobotTcpLink (I/O thread) + CSV logger thread allocate nothing on any thread "
    "against cr10-sim, through every fault path",
    "[alloc][tcp][links]") {
  // Real time: the link's I/O thread, ServoJ timing and the feedback age run on the monotonic
  // clock. The tick runs at 1 ms (the shortest period the core accepts) with cr10-sim sending a
  // frame every 1 ms and ServoJ every 4 ticks (t = 4 ms, the V4 minimum), so 1e5 ticks take
  // about 100 s: the issue asks >= 1e5 ticks on each real link.
  const std::uint64_t n = link_ticks();
  REQUIRE(n > 0U);
  TempDir dir;
  constexpr int kBasePort = 39550;
  SimProcess sim(kBasePort, dir.path);
  REQUIRE(sim.start(false));
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  config.core.period_s = 0.001;
  REQUIRE(config.core.validate() == nullptr);
  const auto period_ns = static_cast<std::int64_t>(config.core.period_s * 1e9);
  hal::DobotLinkConfig lc;
  lc.host = "127.0.0.1";
  lc.dashboard_port = kBasePort;
  lc.motion_port = kBasePort + 1;
  lc.feedback_port = kBasePort + 2;
  lc.tick_period_s = config.core.period_s;
  lc.servo_every_n_ticks = 4;
  hal::DobotTcpLink tcp(lc);
  REQUIRE(wait_connect(tcp, 10.0));
  std::string error;
  {
    const bool ok = cr10::hal::activate_and_wait(tcp, error);
    INFO(error);
    REQUIRE(ok);
  }
  TamperLink link(tcp);
  ScenarioJoystick joy;
  auto ring = std::make_unique<RecordRing>();
  fw::CsvLogger logger(*ring, config.model);
  REQUIRE(logger.open(dir.path + "/tcp.csv", error));
  logger.start_thread();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);
  TcpPeerFaults peer(sim);
  // 1.5 s of motion between faults; a fault must show within 2 s; a frozen peer stays frozen
  // >= 0.3 s (the core's feedback watchdog faults first; the unanswered ServoJ then make the
  // link drop the command channel and reconnect).
  Scenario sc(core, joy, link, tcp, peer, 1500, 2000, 300);
  // The activation thread's allocations are counted apart (by its name).
  cr10::test::count_apart_threads_named(hal::LinkRuntime::kActivationThreadName);
  cr10::platform::MonotonicClock clock;
  cr10::platform::PeriodicTimer timer(clock, period_ns);
  timer.start(clock.now_ns() + period_ns);
  for (int k = 0; k < 500; ++k) {  // warm-up (not counted): 0.5 s
    const cr10::platform::TickInfo info = timer.wait_next();
    core.tick(info.wake_ns, static_cast<std::uint32_t>(info.missed));
  }
  std::uint64_t total = 0;
  link.request_allocations = 0;
  const std::uint64_t apart_before = cr10::test::process_allocations_apart();
  {
    const cr10::test::ProcessAllocationScope scope;
    for (std::uint64_t k = 0; k < n; ++k) {
      const cr10::platform::TickInfo info = timer.wait_next();
      core.tick(info.wake_ns, static_cast<std::uint32_t>(info.missed));
      sc.after_tick();
    }
    total = scope.allocations();
  }
  logger.stop();
  tcp.shutdown();  // joins the activation thread: its count is complete
  const std::uint64_t apart = cr10::test::process_allocations_apart() - apart_before;
  cr10::test::count_apart_threads_named(nullptr);
  // request_activation() itself must not allocate (it only wakes the activation thread): its
  // tick-thread allocations stay in the data path's figure; the thread's are reported apart.
  CHECK(link.request_allocations == 0U);
  total += apart;  // report_and_check() reports the whole span and takes this figure out
  sc.mutable_stats().activate_allocations = apart;
  CHECK(peer.ok());
  CHECK(logger.error().empty());
  const hal::DobotLinkStats ls = tcp.stats();
  WARN("DobotTcpLink: frames " << ls.frames << ", ServoJ sent " << ls.servo_sent << ", connects "
                               << ls.connects << ", connect failures " << ls.connect_failures
                               << ", link faults " << ls.link_faults << "; timer overruns "
                               << timer.overruns() << ", missed periods " << timer.missed_total());
  report_and_check("DobotTcpLink against cr10-sim (real time, 1 ms)", n, total, sc.stats(), sc,
                   logger.rows_written(), core.stats().record_drops);
  CHECK(ls.connects >= 3U);  // reconnected after the freeze and after the restart
}

TEST_CASE("the evdev reader thread allocates nothing while reading events", "[alloc][evdev]") {
  if (::access("/dev/uinput", W_OK) != 0) {
    WARN(
        "SKIPPED: the evdev reader needs a virtual gamepad from /dev/uinput, which is "
        "missing or not writable here ("
        << std::strerror(errno)
        << "); its reader thread is not part of this proof on this machine");
    return;
  }
  WARN(
      "SKIPPED: /dev/uinput is present, but the uinput gamepad fixture is not written yet; "
      "the evdev reader thread is not part of this proof");
}
