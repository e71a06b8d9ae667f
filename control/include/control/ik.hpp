#pragma once
// Differential inverse kinematics: damped least squares with singularity-adaptive damping, and the
// planar task twist of the teleoperation tick.
//
// Twists are 6-vectors in the base frame, linear part first: [vx, vy, vz (m/s); wx, wy, wz
// (rad/s)], the same row order as the geometric Jacobian of kinematics.hpp. Real-time safety: every
// function here is allocation-free, exception-free and lock-free, unless its comment says
// otherwise.
#include "control/types.hpp"

namespace cr10::control {

//! Damping schedule of the adaptive DLS. lambda has the unit of a singular value of J (m/rad for
//! the linear rows, 1 for the angular rows; mixed, as J is).
struct DlsParams {
  double lambda_min = 1e-3;       //!< damping far from singularities (>= 0)
  double lambda_max = 0.05;       //!< damping at an exact singularity (>= lambda_min, > 0)
  double sigma_threshold = 0.05;  //!< sigma_min below which the damping starts to rise (> 0)

  //! Checks the ranges above. Returns nullptr when valid, else a static reason string.
  //! Not for the tick (call at configuration).
  [[nodiscard]] const char* validate() const noexcept;
};

//! Result of one adaptive DLS solve.
struct DlsResult {
  Vec6 qd = Vec6::Zero();           //!< joint speeds [rad/s]; zero when !ok
  double lambda = 0.0;              //!< damping used
  double manipulability = 0.0;      //!< |det J| = sqrt(det(J J^T))
  double sigma_min_estimate = 0.0;  //!< estimate of the smallest singular value of J (>= true)
  bool ok = false;                  //!< false: non-finite input or invalid parameters
};

//! Fixed-damping DLS: qd = J^T (J J^T + lambda^2 I)^-1 twist, solved with an LDLT of the 6x6
//! damped matrix. J: geometric Jacobian (base frame, linear rows first); twist [m/s; rad/s];
//! lambda >= 0 (a negative value is used by magnitude). Returns joint speeds [rad/s]; returns
//! zero if any input is non-finite or the system cannot be solved (lambda = 0 at a singularity).
//! RT-safe.
[[nodiscard]] Vec6 dls_solve(const Mat6& J, const Vec6& twist, double lambda) noexcept;

//! Adaptive DLS solver of the tick, with state: the singular direction of the last solve, which
//! warm-starts the sigma_min estimate of the next one. Per solve: one L D L^T factorization of
//! J J^T + lambda_min^2 I (no SVD), two inverse iterations on it from the previous direction for
//! sigma_min, and the solve on the same factor; only when lambda rises above lambda_min (near a
//! singularity) a second factorization with lambda^2. The damping is
//!   lambda^2 = lambda_min^2 + (lambda_max^2 - lambda_min^2) * (1 - (s/s_th)^2)^2   for s < s_th,
//!   lambda   = lambda_min                                                       otherwise,
//! C1-continuous in s and bounded in [lambda_min, lambda_max]. The estimate s is a Rayleigh
//! quotient, so never below the true sigma_min. A damping below 1e-6 is applied as 1e-6 (so
//! that an exactly singular J still factors). RT-safe: no allocation, no exception.
class DlsSolver {
 public:
  //! One solve: qd = J^T (J J^T + lambda^2 I)^-1 twist. J: geometric Jacobian (base frame,
  //! linear rows first); twist [m/s; rad/s]. Returns ok = false and qd = 0 for non-finite input
  //! or invalid parameters (the warm start is then kept).
  [[nodiscard]] DlsResult solve(const Mat6& J, const Vec6& twist, const DlsParams& params) noexcept;
  //! Forgets the warm start: the next solve estimates sigma_min from cold (more iterations).
  //! Call when the commanded joints jump (re-enable from a measured state).
  void reset() noexcept;

 private:
  Vec6 direction_ = Vec6::Zero();  // unit vector: last estimate of the least responsive twist
  bool warm_ = false;
};

//! Stateless adaptive DLS: a fresh DlsSolver per call, so the sigma_min estimate starts cold
//! (inverse iteration from two fixed vectors, five steps each). Same result contract as
//! DlsSolver::solve. RT-safe.
[[nodiscard]] DlsResult dls_adaptive(const Mat6& J, const Vec6& twist,
                                     const DlsParams& params) noexcept;

//! The damping lambda(sigma_min) of dls_adaptive, exposed for tests and status displays.
//! Returns lambda_min for a non-finite sigma. RT-safe.
[[nodiscard]] double dls_lambda(double sigma_min, const DlsParams& params) noexcept;

//! Same result as dls_solve, computed as sum_i sigma_i/(sigma_i^2 + lambda^2) v_i u_i^T twist
//! with Eigen::JacobiSVD. For tests and benchmarks only: not meant for the tick.
[[nodiscard]] Vec6 dls_solve_svd(const Mat6& J, const Vec6& twist, double lambda) noexcept;

//! Gains and caps of the hold terms of the planar task.
struct PlanarTaskParams {
  double k_pos_per_s = 5.0;            //!< P gain on the z error [1/s]
  double k_rot_per_s = 5.0;            //!< P gain on the orientation error [1/s]
  double max_correction_mps = 0.05;    //!< cap of the z correction speed [m/s]
  double max_correction_radps = 0.25;  //!< cap of the norm of the orientation correction [rad/s]

  //! Checks that all four values are finite and >= 0. Returns nullptr or a static reason.
  [[nodiscard]] const char* validate() const noexcept;
};

//! Planar task twist of the tick (DESIGN.md section 2, step 4): base-frame twist
//! (vx, vy, vz_hold; w_hold), where vz_hold = k_pos (z_hold - z_commanded) capped at
//! max_correction_mps and w_hold = k_rot * log(R_hold R_commanded^T) (axis-angle, base frame)
//! capped in norm at max_correction_radps. `commanded`: the commanded TCP pose; `hold`: the
//! commanded pose when the motion started; vx_mps, vy_mps: the task velocity [m/s].
//! Returns zero if any input is non-finite. RT-safe.
[[nodiscard]] Vec6 planar_task_twist(const Pose& commanded, const Pose& hold, double vx_mps,
                                     double vy_mps, const PlanarTaskParams& params) noexcept;

}  // namespace cr10::control
