// cr10-shape run as a process: good input, every error path (exit 2, message naming the line,
// nothing on stdout), --help and --demo.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "analysis/csv.hpp"
#include "test_files.hpp"

namespace {

struct Run {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::filesystem::path temp_dir() {
  static const std::filesystem::path dir = cr10::test::process_temp_dir("shape_cli");
  return dir;
}

std::string slurp(const std::filesystem::path& p) {
  return cr10::test::slurp(p);
}

Run run(const std::string& args, const std::string* stdin_text = nullptr) {
  const std::filesystem::path dir = temp_dir();
  const std::filesystem::path out = dir / "stdout.txt";
  const std::filesystem::path err = dir / "stderr.txt";
  // Built with append: GCC 12 gives a false -Wrestrict on chains of string operator+.
  std::string cmd;
  cmd.append("'").append(CR10_SHAPE_BIN).append("' ").append(args);
  if (stdin_text != nullptr) {
    const std::filesystem::path in = dir / "stdin.txt";
    std::ofstream(in) << *stdin_text;
    cmd.append(" < '").append(in.string()).append("'");
  }
  cmd.append(" > '").append(out.string()).append("' 2> '").append(err.string()).append("'");
  const int status = std::system(cmd.c_str());
  Run r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::filesystem::path p = temp_dir() / name;
  std::ofstream(p) << text;
  std::string quoted;
  quoted.append("'").append(p.string()).append("'");
  return quoted;
}

std::string session(int rows) {
  std::string s = "buttons,vy,t_s,vx\n";
  for (int k = 0; k < rows; ++k) {
    const double t = k * 0.004;
    s += "1," + std::to_string(0.5 * std::cos(2.0 * t)) + "," + std::to_string(t) + "," +
         std::to_string(-0.5 * std::sin(2.0 * t)) + "\n";
  }
  return s;
}

}  // namespace

TEST_CASE("cr10-shape shapes a session file and writes the documented columns", "[cli]") {
  for (const char* mode : {"direct", "paper", "humanized"}) {
    const Run r = run(std::string("--mode ") + mode + " " + write_file("ok.csv", session(500)));
    INFO(mode << ": " << r.err);
    REQUIRE(r.exit_code == 0);
    std::istringstream in(r.out);
    cr10::analysis::CsvError e;
    const auto table = cr10::analysis::read_csv(in, e);
    REQUIRE(table);
    CHECK(table->header() == std::vector<std::string>{"t_s", "vx", "vy", "curvature", "gain"});
    CHECK(table->rows() == 500u);
    std::vector<double> gain;
    REQUIRE(cr10::analysis::numeric_column(*table, "gain", gain, e));
    if (std::string(mode) == "direct") {
      CHECK(gain.back() == 1.0);
    } else {
      CHECK(gain.back() != 1.0);
    }
  }
  // stdin works too.
  const std::string text = session(50);
  const Run r = run("--mode humanized", &text);
  CHECK(r.exit_code == 0);
  CHECK(r.out.rfind("t_s,vx,vy,curvature,gain\n", 0) == 0);
}

TEST_CASE("cr10-shape rejects bad input with exit 2, the line number, and no stdout", "[cli]") {
  struct Case {
    const char* what;
    std::string text;
    const char* expect;  // substring of stderr
  };
  const std::vector<Case> cases = {
      {"empty file", "", "empty"},
      {"header only", "t_s,vx,vy\n", "no data"},
      {"missing column", "t_s,vx\n0,1\n", "missing column 'vy'"},
      {"non-numeric", session(5) + "1,abc,0.02,0.1\n", "line 7"},
      {"NaN", session(5) + "1,nan,0.02,0.1\n", "line 7"},
      {"time not increasing", session(5) + "1,0.1,0.016,0.1\n", "line 7"},
      {"field count", session(3) + "1,0.1\n", "line 5"},
  };
  for (const Case& c : cases) {
    const Run r = run(write_file("bad.csv", c.text));
    INFO(c.what << ": stderr '" << r.err << "'");
    CHECK(r.exit_code == 2);
    CHECK(r.out.empty());
    CHECK(r.err.find(c.expect) != std::string::npos);
  }
}

TEST_CASE("cr10-shape rejects bad arguments with exit 2", "[cli]") {
  for (const char* args : {"--mode fast x.csv", "--alpha 0", "--gain-max 0.5", "--no-such-option",
                           "--tau-k abc", "/nonexistent/file.csv"}) {
    const Run r = run(args);
    INFO(args << ": " << r.err);
    CHECK(r.exit_code == 2);
    CHECK(r.out.empty());
    CHECK_FALSE(r.err.empty());
  }
  const Run bad_alpha = run("--alpha 2");
  CHECK(bad_alpha.err.find("alpha") != std::string::npos);
}

TEST_CASE("cr10-shape --help and --demo", "[cli]") {
  const Run help = run("--help");
  CHECK(help.exit_code == 0);
  CHECK(help.out.find("--tau-k") != std::string::npos);
  CHECK(help.out.find("--curvature-ref") != std::string::npos);
  const Run demo = run("--demo");
  REQUIRE(demo.exit_code == 0);
  WARN(demo.out);
  CHECK(demo.out.find("direct") != std::string::npos);
  CHECK(demo.out.find("paper") != std::string::npos);
  CHECK(demo.out.find("humanized") != std::string::npos);
}
