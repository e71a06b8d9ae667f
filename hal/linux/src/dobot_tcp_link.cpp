#include "hal_linux/dobot_tcp_link.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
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
#include "hal_linux/link_runtime.hpp"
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

// Fixed transmit buffer for one non-blocking socket. The byte totals tell when a message
// appended earlier has been handed to the socket in full (its end <= handed).
struct TxBuffer {
  std::array<char, 8192> data{};
  std::size_t len = 0;
  std::uint64_t appended = 0;  // bytes appended since the connection was made
  std::uint64_t handed = 0;    // bytes send() accepted since then

  void reset() noexcept {
    len = 0;
    appended = 0;
    handed = 0;
  }
  bool append(std::string_view s) noexcept {
    if (s.size() > data.size() - len) {
      return false;
    }
    std::memcpy(data.data() + len, s.data(), s.size());
    len += s.size();
    appended += s.size();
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
      handed += sent;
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

// The text of a cause latched by read() or write() (which cannot allocate): `detail` is the
// frame's robot mode (bits 0-15) and error status (bits 16-23).
std::string describe_fault(LinkFault f, std::uint32_t detail) {
  const unsigned mode = detail & 0xFFFFU;
  const unsigned status = (detail >> 16) & 0xFFU;
  switch (f) {
    case LinkFault::kRobotAlarm:
      return std::string(describe(f)) + " (RobotMode " + std::to_string(mode) + ", error status " +
             std::to_string(status) + ")";
    case LinkFault::kNotEnabled:
      return std::string(describe(f)) + " (RobotMode " + std::to_string(mode) + ")";
    default:
      return describe(f);
  }
}

// Printable excerpt of a reply for a message (non-printable bytes as \xNN, at most 48 bytes) into
// `out` of `cap` bytes, NUL-terminated. No allocation (the I/O thread's fault path).
void excerpt(std::string_view text, char* out, std::size_t cap) noexcept {
  std::size_t n = 0;
  const auto put = [&](const char* s) {
    for (; *s != '\0' && n + 1 < cap; ++s) {
      out[n++] = *s;
    }
  };
  for (std::size_t i = 0; i < text.size() && i < 48; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    char piece[8] = {};
    if (c >= 0x20 && c < 0x7F) {
      piece[0] = static_cast<char>(c);
    } else {
      std::snprintf(piece, sizeof(piece), "\\x%02X", c);
    }
    put(piece);
  }
  if (text.size() > 48) {
    put("...");
  }
  out[n] = '\0';
}

}  // namespace

struct DobotTcpLink::Impl {
  explicit Impl(DobotLinkConfig c)
      : cfg(std::move(c)),
        rt([](LinkFault f, std::uint32_t detail) { return describe_fault(f, detail); }) {
    label = "tcp:" + cfg.host + " (" + dobot::to_string(cfg.dialect) + ")";
    // The connection error the I/O thread writes on reconnects: reserved here, so that path
    // allocates nothing (tests/functional/test_noalloc_links.cpp).
    io_error.reserve(1024);
    req.reply.reserve(dobot::ReplyFramer::kCapacity);
    // The I/O thread's wake: write() signals it, so that a new command goes out at once instead
    // of at the next poll timeout (io_poll_interval_s). Without it (eventfd refused), the poll
    // timeout alone paces the thread, as before.
    wake_fd = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
  }
  ~Impl() { close_fd(wake_fd); }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  //! Wakes the I/O thread: one non-blocking eventfd write (no allocation, no lock), from write().
  void wake() const noexcept {
    if (wake_fd >= 0) {
      const std::uint64_t one = 1;
      // EAGAIN only if the counter were near 2^64: the thread drains it on every wake.
      (void)!::write(wake_fd, &one, sizeof one);
    }
  }
  std::string io_error;                           // I/O thread: the reconnect error
  char io_text[LinkRuntime::kTextCapacity] = {};  // I/O thread: a fault text being built

  DobotLinkConfig cfg;
  std::string label;
  // The shared skeleton: fault latch, diagnostics, armed / connected flags, I/O thread.
  LinkRuntime rt;

  int wake_fd = -1;  // eventfd: write() -> I/O thread (see wake())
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
  std::atomic<std::int64_t> arm_time_ns{0};
  // The activation asks the I/O thread to drop a connection that delivers no feedback.
  std::atomic<bool> reconnect_request{false};
  Mailbox<Snapshot> feedback;                          // I/O thread -> read() (tick)
  Mailbox<ServoCommand> commands;                      // write() (tick) -> I/O thread
  platform::Seqlock<dobot::FeedbackFrame> frame_slot;  // -> latest_frame(), any thread

  // Counters (written by the I/O thread).
  std::atomic<std::uint64_t> servo_sent{0}, servo_stale{0}, servo_rejected{0}, replies{0},
      unmatched{0}, overflows{0}, connects{0}, connect_failures{0}, frames{0}, resyncs{0},
      dropped{0}, truncated{0}, servo_acked{0}, garbage{0};

  // I/O-thread-only servo state.
  std::int64_t last_sent_tick_ns = 0;
  // The newest ServoJ appended but not yet handed to the socket in full (0: none): its
  // sequence and the byte total of its buffer at its end. An older one still pending when a
  // newer is appended goes out with it and is reported through it (newest wins).
  std::uint64_t servo_pending_seq = 0;
  std::uint64_t servo_pending_end = 0;
  std::uint64_t frame_seq = 0;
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
  char proto_text[LinkRuntime::kTextCapacity] = {};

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

  [[nodiscard]] bool connected() const noexcept { return rt.transport_up(); }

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
    dash_tx.reset();
    motion_tx.reset();
    servo_pending_seq = 0;
    dash_framer.reset();
    motion_framer.reset();
    resync.reset();
    ack_count = 0;
    proto_fault = LinkFault::kNone;
    rt.set_diag({});
    backoff_s = cfg.reconnect_backoff_min_s;
    connects.fetch_add(1, std::memory_order_relaxed);
    rt.set_transport_up(true);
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

  // A transport fact: the sockets are closed and `why` latched at once (I/O thread).
  void disconnect(LinkFault why, std::string_view text) {
    close_fd(dash_fd);
    close_fd(motion_fd);
    close_fd(fb_fd);
    rt.set_transport_up(false);
    rt.latch(why, text);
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
    feedback.publish(s);
    frames.fetch_add(1, std::memory_order_relaxed);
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
      if (rt.armed()) {
        const dobot::ErrorInfo e = dobot::reply_error(r);
        rt.latchf(LinkFault::kCommandRejected, "ServoJ rejected: %d (%s): %.*s",
                  static_cast<int>(r.error_id), dobot::describe(e.kind),
                  static_cast<int>(std::min<std::size_t>(text.size(), 256)), text.data());
      }
      return;
    }
    if (r.kind == dobot::Reply::Kind::kNotTcpMode && rt.armed()) {
      rt.latch(LinkFault::kCommandRejected,
               "controller answered 'Control Mode Is Not Tcp' while streaming");
      return;
    }
    if (r.kind == dobot::Reply::Kind::kMalformed) {
      // Safety-critical: while streaming (or waiting for ServoJ answers) a reply that is no reply
      // may stand in for a ServoJ acknowledgement or rejection: the command channel cannot be
      // trusted. Latched and reconnected by run() after this read.
      garbage.fetch_add(1, std::memory_order_relaxed);
      if ((rt.armed() || ack_count > 0) && proto_fault == LinkFault::kNone) {
        char shown[256];
        excerpt(text, shown, sizeof(shown));
        proto_fault = LinkFault::kStreamCorrupt;
        std::snprintf(proto_text, sizeof(proto_text),
                      "garbage reply on the %s command port while streaming: '%s'",
                      dobot::to_string(cfg.dialect), shown);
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
    if (!rt.armed()) {
      return;
    }
    ServoCommand c;
    (void)commands.read(c);  // the newest command (or the previous one, never sent twice)
    if (c.sequence == 0 || c.tick_time_ns <= last_sent_tick_ns) {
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
      rt.latch_now(LinkFault::kBadCommand);
      return;
    }
    TxBuffer& tx = servo_tx();
    if (tx.append(std::string_view(buf, n))) {
      servo_sent.fetch_add(1, std::memory_order_relaxed);
      servo_pending_seq = c.sequence;
      servo_pending_end = tx.appended;
      if (cfg.dialect == dobot::Dialect::kV4) {
        if (ack_count == kAckRing) {
          proto_fault = LinkFault::kStreamCorrupt;
          std::snprintf(proto_text, sizeof(proto_text), "%zu ServoJ without a reply", kAckRing);
        } else {
          ack_sent_ns[(ack_head + ack_count) % kAckRing] = now;
          ++ack_count;
        }
      }
    }
    last_sent_tick_ns = c.tick_time_ns;
  }

  TxBuffer& servo_tx() noexcept { return cfg.dialect == dobot::Dialect::kV3 ? motion_tx : dash_tx; }

  // The send stamp: once the pending ServoJ's last byte was accepted by send(), the time now is
  // published with its sequence (read() reports it).
  void stamp_servo() noexcept {
    if (servo_pending_seq != 0 && servo_tx().handed >= servo_pending_end) {
      rt.publish_sent(servo_pending_seq, platform::monotonic_ns());
      servo_pending_seq = 0;
    }
  }

  void run() {
    const std::int64_t ack_timeout_ns = to_ns(cfg.servo_ack_timeout_s);
    const auto poll_ts = timespec{0, static_cast<long>(to_ns(cfg.io_poll_interval_s))};
    while (rt.running()) {
      std::int64_t now = platform::monotonic_ns();
      if (!connected()) {
        fail_request("not connected");
        if (now >= next_connect_ns) {
          if (!connect_all(io_error)) {
            connect_failures.fetch_add(1, std::memory_order_relaxed);
            rt.set_diagf("reconnect failed: %s", io_error.c_str());
            backoff_s = std::min(backoff_s * 2.0, cfg.reconnect_backoff_max_s);
            next_connect_ns = platform::monotonic_ns() + to_ns(backoff_s);
          }
        } else {
          const timespec ts{0, 2'000'000};
          ::nanosleep(&ts, nullptr);
        }
        continue;
      }
      if (reconnect_request.exchange(false, std::memory_order_acq_rel)) {
        std::snprintf(io_text, sizeof(io_text),
                      "no feedback frame on port %d within %.3g s of the activation: reconnecting",
                      cfg.feedback_port, cfg.command_timeout_s);
        disconnect(LinkFault::kLinkLost, io_text);
        continue;
      }
      std::array<pollfd, 4> fds{};
      nfds_t count = 0;
      fds[count++] = pollfd{fb_fd, POLLIN, 0};
      fds[count++] =
          pollfd{dash_fd, static_cast<short>(POLLIN | (dash_tx.len > 0 ? POLLOUT : 0)), 0};
      const nfds_t motion_at = count;
      if (motion_fd >= 0) {
        fds[count++] =
            pollfd{motion_fd, static_cast<short>(POLLIN | (motion_tx.len > 0 ? POLLOUT : 0)), 0};
      }
      const nfds_t wake_at = count;
      if (wake_fd >= 0) {
        fds[count++] = pollfd{wake_fd, POLLIN, 0};
      }
      const int rc = ::ppoll(fds.data(), count, &poll_ts, nullptr);
      if (wake_fd >= 0 && (fds[wake_at].revents & POLLIN) != 0) {
        std::uint64_t wakes = 0;
        (void)!::read(wake_fd, &wakes, sizeof wakes);  // drain; the command is in the slot
      }
      if (rc < 0 && errno != EINTR) {
        std::snprintf(io_text, sizeof(io_text), "poll: %s", std::strerror(errno));
        disconnect(LinkFault::kLinkLost, io_text);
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
        if ((fds[motion_at].revents & POLLIN) != 0 && !read_replies(motion_fd, motion_framer)) {
          lost = "motion connection closed by the controller";
        } else if ((fds[motion_at].revents & (POLLERR | POLLHUP | POLLNVAL)) != 0) {
          lost = "motion connection failed";
        }
      }
      if (lost != nullptr) {
        disconnect(LinkFault::kLinkLost, lost);
        continue;
      }
      now = platform::monotonic_ns();
      service_request();
      service_servo(now);
      // V4: every ServoJ is answered on the same port, in order. The oldest unanswered one
      // bounds how long the controller may stay silent.
      if (proto_fault == LinkFault::kNone && ack_count > 0 &&
          now - ack_sent_ns[ack_head] > ack_timeout_ns) {
        proto_fault = LinkFault::kStreamCorrupt;
        std::snprintf(proto_text, sizeof(proto_text),
                      "no reply to a ServoJ within %g s (%zu unanswered)", cfg.servo_ack_timeout_s,
                      ack_count);
      }
      if (proto_fault != LinkFault::kNone) {
        // Reconnecting is the one way back to a command channel whose answers can be matched.
        const LinkFault f = proto_fault;
        proto_fault = LinkFault::kNone;
        disconnect(f, proto_text);
        continue;
      }
      if (!dash_tx.flush(dash_fd) || (motion_fd >= 0 && !motion_tx.flush(motion_fd))) {
        std::snprintf(io_text, sizeof(io_text), "send: %s", std::strerror(errno));
        disconnect(LinkFault::kLinkLost, io_text);
        continue;
      }
      stamp_servo();
      // No feedback age here: the core's feedback watchdog is the only one (feedback_timeout_s).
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
  return impl_->connected();
}

LinkFault DobotTcpLink::fault() const noexcept {
  return impl_->rt.fault();
}

std::string DobotTcpLink::last_error() const {
  return impl_->rt.last_error();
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
  s.link_faults = m.rt.faults_latched();
  return s;
}

bool DobotTcpLink::init(std::string& error) {
  Impl& m = *impl_;
  if (!m.rt.check_first_init(error)) {
    return false;
  }
  if (!validate(m.cfg, error)) {
    error = "dobot link config: " + error;
    return false;
  }
  if (!m.connect_all(error)) {
    error = "cannot connect to the " + std::string(dobot::to_string(m.cfg.dialect)) +
            " controller: " + error;
    m.rt.latch(LinkFault::kConnectFailed, error);
    return false;
  }
  m.rt.clear_fault();  // an earlier init()'s kConnectFailed
  m.rt.start_io([&m] { m.run(); });
  m.rt.start_activation_thread([this, &m] {
    std::string why;
    const bool ok = activate_blocking(why);
    m.rt.set_diag(ok ? std::string_view{} : std::string_view{why});
    return ok;
  });
  m.rt.set_started(true);
  return true;
}

void DobotTcpLink::shutdown() noexcept {
  Impl& m = *impl_;
  m.rt.stop_io();
  close_fd(m.dash_fd);
  close_fd(m.motion_fd);
  close_fd(m.fb_fd);
  m.rt.set_transport_up(false);
  m.rt.set_started(false);
}

bool DobotTcpLink::request(std::string_view command, std::string& reply, std::string& error) {
  Impl& m = *impl_;
  if (!m.rt.started()) {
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

// Waits until `pred` holds or `deadline_ns` (CLOCK_MONOTONIC) passes, polling every `step`.
template <typename Pred>
bool wait_until(std::int64_t deadline_ns, std::chrono::milliseconds step, Pred&& pred) {
  while (!pred()) {
    if (platform::monotonic_ns() >= deadline_ns) {
      return pred();
    }
    std::this_thread::sleep_for(step);
  }
  return true;
}

}  // namespace

void DobotTcpLink::request_activation() noexcept {
  impl_->rt.request_activation();
}

LinkActivation DobotTcpLink::activation() const noexcept {
  return impl_->rt.activation();
}

bool DobotTcpLink::activate_blocking(std::string& error) {
  Impl& m = *impl_;
  m.rt.disarm();
  // A connection lost during the sequence (e.g. a reconnect refused while the controller still
  // holds the previous dashboard client) is retried until the connect deadline.
  const std::int64_t connect_deadline =
      platform::monotonic_ns() +
      to_ns(m.cfg.connect_timeout_s * 3.0 + m.cfg.reconnect_backoff_max_s);
  const auto ms = std::chrono::milliseconds(1);
  for (;;) {
    (void)wait_until(connect_deadline, std::chrono::milliseconds(5),
                     [this] { return connected(); });
    if (!connected()) {
      error = "not connected to " + m.cfg.host + ": " + last_error();
      return false;
    }
    const std::uint64_t connects_before = m.connects.load(std::memory_order_acquire);
    // The connection must deliver feedback: one that is open but silent (a pulled cable, a hung
    // controller; TCP may not notice for minutes) is dropped and made again. This is the link's
    // reconnect policy, not a feedback watchdog: the core's feedback_timeout_s is the only one.
    const std::uint64_t frames_before = m.frames.load(std::memory_order_acquire);
    const bool flowing =
        wait_until(platform::monotonic_ns() + to_ns(m.cfg.command_timeout_s), ms,
                   [&m, frames_before] { return m.frames.load() > frames_before; });
    if (!flowing) {
      if (platform::monotonic_ns() >= connect_deadline) {
        error = "no feedback frame from " + m.cfg.host + " on port " +
                std::to_string(m.cfg.feedback_port) + " within " +
                std::to_string(m.cfg.command_timeout_s) + " s, also after reconnecting";
        return false;
      }
      m.reconnect_request.store(true, std::memory_order_release);
      (void)wait_until(connect_deadline, ms, [this, &m, connects_before] {
        return !connected() || m.connects.load() != connects_before;
      });
      continue;
    }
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
  const std::int64_t frame_deadline = platform::monotonic_ns() + to_ns(m.cfg.command_timeout_s);
  const bool fresh = wait_until(frame_deadline, std::chrono::milliseconds(1), [&m, frames_before] {
    Snapshot s;
    return m.frames.load(std::memory_order_acquire) > frames_before && m.feedback.peek(s) &&
           mode_accepts_servo(s.fb.mode);
  });
  if (!fresh) {
    error = "no feedback frame showing the enabled robot on port " +
            std::to_string(m.cfg.feedback_port) + " within " +
            std::to_string(m.cfg.command_timeout_s) + " s";
    return false;
  }
  m.arm_time_ns.store(platform::monotonic_ns(), std::memory_order_release);
  m.rt.clear_fault();
  m.rt.arm();
  return true;
}

void DobotTcpLink::deactivate() noexcept {
  Impl& m = *impl_;
  m.rt.wait_activation();
  const bool was_armed = m.rt.disarm();
  m.rt.set_activation(LinkActivation::kInactive);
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

DeviceStatus DobotTcpLink::read(std::int64_t /*now_ns*/, RobotFeedback& out) noexcept {
  Impl& m = *impl_;
  Snapshot s;
  (void)m.feedback.read(s);  // a write that raced every attempt: the previous frame
  out = s.fb;
  const bool accepts = mode_accepts_servo(s.fb.mode);
  const bool alarm = s.fb.mode == RobotMode::kError || s.error_status != 0;
  if (alarm) {
    out.fault_flags |= kFeedbackFaultAlarm;
  }
  if (!accepts) {
    out.fault_flags |= kFeedbackFaultNotEnabled;
  }
  // Safety-critical: an alarm or a robot leaving the enabled state while armed latches until
  // a successful activation; the core must stop.
  if (m.rt.armed() && s.fb.sequence != 0 && (alarm || !accepts)) {
    const auto detail = static_cast<std::uint32_t>(
        (s.raw_mode & 0xFFFFU) | (static_cast<std::uint32_t>(s.error_status) << 16));
    (void)m.rt.latch_now(alarm ? LinkFault::kRobotAlarm : LinkFault::kNotEnabled, detail);
  }
  return m.rt.feedback_status(out, accepts, alarm);
}

DeviceStatus DobotTcpLink::write(const ServoCommand& cmd) noexcept {
  Impl& m = *impl_;
  const DeviceStatus status = m.rt.command_status();
  if (status != DeviceStatus::kOk) {
    return status;
  }
  for (const double q : cmd.q_rad) {
    if (!std::isfinite(q)) {
      (void)m.rt.latch_now(LinkFault::kBadCommand);
      return DeviceStatus::kFault;
    }
  }
  m.commands.publish(cmd);  // sent (and stamped) by the I/O thread: read() reports it
  m.wake();
  return DeviceStatus::kOk;
}

}  // namespace cr10::hal
