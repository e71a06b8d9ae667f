// cr10-analyze and cr10-replay as processes, interrupted: SIGINT or SIGTERM during a long
// analysis (or a long replayed run) ends them with exit code 130 and a line on stderr that says
// what was interrupted. The 10 s bound after the signal only detects a hang (the tools stop in
// well under a second); the time taken is printed, never judged.
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>
#include "child_process.hpp"
#include "test_files.hpp"

extern char** environ;

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kHangBound_s = 10.0;

fs::path temp_dir() {
  static const fs::path dir = cr10::test::process_temp_dir("interrupt");
  return dir;
}

std::string slurp(const fs::path& p) {
  return cr10::test::slurp(p);
}

using cr10::test::Child;

Child spawn(const std::vector<std::string>& args, const std::string& tag) {
  return cr10::test::spawn_child(args, (temp_dir() / (tag + ".out")).string(),
                                 (temp_dir() / (tag + ".err")).string());
}

int wait_for(Child& c, double timeout_s) {
  return cr10::test::wait_child(c, timeout_s);
}

// A run log of `rows` ticks with the columns cr10-analyze reads: laps of a figure-eight, the
// arm 2 mm beside the intended path. 10^5 rows take cr10-analyze a few tenths of a second.
fs::path write_long_log(std::size_t rows) {
  const fs::path p = temp_dir() / "long-log.csv";
  std::FILE* f = std::fopen(p.string().c_str(), "w");
  REQUIRE(f != nullptr);
  std::fputs(
      "t_s,state,mode,joy_vx,joy_vy,curvature,gain,cmd_vx_mps,cmd_vy_mps,limit_flags,tau1_nm,"
      "tau2_nm,tau3_nm,tau4_nm,tau5_nm,tau6_nm,tcp_x_m,tcp_y_m,latency_ns\n",
      f);
  const double dt = 0.008;
  const double k_v = 0.2;
  double x = 0.5;
  double y = -0.2;
  for (std::size_t k = 0; k < rows; ++k) {
    const double t = static_cast<double>(k) * dt;
    const bool moving = k >= 50 && k + 50 < rows;
    const double s = 2.0 * 3.141592653589793 * t / 4.0;
    const double vx = moving ? 0.6 * std::cos(s) : 0.0;
    const double vy = moving ? 0.6 * std::cos(2.0 * s) : 0.0;
    std::fprintf(f,
                 "%.6f,%s,direct,%.6f,%.6f,0,1,%.6f,%.6f,0,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.9f,"
                 "%.9f,0\n",
                 t, moving ? "ACTIVE" : "IDLE", vx, vy, k_v * vx, k_v * vy, std::sin(t),
                 std::cos(t), 0.5 * std::sin(2 * t), 1.0, 2.0, 3.0, x + 0.002, y);
    x += k_v * vx * dt;
    y += k_v * vy * dt;
  }
  REQUIRE(std::fclose(f) == 0);
  return p;
}

struct Interrupted {
  int status = -1;
  double after_signal_s = 0.0;
  std::string err;
};

Interrupted interrupt_after(const std::vector<std::string>& args, const std::string& tag,
                            double delay_s, int signum) {
  Child c = spawn(args, tag);
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  const auto t0 = Clock::now();
  REQUIRE(kill(c.pid, signum) == 0);
  Interrupted r;
  r.status = wait_for(c, kHangBound_s);
  r.after_signal_s = std::chrono::duration<double>(Clock::now() - t0).count();
  r.err = slurp(c.err_path);
  return r;
}

}  // namespace

TEST_CASE("cr10-analyze stops on SIGINT and SIGTERM with exit code 130", "[tools][analyze]") {
  const fs::path log = write_long_log(100000);
  // The same log many times: tens of seconds of work, so the signal finds it busy.
  std::vector<std::string> args = {CR10_ANALYZE_BIN, "--csv"};
  for (int i = 0; i < 100; ++i) {
    args.push_back(log.string());
  }
  for (const int signum : {SIGINT, SIGTERM}) {
    for (const double delay_s : {0.3, 1.5}) {
      const Interrupted r = interrupt_after(args, "analyze", delay_s, signum);
      INFO("signal " << signum << " after " << delay_s << " s; stderr: " << r.err);
      REQUIRE(r.status != -1);  // -1: still running 10 s after the signal (killed)
      REQUIRE(WIFEXITED(r.status));
      CHECK(WEXITSTATUS(r.status) == 130);
      const bool reading = r.err.find("interrupted while reading") != std::string::npos;
      const bool computing =
          r.err.find("interrupted while computing the metrics of") != std::string::npos;
      CHECK((reading || computing));
      CHECK(r.err.find("logs done") != std::string::npos);
      CHECK(slurp(temp_dir() / "analyze.out").empty());  // no partial table
      WARN("cr10-analyze: " << (reading ? "reading" : "computing") << " interrupted, exit "
                            << r.after_signal_s << " s after the signal");
    }
  }
}

TEST_CASE("cr10-replay stops a long run on SIGINT with a controlled stop and exit code 130",
          "[tools][replay]") {
  const fs::path dir = temp_dir() / "replay";
  const std::vector<std::string> args = {
      CR10_REPLAY_BIN, "--joystick", "pattern:ellipse,duration=80000,delay=0.1",
      "--mode",        "direct",     "--out-dir",
      dir.string(),    "--name",     "long"};
  const Interrupted r = interrupt_after(args, "replay", 1.0, SIGINT);
  INFO("stderr: " << r.err);
  REQUIRE(r.status != -1);
  REQUIRE(WIFEXITED(r.status));
  CHECK(WEXITSTATUS(r.status) == 130);
  CHECK(r.err.find("interrupted while running") != std::string::npos);
  CHECK(r.err.find("repetition 0") != std::string::npos);
  // The log of the cut run is there and ends with a whole line (the logger finished it).
  const std::string text = slurp(dir / "long-direct-rep0.csv");
  REQUIRE(!text.empty());
  CHECK(text.back() == '\n');
  WARN("cr10-replay: exit " << r.after_signal_s << " s after the signal");
  fs::remove_all(dir);
}
