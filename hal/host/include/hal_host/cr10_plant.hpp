#pragma once
// Cr10Plant: a simulated CR10 arm for the host HAL. Joint servos track ServoJ-style position
// targets with a configurable lag under their own speed and acceleration limits; joint torques
// come from inverse dynamics of the URDF model; sensors add seeded Gaussian noise.
//
// Deterministic: the same parameters, seed and call sequence give bit-identical outputs on any
// standard library (the noise comes from the host HAL's Xoshiro256, not std::normal_distribution).
// Real-time safety: construction copies the model and may throw std::invalid_argument on bad
// parameters; every other method is allocation-free and noexcept. Not thread-safe.
#include <array>
#include <cstdint>

#include "control/cr10_model.hpp"
#include "control/types.hpp"
#include "hal/types.hpp"
#include "hal_host/xoshiro256.hpp"

namespace cr10::hal {

//! Parameters of the simulated arm.
struct Cr10PlantParams {
  //! Servo lag [s]: each joint is a critically damped second-order loop whose steady tracking
  //! delay on a ramp target equals this value (natural frequency 2/lag). > 0.
  double servo_lag_s = 0.03;
  //! Relative random variation of the lag per joint (seeded, uniform in ±variation), in [0, 0.9].
  double servo_variation = 0.0;
  double q_noise_rad = 1e-5;     //!< std. dev. of the position sensor noise [rad], >= 0
  double qd_noise_radps = 1e-4;  //!< std. dev. of the speed sensor noise [rad/s], >= 0
  double tau_noise_nm = 0.0;     //!< std. dev. of the torque sensor noise [N·m], >= 0
  //! The drive's own speed limits [rad/s], > 0 (defaults above the teleoperation limits).
  control::Vec6 qd_max_radps = control::Vec6::Constant(3.0);
  //! The drive's own acceleration limits [rad/s²], > 0.
  control::Vec6 qdd_max_radps2 = control::Vec6::Constant(10.0);
  double internal_step_s = 0.001;  //!< integration substep [s], in (0, 0.01]
  std::uint64_t seed = 1;          //!< seed of the lag variation and the sensor noise

  //! Returns nullptr when the values are in range, else a static reason.
  [[nodiscard]] const char* validate() const noexcept;
};

//! The simulated arm. Targets are interpolated linearly over the interval at which they arrive
//! (as ServoJ does with its t argument), so a stream of targets gives smooth motion and torques.
class Cr10Plant {
 public:
  //! Copies the model (it must be prepared) and parameters; starts at q = 0, at rest, t = 0.
  //! Throws std::invalid_argument if params.validate() fails. Not real-time.
  Cr10Plant(const control::Cr10Model& model, const Cr10PlantParams& params);

  //! Puts the arm at rest at q0 (target = q0), time 0, and restarts the noise sequence.
  //! A non-finite entry is replaced by 0. @param q0_rad joint positions [rad].
  void reset(const JointArray& q0_rad) noexcept;

  //! Sets the latest ServoJ target. The reference moves linearly from where it is now to the
  //! target over the time since the previous target (capped at 0.1 s; the first target after
  //! reset is a step). A target with a non-finite entry is ignored. @param q_target_rad [rad].
  void set_target(const JointArray& q_target_rad) noexcept;

  //! Advances the simulation by dt_s [s] in substeps of at most internal_step_s, then samples
  //! the sensor noise for measured(). A non-finite or non-positive dt does nothing.
  void step(double dt_s) noexcept;

  [[nodiscard]] JointArray q_rad() const noexcept;       //!< true joint positions [rad]
  [[nodiscard]] JointArray qd_radps() const noexcept;    //!< true joint speeds [rad/s]
  [[nodiscard]] JointArray qdd_radps2() const noexcept;  //!< true joint accelerations [rad/s²]
  [[nodiscard]] JointArray tau_nm() const noexcept;      //!< true joint torques [N·m]
  [[nodiscard]] JointArray target_rad() const noexcept;  //!< latest target [rad]
  [[nodiscard]] double time_s() const noexcept { return time_s_; }  //!< time since reset [s]
  [[nodiscard]] const control::Vec6& lag_s() const noexcept { return lag_s_; }  //!< per joint

  //! The sensed state: true state plus the noise sampled at the last step(); mode kRunning,
  //! no fault flags, `sequence` = number of steps since reset + 1, receive time = time_ns.
  [[nodiscard]] RobotFeedback measured(std::int64_t time_ns) const noexcept;

 private:
  void substep(double h) noexcept;
  void servo_joint(int i, double r0, double rd, double h) noexcept;
  void sample_noise() noexcept;

  control::Cr10Model model_;
  Cr10PlantParams params_;
  control::Vec6 lag_s_;
  control::Vec6 q_ = control::Vec6::Zero();
  control::Vec6 qd_ = control::Vec6::Zero();
  control::Vec6 qdd_ = control::Vec6::Zero();
  control::Vec6 tau_ = control::Vec6::Zero();
  control::Vec6 ref_ = control::Vec6::Zero();       // interpolated reference
  control::Vec6 ref_rate_ = control::Vec6::Zero();  // its speed while interpolating
  control::Vec6 target_ = control::Vec6::Zero();
  double ref_remaining_s_ = 0.0;  // interpolation time left
  double last_target_time_s_ = -1.0;
  double time_s_ = 0.0;
  std::uint64_t steps_ = 0;
  Xoshiro256 rng_{1};  // sensor noise (Marsaglia polar); reseeded by reset()
  control::Vec6 noise_q_ = control::Vec6::Zero();
  control::Vec6 noise_qd_ = control::Vec6::Zero();
  control::Vec6 noise_tau_ = control::Vec6::Zero();
};

}  // namespace cr10::hal
