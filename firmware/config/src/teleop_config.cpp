#include "config/teleop_config.hpp"

#include <filesystem>

#include "config/gamepad_config.hpp"
#include "config/model_config.hpp"
#include "control/kinematics.hpp"

namespace cr10::config {
namespace {

// Start pose of the simulated robot: flange at (0.60, -0.19, 0.45) m, tool
// pointing down, elbow up, away from every singularity (checked in the tests).
const control::Vec6 kDefaultStartQ =
    (control::Vec6() << 0.0, 0.0785, -2.0532, 0.4039, 1.5708, 0.0).finished();

void read_shaping(const YamlReader& s, control::ShapingParams<double>& p) {
  const std::string mode =
      s.get_choice_or("mode", {"direct", "paper", "humanized"}, control::to_string(p.mode));
  (void)control::parse_shaping_mode(mode, p.mode);
  p.alpha = s.get_double_or("alpha", {1e-4, 1.0}, p.alpha);
  p.accel_tau_s = s.get_double_or("accel_tau_s", {0.0, 0.5}, p.accel_tau_s);
  p.deadband = s.get_double_or("deadband", {1e-6, 0.99}, p.deadband);
  p.curvature_min = s.get_double_or("curvature_min", {1e-6, 1e6}, p.curvature_min);
  p.curvature_max = s.get_double_or("curvature_max", {1e-6, 1e6}, p.curvature_max);
  p.curvature_ref = s.get_double_or("curvature_ref", {1e-6, 1e6}, p.curvature_ref);
  p.curvature_ref_adaptive = s.get_bool_or("curvature_ref_adaptive", p.curvature_ref_adaptive);
  p.tau_ref_s = s.get_double_or("tau_ref_s", {0.5, 100.0}, p.tau_ref_s);
  p.ref_prior_path_units =
      s.get_double_or("ref_prior_path_units", {1e-3, 100.0}, p.ref_prior_path_units);
  p.gain_min = s.get_double_or("gain_min", {1e-3, 1.0}, p.gain_min);
  p.gain_max = s.get_double_or("gain_max", {1.0, 10.0}, p.gain_max);
  p.gain_rate_max = s.get_double_or("gain_rate_max", {1e-3, 1e4}, p.gain_rate_max);
  p.gain_accel_max = s.get_double_or("gain_accel_max", {0.0, 1e6}, p.gain_accel_max);
  p.speed_max = s.get_double_or("speed_max", {1e-3, 100.0}, p.speed_max);
  p.tau_k_s = s.get_double_or("tau_k_s", {0.0, 10.0}, p.tau_k_s);
  p.dt_min_s = s.get_double_or("dt_min_s", {1e-6, 1.0}, p.dt_min_s);
  p.dt_max_s = s.get_double_or("dt_max_s", {1e-6, 1.0}, p.dt_max_s);
  p.input_limit = s.get_double_or("input_limit", {1e-3, 100.0}, p.input_limit);
  s.finish();
  if (const char* e = p.validate(); e != nullptr) {
    throw ConfigError(s.path() + ": " + e);
  }
}

TeleopConfig load(const YamlReader& root, const std::string& base_dir) {
  TeleopConfig c = default_teleop_config();
  c.source = root.path();
  if (root.has("model_file")) {
    std::filesystem::path p = root.get_string("model_file");
    if (p.is_relative()) {
      p = std::filesystem::path(base_dir) / p;
    }
    c.model = load_model_file(p.string());
  } else if (root.has("model")) {
    c.model = load_model(root.map("model"));
  }
  firmware::CoreConfig& k = c.core;
  k.speed_max_mps = std::min(k.speed_max_mps, c.model.tcp_speed_max_mps);
  if (auto t = root.optional_map("tick")) {
    k.period_s = t->get_double_or("period_s", {0.001, 0.05}, k.period_s);
    k.input_timeout_s = t->get_double_or("input_timeout_s", {0.001, 2.0}, k.input_timeout_s);
    k.feedback_timeout_s =
        t->get_double_or("feedback_timeout_s", {0.001, 2.0}, k.feedback_timeout_s);
    t->finish();
  }
  if (auto s = root.optional_map("shaping")) {
    read_shaping(*s, k.shaping);
  }
  if (auto t = root.optional_map("task")) {
    k.k_v_mps = t->get_double_or("k_v_mps", {1e-6, 2.0}, k.k_v_mps);
    k.speed_max_mps = t->get_double_or("speed_max_mps", {1e-6, 2.0}, k.speed_max_mps);
    k.tcp_accel_max_mps2 =
        t->get_double_or("tcp_accel_max_mps2", {0.01, 20.0}, k.tcp_accel_max_mps2);
    k.task.k_pos_per_s = t->get_double_or("hold_k_pos_per_s", {0.0, 100.0}, k.task.k_pos_per_s);
    k.task.k_rot_per_s = t->get_double_or("hold_k_rot_per_s", {0.0, 100.0}, k.task.k_rot_per_s);
    k.task.max_correction_mps =
        t->get_double_or("hold_max_correction_mps", {0.0, 1.0}, k.task.max_correction_mps);
    k.task.max_correction_radps =
        t->get_double_or("hold_max_correction_radps", {0.0, 3.0}, k.task.max_correction_radps);
    t->finish();
  }
  if (k.speed_max_mps > c.model.tcp_speed_max_mps) {
    throw ConfigError(root.key_path("task") + ".speed_max_mps: exceeds model.tcp_speed_max_mps");
  }
  if (auto t = root.optional_map("ik")) {
    k.dls.lambda_min = t->get_double_or("lambda_min", {0.0, 1.0}, k.dls.lambda_min);
    k.dls.lambda_max = t->get_double_or("lambda_max", {1e-6, 1.0}, k.dls.lambda_max);
    k.dls.sigma_threshold = t->get_double_or("sigma_threshold", {1e-6, 1.0}, k.dls.sigma_threshold);
    t->finish();
  }
  if (auto w = root.optional_map("workspace")) {
    k.workspace.min_m = w->get_vector_or<3>("min_m", {-3.0, 3.0}, k.workspace.min_m);
    k.workspace.max_m = w->get_vector_or<3>("max_m", {-3.0, 3.0}, k.workspace.max_m);
    k.workspace.margin_m = w->get_double_or("margin_m", {0.0, 0.5}, k.workspace.margin_m);
    w->finish();
  }
  if (auto s = root.optional_map("safety")) {
    k.tracking_error_max_rad =
        s->get_double_or("tracking_error_max_rad", {1e-4, 3.0}, k.tracking_error_max_rad);
    k.feedback_range_margin_rad =
        s->get_double_or("feedback_range_margin_rad", {0.0, 0.5}, k.feedback_range_margin_rad);
    k.stop_speed_radps = s->get_double_or("stop_speed_radps", {1e-9, 0.1}, k.stop_speed_radps);
    s->finish();
  }
  if (auto s = root.optional_map("start")) {
    c.start_q_rad = s->get_vector_or<6>("q_rad", {-6.3, 6.3}, c.start_q_rad);
    s->finish();
  }
  for (int i = 0; i < control::kJoints; ++i) {
    if (c.start_q_rad[i] < c.model.limits.q_min_rad[i] ||
        c.start_q_rad[i] > c.model.limits.q_max_rad[i]) {
      throw ConfigError(root.key_path("start") + ".q_rad[" + std::to_string(i) +
                        "]: outside the joint's position limits");
    }
  }
  if (auto s = root.optional_map("sim")) {
    c.sim.servo_lag_s = s->get_double_or("servo_lag_s", {0.0, 1.0}, c.sim.servo_lag_s);
    c.sim.servo_variation = s->get_double_or("servo_variation", {0.0, 0.5}, c.sim.servo_variation);
    c.sim.q_noise_rad = s->get_double_or("q_noise_rad", {0.0, 0.01}, c.sim.q_noise_rad);
    c.sim.qd_noise_radps = s->get_double_or("qd_noise_radps", {0.0, 0.1}, c.sim.qd_noise_radps);
    c.sim.tau_noise_nm = s->get_double_or("tau_noise_nm", {0.0, 10.0}, c.sim.tau_noise_nm);
    s->finish();
  }
  if (auto j = root.optional_map("joystick")) {
    if (auto g = j->optional_map("gamepad")) {
      c.gamepad = load_gamepad_mapping(*g);
    }
    c.joystick_grab = j->get_bool_or("grab", false);
    j->finish();
  }
  if (auto l = root.optional_map("link")) {
    (void)l->has("dobot");  // read by load_dobot_link_config (dobot_config.hpp)
    (void)l->has("can");    // read by the CANopen loader (can_config.hpp)
    l->finish();
    c.link = l->node();
  }
  root.finish();
  if (const char* e = k.validate(); e != nullptr) {
    throw ConfigError(c.source + ": " + e);
  }
  return c;
}

}  // namespace

TeleopConfig default_teleop_config() {
  TeleopConfig c;
  c.model = control::default_cr10_model();
  c.start_q_rad = kDefaultStartQ;
  c.core.speed_max_mps = std::min(c.core.speed_max_mps, c.model.tcp_speed_max_mps);
  // A box around the planar working area in front of the robot [m].
  c.core.workspace.min_m = control::Vec3(-1.1, -1.1, 0.05);
  c.core.workspace.max_m = control::Vec3(1.1, 1.1, 1.4);
  c.core.workspace.margin_m = 0.02;
  return c;
}

TeleopConfig load_teleop_config(const std::string& file_path) {
  const YamlReader root = YamlReader::from_file(file_path);
  const std::string dir = std::filesystem::path(file_path).parent_path().string();
  return load(root, dir.empty() ? "." : dir);
}

TeleopConfig load_teleop_config_text(const std::string& text, const std::string& source,
                                     const std::string& base_dir) {
  return load(YamlReader::from_string(text, source), base_dir);
}

}  // namespace cr10::config
