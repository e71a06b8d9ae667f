#include "config/teleop_config.hpp"

#include <filesystem>
#include <initializer_list>
#include <string_view>
#include <system_error>
#include <utility>

#include "config/can_config.hpp"
#include "config/dobot_config.hpp"
#include "config/gamepad_config.hpp"
#include "config/model_config.hpp"
#include "control/kinematics.hpp"

namespace cr10::config {
namespace {

// Start pose of the simulated robot: flange at (0.60, -0.19, 0.45) m, tool
// pointing down, elbow up, away from every singularity (checked in the tests).
const control::Vec6 kDefaultStartQ =
    (control::Vec6() << 0.0, 0.0785, -2.0532, 0.4039, 1.5708, 0.0).finished();

// Concatenation for messages. Built with append: GCC 12 gives a false -Wrestrict on chains of
// string operator+.
std::string cat(std::initializer_list<std::string_view> parts) {
  std::string out;
  for (const std::string_view part : parts) {
    out.append(part);
  }
  return out;
}

// `model_file` (resolved against the configuration's directory) or the inline `model` section.
control::Cr10Model read_model(const YamlReader& root, const std::string& base_dir) {
  const bool from_file = root.has("model_file");
  const bool inline_section = root.has("model");
  if (from_file && inline_section) {
    root.fail("give model_file or model, not both", "model");
  }
  if (inline_section) {
    return load_model(root.map("model"));
  }
  if (!from_file) {
    return control::default_cr10_model();
  }
  std::filesystem::path p = root.get_string("model_file");
  if (p.is_relative()) {
    p = std::filesystem::path(base_dir) / p;
  }
  std::error_code ec;
  const std::filesystem::file_status status = std::filesystem::status(p, ec);
  if (!std::filesystem::exists(status)) {
    root.fail(cat({"'", p.string(), "': no such file"}), "model_file");
  }
  if (std::filesystem::is_directory(status)) {
    root.fail(cat({"'", p.string(), "' is a directory, expected a YAML file holding 'model:'"}),
              "model_file");
  }
  return load_model_file(p.string());
}

void read_shaping(const YamlReader& s, control::ShapingParams<double>& p,
                  firmware::ShapingArithmetic& arithmetic) {
  const std::string mode =
      s.get_choice_or("mode", {"direct", "paper", "humanized", "path"}, control::to_string(p.mode));
  (void)control::parse_shaping_mode(mode, p.mode);
  const std::string arith =
      s.get_choice_or("arithmetic", {"float", "q16"}, firmware::to_string(arithmetic));
  arithmetic =
      arith == "q16" ? firmware::ShapingArithmetic::kQ16 : firmware::ShapingArithmetic::kFloat;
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
    s.fail_validation(e);
  }
  if (arithmetic == firmware::ShapingArithmetic::kQ16) {
    if (p.mode == control::ShapingMode::kPath) {
      // Mode path's speed law (control::PathShaper) exists in double only.
      s.fail(
          "q16 has no law for mode path (its speed law is double only): use mode direct, "
          "paper or humanized, or arithmetic float",
          "arithmetic");
    }
    if (const char* e = control::validate_q16(p); e != nullptr) {
      s.fail_validation(e);
    }
  }
}

// Mode `path` (control::PathParams; ranges as PathParams::validate() states them).
void read_path(const YamlReader& s, control::PathParams& p) {
  const std::string plan = s.get_choice_or("plan", {"bare", "horizon"}, control::to_string(p.plan));
  p.plan = plan == "horizon" ? control::PathPlan::kHorizon : control::PathPlan::kBareLaw;
  p.lag_max_m = s.get_double_or("lag_max_m", {1e-4, 0.2}, p.lag_max_m);
  p.lag_max_s = s.get_double_or("lag_max_s", {1e-3, 2.0}, p.lag_max_s);
  p.window_m = s.get_double_or("window_m", {0.002, 0.05}, p.window_m);
  p.speed_max_mps = s.get_double_or("speed_max_mps", {1e-3, 2.0}, p.speed_max_mps);
  p.accel_max_mps2 = s.get_double_or("accel_max_mps2", {1e-3, 50.0}, p.accel_max_mps2);
  p.jerk_max_mps3 = s.get_double_or("jerk_max_mps3", {1e-3, 5000.0}, p.jerk_max_mps3);
  p.accel_normal_max_mps2 =
      s.get_double_or("accel_normal_max_mps2", {1e-3, 100.0}, p.accel_normal_max_mps2);
  p.brake_fraction = s.get_double_or("brake_fraction", {0.2, 0.9}, p.brake_fraction);
  p.tau_v_s = s.get_double_or("tau_v_s", {0.004, 0.2}, p.tau_v_s);
  p.k_pos_per_s = s.get_double_or("k_pos_per_s", {0.0, 50.0}, p.k_pos_per_s);
  p.feedback_max_mps = s.get_double_or("feedback_max_mps", {1e-4, 1.0}, p.feedback_max_mps);
  p.tau_k_s = s.get_double_or("tau_k_s", {0.1, 20.0}, p.tau_k_s);
  p.curvature_ref_per_m =
      s.get_double_or("curvature_ref_per_m", {1e-6, 1e6}, p.curvature_ref_per_m);
  p.ref_prior_m = s.get_double_or("ref_prior_m", {1e-4, 10.0}, p.ref_prior_m);
  p.curvature_min_per_m =
      s.get_double_or("curvature_min_per_m", {1e-6, 1e6}, p.curvature_min_per_m);
  p.curvature_max_per_m =
      s.get_double_or("curvature_max_per_m", {1e-6, 1e6}, p.curvature_max_per_m);
  p.deadband_mps = s.get_double_or("deadband_mps", {1e-6, 0.1}, p.deadband_mps);
  p.input_limit_mps = s.get_double_or("input_limit_mps", {1e-3, 2.0}, p.input_limit_mps);
  p.position_limit_m = s.get_double_or("position_limit_m", {1e-3, 100.0}, p.position_limit_m);
  p.dt_min_s = s.get_double_or("dt_min_s", {1e-6, 0.1}, p.dt_min_s);
  p.dt_max_s = s.get_double_or("dt_max_s", {1e-6, 0.1}, p.dt_max_s);
  s.finish();
}

TeleopConfig load(const YamlReader& root, const std::string& base_dir) {
  TeleopConfig c = default_teleop_config();
  c.source = root.source();
  c.model = read_model(root, base_dir);
  firmware::CoreConfig& k = c.core;
  k.speed_max_mps = std::min(k.speed_max_mps, c.model.tcp_speed_max_mps);
  if (auto t = root.optional_map("tick")) {
    k.period_s = t->get_double_or("period_s", {0.001, 0.05}, k.period_s);
    k.input_timeout_s = t->get_double_or("input_timeout_s", {0.001, 2.0}, k.input_timeout_s);
    k.feedback_timeout_s =
        t->get_double_or("feedback_timeout_s", {0.001, 2.0}, k.feedback_timeout_s);
    t->finish();
    // Constraints between keys are reported at the key the file gives (the defaults meet them).
    for (const auto& [key, value] : {std::pair{"input_timeout_s", k.input_timeout_s},
                                     std::pair{"feedback_timeout_s", k.feedback_timeout_s}}) {
      if (value < k.period_s) {
        t->fail(
            cat({format_number(value), " s is below period_s ", format_number(k.period_s), " s"}),
            key);
      }
    }
  }
  if (auto s = root.optional_map("shaping")) {
    read_shaping(*s, k.shaping, k.shaping_arithmetic);
  }
  if (auto s = root.optional_map("path")) {
    read_path(*s, k.path);
    control::PathParams checked = k.path;
    checked.period_s = k.period_s;  // the core runs the shaper at the tick
    if (const char* e = checked.validate(); e != nullptr) {
      s->fail_validation(e);
    }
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
    if (const char* e = k.task.validate(); e != nullptr) {
      t->fail_validation(e);
    }
  }
  if (k.speed_max_mps > c.model.tcp_speed_max_mps) {
    root.fail(cat({format_number(k.speed_max_mps), " exceeds the model's tcp_speed_max_mps ",
                   format_number(c.model.tcp_speed_max_mps)}),
              "task.speed_max_mps");
  }
  if (auto t = root.optional_map("ik")) {
    k.dls.lambda_min = t->get_double_or("lambda_min", {0.0, 1.0}, k.dls.lambda_min);
    k.dls.lambda_max = t->get_double_or("lambda_max", {1e-6, 1.0}, k.dls.lambda_max);
    k.dls.sigma_threshold = t->get_double_or("sigma_threshold", {1e-6, 1.0}, k.dls.sigma_threshold);
    t->finish();
    if (const char* e = k.dls.validate(); e != nullptr) {
      t->fail_validation(e);
    }
  }
  if (auto w = root.optional_map("workspace")) {
    k.workspace.min_m = w->get_vector_or<3>("min_m", {-3.0, 3.0}, k.workspace.min_m);
    k.workspace.max_m = w->get_vector_or<3>("max_m", {-3.0, 3.0}, k.workspace.max_m);
    k.workspace.margin_m = w->get_double_or("margin_m", {0.0, 0.5}, k.workspace.margin_m);
    w->finish();
    const control::Vec3 side_m = k.workspace.max_m - k.workspace.min_m;
    for (int i = 0; i < 3; ++i) {
      if (!(side_m[i] > 0.0)) {
        const std::string at = cat({"[", std::to_string(i), "]"});
        const std::string min = format_number(k.workspace.min_m[i]);
        const std::string max = format_number(k.workspace.max_m[i]);
        if (w->holds(cat({"min_m", at}))) {
          w->fail(cat({min, " is not below max_m", at, " ", max}), cat({"min_m", at}));
        }
        w->fail(cat({max, " is not above min_m", at, " ", min}), cat({"max_m", at}));
      }
    }
    if (2.0 * k.workspace.margin_m >= side_m.minCoeff()) {
      const std::string why = cat({"margin_m ", format_number(k.workspace.margin_m),
                                   " is not below half the smallest side of the box (",
                                   format_number(side_m.minCoeff()), " m)"});
      w->fail(why, w->holds("margin_m") ? "margin_m" : (w->holds("min_m") ? "min_m" : "max_m"));
    }
    if (const char* e = k.workspace.validate(); e != nullptr) {
      w->fail_validation(e);
    }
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
      const std::string element = cat({"start.q_rad[", std::to_string(i), "]"});
      const std::string why =
          cat({format_number(c.start_q_rad[i]), " is outside the model's position limits of joint",
               std::to_string(i + 1), " [", format_number(c.model.limits.q_min_rad[i]), ", ",
               format_number(c.model.limits.q_max_rad[i]), "]"});
      if (root.holds(element)) {
        root.fail(why, element);
      }
      // The default start pose against the limits of a model the file names.
      root.fail(cat({"default ", element, " ", why, ": give start.q_rad"}),
                root.holds("model") ? "model" : "model_file");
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
    root.fail_validation(e);
  }
  // Every robot-link section is checked now, whichever --link the run uses: an error in
  // link.dobot must not wait for the day the robot is connected.
  (void)load_dobot_link_config(c.link, c.source, k.period_s);
  (void)load_can_config_from_link(c.link, c.source, k.period_s);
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
