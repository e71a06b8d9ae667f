#include "app/telemetry.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "control/kinematics.hpp"
#include "control/shaping.hpp"

namespace cr10::app {
namespace {

//! Appends to a fixed buffer; remembers an overflow instead of writing past the end.
class JsonWriter {
 public:
  JsonWriter(char* buf, std::size_t capacity) noexcept : buf_(buf), cap_(capacity) {}

  void raw(const char* s) noexcept {
    for (; *s != '\0'; ++s) {
      put(*s);
    }
  }
  void key(const char* name) noexcept {
    put(first_ ? '{' : ',');
    first_ = false;
    put('"');
    raw(name);
    raw("\":");
  }
  //! A double with 7 significant digits (fixed6: 6 decimals), null when not finite.
  void number(const char* name, double v, bool fixed6 = false) noexcept {
    key(name);
    if (!std::isfinite(v)) {
      raw("null");  // JSON has no NaN/Inf (a FAULT with invalid feedback logs nan)
      return;
    }
    advance(fixed6 ? std::snprintf(room_begin(), room(), "%.6f", v)
                   : std::snprintf(room_begin(), room(), "%.7g", v));
  }
  void integer(const char* name, long long v) noexcept {
    key(name);
    advance(std::snprintf(room_begin(), room(), "%lld", v));
  }
  void unsigned_integer(const char* name, unsigned long long v) noexcept {
    key(name);
    advance(std::snprintf(room_begin(), room(), "%llu", v));
  }
  void text(const char* name, const char* s) noexcept {
    key(name);
    put('"');
    for (; *s != '\0'; ++s) {
      const char c = *s;
      if (c == '"' || c == '\\') {
        put('\\');
        put(c);
      } else if (static_cast<unsigned char>(c) < 0x20) {
        advance(std::snprintf(room_begin(), room(), "\\u%04x",
                              static_cast<unsigned>(static_cast<unsigned char>(c))));
      } else {
        put(c);
      }
    }
    put('"');
  }
  //! The finished object's length, 0 on overflow.
  [[nodiscard]] std::size_t finish() noexcept {
    put('}');
    return overflow_ ? 0 : pos_;
  }
  void put(char c) noexcept {
    if (pos_ + 1 >= cap_) {
      overflow_ = true;
      return;
    }
    buf_[pos_++] = c;
  }

 private:
  char* room_begin() noexcept { return buf_ + pos_; }
  [[nodiscard]] std::size_t room() const noexcept { return cap_ > pos_ ? cap_ - pos_ : 0; }
  //! Accounts for n characters snprintf wrote at room_begin() (or would have: overflow).
  void advance(int n) noexcept {
    if (n < 0 || static_cast<std::size_t>(n) >= room()) {
      overflow_ = true;
      pos_ = cap_ > 0 ? cap_ - 1 : 0;
      return;
    }
    pos_ += static_cast<std::size_t>(n);
  }

  char* buf_;
  std::size_t cap_;
  std::size_t pos_ = 0;
  bool first_ = true;
  bool overflow_ = false;
};

control::Vec6 vec(const hal::JointArray& a) noexcept {
  control::Vec6 v;
  for (int i = 0; i < control::kJoints; ++i) {
    v[i] = a[static_cast<std::size_t>(i)];
  }
  return v;
}

bool parse_port(const std::string& s, std::uint16_t& port) {
  if (s.empty() || s.size() > 5) {
    return false;
  }
  unsigned long v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') {
      return false;
    }
    v = v * 10 + static_cast<unsigned long>(c - '0');
  }
  if (v == 0 || v > 65535) {
    return false;
  }
  port = static_cast<std::uint16_t>(v);
  return true;
}

}  // namespace

TelemetrySpecStatus parse_telemetry_spec(const std::string& spec, bool allow_remote,
                                         TelemetryTarget& out, std::string& error) {
  static constexpr char kPrefix[] = "udp:";
  if (spec.rfind(kPrefix, 0) != 0) {
    error = "expected udp:PORT or udp:HOST:PORT";
    return TelemetrySpecStatus::kBadSpec;
  }
  const std::string rest = spec.substr(sizeof kPrefix - 1);
  const std::size_t colon = rest.rfind(':');
  std::string host = colon == std::string::npos ? std::string("127.0.0.1") : rest.substr(0, colon);
  const std::string port_text = colon == std::string::npos ? rest : rest.substr(colon + 1);
  TelemetryTarget t;
  if (host.empty()) {
    error = "empty host (udp:HOST:PORT)";
    return TelemetrySpecStatus::kBadSpec;
  }
  if (!parse_port(port_text, t.port)) {
    error = "port '" + port_text + "' is not in [1, 65535]";
    return TelemetrySpecStatus::kBadSpec;
  }
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int rc = ::getaddrinfo(host.c_str(), nullptr, &hints, &res);
  if (rc != 0 || res == nullptr) {
    error = "cannot resolve host '" + host + "' (IPv4): " + ::gai_strerror(rc);
    return TelemetrySpecStatus::kBadSpec;
  }
  sockaddr_in a{};
  std::memcpy(&a, res->ai_addr, sizeof a);
  ::freeaddrinfo(res);
  t.ipv4 = ntohl(a.sin_addr.s_addr);
  t.loopback = (t.ipv4 >> 24) == 127U;
  t.host = std::move(host);
  if (!t.loopback && !allow_remote) {
    char ip[INET_ADDRSTRLEN] = "?";
    ::inet_ntop(AF_INET, &a.sin_addr, ip, sizeof ip);
    error = "host '" + t.host + "' (" + ip +
            ") is not a loopback address: telemetry is plain, unauthenticated UDP about the "
            "arm; send it to another host only with --telemetry-allow-remote";
    return TelemetrySpecStatus::kRemoteRefused;
  }
  out = std::move(t);
  return TelemetrySpecStatus::kOk;
}

std::size_t format_telemetry_json(const firmware::TickRecord& r, const TelemetryDerived& d,
                                  char* buf, std::size_t capacity) noexcept {
  JsonWriter w(buf, capacity);
  // PlotJuggler takes the embedded time from a numeric "timestamp" [s] when asked to; fixed
  // microseconds keep consecutive ticks distinct however long the run.
  w.number("timestamp", static_cast<double>(r.t_ns) * 1e-9, true);
  w.unsigned_integer("tick", r.tick);
  w.integer("state", static_cast<int>(r.state));
  w.text("state_name", firmware::to_string(r.state));
  w.integer("mode", r.mode);
  w.text("mode_name", control::to_string(static_cast<control::ShapingMode>(r.mode)));
  w.unsigned_integer("faults", r.faults);
  // fault_causes as in the log: the latched causes joined with '+', or "none".
  w.key("fault_causes");
  w.put('"');
  if (r.faults == 0U) {
    w.raw("none");
  }
  bool first_cause = true;
  for (unsigned b = 0; b < firmware::kFaultBitCount; ++b) {
    const std::uint32_t bit = 1U << b;
    if ((r.faults & bit) != 0U) {
      if (!first_cause) {
        w.put('+');
      }
      first_cause = false;
      w.raw(firmware::fault_name(bit));
    }
  }
  w.put('"');
  w.number("joy_vx", static_cast<double>(r.joy_vx));
  w.number("joy_vy", static_cast<double>(r.joy_vy));
  w.unsigned_integer("buttons", r.buttons);
  w.number("curvature", r.curvature);
  w.number("gain", r.gain);
  w.number("cmd_vx_mps", r.cmd_vx_mps);
  w.number("cmd_vy_mps", r.cmd_vy_mps);
  w.number("cmd_speed_mps", std::hypot(r.cmd_vx_mps, r.cmd_vy_mps));
  w.number("tcp_speed_mps", d.tcp_speed_mps);
  w.number("tcp_x_m", d.tcp_x_m);
  w.number("tcp_y_m", d.tcp_y_m);
  w.number("tcp_z_m", d.tcp_z_m);
  w.number("tcp_cmd_x_m", d.tcp_cmd_x_m);
  w.number("tcp_cmd_y_m", d.tcp_cmd_y_m);
  w.unsigned_integer("shape_flags", r.shape_flags);
  w.unsigned_integer("limit_flags", r.limit_flags);
  w.number("lambda", r.lambda);
  static constexpr const char* kQd[] = {"qd_cmd1_radps", "qd_cmd2_radps", "qd_cmd3_radps",
                                        "qd_cmd4_radps", "qd_cmd5_radps", "qd_cmd6_radps"};
  static constexpr const char* kQ[] = {"q1_rad", "q2_rad", "q3_rad", "q4_rad", "q5_rad", "q6_rad"};
  static constexpr const char* kTau[] = {"tau1_nm", "tau2_nm", "tau3_nm",
                                         "tau4_nm", "tau5_nm", "tau6_nm"};
  for (std::size_t i = 0; i < r.qd_cmd_radps.size(); ++i) {
    w.number(kQd[i], r.qd_cmd_radps[i]);
  }
  for (std::size_t i = 0; i < r.q_rad.size(); ++i) {
    w.number(kQ[i], r.q_rad[i]);
  }
  for (std::size_t i = 0; i < r.tau_nm.size(); ++i) {
    w.number(kTau[i], r.tau_nm[i]);
  }
  w.integer("latency_ns", r.latency_ns);
  w.integer("compute_ns", r.compute_ns);
  w.unsigned_integer("missed", r.missed);
  w.unsigned_integer("events", r.events);
  w.number("lag_m", r.lag_m);
  w.number("lag_s", r.lag_s);
  w.number("ref_s_m", r.ref_s_m);
  w.number("ref_x_m", r.ref_x_m);
  w.number("ref_y_m", r.ref_y_m);
  w.number("intended_x_m", r.intended_x_m);
  w.number("intended_y_m", r.intended_y_m);
  w.number("path_curvature_per_m", r.path_curvature_per_m);
  w.unsigned_integer("path_flags", r.path_flags);
  return w.finish();
}

TelemetrySender::TelemetrySender(const control::Cr10Model& model, const TelemetryOptions& options)
    : model_(model), options_(options), ring_(std::make_unique<Ring>()) {
  interval_ns_ =
      options_.rate_hz > 0.0 ? static_cast<std::int64_t>(std::llround(1e9 / options_.rate_hz)) : 0;
}

TelemetrySender::~TelemetrySender() {
  stop();
}

bool TelemetrySender::open(std::string& error) {
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    error = std::string("telemetry socket: ") + std::strerror(errno);
    return false;
  }
  // Not connect()ed: an ICMP "port unreachable" (PlotJuggler not started yet) would otherwise
  // fail the following sends; unconnected, a missing listener costs nothing.
  thread_ = std::thread([this] { run(); });
  return true;
}

void TelemetrySender::offer(const firmware::TickRecord& r) noexcept {
  if (interval_ns_ > 0) {
    if (!first_ && r.t_ns < next_ns_) {
      return;
    }
    // Every interval of record time; after a gap (missed periods) restart from this record.
    next_ns_ = first_ || r.t_ns - next_ns_ >= interval_ns_ ? r.t_ns + interval_ns_
                                                           : next_ns_ + interval_ns_;
  }
  first_ = false;
  offered_.fetch_add(1, std::memory_order_relaxed);
  if (!ring_->try_push(r)) {
    ring_drops_.fetch_add(1, std::memory_order_relaxed);
  }
}

void TelemetrySender::send_one(const firmware::TickRecord& r) noexcept {
  TelemetryDerived d;
  const control::Vec3 p = control::tcp_pose(model_, vec(r.q_rad)).translation();
  const control::Vec3 pc = control::tcp_pose(model_, vec(r.q_cmd_rad)).translation();
  d.tcp_x_m = p.x();
  d.tcp_y_m = p.y();
  d.tcp_z_m = p.z();
  d.tcp_cmd_x_m = pc.x();
  d.tcp_cmd_y_m = pc.y();
  const double t_s = static_cast<double>(r.t_ns) * 1e-9;
  if (p.allFinite()) {
    if (have_prev_ && t_s > prev_t_s_) {
      d.tcp_speed_mps = std::hypot(p.x() - prev_x_m_, p.y() - prev_y_m_) / (t_s - prev_t_s_);
    }
    have_prev_ = true;
    prev_t_s_ = t_s;
    prev_x_m_ = p.x();
    prev_y_m_ = p.y();
  } else {
    d.tcp_speed_mps = std::nan("");
    have_prev_ = false;
  }
  const std::size_t n = format_telemetry_json(r, d, buf_, sizeof buf_);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(options_.target.port);
  to.sin_addr.s_addr = htonl(options_.target.ipv4);
  if (n == 0 || ::sendto(fd_, buf_, n, MSG_DONTWAIT, reinterpret_cast<const sockaddr*>(&to),
                         sizeof to) != static_cast<ssize_t>(n)) {
    send_errors_.fetch_add(1, std::memory_order_relaxed);
  } else {
    sent_.fetch_add(1, std::memory_order_relaxed);
  }
}

void TelemetrySender::run() noexcept {
  firmware::TickRecord r;
  for (;;) {
    // Read the flag before draining: every offer() before stop() is then sent on this pass.
    const bool stopping = stopping_.load(std::memory_order_acquire);
    while (ring_->try_pop(r)) {
      send_one(r);
    }
    if (stopping) {
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

void TelemetrySender::stop() {
  stopping_.store(true, std::memory_order_release);
  if (thread_.joinable()) {
    thread_.join();
  }
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

TelemetryStats TelemetrySender::stats() const {
  TelemetryStats s;
  s.enabled = true;
  s.target = "udp:" + options_.target.host + ":" + std::to_string(options_.target.port);
  s.offered = offered_.load();
  s.sent = sent_.load();
  s.ring_drops = ring_drops_.load();
  s.send_errors = send_errors_.load();
  return s;
}

}  // namespace cr10::app
