// The run summary of cr10-teleop against an independent reading of its own log: the analysis
// library (cr10-analyze) computes beta and completion time from the logged measured joints, the
// summary computes them on the fly from the records; both must agree for the same run. And the
// summary's memory stays flat however long the service runs.
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fcntl.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/run_log.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "hal_host/scripted_joystick.hpp"
#include "hal_host/sim_robot_link.hpp"

namespace {

cr10::hal::JointArray to_array(const cr10::control::Vec6& v) {
  cr10::hal::JointArray a{};
  for (int i = 0; i < cr10::control::kJoints; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

std::filesystem::path temp_dir() {
  std::string tmpl = (std::filesystem::temp_directory_path() / "cr10-summary-XXXXXX").string();
  REQUIRE(::mkdtemp(tmpl.data()) != nullptr);
  return tmpl;
}

}  // namespace

TEST_CASE("the summary's beta and completion time equal cr10-analyze's for the same log",
          "[app][summary]") {
  const std::string pattern = GENERATE(std::string("ellipse"), std::string("figure-eight"));
  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  cr10::hal::PatternParams p;
  REQUIRE(cr10::hal::parse_pattern_name(pattern, p.pattern));
  p.duration_s = 12.0;
  cr10::hal::ScriptedJoystick joy(p, 7);
  cr10::hal::SimRobotLink link(config.model, cr10::hal::Cr10PlantParams{},
                               to_array(config.start_q_rad));
  std::string e;
  REQUIRE(joy.init(e));
  REQUIRE(link.init(e));
  const std::filesystem::path dir = temp_dir();
  cr10::app::RunOptions opt;
  opt.session_end_s = p.duration_s;
  opt.log_path = (dir / "run.csv").string();
  const cr10::app::RunSummary s = cr10::app::run_session(config, joy, link, opt);
  REQUIRE(s.error.empty());
  REQUIRE(s.log_error.empty());
  REQUIRE(s.beta_ok);

  cr10::analysis::RunLog log;
  REQUIRE(cr10::analysis::load_run_log(opt.log_path, log, e));
  const cr10::analysis::RunMetrics m = cr10::analysis::compute_run_metrics(log);
  REQUIRE(m.beta.ok);
  INFO(pattern << ": summary beta " << s.beta << ", analysis beta " << m.beta.beta);
  // The log carries the joints with 9 significant digits; the summary uses the doubles.
  CHECK(std::abs(s.beta - m.beta.beta) < 1e-4);
  CHECK(s.beta_n == m.beta.n);
  CHECK(std::abs(s.completion_time_s - m.completion_time_s) < 1e-9);
  std::filesystem::remove_all(dir);
}

namespace {

//! Peak RSS [KiB] of one lockstep cr10-teleop run of `duration_s` simulated seconds (no log;
//! 10 h take about 30 s in an optimized build).
long peak_rss_kib(double duration_s) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const std::string d = std::to_string(duration_s);
    const int null_fd = ::open("/dev/null", O_WRONLY);
    ::dup2(null_fd, 1);
    ::dup2(null_fd, 2);
    ::execl(CR10_TELEOP_BIN, CR10_TELEOP_BIN, "--link", "sim", "--joystick",
            "pattern:figure-eight,duration=86400", "--duration", d.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  int status = 0;
  rusage ru{};
  REQUIRE(::wait4(pid, &status, 0, &ru) == pid);
  REQUIRE(WIFEXITED(status));
  REQUIRE(WEXITSTATUS(status) == 0);
  return ru.ru_maxrss;
}

}  // namespace

TEST_CASE("a run's memory is flat: peak RSS after 1 h and after 10 h within 1 MiB",
          "[app][summary][memory]") {
  if (CR10_SLOW_BUILD) {
    WARN(
        "skipped in sanitizer and Debug builds: the sanitizers' own bookkeeping grows with the "
        "run, and 10 h take hours there");
    return;
  }
  const long one_hour = peak_rss_kib(3600.0);
  const long ten_hours = peak_rss_kib(10.0 * 3600.0);
  INFO("peak RSS 1 h " << one_hour << " KiB, 10 h " << ten_hours << " KiB");
  CHECK(ten_hours - one_hour <= 1024);
}
