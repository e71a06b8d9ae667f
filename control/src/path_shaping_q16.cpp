#include "control/path_shaping_q16.hpp"

#include <algorithm>
#include <cmath>

#include "path_shaping_impl.hpp"

namespace cr10::control {

template class BasicPathShaper<PathArithQ16>;

namespace {
//! Largest stored magnitude validate_q16 allows (a margin under Q16.16's 32768).
constexpr double kStoreMax = 30000.0;
//! Smallest divisor validate_q16 allows [LSB of Q16.16].
constexpr double kDivisorMinLsb = 16.0 / 65536.0;
}  // namespace

const char* validate_q16(const PathParams& p) noexcept {
  if (const char* e = p.validate(); e != nullptr) {
    return e;
  }
  constexpr double L = PathArithQ16::kLengthPerMetre;
  if (!(p.jerk_max_mps3 * L <= kStoreMax)) {
    return "jerk_max_mps3: must be <= 300 m/s^3 for q16 (stored in cm/s^3)";
  }
  if (!(p.curvature_min_per_m >= 0.1)) {
    return "curvature_min_per_m: must be >= 0.1 1/m for q16 (C_min^(1/3) and its cube divide)";
  }
  if (!(p.dt_min_s >= kDivisorMinLsb)) {
    return "dt_min_s: must be >= 2^-12 s for q16 (a divisor)";
  }
  if (!(p.deadband_mps * L >= kDivisorMinLsb)) {
    return "deadband_mps: must be >= 2.5e-6 m/s for q16 (a divisor)";
  }
  // c of the braking curves at the lowest arm capability: the divisor of braking_slope.
  const double a_b = p.brake_fraction * kPathCapabilityFloor * p.accel_max_mps2 * L;
  if (!(a_b * (p.tau_v_s + a_b / (p.jerk_max_mps3 * L)) >= kDivisorMinLsb)) {
    return "accel_max_mps2: the braking reaction at the capability floor rounds to zero in q16";
  }
  const double c13_hi = std::cbrt(p.curvature_max_per_m / L);
  if (!(2.0 * p.speed_max_mps * L * c13_hi <= kStoreMax)) {
    return "speed_max_mps: 2 * speed_max * C_max^(1/3) (the plan's K bound) exceeds q16";
  }
  // K's sums: C^(1/3)*ds forgotten over tau_k at the fastest operator.
  const double v_op = p.input_limit_mps * std::sqrt(2.0) * L;
  if (!(c13_hi * v_op * (p.tau_k_s + 2.0 * p.dt_max_s) + c13_hi * p.ref_prior_m * L <= kStoreMax)) {
    return "tau_k_s: C_max^(1/3) * input speed * tau_k (the sums of K) exceeds q16";
  }
  if (!(p.ref_prior_m * L <= kStoreMax)) {
    return "ref_prior_m: exceeds q16 in cm";
  }
  return nullptr;
}

PathShaperQ16::PathShaperQ16(const PathParams& p) noexcept
    : shaper_(p), valid_(validate_q16(p) == nullptr) {}

bool PathShaperQ16::set_params(const PathParams& p) noexcept {
  if (validate_q16(p) != nullptr) {
    return false;
  }
  valid_ = shaper_.set_params(p);
  return valid_;
}

void PathShaperQ16::set_arm_capability(q16_t tangential_cmps2, q16_t normal_cmps2) noexcept {
  shaper_.set_arm_capability(q16::Fix::from_raw(tangential_cmps2),
                             q16::Fix::from_raw(normal_cmps2));
}

PathOutputQ16 PathShaperQ16::step(q16_t v_op_x_cmps, q16_t v_op_y_cmps, q16_t p_cmd_x_cm,
                                  q16_t p_cmd_y_cm, q16_t dt_s) noexcept {
  PathOutputQ16 q{};
  if (!valid_) {
    shaper_.reset();
    q.flags = kPathInputRejected | kPathIdle;
    return q;
  }
  using q16::Fix;
  const BasicPathOutput<PathArithQ16> o =
      shaper_.step(Fix::from_raw(v_op_x_cmps), Fix::from_raw(v_op_y_cmps),
                   Fix::from_raw(p_cmd_x_cm), Fix::from_raw(p_cmd_y_cm), Fix::from_raw(dt_s));
  q.vx_cmps = o.vx_mps.raw();
  q.vy_cmps = o.vy_mps.raw();
  q.ref_x_cm = o.ref_x_m.raw();
  q.ref_y_cm = o.ref_y_m.raw();
  q.op_x_cm = o.op_x_m.raw();
  q.op_y_cm = o.op_y_m.raw();
  q.sigma_cm = o.sigma_m.raw();
  q.s_op_cm = o.s_op_m.raw();
  q.lag_cm = o.lag_m.raw();
  q.lag_s = o.lag_s.raw();
  q.curvature_per_cm = o.curvature_per_m.raw();
  q.speed_cmps = o.speed_mps.raw();
  constexpr std::int64_t kMax = 0x7FFFFFFF;
  q.accel_cmps2 = static_cast<q16_t>(std::clamp(o.accel_mps2.raw(), -kMax, kMax));
  q.gain_k = o.gain_k.raw();
  q.flags = o.flags;
  return q;
}

}  // namespace cr10::control
