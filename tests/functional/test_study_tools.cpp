// The experiment tools run as processes: cr10-record (bounded and interrupted by SIGINT),
// cr10-replay (repetitions with seeded plants), cr10-analyze (text, CSV, JSON) and cr10-study
// --quick (tables and, with matplotlib, figures), plus their argument errors (exit 2).
#include <catch2/catch.hpp>

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "analysis/csv.hpp"
#include "hal_host/replay_joystick.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;

namespace {

struct Run {
  int exit_code = -1;
  std::string out;
  std::string err;
};

fs::path temp_dir() {
  static const fs::path dir = cr10::test::process_temp_dir("study_tools");
  return dir;
}

std::string slurp(const fs::path& p) {
  return cr10::test::slurp(p);
}

Run run(const std::string& bin, const std::string& args) {
  const fs::path out = temp_dir() / "stdout.txt";
  const fs::path err = temp_dir() / "stderr.txt";
  std::string cmd;
  cmd.append("'").append(bin).append("' ").append(args);
  cmd.append(" > '").append(out.string()).append("' 2> '").append(err.string()).append("'");
  const int status = std::system(cmd.c_str());
  Run r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::string q(const fs::path& p) {
  std::string s;
  s.append("'").append(p.string()).append("'");
  return s;
}

std::size_t count_lines(const std::string& text) {
  std::size_t n = 0;
  for (char c : text) {
    n += c == '\n' ? 1 : 0;
  }
  return n;
}

// A short session: 0.4 s rest, an arc at 0.6 stick, 0.4 s rest; the deadman pressed after 40 ms.
fs::path write_short_session() {
  const fs::path p = temp_dir() / "short-session.csv";
  std::ofstream out(p);
  out << "t_s,vx,vy,buttons\n";
  for (int k = 0; k < 400; ++k) {
    const double t = k * 0.008;
    const bool moving = t >= 0.4 && t < 2.8;
    const double u = (t - 0.4) * 0.65;
    out << t << ',' << (moving ? -0.6 * std::sin(u) : 0.0) << ','
        << (moving ? 0.6 * std::cos(u) : 0.0) << (k < 5 ? ",0\n" : ",1\n");
  }
  return p;
}

}  // namespace

TEST_CASE("cr10-record writes a valid session from a scripted source in bounded time",
          "[tools][record]") {
  const fs::path out = temp_dir() / "rec.csv";
  const Run r =
      run(CR10_RECORD_BIN,
          "--joystick pattern:ellipse,duration=5,delay=0.1 --duration 0.5 --rate 100 -o " + q(out));
  REQUIRE(r.exit_code == 0);
  std::vector<cr10::hal::ReplayRow> rows;
  std::string error;
  REQUIRE(cr10::hal::load_session_csv(out.string(), rows, error));
  CHECK(rows.size() >= 35);
  CHECK(rows.size() <= 52);
  for (std::size_t k = 1; k < rows.size(); ++k) {
    CHECK(rows[k].t_ns > rows[k - 1].t_ns);
  }
  CHECK((rows.back().buttons & 1U) != 0U);
  bool moved = false;
  for (const auto& row : rows) {
    moved = moved || row.vx != 0.0F || row.vy != 0.0F;
  }
  CHECK(moved);
}

TEST_CASE("cr10-record interrupted by SIGINT leaves every recorded row on disk",
          "[tools][record]") {
  const fs::path out = temp_dir() / "rec-sigint.csv";
  const std::string out_s = out.string();
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) {
      ::dup2(devnull, 2);
    }
    ::execl(CR10_RECORD_BIN, CR10_RECORD_BIN, "--joystick", "pattern:ellipse,duration=60", "--rate",
            "200", "-o", out_s.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  REQUIRE(::kill(pid, SIGINT) == 0);
  int status = 0;
  REQUIRE(::waitpid(pid, &status, 0) == pid);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  const std::string text = slurp(out);
  REQUIRE(!text.empty());
  CHECK(text.back() == '\n');
  std::vector<cr10::hal::ReplayRow> rows;
  std::string error;
  REQUIRE(cr10::hal::parse_session_csv(text, "rec-sigint.csv", rows, error));
  CHECK(rows.size() >= 20);
}

TEST_CASE("cr10-replay runs repetitions on differently seeded plants with a log each",
          "[tools][replay]") {
  const fs::path session = write_short_session();
  const fs::path dir = temp_dir() / "replay";
  const Run r =
      run(CR10_REPLAY_BIN, q(session) + " --mode humanized --reps 2 --seed 5 --out-dir " + q(dir));
  REQUIRE(r.exit_code == 0);
  CHECK(r.out.find("rep 0 seed 5:") != std::string::npos);
  CHECK(r.out.find("rep 1 seed 6:") != std::string::npos);
  CHECK(count_lines(r.out) == 2);
  const fs::path log0 = dir / "short-session-humanized-rep0.csv";
  const fs::path log1 = dir / "short-session-humanized-rep1.csv";
  REQUIRE(fs::exists(log0));
  REQUIRE(fs::exists(log1));
  CHECK(slurp(log0) != slurp(log1));  // sensor noise and servo lags differ

  SECTION("cr10-analyze reads both logs as text, CSV and JSON") {
    const Run text = run(CR10_ANALYZE_BIN, q(log0) + " " + q(log1));
    REQUIRE(text.exit_code == 0);
    CHECK(count_lines(text.out) == 3);
    const Run csv = run(CR10_ANALYZE_BIN, "--csv " + q(log0) + " " + q(log1));
    REQUIRE(csv.exit_code == 0);
    std::istringstream in(csv.out);
    cr10::analysis::CsvError e;
    const auto table = cr10::analysis::read_csv(in, e);
    REQUIRE(table);
    REQUIRE(table->rows() == 2);
    const auto mode = table->column("mode");
    const auto t = table->column("completion_time_s");
    REQUIRE(mode);
    REQUIRE(t);
    CHECK(table->cell(0, *mode) == "humanized");
    double completion = 0.0;
    REQUIRE(cr10::analysis::parse_double(table->cell(0, *t), completion));
    CHECK(completion > 2.0);
    CHECK(completion < 2.8);
    const Run json = run(CR10_ANALYZE_BIN, "--json " + q(log0));
    REQUIRE(json.exit_code == 0);
    CHECK(json.out.find("\"rms_signed_sum_dtau_nmps\": ") != std::string::npos);
  }
}

TEST_CASE("the experiment tools reject bad arguments with exit code 2", "[tools]") {
  CHECK(run(CR10_RECORD_BIN, "--rate 0 -o x.csv").exit_code == 2);
  CHECK(run(CR10_RECORD_BIN, "--duration 1").exit_code == 2);  // no --output
  CHECK(run(CR10_REPLAY_BIN, "--mode fast x.csv").exit_code == 2);
  CHECK(run(CR10_REPLAY_BIN, "/nonexistent/session.csv").exit_code == 2);
  CHECK(run(CR10_ANALYZE_BIN, "").exit_code == 2);
  CHECK(run(CR10_STUDY_BIN, "--reps 0").exit_code == 2);
  CHECK(run(CR10_STUDY_BIN, "--patterns nothing-9").exit_code == 2);
  const Run help = run(CR10_STUDY_BIN, "--help");
  CHECK(help.exit_code == 0);
  CHECK(help.out.find("--quick") != std::string::npos);
}

TEST_CASE("cr10-study --operator scripted --quick writes the paper's tables (and figures)",
          "[tools][study]") {
  const fs::path dir = temp_dir() / "study";
  const auto t0 = std::chrono::steady_clock::now();
  const Run r = run(CR10_STUDY_BIN, "--operator scripted --quick --out-dir " + q(dir));
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  REQUIRE(r.exit_code == 0);
  // Speed is a figure, not a pass/fail (a sanitizer build takes several times longer).
  WARN("cr10-study --operator scripted --quick took " << elapsed << " s");
  const std::string md = slurp(dir / "study.md");
  CHECK(md.find("### Table 1") != std::string::npos);
  CHECK(md.find("### Table 2") != std::string::npos);
  CHECK(md.find("| Ellipse 1 |") != std::string::npos);
  CHECK(md.find("| Sinusoidal 1 |") != std::string::npos);
  CHECK(r.out == md);
  CHECK(r.err.find("[ 12/12") != std::string::npos);  // progress lines
  std::ifstream csv_in(dir / "study.csv");
  cr10::analysis::CsvError e;
  const auto table = cr10::analysis::read_csv(csv_in, e);
  REQUIRE(table);
  CHECK(table->rows() == 12);  // 3 patterns x 4 modes (direct, paper, humanized, path)
  CHECK(fs::exists(dir / "runs.csv"));
  CHECK(fs::exists(dir / "logs" / "infinity-1-humanized-rep0.csv"));
  const bool matplotlib = std::system("/usr/bin/python3 -c 'import matplotlib' 2>/dev/null") == 0;
  if (matplotlib) {
    CHECK(fs::file_size(dir / "figures" / "ellipse-1.png") > 10000);
    CHECK(fs::exists(dir / "figures" / "sinusoidal-1.png"));
  } else {
    WARN("python3-matplotlib missing: figures not checked");
  }
}

TEST_CASE("a reduced tracking-operator study writes every table with finite operator metrics",
          "[tools][study][operator]") {
  const fs::path dir = temp_dir() / "study_tracking";
  const Run r = run(CR10_STUDY_BIN,
                    "--patterns ellipse-1 --personas power:-0.33 --reps 1 "
                    "--no-plots --out-dir " +
                        q(dir));
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  const std::string md = slurp(dir / "study.md");
  CHECK(r.out == md);
  for (const char* heading : {"### Table T1", "### Table T2", "### Table T3", "### Table T4",
                              "### Noise-only controls", "### Tally"}) {
    CHECK(md.find(heading) != std::string::npos);
  }
  CHECK(md.find("| Ellipse 1 | power:-0.33 |") != std::string::npos);
  CHECK(r.err.find("[  8/8") != std::string::npos);  // 4 modes + 4 noise-only controls

  std::ifstream runs_in(dir / "runs.csv");
  cr10::analysis::CsvError e;
  const auto runs = cr10::analysis::read_csv(runs_in, e);
  REQUIRE(runs);
  REQUIRE(runs->rows() == 8);
  const auto column = [&](const char* name) {
    const auto c = runs->column(name);
    INFO(name);
    REQUIRE(c);
    return *c;
  };
  const std::size_t c_persona = column("persona");
  const std::size_t c_mode = column("mode");
  int tracked = 0;
  int noise = 0;
  for (std::size_t i = 0; i < runs->rows(); ++i) {
    const bool is_noise = runs->cell(i, c_persona) == "noise";
    noise += is_noise ? 1 : 0;
    tracked += is_noise ? 0 : 1;
    std::vector<const char*> finite = {
        "beta",  "completion_time_s",       "effort_rate_rms_per_s", "effort_reversals",
        "lag_s", "rms_signed_sum_dtau_nmps"};
    if (!is_noise) {
      finite.insert(finite.end(),
                    {"target_error_mean_m", "target_error_max_m", "target_progress", "stick_beta"});
    }
    for (const char* name : finite) {
      double v = 0.0;
      INFO("row " << i << " (" << runs->cell(i, c_mode) << "), " << name << " = "
                  << runs->cell(i, column(name)));
      CHECK(cr10::analysis::parse_double(runs->cell(i, column(name)), v));
    }
    if (!is_noise) {
      double err = 0.0;
      REQUIRE(cr10::analysis::parse_double(runs->cell(i, column("target_error_mean_m")), err));
      CHECK(err > 0.0);
      CHECK(err < 0.1);
    }
  }
  CHECK(tracked == 4);
  CHECK(noise == 4);

  std::ifstream csv_in(dir / "study.csv");
  const auto study = cr10::analysis::read_csv(csv_in, e);
  REQUIRE(study);
  CHECK(study->rows() == 8);  // (Ellipse 1, power:-0.33) and the noise-only controls, 4 modes
  for (const char* name :
       {"pattern", "persona", "mode", "beta_mean", "target_error_mean_m", "target_error_change_pct",
        "effort_rate_rms", "effort_rate_rms_change_pct", "effort_reversals", "lag_s",
        "completion_s_mean"}) {
    INFO(name);
    CHECK(study->column(name).has_value());
  }
  CHECK(fs::exists(dir / "targets" / "ellipse-1.csv"));
  CHECK(fs::exists(dir / "logs" / "ellipse-1-power--0.33-path-rep0.csv"));
}
