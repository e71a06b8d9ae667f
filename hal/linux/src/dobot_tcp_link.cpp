#include "hal_linux/dobot_tcp_link.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <initializer_list>
#include <mutex>
#include <numbers>
#include <thread>

#include "hal_codec/dobot_reply.hpp"
#include "platform/clock.hpp"
#include "platform/seqlock.hpp"

namespace cr10::hal {
namespace {

namespace dobot = cr10::hal::dobot;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr double kDegToRad = std::numbers::pi / 180.0;

std::int64_t to_ns(double s) noexcept {
  return static_cast<std::int64_t>(std::llround(s * 1e9));
}

// EAGAIN/EWOULDBLOCK/EINTR: try again later, the socket is fine.
bool transient_errno() noexcept {
  const int e = errno;
  return e == EAGAIN || e == EINTR || e == EWOULDBLOCK;
}

void close_fd(int& fd) noexcept {
  if (fd >= 0) {
    ::close(fd);
    fd = -1;
  }
}

// Sets `out` to the concatenation of `parts` without a temporary string: into a string whose
// capacity was reserved (the I/O thread's texts), a fault or reconnect message allocates nothing.
void set_text(std::string& out, std::initializer_list<std::string_view> parts) {
  out.clear();
  for (const std::string_view p : parts) {
    out.append(p);
  }
}

// Non-blocking TCP connect within timeout_s; the socket stays non-blocking with TCP_NODELAY.
// A numeric IPv4 host is used as is (getaddrinfo allocates, and reconnects run on the I/O thread).
int connect_tcp(const std::string& host, int port, double timeout_s, std::string& error) {
  sockaddr_in numeric{};
  if (::inet_pton(AF_INET, host.c_str(), &numeric.sin_addr) == 1) {
    numeric.sin_family = AF_INET;
    numeric.sin_port = htons(static_cast<std::uint16_t>(port));
  }
  addrinfo numeric_ai{};
  numeric_ai.ai_family = AF_INET;
  numeric_ai.ai_socktype = SOCK_STREAM;
  numeric_ai.ai_addr = reinterpret_cast<sockaddr*>(&numeric);
  numeric_ai.ai_addrlen = sizeof numeric;
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port_text = std::to_string(port);
  const bool resolved = numeric.sin_family == AF_INET;
  const int gai = resolved ? 0 : ::getaddrinfo(host.c_str(), port_text.c_str(), &hints, &res);
  if (resolved) {
    res = &numeric_ai;
  } else if (gai != 0 || res == nullptr) {
    set_text(error, {"cannot resolve '", host, "': ", ::gai_strerror(gai)});
    return -1;
  }
  const auto release = [&res, resolved] {
    if (!resolved) {
      ::freeaddrinfo(res);
    }
  };
  int fd = ::socket(res->ai_family, res->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) {
    set_text(error, {"socket: ", std::strerror(errno)});
    release();
    return -1;
  }
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  int rc = ::connect(fd, res->ai_addr, res->ai_addrlen);
  release();
  if (rc != 0 && errno != EINPROGRESS) {
    set_text(error, {host, ":", port_text, ": ", std::strerror(errno)});
    ::close(fd);
    return -1;
  }
  if (rc != 0) {
    pollfd p{fd, POLLOUT, 0};
    rc = ::poll(&p, 1, static_cast<int>(std::ceil(timeout_s * 1000.0)));
    if (rc <= 0) {
      set_text(error, {host, ":", port_text, ": connect timed out after ",
                       std::to_string(timeout_s), " s"});
      ::close(fd);
      return -1;
    }
    int so_error = 0;
    socklen_t len = sizeof(so_error);
    ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &so_error, &len);
    if (so_error != 0) {
      set_text(error, {host, ":", port_text, ": ", std::strerror(so_error)});
      ::close(fd);
      return -1;
    }
  }
  return fd;
}

// Fixed transmit buffer for one non-blocking socket.
struct TxBuffer {
  std::array<char, 8192> data{};
  std::size_t len = 0;

  bool append(std::string_view s) noexcept {
    if (s.size() > data.size() - len) {
      return false;
    }
    std::memcpy(data.data() + len, s.data(), s.size());
    len += s.size();
    return true;
  }
  // Sends what the socket takes. Returns false on a socket error.
  bool flush(int fd) noexcept {
    while (len > 0) {
      const ssize_t n = ::send(fd, data.data(), len, MSG_NOSIGNAL | MSG_DONTWAIT);
      if (n < 0) {
        return transient_errno();
      }
      const auto sent = static_cast<std::size_t>(n);
      std::memmove(data.data(), data.data() + sent, len - sent);
      len -= sent;
    }
    return true;
  }
};

RobotMode map_mode(std::uint64_t raw, dobot::Dialect dialect) noexcept {
  if (raw >= 1 && raw <= 10) {
    if (raw == 8 && dialect == dobot::Dialect::kV4) {
      return RobotMode::kJog;  // V4 8 = SINGLE_MOVE (jog, RunTo)
    }
    return static_cast<RobotMode>(raw);
  }
  if (raw == 11) {
    // V3 11 = JOG; V4 11 = COLLISION, an error state for streaming.
    return dialect == dobot::Dialect::kV3 ? RobotMode::kJog : RobotMode::kError;
  }
  return RobotMode::kUnknown;
}

bool mode_accepts_servo(RobotMode m) noexcept {
  return m == RobotMode::kEnable || m == RobotMode::kRunning;
}

// What read() sees of one frame.
struct Snapshot {
  RobotFeedback fb{};
  std::uint64_t raw_mode = 0;
  std::uint8_t error_status = 0;
};

}  // namespace

const char* to_string(LinkFault f) noexcept {
  switch (f) {
    case LinkFault::kNone:
      return "none";
    case LinkFault::kConnectionLost:
      return "connection-lost";
    case LinkFault::kFeedbackStale:
      return "feedback-stale";
    case LinkFault::kServoRejected:
      return "servo-rejected";
    case LinkFault::kRobotError:
      return "robot-error";
    case LinkFault::kBadCommand:
      return "bad-command";
    case LinkFault::kNotTcpMode:
      return "not-tcp-mode";
    case LinkFault::kServoAckMissing:
      return "servo-ack-missing";
    case LinkFault::kGarbageReply:
      return "garbage-reply";
  }
  return "?";
}

namespace {

// The text of a cause latched without one (by read() or write(), which cannot allocate).
std::string describe_fault(LinkFault f, const DobotLinkConfig& cfg) {
  switch (f) {
    case LinkFault::kNone:
      return {};
    case LinkFault::kConnectionLost:
      return "the connection to the controller was lost";
    case LinkFault::kFeedbackStale:
      return "no feedback frame for " + std::to_string(cfg.feedback_stale_s) + " s";
    case LinkFault::kServoRejected:
      return "the controller rejected a ServoJ";
    case LinkFault::kRobotError:
      return "the robot reports an alarm, error or collision, or left the enabled state while "
             "streaming";
    case LinkFault::kBadCommand:
      return "a non-finite joint target was written";
    case LinkFault::kNotTcpMode:
      return "controller answered 'Control Mode Is Not Tcp' while streaming";
    case LinkFault::kServoAckMissing:
      return "no reply to a ServoJ within " + std::to_string(cfg.servo_ack_timeout_s) + " s";
    case LinkFault::kGarbageReply:
      return "a reply on the command port was not a Dobot reply";
  }
  return to_string(f);
}

// Printable excerpt of a reply for a message (non-printable bytes as \xNN, at most 48 bytes).
std::string excerpt(std::string_view text) {
  std::string out;
  for (std::size_t i = 0; i < text.size() && i < 48; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out.push_back(static_cast<char>(c));
    } else {
      char hex[8];
      std::snprintf(hex, sizeof(hex), "\\x%02X", c);
      out += hex;
    }
  }
  if (text.size() > 48) {
    out += "...";
  }
  return out;
}

}  // namespace

struct DobotTcpLink::Impl {
  explicit Impl(DobotLinkConfig c) : cfg(std::move(c)) {
    label = "tcp:" + cfg.host + " (" + dobot::to_string(cfg.dialect) + ")";
    // The texts the I/O thread writes on faults and reconnects: reserved here, so that those
    // paths allocate nothing (tests/functional/test_noalloc_links.cpp).
    diag.reserve(kTextCapacity);
    fault_text.reserve(kTextCapacity);
    io_error.reserve(kTextCapacity);
    io_text.reserve(kTextCapacity);
    req.reply.reserve(dobot::ReplyFramer::kCapacity);
  }
  static constexpr std::size_t kTextCapacity = 1024;
  std::string io_error;  // I/O thread: the reconnect error
  std::string io_text;   // I/O thread: a fault text being built

  DobotLinkConfig cfg;
  std::string label;
  std::thread io;
  std::atomic<bool> running{false};
  bool started = false;

  // Sockets: owned by init() before the I/O thread starts, then by the I/O thread only.
  int dash_fd = -1;
  int motion_fd = -1;
  int fb_fd = -1;
  TxBuffer dash_tx;
  TxBuffer motion_tx;
  dobot::ReplyFramer dash_framer;
  dobot::ReplyFramer motion_framer;
  dobot::FrameResync resync;
  std::array<std::uint8_t, 16384> rx{};

  // Shared state.
  std::atomic<bool> connected{false};
  std::atomic<bool> armed{false};
  std::atomic<std::uint8_t> fault{static_cast<std::uint8_t>(LinkFault::kNone)};
  std::atomic<std::int64_t> arm_time_ns{0};
  platform::Seqlock<Snapshot> snapshot;
  platform::Seqlock<dobot::FeedbackFrame> frame_slot;
  platform::Seqlock<ServoCommand> command_slot;
  Snapshot last_snapshot{};  // tick thread's copy, used if a load races a write

  // Counters (written by the I/O thread, except link_faults).
  std::atomic<std::uint64_t> servo_sent{0}, servo_stale{0}, servo_rejected{0}, replies{0},
      unmatched{0}, overflows{0}, connects{0}, connect_failures{0}, link_faults{0}, frames{0},
      resyncs{0}, dropped{0}, truncated{0}, servo_acked{0}, garbage{0};

  // I/O-thread-only servo state.
  std::int64_t last_sent_tick_ns = 0;
  std::uint64_t frame_seq = 0;
  std::int64_t last_frame_rx_ns = 0;
  std::int64_t next_connect_ns = 0;
  double backoff_s = 0.0;

  // V4 ServoJ acknowledgements (I/O thread only): send times of the ServoJ not yet answered, in
  // order (one connection answers in order). Cleared with every new connection.
  static constexpr std::size_t kAckRing = 64;
  std::array<std::int64_t, kAckRing> ack_sent_ns{};
  std::size_t ack_head = 0;
  std::size_t ack_count = 0;
  // A protocol fault found while reading replies, acted on after the read (I/O thread only).
  LinkFault proto_fault = LinkFault::kNone;
  std::string proto_text;

  // Diagnostics (main thread and I/O thread, short critical sections; never the tick): the
  // connection error (diag) and the latched cause's text (fault_text, for fault_text_kind).
  mutable std::mutex diag_mu;
  std::string diag;
  std::string fault_text;
  LinkFault fault_text_kind = LinkFault::kNone;

  // One outstanding dashboard request from the main thread.
  std::mutex req_mu;
  std::condition_variable req_cv;
  struct {
    std::array<char, dobot::kMaxCommandLength> text{};
    std::size_t len = 0;
    std::string name;
    bool pending = false;  // waiting for a reply
    bool sent = false;     // handed to the socket
    bool done = false;     // reply (or failure) available
    bool failed = false;
    std::string reply;
  } req;

  void set_diag(std::string_view text) {
    const std::lock_guard<std::mutex> lock(diag_mu);
    diag = text;
  }

  // Latches a fault with its text (I/O thread; no allocation for texts within kTextCapacity). The
  // cause and its text become visible
  // together: both are written under diag_mu, and last_error() takes diag_mu, so a reader that
  // saw the cause (set inside the critical section) cannot take the lock before the text is in.
  // The first cause wins, and so does its text.
  void latch(LinkFault f, std::string_view text) {
    const std::lock_guard<std::mutex> lock(diag_mu);
    armed.store(false, std::memory_order_release);
    std::uint8_t none = static_cast<std::uint8_t>(LinkFault::kNone);
    if (fault.compare_exchange_strong(none, static_cast<std::uint8_t>(f))) {
      link_faults.fetch_add(1, std::memory_order_relaxed);
      fault_text = text;
      fault_text_kind = f;
    }
  }

  // Latches a fault; the first cause wins until activate() clears it. Any thread, no allocation.
  // It has no text of its own: last_error() describes a cause whose text is not in fault_text
  // (fault_text_kind differs), so a reader never sees this cause with another cause's text.
  void latch(LinkFault f) noexcept {
    armed.store(false, std::memory_order_release);
    std::uint8_t none = static_cast<std::uint8_t>(LinkFault::kNone);
    if (fault.compare_exchange_strong(none, static_cast<std::uint8_t>(f))) {
      link_faults.fetch_add(1, std::memory_order_relaxed);
    }
  }

  bool connect_all(std::string& error) {
    dash_fd = connect_tcp(cfg.host, cfg.dashboard_port, cfg.connect_timeout_s, error);
    if (dash_fd < 0) {
      error.insert(0, "dashboard ");
      return false;
    }
    if (cfg.dialect == dobot::Dialect::kV3) {
      motion_fd = connect_tcp(cfg.host, cfg.motion_port, cfg.connect_timeout_s, error);
      if (motion_fd < 0) {
        error.insert(0, "motion ");
        close_fd(dash_fd);
        return false;
      }
    }
    fb_fd = connect_tcp(cfg.host, cfg.feedback_port, cfg.connect_timeout_s, error);
    if (fb_fd < 0) {
      error.insert(0, "feedback ");
      close_fd(dash_fd);
      close_fd(motion_fd);
      return false;
    }
    dash_tx.len = 0;
    motion_tx.len = 0;
    dash_framer.reset();
    motion_framer.reset();
    resync.reset();
    ack_count = 0;
    proto_fault = LinkFault::kNone;
    set_diag(std::string());
    last_frame_rx_ns = platform::monotonic_ns();
    backoff_s = cfg.reconnect_backoff_min_s;
    connects.fetch_add(1, std::memory_order_relaxed);
    connected.store(true, std::memory_order_release);
    return true;
  }

  void fail_request(const char* why) {
    const std::lock_guard<std::mutex> lock(req_mu);
    if (req.pending) {
      req.failed = true;
      req.done = true;
      req.pending = false;
      req.reply = why;
      req_cv.notify_all();
    }
  }

  void disconnect(LinkFault why, std::string_view text) {
    close_fd(dash_fd);
    close_fd(motion_fd);
    close_fd(fb_fd);
    connected.store(false, std::memory_order_release);
    latch(why, text);
    fail_request("connection lost");
    next_connect_ns = platform::monotonic_ns() + to_ns(backoff_s);
  }

  void publish_frame(const std::uint8_t* bytes, std::int64_t rx_ns) noexcept {
    dobot::FeedbackFrame f;
    if (!dobot::decode_frame(bytes, f)) {
      return;
    }
    Snapshot s;
    for (std::size_t j = 0; j < kJointCount; ++j) {
      s.fb.q_rad[j] = f.q_actual_deg[j] * kDegToRad;
      s.fb.qd_radps[j] = f.qd_actual_degps[j] * kDegToRad;
      s.fb.tau_nm[j] = f.m_actual[j];
    }
    s.fb.receive_time_ns = rx_ns;
    s.fb.sequence = ++frame_seq;
    s.fb.mode = map_mode(f.robot_mode, cfg.dialect);
    s.raw_mode = f.robot_mode;
    s.error_status = f.error_status;
    frame_slot.store(f);
    snapshot.store(s);
    frames.fetch_add(1, std::memory_order_relaxed);
    last_frame_rx_ns = rx_ns;
  }

  // Returns false when the peer closed or the socket failed.
  bool read_feedback() noexcept {
    for (int i = 0; i < 8; ++i) {
      const ssize_t n = ::recv(fb_fd, rx.data(), rx.size(), MSG_DONTWAIT);
      if (n == 0) {
        return false;
      }
      if (n < 0) {
        return transient_errno();
      }
      const std::int64_t now = platform::monotonic_ns();
      const std::uint8_t* p = rx.data();
      const std::uint8_t* end = p + n;
      const std::uint8_t* frame = nullptr;
      while (resync.feed(p, end, frame)) {
        publish_frame(frame, now);
      }
      resyncs.store(resync.resyncs(), std::memory_order_relaxed);
      dropped.store(resync.dropped_bytes(), std::memory_order_relaxed);
      truncated.store(resync.truncated(), std::memory_order_relaxed);
    }
    return true;
  }

  void on_reply(std::string_view text) {
    replies.fetch_add(1, std::memory_order_relaxed);
    dobot::Reply r;
    dobot::parse_reply(text, r);
    const bool servo_reply =
        r.kind == dobot::Reply::Kind::kStandard && dobot::iequals(r.name, "ServoJ");
    if (!servo_reply) {
      const std::lock_guard<std::mutex> lock(req_mu);
      const bool matches =
          req.pending && req.sent &&
          (r.kind != dobot::Reply::Kind::kStandard || dobot::iequals(r.name, req.name));
      if (matches) {
        req.reply.assign(text);
        req.done = true;
        req.pending = false;
        req_cv.notify_all();
        return;
      }
    }
    if (servo_reply && cfg.dialect == dobot::Dialect::kV4) {
      if (ack_count > 0) {
        ack_head = (ack_head + 1) % kAckRing;
        --ack_count;
        servo_acked.fetch_add(1, std::memory_order_relaxed);
      } else {
        unmatched.fetch_add(1, std::memory_order_relaxed);  // an answer to nothing we sent
      }
    }
    if (servo_reply && r.error_id == 0) {
      return;
    }
    if (servo_reply) {
      servo_rejected.fetch_add(1, std::memory_order_relaxed);
      if (armed.load(std::memory_order_acquire)) {
        const dobot::ErrorInfo e = dobot::reply_error(r);
        set_text(io_text, {"ServoJ rejected: ", std::to_string(r.error_id), " (",
                           dobot::describe(e.kind), "): ", text});
        latch(LinkFault::kServoRejected, io_text);
      }
      return;
    }
    if (r.kind == dobot::Reply::Kind::kNotTcpMode && armed.load(std::memory_order_acquire)) {
      latch(LinkFault::kNotTcpMode,
            "controller answered 'Control Mode Is Not Tcp' while streaming");
      return;
    }
    if (r.kind == dobot::Reply::Kind::kMalformed) {
      // Safety-critical: while streaming (or waiting for ServoJ answers) a reply that is no reply
      // may stand in for a ServoJ acknowledgement or rejection: the command channel cannot be
      // trusted. Latched and reconnected by run() after this read.
      garbage.fetch_add(1, std::memory_order_relaxed);
      if ((armed.load(std::memory_order_acquire) || ack_count > 0) &&
          proto_fault == LinkFault::kNone) {
        proto_fault = LinkFault::kGarbageReply;
        proto_text = "garbage reply on the " + std::string(dobot::to_string(cfg.dialect)) +
                     " command port while streaming: '" + excerpt(text) + "'";
      }
      return;
    }
    unmatched.fetch_add(1, std::memory_order_relaxed);
  }

  bool read_replies(int fd, dobot::ReplyFramer& framer) {
    char buf[4096];
    for (int i = 0; i < 8; ++i) {
      const ssize_t n = ::recv(fd, buf, sizeof(buf), MSG_DONTWAIT);
      if (n == 0) {
        return false;
      }
      if (n < 0) {
        return transient_errno();
      }
      const char* p = buf;
      const char* end = buf + n;
      std::string_view reply;
      for (;;) {
        const auto res = framer.feed(p, end, reply);
        if (res == dobot::ReplyFramer::Result::kNeedMore) {
          break;
        }
        if (res == dobot::ReplyFramer::Result::kOverflow) {
          overflows.fetch_add(1, std::memory_order_relaxed);
          continue;
        }
        on_reply(reply);
      }
    }
    return true;
  }

  void service_request() {
    std::unique_lock<std::mutex> lock(req_mu, std::try_to_lock);
    if (!lock.owns_lock() || !req.pending || req.sent) {
      return;
    }
    if (dash_tx.append(std::string_view(req.text.data(), req.len))) {
      req.sent = true;
    }
  }

  void service_servo(std::int64_t now) {
    if (!armed.load(std::memory_order_acquire)) {
      return;
    }
    ServoCommand c;
    if (!command_slot.try_load(c) || c.sequence == 0 || c.tick_time_ns <= last_sent_tick_ns) {
      return;
    }
    const std::int64_t period_ns = to_ns(servo_period_s(cfg));
    const std::int64_t tick_ns = to_ns(cfg.tick_period_s);
    const bool before_arm = c.tick_time_ns < arm_time_ns.load(std::memory_order_acquire);
    if (!before_arm && last_sent_tick_ns != 0 &&
        c.tick_time_ns - last_sent_tick_ns < period_ns - tick_ns / 2) {
      return;  // not yet due (sending every N ticks)
    }
    if (before_arm || now - c.tick_time_ns > period_ns) {
      // Older than one send period: never send a stale target (e.g. after a stall).
      servo_stale.fetch_add(1, std::memory_order_relaxed);
      last_sent_tick_ns = c.tick_time_ns;
      return;
    }
    dobot::ServoJParams p;
    for (std::size_t j = 0; j < kJointCount; ++j) {
      p.q_deg[j] = c.q_rad[j] * kRadToDeg;
    }
    p.t_s = servo_period_s(cfg);
    p.lookahead = cfg.servo_lookahead;
    p.gain = cfg.servo_gain;
    char buf[dobot::kMaxCommandLength];
    const std::size_t n = dobot::format_servoj(cfg.dialect, p, buf, sizeof(buf));
    if (n == 0) {
      latch(LinkFault::kBadCommand);
      return;
    }
    TxBuffer& tx = cfg.dialect == dobot::Dialect::kV3 ? motion_tx : dash_tx;
    if (tx.append(std::string_view(buf, n))) {
      servo_sent.fetch_add(1, std::memory_order_relaxed);
      if (cfg.dialect == dobot::Dialect::kV4) {
        if (ack_count == kAckRing) {
          proto_fault = LinkFault::kServoAckMissing;
          proto_text = std::to_string(kAckRing) + " ServoJ without a reply";
        } else {
          ack_sent_ns[(ack_head + ack_count) % kAckRing] = now;
          ++ack_count;
        }
      }
    }
    last_sent_tick_ns = c.tick_time_ns;
  }

  void run() {
    const std::int64_t stale_ns = to_ns(cfg.feedback_stale_s);
    const std::int64_t ack_timeout_ns = to_ns(cfg.servo_ack_timeout_s);
    const auto poll_ts = timespec{0, static_cast<long>(to_ns(cfg.io_poll_interval_s))};
    while (running.load(std::memory_order_acquire)) {
      std::int64_t now = platform::monotonic_ns();
      if (!connected.load(std::memory_order_acquire)) {
        fail_request("not connected");
        if (now >= next_connect_ns) {
          if (!connect_all(io_error)) {
            connect_failures.fetch_add(1, std::memory_order_relaxed);
            set_text(io_text, {"reconnect failed: ", io_error});
            set_diag(io_text);
            backoff_s = std::min(backoff_s * 2.0, cfg.reconnect_backoff_max_s);
            next_connect_ns = platform::monotonic_ns() + to_ns(backoff_s);
          }
        } else {
          const timespec ts{0, 2'000'000};
          ::nanosleep(&ts, nullptr);
        }
        continue;
      }
      std::array<pollfd, 3> fds{};
      nfds_t count = 0;
      fds[count++] = pollfd{fb_fd, POLLIN, 0};
      fds[count++] =
          pollfd{dash_fd, static_cast<short>(POLLIN | (dash_tx.len > 0 ? POLLOUT : 0)), 0};
      if (motion_fd >= 0) {
        fds[count++] =
            pollfd{motion_fd, static_cast<short>(POLLIN | (motion_tx.len > 0 ? POLLOUT : 0)), 0};
      }
      const int rc = ::ppoll(fds.data(), count, &poll_ts, nullptr);
      if (rc < 0 && errno != EINTR) {
        set_text(io_text, {"poll: ", std::strerror(errno)});
        disconnect(LinkFault::kConnectionLost, io_text);
        continue;
      }
      const char* lost = nullptr;
      if ((fds[0].revents & POLLIN) != 0 && !read_feedback()) {
        lost = "feedback connection closed by the controller";
      } else if ((fds[0].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
        lost = "feedback connection failed";
      }
      if (lost == nullptr && (fds[1].revents & POLLIN) != 0 &&
          !read_replies(dash_fd, dash_framer)) {
        lost = "dashboard connection closed by the controller";
      } else if (lost == nullptr && (fds[1].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
        lost = "dashboard connection failed";
      }
      if (lost == nullptr && motion_fd >= 0) {
        if ((fds[2].revents & POLLIN) != 0 && !read_replies(motion_fd, motion_framer)) {
          lost = "motion connection closed by the controller";
        } else if ((fds[2].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
          lost = "motion connection failed";
        }
      }
      if (lost != nullptr) {
        disconnect(LinkFault::kConnectionLost, lost);
        continue;
      }
      now = platform::monotonic_ns();
      service_request();
      service_servo(now);
      // V4: every ServoJ is answered on the same port, in order. The oldest unanswered one
      // bounds how long the controller may stay silent.
      if (proto_fault == LinkFault::kNone && ack_count > 0 &&
          now - ack_sent_ns[ack_head] > ack_timeout_ns) {
        proto_fault = LinkFault::kServoAckMissing;
        proto_text = "no reply to a ServoJ within " + std::to_string(cfg.servo_ack_timeout_s) +
                     " s (" + std::to_string(ack_count) + " unanswered)";
      }
      if (proto_fault != LinkFault::kNone) {
        // Reconnecting is the one way back to a command channel whose answers can be matched.
        const LinkFault f = proto_fault;
        proto_fault = LinkFault::kNone;
        disconnect(f, proto_text);
        continue;
      }
      if (!dash_tx.flush(dash_fd) || (motion_fd >= 0 && !motion_tx.flush(motion_fd))) {
        set_text(io_text, {"send: ", std::strerror(errno)});
        disconnect(LinkFault::kConnectionLost, io_text);
        continue;
      }
      if (now - last_frame_rx_ns > stale_ns) {
        set_text(io_text, {"no feedback frame for ", std::to_string(cfg.feedback_stale_s), " s"});
        disconnect(LinkFault::kFeedbackStale, io_text);
      }
    }
  }
};

DobotTcpLink::DobotTcpLink(DobotLinkConfig cfg) : impl_(std::make_unique<Impl>(std::move(cfg))) {}

DobotTcpLink::~DobotTcpLink() {
  shutdown();
}

const DobotLinkConfig& DobotTcpLink::config() const noexcept {
  return impl_->cfg;
}

const char* DobotTcpLink::name() const noexcept {
  return impl_->label.c_str();
}

bool DobotTcpLink::connected() const noexcept {
  return impl_->connected.load(std::memory_order_acquire);
}

LinkFault DobotTcpLink::fault() const noexcept {
  return static_cast<LinkFault>(impl_->fault.load(std::memory_order_acquire));
}

std::string DobotTcpLink::last_error() const {
  const Impl& m = *impl_;
  const std::lock_guard<std::mutex> lock(m.diag_mu);
  const auto f = static_cast<LinkFault>(m.fault.load(std::memory_order_acquire));
  if (f == LinkFault::kNone) {
    return m.diag;
  }
  std::string text = m.fault_text_kind == f ? m.fault_text : describe_fault(f, m.cfg);
  if (!m.diag.empty()) {
    text += "; " + m.diag;
  }
  return text;
}

bool DobotTcpLink::latest_frame(dobot::FeedbackFrame& out) const noexcept {
  if (impl_->frames.load(std::memory_order_acquire) == 0) {
    return false;
  }
  for (int i = 0; i < 100; ++i) {
    if (impl_->frame_slot.try_load(out)) {
      return true;
    }
  }
  return false;
}

DobotLinkStats DobotTcpLink::stats() const noexcept {
  const Impl& m = *impl_;
  DobotLinkStats s;
  s.frames = m.frames.load(std::memory_order_relaxed);
  s.resyncs = m.resyncs.load(std::memory_order_relaxed);
  s.truncated_frames = m.truncated.load(std::memory_order_relaxed);
  s.servo_acked = m.servo_acked.load(std::memory_order_relaxed);
  s.garbage_replies = m.garbage.load(std::memory_order_relaxed);
  s.dropped_bytes = m.dropped.load(std::memory_order_relaxed);
  s.servo_sent = m.servo_sent.load(std::memory_order_relaxed);
  s.servo_stale_dropped = m.servo_stale.load(std::memory_order_relaxed);
  s.servo_rejected = m.servo_rejected.load(std::memory_order_relaxed);
  s.replies = m.replies.load(std::memory_order_relaxed);
  s.unmatched_replies = m.unmatched.load(std::memory_order_relaxed);
  s.reply_overflows = m.overflows.load(std::memory_order_relaxed);
  s.connects = m.connects.load(std::memory_order_relaxed);
  s.connect_failures = m.connect_failures.load(std::memory_order_relaxed);
  s.link_faults = m.link_faults.load(std::memory_order_relaxed);
  return s;
}

bool DobotTcpLink::init(std::string& error) {
  Impl& m = *impl_;
  if (m.started) {
    error = "init() called twice";
    return false;
  }
  if (!validate(m.cfg, error)) {
    error = "dobot link config: " + error;
    return false;
  }
  if (!m.connect_all(error)) {
    error = "cannot connect to the " + std::string(dobot::to_string(m.cfg.dialect)) +
            " controller: " + error;
    m.set_diag(error);
    return false;
  }
  m.running.store(true, std::memory_order_release);
  m.io = std::thread([&m] { m.run(); });
  m.started = true;
  return true;
}

void DobotTcpLink::shutdown() noexcept {
  Impl& m = *impl_;
  m.armed.store(false, std::memory_order_release);
  m.running.store(false, std::memory_order_release);
  if (m.io.joinable()) {
    m.io.join();
  }
  close_fd(m.dash_fd);
  close_fd(m.motion_fd);
  close_fd(m.fb_fd);
  m.connected.store(false, std::memory_order_release);
  m.started = false;
}

bool DobotTcpLink::request(std::string_view command, std::string& reply, std::string& error) {
  Impl& m = *impl_;
  if (!m.started) {
    error = "link not initialised";
    return false;
  }
  if (command.size() > m.req.text.size()) {
    error = "request too long";
    return false;
  }
  std::unique_lock<std::mutex> lock(m.req_mu);
  std::memcpy(m.req.text.data(), command.data(), command.size());
  m.req.len = command.size();
  m.req.name = std::string(command.substr(0, command.find('(')));
  m.req.pending = true;
  m.req.sent = false;
  m.req.done = false;
  m.req.failed = false;
  m.req.reply.clear();
  const auto timeout = std::chrono::duration<double>(m.cfg.command_timeout_s);
  const bool got = m.req_cv.wait_for(lock, timeout, [&m] { return m.req.done; });
  if (!got) {
    m.req.pending = false;
    error = std::string(command) + ": no reply within " + std::to_string(m.cfg.command_timeout_s) +
            " s (timeout)";
    return false;
  }
  if (m.req.failed) {
    error = std::string(command) + ": " + m.req.reply;
    return false;
  }
  reply = m.req.reply;
  return true;
}

namespace {

// One dashboard request whose reply must be a standard reply with ErrorID 0.
bool checked_request(DobotTcpLink& link, std::string_view command, dobot::Reply& parsed,
                     std::string& storage, std::string& error) {
  if (!link.request(command, storage, error)) {
    return false;
  }
  dobot::parse_reply(storage, parsed);
  if (parsed.kind == dobot::Reply::Kind::kNotTcpMode) {
    error = std::string(command) +
            ": the controller answered 'Control Mode Is Not Tcp': switch the robot to TCP mode "
            "(DobotStudio Pro, or RequestControl() on firmware V4.6+)";
    return false;
  }
  if (parsed.kind != dobot::Reply::Kind::kStandard) {
    error = std::string(command) + ": malformed reply '" + storage + "'";
    return false;
  }
  if (parsed.error_id != 0) {
    const dobot::ErrorInfo e = dobot::classify_error(parsed.error_id);
    error = std::string(command) + " failed: error " + std::to_string(parsed.error_id) + " (" +
            dobot::describe(e.kind) + ")";
    return false;
  }
  return true;
}

}  // namespace

bool DobotTcpLink::activate(std::string& error) {
  Impl& m = *impl_;
  if (!m.started) {
    error = "activate() before a successful init()";
    return false;
  }
  m.armed.store(false, std::memory_order_release);
  // A connection lost during the sequence (e.g. a reconnect refused while the controller still
  // holds the previous dashboard client) is retried until the connect deadline.
  const std::int64_t connect_deadline =
      platform::monotonic_ns() +
      to_ns(m.cfg.connect_timeout_s * 3.0 + m.cfg.reconnect_backoff_max_s);
  for (;;) {
    while (!connected() && platform::monotonic_ns() < connect_deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!connected()) {
      error = "not connected to " + m.cfg.host + ": " + last_error();
      return false;
    }
    const std::uint64_t connects_before = m.connects.load(std::memory_order_acquire);
    if (activate_once(error)) {
      return true;
    }
    const bool connection_changed =
        !connected() || m.connects.load(std::memory_order_acquire) != connects_before;
    if (!connection_changed || platform::monotonic_ns() >= connect_deadline) {
      return false;
    }
  }
}

bool DobotTcpLink::activate_once(std::string& error) {
  Impl& m = *impl_;
  dobot::Reply r;
  std::string text;
  if (!checked_request(*this, "ClearError()", r, text, error)) {
    return false;
  }
  char buf[dobot::kMaxCommandLength];
  dobot::CommandWriter w(buf, sizeof(buf));
  w.begin("EnableRobot");
  if (m.cfg.enable_load_kg >= 0.0) {
    w.arg(m.cfg.enable_load_kg);
  }
  w.end();
  if (!checked_request(*this, w.view(), r, text, error)) {
    return false;
  }
  const std::int64_t enable_deadline = platform::monotonic_ns() + to_ns(m.cfg.enable_timeout_s);
  std::int64_t mode = -1;
  for (;;) {
    if (!checked_request(*this, "RobotMode()", r, text, error)) {
      return false;
    }
    mode = r.value_count > 0 ? static_cast<std::int64_t>(r.values[0]) : -1;
    const RobotMode mapped = map_mode(static_cast<std::uint64_t>(mode), m.cfg.dialect);
    if (mode_accepts_servo(mapped)) {
      break;
    }
    if (mapped == RobotMode::kError) {
      error = "robot reports an error state (RobotMode " + std::to_string(mode) +
              ") after EnableRobot(); check GetErrorID() and clear the alarm";
      return false;
    }
    if (platform::monotonic_ns() > enable_deadline) {
      error = "robot not enabled within " + std::to_string(m.cfg.enable_timeout_s) +
              " s after EnableRobot() (RobotMode " + std::to_string(mode) + ")";
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  // A frame received after the enable that shows the enabled state, so read() starts fresh.
  const std::uint64_t frames_before = m.frames.load(std::memory_order_acquire);
  const std::int64_t frame_deadline = platform::monotonic_ns() + 2 * to_ns(m.cfg.feedback_stale_s);
  bool fresh = false;
  while (!fresh && platform::monotonic_ns() < frame_deadline) {
    Snapshot s;
    fresh = m.frames.load(std::memory_order_acquire) > frames_before && m.snapshot.try_load(s) &&
            mode_accepts_servo(s.fb.mode);
    if (!fresh) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  if (!fresh) {
    error = "no feedback frame showing the enabled robot on port " +
            std::to_string(m.cfg.feedback_port) + " within " +
            std::to_string(2.0 * m.cfg.feedback_stale_s) + " s";
    return false;
  }
  m.arm_time_ns.store(platform::monotonic_ns(), std::memory_order_release);
  {
    const std::lock_guard<std::mutex> lock(m.diag_mu);
    m.fault.store(static_cast<std::uint8_t>(LinkFault::kNone), std::memory_order_release);
    m.fault_text_kind = LinkFault::kNone;
    m.fault_text.clear();
  }
  m.armed.store(true, std::memory_order_release);
  return true;
}

void DobotTcpLink::deactivate() noexcept {
  Impl& m = *impl_;
  const bool was_armed = m.armed.exchange(false, std::memory_order_acq_rel);
  if (!was_armed || !connected()) {
    return;
  }
  try {
    std::string reply;
    std::string error;
    (void)request("DisableRobot()", reply, error);
  } catch (...) {
    // Best effort: deactivate() never throws.
  }
}

DeviceStatus DobotTcpLink::read(std::int64_t now_ns, RobotFeedback& out) noexcept {
  Impl& m = *impl_;
  Snapshot s;
  bool loaded = false;
  for (int i = 0; i < 4 && !loaded; ++i) {
    loaded = m.snapshot.try_load(s);
  }
  if (loaded) {
    m.last_snapshot = s;
  } else {
    s = m.last_snapshot;  // a write raced every attempt: use the previous frame
  }
  out = s.fb;
  const bool armed = m.armed.load(std::memory_order_acquire);
  const bool alarm = s.fb.mode == RobotMode::kError || s.error_status != 0;
  if (alarm) {
    out.fault_flags |= kFeedbackFaultAlarm;
  }
  if (!mode_accepts_servo(s.fb.mode)) {
    out.fault_flags |= kFeedbackFaultNotEnabled;
  }
  // Safety-critical: a fault latches until activate(); the core must stop.
  if (armed && s.fb.sequence != 0 &&
      now_ns - s.fb.receive_time_ns > to_ns(m.cfg.feedback_stale_s)) {
    m.latch(LinkFault::kFeedbackStale);
  }
  if (armed && s.fb.sequence != 0 && (alarm || !mode_accepts_servo(s.fb.mode))) {
    m.latch(LinkFault::kRobotError);
  }
  const auto f = static_cast<LinkFault>(m.fault.load(std::memory_order_acquire));
  if (f != LinkFault::kNone) {
    out.fault_flags |=
        (f == LinkFault::kServoRejected) ? kFeedbackFaultRejected : kFeedbackFaultLink;
    if (f == LinkFault::kRobotError) {
      out.fault_flags |= kFeedbackFaultAlarm;
    }
    const bool link_down = f == LinkFault::kConnectionLost || f == LinkFault::kFeedbackStale ||
                           !m.connected.load(std::memory_order_acquire);
    return link_down ? DeviceStatus::kDisconnected : DeviceStatus::kFault;
  }
  if (s.fb.sequence == 0) {
    return DeviceStatus::kNoData;
  }
  if (!mode_accepts_servo(s.fb.mode)) {
    return alarm ? DeviceStatus::kFault : DeviceStatus::kNotReady;
  }
  return DeviceStatus::kOk;
}

DeviceStatus DobotTcpLink::write(const ServoCommand& cmd, std::int64_t& sent_time_ns) noexcept {
  Impl& m = *impl_;
  const auto f = static_cast<LinkFault>(m.fault.load(std::memory_order_acquire));
  if (f != LinkFault::kNone) {
    return (f == LinkFault::kConnectionLost || f == LinkFault::kFeedbackStale)
               ? DeviceStatus::kDisconnected
               : DeviceStatus::kFault;
  }
  if (!m.armed.load(std::memory_order_acquire)) {
    return DeviceStatus::kNotReady;
  }
  for (const double q : cmd.q_rad) {
    if (!std::isfinite(q)) {
      m.latch(LinkFault::kBadCommand);
      return DeviceStatus::kFault;
    }
  }
  m.command_slot.store(cmd);
  sent_time_ns = cmd.tick_time_ns;
  return DeviceStatus::kOk;
}

}  // namespace cr10::hal
