#include "control/cr10_model.hpp"

#include <cmath>

namespace cr10::control {
namespace {

// Teleoperation defaults. Dobot publishes no joint speed, acceleration or jerk limits (the URDF
// velocity/effort attributes are 0 or placeholders), so these are our own conservative choices:
// - 1.0 rad/s: at the 0.25 m/s TCP cap a positioning joint (1-3) needs more than 1 rad/s only
//   when the TCP is within 0.25 m of its axis, and with the tool orientation held the wrist moves
//   about as fast as joints 2-3, so the TCP cap, not these limits, binds in normal use; it is
//   about half of what comparable 10 kg collaborative arms allow, so the real drives never
//   saturate first.
// - 2.0 rad/s²: reaches full speed in 0.5 s and stops from it within 0.25 rad, short enough to
//   keep position-limit margins small and soft enough for smooth torques.
// - 20 rad/s³: the acceleration ramps in 0.1 s, above the 8 ms feedback period by an order of
//   magnitude, removing steps in the torque demand without a noticeable lag.
constexpr double kQdMaxRadps = 1.0;
constexpr double kQddMaxRadps2 = 2.0;
constexpr double kQdddMaxRadps3 = 20.0;

JointOrigin origin(double x, double y, double z, double roll, double pitch, double yaw) {
  return JointOrigin{Vec3(x, y, z), Vec3(roll, pitch, yaw)};
}

LinkInertial inertial(double mass, double cx, double cy, double cz, double ixx, double ixy,
                      double ixz, double iyy, double iyz, double izz) {
  LinkInertial l;
  l.mass_kg = mass;
  l.com_m = Vec3(cx, cy, cz);
  l.inertia_kgm2 << ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz;
  return l;
}

bool same(const JointOrigin& a, const JointOrigin& b) noexcept {
  return a.xyz_m == b.xyz_m && a.rpy_rad == b.rpy_rad;
}

}  // namespace

Mat3 rpy_to_rotation(const Vec3& rpy_rad) noexcept {
  const double cr = std::cos(rpy_rad.x());
  const double sr = std::sin(rpy_rad.x());
  const double cp = std::cos(rpy_rad.y());
  const double sp = std::sin(rpy_rad.y());
  const double cy = std::cos(rpy_rad.z());
  const double sy = std::sin(rpy_rad.z());
  Mat3 r;
  r << cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,  //
      sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,   //
      -sp, cp * sr, cp * cr;
  return r;
}

void Cr10Model::prepare() noexcept {
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    cache.source[k] = joints[k];
    cache.rotation[k] = rpy_to_rotation(joints[k].rpy_rad);
  }
  cache.valid = true;
}

bool Cr10Model::prepared() const noexcept {
  if (!cache.valid) {
    return false;
  }
  for (std::size_t k = 0; k < joints.size(); ++k) {
    if (!same(cache.source[k], joints[k])) {
      return false;
    }
  }
  return true;
}

JointLimits cr10_position_limits(LimitVariant variant) noexcept {
  // Position limits: Dobot's CR10 URDF/xacro files (cr10-model reference, section 3).
  //   widened: Dobot-Arm/DOBOT_6Axis_ROS2_V4 since 1c7828f (2025-07-01), checked at a1eabef.
  //   original: Dobot-Arm/DOBOT_6Axis_ROS2_V3 @ 4e10115, ROS 1 packages TCP-IP-ROS-6AXis, CR_ROS.
  JointLimits l;
  if (variant == LimitVariant::kOriginalV3) {
    l.q_max_rad << 3.14, 3.14, 2.861, 3.14, 3.14, 6.28;
  } else {
    l.q_max_rad << 6.27, 6.27, 2.861, 6.27, 6.27, 6.27;
  }
  l.q_min_rad = -l.q_max_rad;
  l.qd_max_radps.setConstant(kQdMaxRadps);
  l.qdd_max_radps2.setConstant(kQddMaxRadps2);
  l.qddd_max_radps3.setConstant(kQdddMaxRadps3);
  return l;
}

Cr10Model default_cr10_model() noexcept {
  // Chain and inertials: Dobot-Arm/DOBOT_6Axis_ROS2_V4 @ a1eabefdfc340bcb4bd1554d0d96df25e72f0d48,
  // dobot_rviz/urdf/cr10_robot.urdf (MIT). 1.5708 is written for pi/2 in the file and kept.
  Cr10Model m;
  m.joints = {
      origin(0, 0, 0.1765, 0, 0, 0),            // joint1 base_link -> Link1
      origin(0, 0, 0, 1.5708, 1.5708, 0),       // joint2 Link1 -> Link2
      origin(-0.607, 0, 0, 0, 0, 0),            // joint3 Link2 -> Link3
      origin(-0.568, 0, 0.191, 0, 0, -1.5708),  // joint4 Link3 -> Link4
      origin(0, -0.125, 0, 1.5708, 0, 0),       // joint5 Link4 -> Link5
      origin(0, 0.1084, 0, -1.5708, 0, 0),      // joint6 Link5 -> Link6
  };
  m.links = {
      inertial(4.1649, -1.6635E-06, -0.010819, 0.0028389,  // Link1
               0.020714, -1.9343E-07, 1.6036E-07, 0.018824, -9.6731E-05, 0.014575),
      inertial(11.314, -0.24631, 3.5816E-07, 0.19515,  // Link2
               0.033616, -8.2998E-07, -0.0033352, 0.30683, -6.6457E-08, 0.29972),
      inertial(4.89191189064363, -0.270855859955203, 2.5144690851208E-07,
               0.0622960395387155,  // Link3
               0.00715720724136357, -5.62017408817872E-07, -0.00257748068989916, 0.239673426443838,
               9.26228295895878E-08, 0.238369168055991),
      inertial(1.16884294495796, -2.53137491438456E-07, 0.00798724498566683,
               -0.00589074229668524,  // Link4
               0.00292614933092813, 8.20440076221281E-09, -8.19990423351321E-09,
               0.00150052997722543, -5.4492521866877E-05, 0.00273274943535585),
      inertial(1.22303084244711, 5.50699455951951E-07, -0.0145467578029201,
               -0.00454887087411437,  // Link5
               0.00337905462069531, 3.57819902464362E-08, -7.51828060542842E-09,
               0.00149255573951137, 8.41917918947542E-05, 0.00323300312341709),
      inertial(0.205439548775225, 1.42987471244488E-10, 2.29640694859867E-05,
               -0.0205297780389956,  // Link6
               0.000110115425573789, -8.21487875808426E-14, 4.28615843947113E-14,
               0.000110662465957898, 3.68879932665237E-08, 0.00020518429573024),
  };
  m.limits = cr10_position_limits(LimitVariant::kWidenedV4);
  m.tool_offset = Pose::Identity();
  m.gravity_mps2 = 9.81;
  // ISO 10218-1 reduced speed for collaborative operation: 250 mm/s.
  m.tcp_speed_max_mps = 0.25;
  m.prepare();
  return m;
}

}  // namespace cr10::control
