tick: {period_s: 0.004, input_timeout_s: 0.1, feedback_timeout_s: 0.05}
# Dobot CR10 model: kinematic chain, link inertials, limits, tool.
#
# Chain and inertials: Dobot's URDF, Dobot-Arm/DOBOT_6Axis_ROS2_V4 @
# a1eabefdfc340bcb4bd1554d0d96df25e72f0d48, dobot_rviz/urdf/cr10_robot.urdf (MIT; copy and licence
# in data/cr10/). The same numbers are in the V3 and ROS 1 packages. 1.5708 is the file's value for
# pi/2 and is kept as written. Units: m, rad, kg, kg*m^2, s.
model:
  # Joint origins parent -> child at q = 0 (URDF <origin>); every joint turns about local z.
  joints:
    - {name: joint1, xyz_m: [0, 0, 0.1765], rpy_rad: [0, 0, 0], axis: [0, 0, 1]}
    - {name: joint2, xyz_m: [0, 0, 0], rpy_rad: [1.5708, 1.5708, 0], axis: [0, 0, 1]}
    - {name: joint3, xyz_m: [-0.607, 0, 0], rpy_rad: [0, 0, 0], axis: [0, 0, 1]}
    - {name: joint4, xyz_m: [-0.568, 0, 0.191], rpy_rad: [0, 0, -1.5708], axis: [0, 0, 1]}
    - {name: joint5, xyz_m: [0, -0.125, 0], rpy_rad: [1.5708, 0, 0], axis: [0, 0, 1]}
    - {name: joint6, xyz_m: [0, 0.1084, 0], rpy_rad: [-1.5708, 0, 0], axis: [0, 0, 1]}

  # URDF <inertial>: mass, centre of mass and inertia about the centre of mass, in the link frame.
  # CAD-exporter output; the moving links total 22.97 kg against a 38 kg datasheet weight.
  links:
    - name: Link1
      mass_kg: 4.1649
      com_m: [-1.6635E-06, -0.010819, 0.0028389]
      inertia_kgm2: {ixx: 0.020714, ixy: -1.9343E-07, ixz: 1.6036E-07,
                     iyy: 0.018824, iyz: -9.6731E-05, izz: 0.014575}
    - name: Link2
      mass_kg: 11.314
      com_m: [-0.24631, 3.5816E-07, 0.19515]
      inertia_kgm2: {ixx: 0.033616, ixy: -8.2998E-07, ixz: -0.0033352,
                     iyy: 0.30683, iyz: -6.6457E-08, izz: 0.29972}
    - name: Link3
      mass_kg: 4.89191189064363
      com_m: [-0.270855859955203, 2.5144690851208E-07, 0.0622960395387155]
      inertia_kgm2: {ixx: 0.00715720724136357, ixy: -5.62017408817872E-07,
                     ixz: -0.00257748068989916, iyy: 0.239673426443838,
                     iyz: 9.26228295895878E-08, izz: 0.238369168055991}
    - name: Link4
      mass_kg: 1.16884294495796
      com_m: [-2.53137491438456E-07, 0.00798724498566683, -0.00589074229668524]
      inertia_kgm2: {ixx: 0.00292614933092813, ixy: 8.20440076221281E-09,
                     ixz: -8.19990423351321E-09, iyy: 0.00150052997722543,
                     iyz: -5.4492521866877E-05, izz: 0.00273274943535585}
    - name: Link5
      mass_kg: 1.22303084244711
      com_m: [5.50699455951951E-07, -0.0145467578029201, -0.00454887087411437]
      inertia_kgm2: {ixx: 0.00337905462069531, ixy: 3.57819902464362E-08,
                     ixz: -7.51828060542842E-09, iyy: 0.00149255573951137,
                     iyz: 8.41917918947542E-05, izz: 0.00323300312341709}
    - name: Link6
      mass_kg: 0.205439548775225
      com_m: [1.42987471244488E-10, 2.29640694859867E-05, -0.0205297780389956]
      inertia_kgm2: {ixx: 0.000110115425573789, ixy: -8.21487875808426E-14,
                     ixz: 4.28615843947113E-14, iyy: 0.000110662465957898,
                     iyz: 3.68879932665237E-08, izz: 0.00020518429573024}

  limits:
    # v4: +-6.27 rad, joint3 +-2.861 rad (DOBOT_6Axis_ROS2_V4 since 1c7828f, 2025-07-01).
    # v3: +-3.14 rad, joint3 +-2.861, joint6 +-6.28 (DOBOT_6Axis_ROS2_V3 @ 4e10115, ROS 1 packages).
    # Or explicit: {q_min_rad: [6 values], q_max_rad: [6 values]}.
    # Which set the target controller enforces is not documented; ServoJ may accept less.
    position_limits: v4
    # Dobot publishes no joint speed, acceleration or jerk limits. These are this project's
    # conservative teleoperation choices, not robot specifications (reasons in cr10_model.cpp).
    qd_max_radps: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    qdd_max_radps2: [2.0, 2.0, 2.0, 2.0, 2.0, 2.0]
    qddd_max_radps3: [20.0, 20.0, 20.0, 20.0, 20.0, 20.0]

  # ISO 10218-1 reduced speed for collaborative operation, 250 mm/s. Our choice, not a CR10 figure.
  tcp_speed_max_mps: 0.25
  # Along -z of base_link.
  gravity_mps2: 9.81
  # Link6 (flange) -> TCP. Identity: no tool.
  tool_offset: {xyz_m: [0, 0, 0], rpy_rad: [0, 0, 0]}
