#pragma once
// Joint-space limiter of the tick (speed, acceleration, jerk, position with braking distance),
// the controlled stop, and the TCP workspace box.
//
// Priorities when constraints conflict: position and speed limits always hold; then the
// acceleration limit (violated only when the state handed to reset() cannot brake in time); the
// jerk limit is soft and gives way to all three. So a joint may see a jerk step when it must
// brake for a position limit or stop, but it never passes a limit.
//
// Real-time safety: everything here is allocation-free, exception-free and lock-free after
// construction.
#include <array>
#include <cstdint>

#include "control/cr10_model.hpp"
#include "control/types.hpp"

namespace cr10::control {

//! Bits of the mask returned by JointLimiter::step/step_stop and limit_to_workspace: which
//! limits shaped the command this tick.
enum LimitFlag : std::uint32_t {
  kLimitJointSpeed = 1U << 0,     //!< the q̇ vector was scaled to the joint speed limits
  kLimitAccel = 1U << 1,          //!< the change of q̇ was limited (or the limit was exceeded)
  kLimitJerk = 1U << 2,           //!< the change of q̈ was limited (or exceeded for safety)
  kLimitPosition = 1U << 3,       //!< a joint was slowed by its braking-distance envelope
  kLimitWorkspace = 1U << 4,      //!< the TCP velocity was limited at a workspace face
  kLimitInputRejected = 1U << 5,  //!< non-finite or out-of-range input; zero command used
};

//! Axis-aligned TCP workspace box in the base frame.
struct WorkspaceBox {
  Vec3 min_m = Vec3::Constant(-1.0);  //!< lower corner [m]
  Vec3 max_m = Vec3::Constant(1.0);   //!< upper corner [m]
  double margin_m = 0.02;             //!< pad: the TCP brakes to stop this far inside each face [m]

  //! Checks finiteness, min < max on every axis and 0 <= margin < half the smallest side.
  //! Returns nullptr or a static reason. Not for the tick.
  [[nodiscard]] const char* validate() const noexcept;
};

//! Stateful per-tick joint limiter. Holds the commanded joint state (q, q̇, q̈), integrates it.
class JointLimiter {
 public:
  //! Largest accepted tick period [s]; a larger or non-positive dt is rejected.
  static constexpr double kMaxDt_s = 0.1;
  //! Speed below which every joint counts as stopped [rad/s].
  static constexpr double kStoppedSpeed_radps = 1e-6;

  //! Takes a copy of the limits. Joints with a non-positive speed, acceleration or jerk limit
  //! never move. The state starts at q = 0, q̇ = 0; call reset() before use.
  explicit JointLimiter(const JointLimits& limits) noexcept;

  //! Sets the commanded state (e.g. to the measured joints on enable). q̇ is clamped to the speed
  //! limits, q̈ is zeroed. A q outside its limits is kept (no jump); that joint may then only
  //! move back inside. A non-finite entry is replaced by 0 (q̇) or left unchanged (q).
  //! @param q_cmd_rad commanded joints [rad]; @param qd_cmd_radps commanded speeds [rad/s].
  void reset(const Vec6& q_cmd_rad, const Vec6& qd_cmd_radps = Vec6::Zero()) noexcept;

  //! One tick: desired joint speed in, limited speed applied and integrated, q_cmd += q̇·dt.
  //! Transparent inside the limits: when the desired q̇ is within the speed limits and inside
  //! the braking envelopes, and reaching it this tick needs |Δq̇|/dt <= qdd_max and
  //! |Δq̇/dt - q̈_prev|/dt <= qddd_max on every joint, the output is exactly the desired q̇ and
  //! the mask is 0. Otherwise, in order: uniform scaling to the speed limits (direction kept);
  //! per joint, the braking envelope |q̇| <= -a·dt + sqrt((a·dt)² + 2·a·d) toward each position
  //! limit at distance d (hard; moving away is always allowed); the speed change, relative to the
  //! desired motion's own acceleration, scaled uniformly into the acceleration limits and eased
  //! into the target so as not to overshoot it; the change of acceleration scaled uniformly into
  //! the jerk limits (soft).
  //! A non-finite q̇ entry makes the whole desired q̇ zero (flag kLimitInputRejected); a
  //! non-finite or out-of-range dt changes nothing and returns kLimitInputRejected.
  //! @param qd_desired_radps [rad/s]; @param dt_s tick period, (0, kMaxDt_s] [s].
  //! @return LimitFlag mask (0: the desired q̇ was applied unchanged).
  [[nodiscard]] std::uint32_t step(const Vec6& qd_desired_radps, double dt_s) noexcept;

  //! Controlled stop tick: scales the commanded q̇ down along its current direction (the joint
  //! path is kept) with the path deceleration ramped by the jerk limit up to the acceleration
  //! limit and eased out near zero; never speeds up; position limits still hold (a joint that
  //! must brake harder leaves the path). @param dt_s as step(). @return LimitFlag mask.
  [[nodiscard]] std::uint32_t step_stop(double dt_s) noexcept;

  //! Commanded joint positions [rad].
  [[nodiscard]] const Vec6& q_cmd_rad() const noexcept { return q_; }
  //! Commanded joint speeds of the last tick [rad/s].
  [[nodiscard]] const Vec6& qd_cmd_radps() const noexcept { return qd_; }
  //! Commanded joint accelerations of the last tick, (q̇ - q̇_prev)/dt [rad/s²].
  [[nodiscard]] const Vec6& qdd_cmd_radps2() const noexcept { return qdd_; }
  //! True when every |q̇| < kStoppedSpeed_radps.
  [[nodiscard]] bool stopped() const noexcept;
  //! The limits in use.
  [[nodiscard]] const JointLimits& limits() const noexcept { return limits_; }

 private:
  // Admissible target, pass-through or limited move; updates the state. Returns flags.
  std::uint32_t apply(const Vec6& v_des, double dt_s, bool stopping) noexcept;
  // The limited move toward `target` (step 2 of step()); writes v_new. Returns flags.
  std::uint32_t limited(const Vec6& target, const Vec6& a_target, const Vec6& lo_hard,
                        const Vec6& hi_hard, double dt_s, bool stopping,
                        Vec6& v_new) const noexcept;
  [[nodiscard]] bool usable(int i) const noexcept { return usable_[static_cast<std::size_t>(i)]; }

  JointLimits limits_;
  std::array<bool, kJoints> usable_{};  // joint has finite, positive limits (else never moves)
  Vec6 soft_free_m_ = Vec6::Zero();     // distance beyond which the eased envelope is >= vmax
  Vec6 q_ = Vec6::Zero();
  Vec6 qd_ = Vec6::Zero();
  Vec6 qdd_ = Vec6::Zero();
  Vec6 prev_target_ = Vec6::Zero();  // last tick's admissible target, for its acceleration
  bool has_prev_target_ = false;
};

//! The TCP braking the joints can deliver along the current motion.
struct TcpBraking {
  double accel_mps2 = 1.0;  //!< TCP deceleration [m/s²]
  double jerk_mps3 = 1e3;   //!< rate at which that deceleration can be built up [m/s³]
};

//! Braking of the TCP that keeps every joint within its acceleration and jerk limits when the
//! motion brakes along its current direction: with the joint rates per unit TCP speed r_i =
//! |q̇_i| / v of the commanded motion, a = min(a_cap, min_i q̈_max,i / r_i) and j = min_i
//! q⃛_max,i / r_i. Near full reach a joint turns fast per metre and the TCP can brake far less
//! than a_cap (the CR10's J3 at 1 m: about 0.65 m/s² of the 1 m/s² asked). Without motion
//! (v < 1 mm/s or every r_i tiny) the rates are unknown: a_cap and a jerk of 20·a_cap.
//! Guards: divisions only by r_i > 1e-9 rad/m and v >= 1e-3 m/s. RT-safe.
[[nodiscard]] TcpBraking tcp_braking(const Vec6& qd_radps, double tcp_speed_mps,
                                     const JointLimits& limits, double accel_cap_mps2) noexcept;

//! Workspace box on a Cartesian velocity command, applied before IK. For each axis and face, the
//! velocity component toward the face is limited so that, braking at `braking` (deceleration a,
//! built up at jerk j) after the current tick, the TCP stops at the face's stop plane margin_m
//! inside it: v·dt + v·2a/j + v²/(2a) + a³/j² <= d, d the distance to that plane (one tick, the
//! ramp of the deceleration from +a to -a at j, the braking, and a bound on the speed overshoot
//! during the ramp; tested against a jerk-limited follower). The component back into the box is
//! never limited. A commanded TCP found beyond a stop plane (an overshoot, e.g. an IK residual) is
//! pulled back in at kWorkspacePullBack_per_s × its excess, at most kWorkspacePullBackMax_mps,
//! whatever is commanded toward that face. A non-finite p or v, an invalid box, a or j <= 0 or
//! dt outside (0, 0.1] zeroes v and returns kLimitInputRejected.
//! @param p_m commanded TCP position, base frame [m]; @param v_mps TCP velocity, modified in
//! place [m/s]; @param dt_s tick period [s]. @return LimitFlag mask (kLimitWorkspace if v was
//! changed). RT-safe.
[[nodiscard]] std::uint32_t limit_to_workspace(const Vec3& p_m, Vec3& v_mps,
                                               const WorkspaceBox& box, const TcpBraking& braking,
                                               double dt_s) noexcept;

//! Gain of the pull-back from beyond a workspace stop plane [1/s], and its speed cap [m/s].
inline constexpr double kWorkspacePullBack_per_s = 2.0;
inline constexpr double kWorkspacePullBackMax_mps = 0.02;

}  // namespace cr10::control
