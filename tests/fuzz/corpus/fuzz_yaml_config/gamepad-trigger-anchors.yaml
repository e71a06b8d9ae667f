tick: &tick {period_s: 0.01, input_timeout_s: 0.2}
joystick:
  grab: true
  gamepad:
    axis_vx: ABS_X
    axis_vy: ABS_Y
    deadzone_shape: per_axis
    button_deadman: none
    trigger_deadman: ABS_RZ
    trigger_threshold: 0.6
    hat_axes: false
    software_fuzz: true
start: {q_rad: [0, -0.5, 1.2, 0, 1.57, 0]}
