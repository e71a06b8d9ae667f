// cr10-kin: runs the built binary and checks its JSON output and exit codes.
#include <catch2/catch.hpp>

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "control/dynamics.hpp"
#include "control/kinematics.hpp"

namespace {

using cr10::control::Vec6;

struct Run {
  int exit_code = -1;
  std::string out;
};

// Runs cr10-kin with `args` (shell syntax); stdout is captured, stderr discarded.
Run run(const std::string& args) {
  const std::string command = std::string(CR10_KIN_BIN) + " " + args + " 2>/dev/null";
  Run r;
  FILE* pipe = popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) {
    r.out.append(buffer.data(), n);
  }
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// All numbers of the JSON array that follows "key":.
std::vector<double> numbers_of(const std::string& json, const std::string& key) {
  std::vector<double> values;
  std::size_t at = json.find("\"" + key + "\":");
  if (at == std::string::npos) {
    return values;
  }
  at = json.find('[', at);
  int depth = 0;
  for (std::size_t i = at; i < json.size(); ++i) {
    const char c = json[i];
    if (c == '[') {
      ++depth;
    } else if (c == ']') {
      if (--depth == 0) {
        break;
      }
    } else if (c == '-' || (c >= '0' && c <= '9')) {
      char* end = nullptr;
      values.push_back(std::strtod(json.c_str() + i, &end));
      i = static_cast<std::size_t>(end - json.c_str()) - 1;
    }
  }
  return values;
}

const char* kQText = "0.1,-0.7,1.2,-0.4,0.9,0.3";
const Vec6 kQ = (Vec6() << 0.1, -0.7, 1.2, -0.4, 0.9, 0.3).finished();

}  // namespace

TEST_CASE("cr10-kin fk prints the Link6 pose of the model", "[tools]") {
  const Run r = run(std::string("fk --q ") + kQText);
  REQUIRE(r.exit_code == 0);
  const auto model = cr10::control::default_cr10_model();
  const auto pose = cr10::control::forward_kinematics(model, kQ);
  const std::vector<double> p = numbers_of(r.out, "position_m");
  const std::vector<double> rot = numbers_of(r.out, "rotation");
  REQUIRE(p.size() == 3);
  REQUIRE(rot.size() == 9);
  for (int i = 0; i < 3; ++i) {
    CHECK(p[static_cast<std::size_t>(i)] == pose.translation()[i]);
    for (int j = 0; j < 3; ++j) {
      CHECK(rot[static_cast<std::size_t>(3 * i + j)] == pose.linear()(i, j));
    }
  }
}

TEST_CASE("cr10-kin jacobian prints six rows of six numbers", "[tools]") {
  const Run r = run(std::string("jacobian --q ") + kQText);
  REQUIRE(r.exit_code == 0);
  const std::vector<double> j = numbers_of(r.out, "jacobian");
  REQUIRE(j.size() == 36);
  const auto expected = cr10::control::jacobian(cr10::control::default_cr10_model(), kQ);
  for (int row = 0; row < 6; ++row) {
    for (int col = 0; col < 6; ++col) {
      CHECK(j[static_cast<std::size_t>(6 * row + col)] == expected(row, col));
    }
  }
}

TEST_CASE("cr10-kin dls joint speeds reproduce the twist with small damping", "[tools]") {
  const Vec6 twist = (Vec6() << 0.1, -0.05, 0.02, 0.0, 0.1, -0.2).finished();
  const Run r =
      run(std::string("dls --q ") + kQText + " --twist 0.1,-0.05,0.02,0,0.1,-0.2 --lambda 1e-6");
  REQUIRE(r.exit_code == 0);
  const std::vector<double> qd = numbers_of(r.out, "qdot");
  REQUIRE(qd.size() == 6);
  Vec6 qdot;
  for (int i = 0; i < 6; ++i) {
    qdot[i] = qd[static_cast<std::size_t>(i)];
  }
  const auto j = cr10::control::jacobian(cr10::control::default_cr10_model(), kQ);
  CHECK((j * qdot - twist).norm() <= 1e-6);

  // Large damping shrinks the solution.
  const Run damped =
      run(std::string("dls --q ") + kQText + " --twist 0.1,-0.05,0.02,0,0.1,-0.2 --lambda 10");
  REQUIRE(damped.exit_code == 0);
  const std::vector<double> small = numbers_of(damped.out, "qdot");
  REQUIRE(small.size() == 6);
  double norm_small = 0.0;
  for (double v : small) {
    norm_small += v * v;
  }
  CHECK(std::sqrt(norm_small) < 0.1 * qdot.norm());
}

TEST_CASE("cr10-kin id prints the inverse dynamics torques", "[tools]") {
  const Run r =
      run(std::string("id --q ") + kQText + " --qd 0.2,0.1,-0.3,0,0.5,1 --qdd 1,-1,0.5,2,0,-2");
  REQUIRE(r.exit_code == 0);
  const std::vector<double> tau = numbers_of(r.out, "tau_nm");
  REQUIRE(tau.size() == 6);
  const Vec6 qd = (Vec6() << 0.2, 0.1, -0.3, 0, 0.5, 1).finished();
  const Vec6 qdd = (Vec6() << 1, -1, 0.5, 2, 0, -2).finished();
  const Vec6 expected =
      cr10::control::inverse_dynamics(cr10::control::default_cr10_model(), kQ, qd, qdd);
  for (int i = 0; i < 6; ++i) {
    CHECK(tau[static_cast<std::size_t>(i)] == expected[i]);
  }
}

TEST_CASE("cr10-kin reads the model from --config", "[tools]") {
  const std::string config = std::string(CR10_SOURCE_DIR) + "/config/cr10_model.yaml";
  const Run with = run("fk --config " + config + " --q " + kQText);
  const Run without = run(std::string("fk --q ") + kQText);
  REQUIRE(with.exit_code == 0);
  CHECK(with.out == without.out);
  CHECK(run("fk --config /nonexistent/model.yaml --q 0,0,0,0,0,0").exit_code == 2);
}

TEST_CASE("cr10-kin rejects bad arguments with exit code 2", "[tools]") {
  const char* bad[] = {
      "",                                         // no subcommand
      "fk",                                       // missing --q
      "fk --q 1,2,3,4,5",                         // too few
      "fk --q 1,2,3,4,5,6,7",                     // too many
      "fk --q 1,2,x,4,5,6",                       // not a number
      "fk --q 1,2,nan,4,5,6",                     // NaN
      "fk --q 1,2,inf,4,5,6",                     // infinite
      "fk --q 1,,3,4,5,6",                        // empty item
      "jacobian --q 1,2,3,4,5,6e",                // trailing garbage
      "dls --q 0,0,0,0,0,0 --twist 1,0,0,0,0,0",  // missing --lambda
      "dls --q 0,0,0,0,0,0 --twist 1,0,0,0,0,0 --lambda -1",
      "dls --q 0,0,0,0,0,0 --twist 1,0,0,0,0,0 --lambda nan",
      "dls --q 0,0,0,0,0,0 --twist 1,0,0 --lambda 0.1",
      "id --q 0,0,0,0,0,0 --qd 0,0,0,0,0,0",  // missing --qdd
      "frobnicate --q 0,0,0,0,0,0",           // unknown subcommand
  };
  for (const char* args : bad) {
    INFO("args: " << args);
    const Run r = run(args);
    CHECK(r.exit_code == 2);
    CHECK(r.out.find('{') == std::string::npos);
  }
}

TEST_CASE("cr10-kin --help exits 0 and lists the subcommands", "[tools]") {
  const Run r = run("--help");
  CHECK(r.exit_code == 0);
  CHECK(r.out.find("jacobian") != std::string::npos);
  CHECK(r.out.find("dls") != std::string::npos);
}
