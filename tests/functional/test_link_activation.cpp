// A re-activation during a run does not stall the tick: the core asks the link for it with the
// non-blocking RobotLink::request_activation() and follows it through read() (kActivating, then
// kActive or kFailed), in FAULT, sending nothing but a hold; it arms again only after the link
// reported active and the operator released and pressed the deadman.
//
// The real parts: DobotTcpLink (its I/O and activation threads) against the loopback controller
// simulator, whose EnableRobot() takes 2 s to reach ENABLE, in a real-time run_session with the
// monotonic clock and the CSV log. Were the activation waited for on the tick's thread, no tick
// would be logged between its request and its result.
#include <catch2/catch.hpp>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "firmware/tick_record.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/dobot_controller_sim.hpp"
#include "hal_linux/dobot_tcp_link.hpp"
#include "test_files.hpp"

namespace {

using cr10::hal::DeviceStatus;
namespace fw = cr10::firmware;

constexpr double kEnableDelay_s = 2.0;

//! Deadman and stick by time since the first read: held 0-3 s, released 3-3.5 s, pressed
//! 3.5-7 s (the press that asks for the re-activation), released 7-7.5 s, pressed from 7.5 s
//! (the press that re-arms). Stick +x at a quarter deflection whenever the deadman is held. At
//! 1.5 s it disables the robot at the controller (once; as its own stop would), from the tick's
//! thread: the fault's time is then a tick time, whatever the machine's load.
class TimedJoystick final : public cr10::hal::Joystick {
 public:
  explicit TimedJoystick(cr10::hal::DobotControllerSim& sim) : sim_(sim) {}
  bool init(std::string& e) override {
    e.clear();
    return true;
  }
  DeviceStatus read(std::int64_t now_ns, cr10::hal::JoystickState& out) noexcept override {
    if (t0_ns_ < 0) {
      t0_ns_ = now_ns;
    }
    const double t = static_cast<double>(now_ns - t0_ns_) * 1e-9;
    if (t >= 1.5 && !alarmed_) {
      alarmed_ = true;
      sim_.disable_robot();
    }
    const bool held = t < 3.0 || (t >= 3.5 && t < 7.0) || t >= 7.5;
    out = cr10::hal::JoystickState{};
    out.buttons = held ? cr10::hal::kButtonDeadman : 0U;
    out.vx = held ? 0.25F : 0.0F;
    out.receive_time_ns = now_ns;
    out.sequence = ++seq_;
    out.connected = true;
    return DeviceStatus::kOk;
  }
  void shutdown() noexcept override {}
  const char* name() const noexcept override { return "timed"; }

 private:
  cr10::hal::DobotControllerSim& sim_;
  std::int64_t t0_ns_ = -1;
  std::uint64_t seq_ = 0;
  bool alarmed_ = false;
};

struct Row {
  double t_s = 0.0;
  std::string state;
  std::uint32_t events = 0;
  std::array<double, 6> q_cmd{};
};

std::vector<Row> read_log(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> head = cr10::test::split_csv(line);
  auto col = [&head](const std::string& name) {
    for (std::size_t i = 0; i < head.size(); ++i) {
      if (head[i] == name) {
        return i;
      }
    }
    FAIL("log column " << name << " missing");
    return std::size_t{0};
  };
  const std::size_t c_t = col("t_s");
  const std::size_t c_state = col("state");
  const std::size_t c_events = col("events");
  const std::size_t c_q = col("q_cmd1_rad");
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> f = cr10::test::split_csv(line);
    Row r;
    r.t_s = std::stod(f[c_t]);
    r.state = f[c_state];
    r.events = static_cast<std::uint32_t>(std::stoul(f[c_events]));
    for (std::size_t j = 0; j < 6; ++j) {
      r.q_cmd[j] = std::stod(f[c_q + j]);
    }
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

TEST_CASE(
    "a 2 s re-activation (ENABLE 2 s after EnableRobot) runs beside the tick and the core "
    "stays stopped until the link reports active",
    "[app][activation][link]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  cr10::hal::DobotSimConfig sc;
  sc.dashboard_port = 0;
  sc.feedback_port = 0;
  sc.dialect = cr10::hal::dobot::Dialect::kV4;
  sc.enable_delay_s = kEnableDelay_s;
  for (std::size_t i = 0; i < sc.q0_rad.size(); ++i) {
    sc.q0_rad[i] = config.start_q_rad[i];
  }
  cr10::hal::DobotControllerSim sim(sc);
  std::string e;
  REQUIRE(sim.start(e));

  cr10::hal::DobotLinkConfig lc;
  lc.host = "127.0.0.1";
  lc.dialect = cr10::hal::dobot::Dialect::kV4;
  lc.dashboard_port = sim.dashboard_port();
  lc.feedback_port = sim.feedback_port();
  lc.tick_period_s = config.core.period_s;
  lc.enable_timeout_s = 3.0 * kEnableDelay_s;
  cr10::hal::DobotTcpLink link(lc);
  TimedJoystick joy(sim);
  REQUIRE(joy.init(e));
  INFO(e);
  REQUIRE(link.init(e));

  const std::filesystem::path dir = cr10::test::process_temp_dir("activation");
  cr10::app::RunOptions opt;
  opt.realtime = true;
  opt.duration_s = 9.0;
  opt.session_end_s = 9.0;  // scripted input: no start-up release needed
  opt.measure_compute = false;
  opt.log_path = (dir / "run.csv").string();
  const cr10::app::RunSummary s = cr10::app::run_session(config, joy, link, opt);
  INFO(s.error << " " << s.link_fault);
  REQUIRE(s.error.empty());
  link.shutdown();

  const std::vector<Row> rows = read_log(opt.log_path);
  REQUIRE(rows.size() > 100U);
  // The one re-activation, asked for by the press at 3.5 s (the fault at 1.5 s asks nothing).
  std::size_t requested = rows.size();
  std::size_t succeeded = rows.size();
  int requests = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    if ((rows[k].events & fw::kEventActivationRequested) != 0U) {
      ++requests;
      requested = k;
    }
    if ((rows[k].events & fw::kEventActivationSucceeded) != 0U && succeeded == rows.size()) {
      succeeded = k;
    }
    CHECK((rows[k].events & fw::kEventActivationFailed) == 0U);
  }
  CHECK(requests == 1);
  REQUIRE(requested < rows.size());
  REQUIRE(succeeded < rows.size());
  REQUIRE(succeeded > requested);
  CHECK(rows[requested].t_s >= 3.5 - 1e-9);
  CHECK(rows[requested].t_s < 3.6);
  // The result came after the controller's 2 s (ClearError, EnableRobot, ENABLE, a fresh frame).
  const double took_s = rows[succeeded].t_s - rows[requested].t_s;
  CHECK(took_s >= kEnableDelay_s);
  CHECK(took_s < kEnableDelay_s + 1.0);
  // Every period in between has its tick: the logged ticks cover the span (a tick's number
  // counts the periods; a skipped period would show as a gap in the tick times).
  const double period_s = config.core.period_s;
  double longest_gap_s = 0.0;
  for (std::size_t k = requested + 1; k <= succeeded; ++k) {
    longest_gap_s = std::max(longest_gap_s, rows[k].t_s - rows[k - 1].t_s);
  }
  const auto ticks_during = static_cast<double>(succeeded - requested);
  WARN("re-activation took " << took_s << " s; " << ticks_during << " ticks ran meanwhile ("
                             << took_s / period_s << " periods), longest gap "
                             << longest_gap_s * 1e3 << " ms; run: missed periods "
                             << s.missed_periods << ", overruns " << s.overruns);
  // A tick that waited on the activation would leave one gap of 2 s; a loaded VM may delay a
  // few ticks (counted, never replayed), never a whole activation.
  CHECK(ticks_during >= 0.5 * took_s / period_s);
  CHECK(longest_gap_s < 0.25 * took_s);
  // Until the result the core stays in FAULT and commands the same hold.
  for (std::size_t k = requested; k < succeeded; ++k) {
    INFO("t = " << rows[k].t_s);
    CHECK(rows[k].state == "FAULT");
    for (std::size_t j = 0; j < 6; ++j) {
      CHECK(rows[k].q_cmd[j] == rows[requested].q_cmd[j]);
    }
  }
  // After it, nothing moves until the re-arm press (7.5 s); then the arm moves again.
  bool active_again = false;
  for (std::size_t k = succeeded; k < rows.size(); ++k) {
    if (rows[k].state == "ACTIVE") {
      CHECK(rows[k].t_s >= 7.5 - 1e-9);
      active_again = true;
    }
  }
  CHECK(active_again);
  CHECK((s.fault_causes_seen & fw::kFaultRobot) != 0U);
  CHECK(s.stop_error.empty());
}

TEST_CASE("an activation request returns at once and its failure arrives through read()",
          "[activation][link]") {
  cr10::hal::DobotSimConfig sc;
  sc.dashboard_port = 0;
  sc.feedback_port = 0;
  sc.enable = cr10::hal::SimEnableBehaviour::kReject;
  cr10::hal::DobotControllerSim sim(sc);
  std::string e;
  REQUIRE(sim.start(e));
  cr10::hal::DobotLinkConfig lc;
  lc.host = "127.0.0.1";
  lc.dashboard_port = sim.dashboard_port();
  lc.feedback_port = sim.feedback_port();
  cr10::hal::DobotTcpLink link(lc);
  CHECK(link.activation() == cr10::hal::LinkActivation::kInactive);
  INFO(e);
  REQUIRE(link.init(e));
  sim.set_reply_delay(0.2);  // every dashboard reply 0.2 s late: the activation takes > 0.4 s
  link.request_activation();
  CHECK(link.activation() == cr10::hal::LinkActivation::kActivating);
  link.request_activation();  // while one runs: the same request
  cr10::hal::RobotFeedback fb;
  int reads = 0;
  cr10::hal::LinkActivation seen = cr10::hal::LinkActivation::kActivating;
  for (int k = 0; k < 10000 && seen == cr10::hal::LinkActivation::kActivating; ++k) {
    (void)link.read(0, fb);
    seen = fb.activation;
    ++reads;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  CHECK(reads > 100);  // the reads went on while the activation ran
  CHECK(seen == cr10::hal::LinkActivation::kFailed);
  CHECK(link.activation() == cr10::hal::LinkActivation::kFailed);
  CHECK(link.last_error().find("EnableRobot") != std::string::npos);
  CHECK(link.write(cr10::hal::ServoCommand{}) != DeviceStatus::kOk);  // not armed
  // A second request after the result: a second attempt, accepted this time.
  sim.set_enable_behaviour(cr10::hal::SimEnableBehaviour::kNormal);
  sim.set_reply_delay(0.0);
  CHECK(cr10::hal::activate_and_wait(link, e));
  (void)link.read(0, fb);
  CHECK(fb.activation == cr10::hal::LinkActivation::kActive);
  link.deactivate();
  CHECK(link.activation() == cr10::hal::LinkActivation::kInactive);
  link.shutdown();
  // After shutdown a request is refused at once.
  link.request_activation();
  CHECK(link.activation() == cr10::hal::LinkActivation::kFailed);
}
