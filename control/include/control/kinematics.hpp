#pragma once
// Forward kinematics and geometric Jacobians of the CR10 chain (Cr10Model::joints).
//
// All functions are real-time safe: fixed-size Eigen only, no allocation, no exceptions, no I/O.
// They are fastest on a prepared model (Cr10Model::prepare(); default_cr10_model() is prepared).
// A non-finite q gives a non-finite result; callers check finiteness where it matters.
#include "control/cr10_model.hpp"

namespace cr10::control {

//! Pose of Link6 (the flange frame) in base_link, tool offset not applied.
//! @param q_rad joint angles [rad]. @return transform base_link -> Link6, translation in m.
[[nodiscard]] Pose forward_kinematics(const Cr10Model& model, const Vec6& q_rad) noexcept;

//! Pose of the TCP in base_link: forward_kinematics(model, q) * model.tool_offset.
//! @param q_rad joint angles [rad]. @return transform base_link -> TCP, translation in m.
[[nodiscard]] Pose tcp_pose(const Cr10Model& model, const Vec6& q_rad) noexcept;

//! Geometric Jacobian of the Link6 origin in the base frame.
//! @param q_rad joint angles [rad]. @return rows vx vy vz [m/rad], wx wy wz [rad/rad];
//! twist = J · q̇ with q̇ in rad/s gives [m/s; rad/s].
[[nodiscard]] Mat6 jacobian(const Cr10Model& model, const Vec6& q_rad) noexcept;

//! Geometric Jacobian of the TCP (Link6 * tool_offset) in the base frame; rows as jacobian().
[[nodiscard]] Mat6 tcp_jacobian(const Cr10Model& model, const Vec6& q_rad) noexcept;

//! TCP pose and TCP Jacobian in one pass (cheaper than tcp_pose() + tcp_jacobian()).
//! @param q_rad joint angles [rad]; @param pose_out base_link -> TCP; @param jacobian_out as
//! tcp_jacobian().
void tcp_pose_and_jacobian(const Cr10Model& model, const Vec6& q_rad, Pose& pose_out,
                           Mat6& jacobian_out) noexcept;

//! Pose of every link frame in base_link: frames_out[i] is Link(i+1), i = 0..5.
//! @param q_rad joint angles [rad].
void link_frames(const Cr10Model& model, const Vec6& q_rad,
                 std::array<Pose, kJoints>& frames_out) noexcept;

}  // namespace cr10::control
