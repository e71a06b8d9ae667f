#include "control/limits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cr10::control {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Largest speed toward a limit at distance d [rad] from which a joint moving at that speed for
// one more tick of dt and then braking at a can still stop at the limit:
// v·dt + v²/(2a) <= d. This envelope is recursively feasible: a joint on it at one tick can
// brake by a·dt and be on or under it at the next tick.
double braking_speed(double d, double a, double dt) noexcept {
  if (!(d > 0.0) || !(a > 0.0)) {
    return 0.0;
  }
  const double ad = a * dt;
  return -ad + std::sqrt(ad * ad + 2.0 * a * d);
}

// Speed toward a limit at distance d [rad] from which a jerk-limited stop (deceleration ramped
// at j up to a, then eased out as a = sqrt(2·j·v)) ends at the limit. Used as the soft target of
// the approach; it lies under braking_speed() for the same d (up to the one-tick term, which the
// hard envelope covers).
double eased_braking_speed(double d, double a, double j) noexcept {
  if (!(d > 0.0) || !(a > 0.0) || !(j > 0.0)) {
    return 0.0;
  }
  const double v_star = a * a / (2.0 * j);  // speed lost while the deceleration eases out
  const double root = std::sqrt(2.0 * j);
  const double d_star = (2.0 / 3.0) * v_star * std::sqrt(v_star) / root;
  if (d <= d_star) {
    return std::cbrt(std::pow(1.5 * d * root, 2.0));
  }
  return std::sqrt(v_star * v_star + 2.0 * a * (d - d_star));
}

bool joint_usable(const JointLimits& l, int i) noexcept {
  return l.qd_max_radps(i) > 0.0 && l.qdd_max_radps2(i) > 0.0 && l.qddd_max_radps3(i) > 0.0 &&
         std::isfinite(l.qd_max_radps(i)) && std::isfinite(l.qdd_max_radps2(i)) &&
         std::isfinite(l.qddd_max_radps3(i)) && std::isfinite(l.q_min_rad(i)) &&
         std::isfinite(l.q_max_rad(i)) && l.q_min_rad(i) <= l.q_max_rad(i);
}

bool dt_ok(double dt_s) noexcept {
  return std::isfinite(dt_s) && dt_s > 0.0 && dt_s <= JointLimiter::kMaxDt_s;
}

}  // namespace

JointLimiter::JointLimiter(const JointLimits& limits) noexcept : limits_(limits) {}

void JointLimiter::reset(const Vec6& q_cmd_rad, const Vec6& qd_cmd_radps) noexcept {
  for (int i = 0; i < kJoints; ++i) {
    if (std::isfinite(q_cmd_rad(i))) {
      q_(i) = q_cmd_rad(i);
    }
    const double vmax = joint_usable(limits_, i) ? limits_.qd_max_radps(i) : 0.0;
    const double v = std::isfinite(qd_cmd_radps(i)) ? qd_cmd_radps(i) : 0.0;
    qd_(i) = std::clamp(v, -vmax, vmax);
  }
  qdd_.setZero();
}

bool JointLimiter::stopped() const noexcept {
  return qd_.cwiseAbs().maxCoeff() < kStoppedSpeed_radps;
}

std::uint32_t JointLimiter::step(const Vec6& qd_desired_radps, double dt_s) noexcept {
  if (!dt_ok(dt_s)) {
    return kLimitInputRejected;
  }
  std::uint32_t flags = 0;
  Vec6 v = qd_desired_radps;
  if (!v.allFinite()) {
    v.setZero();
    flags |= kLimitInputRejected;
  }
  // Uniform scaling to the speed limits keeps the direction of the joint motion.
  double scale = 1.0;
  for (int i = 0; i < kJoints; ++i) {
    const double vmax = joint_usable(limits_, i) ? limits_.qd_max_radps(i) : 0.0;
    const double m = std::abs(v(i));
    if (m > vmax) {
      scale = std::min(scale, vmax / m);
    }
  }
  if (scale < 1.0) {
    v *= scale;
    flags |= kLimitJointSpeed;
  }
  return flags | apply(v, dt_s, false);
}

std::uint32_t JointLimiter::step_stop(double dt_s) noexcept {
  if (!dt_ok(dt_s)) {
    return kLimitInputRejected;
  }
  return apply(Vec6::Zero(), dt_s, true);
}

std::uint32_t JointLimiter::apply(const Vec6& v_des, double dt_s, bool stopping) noexcept {
  std::uint32_t flags = 0;
  const JointLimits& l = limits_;

  // 1. Per-joint targets inside the speed limit and the braking envelope. The target uses a
  //    "soft" envelope that reserves the distance covered while the deceleration ramps up at the
  //    jerk limit, so that the approach to a limit is normally jerk-limited; the hard envelope
  //    (without that reserve) is enforced at the end whatever the jerk.
  Vec6 target;
  Vec6 lo_hard;
  Vec6 hi_hard;
  for (int i = 0; i < kJoints; ++i) {
    if (!joint_usable(l, i)) {
      target(i) = lo_hard(i) = hi_hard(i) = 0.0;
      continue;
    }
    const double vmax = l.qd_max_radps(i);
    const double a = l.qdd_max_radps2(i);
    const double ramp_s = a / l.qddd_max_radps3(i);
    const double d_up = l.q_max_rad(i) - q_(i);
    const double d_lo = q_(i) - l.q_min_rad(i);
    hi_hard(i) = std::min(vmax, braking_speed(d_up, a, dt_s));
    lo_hard(i) = -std::min(vmax, braking_speed(d_lo, a, dt_s));
    const double reserve = std::abs(qd_(i)) * ramp_s;
    const double jerk = l.qddd_max_radps3(i);
    const double hi_soft = std::min(hi_hard(i), eased_braking_speed(d_up - reserve, a, jerk));
    const double lo_soft = std::max(lo_hard(i), -eased_braking_speed(d_lo - reserve, a, jerk));
    target(i) = std::clamp(v_des(i), lo_soft, hi_soft);
    if (target(i) != v_des(i)) {
      flags |= kLimitPosition;
    }
  }

  // 2. Acceleration toward the target: a_want = c·(target - q̇), one scalar c for all joints so
  //    that the change of q̇ keeps its direction. c is capped by the acceleration limits
  //    (A = min a_i/|Δ_i|) and by the jerk-limited easing into the target
  //    (a <= sqrt(2·j·|Δ|) per joint, i.e. c <= sqrt(2·J), J = min j_i/|Δ_i|).
  const Vec6 delta = target - qd_;
  double acc_path = kInf;
  double jerk_path = kInf;
  for (int i = 0; i < kJoints; ++i) {
    const double m = std::abs(delta(i));
    if (m > 0.0 && joint_usable(l, i)) {
      acc_path = std::min(acc_path, l.qdd_max_radps2(i) / m);
      jerk_path = std::min(jerk_path, l.qddd_max_radps3(i) / m);
    }
  }
  const double c_tick = 1.0 / dt_s;
  // Discrete form of the easing: ramping a down to zero at the jerk limit over whole ticks
  // covers up to a²/(2j) + a·dt of speed change, so a <= -j·dt + sqrt((j·dt)² + 2·j·|Δ|).
  const double jdt = jerk_path * dt_s;
  const double c_ease = -jdt + std::sqrt(jdt * jdt + 2.0 * jerk_path);
  const double c = std::min({c_tick, acc_path, c_ease});
  if (acc_path < c_tick) {
    flags |= kLimitAccel;
  }
  if (c_ease < std::min(c_tick, acc_path)) {
    flags |= kLimitJerk;
  }

  Vec6 v_new;
  for (int i = 0; i < kJoints; ++i) {
    if (!joint_usable(l, i)) {
      v_new(i) = 0.0;
      continue;
    }
    const double a_max = l.qdd_max_radps2(i);
    const double a_prev = qdd_(i);
    const double a_want = c * delta(i);
    // Jerk box (soft). The rate is path-scaled, J·|Δ_i|, so that all joints ramp in proportion
    // (the path is kept on starts and stops). Lowering |a| may go faster when the joint carries
    // more acceleration than its share (a joint whose target stopped moving), up to its limit.
    const bool lowering = (a_want - a_prev) * a_prev < 0.0;
    double share = std::abs(delta(i));
    if (lowering && c_ease > 0.0) {
      share = std::max(share, std::abs(a_prev) / c_ease);
    }
    const double rate = std::min(l.qddd_max_radps3(i), jerk_path * share);
    double a = std::clamp(a_want, a_prev - rate * dt_s, a_prev + rate * dt_s);
    if (a != a_want) {
      flags |= kLimitJerk;
    }
    a = std::clamp(a, -a_max, a_max);
    double v = qd_(i) + a * dt_s;
    // Never overshoot the target speed (the jerk box gives way): no bounce at a limit, no creep.
    if ((qd_(i) <= target(i) && v > target(i)) || (qd_(i) >= target(i) && v < target(i))) {
      v = target(i);
      flags |= kLimitJerk;
    }
    // A stop never speeds a joint up.
    if (stopping && std::abs(v) > std::abs(qd_(i))) {
      v = qd_(i);
    }
    // Safety-critical: position and speed limits win over acceleration and jerk.
    if (v > hi_hard(i) || v < lo_hard(i)) {
      v = std::clamp(v, lo_hard(i), hi_hard(i));
      flags |= kLimitPosition | kLimitJerk;
      if (std::abs(v - qd_(i)) > a_max * dt_s) {
        flags |= kLimitAccel;  // only reachable after reset() with an unbrakable speed
      }
    }
    v_new(i) = v;
  }

  // 3. Integrate. A joint inside its range stays inside despite rounding.
  for (int i = 0; i < kJoints; ++i) {
    const double q_prev = q_(i);
    double q = q_prev + v_new(i) * dt_s;
    if (joint_usable(l, i)) {
      if (q_prev <= l.q_max_rad(i)) {
        q = std::min(q, l.q_max_rad(i));
      }
      if (q_prev >= l.q_min_rad(i)) {
        q = std::max(q, l.q_min_rad(i));
      }
    }
    q_(i) = q;
  }
  qdd_ = (v_new - qd_) / dt_s;
  qd_ = v_new;
  return flags;
}

const char* WorkspaceBox::validate() const noexcept {
  if (!min_m.allFinite() || !max_m.allFinite() || !std::isfinite(margin_m)) {
    return "workspace box must be finite";
  }
  if ((max_m - min_m).minCoeff() <= 0.0) {
    return "workspace box needs min < max on every axis";
  }
  if (margin_m < 0.0 || 2.0 * margin_m >= (max_m - min_m).minCoeff()) {
    return "workspace margin must be >= 0 and less than half the smallest side";
  }
  return nullptr;
}

std::uint32_t limit_to_workspace(const Vec3& p_m, Vec3& v_mps, const WorkspaceBox& box,
                                 double a_max_mps2) noexcept {
  if (!p_m.allFinite() || !v_mps.allFinite() || box.validate() != nullptr ||
      !std::isfinite(a_max_mps2) || !(a_max_mps2 > 0.0)) {
    v_mps.setZero();
    return kLimitInputRejected;
  }
  std::uint32_t flags = 0;
  for (int k = 0; k < 3; ++k) {
    // Safety-critical: only the component toward a face is limited; moving back in is free.
    if (v_mps(k) > 0.0) {
      const double d = box.max_m(k) - box.margin_m - p_m(k);
      const double v_max = d > 0.0 ? std::sqrt(2.0 * a_max_mps2 * d) : 0.0;
      if (v_mps(k) > v_max) {
        v_mps(k) = v_max;
        flags |= kLimitWorkspace;
      }
    } else if (v_mps(k) < 0.0) {
      const double d = p_m(k) - (box.min_m(k) + box.margin_m);
      const double v_max = d > 0.0 ? std::sqrt(2.0 * a_max_mps2 * d) : 0.0;
      if (v_mps(k) < -v_max) {
        v_mps(k) = -v_max;
        flags |= kLimitWorkspace;
      }
    }
  }
  return flags;
}

}  // namespace cr10::control
