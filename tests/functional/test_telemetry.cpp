// Seeing a run: the live telemetry of cr10-teleop (one flat JSON object per UDP datagram, as
// PlotJuggler's UDP server reads it), the status line on a terminal, and cr10-plot. Processes
// use UDP ports 39600-39649 of their own.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "app/status_line.hpp"
#include "app/telemetry.hpp"
#include "config/teleop_config.hpp"
#include "test_files.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

std::string read_file(const std::string& path) {
  return cr10::test::slurp(path);
}

//! Runs a program to its end with stdout and stderr in files; returns the wait status (or -1
//! after timeout_s, a hang: then it is killed). The timeout only catches a hang, it decides
//! no result.
int run(const std::vector<std::string>& args, const std::string& tag, double timeout_s = 120.0) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, (tag + ".out").c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_addopen(&fa, 2, (tag + ".err").c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                   0644);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  std::vector<char*> argv;
  for (const std::string& a : args) {
    argv.push_back(const_cast<char*>(a.c_str()));
  }
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  REQUIRE(rc == 0);
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (Clock::now() < deadline) {
    if (waitpid(pid, &status, WNOHANG) == pid) {
      return status;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

int exit_code(int status) {
  return status >= 0 && WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// ---- A strict parser for one flat JSON object (RFC 8259 values, no nesting) ----

struct JsonValue {
  enum class Kind { kNumber, kString, kNull, kBool } kind = Kind::kNull;
  double number = 0.0;
  std::string text;
};

struct FlatObject {
  std::vector<std::string> keys;  // in order
  std::map<std::string, JsonValue> values;
};

class StrictParser {
 public:
  explicit StrictParser(const std::string& s) : s_(s) {}

  //! The object, or an error message in `error`.
  bool parse(FlatObject& out, std::string& error) {
    ws();
    if (!eat('{')) {
      return fail("expected '{'", error);
    }
    ws();
    if (peek() == '}') {
      ++i_;
    } else {
      for (;;) {
        ws();
        std::string key;
        if (!string(key)) {
          return fail("expected a key string", error);
        }
        ws();
        if (!eat(':')) {
          return fail("expected ':'", error);
        }
        ws();
        JsonValue v;
        if (!value(v)) {
          return fail("bad value of '" + key + "'", error);
        }
        if (out.values.count(key) != 0) {
          return fail("duplicate key '" + key + "'", error);
        }
        out.keys.push_back(key);
        out.values[key] = v;
        ws();
        if (eat(',')) {
          continue;
        }
        if (eat('}')) {
          break;
        }
        return fail("expected ',' or '}'", error);
      }
    }
    ws();
    if (i_ != s_.size()) {
      return fail("trailing characters", error);
    }
    return true;
  }

 private:
  bool fail(const std::string& what, std::string& error) {
    error = what + " at offset " + std::to_string(i_);
    return false;
  }
  [[nodiscard]] char peek() const { return i_ < s_.size() ? s_[i_] : '\0'; }
  bool eat(char c) {
    if (peek() == c) {
      ++i_;
      return true;
    }
    return false;
  }
  void ws() {
    while (i_ < s_.size() &&
           (s_[i_] == ' ' || s_[i_] == '\t' || s_[i_] == '\n' || s_[i_] == '\r')) {
      ++i_;
    }
  }
  bool literal(const char* word) {
    const std::size_t n = std::strlen(word);
    if (s_.compare(i_, n, word) == 0) {
      i_ += n;
      return true;
    }
    return false;
  }
  bool string(std::string& out) {
    if (!eat('"')) {
      return false;
    }
    while (i_ < s_.size()) {
      const char c = s_[i_++];
      if (c == '"') {
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) {
        return false;  // control characters must be escaped
      }
      if (c != '\\') {
        out += c;
        continue;
      }
      const char e = peek();
      ++i_;
      switch (e) {
        case '"':
        case '\\':
        case '/':
          out += e;
          break;
        case 'b':
        case 'f':
        case 'n':
        case 'r':
        case 't':
          out += ' ';
          break;
        case 'u':
          for (int k = 0; k < 4; ++k) {
            if (std::isxdigit(static_cast<unsigned char>(peek())) == 0) {
              return false;
            }
            ++i_;
          }
          out += '?';
          break;
        default:
          return false;
      }
    }
    return false;
  }
  bool digits() {
    const std::size_t b = i_;
    while (std::isdigit(static_cast<unsigned char>(peek())) != 0) {
      ++i_;
    }
    return i_ > b;
  }
  bool number(double& out) {
    const std::size_t b = i_;
    eat('-');
    if (eat('0')) {
      if (std::isdigit(static_cast<unsigned char>(peek())) != 0) {
        return false;  // no leading zeros
      }
    } else if (!digits()) {
      return false;
    }
    if (eat('.') && !digits()) {
      return false;
    }
    if (peek() == 'e' || peek() == 'E') {
      ++i_;
      if (!eat('+')) {
        eat('-');
      }
      if (!digits()) {
        return false;
      }
    }
    out = std::strtod(s_.substr(b, i_ - b).c_str(), nullptr);
    return std::isfinite(out);
  }
  bool value(JsonValue& v) {
    const char c = peek();
    if (c == '"') {
      v.kind = JsonValue::Kind::kString;
      return string(v.text);
    }
    if (c == '{' || c == '[') {
      return false;  // flat: PlotJuggler would name nested fields differently
    }
    if (literal("null")) {
      v.kind = JsonValue::Kind::kNull;
      return true;
    }
    if (literal("true") || literal("false")) {
      v.kind = JsonValue::Kind::kBool;
      return true;
    }
    v.kind = JsonValue::Kind::kNumber;
    return number(v.number);
  }

  const std::string& s_;
  std::size_t i_ = 0;
};

//! Every field the telemetry promises, in the order of the object.
const std::vector<std::string>& expected_fields() {
  static const std::vector<std::string> f = [] {
    std::vector<std::string> v{
        "timestamp",     "tick",          "state",        "state_name",  "mode",
        "mode_name",     "faults",        "fault_causes", "joy_vx",      "joy_vy",
        "buttons",       "curvature",     "gain",         "cmd_vx_mps",  "cmd_vy_mps",
        "cmd_speed_mps", "tcp_speed_mps", "tcp_x_m",      "tcp_y_m",     "tcp_z_m",
        "tcp_cmd_x_m",   "tcp_cmd_y_m",   "shape_flags",  "limit_flags", "lambda"};
    for (const char* p : {"qd_cmd", "q", "tau"}) {
      for (int j = 1; j <= 6; ++j) {
        std::string name(p);
        name += std::to_string(j);
        name += std::string(p) == "qd_cmd" ? "_radps" : (std::string(p) == "q" ? "_rad" : "_nm");
        v.push_back(name);
      }
    }
    for (const char* n :
         {"latency_ns", "compute_ns", "missed", "events", "lag_m", "lag_s", "ref_s_m", "ref_x_m",
          "ref_y_m", "intended_x_m", "intended_y_m", "path_curvature_per_m", "path_flags"}) {
      v.emplace_back(n);
    }
    return v;
  }();
  return f;
}

//! Checks one object against the promised shape; returns "" or what is wrong.
std::string check_shape(const FlatObject& o) {
  const std::vector<std::string>& want = expected_fields();
  if (o.keys != want) {
    std::string got;
    for (const std::string& k : o.keys) {
      got += k + ",";
    }
    return "keys differ: " + got;
  }
  for (const std::string& k : want) {
    const JsonValue& v = o.values.at(k);
    const bool is_text = k == "state_name" || k == "mode_name" || k == "fault_causes";
    if (is_text != (v.kind == JsonValue::Kind::kString)) {
      return "wrong kind of value for " + k;
    }
  }
  const JsonValue& ts = o.values.at("timestamp");
  if (ts.kind != JsonValue::Kind::kNumber) {
    return "timestamp is not a number";
  }
  static const char* kStates[] = {"IDLE", "ACTIVE", "STOPPING", "FAULT"};
  const double st = o.values.at("state").number;
  if (st < 0 || st > 3 || o.values.at("state_name").text != kStates[static_cast<int>(st)]) {
    return "state and state_name disagree";
  }
  return "";
}

// ---- The receiving end: PlotJuggler's place ----

//! A UDP socket on 127.0.0.1:port with the kernel's drop counter (SO_RXQ_OVFL), received on
//! a thread while the sender runs.
class Receiver {
 public:
  explicit Receiver(int port) : port_(port) {
    fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    REQUIRE(fd_ >= 0);
    int big = 8 << 20;  // capped by net.core.rmem_max; drops are counted either way
    (void)::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
    int one = 1;
    REQUIRE(::setsockopt(fd_, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) == 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::bind(fd_, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0);
    thread_ = std::thread([this] {
      while (!stop_.load()) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 20) > 0) {
          receive_available();
        }
      }
    });
  }
  ~Receiver() {
    finish();
    ::close(fd_);
  }

  //! After the sender has exited (all its datagrams are queued or dropped by then): drains the
  //! queue, then learns the final drop count from a sentinel datagram sent to itself.
  void finish() {
    if (thread_.joinable()) {
      stop_.store(true);
      thread_.join();
      receive_available();
      const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
      sockaddr_in a{};
      a.sin_family = AF_INET;
      a.sin_port = htons(static_cast<std::uint16_t>(port_));
      a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
      const char kSentinel[] = "sentinel";
      REQUIRE(::sendto(s, kSentinel, sizeof kSentinel - 1, 0, reinterpret_cast<const sockaddr*>(&a),
                       sizeof a) == sizeof kSentinel - 1);
      ::close(s);
      pollfd p{fd_, POLLIN, 0};
      REQUIRE(::poll(&p, 1, 5000) == 1);  // loopback delivery is synchronous: already there
      receive_available();
      REQUIRE(sentinel_seen_);
    }
  }

  std::vector<std::string> datagrams;
  std::uint32_t kernel_drops = 0;

 private:
  void receive_available() {
    for (;;) {
      char buf[65536];
      char ctl[CMSG_SPACE(sizeof(std::uint32_t))];
      iovec iov{buf, sizeof buf};
      msghdr m{};
      m.msg_iov = &iov;
      m.msg_iovlen = 1;
      m.msg_control = ctl;
      m.msg_controllen = sizeof ctl;
      const ssize_t n = ::recvmsg(fd_, &m, MSG_DONTWAIT);
      if (n < 0) {
        return;
      }
      for (cmsghdr* c = CMSG_FIRSTHDR(&m); c != nullptr; c = CMSG_NXTHDR(&m, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SO_RXQ_OVFL) {
          std::memcpy(&kernel_drops, CMSG_DATA(c), sizeof kernel_drops);
        }
      }
      const std::string d(buf, static_cast<std::size_t>(n));
      if (d == "sentinel") {
        sentinel_seen_ = true;
      } else {
        datagrams.push_back(d);
      }
    }
  }

  int port_;
  int fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  bool sentinel_seen_ = false;
};

//! The summary's figures.
struct Summary {
  std::uint64_t ticks = 0, record_drops = 0;
  bool telemetry = false;
  std::string target;
  std::uint64_t sent = 0, offered = 0, ring_drops = 0, send_errors = 0;
};

Summary parse_summary(const std::string& out) {
  Summary s;
  std::smatch m;
  const std::regex ticks(
      R"(ticks +(\d+) \(overruns \d+, missed periods \d+, record drops (\d+)\))");
  if (std::regex_search(out, m, ticks)) {
    s.ticks = std::stoull(m[1]);
    s.record_drops = std::stoull(m[2]);
  }
  const std::regex tele(
      R"(telemetry +(udp:[^ ]+): (\d+) sent of (\d+) \(ring drops (\d+), send errors (\d+)\))");
  if (std::regex_search(out, m, tele)) {
    s.telemetry = true;
    s.target = m[1];
    s.sent = std::stoull(m[2]);
    s.offered = std::stoull(m[3]);
    s.ring_drops = std::stoull(m[4]);
    s.send_errors = std::stoull(m[5]);
  }
  return s;
}

//! Parses every datagram; checks the shape and that timestamps strictly increase. Returns the
//! timestamps.
std::vector<double> check_datagrams(const std::vector<std::string>& datagrams) {
  std::vector<double> t;
  for (const std::string& d : datagrams) {
    INFO(d);
    REQUIRE(d.size() < cr10::app::kTelemetryDatagramBytes);
    FlatObject o;
    std::string error;
    const bool parsed = StrictParser(d).parse(o, error);
    INFO(error);
    REQUIRE(parsed);
    const std::string shape = check_shape(o);
    INFO(shape);
    REQUIRE(shape.empty());
    const double ts = o.values.at("timestamp").number;
    if (!t.empty()) {
      REQUIRE(ts > t.back());
    }
    t.push_back(ts);
  }
  return t;
}

}  // namespace

TEST_CASE(
    "telemetry JSON is a strict flat object with timestamp first and null for non-finite "
    "values and its worst case fits one datagram",
    "[telemetry]") {
  cr10::firmware::TickRecord r;
  r.t_ns = 1'234'567'890'123;
  r.tick = 154320;
  r.state = cr10::firmware::CoreState::kActive;
  r.mode = 3;
  r.gain = 1.25;
  r.lag_m = 0.012;
  cr10::app::TelemetryDerived d;
  d.tcp_x_m = 0.5;
  char buf[cr10::app::kTelemetryDatagramBytes];
  const std::size_t n = cr10::app::format_telemetry_json(r, d, buf, sizeof buf);
  REQUIRE(n > 0);
  const std::string s(buf, n);
  FlatObject o;
  std::string error;
  REQUIRE(StrictParser(s).parse(o, error));
  REQUIRE(check_shape(o).empty());
  CHECK(o.values.at("timestamp").number == Approx(1234.567890).margin(1e-6));
  CHECK(o.values.at("state_name").text == "ACTIVE");
  CHECK(o.values.at("mode_name").text == "path");
  CHECK(o.values.at("gain").number == 1.25);
  CHECK(o.values.at("fault_causes").text == "none");

  SECTION("non-finite measurements (a FAULT with invalid feedback) are null, never NaN") {
    r.q_rad[2] = std::numeric_limits<double>::quiet_NaN();
    r.tau_nm[0] = std::numeric_limits<double>::infinity();
    const std::size_t m = cr10::app::format_telemetry_json(r, d, buf, sizeof buf);
    FlatObject o2;
    REQUIRE(StrictParser(std::string(buf, m)).parse(o2, error));
    CHECK(o2.values.at("q3_rad").kind == JsonValue::Kind::kNull);
    CHECK(o2.values.at("tau1_nm").kind == JsonValue::Kind::kNull);
  }
  SECTION("the longest values of every field still fit kTelemetryDatagramBytes") {
    const double wide = -1.234567e-300;
    r.t_ns = std::numeric_limits<std::int64_t>::max();
    r.tick = std::numeric_limits<std::uint64_t>::max();
    r.state = cr10::firmware::CoreState::kStopping;
    r.faults = (1U << cr10::firmware::kFaultBitCount) - 1U;  // every cause: the longest text
    r.buttons = r.shape_flags = r.limit_flags = r.missed = r.events = r.path_flags = 0xffffffffU;
    r.joy_vx = r.joy_vy = -1.234567e-30F;
    for (double* v : {&r.curvature, &r.gain, &r.cmd_vx_mps, &r.cmd_vy_mps, &r.lambda, &r.lag_m,
                      &r.lag_s, &r.ref_s_m, &r.ref_x_m, &r.ref_y_m, &r.intended_x_m,
                      &r.intended_y_m, &r.path_curvature_per_m}) {
      *v = wide;
    }
    r.cmd_vx_mps = r.cmd_vy_mps = -1.234567e300;  // their hypot is +inf: null
    for (auto* a : {&r.q_cmd_rad, &r.qd_cmd_radps, &r.q_rad, &r.tau_nm}) {
      a->fill(wide);
    }
    r.latency_ns = r.compute_ns = std::numeric_limits<std::int64_t>::min();
    for (double* v :
         {&d.tcp_x_m, &d.tcp_y_m, &d.tcp_z_m, &d.tcp_cmd_x_m, &d.tcp_cmd_y_m, &d.tcp_speed_mps}) {
      *v = wide;
    }
    const std::size_t m = cr10::app::format_telemetry_json(r, d, buf, sizeof buf);
    INFO("worst-case object: " << m << " bytes");
    REQUIRE(m > 0);
    REQUIRE(m < cr10::app::kTelemetryDatagramBytes);
    FlatObject o2;
    REQUIRE(StrictParser(std::string(buf, m)).parse(o2, error));
    REQUIRE(check_shape(o2).empty());
    CHECK(o2.values.at("fault_causes").text.find('+') != std::string::npos);
  }
  SECTION("a buffer too small gives 0, never a cut object") {
    CHECK(cr10::app::format_telemetry_json(r, d, buf, 100) == 0);
  }
}

TEST_CASE("the telemetry spec udp:PORT is loopback and a remote host needs allow_remote",
          "[telemetry]") {
  cr10::app::TelemetryTarget t;
  std::string e;
  REQUIRE(cr10::app::parse_telemetry_spec("udp:9870", false, t, e) ==
          cr10::app::TelemetrySpecStatus::kOk);
  CHECK(t.host == "127.0.0.1");
  CHECK(t.port == 9870);
  CHECK(t.loopback);
  REQUIRE(cr10::app::parse_telemetry_spec("udp:127.0.0.2:9871", false, t, e) ==
          cr10::app::TelemetrySpecStatus::kOk);
  CHECK(t.loopback);
  CHECK(cr10::app::parse_telemetry_spec("udp:192.0.2.1:9870", false, t, e) ==
        cr10::app::TelemetrySpecStatus::kRemoteRefused);
  CHECK(e.find("--telemetry-allow-remote") != std::string::npos);
  CHECK(cr10::app::parse_telemetry_spec("udp:192.0.2.1:9870", true, t, e) ==
        cr10::app::TelemetrySpecStatus::kOk);
  CHECK_FALSE(t.loopback);
  for (const char* bad : {"tcp:9870", "udp:", "udp:0", "udp:65536", "udp:12a", "udp::9870", "9870",
                          "udp:127.0.0.1:-1"}) {
    INFO(bad);
    CHECK(cr10::app::parse_telemetry_spec(bad, true, t, e) ==
          cr10::app::TelemetrySpecStatus::kBadSpec);
  }
}

TEST_CASE(
    "cr10-teleop telemetry in lockstep sends one JSON datagram per tick with strictly "
    "increasing timestamps and the count matches the summary exactly",
    "[telemetry][process]") {
  const int port = 39600;
  Receiver rx(port);
  const int st =
      run({CR10_TELEOP_BIN, "--link", "sim", "--mode", "path", "--joystick", "pattern:ellipse",
           "--duration", "30", "--telemetry", "udp:127.0.0.1:" + std::to_string(port)},
          "telemetry_lockstep");
  rx.finish();
  const std::string out = read_file("telemetry_lockstep.out");
  INFO(out << read_file("telemetry_lockstep.err"));
  REQUIRE(exit_code(st) == 0);
  const Summary s = parse_summary(out);
  REQUIRE(s.telemetry);
  CHECK(s.target == "udp:127.0.0.1:" + std::to_string(port));
  // 30 s: the run loop drains the record ring in bursts of half its 4096 records, more than the
  // sender's ring holds, so the sender usually drops some here: the relation must stay exact.
  REQUIRE(s.ticks > 3750);
  REQUIRE(s.record_drops == 0);
  // Every record is offered; the sender's ring may fill in lockstep (the run outpaces it).
  CHECK(s.offered == s.ticks);
  CHECK(s.sent + s.ring_drops + s.send_errors == s.offered);
  CHECK(s.send_errors == 0);
  INFO("received " << rx.datagrams.size() << ", kernel drops at the receiver " << rx.kernel_drops);
  CHECK(rx.datagrams.size() + rx.kernel_drops == s.sent);
  CHECK(rx.datagrams.size() == s.ticks - s.ring_drops - rx.kernel_drops);
  REQUIRE(!rx.datagrams.empty());
  const std::vector<double> t = check_datagrams(rx.datagrams);
  // Without losses the stream is every tick: 8 ms apart from 0.
  if (s.ring_drops == 0 && rx.kernel_drops == 0) {
    CHECK(t.front() == 0.0);
    for (std::size_t i = 1; i < t.size(); ++i) {
      REQUIRE(t[i] - t[i - 1] == Approx(0.008).margin(1e-6));
    }
  }
}

TEST_CASE("cr10-teleop telemetry-rate decimates by record time to ceil(ticks / 5) at 25 Hz",
          "[telemetry][process]") {
  const int port = 39601;
  Receiver rx(port);
  const int st =
      run({CR10_TELEOP_BIN, "--link", "sim", "--joystick", "pattern:figure-eight", "--duration",
           "3", "--telemetry", "udp:" + std::to_string(port), "--telemetry-rate", "25"},
          "telemetry_rate");
  rx.finish();
  const std::string out = read_file("telemetry_rate.out");
  INFO(out << read_file("telemetry_rate.err"));
  REQUIRE(exit_code(st) == 0);
  const Summary s = parse_summary(out);
  REQUIRE(s.telemetry);
  REQUIRE(s.record_drops == 0);
  CHECK(s.offered == (s.ticks + 4) / 5);  // ticks 0, 5, 10, ... (40 ms at the 8 ms tick)
  CHECK(s.sent + s.ring_drops + s.send_errors == s.offered);
  CHECK(rx.datagrams.size() + rx.kernel_drops == s.sent);
  const std::vector<double> t = check_datagrams(rx.datagrams);
  REQUIRE(t.size() >= 2);
  for (std::size_t i = 1; i < t.size(); ++i) {
    REQUIRE(t[i] - t[i - 1] >= 0.040 - 1e-6);
  }
}

TEST_CASE(
    "cr10-teleop telemetry in real time is fed by the logger thread and the count relation "
    "holds",
    "[telemetry][process]") {
  const int port = 39602;
  Receiver rx(port);
  const int st =
      run({CR10_TELEOP_BIN, "--realtime", "--allow-no-rt", "--link", "sim", "--joystick",
           "pattern:ellipse", "--duration", "1.5", "--telemetry", "udp:" + std::to_string(port)},
          "telemetry_rt");
  rx.finish();
  const std::string out = read_file("telemetry_rt.out");
  const std::string err = read_file("telemetry_rt.err");
  INFO(out << err);
  REQUIRE(exit_code(st) == 0);
  const Summary s = parse_summary(out);
  REQUIRE(s.telemetry);
  CHECK(s.offered == s.ticks - s.record_drops);
  CHECK(s.sent + s.ring_drops + s.send_errors == s.offered);
  CHECK(rx.datagrams.size() + rx.kernel_drops == s.sent);
  REQUIRE(!rx.datagrams.empty());
  (void)check_datagrams(rx.datagrams);
  // stderr is not a terminal here: no status line (it would redraw with '\r').
  CHECK(err.find('\r') == std::string::npos);
}

TEST_CASE("cr10-teleop refuses a non-loopback telemetry host with exit 2 unless allowed",
          "[telemetry][process]") {
  const std::string remote = "udp:192.0.2.1:39603";  // TEST-NET-1: nothing answers
  const int refused = run({CR10_TELEOP_BIN, "--link", "sim", "--joystick", "pattern:ellipse",
                           "--duration", "1", "--telemetry", remote},
                          "telemetry_remote_refused");
  const std::string err = read_file("telemetry_remote_refused.err");
  INFO(err);
  CHECK(exit_code(refused) == 2);
  CHECK(err.find("not a loopback address") != std::string::npos);
  CHECK(err.find("--telemetry-allow-remote") != std::string::npos);
  CHECK(read_file("telemetry_remote_refused.out").find("ticks") == std::string::npos);

  const int allowed = run({CR10_TELEOP_BIN, "--link", "sim", "--joystick", "pattern:ellipse",
                           "--duration", "1", "--telemetry", remote, "--telemetry-allow-remote"},
                          "telemetry_remote_allowed");
  const std::string out = read_file("telemetry_remote_allowed.out");
  INFO(out << read_file("telemetry_remote_allowed.err"));
  REQUIRE(exit_code(allowed) == 0);
  const Summary s = parse_summary(out);
  REQUIRE(s.telemetry);
  CHECK(s.target == remote);
  CHECK(s.offered == s.ticks);
  // Sending may fail here (no route): every record is accounted for either way.
  CHECK(s.sent + s.ring_drops + s.send_errors == s.offered);

  for (const char* bad : {"udp:0", "tcp:127.0.0.1:39604", "udp:127.0.0.1:x"}) {
    const int st = run({CR10_TELEOP_BIN, "--link", "sim", "--duration", "1", "--telemetry", bad},
                       "telemetry_bad_spec");
    INFO(bad << ": " << read_file("telemetry_bad_spec.err"));
    CHECK(exit_code(st) == 2);
  }
}

TEST_CASE(
    "the status line redraws about 4 times a second of record time and ends with a newline "
    "and is off without a stream",
    "[telemetry]") {
  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  cr10::firmware::TickRecord r;
  r.q_rad = {0.0, 0.3, -2.0, 0.3, 1.57, 0.0};
  {
    cr10::app::StatusLine line(f, config.model);
    for (int k = 0; k < 250; ++k) {  // 2 s at 8 ms
      r.t_ns = static_cast<std::int64_t>(k) * 8'000'000;
      r.tick = static_cast<std::uint64_t>(k);
      r.state = k < 125 ? cr10::firmware::CoreState::kIdle : cr10::firmware::CoreState::kActive;
      r.missed = k == 200 ? 2U : 0U;
      line.update(r);
    }
    line.finish();
    line.finish();  // idempotent
  }
  std::rewind(f);
  std::string text;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
    text.append(buf, n);
  }
  std::fclose(f);
  std::size_t draws = 0;
  for (std::size_t p = text.find("\r\033[K"); p != std::string::npos;
       p = text.find("\r\033[K", p + 1)) {
    ++draws;
  }
  INFO(text);
  CHECK(draws == 8);  // t = 0, 0.25, ..., 1.75 s
  REQUIRE(!text.empty());
  CHECK(text.back() == '\n');
  CHECK(std::count(text.begin(), text.end(), '\n') == 1);
  CHECK(text.find("ACTIVE") != std::string::npos);
  CHECK(text.find("missed 2") != std::string::npos);

  char line_buf[160];
  r.mode = 3;
  r.faults = cr10::firmware::kFaultLink | cr10::firmware::kFaultTracking;
  r.lag_m = 0.0123;
  const std::size_t len = cr10::app::StatusLine::format(r, 0.1234, 7, line_buf, sizeof line_buf);
  const std::string l(line_buf, len);
  INFO(l);
  CHECK(l.find("v 0.123 m/s") != std::string::npos);
  CHECK(l.find("lag 12.3 mm") != std::string::npos);
  CHECK(l.find("faults link+1") != std::string::npos);
  CHECK(l.find("missed 7") != std::string::npos);
  CHECK(l.size() <= 100);

  cr10::app::StatusLine off(nullptr, config.model);
  off.update(r);  // nothing to write to: must not crash
  off.interrupt();
  off.finish();
}

TEST_CASE("cr10-plot draws a PNG of a run log and exits 2 on a missing or bad file",
          "[telemetry][plot][process]") {
  const int log_st = run({CR10_TELEOP_BIN, "--link", "sim", "--mode", "path", "--joystick",
                          "pattern:ellipse", "--duration", "3", "--log", "plot_input.csv"},
                         "plot_log");
  REQUIRE(exit_code(log_st) == 0);
  std::remove("plot_out.png");
  const int st = run({CR10_PLOT_BIN, "plot_input.csv", "--out", "plot_out.png"}, "plot_ok");
  INFO(read_file("plot_ok.err"));
  REQUIRE(exit_code(st) == 0);
  const std::string png = read_file("plot_out.png");
  REQUIRE(png.size() > 10000);
  CHECK(png.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0);

  const int missing =
      run({CR10_PLOT_BIN, "no_such_log.csv", "--out", "plot_missing.png"}, "plot_missing");
  const std::string err = read_file("plot_missing.err");
  INFO(err);
  CHECK(exit_code(missing) == 2);
  CHECK(err.find("no_such_log.csv") != std::string::npos);

  {
    std::ofstream bad("plot_bad.csv");
    bad << "this,is,not\na,run,log\n";
  }
  const int bad_st = run({CR10_PLOT_BIN, "plot_bad.csv", "--out", "plot_bad.png"}, "plot_bad");
  INFO(read_file("plot_bad.err"));
  CHECK(exit_code(bad_st) == 2);
  CHECK(read_file("plot_bad.err").find("plot_bad.csv") != std::string::npos);
}

TEST_CASE("the PlotJuggler layout names only series the telemetry sends", "[telemetry]") {
  const std::string xml = read_file(std::string(CR10_SOURCE_DIR) + "/tools/plot/cr10_teleop.xml");
  REQUIRE(!xml.empty());
  const std::vector<std::string>& fields = expected_fields();
  const std::regex series(R"re((?:name|curve_x|curve_y)="/([A-Za-z0-9_]+)")re");
  std::size_t n = 0;
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), series); it != std::sregex_iterator();
       ++it) {
    const std::string key = (*it)[1];
    INFO(key);
    CHECK(std::find(fields.begin(), fields.end(), key) != fields.end());
    ++n;
  }
  CHECK(n >= 30);  // path x-y, speeds, curvature, gain, lag, state, joints, torques
  CHECK(xml.find("mode=\"XYPlot\"") != std::string::npos);
  // XML forbids "--" inside a comment (PlotJuggler would refuse the file).
  for (std::size_t c = xml.find("<!--"); c != std::string::npos; c = xml.find("<!--", c + 4)) {
    const std::size_t end = xml.find("-->", c + 4);
    REQUIRE(end != std::string::npos);
    CHECK(xml.substr(c + 4, end - c - 4).find("--") == std::string::npos);
  }
}
