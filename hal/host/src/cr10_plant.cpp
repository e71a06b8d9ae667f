#include "hal_host/cr10_plant.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "control/dynamics.hpp"
#include "hal_host/xoshiro256.hpp"

namespace cr10::hal {

namespace {

constexpr double kMaxInterpolation_s = 0.1;
constexpr long kMaxSubsteps = 10'000'000;
// Interpolation time below which the reference snaps to the target [s].
constexpr double kSnap_s = 1e-9;

control::Vec6 to_vec(const JointArray& a) noexcept {
  control::Vec6 v;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    v(static_cast<int>(i)) = a[i];
  }
  return v;
}

JointArray to_array(const control::Vec6& v) noexcept {
  JointArray a{};
  for (std::size_t i = 0; i < kJointCount; ++i) {
    a[i] = v(static_cast<int>(i));
  }
  return a;
}

bool finite(const JointArray& a) noexcept {
  return std::all_of(a.begin(), a.end(), [](double x) { return std::isfinite(x); });
}

}  // namespace

const char* Cr10PlantParams::validate() const noexcept {
  if (!std::isfinite(servo_lag_s) || !(servo_lag_s > 0.0)) {
    return "servo_lag_s must be > 0";
  }
  if (!std::isfinite(servo_variation) || servo_variation < 0.0 || servo_variation > 0.9) {
    return "servo_variation must be in [0, 0.9]";
  }
  if (!std::isfinite(q_noise_rad) || !std::isfinite(qd_noise_radps) ||
      !std::isfinite(tau_noise_nm) || q_noise_rad < 0.0 || qd_noise_radps < 0.0 ||
      tau_noise_nm < 0.0) {
    return "sensor noise levels must be finite and >= 0";
  }
  if (!qd_max_radps.allFinite() || !qdd_max_radps2.allFinite() || qd_max_radps.minCoeff() <= 0.0 ||
      qdd_max_radps2.minCoeff() <= 0.0) {
    return "drive speed and acceleration limits must be finite and > 0";
  }
  if (!std::isfinite(internal_step_s) || !(internal_step_s > 0.0) || internal_step_s > 0.01) {
    return "internal_step_s must be in (0, 0.01]";
  }
  // Semi-implicit Euler on the servo loop (natural frequency 2/lag) needs a small step.
  if (internal_step_s > 0.25 * servo_lag_s * (1.0 - servo_variation)) {
    return "internal_step_s must be <= servo_lag_s * (1 - servo_variation) / 4";
  }
  return nullptr;
}

Cr10Plant::Cr10Plant(const control::Cr10Model& model, const Cr10PlantParams& params)
    : model_(model), params_(params) {
  if (const char* why = params.validate()) {
    throw std::invalid_argument(why);
  }
  if (!model_.prepared()) {
    model_.prepare();
  }
  // The lag variation uses its own stream so that it does not shift the noise sequence.
  std::uint64_t s = params_.seed ^ 0x6C61675661726961ULL;
  for (int i = 0; i < control::kJoints; ++i) {
    const double u = static_cast<double>(splitmix64_next(s) >> 11U) * 0x1.0p-53;  // [0, 1)
    lag_s_(i) = params_.servo_lag_s * (1.0 + params_.servo_variation * (2.0 * u - 1.0));
  }
  reset(JointArray{});
}

void Cr10Plant::reset(const JointArray& q0_rad) noexcept {
  for (std::size_t i = 0; i < kJointCount; ++i) {
    q_(static_cast<int>(i)) = std::isfinite(q0_rad[i]) ? q0_rad[i] : 0.0;
  }
  qd_.setZero();
  qdd_.setZero();
  ref_ = q_;
  target_ = q_;
  ref_rate_.setZero();
  ref_remaining_s_ = 0.0;
  last_target_time_s_ = -1.0;
  time_s_ = 0.0;
  steps_ = 0;
  rng_ = Xoshiro256(params_.seed);
  tau_ = control::inverse_dynamics(model_, q_, qd_, qdd_);
  sample_noise();
}

void Cr10Plant::set_target(const JointArray& q_target_rad) noexcept {
  if (!finite(q_target_rad)) {
    return;
  }
  const double interval = last_target_time_s_ < 0.0
                              ? 0.0
                              : std::min(time_s_ - last_target_time_s_, kMaxInterpolation_s);
  last_target_time_s_ = time_s_;
  target_ = to_vec(q_target_rad);
  if (interval > 0.0) {
    ref_rate_ = (target_ - ref_) / interval;
    ref_remaining_s_ = interval;
  } else {
    ref_ = target_;
    ref_rate_.setZero();
    ref_remaining_s_ = 0.0;
  }
}

void Cr10Plant::substep(double h) noexcept {
  // The reference moves linearly over the substep; split the substep where an interpolation
  // segment ends so that each piece has a constant reference speed.
  if (ref_remaining_s_ > kSnap_s && ref_remaining_s_ < h - kSnap_s) {
    const double first = ref_remaining_s_;
    substep(first);
    substep(h - first);
    return;
  }
  const bool ramping = ref_remaining_s_ > 0.0;
  for (int i = 0; i < control::kJoints; ++i) {
    const double rd = ramping ? ref_rate_(i) : 0.0;
    servo_joint(i, ref_(i), rd, h);
  }
  if (ramping) {
    ref_ += ref_rate_ * h;
    ref_remaining_s_ -= h;
    if (ref_remaining_s_ <= kSnap_s) {
      ref_ = target_;
      ref_remaining_s_ = 0.0;
    }
  }
}

void Cr10Plant::servo_joint(int i, double r0, double rd, double h) noexcept {
  // Linear law: q'' = w²(r - q) - 2w·q', critically damped, w = 2/lag (ramp delay = lag).
  // Written as a cascade, q'' = 2w·(v_des - q') with v_des = (w/2)(r - q), so that the drive
  // limits act on the speed demand (capped by the reference speed plus the speed from which the
  // joint can still stop at the reference) and on the acceleration, without windup.
  const double w = 2.0 / lag_s_(i);
  const double a_max = params_.qdd_max_radps2(i);
  const double v_max = params_.qd_max_radps(i);
  const double q0 = q_(i);
  const double v0 = qd_(i);

  // Exact solution of the linear law over h with a reference r0 + rd·t: with
  // x = q - r + 2·rd/w the error obeys x'' = -w²x - 2w·x'.
  const double x0 = q0 - r0 + 2.0 * rd / w;
  const double xd0 = v0 - rd;
  const double e = std::exp(-w * h);
  const double c = xd0 + w * x0;
  const double x1 = (x0 + c * h) * e;
  const double xd1 = (xd0 - w * c * h) * e;
  const double q1 = r0 + rd * h + x1 - 2.0 * rd / w;
  const double v1 = xd1 + rd;
  const double a0 = -w * w * x0 - 2.0 * w * xd0;
  const double a1 = -w * w * x1 - 2.0 * w * xd1;
  auto within_cap = [&](double r, double q) {
    const double err = r - q;
    return std::abs(0.5 * w * err) <=
           std::min(v_max, std::abs(rd) + std::sqrt(2.0 * a_max * std::abs(err)));
  };
  if (std::abs(a0) <= a_max && std::abs(a1) <= a_max && std::abs(v1) <= v_max &&
      within_cap(r0, q0) && within_cap(r0 + rd * h, q1)) {
    q_(i) = q1;
    qd_(i) = v1;
    qdd_(i) = a1;
    return;
  }
  // Limited: one explicit step of the cascade with the caps.
  const double err = r0 - q0;
  const double cap = std::min(v_max, std::abs(rd) + std::sqrt(2.0 * a_max * std::abs(err)));
  const double v_des = std::clamp(0.5 * w * err, -cap, cap);
  const double a = std::clamp(2.0 * w * (v_des - v0), -a_max, a_max);
  const double v = std::clamp(v0 + a * h, -v_max, v_max);
  qdd_(i) = (v - v0) / h;
  qd_(i) = v;
  q_(i) = q0 + 0.5 * (v0 + v) * h;
}

void Cr10Plant::step(double dt_s) noexcept {
  if (!std::isfinite(dt_s) || !(dt_s > 0.0)) {
    return;
  }
  const double n_real = std::ceil(dt_s / params_.internal_step_s - 1e-9);
  const long n = std::clamp(static_cast<long>(n_real), 1L, kMaxSubsteps);
  const double h = dt_s / static_cast<double>(n);
  for (long k = 0; k < n; ++k) {
    substep(h);
  }
  time_s_ += dt_s;
  ++steps_;
  tau_ = control::inverse_dynamics(model_, q_, qd_, qdd_);
  sample_noise();
}

JointArray Cr10Plant::q_rad() const noexcept {
  return to_array(q_);
}
JointArray Cr10Plant::qd_radps() const noexcept {
  return to_array(qd_);
}
JointArray Cr10Plant::qdd_radps2() const noexcept {
  return to_array(qdd_);
}
JointArray Cr10Plant::tau_nm() const noexcept {
  return to_array(tau_);
}
JointArray Cr10Plant::target_rad() const noexcept {
  return to_array(target_);
}

RobotFeedback Cr10Plant::measured(std::int64_t time_ns) const noexcept {
  RobotFeedback fb;
  fb.q_rad = to_array(q_ + noise_q_);
  fb.qd_radps = to_array(qd_ + noise_qd_);
  fb.tau_nm = to_array(tau_ + noise_tau_);
  fb.receive_time_ns = time_ns;
  fb.sequence = steps_ + 1;
  fb.mode = RobotMode::kRunning;
  fb.fault_flags = 0;
  return fb;
}

void Cr10Plant::sample_noise() noexcept {
  for (int i = 0; i < control::kJoints; ++i) {
    noise_q_(i) = params_.q_noise_rad * rng_.gaussian_polar();
    noise_qd_(i) = params_.qd_noise_radps * rng_.gaussian_polar();
    noise_tau_(i) = params_.tau_noise_nm * rng_.gaussian_polar();
  }
}

}  // namespace cr10::hal
