#include "control/path_shaping.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cr10::control {

namespace {

constexpr double kH = kPathSampleSpacingM;
//! Arc and time are rebased (shifted by the oldest sample) beyond these, so they stay bounded.
constexpr double kArcRebaseM = 1000.0;
constexpr double kTimeRebaseS = 1.0e5;
//! Margin of the horizon plan inside the hard lag bounds [-].
constexpr double kPlanMargin = 0.9;
//! A stroke is finished when the reference is this close to the operator point, this slow.
constexpr double kFinishDistanceM = 1.0e-5;
constexpr double kFinishSpeedMps = 1.0e-3;
//! A chord shorter than this fraction of its arc means the path folds inside it (a cusp).
constexpr double kFoldChordRatio = 0.5;

bool finite(double v) noexcept {
  return std::isfinite(v);
}

bool in_range(double v, double lo, double hi) noexcept {
  return finite(v) && v >= lo && v <= hi;
}

// Scales (x, y) down to length max_len if longer. @return true if it did.
bool cap_vector(double& x, double& y, double max_len) noexcept {
  const double len = std::hypot(x, y);
  if (len > max_len && len > 0.0) {
    const double k = max_len / len;
    x *= k;
    y *= k;
    return true;
  }
  return false;
}

}  // namespace

const char* to_string(PathPlan plan) noexcept {
  switch (plan) {
    case PathPlan::kBareLaw:
      return "bare";
    case PathPlan::kHorizon:
      return "horizon";
  }
  return "unknown";
}

const char* PathParams::validate() const noexcept {
  if (plan != PathPlan::kBareLaw && plan != PathPlan::kHorizon) {
    return "plan: not a known path plan";
  }
  // Ranges: the `path` table of the configuration (docs/configuration.md), closed intervals.
  if (!in_range(lag_max_m, 1e-4, kPathLagLimitM)) {
    return "lag_max_m: must be in [0.0001, 0.2] m";
  }
  if (!in_range(lag_max_s, 1e-3, 2.0)) {
    return "lag_max_s: must be in [0.001, 2] s";
  }
  if (!in_range(window_m, 4.0 * kH, kPathWindowLimitM)) {
    return "window_m: must be in [0.002, 0.05] m";
  }
  if (!in_range(speed_max_mps, 1e-3, 2.0)) {
    return "speed_max_mps: must be in [0.001, 2] m/s";
  }
  if (!in_range(accel_max_mps2, 1e-3, 50.0)) {
    return "accel_max_mps2: must be in [0.001, 50] m/s^2";
  }
  if (!in_range(jerk_max_mps3, 1e-3, 5000.0)) {
    return "jerk_max_mps3: must be in [0.001, 5000] m/s^3";
  }
  if (!in_range(accel_normal_max_mps2, 1e-3, 100.0)) {
    return "accel_normal_max_mps2: must be in [0.001, 100] m/s^2";
  }
  if (!in_range(brake_fraction, 0.2, 0.9)) {
    return "brake_fraction: must be in [0.2, 0.9]";
  }
  if (!in_range(tau_v_s, 0.004, 0.2)) {
    return "tau_v_s: must be in [0.004, 0.2] s";
  }
  if (!in_range(k_pos_per_s, 0.0, 50.0)) {
    return "k_pos_per_s: must be in [0, 50] 1/s";
  }
  if (!in_range(feedback_max_mps, 1e-4, 1.0)) {
    return "feedback_max_mps: must be in [0.0001, 1] m/s";
  }
  if (!in_range(tau_k_s, 0.1, 20.0)) {
    return "tau_k_s: must be in [0.1, 20] s";
  }
  if (!in_range(curvature_min_per_m, 1e-6, 1e5)) {
    return "curvature_min_per_m: must be in [1e-06, 1e+05] 1/m";
  }
  if (!in_range(curvature_max_per_m, 1e-5, 1e6)) {
    return "curvature_max_per_m: must be in [1e-05, 1e+06] 1/m";
  }
  if (!(curvature_max_per_m > curvature_min_per_m)) {
    return "curvature_max_per_m: must be > curvature_min_per_m";
  }
  if (!in_range(curvature_ref_per_m, 1e-6, 1e6)) {
    return "curvature_ref_per_m: must be in [1e-06, 1e+06] 1/m";
  }
  if (!in_range(curvature_ref_per_m, curvature_min_per_m, curvature_max_per_m)) {
    return "curvature_ref_per_m: must be in [curvature_min_per_m, curvature_max_per_m]";
  }
  if (!in_range(ref_prior_m, 1e-4, 10.0)) {
    return "ref_prior_m: must be in [0.0001, 10] m";
  }
  if (!in_range(deadband_mps, 1e-6, 0.1)) {
    return "deadband_mps: must be in [1e-06, 0.1] m/s";
  }
  if (!in_range(input_limit_mps, 1e-3, 2.0)) {
    return "input_limit_mps: must be in [0.001, 2] m/s";
  }
  if (!(input_limit_mps > deadband_mps)) {
    return "input_limit_mps: must be > deadband_mps";
  }
  if (!in_range(position_limit_m, 1e-3, 100.0)) {
    return "position_limit_m: must be in [0.001, 100] m";
  }
  if (!in_range(dt_min_s, 1e-6, 0.05)) {
    return "dt_min_s: must be in [1e-06, 0.05] s";
  }
  if (!in_range(dt_max_s, 1e-3, 0.1)) {
    return "dt_max_s: must be in [0.001, 0.1] s";
  }
  if (!(dt_max_s > dt_min_s)) {
    return "dt_max_s: must be > dt_min_s";
  }
  if (!in_range(period_s, dt_min_s, dt_max_s)) {
    return "period_s: must be in [dt_min_s, dt_max_s]";
  }
  // The feedback e' = -k_pos*e, integrated at the tick, must not oscillate: k_pos*dt < 1.
  if (!(k_pos_per_s * dt_max_s < 1.0)) {
    return "k_pos_per_s: k_pos_per_s * dt_max_s must be < 1";
  }
  // Buffer: the lag, a whole window behind the reference and one tick of travel at the input
  // limit (the hard lag clamp acts after the operator point has advanced).
  const double step_m = input_limit_mps * std::sqrt(2.0) * dt_max_s;
  if (!(step_m <= kPathStepLimitM)) {
    return "input_limit_mps: input_limit_mps * sqrt(2) * dt_max_s must be <= 0.1 m";
  }
  const double needed = (lag_max_m + window_m + step_m) / kH + 4.0;
  if (!(needed <= static_cast<double>(kPathBufferCapacity))) {
    return "lag_max_m: lag_max_m + window_m + one tick of travel exceed kPathBufferCapacity";
  }
  return nullptr;
}

PathShaper::PathShaper(const PathParams& p) noexcept
    : params_(p), params_valid_(p.validate() == nullptr) {
  cache_params();
  reset();
}

void PathShaper::cache_params() noexcept {
  if (!params_valid_) {
    return;
  }
  const PathParams& p = params_;
  half_window_samples_ =
      std::max<std::size_t>(2, static_cast<std::size_t>(std::lround(0.5 * p.window_m / kH)));
  accel_eff_mps2_ = p.accel_max_mps2;
  accel_normal_eff_mps2_ = p.accel_normal_max_mps2;
  cache_braking();
  c13_ref_ = std::cbrt(p.curvature_ref_per_m);
  c13_lo_ = std::cbrt(p.curvature_min_per_m);
  c13_hi_ = std::cbrt(p.curvature_max_per_m);
}

void PathShaper::cache_braking() noexcept {
  a_brake_mps2_ = params_.brake_fraction * accel_eff_mps2_;
  // Reaction of the braking curves: the tracker's lag plus the jerk ramp to a_b.
  brake_c_mps_ = a_brake_mps2_ * (params_.tau_v_s + a_brake_mps2_ / params_.jerk_max_mps3);
}

void PathShaper::set_arm_capability(double tangential_mps2, double normal_mps2) noexcept {
  if (!params_valid_) {
    return;
  }
  const PathParams& p = params_;
  const auto bound = [](double capability, double parameter) {
    if (!std::isfinite(capability) || capability <= 0.0) {
      return parameter;  // unknown: the parameter alone
    }
    return std::clamp(capability, kPathCapabilityFloor * parameter, parameter);
  };
  accel_eff_mps2_ = bound(tangential_mps2, p.accel_max_mps2);
  accel_normal_eff_mps2_ = bound(normal_mps2, p.accel_normal_max_mps2);
  cache_braking();
}

bool PathShaper::set_params(const PathParams& p) noexcept {
  if (p.validate() != nullptr) {
    return false;
  }
  params_ = p;
  params_valid_ = true;
  cache_params();
  v_mps_ = std::min(v_mps_, p.speed_max_mps);
  a_mps2_ = std::clamp(a_mps2_, -p.accel_max_mps2, p.accel_max_mps2);
  return true;
}

void PathShaper::reset() noexcept {
  first_ = 0;
  count_ = 0;
  idle_ = true;
  has_hold_ = false;
  finishing_ = false;
  hold_x_m_ = hold_y_m_ = 0.0;
  op_x_m_ = op_y_m_ = 0.0;
  s_op_m_ = t_op_s_ = v_op_mps_ = 0.0;
  sigma_m_ = v_mps_ = a_mps2_ = 0.0;
  gain_k_ = 0.0;
  speed_level_mps_ = 0.0;
  k_num_ = k_num1_ = k_den_s_ = k_den1_s_ = k_prior_m_ = 0.0;
}

const PathShaper::Sample& PathShaper::at(std::size_t i) const noexcept {
  return buf_[(first_ + i) % kPathBufferCapacity];
}

PathShaper::Sample& PathShaper::at(std::size_t i) noexcept {
  return buf_[(first_ + i) % kPathBufferCapacity];
}

void PathShaper::start_stroke(double x_m, double y_m) noexcept {
  first_ = 0;
  count_ = 0;
  op_x_m_ = x_m;
  op_y_m_ = y_m;
  s_op_m_ = 0.0;
  t_op_s_ = 0.0;
  sigma_m_ = 0.0;
  v_mps_ = 0.0;
  a_mps2_ = 0.0;
  k_num_ = k_num1_ = 0.0;
  k_den_s_ = k_den1_s_ = 0.0;
  k_prior_m_ = params_.ref_prior_m;
  finishing_ = false;
  idle_ = false;
  push_sample(x_m, y_m, 0.0, 0.0);
}

void PathShaper::push_sample(double x_m, double y_m, double s_m, double t_s) noexcept {
  if (count_ == kPathBufferCapacity) {
    first_ = (first_ + 1) % kPathBufferCapacity;
    --count_;
  }
  Sample& n = buf_[(first_ + count_) % kPathBufferCapacity];
  n = Sample{x_m, y_m, s_m, t_s, -1.0, false};
  ++count_;
}

void PathShaper::push_operator(double x_m, double y_m, double ds_m, double t0_s,
                               double t1_s) noexcept {
  // The polyline from the old head to (x, y) is ds long; samples go at every multiple of kH of
  // arc inside it, stamped with the motion time interpolated over the tick.
  const double s0 = s_op_m_;
  const double s1 = s0 + ds_m;
  const double x0 = op_x_m_;
  const double y0 = op_y_m_;
  if (ds_m > 0.0) {
    const double last_s = at(count_ - 1).s_m;
    double n = std::round(last_s / kH) + 1.0;
    for (double s = n * kH; s <= s1; n += 1.0, s = n * kH) {
      const double f = (s - s0) / ds_m;  // in (0, 1]: ds > 0
      push_sample(x0 + f * (x_m - x0), y0 + f * (y_m - y0), s, t0_s + f * (t1_s - t0_s));
    }
  }
  op_x_m_ = x_m;
  op_y_m_ = y_m;
  s_op_m_ = s1;
}

double PathShaper::sample_c13(std::size_t i, double neutral) const noexcept {
  const double c = at(i).c13;
  return c > 0.0 ? c : neutral;
}

void PathShaper::update_curvatures() noexcept {
  // Open estimates are the last half window of samples; recompute them with what is known.
  const std::size_t m_full = half_window_samples_;
  const std::size_t last = count_ - 1;
  std::size_t i = count_;
  while (i > 0) {
    --i;
    Sample& si = at(i);
    if (si.final) {
      break;
    }
    const std::size_t ahead = last - i;
    const std::size_t m = std::min({m_full, i, ahead});
    si.final = ahead >= m_full;
    if (m < 2) {
      si.c13 = -1.0;
      continue;
    }
    const bool closing = si.final;
    const Sample& sb = at(i - m);
    const Sample& sf = at(i + m);
    const double ux = si.x_m - sb.x_m;
    const double uy = si.y_m - sb.y_m;
    const double wx = sf.x_m - si.x_m;
    const double wy = sf.y_m - si.y_m;
    const double arc = static_cast<double>(m) * kH;
    double c = params_.curvature_max_per_m;
    // A chord much shorter than its arc: the path folds inside it (cusp, reversal).
    if (std::hypot(ux, uy) >= kFoldChordRatio * arc &&
        std::hypot(wx, wy) >= kFoldChordRatio * arc) {
      // Turning angle between the chords over arc m*h each side: exactly arc/R on a circle.
      const double turn = std::atan2(std::abs(ux * wy - uy * wx), ux * wx + uy * wy);
      c = turn / arc;
    }
    c = std::clamp(c, params_.curvature_min_per_m, params_.curvature_max_per_m);
    si.c13 = std::cbrt(c);
    if (closing) {
      // K from the operator's own recent path: the law's time over it, integral(C^(1/3) ds)/K,
      // equals the operator's time when K = sum(C^(1/3) ds) / sum(dt), both forgotten alike in
      // operator time (backward-Euler factor, in (0, 1)).
      // Two equal sections in cascade: a periodic stroke's ripple of K is attenuated by the
      // square of one section's, at the same mean delay as one section of twice the constant.
      const double dt_i = std::max(si.t_s - at(i - 1).t_s, 0.0);
      const double keep = params_.tau_k_s / (params_.tau_k_s + dt_i);
      k_num1_ = keep * k_num1_ + si.c13 * kH;
      k_den1_s_ = keep * k_den1_s_ + dt_i;
      k_num_ = keep * k_num_ + (1.0 - keep) * k_num1_;
      k_den_s_ = keep * k_den_s_ + (1.0 - keep) * k_den1_s_;
      k_prior_m_ *= keep;
    }
  }
}

double PathShaper::c13_at(double s_m, double neutral) const noexcept {
  if (count_ == 0) {
    return neutral;
  }
  const double f = (s_m - at(0).s_m) / kH;
  if (!(f > 0.0)) {
    return sample_c13(0, neutral);
  }
  const auto i0 = static_cast<std::size_t>(f);
  if (i0 + 1 >= count_) {
    return sample_c13(count_ - 1, neutral);
  }
  const double w = f - static_cast<double>(i0);
  return (1.0 - w) * sample_c13(i0, neutral) + w * sample_c13(i0 + 1, neutral);
}

void PathShaper::point_at(double s_m, double& x_m, double& y_m) const noexcept {
  if (count_ == 0) {
    x_m = op_x_m_;
    y_m = op_y_m_;
    return;
  }
  const Sample& back = at(count_ - 1);
  if (s_m >= back.s_m) {
    const double span = s_op_m_ - back.s_m;  // [0, kH)
    const double w = span > 1e-12 ? std::clamp((s_m - back.s_m) / span, 0.0, 1.0) : 1.0;
    x_m = back.x_m + w * (op_x_m_ - back.x_m);
    y_m = back.y_m + w * (op_y_m_ - back.y_m);
    return;
  }
  const double f = (s_m - at(0).s_m) / kH;
  if (!(f > 0.0)) {
    x_m = at(0).x_m;
    y_m = at(0).y_m;
    return;
  }
  const auto i0 = std::min(static_cast<std::size_t>(f), count_ - 2);
  const double w = std::clamp(f - static_cast<double>(i0), 0.0, 1.0);
  const Sample& a = at(i0);
  const Sample& b = at(i0 + 1);
  x_m = a.x_m + w * (b.x_m - a.x_m);
  y_m = a.y_m + w * (b.y_m - a.y_m);
}

double PathShaper::op_time_at(double s_m) const noexcept {
  if (count_ == 0) {
    return t_op_s_;
  }
  const Sample& back = at(count_ - 1);
  if (s_m >= back.s_m) {
    const double span = s_op_m_ - back.s_m;
    const double w = span > 1e-12 ? std::clamp((s_m - back.s_m) / span, 0.0, 1.0) : 1.0;
    return back.t_s + w * (t_op_s_ - back.t_s);
  }
  const double f = (s_m - at(0).s_m) / kH;
  if (!(f > 0.0)) {
    return at(0).t_s;
  }
  const auto i0 = std::min(static_cast<std::size_t>(f), count_ - 2);
  const double w = std::clamp(f - static_cast<double>(i0), 0.0, 1.0);
  return at(i0).t_s + w * (at(i0 + 1).t_s - at(i0).t_s);
}

bool PathShaper::time_wall(double& s_wall_m, double& v_wall_mps) const noexcept {
  // Where the operator was lag_max_s of motion time ago, and how fast that point moves. Behind
  // the oldest sample the wall is far behind the reference and does not act.
  const double t_wall = t_op_s_ - params_.lag_max_s;
  if (count_ == 0 || at(0).t_s > t_wall) {
    return false;
  }
  std::size_t lo = 0;
  std::size_t hi = count_;  // at(lo).t <= t_wall < at(hi).t (hi == count_: the head)
  while (hi - lo > 1) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (at(mid).t_s <= t_wall) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const Sample& a = at(lo);
  const double sb = hi < count_ ? at(hi).s_m : s_op_m_;
  const double tb = hi < count_ ? at(hi).t_s : t_op_s_;
  const double dt = tb - a.t_s;
  if (!(dt > 1e-12)) {
    s_wall_m = sb;
    v_wall_mps = v_op_mps_;
    return true;
  }
  const double w = std::clamp((t_wall - a.t_s) / dt, 0.0, 1.0);
  s_wall_m = a.s_m + w * (sb - a.s_m);
  v_wall_mps = finishing_ ? 0.0 : (sb - a.s_m) / dt;
  return true;
}

double PathShaper::braking_speed(double d_m) const noexcept {
  // Largest speed, relative to a wall d ahead, from which braking at a_b after a reaction
  // (tau_v + a_b/jerk) stops at the wall: d = (v^2 + 2 c v) / (2 a_b). Odd in d.
  const double c = brake_c_mps_;
  const double v = std::sqrt(c * c + 2.0 * a_brake_mps2_ * std::abs(d_m)) - c;
  return d_m >= 0.0 ? v : -v;
}

double PathShaper::braking_slope(double d_m) const noexcept {
  // d(braking_speed)/dd = a_b / (|v| + c) > 0; c > 0.
  return a_brake_mps2_ / (std::abs(braking_speed(d_m)) + brake_c_mps_);
}

void PathShaper::rebase() noexcept {
  if (count_ == 0) {
    return;
  }
  if (s_op_m_ > kArcRebaseM) {
    const double shift = at(0).s_m;  // a multiple of kH: the samples stay on the grid
    for (std::size_t i = 0; i < count_; ++i) {
      at(i).s_m -= shift;
    }
    s_op_m_ -= shift;
    sigma_m_ -= shift;
  }
  if (t_op_s_ > kTimeRebaseS) {
    const double shift = at(0).t_s;
    for (std::size_t i = 0; i < count_; ++i) {
      at(i).t_s -= shift;
    }
    t_op_s_ -= shift;
  }
}

PathOutput PathShaper::step(double v_op_x_mps, double v_op_y_mps, double p_cmd_x_m,
                            double p_cmd_y_m, double dt_s) noexcept {
  const PathParams& p = params_;
  PathOutput out{};

  // SAFETY: boundary check. Anything non-finite or out of range is a fault: zero command, the
  // buffer dropped, and a clean start on the next good sample.
  if (!params_valid_ || !finite(v_op_x_mps) || !finite(v_op_y_mps) || !finite(p_cmd_x_m) ||
      !finite(p_cmd_y_m) || !finite(dt_s) || std::abs(v_op_x_mps) > p.input_limit_mps ||
      std::abs(v_op_y_mps) > p.input_limit_mps || std::abs(p_cmd_x_m) > p.position_limit_m ||
      std::abs(p_cmd_y_m) > p.position_limit_m) {
    reset();
    out.flags = kPathInputRejected | kPathIdle;
    return out;
  }
  double dt = dt_s;
  if (!(dt >= p.dt_min_s) || !(dt <= p.dt_max_s)) {
    dt = std::clamp(dt, p.dt_min_s, p.dt_max_s);
    out.flags |= kPathDtClamped;
  }
  const double op_speed = std::hypot(v_op_x_mps, v_op_y_mps);
  const bool moving = op_speed >= p.deadband_mps;

  if (idle_) {
    if (!moving) {
      // Hold the end point of the last stroke (nothing after a reset).
      double fx = 0.0;
      double fy = 0.0;
      if (has_hold_) {
        fx = p.k_pos_per_s * (hold_x_m_ - p_cmd_x_m);
        fy = p.k_pos_per_s * (hold_y_m_ - p_cmd_y_m);
        if (cap_vector(fx, fy, p.feedback_max_mps)) {
          out.flags |= kPathFeedbackLimited;
        }
      }
      out.vx_mps = fx;
      out.vy_mps = fy;
      out.ref_x_m = out.op_x_m = has_hold_ ? hold_x_m_ : p_cmd_x_m;
      out.ref_y_m = out.op_y_m = has_hold_ ? hold_y_m_ : p_cmd_y_m;
      out.flags |= kPathIdle;
      return out;
    }
    start_stroke(p_cmd_x_m, p_cmd_y_m);
    speed_level_mps_ = op_speed;
    out.flags |= kPathStrokeStart;
  }

  // Operator point and its motion clock; a centred stick stops both.
  if (moving) {
    finishing_ = false;
    const double t0 = t_op_s_;
    t_op_s_ += dt;
    const double dx = v_op_x_mps * dt;
    const double dy = v_op_y_mps * dt;
    const std::size_t first_before = first_;
    push_operator(op_x_m_ + dx, op_y_m_ + dy, std::hypot(dx, dy), t0, t_op_s_);
    if (count_ == kPathBufferCapacity && first_ != first_before) {
      out.flags |= kPathBufferFull;
    }
    v_op_mps_ = op_speed;
    speed_level_mps_ =
        p.tau_k_s > 0.0 ? speed_level_mps_ + (dt / (p.tau_k_s + dt)) * (op_speed - speed_level_mps_)
                        : op_speed;
    update_curvatures();
  } else {
    finishing_ = true;
    v_op_mps_ = 0.0;
    out.flags |= kPathFinishing;
  }
  // SAFETY: the buffer dropped samples the reference still needed: move it onto the buffer.
  if (count_ > 0 && sigma_m_ < at(0).s_m) {
    sigma_m_ = at(0).s_m;
    out.flags |= kPathBufferFull | kPathPositionClamped;
  }

  // K: the operator's own law constant over its recent path, with the prior (ref_prior_m of path
  // at curvature_ref, at the operator's speed level) in both sums. For an operator who already
  // follows the law it is that operator's K (idempotent); for a steady one, s_bar*<C^(1/3)>.
  // The prior's time is taken at the operator's current speed, not at s_bar: s_bar starts from
  // the first tick of a stroke (a stick still ramping up), and a prior timed at that speed held
  // K at a fraction of its value for seconds, the reference pinned at the lag bound meanwhile.
  const double level = std::max(speed_level_mps_, p.deadband_mps);
  const double prior_speed = moving ? std::max(op_speed, p.deadband_mps) : level;
  const double k_den = k_den_s_ + k_prior_m_ / prior_speed;
  double k_nom = k_den > 0.0 ? (k_num_ + k_prior_m_ * c13_ref_) / k_den : prior_speed * c13_ref_;
  k_nom = std::clamp(k_nom, 0.0, p.speed_max_mps * c13_hi_);
  // Unknown curvature (the first samples of a stroke): the curvature at which the law gives the
  // operator's speed level.
  const double neutral = std::clamp(k_nom / level, c13_lo_, c13_hi_);

  const double sigma = sigma_m_;
  const double lag_now = s_op_m_ - sigma;
  const double v_hat = v_op_mps_;
  const double reserve_m =
      (v_hat * v_hat + 2.0 * brake_c_mps_ * v_hat) / (2.0 * a_brake_mps2_);  // stop from v_hat

  // One pass over the known path ahead: the normal-acceleration look-ahead cap and, for the
  // horizon plan, the range of K that keeps the predicted lag inside the bounds at every sample
  // (law with constant K from here, operator holding v_hat).
  const bool plan = p.plan == PathPlan::kHorizon && moving && v_hat > 0.0;
  double k_lo = 0.0;
  double k_hi = std::numeric_limits<double>::infinity();
  double cap_normal = p.speed_max_mps;
  {
    double s_prev = sigma;
    double c_prev = c13_at(sigma, neutral);
    double tau = 0.0;  // integral of C^(1/3) ds from sigma [m^(2/3)]
    const auto first_ahead = static_cast<std::size_t>(
        std::max(0.0, std::floor((sigma - (count_ > 0 ? at(0).s_m : 0.0)) / kH) + 1.0));
    for (std::size_t i = first_ahead; i <= count_; ++i) {
      const bool head = i == count_;
      const double s_i = head ? s_op_m_ : at(i).s_m;
      if (s_i <= s_prev) {
        continue;
      }
      const double c_i = head ? c_prev : sample_c13(i, neutral);
      const double t_i = head ? t_op_s_ : at(i).t_s;
      tau += 0.5 * (c_prev + c_i) * (s_i - s_prev);
      const double d_i = s_i - sigma;
      const double vn = std::sqrt(accel_normal_eff_mps2_ / (c_i * c_i * c_i));
      cap_normal = std::min(cap_normal, std::sqrt(vn * vn + 2.0 * a_brake_mps2_ * d_i));
      if (plan && tau > 0.0) {
        const double behind_i = s_op_m_ - s_i;
        const double t_left = kPlanMargin * p.lag_max_s - (t_op_s_ - t_i);
        const double m_left = (kPlanMargin * p.lag_max_m - behind_i) / v_hat;
        const double big = 1e6;
        k_lo = std::max(k_lo, t_left > 0.0 ? tau / t_left : big);
        k_lo = std::max(k_lo, m_left > 0.0 ? tau / m_left : big);
        const double early = (reserve_m - behind_i) / v_hat;
        if (early > 0.0) {
          k_hi = std::min(k_hi, tau / early);
        }
      }
      s_prev = s_i;
      c_prev = c_i;
    }
  }
  double k = k_nom;
  if (plan) {
    k = std::min(std::max(k_nom, k_lo), k_hi);
    if (k != k_nom) {
      out.flags |= kPathPlanYielded;
    }
  }

  // The law at the reference, and its rate along the path (the path ahead is known) as the
  // tracker's feed-forward, so the speed follows the curvature without lag.
  const double c13_sig = c13_at(sigma, neutral);
  if (c13_sig <= c13_lo_ * (1.0 + 1e-12) || c13_sig >= c13_hi_ * (1.0 - 1e-12)) {
    out.flags |= kPathCurvatureClamped;
  }
  double v_target = k / c13_sig;  // c13 >= curvature_min^(1/3) > 0
  constexpr double kGrad = 2.0 * kH;
  const double dc13_ds =
      (c13_at(std::min(sigma + kGrad, s_op_m_), neutral) - c13_at(sigma - kGrad, neutral)) /
      (std::min(sigma + kGrad, s_op_m_) - sigma + kGrad);
  double a_ff = -v_mps_ * k * dc13_ds / (c13_sig * c13_sig);

  // SAFETY: the guards. Floors keep the lag inside its bounds, caps keep the reference behind
  // the operator (able to stop if the operator stopped now) and inside the speed bounds. Caps
  // win. Each is a braking curve in the distance to its wall; its rate along the motion is the
  // feed-forward while it binds.
  const double floor_m = v_hat - braking_speed(p.lag_max_m - lag_now);
  double floor_s = -1.0;
  double s_wall = -std::numeric_limits<double>::infinity();
  double v_wall = 0.0;
  const bool has_wall = time_wall(s_wall, v_wall);
  if (has_wall) {
    floor_s = v_wall - braking_speed(sigma - s_wall);
  }
  if (v_target < floor_m || v_target < floor_s) {
    if (floor_m >= floor_s) {
      out.flags |= kPathLagMetres;
      v_target = floor_m;
      a_ff = braking_slope(p.lag_max_m - lag_now) * (v_hat - v_mps_);
    } else {
      out.flags |= kPathLagSeconds;
      v_target = floor_s;
      a_ff = braking_slope(sigma - s_wall) * (v_wall - v_mps_);
    }
  }
  const double cap_ahead = braking_speed(lag_now);
  if (v_target > cap_ahead) {
    v_target = cap_ahead;
    a_ff = braking_slope(lag_now) * (v_hat - v_mps_);
    out.flags |= kPathNotAhead;
  }
  if (v_target > cap_normal) {
    v_target = cap_normal;
    a_ff = 0.0;
    out.flags |= kPathSpeedLimited;
  }
  if (v_target < 0.0) {
    v_target = 0.0;
    a_ff = 0.0;
  }

  // Speed tracker: feed-forward plus first order at tau_v (backward Euler, stable for any dt),
  // then the acceleration and jerk bounds.
  double a_des = a_ff + (v_target - v_mps_) / (p.tau_v_s + dt);
  if (std::abs(a_des) > accel_eff_mps2_) {
    a_des = std::clamp(a_des, -accel_eff_mps2_, accel_eff_mps2_);
    out.flags |= kPathAccelLimited;
  }
  const double da_max = p.jerk_max_mps3 * dt;
  double a_new = a_des;
  if (std::abs(a_des - a_mps2_) > da_max) {
    a_new = a_mps2_ + std::clamp(a_des - a_mps2_, -da_max, da_max);
    out.flags |= kPathJerkLimited;
  }
  double v_new = v_mps_ + a_new * dt;
  if (v_new < 0.0) {
    v_new = 0.0;
    a_new = -v_mps_ / dt;
  } else if (v_new > p.speed_max_mps) {
    v_new = p.speed_max_mps;
    a_new = (v_new - v_mps_) / dt;
    out.flags |= kPathSpeedLimited;
  }
  double sigma_new = sigma + v_new * dt;

  // SAFETY: hard clamps, whatever the guards managed: never ahead of the operator, never beyond
  // lag_max_m or lag_max_s behind.
  if (sigma_new > s_op_m_) {
    sigma_new = s_op_m_;
    v_new = (sigma_new - sigma) / dt;
    a_new = (v_new - v_mps_) / dt;
    out.flags |= kPathNotAhead | kPathPositionClamped;
  }
  const double lo_m = s_op_m_ - p.lag_max_m;
  if (sigma_new < lo_m) {
    sigma_new = lo_m;
    out.flags |= kPathLagMetres | kPathPositionClamped;
  }
  if (sigma_new < s_wall) {
    sigma_new = s_wall;
    out.flags |= kPathLagSeconds | kPathPositionClamped;
  }
  // End of the stroke: the reference has reached the centred stick's point.
  bool finished = false;
  if (finishing_ && s_op_m_ - sigma_new < kFinishDistanceM && v_new < kFinishSpeedMps) {
    sigma_new = s_op_m_;
    v_new = 0.0;
    a_new = 0.0;
    finished = true;
  }

  // Task velocity: the secant of the path over this tick (so an ideal follower stays on it)
  // plus the feedback from where the TCP is to where the reference was.
  double rx0 = 0.0;
  double ry0 = 0.0;
  double rx1 = 0.0;
  double ry1 = 0.0;
  point_at(sigma, rx0, ry0);
  point_at(sigma_new, rx1, ry1);
  double ffx = (rx1 - rx0) / dt;
  double ffy = (ry1 - ry0) / dt;
  if (cap_vector(ffx, ffy, p.speed_max_mps)) {
    out.flags |= kPathSpeedLimited;
  }
  double fbx = p.k_pos_per_s * (rx0 - p_cmd_x_m);
  double fby = p.k_pos_per_s * (ry0 - p_cmd_y_m);
  if (cap_vector(fbx, fby, p.feedback_max_mps)) {
    out.flags |= kPathFeedbackLimited;
  }

  sigma_m_ = sigma_new;
  v_mps_ = v_new;
  a_mps2_ = a_new;

  out.vx_mps = ffx + fbx;
  out.vy_mps = ffy + fby;
  out.ref_x_m = rx1;
  out.ref_y_m = ry1;
  out.op_x_m = op_x_m_;
  out.op_y_m = op_y_m_;
  out.sigma_m = sigma_new;
  out.s_op_m = s_op_m_;
  out.lag_m = s_op_m_ - sigma_new;
  out.lag_s = t_op_s_ - op_time_at(sigma_new);
  const double c13_ref_pt = c13_at(sigma_new, neutral);
  out.curvature_per_m = c13_ref_pt * c13_ref_pt * c13_ref_pt;
  out.speed_mps = v_new;
  out.accel_mps2 = a_new;
  out.gain_k = k;
  gain_k_ = k;

  if (finished) {
    idle_ = true;
    has_hold_ = true;
    hold_x_m_ = op_x_m_;
    hold_y_m_ = op_y_m_;
    out.flags |= kPathIdle;
    count_ = 0;
    first_ = 0;
    return out;
  }

  // Drop samples the reference no longer needs (a window behind it), then keep arc and time
  // bounded.
  const double keep_from = sigma_m_ - 2.0 * static_cast<double>(half_window_samples_ + 1) * kH;
  while (count_ > 2 && at(1).s_m < keep_from) {
    first_ = (first_ + 1) % kPathBufferCapacity;
    --count_;
  }
  rebase();
  return out;
}

}  // namespace cr10::control
