#include "hal_host/dobot_controller_sim.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <ctime>
#include <deque>
#include <mutex>
#include <numbers>
#include <thread>

#include "control/cr10_model.hpp"
#include "control/kinematics.hpp"
#include "hal_codec/dobot_frame.hpp"
#include "hal_codec/dobot_reply.hpp"
#include "hal_codec/dobot_request.hpp"
#include "hal_host/xoshiro256.hpp"
#include "platform/clock.hpp"

namespace cr10::hal {
namespace {

namespace dobot = cr10::hal::dobot;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kDegToRad = std::numbers::pi / 180.0;

std::uint64_t unix_ms() {
  return static_cast<std::uint64_t>(platform::realtime_ns() / 1'000'000);
}

std::int64_t to_ns(double s) {
  return static_cast<std::int64_t>(std::llround(s * 1e9));
}

// Raw RobotMode values (V3 and V4 agree on these).
constexpr int kModePowerOff = 3;
constexpr int kModeDisabled = 4;
constexpr int kModeEnable = 5;
constexpr int kModeRunning = 7;
constexpr int kModeError = 9;

enum class Port : std::uint8_t { kDashboard, kMotion, kFeedback };

struct Client {
  int fd = -1;
  Port port = Port::kDashboard;
  dobot::RequestFramer framer;
  std::string out;  // pending bytes
};

struct DelayedReply {
  std::int64_t due_ns = 0;
  int fd = -1;
  std::string text;
};

int listen_on(const std::string& address, int port, std::string& error) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    error = std::string("socket: ") + std::strerror(errno);
    return -1;
  }
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof(one));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::inet_pton(AF_INET, address.c_str(), &addr.sin_addr) != 1) {
    error = "bad bind address '" + address + "'";
    ::close(fd);
    return -1;
  }
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 || ::listen(fd, 8) != 0) {
    error = address + ":" + std::to_string(port) + ": " + std::strerror(errno);
    ::close(fd);
    return -1;
  }
  return fd;
}

int bound_port(int fd) {
  sockaddr_in addr{};
  socklen_t len = sizeof(addr);
  if (::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    return -1;
  }
  return ntohs(addr.sin_port);
}

// x, y, z [mm], rx, ry, rz [deg], Euler X -> Y -> Z about fixed axes (R = Rz·Ry·Rx), as the
// Dobot guides define the Cartesian pose.
std::array<double, 6> pose_to_dobot(const control::Pose& pose) {
  const control::Mat3 r = pose.linear();
  const control::Vec3 t = pose.translation();
  const double ry = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  const double rx = std::atan2(r(2, 1), r(2, 2));
  const double rz = std::atan2(r(1, 0), r(0, 0));
  return {t.x() * 1000.0, t.y() * 1000.0, t.z() * 1000.0,
          rx * kRadToDeg, ry * kRadToDeg, rz * kRadToDeg};
}

}  // namespace

struct DobotControllerSim::Impl {
  explicit Impl(DobotSimConfig c)
      : cfg(std::move(c)),
        model(prepared(control::default_cr10_model())),
        plant(model, cfg.plant),
        rng(cfg.seed) {
    if (cfg.servo_t_min_s < 0.0) {
      cfg.servo_t_min_s = cfg.dialect == dobot::Dialect::kV3 ? 0.02 : 0.004;
    }
  }

  static control::Cr10Model prepared(control::Cr10Model m) {
    m.prepare();
    return m;
  }

  DobotSimConfig cfg;
  control::Cr10Model model;
  Cr10Plant plant;  // the state the frames report is plant.measured()
  Xoshiro256 rng;   // garbage bytes

  mutable std::mutex mu;
  std::thread thread;
  std::atomic<bool> running{false};
  int wake_pipe[2] = {-1, -1};

  int dash_listen = -1;
  int motion_listen = -1;
  int fb_listen = -1;
  int dash_port = -1;
  int mot_port = -1;
  int fb_port = -1;
  std::vector<Client> clients;
  std::deque<DelayedReply> delayed;

  // Robot state (under mu).
  int mode = kModeDisabled;
  int mode_before_alarm = kModeDisabled;
  int alarm_id = 0;
  std::int64_t enable_at_ns = 0;
  std::int64_t power_at_ns = 0;
  std::int64_t last_servo_ns = 0;
  std::int64_t start_ns = 0;
  bool dropped_once = false;
  bool alarm_raised_once = false;
  bool feedback_paused = false;
  std::size_t misalign_pending = 0;
  bool corrupt_pending = false;
  std::size_t truncate_pending = 0;  // frames still to cut
  std::size_t truncate_keep = 1000;
  std::size_t garbage_acks_pending = 0;
  std::size_t missing_acks_pending = 0;
  std::uint64_t command_id = 0;
  std::uint64_t frame_count = 0;
  JointArray q_target{};
  JointArray interp_from{};
  JointArray interp_to{};
  double interp_duration_s = 0.0;
  double interp_elapsed_s = 0.0;

  std::vector<SimServoRecord> servo_log;
  std::vector<std::string> request_log;
  SimStats stats;

  bool v4() const { return cfg.dialect == dobot::Dialect::kV4; }

  void wake() const {
    if (wake_pipe[1] >= 0) {
      const char c = 'w';
      (void)!::write(wake_pipe[1], &c, 1);
    }
  }

  static void flush(Client& c) {
    while (!c.out.empty() && c.fd >= 0) {
      const ssize_t n = ::send(c.fd, c.out.data(), c.out.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n <= 0) {
        return;
      }
      c.out.erase(0, static_cast<std::size_t>(n));
    }
  }

  Client* find(int fd) {
    for (Client& c : clients) {
      if (c.fd == fd) {
        return &c;
      }
    }
    return nullptr;
  }

  void send_to(int fd, const std::string& text, std::int64_t now) {
    if (cfg.reply_delay_s > 0.0) {
      delayed.push_back({now + to_ns(cfg.reply_delay_s), fd, text});
      return;
    }
    if (Client* c = find(fd)) {
      c->out += text;
      flush(*c);
    }
  }

  void close_client(Client& c) {
    if (c.fd >= 0) {
      ::close(c.fd);
      c.fd = -1;
    }
  }

  void drop_all() {
    for (Client& c : clients) {
      close_client(c);
    }
    clients.clear();
    delayed.clear();
    ++stats.drops;
  }

  std::string reply(std::int32_t code, std::string_view echo) {
    char buf[dobot::ReplyFramer::kCapacity];
    dobot::ReplyWriter w(buf, sizeof(buf), code);
    w.finish(echo);
    return std::string(w.view());
  }

  template <class Fill>
  std::string reply_with(std::string_view echo, Fill&& fill) {
    char buf[dobot::ReplyFramer::kCapacity];
    dobot::ReplyWriter w(buf, sizeof(buf), 0);
    fill(w);
    w.finish(echo);
    return std::string(w.view());
  }

  // Error codes the V3 set lacks are reported as -1 there.
  std::int32_t state_error(std::int32_t v4_code) const { return v4() ? v4_code : -1; }

  // Returns the reply, or an empty string for "no reply" (V3 ServoJ success, "Return: None").
  std::string handle_servoj(const dobot::Request& req, std::int64_t now) {
    const std::string_view echo = req.text;
    if (req.arg_count < 6 || req.arg_count > 9 || req.too_many_args) {
      return reply(-20000, echo);
    }
    SimServoRecord rec;
    for (std::size_t j = 0; j < 6; ++j) {
      const dobot::RequestArg& a = req.args[j];
      double v = 0.0;
      if (!a.key.empty() || !dobot::parse_real(a.value, v)) {
        return reply(-30001 - static_cast<std::int32_t>(j), echo);
      }
      if (std::fabs(v) > cfg.servo_limit_deg[j]) {
        return reply(-40001 - static_cast<std::int32_t>(j), echo);
      }
      rec.q_deg[j] = v;
    }
    const std::string_view look_key = dobot::lookahead_key(cfg.dialect);
    for (std::size_t i = 6; i < req.arg_count; ++i) {
      const dobot::RequestArg& a = req.args[i];
      const auto opt = static_cast<std::int32_t>(i - 5);  // 1-based optional index
      // V3 has no -5000X/-6000X codes; the sim reports -4000X at the parameter's position there.
      const std::int32_t type_err = v4() ? -50000 - opt : -30001 - static_cast<std::int32_t>(i);
      const std::int32_t range_err = v4() ? -60000 - opt : -40001 - static_cast<std::int32_t>(i);
      std::size_t slot = i - 6;  // positional: t, look-ahead, gain
      if (!a.key.empty()) {
        if (dobot::iequals(a.key, "t")) {
          slot = 0;
        } else if (dobot::iequals(a.key, look_key)) {
          slot = 1;
        } else if (dobot::iequals(a.key, "gain")) {
          slot = 2;
        } else {
          return reply(type_err, echo);
        }
      }
      double v = 0.0;
      if (!dobot::parse_real(a.value, v)) {
        return reply(type_err, echo);
      }
      if (slot == 0) {
        if (v < cfg.servo_t_min_s - 1e-12 || v > 3600.0) {
          return reply(range_err, echo);
        }
        rec.t_s = v;
        rec.t_given = true;
      } else if (slot == 1) {
        if (v < 20.0 || v > 100.0) {
          return reply(range_err, echo);
        }
        rec.lookahead = v;
      } else {
        if (v < 200.0 || v > 1000.0) {
          return reply(range_err, echo);
        }
        rec.gain = v;
      }
    }
    if (mode == kModeError) {
      return reply(state_error(-2), echo);
    }
    if (mode == kModePowerOff) {
      return reply(state_error(-4), echo);
    }
    if (mode != kModeEnable && mode != kModeRunning) {
      return reply(-1, echo);
    }
    rec.receive_time_ns = now;
    rec.text = std::string(req.text);
    interp_from = q_target;
    for (std::size_t j = 0; j < 6; ++j) {
      interp_to[j] = rec.q_deg[j] * kDegToRad;
    }
    interp_duration_s = rec.t_s;
    interp_elapsed_s = 0.0;
    mode = kModeRunning;
    last_servo_ns = now;
    ++command_id;
    ++stats.servoj_accepted;
    if (servo_log.size() < 100000) {
      servo_log.push_back(std::move(rec));
    }
    if (!v4()) {
      return {};
    }
    return reply_with(echo, [this](dobot::ReplyWriter& w) {
      w.value_int(static_cast<std::int64_t>(command_id));
    });
  }

  std::string handle(const dobot::Request& req, Port port, std::int64_t now) {
    const std::string_view echo = req.text;
    const std::string_view n = req.name;
    auto is = [n](std::string_view name) { return dobot::iequals(n, name); };
    // V3: motion commands live on 30003, dashboard commands on 29999.
    const bool motion_cmd = is("ServoJ") || is("ServoP") || is("MovJ") || is("MovL") ||
                            is("MoveJog") || is("JointMovJ");
    if (!v4() && ((port == Port::kMotion) != motion_cmd)) {
      return reply(-10000, echo);
    }
    if (is("ServoJ")) {
      return handle_servoj(req, now);
    }
    if (is("ClearError")) {
      if (mode == kModeError) {
        mode = mode_before_alarm == kModeRunning ? kModeEnable : mode_before_alarm;
        alarm_id = 0;
      }
      return reply(0, echo);
    }
    if (is("EnableRobot")) {
      if (req.arg_count != 0 && req.arg_count != 1 && req.arg_count != 4 && req.arg_count != 5) {
        return reply(-20000, echo);
      }
      if (mode == kModePowerOff) {
        return reply(state_error(-4), echo);
      }
      if (mode == kModeError) {
        return reply(state_error(-2), echo);
      }
      if (cfg.enable == SimEnableBehaviour::kReject) {
        return reply(-1, echo);
      }
      if (cfg.enable == SimEnableBehaviour::kNormal && mode == kModeDisabled) {
        enable_at_ns = now + to_ns(cfg.enable_delay_s);
      }
      return reply(0, echo);
    }
    if (is("DisableRobot")) {
      if (mode != kModePowerOff && mode != kModeError) {
        mode = kModeDisabled;
      }
      enable_at_ns = 0;
      return reply(0, echo);
    }
    if (is("PowerOn")) {
      if (mode == kModePowerOff) {
        power_at_ns = now + to_ns(cfg.power_on_time_s);
      }
      return reply(0, echo);
    }
    if (is("RobotMode")) {
      return reply_with(echo, [this](dobot::ReplyWriter& w) { w.value_int(mode); });
    }
    if (is("GetAngle")) {
      const JointArray q = plant.measured(0).q_rad;
      return reply_with(echo, [&q](dobot::ReplyWriter& w) {
        for (const double v : q) {
          w.value(v * kRadToDeg);
        }
      });
    }
    if (is("GetPose")) {
      const auto pose = tcp_pose_dobot(plant.measured(0).q_rad);
      return reply_with(echo, [&pose](dobot::ReplyWriter& w) {
        for (const double v : pose) {
          w.value(v);
        }
      });
    }
    if (is("GetErrorID")) {
      const std::string ids = alarm_id != 0 ? std::to_string(alarm_id) : std::string();
      return reply_with(
          echo, [&ids](dobot::ReplyWriter& w) { w.raw("[[" + ids + "],[],[],[],[],[],[]]"); });
    }
    if (is("GetCurrentCommandID") && v4()) {
      return reply_with(echo, [this](dobot::ReplyWriter& w) {
        w.value_int(static_cast<std::int64_t>(command_id));
      });
    }
    if (is("RequestControl") && v4()) {
      cfg.not_tcp_mode = false;
      return reply(0, echo);
    }
    if (is("EmergencyStop")) {
      raise_alarm_locked(1);
      return reply(0, echo);
    }
    if (is("Stop") || is("Pause") || is("Continue") || is("SpeedFactor") || is("Sync")) {
      return reply(0, echo);
    }
    return reply(-10000, echo);
  }

  std::array<double, 6> tcp_pose_dobot(const JointArray& q) const {
    control::Vec6 qv;
    for (std::size_t j = 0; j < 6; ++j) {
      qv(static_cast<Eigen::Index>(j)) = q[j];
    }
    return pose_to_dobot(control::tcp_pose(model, qv));
  }

  void raise_alarm_locked(int id) {
    if (mode != kModeError) {
      mode_before_alarm = mode;
    }
    mode = kModeError;
    alarm_id = id;
    enable_at_ns = 0;
  }

  void on_request(Client& c, std::string_view text, std::int64_t now) {
    ++stats.requests;
    if (request_log.size() < 100000) {
      request_log.emplace_back(text);
    }
    if (cfg.not_tcp_mode && c.port != Port::kFeedback) {
      // Sent without a terminator: the guides show none.
      const bool request_control =
          text.size() >= 14 && dobot::iequals(text.substr(0, 14), "RequestControl");
      if (!(request_control && v4())) {
        send_to(c.fd, std::string(dobot::kNotTcpModeText), now);
        return;
      }
    }
    dobot::Request req;
    std::string answer;
    if (!dobot::parse_request(text, req)) {
      answer = reply(-10000, text);
    } else {
      const std::uint64_t rejected_before = stats.servoj_accepted;
      answer = handle(req, c.port, now);
      if (dobot::iequals(req.name, "ServoJ")) {
        if (stats.servoj_accepted == rejected_before) {
          ++stats.servoj_rejected;
        } else if (garbage_acks_pending > 0) {
          --garbage_acks_pending;
          ++stats.acks_garbled;
          answer = garbage_reply();
        } else if (missing_acks_pending > 0 && v4()) {
          --missing_acks_pending;
          ++stats.acks_dropped;
          answer.clear();
        }
      }
    }
    if (!answer.empty()) {
      send_to(c.fd, answer, now);
    }
  }

  char random_byte() { return static_cast<char>(rng.next() >> 56U); }

  // Bytes no reply can start with (0xFF is no digit), ended by ';' so a framer delivers them.
  std::string garbage_reply() {
    std::string g(1, static_cast<char>(0xFF));
    for (auto i = rng.uniform_int(4, 40); i > 0; --i) {
      const char b = random_byte();
      g.push_back(b == ';' ? '?' : b);
    }
    g.push_back(';');
    return g;
  }

  void read_client(Client& c, std::int64_t now) {
    char buf[4096];
    for (;;) {
      const ssize_t n = ::recv(c.fd, buf, sizeof(buf), MSG_DONTWAIT);
      if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
        close_client(c);
        return;
      }
      if (n < 0) {
        return;
      }
      if (c.port == Port::kFeedback) {
        continue;  // feedback ports ignore input
      }
      now = platform::monotonic_ns();  // the requests in these bytes arrived now
      const char* p = buf;
      const char* end = buf + n;
      std::string_view text;
      for (;;) {
        const auto r = c.framer.feed(p, end, text);
        if (r == dobot::RequestFramer::Result::kNeedMore) {
          break;
        }
        if (r == dobot::RequestFramer::Result::kRequest) {
          on_request(c, text, now);
          if (c.fd < 0) {
            return;
          }
        }
      }
    }
  }

  void accept_on(int listen_fd, Port port) {
    for (;;) {
      const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
      if (fd < 0) {
        return;
      }
      const int one = 1;
      ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
      if (port != Port::kFeedback) {
        // 29999 (and the V3 motion port) accept one client at a time: refuse a second one.
        // A client that has gone away but not yet been noticed does not count.
        for (Client& c : clients) {
          char probe = 0;
          if (c.port == port && c.fd >= 0 &&
              ::recv(c.fd, &probe, 1, MSG_PEEK | MSG_DONTWAIT) == 0) {
            close_client(c);
          }
        }
        const bool busy = std::any_of(clients.begin(), clients.end(), [port](const Client& c) {
          return c.port == port && c.fd >= 0;
        });
        if (busy) {
          ::close(fd);
          ++stats.dashboard_refused;
          continue;
        }
      }
      ++stats.accepted_connections;
      Client c;
      c.fd = fd;
      c.port = port;
      if (port == Port::kFeedback && cfg.start_mid_frame) {
        std::array<std::uint8_t, dobot::kFrameSize> bytes{};
        build_frame(bytes.data(), unix_ms());
        c.out.assign(reinterpret_cast<const char*>(bytes.data()) + 700, dobot::kFrameSize - 700);
      }
      clients.push_back(std::move(c));
      flush(clients.back());
    }
  }

  void build_frame(std::uint8_t* bytes, std::uint64_t ts_ms) {
    dobot::FeedbackFrame f;
    const RobotFeedback sensed = plant.measured(0);
    const JointArray& q = sensed.q_rad;
    const JointArray& qd = sensed.qd_radps;
    const JointArray& tau = sensed.tau_nm;
    for (std::size_t j = 0; j < 6; ++j) {
      f.q_actual_deg[j] = q[j] * kRadToDeg;
      f.qd_actual_degps[j] = qd[j] * kRadToDeg;
      f.q_target_deg[j] = q_target[j] * kRadToDeg;
      f.m_actual[j] = tau[j];
      f.joint_modes[j] = 8.0;  // position mode
    }
    f.tool_vector_actual = tcp_pose_dobot(q);
    f.tool_vector_target = tcp_pose_dobot(q_target);
    f.robot_mode = static_cast<std::uint64_t>(mode);
    f.timestamp_ms = ts_ms;
    f.run_time_ms = static_cast<std::uint64_t>((platform::monotonic_ns() - start_ns) / 1'000'000);
    f.speed_scaling = 1.0;
    f.enable_status = (mode == kModeEnable || mode == kModeRunning) ? 1 : 0;
    f.running_status = mode == kModeRunning ? 1 : 0;
    f.error_status = mode == kModeError ? 1 : 0;
    f.robot_type = cfg.robot_type;
    f.current_command_id = command_id;
    f.velocity_ratio = 100;
    f.acceleration_ratio = 100;
    encode_frame(f, bytes);
  }

  void tick(double dt, std::int64_t now) {
    // State machine timers.
    if (enable_at_ns != 0 && now >= enable_at_ns && mode == kModeDisabled) {
      mode = kModeEnable;
      enable_at_ns = 0;
    }
    if (power_at_ns != 0 && now >= power_at_ns && mode == kModePowerOff) {
      mode = kModeDisabled;
      power_at_ns = 0;
    }
    if (mode == kModeRunning &&
        now - last_servo_ns > to_ns(std::max(cfg.idle_after_s, interp_duration_s))) {
      mode = kModeEnable;
    }
    if (cfg.alarm_after_s > 0.0 && !alarm_raised_once &&
        now - start_ns >= to_ns(cfg.alarm_after_s)) {
      alarm_raised_once = true;
      raise_alarm_locked(22);
    }
    if (cfg.drop_after_s > 0.0 && !dropped_once && now - start_ns >= to_ns(cfg.drop_after_s)) {
      dropped_once = true;
      drop_all();
    }
    // ServoJ: move the target linearly to the commanded point over t, the plant follows.
    if (mode == kModeRunning || mode == kModeEnable) {
      if (interp_duration_s > 0.0 && interp_elapsed_s < interp_duration_s) {
        interp_elapsed_s = std::min(interp_elapsed_s + dt, interp_duration_s);
        const double s = interp_elapsed_s / interp_duration_s;
        for (std::size_t j = 0; j < 6; ++j) {
          q_target[j] = interp_from[j] + (interp_to[j] - interp_from[j]) * s;
        }
      }
      plant.set_target(q_target);
    } else {
      q_target = plant.q_rad();  // disabled or in alarm: brakes hold, the target follows
      plant.set_target(q_target);
      interp_duration_s = 0.0;
    }
    plant.step(dt);

    if (feedback_paused) {
      return;
    }
    ++frame_count;
    std::array<std::uint8_t, dobot::kFrameSize> bytes{};
    build_frame(bytes.data(), unix_ms());
    if (cfg.corrupt_every_n_frames > 0 &&
        frame_count % static_cast<std::uint64_t>(cfg.corrupt_every_n_frames) == 0) {
      corrupt_pending = true;
    }
    if (corrupt_pending) {
      bytes[dobot::offset::kTestValue] ^= 0x5AU;
      corrupt_pending = false;
    }
    std::string garbage;
    if (cfg.misalign_every_n_frames > 0 &&
        frame_count % static_cast<std::uint64_t>(cfg.misalign_every_n_frames) == 0) {
      misalign_pending += 37;
    }
    if (misalign_pending > 0) {
      for (std::size_t i = 0; i < misalign_pending; ++i) {
        garbage.push_back(random_byte());
      }
      misalign_pending = 0;
    }
    std::size_t frame_len = bytes.size();
    if (cfg.truncate_every_n_frames > 0 &&
        frame_count % static_cast<std::uint64_t>(cfg.truncate_every_n_frames) == 0) {
      truncate_pending = std::max<std::size_t>(truncate_pending, 1);
      truncate_keep = cfg.truncate_keep_bytes;
    }
    if (truncate_pending > 0) {
      --truncate_pending;
      frame_len = std::clamp<std::size_t>(truncate_keep, 1, dobot::kFrameSize - 1);
      ++stats.frames_truncated;
    }
    const std::string_view frame(reinterpret_cast<const char*>(bytes.data()), frame_len);
    for (Client& c : clients) {
      if (c.port != Port::kFeedback || c.fd < 0) {
        continue;
      }
      if (c.out.size() > 64 * dobot::kFrameSize) {
        close_client(c);  // a reader that does not keep up is dropped
        continue;
      }
      c.out += garbage;
      c.out += frame;
      flush(c);
    }
    ++stats.frames_sent;
  }

  void run() {
    const std::int64_t period_ns = to_ns(cfg.feedback_period_s);
    std::int64_t next_frame = platform::monotonic_ns() + period_ns;
    std::vector<pollfd> fds;
    while (running.load(std::memory_order_acquire)) {
      std::int64_t now = platform::monotonic_ns();
      std::int64_t wake_at = next_frame;
      {
        const std::lock_guard<std::mutex> lock(mu);
        for (const DelayedReply& d : delayed) {
          wake_at = std::min(wake_at, d.due_ns);
        }
        fds.clear();
        fds.push_back({wake_pipe[0], POLLIN, 0});
        fds.push_back({dash_listen, POLLIN, 0});
        fds.push_back({fb_listen, POLLIN, 0});
        fds.push_back({motion_listen, static_cast<short>(motion_listen >= 0 ? POLLIN : 0), 0});
        for (const Client& c : clients) {
          fds.push_back({c.fd, static_cast<short>(POLLIN | (c.out.empty() ? 0 : POLLOUT)), 0});
        }
      }
      const std::int64_t wait_ns = std::max<std::int64_t>(0, wake_at - now);
      const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000),
                        static_cast<long>(wait_ns % 1'000'000'000)};
      ::ppoll(fds.data(), fds.size(), &ts, nullptr);
      now = platform::monotonic_ns();
      const std::lock_guard<std::mutex> lock(mu);
      if ((fds[0].revents & POLLIN) != 0) {
        char drain[64];
        while (::read(wake_pipe[0], drain, sizeof(drain)) > 0) {
        }
      }
      if ((fds[1].revents & POLLIN) != 0) {
        accept_on(dash_listen, Port::kDashboard);
      }
      if ((fds[2].revents & POLLIN) != 0) {
        accept_on(fb_listen, Port::kFeedback);
      }
      if (motion_listen >= 0 && (fds[3].revents & POLLIN) != 0) {
        accept_on(motion_listen, Port::kMotion);
      }
      for (std::size_t i = 4; i < fds.size(); ++i) {
        Client* c = find(fds[i].fd);
        if (c == nullptr || fds[i].revents == 0) {
          continue;
        }
        if ((fds[i].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
          read_client(*c, now);
        }
        if (c->fd >= 0) {
          flush(*c);
        }
      }
      while (!delayed.empty() && delayed.front().due_ns <= now) {
        if (Client* c = find(delayed.front().fd)) {
          c->out += delayed.front().text;
          flush(*c);
        }
        delayed.pop_front();
      }
      clients.erase(
          std::remove_if(clients.begin(), clients.end(), [](const Client& c) { return c.fd < 0; }),
          clients.end());
      if (now >= next_frame) {
        tick(cfg.feedback_period_s, now);
        next_frame += period_ns;
        if (now >= next_frame) {
          // Late: skip the missed frames instead of sending a burst.
          const std::int64_t missed = (now - next_frame) / period_ns + 1;
          next_frame += missed * period_ns;
        }
      }
    }
  }
};

DobotControllerSim::DobotControllerSim(DobotSimConfig cfg)
    : impl_(std::make_unique<Impl>(std::move(cfg))) {}

DobotControllerSim::~DobotControllerSim() {
  stop();
}

const DobotSimConfig& DobotControllerSim::config() const noexcept {
  return impl_->cfg;
}

bool DobotControllerSim::start(std::string& error) {
  Impl& m = *impl_;
  if (m.running.load()) {
    error = "already started";
    return false;
  }
  if (!(m.cfg.feedback_period_s >= 0.001 && m.cfg.feedback_period_s <= 1.0)) {
    error = "feedback_period_s must be in [0.001, 1] s";
    return false;
  }
  if (::pipe2(m.wake_pipe, O_NONBLOCK | O_CLOEXEC) != 0) {
    error = std::string("pipe: ") + std::strerror(errno);
    return false;
  }
  m.dash_listen = listen_on(m.cfg.bind_address, m.cfg.dashboard_port, error);
  if (m.dash_listen < 0) {
    error = "dashboard port: " + error;
    stop();
    return false;
  }
  m.fb_listen = listen_on(m.cfg.bind_address, m.cfg.feedback_port, error);
  if (m.fb_listen < 0) {
    error = "feedback port: " + error;
    stop();
    return false;
  }
  if (m.cfg.dialect == dobot::Dialect::kV3) {
    m.motion_listen = listen_on(m.cfg.bind_address, m.cfg.motion_port, error);
    if (m.motion_listen < 0) {
      error = "motion port: " + error;
      stop();
      return false;
    }
    m.mot_port = bound_port(m.motion_listen);
  }
  m.dash_port = bound_port(m.dash_listen);
  m.fb_port = bound_port(m.fb_listen);
  m.plant.reset(m.cfg.q0_rad);
  m.q_target = m.cfg.q0_rad;
  m.mode = m.cfg.start_powered_off ? kModePowerOff : kModeDisabled;
  m.start_ns = platform::monotonic_ns();
  m.running.store(true, std::memory_order_release);
  m.thread = std::thread([&m] { m.run(); });
  return true;
}

void DobotControllerSim::stop() {
  Impl& m = *impl_;
  m.running.store(false, std::memory_order_release);
  m.wake();
  if (m.thread.joinable()) {
    m.thread.join();
  }
  const std::lock_guard<std::mutex> lock(m.mu);
  for (Client& c : m.clients) {
    m.close_client(c);
  }
  m.clients.clear();
  for (int* fd :
       {&m.dash_listen, &m.fb_listen, &m.motion_listen, &m.wake_pipe[0], &m.wake_pipe[1]}) {
    if (*fd >= 0) {
      ::close(*fd);
      *fd = -1;
    }
  }
}

int DobotControllerSim::dashboard_port() const {
  return impl_->dash_port;
}
int DobotControllerSim::motion_port() const {
  return impl_->mot_port;
}
int DobotControllerSim::feedback_port() const {
  return impl_->fb_port;
}

void DobotControllerSim::drop_connections() {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->drop_all();
}

void DobotControllerSim::inject_misalign(std::size_t bytes) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->misalign_pending += bytes;
}

void DobotControllerSim::inject_corrupt_frame() {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->corrupt_pending = true;
}

void DobotControllerSim::inject_truncated_frames(std::size_t keep_bytes, std::size_t count) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->truncate_keep = keep_bytes;
  impl_->truncate_pending += count;
}

void DobotControllerSim::inject_garbage_acks(std::size_t count) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->garbage_acks_pending += count;
}

void DobotControllerSim::inject_missing_acks(std::size_t count) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->missing_acks_pending += count;
}

void DobotControllerSim::raise_alarm(int alarm_id) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->raise_alarm_locked(alarm_id);
}

void DobotControllerSim::disable_robot() {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  if (impl_->mode != kModePowerOff && impl_->mode != kModeError) {
    impl_->mode = kModeDisabled;
  }
  impl_->enable_at_ns = 0;
}

void DobotControllerSim::set_enable_behaviour(SimEnableBehaviour b) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->cfg.enable = b;
}

void DobotControllerSim::set_not_tcp_mode(bool on) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->cfg.not_tcp_mode = on;
}

void DobotControllerSim::set_reply_delay(double seconds) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->cfg.reply_delay_s = std::max(0.0, seconds);
}

void DobotControllerSim::set_feedback_paused(bool paused) {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->feedback_paused = paused;
}

int DobotControllerSim::robot_mode() const {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->mode;
}

std::vector<SimServoRecord> DobotControllerSim::servo_log() const {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->servo_log;
}

std::vector<std::string> DobotControllerSim::request_log() const {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->request_log;
}

SimStats DobotControllerSim::stats() const {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->stats;
}

JointArray DobotControllerSim::q_rad() const {
  const std::lock_guard<std::mutex> lock(impl_->mu);
  return impl_->plant.measured(0).q_rad;
}

}  // namespace cr10::hal
