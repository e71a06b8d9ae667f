// Strict YAML reader and the CR10 model loader.
#include <catch2/catch.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "config/model_config.hpp"
#include "control/kinematics.hpp"
#include "test_files.hpp"

namespace {

using cr10::config::ConfigError;
using cr10::config::YamlReader;
using cr10::control::Cr10Model;
using cr10::control::kJoints;

const std::string kModelFile = std::string(CR10_SOURCE_DIR) + "/config/cr10_model.yaml";

// Same steps as load_model_file, on text.
Cr10Model load_text(const std::string& text) {
  const YamlReader root = YamlReader::from_string(text);
  const Cr10Model model = cr10::config::load_model(root.map("model"));
  root.finish();
  return model;
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
  return text;
}

std::string error_of(const std::string& text) {
  try {
    (void)load_text(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "(no error)";
}

void check_models_equal(const Cr10Model& a, const Cr10Model& b) {
  for (std::size_t k = 0; k < static_cast<std::size_t>(kJoints); ++k) {
    INFO("joint/link " << k + 1);
    CHECK(a.joints[k].xyz_m == b.joints[k].xyz_m);
    CHECK(a.joints[k].rpy_rad == b.joints[k].rpy_rad);
    CHECK(a.links[k].mass_kg == b.links[k].mass_kg);
    CHECK(a.links[k].com_m == b.links[k].com_m);
    CHECK(a.links[k].inertia_kgm2 == b.links[k].inertia_kgm2);
  }
  CHECK(a.limits.q_min_rad == b.limits.q_min_rad);
  CHECK(a.limits.q_max_rad == b.limits.q_max_rad);
  CHECK(a.limits.qd_max_radps == b.limits.qd_max_radps);
  CHECK(a.limits.qdd_max_radps2 == b.limits.qdd_max_radps2);
  CHECK(a.limits.qddd_max_radps3 == b.limits.qddd_max_radps3);
  CHECK(a.tool_offset.matrix() == b.tool_offset.matrix());
  CHECK(a.gravity_mps2 == b.gravity_mps2);
  CHECK(a.tcp_speed_max_mps == b.tcp_speed_max_mps);
  CHECK(a.prepared());
}

}  // namespace

TEST_CASE("the shipped model file loads and equals the built-in default model", "[config]") {
  check_models_equal(cr10::config::load_model_file(kModelFile),
                     cr10::control::default_cr10_model());
}

TEST_CASE("a model section may give only the parts that differ from the default", "[config]") {
  const Cr10Model m = load_text(
      "model:\n"
      "  limits: {position_limits: v3, qd_max_radps: [0.5, 0.5, 0.5, 0.8, 0.8, 0.8]}\n"
      "  tool_offset: {xyz_m: [0, 0, 0.2], rpy_rad: [0, 0, 0]}\n");
  const Cr10Model d = cr10::control::default_cr10_model();
  const auto v3 = cr10::control::cr10_position_limits(cr10::control::LimitVariant::kOriginalV3);
  CHECK(m.limits.q_max_rad == v3.q_max_rad);
  CHECK(m.limits.q_min_rad == v3.q_min_rad);
  CHECK(m.limits.q_max_rad[5] == 6.28);
  CHECK(m.limits.qd_max_radps[3] == 0.8);
  CHECK(m.limits.qdd_max_radps2 == d.limits.qdd_max_radps2);
  CHECK(m.joints[3].xyz_m == d.joints[3].xyz_m);
  const cr10::control::Vec6 q = cr10::control::Vec6::Constant(0.3);
  const auto flange = cr10::control::forward_kinematics(m, q);
  const auto tcp = cr10::control::tcp_pose(m, q);
  CHECK((tcp.translation() - flange.translation()).norm() == Approx(0.2).margin(1e-12));
}

TEST_CASE("explicit position limits are read per joint", "[config]") {
  const Cr10Model m = load_text(
      "model:\n"
      "  limits:\n"
      "    position_limits:\n"
      "      q_min_rad: [-3, -2, -1, -3, -3, -3]\n"
      "      q_max_rad: [3, 2, 1, 3, 3, 3.5]\n");
  CHECK(m.limits.q_min_rad[1] == -2.0);
  CHECK(m.limits.q_max_rad[5] == 3.5);
}

TEST_CASE("invalid model files are rejected with the key path and the reason", "[config]") {
  const std::string good = cr10::test::slurp(kModelFile);
  REQUIRE_FALSE(good.empty());
  struct Case {
    const char* what;
    std::string text;
    const char* expected;
  };
  const Case cases[] = {
      {"wrong type", replaced(good, "gravity_mps2: 9.81", "gravity_mps2: nine"),
       "model.gravity_mps2: expected a number, got 'nine'"},
      {"out of range",
       replaced(good, "qd_max_radps: [1.0, 1.0, 1.0", "qd_max_radps: [1.0, 1.0, 7.5"),
       "model.limits.qd_max_radps[2]: 7.5 is out of range [0.01, 6.28]"},
      {"not finite", replaced(good, "gravity_mps2: 9.81", "gravity_mps2: nan"),
       "model.gravity_mps2: nan is not a finite number"},
      {"unknown key", replaced(good, "tcp_speed_max_mps: 0.25", "tcp_speed_mx: 0.25"),
       "model.tcp_speed_mx: unknown key"},
      {"unknown nested key", replaced(good, "qdd_max_radps2:", "qdd_max_radsp2:"),
       "model.limits.qdd_max_radsp2: unknown key"},
      {"unknown top-level key", good + "extra: 1\n", "extra: unknown key"},
      {"missing key", replaced(good, "      mass_kg: 11.314\n", ""),
       "model.links[1].mass_kg: required key is missing"},
      {"missing inertia entry", replaced(good, "izz: 0.014575", "izx: 0.014575"),
       "model.links[0].inertia_kgm2.izz: required key is missing"},
      {"wrong array length", replaced(good, "xyz_m: [-0.607, 0, 0]", "xyz_m: [-0.607, 0]"),
       "model.joints[2].xyz_m: expected 3 elements, got 2"},
      {"wrong joint count",
       replaced(good,
                "    - {name: joint6, xyz_m: [0, 0.1084, 0], rpy_rad: [-1.5708, 0, 0], axis: [0, "
                "0, 1]}\n",
                ""),
       "model.joints: expected 6 elements, got 5"},
      {"sequence instead of scalar", replaced(good, "gravity_mps2: 9.81", "gravity_mps2: [9.81]"),
       "model.gravity_mps2: expected a number, got a sequence"},
      {"bad limit variant", replaced(good, "position_limits: v4", "position_limits: v5"),
       "model.limits.position_limits: 'v5' is not one of: v4, v3"},
      {"unsupported axis", replaced(good, "axis: [0, 0, 1]}", "axis: [0, 1, 0]}"),
       "model.joints[0].axis: only [0, 0, 1] is supported"},
      {"joint out of order", replaced(good, "name: joint3", "name: joint4"),
       "model.joints[2].name: 'joint4' is not in chain order here, expected 'joint3'"},
      {"non-physical inertia", replaced(good, "izz: 0.014575", "izz: 0.5"),
       "model.links[0].inertia_kgm2: not a physical inertia tensor"},
      {"inverted explicit limits",
       replaced(good, "position_limits: v4",
                "position_limits: {q_min_rad: [-1, -1, -1, -1, -1, -1], "
                "q_max_rad: [1, 1, -2, 1, 1, 1]}"),
       "model.limits.position_limits: joint3: q_min_rad -1 is not below q_max_rad -2"},
      {"map expected", replaced(good, "  limits:\n", "  limits: 3\n  old_limits:\n"),
       "model.limits: expected a map, got '3'"},
  };
  for (const Case& c : cases) {
    INFO(c.what);
    const std::string message = error_of(c.text);
    CHECK_THAT(message, Catch::Matchers::Contains(c.expected));
  }
}

TEST_CASE("file errors name the file and the line", "[config]") {
  const std::string path =
      (std::filesystem::temp_directory_path() / "cr10_model_test_bad.yaml").string();
  {
    std::ofstream out(path);
    out << "model:\n  gravity_mps2: 9.81\n  tcp_speed_max_mps: 5\n";
  }
  std::string message;
  try {
    (void)cr10::config::load_model_file(path);
  } catch (const ConfigError& e) {
    message = e.what();
  }
  CHECK_THAT(message, Catch::Matchers::Contains("cr10_model_test_bad.yaml:3: "
                                                "model.tcp_speed_max_mps: 5 is out of range"));
  {
    std::ofstream out(path);
    out << "model: [1, 2\n";
  }
  CHECK_THROWS_AS(cr10::config::load_model_file(path), ConfigError);
  std::remove(path.c_str());
  CHECK_THROWS_WITH(cr10::config::load_model_file("no_such_file.yaml"),
                    Catch::Matchers::Contains("no_such_file.yaml: cannot open the file"));
}

TEST_CASE("the reader's typed getters check type, range and presence", "[config]") {
  const YamlReader root = YamlReader::from_string(
      "core:\n"
      "  ticks: 12\n"
      "  ratio: 1.5\n"
      "  verbose: true\n"
      "  mode: humanized\n"
      "  octal_looking: 010\n"
      "  name: cr10\n");
  const YamlReader core = root.map("core");
  CHECK(core.path() == "core");
  CHECK(core.get_int("ticks", 0, 100) == 12);
  CHECK(core.get_int("octal_looking", 0, 100) == 10);
  CHECK_THROWS_WITH(core.get_int("ratio", 0, 100),
                    Catch::Matchers::Contains("core.ratio: expected an integer, got '1.5'"));
  CHECK_THROWS_WITH(core.get_int("ticks", 20, 100),
                    Catch::Matchers::Contains("core.ticks: 12 is out of range [20, 100]"));
  CHECK(core.get_double("ratio", {0.0, 2.0}) == 1.5);
  CHECK(core.get_bool("verbose"));
  CHECK_THROWS_WITH(core.get_bool("mode"), Catch::Matchers::Contains("core.mode: expected true"));
  CHECK(core.get_choice("mode", {"direct", "paper", "humanized"}) == "humanized");
  CHECK(core.get_string("name") == "cr10");
  CHECK(core.get_double_or("absent", {0.0, 1.0}, 0.25) == 0.25);
  CHECK(core.get_int_or("absent_int", 0, 9, 7) == 7);
  CHECK(core.get_string_or("absent_text", "x") == "x");
  CHECK_FALSE(core.get_bool_or("absent_flag", false));
  CHECK_FALSE(core.optional_map("absent_map").has_value());
  CHECK_THROWS_WITH(core.map("ticks"),
                    Catch::Matchers::Contains("core.ticks: expected a map, got '12'"));
  CHECK_NOTHROW(core.finish());
  CHECK_NOTHROW(root.finish());

  const YamlReader partly_read = YamlReader::from_string("a: 1\nb: 2\n");
  CHECK(partly_read.get_int("a", 0, 5) == 1);
  CHECK_THROWS_WITH(partly_read.finish(), Catch::Matchers::Contains("b: unknown key"));
}
