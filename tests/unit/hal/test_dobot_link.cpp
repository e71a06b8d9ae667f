// DobotTcpLink against DobotControllerSim (and a raw test server) over real loopback sockets.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "hal/link_activation.hpp"
#include "hal_codec/dobot_frame.hpp"
#include "hal_codec/dobot_reply.hpp"
#include "hal_codec/dobot_request.hpp"
#include "hal_host/dobot_controller_sim.hpp"
#include "hal_linux/dobot_tcp_link.hpp"

using namespace cr10::hal;
namespace dobot = cr10::hal::dobot;

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void sleep_s(double s) {
  std::this_thread::sleep_for(std::chrono::duration<double>(s));
}

// Polls `pred` every millisecond up to timeout_s.
bool wait_for(const std::function<bool()>& pred, double timeout_s) {
  const std::int64_t deadline = mono_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (mono_ns() < deadline) {
    if (pred()) {
      return true;
    }
    sleep_s(0.001);
  }
  return pred();
}

DobotSimConfig sim_config(dobot::Dialect d) {
  DobotSimConfig c;
  c.dashboard_port = 0;
  c.motion_port = 0;
  c.feedback_port = 0;
  c.dialect = d;
  c.q0_rad = {0.1, -0.4, 1.2, -0.5, -1.4, 0.3};
  c.enable_delay_s = 0.02;
  return c;
}

DobotLinkConfig link_config(const DobotControllerSim& sim, dobot::Dialect d) {
  DobotLinkConfig c;
  c.host = "127.0.0.1";
  c.dialect = d;
  c.dashboard_port = sim.dashboard_port();
  c.motion_port = d == dobot::Dialect::kV3 ? sim.motion_port() : 30003;
  c.feedback_port = sim.feedback_port();
  c.servo_every_n_ticks = d == dobot::Dialect::kV3 ? 3 : 1;  // V3 needs t >= 0.02 s
  c.connect_timeout_s = 0.5;
  c.command_timeout_s = 0.5;
  c.enable_timeout_s = 0.5;
  c.reconnect_backoff_min_s = 0.02;
  c.reconnect_backoff_max_s = 0.1;
  return c;
}

// Streams `ticks` commands at the link's tick period, joint j moving by j * 0.01 rad per second.
std::vector<ServoCommand> stream(DobotTcpLink& link, const JointArray& q0, int ticks,
                                 std::uint64_t& seq) {
  std::vector<ServoCommand> sent;
  const auto period_ns = static_cast<std::int64_t>(link.config().tick_period_s * 1e9);
  std::int64_t next = mono_ns();
  for (int k = 0; k < ticks; ++k) {
    ServoCommand c;
    c.tick_time_ns = mono_ns();
    c.sequence = ++seq;
    for (std::size_t j = 0; j < kJointCount; ++j) {
      c.q_rad[j] = q0[j] + static_cast<double>(j) * 0.01 * static_cast<double>(k) * 0.008;
    }
    if (link.write(c) == DeviceStatus::kOk) {
      sent.push_back(c);
    }
    next += period_ns;
    while (mono_ns() < next) {
      sleep_s(0.0002);
    }
  }
  return sent;
}

bool activate_ok(DobotTcpLink& link) {
  std::string error;
  const bool ok = cr10::hal::activate_and_wait(link, error);
  INFO("activate: " << error);
  CHECK(ok);
  return ok;
}

}  // namespace

TEST_CASE("activate clears errors, enables the robot and waits for RobotMode ENABLE", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  INFO(dobot::to_string(dialect));
  DobotSimConfig sc = sim_config(dialect);
  DobotControllerSim sim(sc);
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  RobotFeedback fb;
  REQUIRE(wait_for([&] { return link.read(mono_ns(), fb) != DeviceStatus::kNoData; }, 1.0));
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kNotReady);  // disabled before activate
  CHECK(fb.mode == RobotMode::kDisabled);
  CHECK(link.write(ServoCommand{}) == DeviceStatus::kNotReady);

  REQUIRE(activate_ok(link));
  CHECK(sim.robot_mode() == 5);
  const auto log = sim.request_log();
  REQUIRE(log.size() >= 3);
  CHECK(log[0] == "ClearError()");
  CHECK(log[1] == "EnableRobot()");
  CHECK(log[2] == "RobotMode()");
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  CHECK(fb.mode == RobotMode::kEnable);
  CHECK(std::string(link.name()) ==
        std::string("tcp:127.0.0.1 (") + dobot::to_string(dialect) + ")");

  link.deactivate();
  CHECK(wait_for([&] { return sim.robot_mode() == 4; }, 0.5));
}

TEST_CASE("ServoJ reaches the simulator in degrees with t equal to the send period", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  INFO(dobot::to_string(dialect));
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotLinkConfig lc = link_config(sim, dialect);
  lc.servo_gain = 600.0;
  lc.servo_lookahead = 40.0;
  DobotTcpLink link(lc);
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));

  std::uint64_t seq = 0;
  const auto sent = stream(link, sim.config().q0_rad, 60, seq);
  REQUIRE(sent.size() == 60);
  REQUIRE(wait_for([&] { return sim.servo_log().size() >= link.stats().servo_sent; }, 0.5));
  const auto log = sim.servo_log();
  const double period = servo_period_s(lc);
  const auto expected = static_cast<std::size_t>(60 / lc.servo_every_n_ticks);
  CHECK(log.size() >= expected / 2);  // some may be skipped by scheduling jitter on a busy host
  CHECK(log.size() <= expected + 1);
  CHECK(link.stats().servo_rejected == 0);
  for (const SimServoRecord& r : log) {
    CHECK(r.t_given);
    CHECK(std::fabs(r.t_s - period) < 1e-12);
    CHECK(r.gain == 600.0);
    CHECK(r.lookahead == 40.0);
    CHECK(r.text.find(dialect == dobot::Dialect::kV3 ? "lookahead_time=" : "aheadtime=") !=
          std::string::npos);
    // Every received target is one of the commands written, converted to degrees.
    bool found = false;
    for (const ServoCommand& c : sent) {
      bool same = true;
      for (std::size_t j = 0; j < kJointCount; ++j) {
        same = same && std::fabs(r.q_deg[j] - c.q_rad[j] * kRadToDeg) < 1e-8;
      }
      found = found || same;
    }
    CHECK(found);
  }
  // Targets arrive in order, never repeated.
  for (std::size_t i = 1; i < log.size(); ++i) {
    CHECK(log[i].q_deg[5] > log[i - 1].q_deg[5]);
  }
  CHECK(wait_for([&] { return sim.robot_mode() == 7 || sim.robot_mode() == 5; }, 0.1));
}

TEST_CASE("feedback frames are decoded into SI units with the simulator's values", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  RobotFeedback fb;
  REQUIRE(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  const JointArray q = sim.q_rad();
  for (std::size_t j = 0; j < kJointCount; ++j) {
    CHECK(std::fabs(fb.q_rad[j] - q[j]) < 1e-9);
    CHECK(std::fabs(fb.qd_radps[j]) < 1e-6);
    CHECK(std::isfinite(fb.tau_nm[j]));
  }
  CHECK(std::fabs(fb.tau_nm[1]) > 1.0);  // gravity load on the shoulder
  const std::uint64_t s1 = fb.sequence;
  sleep_s(0.05);
  REQUIRE(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  CHECK(fb.sequence >= s1 + 3);  // 8 ms frames
  CHECK(mono_ns() - fb.receive_time_ns < 50'000'000);
  dobot::FeedbackFrame frame;
  REQUIRE(link.latest_frame(frame));
  CHECK(frame.robot_type == 10);
  CHECK(frame.robot_mode == 5);
  CHECK(frame.test_value == dobot::kTestValue);
  CHECK(std::hypot(frame.tool_vector_actual[0], frame.tool_vector_actual[1],
                   frame.tool_vector_actual[2]) > 100.0);  // mm, away from the base
  CHECK(link.stats().resyncs == 0);
}

TEST_CASE("the feedback stream resynchronises after misaligned and corrupt frames", "[link]") {
  DobotControllerSim sim([] {
    DobotSimConfig c = sim_config(dobot::Dialect::kV4);
    c.start_mid_frame = true;
    return c;
  }());
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  CHECK(link.stats().resyncs >= 1);  // the stream started mid-frame
  const auto before = link.stats();
  sim.inject_misalign(123);
  sleep_s(0.03);
  sim.inject_corrupt_frame();
  sleep_s(0.03);
  sim.inject_misalign(1439);
  REQUIRE(wait_for([&] { return link.stats().frames >= before.frames + 10; }, 0.5));
  const auto after = link.stats();
  CHECK(after.resyncs >= before.resyncs + 2);
  CHECK(after.dropped_bytes >= before.dropped_bytes + 123 + 1440 + 1439);
  RobotFeedback fb;
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  CHECK(link.fault() == LinkFault::kNone);
}

namespace {

// A raw V4 controller: frames every 8 ms on one port; on the dashboard, replies to each request
// are queued and written in random small segments (split), often several at once (joined).
class RawServer {
 public:
  RawServer() {
    dash_ = listen_any(dash_port_);
    fb_ = listen_any(fb_port_);
    thread_ = std::thread([this] { run(); });
  }
  ~RawServer() {
    running_ = false;
    thread_.join();
    for (int fd : {dash_, fb_, dash_client_, fb_client_}) {
      if (fd >= 0) {
        ::close(fd);
      }
    }
  }
  int dash_port() const { return dash_port_; }
  int fb_port() const { return fb_port_; }
  std::atomic<int> replies_sent{0};

 private:
  static int listen_any(int& port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0);
    REQUIRE(::listen(fd, 4) == 0);
    socklen_t len = sizeof(a);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    port = ntohs(a.sin_port);
    return fd;
  }
  void run() {
    std::mt19937 rng(77);
    std::uniform_int_distribution<std::size_t> seg(1, 61);
    std::int64_t next_frame = mono_ns();
    std::int64_t next_write = mono_ns();
    while (running_) {
      pollfd p[3] = {{dash_, POLLIN, 0}, {fb_, POLLIN, 0}, {dash_client_, POLLIN, 0}};
      ::poll(p, 3, 1);
      if ((p[0].revents & POLLIN) != 0 && dash_client_ < 0) {
        dash_client_ = ::accept4(dash_, nullptr, nullptr, SOCK_NONBLOCK);
        const int one = 1;
        ::setsockopt(dash_client_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
      }
      if ((p[1].revents & POLLIN) != 0 && fb_client_ < 0) {
        fb_client_ = ::accept4(fb_, nullptr, nullptr, SOCK_NONBLOCK);
      }
      if (dash_client_ >= 0) {
        char buf[2048];
        const ssize_t n = ::recv(dash_client_, buf, sizeof(buf), MSG_DONTWAIT);
        const char* q = buf;
        const char* end = buf + (n > 0 ? n : 0);
        std::string_view req;
        while (framer_.feed(q, end, req) == dobot::RequestFramer::Result::kRequest) {
          answer(req);
        }
      }
      const std::int64_t now = mono_ns();
      if (dash_client_ >= 0 && !out_.empty() && now >= next_write) {
        const std::size_t n = std::min(seg(rng), out_.size());
        const ssize_t w = ::send(dash_client_, out_.data(), n, MSG_NOSIGNAL);
        if (w > 0) {
          out_.erase(0, static_cast<std::size_t>(w));
        }
        next_write = now + 1'000'000;  // 1 ms between segments: replies arrive split
      }
      if (fb_client_ >= 0 && now >= next_frame) {
        dobot::FeedbackFrame f;
        f.robot_mode = static_cast<std::uint64_t>(mode_);
        f.q_actual_deg = {1, 2, 3, 4, 5, 6};
        std::uint8_t bytes[dobot::kFrameSize];
        dobot::encode_frame(f, bytes);
        (void)::send(fb_client_, bytes, sizeof(bytes), MSG_NOSIGNAL);
        next_frame = now + 8'000'000;
      }
    }
  }
  void answer(std::string_view req) {
    dobot::Request r;
    dobot::parse_request(req, r);
    char buf[512];
    dobot::ReplyWriter w(buf, sizeof(buf), 0);
    if (dobot::iequals(r.name, "EnableRobot")) {
      mode_ = 5;
    } else if (dobot::iequals(r.name, "RobotMode")) {
      w.value_int(mode_);
    } else if (dobot::iequals(r.name, "GetAngle")) {
      for (int j = 1; j <= 6; ++j) {
        w.value(j * 1.5);
      }
    } else if (dobot::iequals(r.name, "ServoJ")) {
      w.value_int(++ids_);
    }
    w.finish(req);
    out_ += w.view();
    ++replies_sent;
  }

  std::atomic<bool> running_{true};
  int dash_ = -1;
  int fb_ = -1;
  int dash_port_ = 0;
  int fb_port_ = 0;
  int dash_client_ = -1;
  int fb_client_ = -1;
  int mode_ = 4;
  int ids_ = 0;
  dobot::RequestFramer framer_;
  std::string out_;
  std::thread thread_;
};

}  // namespace

TEST_CASE("replies split across segments and joined in one segment are matched", "[link]") {
  RawServer server;
  DobotLinkConfig lc;
  lc.host = "127.0.0.1";
  lc.dashboard_port = server.dash_port();
  lc.feedback_port = server.fb_port();
  lc.command_timeout_s = 1.0;
  DobotTcpLink link(lc);
  std::string error;
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  // Stream ServoJ (acknowledged on the same socket) while asking for the joint angles: the
  // GetAngle reply arrives in pieces, glued to ServoJ replies.
  std::uint64_t seq = 0;
  std::thread streamer([&] { (void)stream(link, {0, 0, 0, 0, 0, 0}, 40, seq); });
  std::string reply;
  const bool ok = link.request("GetAngle()", reply, error);
  streamer.join();
  INFO(error);
  REQUIRE(ok);
  dobot::Reply r;
  REQUIRE(dobot::parse_reply(reply, r));
  REQUIRE(r.value_count == 6);
  CHECK(r.values[5] == 9.0);
  CHECK(r.name == "GetAngle");
  REQUIRE(wait_for([&] { return link.stats().replies >= 3 + link.stats().servo_sent; }, 1.0));
  CHECK(link.stats().servo_rejected == 0);
  CHECK(link.fault() == LinkFault::kNone);
}

TEST_CASE("an error reply to ServoJ latches a fault with its code and meaning", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  ServoCommand c;
  c.q_rad = sim.config().q0_rad;
  c.q_rad[1] = 200.0 / kRadToDeg;  // beyond the ±180° ServoJ range
  c.tick_time_ns = mono_ns();
  c.sequence = 1;
  REQUIRE(link.write(c) == DeviceStatus::kOk);
  RobotFeedback fb;
  REQUIRE(wait_for([&] { return link.read(mono_ns(), fb) == DeviceStatus::kFault; }, 0.5));
  CHECK(link.fault() == LinkFault::kCommandRejected);
  CHECK(fb.link_fault == LinkFault::kCommandRejected);
  CHECK(link.last_error().find("-40002") != std::string::npos);
  CHECK(link.last_error().find("out of range") != std::string::npos);
  CHECK(link.write(c) == DeviceStatus::kFault);
  // An unknown command is answered -10000.
  std::string reply;
  REQUIRE(link.request("NoSuchCommand(1)", reply, error));
  dobot::Reply r;
  REQUIRE(dobot::parse_reply(reply, r));
  CHECK(dobot::reply_error(r).kind == dobot::ErrorKind::kUnknownCommand);
  // Re-arm.
  REQUIRE(activate_ok(link));
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
}

TEST_CASE("slow replies make activate fail with a timeout", "[link]") {
  DobotControllerSim sim([] {
    DobotSimConfig c = sim_config(dobot::Dialect::kV4);
    c.reply_delay_s = 0.4;
    return c;
  }());
  std::string error;
  REQUIRE(sim.start(error));
  DobotLinkConfig lc = link_config(sim, dobot::Dialect::kV4);
  lc.command_timeout_s = 0.1;
  DobotTcpLink link(lc);
  REQUIRE(link.init(error));
  const std::int64_t t0 = mono_ns();
  CHECK(!cr10::hal::activate_and_wait(link, error));
  const double took = static_cast<double>(mono_ns() - t0) * 1e-9;
  CHECK(error.find("ClearError()") != std::string::npos);
  CHECK(error.find("timeout") != std::string::npos);
  CHECK(took < 0.38);  // bounded by the timeout, not by the 0.4 s reply
  // Once the controller is fast again, activate works (the late reply is not mistaken).
  sim.set_reply_delay(0.0);
  sleep_s(0.45);
  REQUIRE(activate_ok(link));
}

TEST_CASE("a refused or ignored enable is reported by activate", "[link]") {
  DobotControllerSim sim([] {
    DobotSimConfig c = sim_config(dobot::Dialect::kV4);
    c.enable = SimEnableBehaviour::kReject;
    return c;
  }());
  std::string error;
  REQUIRE(sim.start(error));
  DobotLinkConfig lc = link_config(sim, dobot::Dialect::kV4);
  lc.enable_timeout_s = 0.15;
  DobotTcpLink link(lc);
  REQUIRE(link.init(error));
  CHECK(!cr10::hal::activate_and_wait(link, error));
  CHECK(error.find("EnableRobot() failed: error -1") != std::string::npos);
  sim.set_enable_behaviour(SimEnableBehaviour::kIgnore);
  const std::int64_t t0 = mono_ns();
  CHECK(!cr10::hal::activate_and_wait(link, error));
  CHECK(error.find("not enabled within") != std::string::npos);
  CHECK(static_cast<double>(mono_ns() - t0) * 1e-9 < 0.5);
  CHECK(link.write(ServoCommand{}) == DeviceStatus::kNotReady);
}

TEST_CASE("Control Mode Is Not Tcp is reported clearly by activate", "[link]") {
  DobotControllerSim sim([] {
    DobotSimConfig c = sim_config(dobot::Dialect::kV4);
    c.not_tcp_mode = true;
    return c;
  }());
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  CHECK(!cr10::hal::activate_and_wait(link, error));
  CHECK(error.find("Control Mode Is Not Tcp") != std::string::npos);
  CHECK(error.find("TCP mode") != std::string::npos);
  sim.set_not_tcp_mode(false);
  REQUIRE(activate_ok(link));
}

TEST_CASE("a drop mid-stream faults read, the link reconnects and activate re-arms", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  std::uint64_t seq = 0;
  (void)stream(link, sim.config().q0_rad, 10, seq);
  sim.drop_connections();
  RobotFeedback fb;
  REQUIRE(wait_for([&] { return link.read(mono_ns(), fb) == DeviceStatus::kDisconnected; }, 0.5));
  CHECK(fb.link_fault == LinkFault::kLinkLost);
  CHECK(link.fault() == LinkFault::kLinkLost);
  CHECK(link.last_error().find("closed by the controller") != std::string::npos);
  CHECK(link.write(ServoCommand{}) == DeviceStatus::kDisconnected);
  REQUIRE(wait_for([&] { return link.connected(); }, 1.0));
  sleep_s(0.03);
  // Reconnected, but still latched until activate().
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kDisconnected);
  CHECK(link.stats().connects >= 2);
  REQUIRE(activate_ok(link));
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  const std::size_t before = sim.servo_log().size();
  (void)stream(link, sim.q_rad(), 12, seq);
  CHECK(wait_for([&] { return sim.servo_log().size() >= before + 3; }, 0.5));
}

TEST_CASE("paused feedback is returned with its age, never judged by the link", "[link]") {
  // The core's feedback_timeout_s is the only feedback watchdog: the link keeps returning the
  // newest frame with its receive time, and activate() reconnects a connection that went silent.
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  RobotFeedback fb;
  REQUIRE(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  sim.set_feedback_paused(true);
  sleep_s(0.05);
  REQUIRE(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  const std::uint64_t seq = fb.sequence;
  const std::int64_t rx_ns = fb.receive_time_ns;
  sleep_s(0.3);
  const std::int64_t now = mono_ns();
  CHECK(link.read(now, fb) == DeviceStatus::kOk);
  CHECK(fb.sequence == seq);
  CHECK(fb.receive_time_ns == rx_ns);
  CHECK(static_cast<double>(now - fb.receive_time_ns) * 1e-9 > 0.3);  // for the core to judge
  CHECK(link.fault() == LinkFault::kNone);
  CHECK(link.connected());
  // Re-arming while the stream stays silent: activate() drops and remakes the connection, then
  // reports the silence.
  const std::uint64_t connects = link.stats().connects;
  CHECK_FALSE(cr10::hal::activate_and_wait(link, error));
  CHECK(error.find("no feedback frame") != std::string::npos);
  CHECK(link.stats().connects > connects);
  sim.set_feedback_paused(false);
  REQUIRE(activate_ok(link));
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
  CHECK(link.fault() == LinkFault::kNone);
}

TEST_CASE("an alarm while streaming faults read until activate clears it", "[link]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  sim.raise_alarm(22);
  RobotFeedback fb;
  REQUIRE(wait_for([&] { return link.read(mono_ns(), fb) == DeviceStatus::kFault; }, 0.5));
  CHECK((fb.fault_flags & kFeedbackFaultAlarm) != 0);
  CHECK(fb.link_fault == LinkFault::kRobotAlarm);
  CHECK(link.fault() == LinkFault::kRobotAlarm);
  REQUIRE(activate_ok(link));  // ClearError() clears the simulated alarm
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
}

TEST_CASE("a command older than one send period is never sent", "[link]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  ServoCommand c;
  c.q_rad = sim.config().q0_rad;
  c.sequence = 1;
  c.tick_time_ns = mono_ns() - 50'000'000;  // a stalled tick's target, 50 ms old
  REQUIRE(link.write(c) == DeviceStatus::kOk);
  REQUIRE(wait_for([&] { return link.stats().servo_stale_dropped == 1; }, 0.2));
  sleep_s(0.02);
  CHECK(link.stats().servo_sent == 0);
  CHECK(sim.servo_log().empty());
  RobotFeedback fb;
  (void)link.read(mono_ns(), fb);
  CHECK(fb.sent_sequence == 0);  // never reported as sent
  CHECK(fb.sent_time_ns == -1);
  CHECK(fb.sent_count == 0);
}

TEST_CASE("read reports the newest ServoJ sent, stamped after send() took it", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  INFO(dobot::to_string(dialect));
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  std::uint64_t seq = 0;
  const std::vector<ServoCommand> written = stream(link, sim.config().q0_rad, 60, seq);
  REQUIRE(wait_for([&] { return link.stats().servo_sent > 0; }, 0.5));
  sleep_s(0.05);
  RobotFeedback fb;
  (void)link.read(mono_ns(), fb);
  const std::int64_t t_read = mono_ns();
  CHECK(fb.sent_count == link.stats().servo_sent);
  REQUIRE(fb.sent_sequence != 0);
  const auto it = std::find_if(written.begin(), written.end(), [&](const ServoCommand& c) {
    return c.sequence == fb.sent_sequence;
  });
  REQUIRE(it != written.end());
  CHECK(fb.sent_time_ns >= it->tick_time_ns);  // after write() handed it on
  CHECK(fb.sent_time_ns <= t_read);
  // V3 sends every 3rd tick: the others were superseded, never sent.
  if (dialect == dobot::Dialect::kV3) {
    CHECK(fb.sent_count < written.size());
  }
  const std::vector<SimServoRecord> log = sim.servo_log();
  REQUIRE(log.size() == fb.sent_count);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    CHECK(log.back().q_deg[j] == Approx(it->q_rad[j] * 180.0 / std::numbers::pi).margin(1e-3));
  }
}

TEST_CASE("the simulator refuses a second dashboard client", "[link][sim]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(sim.dashboard_port()));
  REQUIRE(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0);
  pollfd p{fd, POLLIN, 0};
  REQUIRE(::poll(&p, 1, 500) == 1);
  char c = 0;
  CHECK(::recv(fd, &c, 1, 0) == 0);  // closed by the controller
  ::close(fd);
  CHECK(sim.stats().dashboard_refused == 1);
  REQUIRE(activate_ok(link));  // the first client still works
}

TEST_CASE("read and write do not allocate", "[link]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  RobotFeedback fb;
  ServoCommand c;
  c.q_rad = sim.config().q0_rad;
  std::size_t allocations = 0;
  {
    cr10::test::AllocationScope scope;
    for (int k = 0; k < 2000; ++k) {
      c.tick_time_ns = mono_ns();
      c.sequence = static_cast<std::uint64_t>(k + 1);
      (void)link.write(c);
      (void)link.read(mono_ns(), fb);
    }
    allocations = scope.allocations();
  }
  CHECK(allocations == 0);
}

TEST_CASE("link specs and configurations are validated", "[link][config]") {
  DobotLinkConfig c;
  std::string error;
  REQUIRE(parse_link_spec("tcp:192.168.5.1", c, error));
  CHECK(c.host == "192.168.5.1");
  CHECK(c.dialect == DobotLinkConfig::kV4);
  REQUIRE(parse_link_spec("tcp:robot.local:v3", c, error));
  CHECK(c.host == "robot.local");
  CHECK(c.dialect == DobotLinkConfig::kV3);
  REQUIRE(parse_link_spec("tcp:10.0.0.2:V4", c, error));
  CHECK(c.dialect == DobotLinkConfig::kV4);
  CHECK(!parse_link_spec("udp:1.2.3.4", c, error));
  CHECK(!parse_link_spec("tcp:", c, error));
  CHECK(!parse_link_spec("tcp:1.2.3.4:v5", c, error));
  CHECK(error.find("v5") != std::string::npos);

  DobotLinkConfig v;
  CHECK(validate(v, error));
  v.dialect = DobotLinkConfig::kV3;  // 8 ms ticks: t = 0.008 s is below the V3 minimum 0.02 s
  CHECK(!validate(v, error));
  CHECK(error.find("servo_every_n_ticks") != std::string::npos);
  CHECK(error.find("3 ticks") != std::string::npos);
  v.servo_every_n_ticks = 3;
  CHECK(validate(v, error));
  v.servo_gain = 100.0;
  CHECK(!validate(v, error));
  CHECK(error.find("servo_gain") != std::string::npos);
  DobotTcpLink link(v);
  CHECK(!link.init(error));
  CHECK(error.find("servo_gain") != std::string::npos);
  CHECK(!cr10::hal::activate_and_wait(link, error));
}

TEST_CASE("a truncated feedback frame is dropped, never joined with the next frame", "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  INFO(dobot::to_string(dialect));
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  const auto before = link.stats();
  // 1000 of 1440 bytes, then the next frame at once: joined, they would make one "frame" whose
  // torques (offset 1120) are the next frame's reserved bytes 120..167, all zero.
  sim.inject_truncated_frames(1000, 1);
  RobotFeedback fb;
  std::uint64_t last_seq = 0;
  std::uint64_t zero_torque_frames = 0;
  REQUIRE(wait_for(
      [&] {
        if (link.read(mono_ns(), fb) == DeviceStatus::kOk && fb.sequence != last_seq) {
          last_seq = fb.sequence;
          zero_torque_frames += fb.tau_nm[1] == 0.0 ? 1U : 0U;
        }
        return link.stats().frames >= before.frames + 12;
      },
      1.0));
  const auto after = link.stats();
  CHECK(after.truncated_frames == before.truncated_frames + 1);
  CHECK(after.dropped_bytes == before.dropped_bytes + 1000);
  CHECK(zero_torque_frames == 0);
  CHECK(link.fault() == LinkFault::kNone);
  CHECK(link.read(mono_ns(), fb) == DeviceStatus::kOk);
}

TEST_CASE("a stream of truncated frames is stale feedback, not fresh", "[link]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  sim.inject_truncated_frames(1000, 1'000'000);  // every frame from now on is cut
  const std::uint64_t frames_at_injection = link.stats().frames;
  RobotFeedback fb;
  REQUIRE(wait_for([&] { return link.stats().truncated_frames >= 10; }, 2.0));
  // No cut frame became feedback: the newest frame's receive time stopped, so its age grows
  // past the core's feedback_timeout_s (the link itself judges no age).
  const std::int64_t now = mono_ns();
  CHECK(link.read(now, fb) == DeviceStatus::kOk);
  CHECK(static_cast<double>(now - fb.receive_time_ns) * 1e-9 > 0.05);
  CHECK(link.fault() == LinkFault::kNone);
  // At most the frames already on the way when the injection began were decoded; every cut
  // frame was counted and dropped.
  CHECK(link.stats().frames <= frames_at_injection + 2);
}

TEST_CASE("a garbage ServoJ reply latches a garbage-reply fault with its text, then re-arms",
          "[link]") {
  const auto dialect = GENERATE(dobot::Dialect::kV3, dobot::Dialect::kV4);
  INFO(dobot::to_string(dialect));
  DobotControllerSim sim(sim_config(dialect));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dialect));
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  std::uint64_t seq = 0;
  (void)stream(link, sim.config().q0_rad, 10, seq);
  CHECK(link.fault() == LinkFault::kNone);
  sim.inject_garbage_acks(1);
  (void)stream(link, sim.q_rad(), 20, seq);
  REQUIRE(wait_for([&] { return link.fault() != LinkFault::kNone; }, 1.0));
  CHECK(sim.stats().acks_garbled == 1);
  CHECK(link.fault() == LinkFault::kStreamCorrupt);
  CHECK(link.last_error().find("garbage reply") != std::string::npos);
  CHECK(link.stats().garbage_replies == 1);
  RobotFeedback fb;
  CHECK(link.read(mono_ns(), fb) != DeviceStatus::kOk);
  CHECK(link.write(ServoCommand{}) != DeviceStatus::kOk);
  // The link reconnects; activate() re-arms and streaming works again.
  REQUIRE(wait_for([&] { return link.connected(); }, 1.0));
  REQUIRE(activate_ok(link));
  const std::size_t before = sim.servo_log().size();
  (void)stream(link, sim.q_rad(), 12, seq);
  CHECK(wait_for([&] { return sim.servo_log().size() >= before + 3; }, 0.5));
  CHECK(link.fault() == LinkFault::kNone);
}

TEST_CASE("every V4 ServoJ is acknowledged, a missing acknowledgement latches a fault", "[link]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotLinkConfig lc = link_config(sim, dobot::Dialect::kV4);
  lc.servo_ack_timeout_s = 0.1;
  DobotTcpLink link(lc);
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  std::uint64_t seq = 0;
  (void)stream(link, sim.config().q0_rad, 20, seq);
  REQUIRE(wait_for([&] { return link.stats().servo_acked == link.stats().servo_sent; }, 0.5));
  CHECK(link.stats().servo_sent > 0);
  CHECK(link.fault() == LinkFault::kNone);
  sim.inject_missing_acks(1);
  (void)stream(link, sim.q_rad(), 10, seq);
  REQUIRE(wait_for([&] { return link.fault() != LinkFault::kNone; }, 1.0));
  CHECK(sim.stats().acks_dropped == 1);
  CHECK(link.fault() == LinkFault::kStreamCorrupt);
  CHECK(link.last_error().find("no reply to a ServoJ within 0.1") != std::string::npos);
  // Later acknowledgements do not hide the missing one: the fault stays latched.
  (void)stream(link, sim.q_rad(), 5, seq);
  CHECK(link.fault() == LinkFault::kStreamCorrupt);
  REQUIRE(wait_for([&] { return link.connected(); }, 1.0));
  REQUIRE(activate_ok(link));
  (void)stream(link, sim.q_rad(), 20, seq);
  sleep_s(0.15);
  CHECK(link.fault() == LinkFault::kNone);
}

TEST_CASE("a V3 ServoJ needs no acknowledgement", "[link]") {
  DobotControllerSim sim(sim_config(dobot::Dialect::kV3));
  std::string error;
  REQUIRE(sim.start(error));
  DobotLinkConfig lc = link_config(sim, dobot::Dialect::kV3);
  lc.servo_ack_timeout_s = 0.05;
  DobotTcpLink link(lc);
  REQUIRE(link.init(error));
  REQUIRE(activate_ok(link));
  sim.inject_missing_acks(5);  // nothing to drop: V3 answers a success with nothing
  std::uint64_t seq = 0;
  (void)stream(link, sim.config().q0_rad, 40, seq);
  sleep_s(0.1);
  CHECK(link.stats().servo_sent > 0);
  CHECK(link.stats().servo_acked == 0);
  CHECK(link.fault() == LinkFault::kNone);
}

TEST_CASE("a cause latched by read() is never shown with another cause's text", "[link]") {
  // read() latches kRobotAlarm without a text (it may not allocate); a reader that sees the cause
  // must get that cause's description, not an older or empty message.
  DobotControllerSim sim(sim_config(dobot::Dialect::kV4));
  std::string error;
  REQUIRE(sim.start(error));
  DobotTcpLink link(link_config(sim, dobot::Dialect::kV4));
  REQUIRE(link.init(error));
  for (int round = 0; round < 10; ++round) {
    INFO("round " << round);
    REQUIRE(activate_ok(link));
    CHECK(link.last_error().empty());
    sim.raise_alarm(22);
    RobotFeedback fb;
    REQUIRE(wait_for(
        [&] {
          (void)link.read(mono_ns(), fb);
          return link.fault() != LinkFault::kNone;
        },
        1.0));
    const LinkFault f = link.fault();
    const std::string text = link.last_error();
    CHECK(f == LinkFault::kRobotAlarm);
    CHECK(text.find("alarm") != std::string::npos);
  }
}
