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

// Largest speed toward a limit at distance d [rad] from which a joint moving at that speed for
// one more tick of dt and then braking with a jerk-limited deceleration (ramped at j up to a,
// eased out as a = sqrt(2·j·v)) stops at the limit: v·dt + D(v) <= d, where D is the distance
// of the eased stop, D(v) = v^1.5 / (1.5·sqrt(2j)) up to v* = a²/(2j), then
// D(v) = d* + (v² - v*²)/(2a). Since D(v) >= v²/(2a), this lies under braking_speed() for the
// same d: following it never rides the hard envelope. Used as the soft target of the approach.
double eased_braking_speed(double d, double a, double j, double dt) noexcept {
  if (!(d > 0.0) || !(a > 0.0) || !(j > 0.0)) {
    return 0.0;
  }
  const double v_star = a * a / (2.0 * j);
  const double k = 1.0 / (1.5 * std::sqrt(2.0 * j));
  const double d_star = k * v_star * std::sqrt(v_star);
  const double ad = a * dt;
  if (d >= v_star * dt + d_star) {
    return -ad + std::sqrt(ad * ad + v_star * v_star + 2.0 * a * (d - d_star));
  }
  // k·u³ + dt·u² = d with u = sqrt(v): Newton from above (the function is convex and
  // increasing for u > 0, so the iterates decrease toward the root and stay above it).
  double u = std::min(std::sqrt(v_star), std::cbrt(d / k));
  for (int it = 0; it < 3; ++it) {
    const double f = (k * u + dt) * u * u - d;
    const double df = (3.0 * k * u + 2.0 * dt) * u;
    if (!(df > 0.0)) {
      break;
    }
    u -= f / df;
  }
  return u > 0.0 ? u * u : 0.0;
}

// Distance the deceleration toward a limit still needs to build up: a joint moving toward it
// at v_toward with acceleration a_toward (positive: speeding toward it) must change that
// acceleration at the jerk limit to the deceleration the eased envelope asks at this speed,
// min(a, sqrt(2·j·v)), and covers about v·t_ramp meanwhile; this tick already takes one jerk
// step of that ramp. A joint already decelerating along the envelope needs no reserve, so its
// final approach is not cut short (no stop-and-creep), and the reserve does not flip with the
// last jerk step (no accelerate-brake chatter).
double ramp_reserve(double v_toward, double a_toward, double a, double j, double dt) noexcept {
  if (!(v_toward > 0.0)) {
    return 0.0;
  }
  const double a_env = std::min(a, std::sqrt(2.0 * j * v_toward));
  const double t_ramp = (a_toward - j * dt + a_env) / j;
  return t_ramp > 0.0 ? v_toward * t_ramp : 0.0;
}

// Distance of the eased stop from vmax, D(vmax) of eased_braking_speed() [rad]: beyond it plus
// one tick at vmax, the soft envelope does not limit.
double eased_free_distance(double vmax, double a, double j) noexcept {
  if (!(vmax > 0.0) || !(a > 0.0) || !(j > 0.0)) {
    return 0.0;
  }
  const double v_star = a * a / (2.0 * j);
  const double d_star = (2.0 / 3.0) * v_star * std::sqrt(v_star) / std::sqrt(2.0 * j);
  if (vmax <= v_star) {
    return vmax * std::sqrt(vmax) / (1.5 * std::sqrt(2.0 * j));
  }
  return d_star + (vmax * vmax - v_star * v_star) / (2.0 * a);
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

JointLimiter::JointLimiter(const JointLimits& limits) noexcept : limits_(limits) {
  for (int i = 0; i < kJoints; ++i) {
    const bool ok = joint_usable(limits_, i);
    usable_[static_cast<std::size_t>(i)] = ok;
    // Slightly enlarged so that rounding never lets the shortcut skip a binding envelope.
    soft_free_m_(i) = ok ? eased_free_distance(limits_.qd_max_radps(i), limits_.qdd_max_radps2(i),
                                               limits_.qddd_max_radps3(i)) *
                                   (1.0 + 1e-9) +
                               1e-12
                         : 0.0;
  }
}

void JointLimiter::reset(const Vec6& q_cmd_rad, const Vec6& qd_cmd_radps) noexcept {
  for (int i = 0; i < kJoints; ++i) {
    if (std::isfinite(q_cmd_rad(i))) {
      q_(i) = q_cmd_rad(i);
    }
    const double vmax = usable(i) ? limits_.qd_max_radps(i) : 0.0;
    const double v = std::isfinite(qd_cmd_radps(i)) ? qd_cmd_radps(i) : 0.0;
    qd_(i) = std::clamp(v, -vmax, vmax);
  }
  qdd_.setZero();
  has_prev_target_ = false;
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
    const double vmax = usable(i) ? limits_.qd_max_radps(i) : 0.0;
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
  //    "soft" envelope that reserves the distance covered while the deceleration still has to
  //    ramp up at the jerk limit, so that the approach to a limit is normally jerk-limited; the
  //    hard envelope (without that reserve) is enforced at the end whatever the jerk.
  Vec6 target;
  Vec6 lo_hard;
  Vec6 hi_hard;
  for (int i = 0; i < kJoints; ++i) {
    if (!usable(i)) {
      target(i) = lo_hard(i) = hi_hard(i) = 0.0;
      continue;
    }
    const double vmax = l.qd_max_radps(i);
    const double a = l.qdd_max_radps2(i);
    const double jerk = l.qddd_max_radps3(i);
    const double d_up = l.q_max_rad(i) - q_(i);
    const double d_lo = q_(i) - l.q_min_rad(i);
    // Far from a limit both envelopes exceed vmax; skip the roots (the common case).
    const double d_free = vmax * dt_s + vmax * vmax / (2.0 * a);
    const double reserve_up = ramp_reserve(qd_(i), qdd_(i), a, jerk, dt_s);
    const double reserve_lo = ramp_reserve(-qd_(i), -qdd_(i), a, jerk, dt_s);
    double hi_soft = vmax;
    double lo_soft = -vmax;
    hi_hard(i) = vmax;
    lo_hard(i) = -vmax;
    if (d_up < d_free || d_up - reserve_up - vmax * dt_s < soft_free_m_(i)) {
      hi_hard(i) = std::min(vmax, braking_speed(d_up, a, dt_s));
      hi_soft = std::min(hi_hard(i), eased_braking_speed(d_up - reserve_up, a, jerk, dt_s));
    }
    if (d_lo < d_free || d_lo - reserve_lo - vmax * dt_s < soft_free_m_(i)) {
      lo_hard(i) = -std::min(vmax, braking_speed(d_lo, a, dt_s));
      lo_soft = std::max(lo_hard(i), -eased_braking_speed(d_lo - reserve_lo, a, jerk, dt_s));
    }
    target(i) = std::clamp(v_des(i), lo_soft, hi_soft);
    if (target(i) != v_des(i)) {
      flags |= kLimitPosition;
    }
  }

  // Acceleration of the target itself (of its last two values), scaled into the acceleration
  // limits with its direction kept. A stop has a fixed target.
  Vec6 a_target = Vec6::Zero();
  const bool moving_target = !stopping && has_prev_target_;
  if (moving_target) {
    a_target = (target - prev_target_) / dt_s;
    double s = 1.0;
    for (int i = 0; i < kJoints; ++i) {
      const double m = std::abs(a_target(i));
      if (usable(i) && m > l.qdd_max_radps2(i)) {
        s = std::min(s, l.qdd_max_radps2(i) / m);
      }
    }
    a_target *= s;
  } else if (stopping) {
    has_prev_target_ = false;
  }

  // 2. Transparent when the target is reachable this tick: the acceleration and the change of
  //    acceleration it needs are both inside the limits. The target is then the output, bit
  //    for bit, and no flag is raised; nothing below may act (the target is already inside
  //    every envelope, and braking at the acceleration limit stays possible from it).
  //    One more condition can only bind when the state is off the target's previous value (the
  //    end of a limited stretch, or a stop): landing on the target must leave an acceleration
  //    from which the jerk limit can return to the target's own acceleration (zero for a fixed
  //    or new target) next tick, or a greedy jump onto a target that has stopped would force a
  //    jerk step. While the target is being tracked, that acceleration is exactly the one
  //    needed and the condition holds identically.
  const Vec6 err = target - qd_;
  bool reachable = true;
  for (int i = 0; i < kJoints && reachable; ++i) {
    if (!usable(i)) {
      continue;
    }
    const double a_req = err(i) / dt_s;
    const double j_max = l.qddd_max_radps3(i);
    reachable = std::abs(a_req) <= l.qdd_max_radps2(i) &&
                std::abs(a_req - qdd_(i)) / dt_s <= j_max &&
                std::abs(a_req - a_target(i)) / dt_s <= j_max;
  }
  if (!stopping) {
    prev_target_ = target;
    has_prev_target_ = true;
  }

  Vec6 v_new = target;
  if (!reachable) {
    flags |= limited(target, a_target, lo_hard, hi_hard, dt_s, stopping, v_new);
  }

  // 3. Integrate. A joint inside its range stays inside despite rounding.
  for (int i = 0; i < kJoints; ++i) {
    const double q_prev = q_(i);
    double q = q_prev + v_new(i) * dt_s;
    if (usable(i)) {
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

std::uint32_t JointLimiter::limited(const Vec6& target, const Vec6& a_target, const Vec6& lo_hard,
                                    const Vec6& hi_hard, double dt_s, bool stopping,
                                    Vec6& v_new) const noexcept {
  std::uint32_t flags = 0;
  const JointLimits& l = limits_;
  // Relative to a target that keeps accelerating at a_target, the state is `gap` behind after
  // this tick if it matches that acceleration: a = a_target + c·gap closes the gap with one
  // scalar c for all joints (c = 1/dt reaches the target), so the change relative to the target
  // keeps its direction. c is capped by the acceleration limits (a within ±a_max per joint) and
  // by the jerk-limited easing into the target (the relative acceleration c·|gap_i| can be
  // ramped to zero at the jerk limit before the gap closes), so it does not overshoot.
  const Vec6 gap = target - qd_ - a_target * dt_s;
  double acc_path = kInf;
  double jerk_path = kInf;
  for (int i = 0; i < kJoints; ++i) {
    const double m = std::abs(gap(i));
    if (m > 0.0 && usable(i)) {
      const double a_max = l.qdd_max_radps2(i);
      const double room = gap(i) > 0.0 ? a_max - a_target(i) : a_max + a_target(i);
      acc_path = std::min(acc_path, std::max(room, 0.0) / m);
      jerk_path = std::min(jerk_path, l.qddd_max_radps3(i) / m);
    }
  }
  const double c_tick = 1.0 / dt_s;
  // Discrete form of the easing: ramping the relative acceleration r down to zero at the jerk
  // limit over whole ticks covers up to r²/(2j) + r·dt of the gap, so
  // r <= -j·dt + sqrt((j·dt)² + 2·j·|gap|); in path units J = min j_i/|gap_i|.
  double c_ease = kInf;
  if (jerk_path < kInf) {
    const double jdt = jerk_path * dt_s;
    c_ease = -jdt + std::sqrt(jdt * jdt + 2.0 * jerk_path);
  }
  const double c = std::min({c_tick, acc_path, c_ease});
  if (acc_path < c_tick) {
    flags |= kLimitAccel;
  }
  if (c_ease < std::min(c_tick, acc_path)) {
    flags |= kLimitJerk;
  }
  const Vec6 a_want = a_target + c * gap;

  // Jerk (soft): the change of acceleration is scaled uniformly into the jerk box, so that all
  // joints ramp in proportion (the joint path is kept on starts and stops).
  const Vec6 da = a_want - qdd_;
  double s = 1.0;
  for (int i = 0; i < kJoints; ++i) {
    const double m = std::abs(da(i));
    const double box = l.qddd_max_radps3(i) * dt_s;
    if (usable(i) && m > box) {
      s = std::min(s, box / m);
    }
  }
  if (s < 1.0) {
    flags |= kLimitJerk;
  }

  for (int i = 0; i < kJoints; ++i) {
    if (!usable(i)) {
      v_new(i) = 0.0;
      continue;
    }
    const double a_max = l.qdd_max_radps2(i);
    double a = qdd_(i) + s * da(i);
    if (std::abs(a) > a_max) {
      a = std::clamp(a, -a_max, a_max);
      flags |= kLimitAccel;
    }
    double v = qd_(i) + a * dt_s;
    // Never overshoot the target speed (the jerk limit gives way): no bounce at a limit, no creep.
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
  return flags;
}

// Ranges: the `workspace` table of the configuration (docs/configuration.md).
const char* WorkspaceBox::validate() const noexcept {
  if (!min_m.allFinite() || !max_m.allFinite() || !std::isfinite(margin_m)) {
    return "workspace box must be finite";
  }
  if (min_m.minCoeff() < -3.0 || min_m.maxCoeff() > 2.9) {
    return "workspace min_m must be in [-3, 2.9] m on every axis";
  }
  if (max_m.minCoeff() < -2.9 || max_m.maxCoeff() > 3.0) {
    return "workspace max_m must be in [-2.9, 3] m on every axis";
  }
  if ((max_m - min_m).minCoeff() <= 0.0) {
    return "workspace box needs min < max on every axis";
  }
  if (margin_m < 0.0 || margin_m > 0.5) {
    return "workspace margin_m must be in [0, 0.5] m";
  }
  if (2.0 * margin_m >= (max_m - min_m).minCoeff()) {
    return "workspace margin must be less than half the smallest side";
  }
  return nullptr;
}

TcpBraking tcp_braking(const Vec6& qd_radps, double tcp_speed_mps, const JointLimits& limits,
                       double accel_cap_mps2) noexcept {
  TcpBraking b;
  b.accel_mps2 = accel_cap_mps2;
  b.jerk_mps3 = 20.0 * accel_cap_mps2;
  if (!qd_radps.allFinite() || !std::isfinite(tcp_speed_mps) || tcp_speed_mps < 1e-3) {
    return b;
  }
  for (int i = 0; i < kJoints; ++i) {
    const double r = std::abs(qd_radps(i)) / tcp_speed_mps;  // rad per metre of TCP travel
    if (r > 1e-9) {
      b.accel_mps2 = std::min(b.accel_mps2, limits.qdd_max_radps2(i) / r);
      b.jerk_mps3 = std::min(b.jerk_mps3, limits.qddd_max_radps3(i) / r);
    }
  }
  return b;
}

std::uint32_t limit_to_workspace(const Vec3& p_m, Vec3& v_mps, const WorkspaceBox& box,
                                 const TcpBraking& braking, double dt_s) noexcept {
  const double a = braking.accel_mps2;
  const double j = braking.jerk_mps3;
  if (!p_m.allFinite() || !v_mps.allFinite() || box.validate() != nullptr || !std::isfinite(a) ||
      !(a > 0.0) || !std::isfinite(j) || !(j > 0.0) || !std::isfinite(dt_s) || !(dt_s > 0.0) ||
      dt_s > JointLimiter::kMaxDt_s) {
    v_mps.setZero();
    return kLimitInputRejected;
  }
  // Largest speed toward a face at distance d (to its stop plane) that still stops in time:
  // v·dt + v·2a/j + v²/(2a) + a³/j² = d, i.e. v = sqrt(c² + 2a·(d - a³/j²)) - c with
  // c = a·(dt + 2a/j): one tick before the braking acts, then the deceleration built up at j
  // from as much as +a (still accelerating toward the face) to -a, then braking at a; a³/j²
  // bounds the distance of the speed overshoot during that ramp.
  const double c = a * (dt_s + 2.0 * a / j);
  const double ramp_m = a * a * a / (j * j);
  std::uint32_t flags = 0;
  for (int k = 0; k < 3; ++k) {
    for (const double sign : {1.0, -1.0}) {
      // Distance to the stop plane of the face in direction `sign` (negative: beyond it).
      const double d = sign > 0.0 ? box.max_m(k) - box.margin_m - p_m(k)
                                  : p_m(k) - (box.min_m(k) + box.margin_m);
      const double toward = sign * v_mps(k);  // speed toward that face [m/s]
      // Safety-critical: beyond the plane, at least the pull-back into the box; inside it,
      // the speed toward the face limited to what can still stop; moving back in is free.
      const double v_max =
          d > ramp_m ? std::sqrt(c * c + 2.0 * a * (d - ramp_m)) - c
          : d > 0.0  ? 0.0
                     : -std::min(kWorkspacePullBack_per_s * (-d), kWorkspacePullBackMax_mps);
      if (toward > v_max) {
        v_mps(k) = sign * v_max;
        flags |= kLimitWorkspace;
      }
    }
  }
  return flags;
}

}  // namespace cr10::control
