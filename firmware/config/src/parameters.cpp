#include "config/parameters.hpp"

#include <cctype>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>

#include "config/teleop_config.hpp"
#include "control/cr10_model.hpp"
#include "hal_codec/canopen_config.hpp"
#include "hal_codec/dobot_config.hpp"
#include "hal_codec/gamepad_decoder.hpp"

namespace cr10::config {
namespace {

using control::Cr10Model;
using control::DlsParams;
using control::JointLimits;
using control::PathParams;
using control::PlanarTaskParams;
using control::WorkspaceBox;
using firmware::CoreConfig;
using Shaping = control::ShapingParams<double>;
using TC = TeleopConfig;

// ---- The tables. Defaults are the product's; the structs' own defaults agree (tested). ----

constexpr Param<TC> kTopParams[] = {
    custom<TC>("model_file", "file path", "none: the built-in CR10 model",
               "file holding a `model:` map (tables `model`, `model.limits`), relative to this "
               "file"),
    custom<TC>("model", "map", "the built-in CR10 model",
               "the model inline instead of model_file (tables `model`, `model.limits`)"),
};
constexpr std::string_view kTopRules[] = {
    "model_file and model: at most one of them",
};

constexpr Param<TC> kTickParams[] = {
    real<&TC::core, &CoreConfig::period_s>("period_s", 0.008, {0.001, 0.05}, "s",
                                           "tick period; 8 ms = the CR10 feedback period"),
    real<&TC::core, &CoreConfig::input_timeout_s>(
        "input_timeout_s", 0.1, {0.001, 2.0}, "s",
        "joystick sample older than this: FAULT (evdev heartbeat 50 ms)"),
    real<&TC::core, &CoreConfig::feedback_timeout_s>(
        "feedback_timeout_s", 0.05, {0.001, 2.0}, "s",
        "robot feedback older than this: FAULT (6 feedback periods)"),
};
constexpr std::string_view kTickRules[] = {
    "input_timeout_s >= period_s",
    "feedback_timeout_s >= period_s",
    "link.dobot and link.can are checked against period_s (ServoJ period, SYNC and PDO timing)",
};

constexpr Param<TC> kShapingParams[] = {
    choice<&TC::core, &CoreConfig::shaping, &Shaping::mode>(
        "mode", "humanized", {"direct", "paper", "humanized", "path"},
        "shaping law: direct (traditional), paper (as published), humanized, path (table `path`)"),
    choice<&TC::core, &CoreConfig::shaping_arithmetic>(
        "arithmetic", "float", {"float", "q16"},
        "arithmetic of the shaper: double, or Q16.16 fixed point (docs/numerics.md)"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::alpha>(
        "alpha", 0.15, {1e-4, 1.0}, "-",
        "EMA factor of the acceleration, per sample (used only if accel_tau_s is 0)"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::accel_tau_s>(
        "accel_tau_s", 0.04, {0.0, 0.5}, "s",
        "curvature estimator: critically damped low-pass, per section; 0: alpha EMA"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::deadband>(
        "deadband", 0.02, {1e-6, 0.99}, "units/s", "|V| below this: zero output, state reset"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::curvature_min>(
        "curvature_min", 0.05, {1e-6, 1e5}, "1/unit", "lower clamp of the curvature estimate"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::curvature_max>(
        "curvature_max", 1000.0, {1e-5, 1e6}, "1/unit", "upper clamp of the curvature estimate"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::curvature_ref>(
        "curvature_ref", 2.27, {1e-6, 1e6}, "1/unit",
        "C_ref: curvature where the gain is 1 (adaptive: the start value)"),
    boolean<&TC::core, &CoreConfig::shaping, &Shaping::curvature_ref_adaptive>(
        "curvature_ref_adaptive", true,
        "C_ref follows the stroke so the mean gain stays 1 (humanized)"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::tau_ref_s>(
        "tau_ref_s", 4.0, {0.5, 100.0}, "s", "forgetting time constant of the adaptive C_ref"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::ref_prior_path_units>(
        "ref_prior_path_units", 1.0, {1e-3, 100.0}, "units",
        "path the configured curvature_ref is worth at a stroke start"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::gain_min>(
        "gain_min", 0.25, {1e-3, 1.0}, "-", "lower clamp of the gain |V_out|/|V|"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::gain_max>(
        "gain_max", 2.5, {1.0, 10.0}, "-", "upper clamp of the gain |V_out|/|V|"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::gain_rate_max>(
        "gain_rate_max", 25.0, {1e-3, 1e4}, "1/s", "max |dg/dt|; never delays a stop"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::gain_accel_max>(
        "gain_accel_max", 0.0, {0.0, 1e6}, "1/s^2", "max |d2g/dt2|; 0: off"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::speed_max>(
        "speed_max", 2.0, {1e-3, 100.0}, "units/s", "output speed cap in joystick units"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::tau_k_s>(
        "tau_k_s", 1.0, {0.0, 10.0}, "s",
        "time constant of the operator speed level; 0: instantaneous"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::dt_min_s>(
        "dt_min_s", 0.0005, {1e-6, 0.5}, "s", "dt guard: a shorter step is clamped"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::dt_max_s>("dt_max_s", 0.05, {1e-5, 1.0}, "s",
                                                              "dt guard: a longer step is clamped"),
    real<&TC::core, &CoreConfig::shaping, &Shaping::input_limit>(
        "input_limit", 1.5, {1e-3, 100.0}, "units/s", "|vx|, |vy| beyond this: rejected, FAULT"),
};
constexpr std::string_view kShapingRules[] = {
    "curvature_min < curvature_max",
    "curvature_min <= curvature_ref <= curvature_max",
    "dt_min_s < dt_max_s",
    "arithmetic q16: the derived bounds must fit Q16.16 (control::validate_q16; table `path` "
    "too)",
};

constexpr Param<TC> kPathParams[] = {
    choice<&TC::core, &CoreConfig::path, &PathParams::plan>(
        "plan", "bare", {"bare", "horizon"},
        "speed plan: the bare law, or a receding horizon over the buffered lag"),
    real<&TC::core, &CoreConfig::path, &PathParams::lag_max_m>(
        "lag_max_m", 0.075, {1e-4, 0.2}, "m",
        "reference at most this far behind the operator along the path"),
    real<&TC::core, &CoreConfig::path, &PathParams::lag_max_s>(
        "lag_max_s", 0.47, {1e-3, 2.0}, "s", "... and at most this much operator-motion time"),
    real<&TC::core, &CoreConfig::path, &PathParams::window_m>(
        "window_m", 0.01, {0.002, 0.05}, "m", "arc-length window of the path curvature"),
    real<&TC::core, &CoreConfig::path, &PathParams::smoothing_s>(
        "smoothing_s", 0.08, {0.0, 0.2}, "s",
        "tremor smoothing of the operator's path: half-width in operator time; 0: off"),
    real<&TC::core, &CoreConfig::path, &PathParams::speed_max_mps>(
        "speed_max_mps", 0.3, {1e-3, 2.0}, "m/s",
        "tangential speed cap of the reference (the core also caps it at task.speed_max_mps)"),
    real<&TC::core, &CoreConfig::path, &PathParams::accel_max_mps2>(
        "accel_max_mps2", 3.0, {1e-3, 50.0}, "m/s^2", "tangential acceleration of the reference"),
    real<&TC::core, &CoreConfig::path, &PathParams::jerk_max_mps3>(
        "jerk_max_mps3", 60.0, {1e-3, 5000.0}, "m/s^3", "tangential jerk of the reference"),
    real<&TC::core, &CoreConfig::path, &PathParams::accel_normal_max_mps2>(
        "accel_normal_max_mps2", 5.0, {1e-3, 100.0}, "m/s^2",
        "normal acceleration v^2*C, with look-ahead braking"),
    real<&TC::core, &CoreConfig::path, &PathParams::brake_fraction>(
        "brake_fraction", 0.6, {0.2, 0.9}, "-",
        "fraction of accel_max_mps2 the guards plan to brake with"),
    real<&TC::core, &CoreConfig::path, &PathParams::tau_v_s>("tau_v_s", 0.02, {0.004, 0.2}, "s",
                                                             "time constant of the speed tracker"),
    real<&TC::core, &CoreConfig::path, &PathParams::k_pos_per_s>(
        "k_pos_per_s", 10.0, {0.0, 50.0}, "1/s", "position feedback to the reference point"),
    real<&TC::core, &CoreConfig::path, &PathParams::feedback_max_mps>(
        "feedback_max_mps", 0.05, {1e-4, 1.0}, "m/s", "cap of that feedback"),
    real<&TC::core, &CoreConfig::path, &PathParams::tau_k_s>(
        "tau_k_s", 2.0, {0.1, 20.0}, "s",
        "forgetting time of the law's gain K, in operator-motion time"),
    real<&TC::core, &CoreConfig::path, &PathParams::curvature_ref_per_m>(
        "curvature_ref_per_m", 8.39, {1e-6, 1e6}, "1/m", "prior of K at a stroke start, as C_ref"),
    real<&TC::core, &CoreConfig::path, &PathParams::ref_prior_m>(
        "ref_prior_m", 0.1, {1e-4, 10.0}, "m", "path the prior is worth at a stroke start"),
    real<&TC::core, &CoreConfig::path, &PathParams::curvature_min_per_m>(
        "curvature_min_per_m", 1.0, {1e-6, 1e5}, "1/m", "lower clamp of the path curvature"),
    real<&TC::core, &CoreConfig::path, &PathParams::curvature_max_per_m>(
        "curvature_max_per_m", 1000.0, {1e-5, 1e6}, "1/m", "upper clamp of the path curvature"),
    real<&TC::core, &CoreConfig::path, &PathParams::deadband_mps>(
        "deadband_mps", 0.004, {1e-6, 0.1}, "m/s", "|v_op| below this is a centred stick"),
    real<&TC::core, &CoreConfig::path, &PathParams::input_limit_mps>(
        "input_limit_mps", 1.0, {1e-3, 2.0}, "m/s", "|v_op| per axis beyond this: rejected"),
    real<&TC::core, &CoreConfig::path, &PathParams::position_limit_m>(
        "position_limit_m", 5.0, {1e-3, 100.0}, "m", "|p_cmd| per axis beyond this: rejected"),
    real<&TC::core, &CoreConfig::path, &PathParams::dt_min_s>(
        "dt_min_s", 0.0005, {1e-6, 0.05}, "s", "dt guard: a shorter step is clamped"),
    real<&TC::core, &CoreConfig::path, &PathParams::dt_max_s>("dt_max_s", 0.05, {0.001, 0.1}, "s",
                                                              "dt guard: a longer step is clamped"),
};
constexpr std::string_view kPathRules[] = {
    "curvature_min_per_m < curvature_max_per_m",
    "curvature_min_per_m <= curvature_ref_per_m <= curvature_max_per_m",
    "dt_min_s < dt_max_s, and dt_min_s <= tick.period_s <= dt_max_s",
    "deadband_mps < input_limit_mps",
    "k_pos_per_s * dt_max_s < 1",
    "input_limit_mps * sqrt(2) * dt_max_s <= 0.1 m",
    "lag_max_m + window_m + one tick of travel + twice the largest smoothing half-width fit the "
    "path buffer (kPathBufferCapacity samples 0.5 mm apart)",
    "with shaping.arithmetic q16: jerk_max_mps3 <= 300, curvature_min_per_m >= 0.1, and the "
    "other bounds of control::validate_q16 (the shaper in Q16.16 centimetres)",
};

constexpr Param<TC> kTaskParams[] = {
    real<&TC::core, &CoreConfig::k_v_mps>("k_v_mps", 0.2, {1e-6, 2.0}, "m/s",
                                          "TCP speed per joystick unit: full stick = k_v_mps"),
    real<&TC::core, &CoreConfig::speed_max_mps>("speed_max_mps", 0.25, {1e-6, 2.0}, "m/s",
                                                "TCP speed cap (collaborative reduced speed)",
                                                "0.25, or model.tcp_speed_max_mps if lower"),
    real<&TC::core, &CoreConfig::tcp_accel_max_mps2>(
        "tcp_accel_max_mps2", 1.0, {0.01, 20.0}, "m/s^2", "TCP braking at the workspace box faces"),
    real<&TC::core, &CoreConfig::task, &PlanarTaskParams::k_pos_per_s>(
        "hold_k_pos_per_s", 5.0, {0.0, 100.0}, "1/s",
        "P gain holding z at its value when the motion started"),
    real<&TC::core, &CoreConfig::task, &PlanarTaskParams::k_rot_per_s>(
        "hold_k_rot_per_s", 5.0, {0.0, 100.0}, "1/s", "P gain holding the tool orientation"),
    real<&TC::core, &CoreConfig::task, &PlanarTaskParams::max_correction_mps>(
        "hold_max_correction_mps", 0.05, {0.0, 1.0}, "m/s", "cap of the z hold correction"),
    real<&TC::core, &CoreConfig::task, &PlanarTaskParams::max_correction_radps>(
        "hold_max_correction_radps", 0.25, {0.0, 3.0}, "rad/s",
        "cap of the orientation hold correction"),
};
constexpr std::string_view kTaskRules[] = {
    "speed_max_mps <= model.tcp_speed_max_mps",
};

constexpr Param<TC> kIkParams[] = {
    real<&TC::core, &CoreConfig::dls, &DlsParams::lambda_min>("lambda_min", 1e-3, {0.0, 1.0}, "-",
                                                              "DLS damping far from singularities"),
    real<&TC::core, &CoreConfig::dls, &DlsParams::lambda_max>("lambda_max", 0.05, {1e-6, 1.0}, "-",
                                                              "DLS damping at a singularity"),
    real<&TC::core, &CoreConfig::dls, &DlsParams::sigma_threshold>(
        "sigma_threshold", 0.05, {1e-6, 1.0}, "-",
        "smallest singular value below which the damping rises"),
};
constexpr std::string_view kIkRules[] = {
    "lambda_min <= lambda_max",
};

constexpr Param<TC> kWorkspaceParams[] = {
    vector<3, &TC::core, &CoreConfig::workspace, &WorkspaceBox::min_m>(
        "min_m", {-1.1, -1.1, 0.05}, {-3.0, 2.9}, "m", "lower corner of the TCP box in base_link"),
    vector<3, &TC::core, &CoreConfig::workspace, &WorkspaceBox::max_m>(
        "max_m", {1.1, 1.1, 1.4}, {-2.9, 3.0}, "m", "upper corner of the TCP box in base_link"),
    real<&TC::core, &CoreConfig::workspace, &WorkspaceBox::margin_m>(
        "margin_m", 0.02, {0.0, 0.5}, "m", "the TCP brakes to stop this far inside each face"),
};
constexpr std::string_view kWorkspaceRules[] = {
    "min_m[i] < max_m[i] on every axis",
    "2 * margin_m < the smallest side of the box",
};

constexpr Param<TC> kSafetyParams[] = {
    real<&TC::core, &CoreConfig::tracking_error_max_rad>(
        "tracking_error_max_rad", 0.2, {1e-4, 3.0}, "rad",
        "|q_measured - q_commanded| beyond this: FAULT"),
    real<&TC::core, &CoreConfig::feedback_range_margin_rad>(
        "feedback_range_margin_rad", 0.02, {0.0, 0.5}, "rad",
        "measured q may exceed the position limits by this"),
};

constexpr Param<TC> kStartParams[] = {
    vector<6, &TC::start_q_rad>("q_rad", {0.0, 0.0785, -2.0532, 0.4039, 1.5708, 0.0}, {-6.3, 6.3},
                                "rad",
                                "start pose of the simulated CR10 (flange at 0.60, -0.19, 0.45 m, "
                                "tool down)"),
};
constexpr std::string_view kStartRules[] = {
    "q_rad[i] within the model's position limits of joint i+1 (the default too, against a model "
    "the file gives)",
};

constexpr Param<TC> kSimParams[] = {
    real<&TC::sim, &SimSettings::servo_lag_s>("servo_lag_s", 0.03, {0.0, 1.0}, "s",
                                              "servo tracking time constant"),
    real<&TC::sim, &SimSettings::servo_variation>("servo_variation", 0.05, {0.0, 0.5}, "-",
                                                  "relative per-joint lag variation, seeded"),
    real<&TC::sim, &SimSettings::q_noise_rad>("q_noise_rad", 2e-5, {0.0, 0.01}, "rad",
                                              "position sensor noise, 1 sigma"),
    real<&TC::sim, &SimSettings::qd_noise_radps>("qd_noise_radps", 2e-4, {0.0, 0.1}, "rad/s",
                                                 "speed sensor noise, 1 sigma"),
    real<&TC::sim, &SimSettings::tau_noise_nm>("tau_noise_nm", 0.0, {0.0, 10.0}, "N m",
                                               "torque sensor noise, 1 sigma"),
};

constexpr Param<TC> kJoystickParams[] = {
    boolean<&TC::joystick_grab>("grab", false, "exclusive access to the gamepad (EVIOCGRAB)"),
    custom<TC>("gamepad", "map", "Xbox-style mapping",
               "evdev / evemu mapping: axes, buttons, deadzone (table `joystick.gamepad`, "
               "docs/gamepad.md)"),
};

constexpr Param<TC> kLinkParams[] = {
    custom<TC>("dobot", "map", "see `link.dobot`",
               "Dobot TCP/IP link: host, dialect, ports, ServoJ timing (table `link.dobot`, "
               "docs/dobot-link.md)"),
    custom<TC>("can", "map", "see `link.can`",
               "CANopen CiA 402 link: interface, SYNC, PDOs, joints (table `link.can`, "
               "docs/canopen.md)"),
};
constexpr std::string_view kLinkRules[] = {
    "both maps are checked at load whatever --link the run uses",
};

constexpr Section<TC> kTeleopSections[] = {
    {"", "top level of config/cr10_teleop.yaml", kTopParams, kTopRules},
    {"tick", "the fixed tick and its watchdogs", kTickParams, kTickRules},
    {"shaping", "stage 3: the operator velocity shaped over time (control::ShapingParams)",
     kShapingParams, kShapingRules},
    {"path", "mode path: the power law along the operator's own path (control::PathParams)",
     kPathParams, kPathRules},
    {"task", "stage 4: the planar task and its hold terms", kTaskParams, kTaskRules},
    {"ik", "stage 5: the adaptive damped least squares (control::DlsParams)", kIkParams, kIkRules},
    {"workspace", "axis-aligned TCP box in base_link (control::WorkspaceBox)", kWorkspaceParams,
     kWorkspaceRules},
    {"safety", "fault thresholds of the supervisor", kSafetyParams, {}},
    {"start", "the simulated robot's start pose", kStartParams, kStartRules},
    {"sim", "the simulated CR10 (--link sim)", kSimParams, {}},
    {"joystick", "the joystick device", kJoystickParams, {}},
    {"link", "robot-link backends", kLinkParams, kLinkRules},
};

// ---- Device and link sections: their structs live with their codecs (hal_codec), which
// declare the ranges once (gamepad_ranges, dobot_ranges, canopen_ranges) for their validate(). ----

using hal::GamepadMapping;
namespace gr = hal::gamepad_ranges;

constexpr Param<GamepadMapping> kGamepadParams[] = {
    custom<GamepadMapping>("axis_vx", "axis name", "ABS_X",
                           "absolute axis driving vx (ABS_X, ABS_RX, ...)"),
    custom<GamepadMapping>("axis_vy", "axis name", "ABS_Y", "absolute axis driving vy"),
    boolean<&GamepadMapping::invert_vx>("invert_vx", false,
                                        "negate vx (evdev: ABS_X grows to the right)"),
    boolean<&GamepadMapping::invert_vy>("invert_vy", true,
                                        "negate vy (evdev: ABS_Y grows downward; stick up = +vy)"),
    real<&GamepadMapping::deadzone>("deadzone", 0.1, gr::kDeadzone, "-",
                                    "normalized deadzone; the output ramps 0 -> 1 outside it"),
    choice<&GamepadMapping::deadzone_shape>(
        "deadzone_shape", "radial", {"radial", "per_axis"},
        "radial: on the stick vector (no axis snapping); per_axis: on each axis"),
    custom<GamepadMapping>("button_deadman", "button name | none", "BTN_TR",
                           "key held = deadman (right bumper)"),
    custom<GamepadMapping>("button_mode_cycle", "button name | none", "BTN_SELECT",
                           "key that cycles the shaping mode"),
    custom<GamepadMapping>("button_stop", "button name | none", "BTN_EAST",
                           "key of the stop button (B on Xbox, circle on PlayStation)"),
    custom<GamepadMapping>("trigger_deadman", "axis name | none", "none",
                           "analog trigger that also holds the deadman (ABS_RZ, ABS_GAS, ...)"),
    real<&GamepadMapping::trigger_threshold>(
        "trigger_threshold", 0.5, gr::kTriggerThreshold, "-",
        "trigger press above which the deadman is held (released 0.05 below it)"),
    boolean<&GamepadMapping::hat_axes>("hat_axes", true,
                                       "the d-pad (ABS_HAT0X/Y, BTN_DPAD_*) drives vx/vy while the "
                                       "stick is idle"),
    real<&GamepadMapping::hat_speed>("hat_speed", 0.5, gr::kHatSpeed, "-",
                                     "magnitude of a d-pad command"),
    boolean<&GamepadMapping::software_fuzz>(
        "software_fuzz", false, "apply the kernel's fuzz filter here (for unfiltered sources)"),
};
constexpr std::string_view kGamepadRules[] = {
    "axis_vx and axis_vy are required and differ; trigger_deadman differs from both",
    "a deadman is required: button_deadman or trigger_deadman",
};

using hal::DobotLinkConfig;
namespace dr = hal::dobot_ranges;

constexpr Param<DobotLinkConfig> kDobotParams[] = {
    custom<DobotLinkConfig>("host", "text", "192.168.5.1",
                            "controller address (LAN1 default); `--link tcp:HOST` overrides it"),
    choice<&DobotLinkConfig::dialect>("dialect", "v4", {"v3", "v4"},
                                      "TCP/IP protocol generation (`--link tcp:HOST:v3` too)"),
    integer<&DobotLinkConfig::dashboard_port>("dashboard_port", 29999, dr::kPort, "-",
                                              "dashboard port (V4: dashboard and motion)"),
    integer<&DobotLinkConfig::motion_port>("motion_port", 30003, dr::kPort, "-",
                                           "motion command port (V3 only)"),
    integer<&DobotLinkConfig::feedback_port>("feedback_port", 30004, dr::kPort, "-",
                                             "feedback frame port (1440-byte frames)"),
    custom<DobotLinkConfig>("servo_every_n_ticks", "integer", "0: automatic",
                            "a ServoJ every N ticks, [1, 100]; 0: the smallest N whose t = N "
                            "tick the dialect accepts (V3 t >= 0.02 s, V4 t >= 0.004 s)"),
    real<&DobotLinkConfig::servo_gain>("servo_gain", 500.0, dr::kServoGain, "-", "ServoJ `gain`"),
    real<&DobotLinkConfig::servo_lookahead>("servo_lookahead", 50.0, dr::kServoLookahead, "-",
                                            "ServoJ `lookahead_time` (V3) / `aheadtime` (V4)"),
    real<&DobotLinkConfig::connect_timeout_s>("connect_timeout_s", 2.0, dr::kConnectTimeout_s, "s",
                                              "per-socket connect timeout"),
    real<&DobotLinkConfig::command_timeout_s>(
        "command_timeout_s", 1.0, dr::kCommandTimeout_s, "s",
        "dashboard reply timeout; also how long an activation waits for a feedback frame before "
        "it reconnects a silent connection"),
    real<&DobotLinkConfig::enable_timeout_s>("enable_timeout_s", 5.0, dr::kEnableTimeout_s, "s",
                                             "wait for RobotMode ENABLE after EnableRobot()"),
    real<&DobotLinkConfig::reconnect_backoff_min_s>(
        "reconnect_backoff_min_s", 0.1, dr::kReconnectBackoffMin_s, "s", "first reconnect delay"),
    real<&DobotLinkConfig::reconnect_backoff_max_s>("reconnect_backoff_max_s", 2.0,
                                                    dr::kReconnectBackoffMax_s, "s",
                                                    "reconnect delay cap (doubling up to it)"),
    real<&DobotLinkConfig::enable_load_kg>(
        "enable_load_kg", -1.0, dr::kEnableLoad_kg, "kg",
        "EnableRobot(load) when >= 0, else EnableRobot() without a load"),
};
constexpr std::string_view kDobotRules[] = {
    "reconnect_backoff_min_s <= reconnect_backoff_max_s",
    "servo_every_n_ticks * tick.period_s >= 0.02 s (V3) or 0.004 s (V4)",
};

using hal::canopen::CanopenConfig;
namespace cr = hal::canopen::canopen_ranges;

constexpr Param<CanopenConfig> kCanParams[] = {
    custom<CanopenConfig>("interface", "text", "can0",
                          "SocketCAN interface; `--link can:IFACE` overrides it"),
    integer<&CanopenConfig::sync_every_n_ticks>("sync_every_n_ticks", 1, cr::kSyncEveryNTicks, "-",
                                                "SYNC + RPDO every N ticks"),
    custom<CanopenConfig>("sync_cob_id", "integer (decimal or 0x..)", "0x080", "SYNC COB-ID"),
    boolean<&CanopenConfig::sync_counter>("sync_counter", false,
                                          "send the 1-byte SYNC counter (0x1019 must match)"),
    integer<&CanopenConfig::rpdo_number>("rpdo_number", 1, cr::kPdoNumber, "-",
                                         "RPDO of the command (0x1400/0x1600 + n-1)"),
    integer<&CanopenConfig::tpdo_number>("tpdo_number", 1, cr::kPdoNumber, "-",
                                         "TPDO of the feedback (0x1800/0x1A00 + n-1)"),
    custom<CanopenConfig>("rpdo_cob_base", "integer (decimal or 0x..)", "that of rpdo_number",
                          "RPDO COB-ID = base + node (RPDO1: 0x200)"),
    custom<CanopenConfig>("tpdo_cob_base", "integer (decimal or 0x..)", "that of tpdo_number",
                          "TPDO COB-ID = base + node (TPDO1: 0x180)"),
    boolean<&CanopenConfig::configure_pdos>("configure_pdos", true,
                                            "write the mappings and COB-IDs by SDO at bring-up"),
    custom<CanopenConfig>("rpdo", "sequence of object indices", "[0x6040, 0x607A]",
                          "command mapping; must map 0x6040 and 0x607A"),
    custom<CanopenConfig>("tpdo", "sequence of object indices", "[0x6041, 0x6064, 0x6077]",
                          "feedback mapping; must map 0x6041 and 0x6064"),
    integer<&CanopenConfig::heartbeat_period_ms>("heartbeat_period_ms", 20, cr::kHeartbeatPeriod_ms,
                                                 "ms", "drive heartbeat producer time (0x1017)"),
    real<&CanopenConfig::heartbeat_timeout_s>("heartbeat_timeout_s", 0.1, cr::kHeartbeatTimeout_s,
                                              "s", "a heartbeat older than this is a fault"),
    real<&CanopenConfig::pdo_timeout_s>("pdo_timeout_s", 0.05, cr::kPdoTimeout_s, "s",
                                        "a SYNC its TPDO leaves unanswered this long is a fault",
                                        "max(0.05, 2 SYNC periods)"),
    real<&CanopenConfig::sdo_timeout_s>("sdo_timeout_s", 0.1, cr::kSdoTimeout_s, "s",
                                        "per SDO reply"),
    real<&CanopenConfig::bootup_timeout_s>("bootup_timeout_s", 2.0, cr::kBootupTimeout_s, "s",
                                           "boot-up after NMT reset communication"),
    real<&CanopenConfig::enable_timeout_s>("enable_timeout_s", 1.0, cr::kEnableTimeout_s, "s",
                                           "CiA 402 enable sequence"),
    custom<CanopenConfig>("joints", "sequence of 6 maps", "nodes 1..6, 2e6 counts/rad",
                          "{node_id [1, 127], counts_per_rad (|.| in [1, 1e8]; the sign flips "
                          "the direction), offset_counts (int32), rated_torque_nm [0.001, 1e5]}"),
};
constexpr std::string_view kCanRules[] = {
    "heartbeat_timeout_s >= 1.5 heartbeat_period_ms",
    "pdo_timeout_s >= 1.5 SYNC periods (sync_every_n_ticks * tick.period_s); the SYNC period "
    "<= 255 ms",
    "node ids unique; every COB-ID of the bus unique and within 11 bits",
};

constexpr Section<GamepadMapping> kGamepadSection{
    "joystick.gamepad", "the gamepad mapping of the evdev and evemu joysticks (docs/gamepad.md)",
    kGamepadParams, kGamepadRules};
constexpr Section<DobotLinkConfig> kDobotSection{
    "link.dobot", "the Dobot TCP/IP link (`--link tcp:...`, docs/dobot-link.md)", kDobotParams,
    kDobotRules};
constexpr Section<CanopenConfig> kCanSection{
    "link.can", "the CANopen CiA 402 link (`--link can:...`, docs/canopen.md)", kCanParams,
    kCanRules};

constexpr Param<Cr10Model> kModelParams[] = {
    custom<Cr10Model>(
        "joints", "sequence", "the CR10 chain",
        "6 entries joint1..joint6 {xyz_m, rpy_rad, axis: [0, 0, 1]} (model_config.hpp)"),
    custom<Cr10Model>("links", "sequence", "the CR10 inertials",
                      "6 entries Link1..Link6 {mass_kg, com_m, inertia_kgm2}"),
    custom<Cr10Model>("limits", "map", "see `model.limits`", "joint limits (table `model.limits`)"),
    real<&Cr10Model::tcp_speed_max_mps>(
        "tcp_speed_max_mps", 0.25, {0.001, 2.0}, "m/s",
        "TCP speed cap of the model (ISO 10218-1 reduced speed); task.speed_max_mps <= it"),
    real<&Cr10Model::gravity_mps2>("gravity_mps2", 9.81, {0.0, 20.0}, "m/s^2",
                                   "gravity along -z of base_link"),
    custom<Cr10Model>("tool_offset", "map", "identity",
                      "{xyz_m, rpy_rad}: the TCP in the Link6 frame"),
};

constexpr Param<Cr10Model> kLimitsParams[] = {
    custom<Cr10Model>("position_limits", "v4 | v3 | map", "v4",
                      "Dobot's position limit sets, or {q_min_rad: [6], q_max_rad: [6]}"),
    vector<6, &Cr10Model::limits, &JointLimits::qd_max_radps>(
        "qd_max_radps", {1.0, 1.0, 1.0, 1.0, 1.0, 1.0}, {0.01, 6.28}, "rad/s",
        "joint speed limits (teleoperation choices, not robot specifications)"),
    vector<6, &Cr10Model::limits, &JointLimits::qdd_max_radps2>(
        "qdd_max_radps2", {2.0, 2.0, 2.0, 2.0, 2.0, 2.0}, {0.01, 50.0}, "rad/s^2",
        "joint acceleration limits"),
    vector<6, &Cr10Model::limits, &JointLimits::qddd_max_radps3>(
        "qddd_max_radps3", {20.0, 20.0, 20.0, 20.0, 20.0, 20.0}, {0.1, 2000.0}, "rad/s^3",
        "joint jerk limits (soft)"),
};
constexpr std::string_view kLimitsRules[] = {
    "position_limits map: q_min_rad[i] < q_max_rad[i], each in [-6.2832, 6.2832] rad",
};

constexpr Section<Cr10Model> kModelSections[] = {
    {"model", "the CR10 model (config/cr10_model.yaml, or inline)", kModelParams, {}},
    {"model.limits", "joint limits of the model", kLimitsParams, kLimitsRules},
};

// ---- Text for the docs. ----

std::string number(double v) {
  return format_number(v);
}

const char* type_name(ParamType type) {
  switch (type) {
    case ParamType::kReal:
      return "real";
    case ParamType::kInteger:
      return "integer";
    case ParamType::kBool:
      return "bool";
    case ParamType::kChoice:
      return "choice";
    case ParamType::kVector:
      return "real";
    case ParamType::kCustom:
      break;
  }
  return "?";
}

template <class Target>
std::string type_text(const Param<Target>& p) {
  if (p.type == ParamType::kCustom) {
    return std::string(p.custom_type);
  }
  if (p.type == ParamType::kVector) {
    std::string t = "real[";
    t.append(std::to_string(p.size)).append("]");
    return t;
  }
  return type_name(p.type);
}

// The value `element`-wise as the file writes it: "0.008", "true", "humanized", "[1, 2, 3]".
template <class Target>
std::string value_text(const Param<Target>& p, const std::array<double, kMaxElements>& v) {
  switch (p.type) {
    case ParamType::kBool:
      return v[0] != 0.0 ? "true" : "false";
    case ParamType::kChoice: {
      const auto i = static_cast<std::size_t>(v[0]);
      return i < kMaxChoices ? std::string(p.choices[i]) : "?";
    }
    case ParamType::kVector: {
      std::string s = "[";
      for (int i = 0; i < p.size; ++i) {
        s.append(i == 0 ? "" : ", ").append(number(v[static_cast<std::size_t>(i)]));
      }
      s.append("]");
      return s;
    }
    case ParamType::kCustom:
      return std::string(p.default_note);
    case ParamType::kReal:
    case ParamType::kInteger:
      break;
  }
  return number(v[0]);
}

template <class Target>
std::string range_text(const Param<Target>& p) {
  switch (p.type) {
    case ParamType::kReal:
    case ParamType::kInteger:
    case ParamType::kVector: {
      std::string s = "[";
      s.append(number(p.range.min)).append(", ").append(number(p.range.max)).append("]");
      return s;
    }
    case ParamType::kBool:
      return "true, false";
    case ParamType::kChoice: {
      std::string s;
      for (const std::string_view c : p.choices) {
        if (!c.empty()) {
          s.append(s.empty() ? "" : ", ").append(c);
        }
      }
      return s;
    }
    case ParamType::kCustom:
      break;
  }
  return "-";
}

// Markdown table cells must not hold a bare '|'.
std::string cell(std::string_view text) {
  std::string out;
  for (const char c : text) {
    if (c == '|') {
      out += "\\|";
    } else {
      out += c;
    }
  }
  return out;
}

template <class Target>
void write_section(std::ostream& out, const Section<Target>& s) {
  out << "### ";
  if (s.path.empty()) {
    out << "Top level";
  } else {
    out << "`" << s.path << "`";
  }
  std::string meaning(s.meaning);
  if (!meaning.empty()) {
    meaning[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(meaning[0])));
  }
  out << "\n\n"
      << meaning << ".\n\n"
      << "| Key | Type | Default | Range | Unit | Meaning |\n"
      << "|---|---|---|---|---|---|\n";
  for (const Param<Target>& p : s.params) {
    std::string def = value_text(p, p.def);
    if (p.type != ParamType::kCustom && !p.default_note.empty()) {
      def = std::string(p.default_note);
    }
    out << "| `" << p.key << "` | " << cell(type_text(p)) << " | " << cell(def) << " | "
        << cell(range_text(p)) << " | " << cell(p.unit) << " | " << cell(p.meaning) << " |\n";
  }
  if (!s.rules.empty()) {
    out << "\nRules between keys (checked at load, reported at the key the file gives):\n\n";
    for (const std::string_view r : s.rules) {
      out << "- " << r << "\n";
    }
  }
  out << "\n";
}

template <class Target>
std::array<double, kMaxElements> value_of(const Param<Target>& p, const Target& t) {
  std::array<double, kMaxElements> v{};
  for (int i = 0; i < p.size; ++i) {
    v[static_cast<std::size_t>(i)] = p.get(t, i);
  }
  return v;
}

template <class Target>
void write_changed(std::ostream& out, const Section<Target>& s, const Target& t,
                   std::string_view prefix) {
  for (const Param<Target>& p : s.params) {
    if (p.type == ParamType::kCustom) {
      continue;
    }
    const std::array<double, kMaxElements> v = value_of(p, t);
    bool same = true;
    for (int i = 0; i < p.size; ++i) {
      same = same && v[static_cast<std::size_t>(i)] == p.def[static_cast<std::size_t>(i)];
    }
    if (same) {
      continue;
    }
    out << prefix << s.path << (s.path.empty() ? "" : ".") << p.key << " = " << value_text(p, v)
        << (p.unit == "-" ? "" : " ") << (p.unit == "-" ? "" : p.unit) << " (default ";
    if (p.default_note.empty()) {
      out << value_text(p, p.def);
    } else {
      out << p.default_note;
    }
    if (p.type != ParamType::kBool) {
      out << ", range " << range_text(p);
    }
    out << ")\n";
  }
}

}  // namespace

std::span<const Section<TeleopConfig>> teleop_sections() noexcept {
  return kTeleopSections;
}

std::span<const Section<control::Cr10Model>> model_sections() noexcept {
  return kModelSections;
}

const Section<hal::GamepadMapping>& gamepad_section() noexcept {
  return kGamepadSection;
}
const Section<hal::DobotLinkConfig>& dobot_section() noexcept {
  return kDobotSection;
}
const Section<hal::canopen::CanopenConfig>& can_section() noexcept {
  return kCanSection;
}

namespace {
template <class Target>
const Section<Target>& find_section(std::span<const Section<Target>> sections,
                                    std::string_view path) {
  for (const Section<Target>& s : sections) {
    if (s.path == path) {
      return s;
    }
  }
  throw std::logic_error("no parameter section '" + std::string(path) + "'");
}
}  // namespace

const Section<TeleopConfig>& teleop_section(std::string_view path) {
  return find_section(teleop_sections(), path);
}

const Section<control::Cr10Model>& model_section(std::string_view path) {
  return find_section(model_sections(), path);
}

template <class Target>
const Param<Target>& param(const Section<Target>& section, std::string_view key) {
  for (const Param<Target>& p : section.params) {
    if (p.key == key) {
      return p;
    }
  }
  throw std::logic_error("no parameter '" + std::string(key) + "' in section '" +
                         std::string(section.path) + "'");
}

template <class Target>
void read_parameters(const YamlReader& s, const Section<Target>& section, Target& target) {
  for (const Param<Target>& p : section.params) {
    if (!s.has(p.key) || p.type == ParamType::kCustom) {
      continue;  // has() marked the key as known; custom keys are the section code's
    }
    switch (p.type) {
      case ParamType::kReal:
        p.set(target, 0, s.get_double(p.key, p.range));
        break;
      case ParamType::kInteger:
        p.set(target, 0,
              static_cast<double>(s.get_int(p.key, static_cast<std::int64_t>(p.range.min),
                                            static_cast<std::int64_t>(p.range.max))));
        break;
      case ParamType::kBool:
        p.set(target, 0, s.get_bool(p.key) ? 1.0 : 0.0);
        break;
      case ParamType::kChoice: {
        const std::string value = s.get_string(p.key);
        std::size_t index = kMaxChoices;
        for (std::size_t i = 0; i < kMaxChoices; ++i) {
          if (!p.choices[i].empty() && p.choices[i] == value) {
            index = i;
          }
        }
        if (index == kMaxChoices) {
          std::string why = "'";
          why.append(value).append("' is not one of: ").append(range_text(p));
          s.fail(why, p.key);
        }
        p.set(target, 0, static_cast<double>(index));
        break;
      }
      case ParamType::kVector: {
        const YamlReader seq = s.sequence(p.key, static_cast<std::size_t>(p.size));
        for (int i = 0; i < p.size; ++i) {
          p.set(target, i, seq.at(static_cast<std::size_t>(i)).as_double(p.range));
        }
        break;
      }
      case ParamType::kCustom:
        break;
    }
  }
}

template <class Target>
void apply_defaults(const Section<Target>& section, Target& target) {
  for (const Param<Target>& p : section.params) {
    if (p.type == ParamType::kCustom) {
      continue;
    }
    for (int i = 0; i < p.size; ++i) {
      p.set(target, i, p.def[static_cast<std::size_t>(i)]);
    }
  }
}

void write_parameter_docs(std::ostream& out) {
  out << kDocsBeginMarker << "\n\n";
  out << "## cr10_teleop.yaml\n\n";
  for (const Section<TeleopConfig>& s : teleop_sections()) {
    write_section(out, s);
  }
  write_section(out, gamepad_section());
  write_section(out, dobot_section());
  write_section(out, can_section());
  out << "## The model (cr10_model.yaml)\n\n";
  for (const Section<control::Cr10Model>& s : model_sections()) {
    write_section(out, s);
  }
  out << kDocsEndMarker << "\n";
}

void write_changed_parameters(std::ostream& out, const TeleopConfig& config) {
  for (const Section<TeleopConfig>& s : teleop_sections()) {
    write_changed(out, s, config, "  ");
  }
  write_changed(out, gamepad_section(), config.gamepad, "  ");
  write_changed(out, dobot_section(), config.dobot, "  ");
  write_changed(out, can_section(), config.can, "  ");
  for (const Section<control::Cr10Model>& s : model_sections()) {
    write_changed(out, s, config.model, "  ");
  }
}

template const Param<TeleopConfig>& param(const Section<TeleopConfig>&, std::string_view);
template const Param<control::Cr10Model>& param(const Section<control::Cr10Model>&,
                                                std::string_view);
template void read_parameters(const YamlReader&, const Section<TeleopConfig>&, TeleopConfig&);
template void read_parameters(const YamlReader&, const Section<control::Cr10Model>&,
                              control::Cr10Model&);
template void apply_defaults(const Section<TeleopConfig>&, TeleopConfig&);
// The device and link structs.
template const Param<hal::GamepadMapping>& param(const Section<hal::GamepadMapping>&,
                                                 std::string_view);
template const Param<hal::DobotLinkConfig>& param(const Section<hal::DobotLinkConfig>&,
                                                  std::string_view);
template const Param<hal::canopen::CanopenConfig>& param(
    const Section<hal::canopen::CanopenConfig>&, std::string_view);
template void read_parameters(const YamlReader&, const Section<hal::GamepadMapping>&,
                              hal::GamepadMapping&);
template void read_parameters(const YamlReader&, const Section<hal::DobotLinkConfig>&,
                              hal::DobotLinkConfig&);
template void read_parameters(const YamlReader&, const Section<hal::canopen::CanopenConfig>&,
                              hal::canopen::CanopenConfig&);
template void apply_defaults(const Section<hal::GamepadMapping>&, hal::GamepadMapping&);
template void apply_defaults(const Section<hal::DobotLinkConfig>&, hal::DobotLinkConfig&);
template void apply_defaults(const Section<hal::canopen::CanopenConfig>&,
                             hal::canopen::CanopenConfig&);
template void apply_defaults(const Section<control::Cr10Model>&, control::Cr10Model&);

}  // namespace cr10::config
