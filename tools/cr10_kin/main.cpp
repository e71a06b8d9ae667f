// cr10-kin: kinematic and dynamic queries on the CR10 model, one JSON object on stdout.
//
//   cr10-kin fk       --q q1,...,q6
//   cr10-kin jacobian --q q1,...,q6
//   cr10-kin dls      --q q1,...,q6 --twist vx,vy,vz,wx,wy,wz --lambda L
//   cr10-kin id       --q ... --qd ... --qdd ...
// Angles in rad, speeds in rad/s, twists in m/s and rad/s, torques in N·m. Exit 0 on success,
// 2 on bad arguments or configuration.
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>
#include <system_error>

#include <CLI/CLI.hpp>

#include "config/model_config.hpp"
#include "control/dynamics.hpp"
#include "control/ik.hpp"
#include "control/kinematics.hpp"
#include "hal_codec/text.hpp"

namespace {

using cr10::control::Cr10Model;
using cr10::control::Mat6;
using cr10::control::Vec6;

constexpr int kBadArguments = 2;

struct UsageError {
  std::string message;
};

// Parses "a,b,c,d,e,f": exactly six finite numbers.
Vec6 parse_vec6(const std::string& option, const std::string& text) {
  Vec6 v;
  std::string_view rest = text;
  int count = 0;
  while (true) {
    const std::size_t comma = rest.find(',');
    const std::string_view item = rest.substr(0, comma);
    double value = 0.0;
    const cr10::hal::text::NumberStatus st = cr10::hal::text::parse_number(item, value);
    if (st == cr10::hal::text::NumberStatus::kNotNumber) {
      throw UsageError{option + ": '" + std::string(item) + "' is not a number"};
    }
    if (st == cr10::hal::text::NumberStatus::kNotFinite) {
      throw UsageError{option + ": " + std::string(cr10::hal::text::trim(item)) +
                       " is not a finite number"};
    }
    if (count >= 6) {
      throw UsageError{option + ": expected 6 comma-separated numbers, got more"};
    }
    v[count++] = value;
    if (comma == std::string_view::npos) {
      break;
    }
    rest.remove_prefix(comma + 1);
  }
  if (count != 6) {
    throw UsageError{option + ": expected 6 comma-separated numbers, got " + std::to_string(count)};
  }
  return v;
}

std::string number(double value) {
  std::array<char, 32> buffer{};
  const auto [ptr, ec] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  if (ec != std::errc() || !std::isfinite(value)) {
    return "null";
  }
  return std::string(buffer.data(), ptr);
}

template <typename Vector>
std::string json_array(const Vector& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    out += (i == 0 ? "" : ",") + number(v[i]);
  }
  return out + "]";
}

template <typename Matrix>
std::string json_rows(const Matrix& m) {
  std::string out = "[";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    out += (r == 0 ? "" : ",") + json_array(m.row(r).transpose().eval());
  }
  return out + "]";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Kinematic and dynamic queries on the Dobot CR10 model; prints one JSON object."};
  app.require_subcommand(1, 1);
  app.fallthrough();
  std::string config_path;
  app.add_option("--config", config_path,
                 "model YAML file with a 'model:' section (default: built-in CR10 model)")
      ->check(CLI::ExistingFile);

  std::string q_text;
  std::string qd_text;
  std::string qdd_text;
  std::string twist_text;
  double lambda = 0.0;

  CLI::App* fk = app.add_subcommand("fk", "pose of Link6 in base_link: position_m, rotation");
  fk->add_option("--q", q_text, "joint angles q1,...,q6 [rad]")->required();
  CLI::App* jac = app.add_subcommand("jacobian", "geometric Jacobian of Link6, base frame");
  jac->add_option("--q", q_text, "joint angles q1,...,q6 [rad]")->required();
  CLI::App* dls = app.add_subcommand("dls", "damped least squares joint speeds for a twist");
  dls->add_option("--q", q_text, "joint angles q1,...,q6 [rad]")->required();
  dls->add_option("--twist", twist_text, "twist vx,vy,vz,wx,wy,wz [m/s, rad/s]")->required();
  dls->add_option("--lambda", lambda, "damping (>= 0)")->required();
  CLI::App* id = app.add_subcommand("id", "inverse dynamics joint torques (no friction)");
  id->add_option("--q", q_text, "joint angles [rad]")->required();
  id->add_option("--qd", qd_text, "joint speeds [rad/s]")->required();
  id->add_option("--qdd", qdd_text, "joint accelerations [rad/s^2]")->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : kBadArguments;
  }

  try {
    const Cr10Model model = config_path.empty() ? cr10::control::default_cr10_model()
                                                : cr10::config::load_model_file(config_path);
    const Vec6 q = parse_vec6("--q", q_text);
    std::string json;
    if (fk->parsed()) {
      const cr10::control::Pose pose = cr10::control::forward_kinematics(model, q);
      json = "{\"position_m\":" + json_array(pose.translation()) +
             ",\"rotation\":" + json_rows(pose.linear()) + "}";
    } else if (jac->parsed()) {
      json = "{\"jacobian\":" + json_rows(cr10::control::jacobian(model, q)) + "}";
    } else if (dls->parsed()) {
      const Vec6 twist = parse_vec6("--twist", twist_text);
      if (!std::isfinite(lambda) || lambda < 0.0) {
        throw UsageError{"--lambda: must be a finite number >= 0"};
      }
      const Mat6 j = cr10::control::jacobian(model, q);
      json = "{\"qdot\":" + json_array(cr10::control::dls_solve(j, twist, lambda)) + "}";
    } else {
      const Vec6 qd = parse_vec6("--qd", qd_text);
      const Vec6 qdd = parse_vec6("--qdd", qdd_text);
      json = "{\"tau_nm\":" + json_array(cr10::control::inverse_dynamics(model, q, qd, qdd)) + "}";
    }
    std::printf("%s\n", json.c_str());
    return 0;
  } catch (const UsageError& e) {
    std::fprintf(stderr, "cr10-kin: %s\nRun with --help for more information.\n",
                 e.message.c_str());
    return kBadArguments;
  } catch (const cr10::config::ConfigError& e) {
    std::fprintf(stderr, "cr10-kin: configuration error: %s\n", e.what());
    return kBadArguments;
  }
}
