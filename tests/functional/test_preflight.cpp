// Preflight of cr10-teleop: which rows are required, what a missing gamepad, a broken
// configuration or an unreachable controller do to the verdict. Network probes use loopback only.
#include <catch2/catch.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "app/preflight.hpp"

namespace {

using cr10::app::CheckNeed;
using cr10::app::PortProbe;
using cr10::app::PreflightOptions;

//! A TCP listener on 127.0.0.1 at an ephemeral port (closed in the destructor).
class Listener {
 public:
  Listener() {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    REQUIRE(fd_ >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    REQUIRE(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
    REQUIRE(::listen(fd_, 4) == 0);
    socklen_t len = sizeof a;
    REQUIRE(::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len) == 0);
    port_ = ntohs(a.sin_port);
  }
  ~Listener() { close(); }
  Listener(const Listener&) = delete;
  Listener& operator=(const Listener&) = delete;
  void close() {
    if (fd_ >= 0) {
      ::close(fd_);
      fd_ = -1;
    }
  }
  [[nodiscard]] int port() const { return port_; }

 private:
  int fd_ = -1;
  int port_ = 0;
};

//! A loopback port with nothing listening: bound, read, closed.
int closed_port() {
  Listener l;
  const int p = l.port();
  l.close();
  return p;
}

PreflightOptions sim_options() {
  PreflightOptions o;
  o.joystick_spec = "pattern:ellipse";
  o.link_spec = "sim";
  o.try_realtime = true;
  o.realtime_request.heap_reserve_bytes = 1024 * 1024;  // keep the probe light
  return o;
}

std::filesystem::path temp_dir(const char* tag) {
  std::mt19937_64 rng(0xC0FFEEULL ^ static_cast<unsigned long long>(::getpid()));
  const std::filesystem::path p =
      std::filesystem::temp_directory_path() /
      (std::string("cr10-preflight-") + tag + "-" + std::to_string(rng() % 1000000007ULL));
  std::filesystem::create_directories(p);
  return p;
}

}  // namespace

TEST_CASE("a TCP probe tells an open port from a refused one on loopback", "[preflight]") {
  Listener l;
  std::string msg;
  CHECK(cr10::app::probe_tcp_port("127.0.0.1", l.port(), 1.0, msg) == PortProbe::kOpen);
  CHECK(msg.find("connected") != std::string::npos);
  const int closed = closed_port();
  CHECK(cr10::app::probe_tcp_port("127.0.0.1", closed, 1.0, msg) == PortProbe::kRefused);
  CHECK(cr10::app::probe_tcp_port("127.0.0.1", 0, 1.0, msg) == PortProbe::kError);
  CHECK(cr10::app::probe_tcp_port("no-such-host.invalid", 29999, 0.5, msg) == PortProbe::kError);
}

TEST_CASE("the simulated setup passes with realtime only advisory", "[preflight]") {
  const auto report = cr10::app::run_preflight(sim_options());
  INFO([&report] {
    std::string s;
    for (const auto& r : report.rows) {
      s += r.name + (r.ok ? " ok: " : " failed: ") + r.detail + "\n";
    }
    return s;
  }());
  CHECK(report.ok());
  for (const char* name :
       {"config", "realtime", "rt-limits", "kernel", "cpu-isolation", "joystick", "link"}) {
    CHECK(report.find(name) != nullptr);
  }
  CHECK(report.find("realtime")->need == CheckNeed::kAdvisory);
  CHECK(report.find("link")->ok);
  CHECK(report.find("joystick")->ok);
  CHECK(report.find("dialect") == nullptr);
}

namespace {

//! Points `o` at a configuration whose link.dobot section gives these ports (the preflight
//! probes the ports cr10-teleop would connect to: the configuration's).
void use_ports(PreflightOptions& o, int dashboard, int feedback, int motion) {
  static int n = 0;
  const std::filesystem::path dir = temp_dir(("ports" + std::to_string(++n)).c_str());
  const std::filesystem::path file = dir / "ports.yaml";
  std::ofstream out(file);
  out << "model_file: " << CR10_SOURCE_DIR << "/config/cr10_model.yaml\n"
      << "link:\n  dobot:\n    dashboard_port: " << dashboard << "\n    feedback_port: " << feedback
      << "\n    motion_port: " << motion << "\n";
  out.close();
  REQUIRE(out);
  o.config_path = file.string();
}

}  // namespace

TEST_CASE("a hardware link makes realtime required", "[preflight]") {
  Listener dash;
  Listener feedback;
  PreflightOptions o = sim_options();
  o.link_spec = "tcp:127.0.0.1";
  use_ports(o, dash.port(), feedback.port(), closed_port());
  const auto report = cr10::app::run_preflight(o);
  const auto* rt = report.find("realtime");
  REQUIRE(rt != nullptr);
  CHECK(rt->need == CheckNeed::kRequired);
  // The verdict follows the required rows, whatever this machine grants.
  CHECK(report.ok() == (rt->ok && report.find("config")->ok && report.find("joystick")->ok &&
                        report.find("link")->ok));
}

TEST_CASE("an unreachable controller fails the link row, a closed motion port means V4",
          "[preflight]") {
  Listener dash;
  Listener feedback;
  PreflightOptions o = sim_options();
  o.try_realtime = false;
  const int closed = closed_port();
  use_ports(o, dash.port(), feedback.port(), closed);

  SECTION("both ports listen, motion port closed: reachable, V4") {
    o.link_spec = "tcp:127.0.0.1";
    const auto report = cr10::app::run_preflight(o);
    REQUIRE(report.find("link") != nullptr);
    CHECK(report.find("link")->ok);
    REQUIRE(report.find("dialect") != nullptr);
    CHECK(report.find("dialect")->need == CheckNeed::kAdvisory);
    CHECK(report.find("dialect")->detail.find("V4") != std::string::npos);
  }
  SECTION("a V3 controller (motion port listening) configured as v4 is flagged") {
    Listener motion;
    use_ports(o, dash.port(), feedback.port(), motion.port());
    o.link_spec = "tcp:127.0.0.1:v4";
    const auto report = cr10::app::run_preflight(o);
    REQUIRE(report.find("dialect") != nullptr);
    CHECK_FALSE(report.find("dialect")->ok);
    CHECK(report.find("dialect")->detail.find("mismatch") != std::string::npos);
  }
  SECTION("dashboard refused: link fails, verdict fails") {
    use_ports(o, closed, feedback.port(), closed);
    o.link_spec = "tcp:127.0.0.1";
    const auto report = cr10::app::run_preflight(o);
    CHECK_FALSE(report.find("link")->ok);
    CHECK(report.find("link")->detail.find("refused") != std::string::npos);
    CHECK_FALSE(report.ok());
  }
  SECTION("feedback port closed: link fails") {
    use_ports(o, dash.port(), closed, closed);
    o.link_spec = "tcp:127.0.0.1";
    const auto report = cr10::app::run_preflight(o);
    CHECK_FALSE(report.find("link")->ok);
    CHECK_FALSE(report.ok());
  }
}

TEST_CASE("no gamepad, a bad configuration and an unknown link each fail the preflight",
          "[preflight]") {
  PreflightOptions o = sim_options();
  o.try_realtime = false;
  const std::filesystem::path dir = temp_dir("input");
  SECTION("no gamepad in the input directory") {
    o.joystick_spec = "auto";
    o.input_dir = dir.string();
    const auto report = cr10::app::run_preflight(o);
    REQUIRE(report.find("joystick") != nullptr);
    CHECK_FALSE(report.find("joystick")->ok);
    CHECK(report.find("joystick")->detail.find("no suitable gamepad") != std::string::npos);
    CHECK_FALSE(report.ok());
  }
  SECTION("a configuration with an out-of-range value") {
    const std::filesystem::path cfg = dir / "bad.yaml";
    std::ofstream(cfg) << "tick:\n  period_s: 0.5\n";
    o.config_path = cfg.string();
    const auto report = cr10::app::run_preflight(o);
    CHECK_FALSE(report.find("config")->ok);
    CHECK(report.find("config")->detail.find("period_s") != std::string::npos);
    CHECK_FALSE(report.ok());
  }
  SECTION("an unknown link") {
    o.link_spec = "serial:/dev/ttyUSB0";
    const auto report = cr10::app::run_preflight(o);
    CHECK_FALSE(report.find("link")->ok);
    CHECK_FALSE(report.ok());
  }
  std::filesystem::remove_all(dir);
}

TEST_CASE("the printed table marks required failures and names the verdict", "[preflight]") {
  PreflightOptions o = sim_options();
  o.try_realtime = false;
  o.link_spec = "bogus";
  const auto report = cr10::app::run_preflight(o);
  char buf[8192] = {};
  std::FILE* f = ::fmemopen(buf, sizeof buf - 1, "w");
  REQUIRE(f != nullptr);
  report.print(f);
  std::fclose(f);
  const std::string text(buf);
  CHECK(text.find("CHECK") == 0);
  CHECK(text.find("link           required  FAIL") != std::string::npos);
  CHECK(text.find("NOT READY") != std::string::npos);
}
