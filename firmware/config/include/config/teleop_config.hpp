#pragma once
// The cr10-teleop configuration file (config/cr10_teleop.yaml): every section, validated at load.
// Every key's type, default, range, unit and meaning is declared once, in the parameter tables
// (parameters.hpp; docs/configuration.md is generated from them); the loader reads each key with
// its table entry and checks the rules between keys named there.
//
// Top-level keys (unknown keys are errors):
//   model_file | model   the CR10 model: a file holding `model:` (path relative to this file) or
//                        the section inline (see model_config.hpp); default: the built-in model
//   tick                 period_s, input_timeout_s, feedback_timeout_s
//   shaping              mode, arithmetic (float | q16; q16 not with mode path), alpha,
//                        accel_tau_s, deadband, curvature_min/_max/_ref, curvature_ref_adaptive,
//                        tau_ref_s, ref_prior_path_units, gain_min/_max, gain_rate_max,
//                        gain_accel_max, speed_max, tau_k_s, dt_min_s, dt_max_s, input_limit
//   task                 k_v_mps, speed_max_mps, tcp_accel_max_mps2, hold_k_pos_per_s,
//                        hold_k_rot_per_s, hold_max_correction_mps, hold_max_correction_radps
//   ik                   lambda_min, lambda_max, sigma_threshold
//   workspace            min_m [3], max_m [3], margin_m
//   safety               tracking_error_max_rad, feedback_range_margin_rad
//   start                q_rad [6]: the start pose of the simulated robot
//   sim                  the simulated plant: servo_lag_s, servo_variation, q_noise_rad,
//                        qd_noise_radps, tau_noise_nm
//   joystick             gamepad: the mapping (gamepad_config.hpp); grab: exclusive access
//   link                 robot-link backend settings: dobot (dobot_config.hpp), can
//                        (can_config.hpp); validated at load whichever link the run uses, kept
//                        raw here for the backends
//
// Every error names the file, the line and the key path ("cr10_teleop.yaml:11: tick.
// input_timeout_s: 0.005 s is below period_s 0.008 s"), including a key given twice in one map
// and a constraint between keys (reported at the key the file gives).
//
// Configuration time only: allocates and throws ConfigError.
#include <optional>
#include <string>

#include "config/yaml_reader.hpp"
#include "control/cr10_model.hpp"
#include "firmware/control_core.hpp"
#include "hal_codec/canopen_config.hpp"
#include "hal_codec/dobot_config.hpp"
#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::config {

//! Settings of the simulated CR10 (hal_host Cr10Plant), as plain numbers.
struct SimSettings {
  double servo_lag_s = 0.03;      //!< servo tracking time constant [s]
  double servo_variation = 0.05;  //!< relative per-joint lag variation, seeded [-]
  double q_noise_rad = 2e-5;      //!< position sensor noise (1 sigma) [rad]
  double qd_noise_radps = 2e-4;   //!< velocity sensor noise (1 sigma) [rad/s]
  double tau_noise_nm = 0.0;      //!< torque sensor noise (1 sigma) [N·m]
};

struct TeleopConfig {
  std::string source;         //!< file it came from ("" = built-in defaults)
  control::Cr10Model model;   //!< prepared
  firmware::CoreConfig core;  //!< validated
  control::Vec6 start_q_rad;  //!< start pose of the simulated robot [rad]
  SimSettings sim;
  hal::GamepadMapping gamepad{};  //!< `joystick.gamepad` (gamepad_config.hpp)
  bool joystick_grab = false;     //!< `joystick.grab`: exclusive access to the pad
  //! `link.dobot` (dobot_config.hpp), validated for tick.period_s; `--link tcp:...` may change
  //! its host and dialect (then the automatic servo_every_n_ticks rule applies again).
  hal::DobotLinkConfig dobot{};
  bool dobot_servo_automatic = true;  //!< link.dobot.servo_every_n_ticks was 0 or absent
  hal::canopen::CanopenConfig can{};  //!< `link.can` (can_config.hpp), validated for the tick
};

//! The built-in defaults: the tables' (parameters.hpp), as config/cr10_teleop.yaml writes them.
[[nodiscard]] TeleopConfig default_teleop_config();
//! Loads and validates a configuration file. Throws ConfigError with the key path and reason.
[[nodiscard]] TeleopConfig load_teleop_config(const std::string& file_path);
//! Loads from YAML text (tests); `base_dir` resolves model_file.
[[nodiscard]] TeleopConfig load_teleop_config_text(const std::string& text,
                                                   const std::string& source,
                                                   const std::string& base_dir);

}  // namespace cr10::config
