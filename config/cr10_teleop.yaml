# cr10-teleop configuration. Every key is optional; the values written here are the defaults,
# except where a comment says "default:". Every key's type, default, range, unit and meaning:
# docs/configuration.md (generated from the parameter tables the loader uses).
# Unknown keys, wrong types and out-of-range values are errors that name the key path.
# Units: SI (m, s, rad); joystick commands are unitless in [-1, 1].

# The CR10 model (chain, inertials, limits): a file holding a `model:` section, relative to this
# file. Joint speed/acceleration/jerk limits there are conservative teleoperation choices.
model_file: cr10_model.yaml

tick:
  period_s: 0.008            # tick period [s], 1..50 ms; 8 ms = the CR10 feedback period
  input_timeout_s: 0.1       # joystick sample older than this -> FAULT [s] (evdev heartbeat 50 ms)
  feedback_timeout_s: 0.05   # robot feedback older than this -> FAULT [s] (6 feedback periods)

shaping:
  mode: humanized            # direct (traditional) | paper (as published) | humanized | path
  arithmetic: float          # float (double) | q16: the shapers in Q16.16 (every mode)
  alpha: 0.15                # EMA factor of the acceleration, per sample (only if accel_tau_s 0)
  accel_tau_s: 0.04          # curvature estimator: critically damped low-pass, per section [s]
  deadband: 0.02             # |V| below this: zero output, state reset [units/s]
  curvature_min: 0.05        # clamp of the curvature estimate [1/unit]
  curvature_max: 1000.0
  curvature_ref: 2.27        # C_ref: curvature where the gain is 1 [1/unit] (adaptive: start)
  curvature_ref_adaptive: true  # C_ref follows the stroke so the mean gain stays 1 (humanized)
  tau_ref_s: 4.0             # forgetting time constant of the adaptive C_ref [s]
  ref_prior_path_units: 1.0  # path the configured curvature_ref is worth at a stroke start [units]
  gain_min: 0.25             # clamp of the gain |V_out|/|V|
  gain_max: 2.5
  gain_rate_max: 25.0        # max |dg/dt| [1/s]; never delays a stop
  gain_accel_max: 0.0        # max |d2g/dt2| [1/s^2]; 0: off
  speed_max: 2.0             # output speed cap in joystick units [units/s]
  tau_k_s: 1.0               # time constant of the operator speed level [s]; 0: instantaneous
  dt_min_s: 0.0005           # dt guard [s]
  dt_max_s: 0.05
  input_limit: 1.5           # |vx|, |vy| beyond this: rejected, FAULT

path:                        # mode path: the power law along the operator's own path (DESIGN 3b)
  lag_max_m: 0.075           # reference at most this far behind the operator along the path [m]
  lag_max_s: 0.47            # ... and at most this much operator-motion time behind [s]
  window_m: 0.01             # arc-length window of the path curvature [m]
  smoothing_s: 0.08          # tremor smoothing of the path, half-width in operator time [s]
  accel_max_mps2: 3.0        # tangential acceleration of the reference [m/s^2]
  jerk_max_mps3: 60.0        # tangential jerk of the reference [m/s^3]
  k_pos_per_s: 10.0          # position feedback to the reference point [1/s]
  feedback_max_mps: 0.05     # cap of that feedback [m/s]
  tau_k_s: 2.0               # forgetting time of the law's gain K, operator-motion time [s]

task:
  k_v_mps: 0.2               # TCP speed per joystick unit [m/s]: full stick = 0.2 m/s
  speed_max_mps: 0.25        # TCP speed cap [m/s] (collaborative reduced speed, <= model cap)
  tcp_accel_max_mps2: 1.0    # TCP braking at the workspace box faces [m/s^2]
  hold_k_pos_per_s: 5.0      # P gain holding z at its value when the motion started [1/s]
  hold_k_rot_per_s: 5.0      # P gain holding the tool orientation [1/s]
  hold_max_correction_mps: 0.05
  hold_max_correction_radps: 0.25

ik:
  lambda_min: 0.001          # DLS damping far from singularities
  lambda_max: 0.05           # DLS damping at a singularity
  sigma_threshold: 0.05      # smallest singular value below which the damping rises

workspace:                   # axis-aligned box for the TCP in base_link [m]
  min_m: [-1.1, -1.1, 0.05]
  max_m: [1.1, 1.1, 1.4]
  margin_m: 0.02             # the TCP brakes to stop this far inside each face

safety:
  tracking_error_max_rad: 0.2      # |q_measured - q_commanded| beyond this -> FAULT [rad]
  feedback_range_margin_rad: 0.02  # measured q may exceed the limits by this [rad]

start:                       # start pose of the simulated CR10 (flange at 0.60, -0.19, 0.45 m,
  q_rad: [0.0, 0.0785, -2.0532, 0.4039, 1.5708, 0.0]   # tool pointing down)

sim:                         # the simulated CR10 (--link sim)
  servo_lag_s: 0.03          # servo tracking lag [s]
  servo_variation: 0.05      # relative per-joint lag variation, seeded
  q_noise_rad: 0.00002       # position sensor noise, 1 sigma [rad]
  qd_noise_radps: 0.0002     # speed sensor noise, 1 sigma [rad/s]
  tau_noise_nm: 0.0          # torque sensor noise, 1 sigma [N m]

joystick:
  grab: false                # exclusive access to the gamepad (EVIOCGRAB)
  gamepad:                   # evdev / evemu mapping (docs/gamepad.md)
    axis_vx: ABS_X
    axis_vy: ABS_Y
    invert_vx: false
    invert_vy: true          # evdev ABS_Y grows downward: stick up = +y
    deadzone: 0.1
    deadzone_shape: radial
    button_deadman: BTN_TR   # hold to move; release = controlled stop
    button_mode_cycle: BTN_SELECT
    button_stop: BTN_EAST    # controlled stop, then FAULT (re-arm: release and press the deadman)
