#pragma once
// The Dobot CR10 model: kinematic chain, link inertials, joint limits, tool offset.
//
// Numbers come from Dobot's URDF (Dobot-Arm/DOBOT_6Axis_ROS2_V4 @
// a1eabefdfc340bcb4bd1554d0d96df25e72f0d48, dobot_rviz/urdf/cr10_robot.urdf, MIT licence; a copy
// is in data/cr10/). Joint speed, acceleration and jerk limits are not published by Dobot; the
// defaults here are this project's conservative teleoperation choices (see cr10_model.cpp).
#include <array>

#include "control/types.hpp"

namespace cr10::control {

//! Constant transform parent -> child of one revolute joint at q = 0 (URDF <origin>).
//! The joint axis is the local z axis of the child frame.
struct JointOrigin {
  Vec3 xyz_m = Vec3::Zero();    //!< translation in the parent frame [m]
  Vec3 rpy_rad = Vec3::Zero();  //!< fixed-axis roll-pitch-yaw, R = Rz(y)·Ry(p)·Rx(r) [rad]
};

//! Rigid-body inertial of one link, expressed in the link frame.
struct LinkInertial {
  double mass_kg = 0.0;              //!< mass [kg]
  Vec3 com_m = Vec3::Zero();         //!< centre of mass in the link frame [m]
  Mat3 inertia_kgm2 = Mat3::Zero();  //!< inertia tensor about the COM, link axes [kg·m²]
};

//! Per-joint limits; every vector has one entry per joint (joint1..joint6).
struct JointLimits {
  Vec6 q_min_rad = Vec6::Zero();        //!< lower position limit [rad]
  Vec6 q_max_rad = Vec6::Zero();        //!< upper position limit [rad]
  Vec6 qd_max_radps = Vec6::Zero();     //!< teleoperation speed limit, symmetric [rad/s]
  Vec6 qdd_max_radps2 = Vec6::Zero();   //!< teleoperation acceleration limit, symmetric [rad/s²]
  Vec6 qddd_max_radps3 = Vec6::Zero();  //!< teleoperation jerk limit, symmetric [rad/s³]
};

//! Constant rotations derived from Cr10Model::joints by Cr10Model::prepare().
//! The kinematics use them only while `source` still equals the model's joints, so editing the
//! joints without calling prepare() stays correct (just slower).
struct JointOriginCache {
  std::array<JointOrigin, kJoints> source{};  //!< the joint origins the rotations were built from
  std::array<Mat3, kJoints> rotation{};       //!< rotation parent -> child at q = 0
  bool valid = false;                         //!< false until prepare() ran
};

//! The complete arm model used by kinematics, dynamics, IK, limits and the simulated plant.
struct Cr10Model {
  std::array<JointOrigin, kJoints> joints{};  //!< base_link->Link1 ... Link5->Link6
  std::array<LinkInertial, kJoints> links{};  //!< Link1..Link6 (base_link is fixed, not needed)
  JointLimits limits{};                       //!< position and teleoperation limits
  Pose tool_offset = Pose::Identity();        //!< Link6 -> TCP
  double gravity_mps2 = 9.81;                 //!< gravity magnitude along -z of base_link [m/s²]
  double tcp_speed_max_mps = 0.25;            //!< TCP speed cap (ISO 10218-1 reduced speed) [m/s]
  JointOriginCache cache{};                   //!< derived by prepare(); do not edit

  //! Rebuilds `cache` from `joints`. Call after editing `joints`. No allocation; not per tick.
  void prepare() noexcept;
  //! True if `cache` matches `joints` (the fast kinematic path is used). Real-time safe.
  [[nodiscard]] bool prepared() const noexcept;
};

//! Which published set of position limits to use (cr10-model reference, section 3).
enum class LimitVariant {
  kWidenedV4,   //!< ROS 2 V4 package since 2025-07-01: ±6.27 rad, joint3 ±2.861 rad
  kOriginalV3,  //!< V3 and ROS 1 packages: ±3.14 rad, joint3 ±2.861 rad, joint6 ±6.28 rad
};

//! Rotation matrix of a URDF fixed-axis roll-pitch-yaw triple, R = Rz(y)·Ry(p)·Rx(r) [rad].
[[nodiscard]] Mat3 rpy_to_rotation(const Vec3& rpy_rad) noexcept;

//! Joint limits of the given variant: q_min/q_max from Dobot's files, speed/acceleration/jerk
//! from the project defaults (1.0 rad/s, 2.0 rad/s², 20 rad/s³ on every joint).
[[nodiscard]] JointLimits cr10_position_limits(LimitVariant variant) noexcept;

//! The CR10 with the URDF chain and inertials, widened V4 position limits, identity tool,
//! g = 9.81 m/s², TCP cap 0.25 m/s; already prepared.
[[nodiscard]] Cr10Model default_cr10_model() noexcept;

}  // namespace cr10::control
