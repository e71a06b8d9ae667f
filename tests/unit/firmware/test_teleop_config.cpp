// Errors of the teleop configuration and of every YAML file it loads: each names the file, the
// line of the key concerned and the key path. Duplicated keys, link sections checked whatever
// link is used, constraints between keys, a model_file that is not a file.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "config/argument_checks.hpp"
#include "config/dobot_config.hpp"
#include "config/model_config.hpp"
#include "config/teleop_config.hpp"
#include "test_files.hpp"

namespace {

using cr10::config::ConfigError;
using cr10::config::YamlReader;

const std::string kConfigDir = std::string(CR10_SOURCE_DIR) + "/config";

std::filesystem::path temp_dir() {
  static const std::filesystem::path dir = cr10::test::process_temp_dir("teleop_config_test");
  return dir;
}

// 1-based line of the first line of `text` that starts with `prefix`.
int line_of(const std::string& text, const std::string& prefix) {
  std::istringstream in(text);
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.rfind(prefix, 0) == 0) {
      return n;
    }
  }
  FAIL("no line starts with '" << prefix << "'");
  return 0;
}

// The error of loading `text` as "t.yaml", "(no error)" if it loads.
std::string error_of(const std::string& text) {
  try {
    (void)cr10::config::load_teleop_config_text(text, "t.yaml", kConfigDir);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string error_of_file(const std::string& path) {
  try {
    (void)cr10::config::load_teleop_config(path);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

struct Case {
  const char* what;
  std::string text;
  std::string expected;
};

void check_cases(const std::vector<Case>& cases) {
  for (const Case& c : cases) {
    INFO(c.what << "\n" << c.text);
    CHECK_THAT(error_of(c.text), Catch::Matchers::Contains(c.expected));
  }
}

}  // namespace

TEST_CASE("a key given twice at the top level is an error naming both lines", "[config]") {
  check_cases({
      {"second safety section",
       "safety:\n  tracking_error_max_rad: 0.2\ntick:\n  period_s: 0.008\nsafety:\n"
       "  tracking_error_max_rad: 0.3\n",
       "t.yaml:5: safety: duplicate key (first at line 1)"},
      {"scalar key", "model_file: cr10_model.yaml\nmodel_file: cr10_model.yaml\n",
       "t.yaml:2: model_file: duplicate key (first at line 1)"},
  });
}

TEST_CASE("a key given twice in a nested map is an error naming both lines", "[config]") {
  check_cases({
      {"tick.period_s", "tick:\n  period_s: 0.008\n  input_timeout_s: 0.1\n  period_s: 0.02\n",
       "t.yaml:4: tick.period_s: duplicate key (first at line 2)"},
      {"three levels deep",
       "joystick:\n  gamepad:\n    axis_vx: ABS_X\n    button_deadman: BTN_TR\n"
       "    axis_vx: ABS_RX\n",
       "t.yaml:5: joystick.gamepad.axis_vx: duplicate key (first at line 3)"},
      {"flow map", "tick: {period_s: 0.008,\n  period_s: 0.01}\n",
       "t.yaml:2: tick.period_s: duplicate key (first at line 1)"},
      {"map inside a sequence", "link:\n  can:\n    joints:\n      - {node_id: 1, node_id: 2}\n",
       "t.yaml:4: link.can.joints[0].node_id: duplicate key (first at line 4)"},
      {"quoted and plain spelling of one key", "tick:\n  period_s: 0.008\n  \"period_s\": 0.01\n",
       "t.yaml:3: tick.period_s: duplicate key (first at line 2)"},
  });
  // Without a file name the lines are still given; an alias that contains itself ends.
  CHECK_THROWS_WITH(YamlReader::from_string("a:\n  b: 1\n  b: 2\n"),
                    "line 3: a.b: duplicate key (first at line 2)");
  CHECK_NOTHROW(YamlReader::from_string("a: &x [1, *x]\nb: &y {k: *y}\n"));
  CHECK_NOTHROW(YamlReader::from_string("a: {k: 1}\nb: {k: 1}\nc: [{k: 1}, {k: 2}]\n"));
}

TEST_CASE("the shipped files reject a duplicated period_s or safety section", "[config]") {
  const std::string shipped = cr10::test::slurp(kConfigDir + "/cr10_teleop.yaml");
  REQUIRE_THAT(error_of(shipped), Catch::Matchers::Equals("(no error)"));
  const int tick = line_of(shipped, "tick:");
  const int safety = line_of(shipped, "safety:");
  const auto lines = static_cast<int>(std::count(shipped.begin(), shipped.end(), '\n'));

  std::string with_period = shipped;
  with_period.insert(with_period.find("tick:\n") + 6, "  period_s: 0.02\n");
  CHECK_THAT(error_of(with_period),
             Catch::Matchers::Contains("t.yaml:" + std::to_string(tick + 2) +
                                       ": tick.period_s: duplicate key (first at line " +
                                       std::to_string(tick + 1) + ")"));
  CHECK_THAT(error_of(shipped + "safety:\n  tracking_error_max_rad: 0.3\n"),
             Catch::Matchers::Contains("t.yaml:" + std::to_string(lines + 1) +
                                       ": safety: duplicate key (first at line " +
                                       std::to_string(safety) + ")"));

  // The CR10 model file, loaded through model_file, is checked the same way.
  const std::string model = cr10::test::slurp(kConfigDir + "/cr10_model.yaml");
  const int gravity = line_of(model, "  gravity_mps2:");
  const std::filesystem::path model_path = temp_dir() / "dup_model.yaml";
  std::ofstream(model_path) << model << "  gravity_mps2: 9.0\n";
  const std::filesystem::path config_path = temp_dir() / "dup_teleop.yaml";
  std::ofstream(config_path) << "model_file: dup_model.yaml\n";
  const auto model_lines = static_cast<int>(std::count(model.begin(), model.end(), '\n'));
  CHECK_THAT(error_of_file(config_path.string()),
             Catch::Matchers::Contains("dup_model.yaml:" + std::to_string(model_lines + 1) +
                                       ": model.gravity_mps2: duplicate key (first at line " +
                                       std::to_string(gravity) + ")"));
}

TEST_CASE("link sections are checked at load with file and line whatever link is used",
          "[config]") {
  check_cases({
      {"out-of-range value",
       "tick: {period_s: 0.008}\nlink:\n  dobot:\n    host: 10.0.0.1\n    servo_gain: 5\n",
       "t.yaml:5: link.dobot.servo_gain: 5 is out of range [200, 1000]"},
      {"wrong type", "link:\n  dobot:\n    dashboard_port: http\n",
       "t.yaml:3: link.dobot.dashboard_port: expected an integer"},
      {"unknown key", "link:\n  dobot:\n    hots: 10.0.0.1\n",
       "t.yaml:3: link.dobot.hots: unknown key"},
      {"ServoJ period below the V3 minimum (hal::validate)",
       "link:\n  dobot:\n    dialect: v3\n    servo_every_n_ticks: 1\n",
       "t.yaml:4: link.dobot.servo_every_n_ticks: ServoJ t = "},
      {"reconnect back-off max below min",
       "link:\n  dobot:\n    host: 10.0.0.1\n    reconnect_backoff_max_s: 0.05\n",
       "t.yaml:4: link.dobot.reconnect_backoff_max_s: is below reconnect_backoff_min_s 0.1 s"},
      {"CANopen section", "link:\n  can:\n    rpdo_number: 9\n",
       "t.yaml:3: link.can.rpdo_number: 9 is out of range [1, 4]"},
  });
  // The same through a file, as cr10-teleop --link sim loads it.
  const std::filesystem::path path = temp_dir() / "bad_link.yaml";
  std::ofstream(path) << "link:\n  dobot:\n    servo_lookahead: 500\n";
  CHECK_THAT(error_of_file(path.string()),
             Catch::Matchers::Contains("bad_link.yaml:3: link.dobot.servo_lookahead: 500 is out "
                                       "of range"));
}

TEST_CASE("the automatic ServoJ period sends every 2 ticks on V4 at a 2 ms tick", "[config]") {
  // V4 needs ServoJ t >= 4 ms: one tick of 2 ms is too short, so the automatic choice is 2.
  const cr10::hal::DobotLinkConfig v4 = cr10::config::default_dobot_link_config(0.002);
  CHECK(v4.servo_every_n_ticks == 2);
  const YamlReader v3 = YamlReader::from_string("link: {dobot: {dialect: v3}}\n", "t.yaml");
  bool automatic = false;
  CHECK(cr10::config::load_dobot_link_config(v3.map("link").map("dobot"), 0.002, automatic)
            .servo_every_n_ticks == 10);
  CHECK(automatic);
  // The whole file at a 2 ms tick: TeleopConfig holds the link's section resolved for it.
  const cr10::config::TeleopConfig t = cr10::config::load_teleop_config_text(
      "tick: {period_s: 0.002, input_timeout_s: 0.1, feedback_timeout_s: 0.05}\n"
      "link: {dobot: {dialect: v3}}\n",
      "t.yaml", ".");
  CHECK(t.dobot.servo_every_n_ticks == 10);
  CHECK(t.dobot.tick_period_s == 0.002);
  CHECK(t.dobot_servo_automatic);
  CHECK(error_of("tick: {period_s: 0.002, input_timeout_s: 0.1, feedback_timeout_s: 0.05}\n") ==
        "(no error)");
}

TEST_CASE("an error between two keys names the line of the key concerned", "[config]") {
  check_cases({
      {"input timeout below the tick (rule input_timeout_s >= period_s)",
       "tick:\n  period_s: 0.02\n  input_timeout_s: 0.01\n",
       "t.yaml:3: tick.input_timeout_s: 0.01 s is below period_s 0.02 s"},
      {"feedback timeout below the tick",
       "tick:\n  period_s: 0.02\n  input_timeout_s: 0.5\n  feedback_timeout_s: 0.01\n",
       "t.yaml:4: tick.feedback_timeout_s: 0.01 s is below period_s 0.02 s"},
      {"inverted workspace box", "workspace:\n  min_m: [-1, -1, 0.5]\n  max_m: [1, 1, 0.2]\n",
       "t.yaml:2: workspace.min_m[2]: 0.5 is not below max_m[2] 0.2"},
      {"inverted box, only max_m given", "workspace:\n  max_m: [1, 1, 0.01]\n",
       "t.yaml:2: workspace.max_m[2]: 0.01 is not above min_m[2] 0.05"},
      {"margin too wide for the box",
       "workspace:\n  min_m: [0, 0, 0]\n  max_m: [1, 1, 0.5]\n  margin_m: 0.3\n",
       "t.yaml:4: workspace.margin_m: margin_m 0.3 is not below half the smallest side"},
      {"shaping dt_max_s below dt_min_s", "shaping:\n  dt_min_s: 0.01\n  dt_max_s: 0.005\n",
       "t.yaml:3: shaping.dt_max_s: must be > dt_min_s"},
      {"shaping dt_min_s above the default dt_max_s", "shaping:\n  tau_k_s: 1\n  dt_min_s: 0.5\n",
       "t.yaml:3: shaping.dt_min_s: dt_max_s must be > dt_min_s"},
      {"shaping curvature_ref outside [min, max]", "shaping:\n  curvature_min: 5.0\n",
       "t.yaml:2: shaping.curvature_min: curvature_ref must be in [curvature_min, curvature_max]"},
      {"ik lambda_max below lambda_min", "ik:\n  lambda_min: 0.5\n  lambda_max: 0.1\n",
       "t.yaml:3: ik.lambda_max: must be >= lambda_min"},
      {"task speed above the model's cap", "tick: {}\ntask:\n  speed_max_mps: 0.3\n",
       "t.yaml:3: task.speed_max_mps: 0.3 exceeds the model's tcp_speed_max_mps 0.25"},
      {"start pose outside the joint limits",
       "start:\n  q_rad:\n    - 0\n    - 0\n    - 3.0\n    - 0\n    - 0\n    - 0\n",
       "t.yaml:5: start.q_rad[2]: 3 is outside the model's position limits of joint3"},
  });
}

TEST_CASE("keys named in an error are reported at the key's own line", "[config]") {
  // A map value starts on the line after its key: the key's line is the one to fix.
  const YamlReader root = YamlReader::from_string("a: 1\nextra:\n  b: 2\n", "r.yaml");
  (void)root.has("a");
  CHECK_THROWS_WITH(root.finish(), Catch::Matchers::StartsWith("r.yaml:2: extra: unknown key"));
  const YamlReader box = YamlReader::from_string("box:\n  lo: [0,\n    1]\n", "r.yaml");
  CHECK(box.holds("box.lo[1]"));
  CHECK_FALSE(box.holds("box.lo[2]"));
  CHECK_FALSE(box.holds("box.hi"));
  CHECK_THROWS_WITH(box.map("box").fail("too high", "lo[1]"), "r.yaml:3: box.lo[1]: too high");
  CHECK_THROWS_WITH(box.map("box").fail("absent", "hi"), "r.yaml:2: box.hi: absent");
}

TEST_CASE("model_file naming a directory or nothing is reported at the model_file line",
          "[config]") {
  const std::filesystem::path dir = temp_dir() / "a_directory";
  std::filesystem::create_directories(dir);
  const std::string dir_error = error_of("tick: {}\nmodel_file: " + dir.string() + "\n");
  CHECK_THAT(dir_error, Catch::Matchers::StartsWith("t.yaml:2: model_file: '" + dir.string() +
                                                    "' is a directory"));
  CHECK_THAT(dir_error, !Catch::Matchers::Contains("basic_filebuf"));
  CHECK_THAT(error_of("tick: {}\nmodel_file: no_such_model.yaml\n"),
             Catch::Matchers::StartsWith("t.yaml:2: model_file: '") &&
                 Catch::Matchers::EndsWith("no_such_model.yaml': no such file"));
  CHECK_THAT(error_of("model_file: cr10_model.yaml\nmodel: {gravity_mps2: 9.81}\n"),
             Catch::Matchers::Contains("t.yaml:2: model: give model_file or model, not both"));
  // The reader itself, for the tools that load any YAML file.
  CHECK_THROWS_WITH(YamlReader::from_file(dir.string()), dir.string() +
                                                             ": is a directory, not a "
                                                             "YAML file");
}

TEST_CASE("command-line numbers are checked as text", "[config][cli]") {
  using cr10::config::check_number_text;
  using cr10::config::check_uint64_text;
  CHECK(check_uint64_text("0").empty());
  CHECK(check_uint64_text("18446744073709551615").empty());
  for (const char* bad :
       {"-1", "18446744073709551616", "99999999999999999999999", "", "1e3", "0x10", "+5", "7 "}) {
    INFO(bad);
    CHECK_THAT(check_uint64_text(bad), Catch::Matchers::Contains("is not an integer in [0, "));
  }
  CHECK(check_number_text("0", 0.0, 1e6).empty());
  CHECK(check_number_text("2.5", 0.0, 1e6).empty());
  CHECK(check_number_text("nan", 0.0, 1e6) == "'nan' is not a finite number");
  CHECK(check_number_text("inf", 0.0, 1e6) == "'inf' is not a finite number");
  CHECK(check_number_text("-1", 0.0, 1e6) == "-1 is out of range [0, 1e+06]");
  CHECK(check_number_text("5s", 0.0, 1e6) == "'5s' is not a number");
}

TEST_CASE("the path section sets mode path's parameters and is checked at its lines",
          "[config][path]") {
  const cr10::config::TeleopConfig c = cr10::config::load_teleop_config_text(
      "shaping:\n  mode: path\npath:\n  lag_max_m: 0.08\n  lag_max_s: 0.5\n  plan: horizon\n",
      "t.yaml", kConfigDir);
  CHECK(c.core.shaping.mode == cr10::control::ShapingMode::kPath);
  CHECK(c.core.path.lag_max_m == 0.08);
  CHECK(c.core.path.lag_max_s == 0.5);
  CHECK(c.core.path.plan == cr10::control::PathPlan::kHorizon);
  // The shipped file carries the defaults of the code.
  const cr10::config::TeleopConfig shipped =
      cr10::config::load_teleop_config(kConfigDir + "/cr10_teleop.yaml");
  const cr10::control::PathParams defaults{};
  CHECK(shipped.core.path.lag_max_m == defaults.lag_max_m);
  CHECK(shipped.core.path.lag_max_s == defaults.lag_max_s);
  CHECK(shipped.core.path.tau_k_s == defaults.tau_k_s);
  const std::string e = error_of("path:\n  lag_max_m: 0.5\n");
  CHECK(e.find("t.yaml:2: path.lag_max_m") != std::string::npos);
  CHECK(error_of("path:\n  lag_typo: 1\n").find("t.yaml:2") != std::string::npos);
}
