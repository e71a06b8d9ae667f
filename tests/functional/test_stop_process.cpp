// The stop requests, re-arm and log errors of the built programs, as an operator or systemd
// meets them: cr10-teleop as a process, signals, the simulated CR10 in lockstep or cr10-sim
// on loopback (ports of its own per test, so tests may run in parallel).
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include "child_process.hpp"
#include "test_files.hpp"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;

std::string read_file(const std::string& path) {
  return cr10::test::slurp(path);
}

using cr10::test::Child;
using cr10::test::wait_listening;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

//! The rows of a run log as fields, with the header's column index.
struct Log {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  [[nodiscard]] std::size_t col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) {
        return i;
      }
    }
    FAIL("no column " << name);
    return 0;
  }
  [[nodiscard]] double num(std::size_t row, const std::string& name) const {
    return std::stod(rows[row][col(name)]);
  }
};

Log read_log(const std::string& path) {
  Log log;
  std::ifstream in(path);
  std::string line;
  if (std::getline(in, line)) {
    log.header = cr10::test::split_csv(line);
  }
  while (std::getline(in, line)) {
    std::vector<std::string> f = cr10::test::split_csv(line);
    if (f.size() == log.header.size()) {
      log.rows.push_back(std::move(f));
    }
  }
  return log;
}

//! Stop time the summary printed ("stopped by ... at rest X s later").
double summary_stop_time(const std::string& out) {
  const std::size_t p = out.find("at rest ");
  if (p == std::string::npos) {
    return -1.0;
  }
  return std::stod(out.substr(p + 8));
}

//! "q" 3 "_rad" -> "q3_rad" (appended piecewise: GCC 12 warns falsely on operator+ chains).
std::string joint_column(const char* prefix, int joint, const char* suffix) {
  std::string s(prefix);
  s += std::to_string(joint);
  s += suffix;
  return s;
}

//! Commanded joint accelerations of the log, as a fraction of the limit (2 rad/s^2, the
//! shipped model's conservative limit, docs/architecture.md).
double max_qdd_fraction(const Log& log, std::size_t from) {
  double m = 0.0;
  for (std::size_t k = std::max<std::size_t>(from, 1); k < log.rows.size(); ++k) {
    const double dt = log.num(k, "t_s") - log.num(k - 1, "t_s");
    if (dt <= 0.0) {
      continue;
    }
    for (int j = 1; j <= 6; ++j) {
      const std::string c = joint_column("qd_cmd", j, "_radps");
      m = std::max(m, std::abs(log.num(k, c) - log.num(k - 1, c)) / dt / 2.0);
    }
  }
  return m;
}

//! A configuration for cr10-teleop with its own Dobot ports (the shipped model file).
std::string write_tcp_config(const std::string& path, int base_port) {
  std::ofstream f(path);
  f << "model_file: " << CR10_SOURCE_DIR << "/config/cr10_model.yaml\n"
    << "link:\n  dobot:\n    dashboard_port: " << base_port
    << "\n    motion_port: " << base_port + 1 << "\n    feedback_port: " << base_port + 2 << "\n";
  return path;
}

std::vector<std::string> sim_args(int base_port, const std::vector<std::string>& extra) {
  std::vector<std::string> a{CR10_SIM_BIN,
                             "--dashboard-port",
                             std::to_string(base_port),
                             "--motion-port",
                             std::to_string(base_port + 1),
                             "--feedback-port",
                             std::to_string(base_port + 2)};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

//! Waits until something listens on 127.0.0.1:port (the simulator is up).
void stop_request_case(const std::vector<std::string>& link_args, int signum, int second_signal,
                       const std::string& tag) {
  const std::string log_path = tag + ".csv";
  std::vector<std::string> args{
      CR10_TELEOP_BIN, "--realtime", "--allow-no-rt", "--joystick", "pattern:ellipse,duration=100",
      "--log",         log_path};
  args.insert(args.end(), link_args.begin(), link_args.end());
  Child c = cr10::test::spawn_child(args, tag);
  std::this_thread::sleep_for(std::chrono::seconds(3));
  REQUIRE(kill(c.pid, signum) == 0);
  const Clock::time_point t_signal = Clock::now();
  if (second_signal != 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    kill(c.pid, second_signal);
  }
  const int status = cr10::test::wait_child(c, 10.0);
  const double t_exit = seconds_since(t_signal);
  const std::string out = read_file(c.out_path);
  const std::string err = read_file(c.err_path);
  INFO("stdout:\n" << out << "\nstderr:\n" << err);
  REQUIRE(status != -1);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  const double stop_s = summary_stop_time(out);
  CHECK(stop_s > 0.0);
  CHECK(stop_s < 1.0);
  CHECK(t_exit <= stop_s + 1.0);
  CHECK(out.find("stopped by       stop request (signal)") != std::string::npos);
  if (second_signal != 0) {
    CHECK(err.find("stop already in progress") != std::string::npos);
  }
  const Log log = read_log(log_path);
  REQUIRE(log.rows.size() > 100U);
  const std::size_t st = log.col("state");
  CHECK(log.rows.back()[st] == "IDLE");
  bool was_active = false;
  for (const auto& r : log.rows) {
    was_active = was_active || r[st] == "ACTIVE";
  }
  CHECK(was_active);
  CHECK(max_qdd_fraction(log, 0) <= 1.0 + 2e-3);  // t_s has 1 us resolution
  std::remove(log_path.c_str());
  std::remove(c.out_path.c_str());
  std::remove(c.err_path.c_str());
}

}  // namespace

TEST_CASE("SIGINT and SIGTERM in ACTIVE stop the arm under control and exit 0 (sim link)",
          "[process][stop]") {
  SECTION("SIGINT, then a second SIGINT during the stop") {
    stop_request_case({"--link", "sim"}, SIGINT, SIGINT, "proc_sigint_sim");
  }
  SECTION("SIGTERM, as systemctl stop sends it") {
    stop_request_case({"--link", "sim"}, SIGTERM, SIGTERM, "proc_sigterm_sim");
  }
}

TEST_CASE("SIGINT in ACTIVE on the Dobot link to cr10-sim: controlled stop, exit 0",
          "[process][stop][tcp]") {
  const int port = 39100;
  Child sim = cr10::test::spawn_child(sim_args(port, {}), "proc_sim_sigint");
  REQUIRE(wait_listening(port, 5.0));
  const std::string cfg = write_tcp_config("proc_sigint_tcp.yaml", port);
  stop_request_case({"--config", cfg, "--link", "tcp:127.0.0.1"}, SIGINT, 0, "proc_sigint_tcp");
  kill(sim.pid, SIGTERM);
  cr10::test::wait_child(sim, 5.0);
  std::remove(cfg.c_str());
}

TEST_CASE("the end of --duration stops a longer run under control, exit 0", "[process][stop]") {
  const std::string log_path = "proc_duration.csv";
  Child c = cr10::test::spawn_child(
      {CR10_TELEOP_BIN, "--realtime", "--allow-no-rt", "--link", "sim", "--joystick",
       "pattern:ellipse,duration=100", "--duration", "3", "--log", log_path},
      "proc_duration");
  const int status = cr10::test::wait_child(c, 15.0);
  const double t = seconds_since(c.started);
  const std::string out = read_file(c.out_path);
  INFO(out << read_file(c.err_path));
  REQUIRE(status != -1);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(out.find("stopped by       end of --duration") != std::string::npos);
  const double stop_s = summary_stop_time(out);
  CHECK(stop_s > 0.0);
  CHECK(t <= 3.0 + stop_s + 1.0);
  const Log log = read_log(log_path);
  REQUIRE(log.rows.size() > 100U);
  CHECK(log.rows.back()[log.col("state")] == "IDLE");
  CHECK(log.num(log.rows.size() - 1, "t_s") < 3.0 + stop_s + 0.1);
  CHECK(max_qdd_fraction(log, 0) <= 1.0 + 2e-3);  // t_s has 1 us resolution
  std::remove(log_path.c_str());
}

TEST_CASE("log write errors exit 1 with the cause, a closed stdout pipe is one", "[process][log]") {
  SECTION("--log /dev/full") {
    Child c = cr10::test::spawn_child({CR10_TELEOP_BIN, "--link", "sim", "--joystick",
                                       "pattern:ellipse,duration=3", "--log", "/dev/full"},
                                      "proc_devfull");
    const int status = cr10::test::wait_child(c, 30.0);
    const std::string err = read_file(c.err_path);
    const std::string out = read_file(c.out_path);
    INFO(out << err);
    REQUIRE(status != -1);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 1);
    CHECK(err.find("No space left on device") != std::string::npos);
    CHECK(out.find("log              FAILED") != std::string::npos);
    CHECK(out.find("final state      IDLE") != std::string::npos);
  }
  SECTION("--log - into a reader that stops early (SIGPIPE)") {
    const std::string cmd = std::string("bash -c 'set -o pipefail; ") + CR10_TELEOP_BIN +
                            " --realtime --allow-no-rt --link sim --joystick "
                            "pattern:ellipse,duration=4 --log - 2>proc_pipe.err "
                            "| head -c 20000 >/dev/null'";
    const int status = std::system(cmd.c_str());
    const std::string err = read_file("proc_pipe.err");
    INFO(err);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 1);  // not 141 (killed by SIGPIPE)
    CHECK(err.find("run log:") != std::string::npos);
    CHECK(err.find("Broken pipe") != std::string::npos);
    CHECK(err.find("final state      IDLE") != std::string::npos);  // the summary, on stderr
    std::remove("proc_pipe.err");
  }
}

TEST_CASE("a robot alarm from cr10-sim is logged as a robot fault with its cause",
          "[process][faults][tcp]") {
  const int port = 39110;
  Child sim = cr10::test::spawn_child(sim_args(port, {"--alarm-after", "3"}), "proc_sim_alarm");
  REQUIRE(wait_listening(port, 5.0));
  const std::string cfg = write_tcp_config("proc_alarm.yaml", port);
  const std::string log_path = "proc_alarm.csv";
  Child c = cr10::test::spawn_child(
      {CR10_TELEOP_BIN, "--config", cfg, "--link", "tcp:127.0.0.1", "--allow-no-rt", "--joystick",
       "pattern:ellipse,duration=100", "--duration", "5", "--log", log_path},
      "proc_alarm");
  const int status = cr10::test::wait_child(c, 20.0);
  const std::string out = read_file(c.out_path);
  INFO(out << read_file(c.err_path));
  REQUIRE(status != -1);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 3);  // ended in FAULT
  CHECK(out.find("fault cause      robot-alarm") != std::string::npos);
  CHECK(out.find("fault cause      link") == std::string::npos);
  const std::string err = read_file(c.err_path);
  CHECK(err.find("FAULT robot-alarm: the robot reports an alarm") != std::string::npos);
  const Log log = read_log(log_path);
  REQUIRE(!log.rows.empty());
  // The first fault is the alarm, classified as a robot fault. Later causes may join it while
  // the arm holds in FAULT (a feedback stall on a loaded machine under the sanitizers is a real
  // feedback-stale fault, and the product reports it as such).
  std::string first_causes;
  for (const auto& row : log.rows) {
    if (row[log.col("fault_causes")] != "none" && !row[log.col("fault_causes")].empty()) {
      first_causes = row[log.col("fault_causes")];
      break;
    }
  }
  CHECK(first_causes == "robot-alarm");
  CHECK(log.rows.back()[log.col("fault_causes")].find("robot-alarm") != std::string::npos);
  kill(sim.pid, SIGTERM);
  cr10::test::wait_child(sim, 5.0);
  std::remove(cfg.c_str());
  std::remove(log_path.c_str());
}

TEST_CASE("re-arm after the arm moved 30 degrees while the link was down: never driven back",
          "[process][rearm][tcp]") {
  const int port = 39120;
  // The operator: deadman held and the stick pushed from 0.5 s; released at 9 s, pressed at
  // 9.5 s (the link reconnects), released at 11 s and pressed at 11.5 s (re-arm), then moving.
  const std::string session = "proc_rearm_session.csv";
  {
    std::ofstream f(session);
    f << "t_s,vx,vy,buttons\n";
    for (int k = 0; k <= 1500; ++k) {
      const double t = k * 0.01;
      const bool held = (t >= 0.5 && t < 9.0) || (t >= 9.5 && t < 11.0) || t >= 11.5;
      const double vx = t >= 0.5 ? 0.5 * std::cos(t) : 0.0;
      const double vy = t >= 0.5 ? 0.5 * std::sin(t) : 0.0;
      f << t << ',' << vx << ',' << vy << ',' << (held ? 1 : 0) << '\n';
    }
  }
  Child sim1 = cr10::test::spawn_child(sim_args(port, {}), "proc_sim_rearm1");
  REQUIRE(wait_listening(port, 5.0));
  const std::string cfg = write_tcp_config("proc_rearm.yaml", port);
  const std::string log_path = "proc_rearm.csv";
  Child c = cr10::test::spawn_child(
      {CR10_TELEOP_BIN, "--config", cfg, "--link", "tcp:127.0.0.1", "--allow-no-rt", "--joystick",
       "session:" + session, "--log", log_path},
      "proc_rearm");
  std::this_thread::sleep_for(std::chrono::seconds(3));
  kill(sim1.pid, SIGKILL);  // the controller vanishes mid-motion
  cr10::test::wait_child(sim1, 5.0);
  std::this_thread::sleep_for(std::chrono::seconds(2));
  Child sim2 =
      cr10::test::spawn_child(sim_args(port, {"--q0", "30,0,90,0,-90,0"}), "proc_sim_rearm2");
  const int status = cr10::test::wait_child(c, 40.0);
  const std::string out = read_file(c.out_path);
  INFO(out << read_file(c.err_path));
  kill(sim2.pid, SIGTERM);
  cr10::test::wait_child(sim2, 5.0);
  REQUIRE(status != -1);
  REQUIRE(WIFEXITED(status));
  const Log log = read_log(log_path);
  REQUIRE(log.rows.size() > 500U);
  // From the first row that measures the moved arm (J1 near 30 degrees) on: every command is
  // within noise of the measurement until the re-arm, and the measured joint speeds stay inside
  // the 1 rad/s limit (finite differences of the measured joints).
  const double j1_moved = 30.0 * M_PI / 180.0;
  std::size_t back = log.rows.size();
  for (std::size_t k = 0; k < log.rows.size(); ++k) {
    if (std::abs(log.num(k, "q1_rad") - j1_moved) < 0.05) {
      back = k;
      break;
    }
  }
  REQUIRE(back < log.rows.size());
  std::size_t first_sent = log.rows.size();
  for (std::size_t k = back; k < log.rows.size(); ++k) {
    if (log.num(k, "cmd_seq") > 0.0) {  // a command was written on this tick
      first_sent = k;
      break;
    }
  }
  REQUIRE(first_sent < log.rows.size());
  CHECK(std::abs(log.num(first_sent, "q_cmd1_rad") - log.num(first_sent, "q1_rad")) < 1e-3);
  double qd_max = 0.0;
  for (std::size_t k = back + 1; k < log.rows.size(); ++k) {
    const double dt = log.num(k, "t_s") - log.num(k - 1, "t_s");
    for (int j = 1; j <= 6; ++j) {
      const std::string q = joint_column("q", j, "_rad");
      qd_max = std::max(qd_max, std::abs(log.num(k, q) - log.num(k - 1, q)) / dt);
    }
  }
  CHECK(qd_max <= 1.0 * 1.1);
  // J1 is never driven back towards the old pose: it stays within the motion the operator
  // commanded after the re-arm (a 0.5 stick for 3.5 s moves the TCP a few cm, J1 < 0.2 rad).
  double j1_min = 1e9;
  for (std::size_t k = back; k < log.rows.size(); ++k) {
    j1_min = std::min(j1_min, log.num(k, "q1_rad"));
  }
  CHECK(j1_min > j1_moved - 0.2);
  // It moved again after the re-arm, and the run ended at rest.
  bool active_after = false;
  for (std::size_t k = back; k < log.rows.size(); ++k) {
    active_after = active_after || log.rows[k][log.col("state")] == "ACTIVE";
  }
  CHECK(active_after);
  CHECK(log.rows.back()[log.col("state")] != "ACTIVE");
  std::remove(cfg.c_str());
  std::remove(log_path.c_str());
  std::remove(session.c_str());
}

TEST_CASE("a robot that does not answer is a run-time failure (exit 1), not a bad argument",
          "[process][tcp]") {
  const int port = 39130;  // nothing listens here
  const std::string cfg = "proc_noanswer.yaml";
  {
    std::ofstream f(cfg);
    f << "model_file: " << CR10_SOURCE_DIR << "/config/cr10_model.yaml\n"
      << "link:\n  dobot:\n    dashboard_port: " << port << "\n    motion_port: " << port + 1
      << "\n    feedback_port: " << port + 2 << "\n    connect_timeout_s: 0.2\n";
  }
  Child c = cr10::test::spawn_child({CR10_TELEOP_BIN, "--config", cfg, "--link", "tcp:127.0.0.1",
                                     "--allow-no-rt", "--joystick", "pattern:ellipse,duration=2"},
                                    "proc_noanswer");
  const int status = cr10::test::wait_child(c, 30.0);
  INFO(read_file(c.err_path));
  REQUIRE(status != -1);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 1);
  std::remove(cfg.c_str());
}
