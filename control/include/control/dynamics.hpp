#pragma once
// Rigid-body dynamics of the CR10 from the URDF inertials (Cr10Model::links), no friction, no
// payload. Gravity acts along -z of base_link with magnitude Cr10Model::gravity_mps2.
//
// All functions are real-time safe: fixed-size Eigen only, no allocation, no exceptions, no I/O.
// A non-finite input gives a non-finite result; callers check finiteness where it matters.
#include "control/cr10_model.hpp"

namespace cr10::control {

//! Joint torques for the given motion (recursive Newton–Euler).
//! @param q joint angles [rad]; @param qd joint speeds [rad/s]; @param qdd joint accelerations
//! [rad/s²]. @return τ [N·m] such that M(q)·qdd + C(q,qd)·qd + g(q) = τ.
[[nodiscard]] Vec6 inverse_dynamics(const Cr10Model& model, const Vec6& q, const Vec6& qd,
                                    const Vec6& qdd) noexcept;

//! Static holding torques g(q) = inverse_dynamics(q, 0, 0) [N·m]. @param q joint angles [rad].
[[nodiscard]] Vec6 gravity_torques(const Cr10Model& model, const Vec6& q) noexcept;

//! Joint-space mass matrix M(q) [kg·m²], symmetric positive definite. @param q [rad].
[[nodiscard]] Mat6 mass_matrix(const Cr10Model& model, const Vec6& q) noexcept;

//! Kinetic energy of the moving links Link1..Link6 [J]. @param q [rad]; @param qd [rad/s].
[[nodiscard]] double kinetic_energy(const Cr10Model& model, const Vec6& q, const Vec6& qd) noexcept;

//! Gravitational potential energy Σ m·g·z_com of Link1..Link6, zero at z = 0 of base_link [J].
//! @param q joint angles [rad].
[[nodiscard]] double potential_energy(const Cr10Model& model, const Vec6& q) noexcept;

}  // namespace cr10::control
