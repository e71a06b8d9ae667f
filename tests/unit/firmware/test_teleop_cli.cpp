// cr10-teleop run as a process: every argument or configuration error exits 2 with a message
// that names the option (or file:line), and the extreme valid values still run.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
#include "test_files.hpp"

namespace {

struct Run {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::filesystem::path temp_dir() {
  static const std::filesystem::path dir = cr10::test::process_temp_dir("teleop_cli");
  return dir;
}

std::string slurp(const std::filesystem::path& p) {
  return cr10::test::slurp(p);
}

Run run(const std::string& args) {
  const std::filesystem::path dir = temp_dir();
  const std::filesystem::path out = dir / "stdout.txt";
  const std::filesystem::path err = dir / "stderr.txt";
  // Built with append: GCC 12 gives a false -Wrestrict on chains of string operator+.
  std::string cmd;
  cmd.append("'").append(CR10_TELEOP_BIN).append("' ").append(args);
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
  return p.string();
}

// A short scripted run, so that an argument accepted by mistake ends quickly.
const std::string kShort = " --joystick pattern:ellipse,duration=2";

}  // namespace

TEST_CASE("bad arguments exit 2 with a message naming the option", "[cli]") {
  struct Case {
    std::string args;
    std::string expected;  // in stderr
  };
  const std::vector<Case> cases = {
      {"--joystick nonsense:x", "--joystick nonsense:x: unknown joystick source"},
      {"--link bogus" + kShort, "--link bogus: unknown link"},
      {"--joystick session:/nonexistent.csv", "--joystick session:/nonexistent.csv: "},
      {"--joystick evemu:/nonexistent.txt", "--joystick evemu:/nonexistent.txt: "},
      {"--duration nan" + kShort, "--duration: 'nan' is not a finite number"},
      {"--duration -1" + kShort, "--duration: -1 is out of range"},
      {"--seed -1" + kShort, "--seed: '-1' is not an integer in [0, 18446744073709551615]"},
      {"--seed 99999999999999999999999" + kShort, "--seed: '99999999999999999999999' is not an"},
      {"--seed 18446744073709551616" + kShort, "--seed: '18446744073709551616' is not an"},
      {"--rt-cpu -5" + kShort, "--rt-cpu: "},
  };
  for (const Case& c : cases) {
    INFO(c.args);
    const Run r = run(c.args);
    INFO(r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Matchers::Contains(c.expected));
  }
}

TEST_CASE("the largest seed and a zero duration are accepted", "[cli]") {
  const Run r = run("--seed 18446744073709551615 --duration 0" + kShort);
  INFO(r.err);
  CHECK(r.exit_code == 0);
}

TEST_CASE("a bad link.dobot value stops a --link sim run with file:line, exit 2", "[cli]") {
  const std::string config = write_file(
      "bad_dobot.yaml", "tick:\n  period_s: 0.008\nlink:\n  dobot:\n    servo_gain: 5\n");
  const Run r = run("--link sim --config '" + config + "'" + kShort);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Matchers::Contains("bad_dobot.yaml:5: link.dobot.servo_gain: 5 is out "
                                              "of range"));
  // The preflight says the same instead of "config ok".
  const Run check = run("--check --link sim --config '" + config + "'");
  INFO(check.out);
  CHECK(check.exit_code != 0);
  CHECK_THAT(check.out, Catch::Matchers::Contains("bad_dobot.yaml:5: link.dobot.servo_gain"));
}

TEST_CASE("a duplicated key or a model_file directory exits 2 with file:line", "[cli]") {
  const std::string dup = write_file("dup.yaml", "tick:\n  period_s: 0.008\n  period_s: 0.02\n");
  const Run r = run("--config '" + dup + "'" + kShort);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Matchers::Contains(
                        "dup.yaml:3: tick.period_s: duplicate key (first at line 2)"));

  std::filesystem::create_directories(temp_dir() / "model_dir");
  const std::string dir_model = write_file("dir_model.yaml", "tick: {}\nmodel_file: model_dir\n");
  const Run d = run("--config '" + dir_model + "'" + kShort);
  INFO(d.err);
  CHECK(d.exit_code == 2);
  CHECK_THAT(d.err, Catch::Matchers::Contains("dir_model.yaml:2: model_file: '"));
  CHECK_THAT(d.err, Catch::Matchers::Contains("model_dir' is a directory"));
}

TEST_CASE(
    "shaping.arithmetic q16 runs every mode, path included, a path value it cannot hold exits 2",
    "[cli]") {
  const std::string config = write_file("q16.yaml", "shaping:\n  arithmetic: q16\n");
  for (const char* mode : {"path", "paper"}) {
    const Run ok = run("--config '" + config + "' --mode " + mode + kShort);
    INFO(mode << ": " << ok.err);
    CHECK(ok.exit_code == 0);
  }
  const std::string bad =
      write_file("q16_jerk.yaml", "shaping:\n  arithmetic: q16\npath:\n  jerk_max_mps3: 400\n");
  const Run r = run("--config '" + bad + "' --mode path" + kShort);
  INFO(r.err);
  CHECK(r.exit_code == 2);
  CHECK_THAT(r.err, Catch::Matchers::Contains("q16_jerk.yaml:4: path.jerk_max_mps3:"));
}

TEST_CASE("the print-parameters flag prints the tables of docs/configuration.md and exits 0",
          "[cli]") {
  const Run r = run("--print-parameters");
  INFO(r.err);
  CHECK(r.exit_code == 0);
  const std::string doc = slurp(std::filesystem::path(CR10_SOURCE_DIR) / "docs/configuration.md");
  REQUIRE_FALSE(r.out.empty());
  CHECK(doc.find(r.out) != std::string::npos);
}

TEST_CASE("the check flag lists the parameters a configuration sets away from their defaults",
          "[cli]") {
  const std::string config = write_file("changed.yaml", "tick:\n  period_s: 0.004\n");
  const Run r = run("--check --link sim --joystick pattern:ellipse --config '" + config + "'");
  INFO(r.out << r.err);
  CHECK_THAT(r.out, Catch::Matchers::Contains(
                        "  tick.period_s = 0.004 s (default 0.008, range [0.001, 0.05])"));
}
