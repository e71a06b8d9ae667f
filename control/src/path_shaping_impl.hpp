#pragma once
// The path shaper's law (control/path_shaping.hpp), once, for every arithmetic: included by
// path_shaping.cpp (double) and path_shaping_q16.cpp (Q16.16), each instantiating it.
//
// Written so that both arithmetics run the same operations in the same order: stored values are
// Num, every expression is formed in Acc (in Q16: an int64 accumulator, so an intermediate such as
// the feed-forward or a braking curve's square cannot wrap), constants go through A::lit (a
// compile-time constant in Q16) or are integers, parameters through Cached. In double, Num and Acc
// are double and this is the law as it was written for double alone, bit for bit.
#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "control/path_shaping.hpp"

namespace cr10::control {

namespace path_detail {
//! Margin of the horizon plan inside the hard lag bounds [-].
inline constexpr double kPlanMargin = 0.9;
//! A stroke is finished when the reference is this close to the operator point, this slow.
inline constexpr double kFinishDistanceM = 1.0e-5;
inline constexpr double kFinishSpeedMps = 1.0e-3;
//! A chord shorter than this fraction of its arc means the path folds inside it (a cusp).
inline constexpr double kFoldChordRatio = 0.5;
//! Value of the horizon plan's "no bound" for K, in double (a K past every speed cap).
inline constexpr double kPlanBigK = 1e6;

//! Scales (x, y) down to length max_len if longer. @return true if it did.
template <class A>
bool cap_vector(typename A::Acc& x, typename A::Acc& y, typename A::Acc max_len) noexcept {
  using Acc = typename A::Acc;
  const Acc len = A::hypot(x, y);
  if (len > max_len && len > 0) {
    x = A::scale(x, max_len, len);
    y = A::scale(y, max_len, len);
    return true;
  }
  return false;
}
}  // namespace path_detail

template <class A>
BasicPathShaper<A>::BasicPathShaper(const PathParams& p) noexcept
    : params_(p), params_valid_(p.validate() == nullptr) {
  cache_params();
  reset();
}

template <class A>
void BasicPathShaper<A>::cache_params() noexcept {
  if (!params_valid_) {
    return;
  }
  const PathParams& p = params_;
  constexpr double L = A::kLengthPerMetre;
  const auto len = [](double metres) { return A::from_double(metres * L); };
  const auto per_len = [](double per_metre) { return A::from_double(per_metre / L); };
  const auto any = [](double x) { return A::from_double(x); };
  half_window_samples_ = std::max<std::size_t>(
      2, static_cast<std::size_t>(std::lround(0.5 * p.window_m / kPathSampleSpacingM)));
  // The smoothing and the curvature are final this far behind the operator point: keep that
  // inside half the lag bound, so the law has room to run behind it.
  const long long lag_half = std::lround(0.5 * p.lag_max_m / kPathSampleSpacingM);
  smooth_cap_samples_ = static_cast<std::size_t>(
      std::clamp<long long>(lag_half - static_cast<long long>(half_window_samples_), 0,
                            static_cast<long long>(kPathSmoothMaxSamples)));
  c_.h = len(kPathSampleSpacingM);
  c_.lag_max = len(p.lag_max_m);
  c_.lag_max_s = any(p.lag_max_s);
  c_.lag_plan_m = len(path_detail::kPlanMargin * p.lag_max_m);
  c_.lag_plan_s = any(path_detail::kPlanMargin * p.lag_max_s);
  c_.speed_max = len(p.speed_max_mps);
  c_.accel_max = len(p.accel_max_mps2);
  c_.jerk_max = len(p.jerk_max_mps3);
  c_.accel_n_max = len(p.accel_normal_max_mps2);
  c_.accel_floor = len(kPathCapabilityFloor * p.accel_max_mps2);
  c_.accel_n_floor = len(kPathCapabilityFloor * p.accel_normal_max_mps2);
  c_.brake_fraction = any(p.brake_fraction);
  c_.tau_v = any(p.tau_v_s);
  c_.k_pos = any(p.k_pos_per_s);
  c_.feedback_max = len(p.feedback_max_mps);
  c_.tau_k = any(p.tau_k_s);
  c_.prior = len(p.ref_prior_m);
  c_.c_min = per_len(p.curvature_min_per_m);
  c_.c_max = per_len(p.curvature_max_per_m);
  c_.deadband = len(p.deadband_mps);
  c_.input_limit = len(p.input_limit_mps);
  c_.position_limit = len(p.position_limit_m);
  c_.dt_min = any(p.dt_min_s);
  c_.dt_max = any(p.dt_max_s);
  c_.finish_distance = len(path_detail::kFinishDistanceM);
  c_.finish_speed = len(path_detail::kFinishSpeedMps);
  c_.smooth_s = any(p.smoothing_s);
  const double c13_hi = std::cbrt(p.curvature_max_per_m / L);
  c13_ref_ = any(std::cbrt(p.curvature_ref_per_m / L));
  c13_lo_ = any(std::cbrt(p.curvature_min_per_m / L));
  c13_hi_ = any(c13_hi);
  c_.k_max = any(p.speed_max_mps * L * c13_hi);
  // Double: the value the law was tuned with. Elsewhere: twice the clamp of K, which fits.
  c_.k_big = L == 1.0 ? any(path_detail::kPlanBigK) : any(2.0 * p.speed_max_mps * L * c13_hi);
  accel_eff_mps2_ = c_.accel_max;
  accel_normal_eff_mps2_ = c_.accel_n_max;
  cache_braking();
}

template <class A>
void BasicPathShaper<A>::cache_braking() noexcept {
  a_brake_mps2_ = c_.brake_fraction * Acc(accel_eff_mps2_);
  // Reaction of the braking curves: the tracker's lag plus the jerk ramp to a_b.
  brake_c_mps_ = Acc(a_brake_mps2_) * (Acc(c_.tau_v) + Acc(a_brake_mps2_) / Acc(c_.jerk_max));
}

template <class A>
void BasicPathShaper<A>::set_arm_capability(Num tangential_mps2, Num normal_mps2) noexcept {
  if (!params_valid_) {
    return;
  }
  const auto bound = [](Num capability, Num floor, Num parameter) -> Num {
    if (!A::finite(capability) || !(Acc(capability) > 0)) {
      return parameter;  // unknown: the parameter alone
    }
    return std::clamp<Acc>(capability, floor, parameter);
  };
  accel_eff_mps2_ = bound(tangential_mps2, c_.accel_floor, c_.accel_max);
  accel_normal_eff_mps2_ = bound(normal_mps2, c_.accel_n_floor, c_.accel_n_max);
  cache_braking();
}

template <class A>
bool BasicPathShaper<A>::set_params(const PathParams& p) noexcept {
  if (p.validate() != nullptr) {
    return false;
  }
  params_ = p;
  params_valid_ = true;
  cache_params();
  v_mps_ = std::min<Acc>(v_mps_, c_.speed_max);
  a_mps2_ = std::clamp<Acc>(a_mps2_, -Acc(c_.accel_max), c_.accel_max);
  return true;
}

template <class A>
void BasicPathShaper<A>::reset() noexcept {
  first_ = 0;
  count_ = 0;
  idle_ = true;
  has_hold_ = false;
  finishing_ = false;
  hold_x_m_ = hold_y_m_ = Num{};
  op_x_m_ = op_y_m_ = Num{};
  s_op_m_ = t_op_s_ = v_op_mps_ = Num{};
  sigma_m_ = v_mps_ = a_mps2_ = Num{};
  gain_k_ = Num{};
  speed_level_mps_ = Num{};
  k_num_ = k_num1_ = k_den_s_ = k_den1_s_ = k_prior_m_ = Num{};
}

template <class A>
auto BasicPathShaper<A>::at(std::size_t i) const noexcept -> const Sample& {
  return buf_[(first_ + i) % kPathBufferCapacity];
}

template <class A>
auto BasicPathShaper<A>::at(std::size_t i) noexcept -> Sample& {
  return buf_[(first_ + i) % kPathBufferCapacity];
}

template <class A>
void BasicPathShaper<A>::start_stroke(Num x_m, Num y_m) noexcept {
  first_ = 0;
  count_ = 0;
  op_x_m_ = x_m;
  op_y_m_ = y_m;
  s_op_m_ = Num{};
  t_op_s_ = Num{};
  sigma_m_ = Num{};
  v_mps_ = Num{};
  a_mps2_ = Num{};
  k_num_ = k_num1_ = Num{};
  k_den_s_ = k_den1_s_ = Num{};
  k_prior_m_ = c_.prior;
  finishing_ = false;
  idle_ = false;
  push_sample(x_m, y_m, Num{}, Num{});
}

template <class A>
void BasicPathShaper<A>::push_sample(Num x_m, Num y_m, Num s_m, Num t_s) noexcept {
  if (count_ == kPathBufferCapacity) {
    first_ = (first_ + 1) % kPathBufferCapacity;
    --count_;
  }
  Sample& n = buf_[(first_ + count_) % kPathBufferCapacity];
  n = Sample{x_m, y_m, s_m, t_s, Num(Acc(-1)), x_m, y_m, false, false};
  ++count_;
}

template <class A>
void BasicPathShaper<A>::push_operator(Num x_m, Num y_m, Acc ds_m, Acc t0_s, Acc t1_s) noexcept {
  // The polyline from the old head to (x, y) is ds long; samples go at every multiple of h of
  // arc inside it, stamped with the motion time interpolated over the tick.
  const Acc s0 = s_op_m_;
  const Acc s1 = s0 + ds_m;
  const Acc x0 = op_x_m_;
  const Acc y0 = op_y_m_;
  const Acc h = c_.h;
  if (ds_m > 0) {
    const Acc last_s = at(count_ - 1).s_m;
    long long n = static_cast<long long>(A::round_int(last_s / h)) + 1;
    for (Acc s = h * Acc(n); s <= s1; ++n, s = h * Acc(n)) {
      const Acc f = (s - s0) / ds_m;  // in (0, 1]: ds > 0
      push_sample(x0 + f * (Acc(x_m) - x0), y0 + f * (Acc(y_m) - y0), s, t0_s + f * (t1_s - t0_s));
    }
  }
  op_x_m_ = x_m;
  op_y_m_ = y_m;
  s_op_m_ = s1;
}

template <class A>
auto BasicPathShaper<A>::sample_c13(std::size_t i, Acc neutral) const noexcept -> Acc {
  const Acc c = at(i).c13;
  return c > 0 ? c : neutral;
}

template <class A>
std::size_t BasicPathShaper<A>::oldest_open(bool Sample::*final_flag) const noexcept {
  // The final samples are a prefix of the buffer: walk back over the open ones.
  std::size_t i = count_;
  while (i > 0 && !(at(i - 1).*final_flag)) {
    --i;
  }
  return i;
}

template <class A>
void BasicPathShaper<A>::smooth_open() noexcept {
  // Samples whose smoothing window is not complete yet, recomputed with what is known, oldest
  // first. The window of sample i is symmetric, +-m samples with triangular weights m+1-|j|
  // (relative to the sample itself): the largest m, at most the cap and the samples there are
  // on either side, whose ends lie within 2*smoothing_s of operator time. So it spans
  // smoothing_s of the operator's own travel each side, and it shrinks towards the head and the
  // stroke's start, which stay exact. Final once m no longer depends on samples still to come
  // (m below the samples ahead, or at the cap) and the sample before is final, so the final
  // samples are a prefix of the buffer.
  const std::size_t last = count_ - 1;
  const Acc span = 2 * Acc(c_.smooth_s);
  for (std::size_t i = oldest_open(&Sample::smooth_final); i < count_; ++i) {
    Sample& si = at(i);
    const std::size_t ahead = last - i;
    const std::size_t m_max = std::min({smooth_cap_samples_, i, ahead});
    std::size_t m = m_max;
    while (m > 0 && Acc(at(i + m).t_s) - at(i - m).t_s > span) {
      --m;
    }
    // The width between m and m+1 samples where 2*smoothing_s falls between their time spans,
    // so the window, and the smoothed point, change continuously along the path.
    Acc frac = 0;
    if (m < m_max) {
      const Acc span0 = Acc(at(i + m).t_s) - at(i - m).t_s;
      const Acc span1 = Acc(at(i + m + 1).t_s) - at(i - m - 1).t_s;  // > span >= span0
      frac = std::clamp<Acc>((span - span0) / (span1 - span0), 0, 1);
    }
    si.smooth_final = (m < ahead || m == smooth_cap_samples_) && (i == 0 || at(i - 1).smooth_final);
    // A chord much shorter than its arc: the window spans a sharp turn or a cusp. Narrow it
    // there, so the smoothing neither rounds the turn nor cuts the cusp's tip.
    while (m > 0) {
      const Acc cx = Acc(at(i + m).x_m) - at(i - m).x_m;
      const Acc cy = Acc(at(i + m).y_m) - at(i - m).y_m;
      const Acc arc = Acc(static_cast<long long>(2 * m)) * c_.h;
      if (A::hypot(cx, cy) >= A::lit(path_detail::kFoldChordRatio) * arc) {
        break;
      }
      --m;
      frac = 0;
    }
    // Triangle of half-width m: sum_j (m+1-j) d_j / (m+1)^2 with d_j the two offsets at +-j;
    // that of m+1 adds sum_{j<=m+1} d_j to the sum, over (m+2)^2.
    // The two offsets at +-j from sample i, summed, per axis.
    const auto offset_x = [&](std::size_t j) {
      return (Acc(at(i - j).x_m) - si.x_m) + (Acc(at(i + j).x_m) - si.x_m);
    };
    const auto offset_y = [&](std::size_t j) {
      return (Acc(at(i - j).y_m) - si.y_m) + (Acc(at(i + j).y_m) - si.y_m);
    };
    Acc sx = 0;
    Acc sy = 0;
    Acc dx = 0;
    Acc dy = 0;
    for (std::size_t j = 1; j <= m; ++j) {
      const Acc w = Acc(static_cast<long long>(m + 1 - j));
      const Acc ox = offset_x(j);
      const Acc oy = offset_y(j);
      sx += w * ox;
      sy += w * oy;
      dx += ox;
      dy += oy;
    }
    const Acc n0 = Acc(static_cast<long long>((m + 1) * (m + 1)));
    Acc ex = sx / n0;
    Acc ey = sy / n0;
    if (frac > 0) {
      dx += offset_x(m + 1);  // exists: m < m_max
      dy += offset_y(m + 1);
      const Acc n1 = Acc(static_cast<long long>((m + 2) * (m + 2)));
      ex += frac * ((sx + dx) / n1 - ex);
      ey += frac * ((sy + dy) / n1 - ey);
    }
    si.xs_m = Acc(si.x_m) + ex;
    si.ys_m = Acc(si.y_m) + ey;
  }
}

template <class A>
void BasicPathShaper<A>::update_curvatures() noexcept {
  // Open estimates are the samples whose chords end in a smoothed position still open (the last
  // half window past the smoothing's open end); recompute them with what is known.
  const std::size_t m_full = half_window_samples_;
  const std::size_t last = count_ - 1;
  for (std::size_t i = oldest_open(&Sample::final); i < count_; ++i) {  // the prefix rule
    Sample& si = at(i);
    const std::size_t ahead = last - i;
    const std::size_t m = std::min({m_full, i, ahead});
    // Final when its chords' ends are (and, so the final ones are a prefix, its predecessor).
    si.final = ahead >= m_full && at(i + m_full).smooth_final && (i == 0 || at(i - 1).final);
    if (m < 2) {
      si.c13 = Acc(-1);
      continue;
    }
    const bool closing = si.final;
    const Sample& sb = at(i - m);
    const Sample& sf = at(i + m);
    const Acc ux = Acc(si.xs_m) - sb.xs_m;
    const Acc uy = Acc(si.ys_m) - sb.ys_m;
    const Acc wx = Acc(sf.xs_m) - si.xs_m;
    const Acc wy = Acc(sf.ys_m) - si.ys_m;
    const Acc arc = Acc(static_cast<long long>(m)) * c_.h;
    Acc c = c_.c_max;
    // A chord much shorter than its arc: the path folds inside it (cusp, reversal).
    const Acc fold = A::lit(path_detail::kFoldChordRatio) * arc;
    if (A::hypot(ux, uy) >= fold && A::hypot(wx, wy) >= fold) {
      // Turning angle between the chords over arc m*h each side: exactly arc/R on a circle.
      c = A::turn(ux, uy, wx, wy) / arc;
    }
    c = std::clamp<Acc>(c, c_.c_min, c_.c_max);
    si.c13 = A::cbrt(c);
    if (closing) {
      // K from the operator's own recent path: the law's time over it, integral(C^(1/3) ds)/K,
      // equals the operator's time when K = sum(C^(1/3) ds) / sum(dt), both forgotten alike in
      // operator time (backward-Euler factor, in (0, 1)).
      // Two equal sections in cascade: a periodic stroke's ripple of K is attenuated by the
      // square of one section's, at the same mean delay as one section of twice the constant.
      const Acc dt_i = std::max<Acc>(Acc(si.t_s) - at(i - 1).t_s, 0);
      const Acc keep = Acc(c_.tau_k) / (Acc(c_.tau_k) + dt_i);
      k_num1_ = keep * k_num1_ + Acc(si.c13) * c_.h;
      k_den1_s_ = keep * k_den1_s_ + dt_i;
      k_num_ = keep * k_num_ + (1 - keep) * k_num1_;
      k_den_s_ = keep * k_den_s_ + (1 - keep) * k_den1_s_;
      k_prior_m_ = Acc(k_prior_m_) * keep;
    }
  }
}

template <class A>
auto BasicPathShaper<A>::c13_at(Acc s_m, Acc neutral) const noexcept -> Acc {
  if (count_ == 0) {
    return neutral;
  }
  const Acc f = (s_m - at(0).s_m) / c_.h;
  if (!(f > 0)) {
    return sample_c13(0, neutral);
  }
  const auto i0 = static_cast<std::size_t>(A::floor_int(f));
  if (i0 + 1 >= count_) {
    return sample_c13(count_ - 1, neutral);
  }
  const Acc w = f - Acc(static_cast<long long>(i0));
  return (1 - w) * sample_c13(i0, neutral) + w * sample_c13(i0 + 1, neutral);
}

template <class A>
void BasicPathShaper<A>::point_at(Acc s_m, Acc& x_m, Acc& y_m) const noexcept {
  if (count_ == 0) {
    x_m = op_x_m_;
    y_m = op_y_m_;
    return;
  }
  const Sample& back = at(count_ - 1);
  if (s_m >= back.s_m) {
    const Acc span = Acc(s_op_m_) - back.s_m;  // [0, h)
    const Acc w = span > A::lit(1e-12) ? std::clamp<Acc>((s_m - back.s_m) / span, 0, 1) : 1;
    x_m = back.xs_m + w * (Acc(op_x_m_) - back.xs_m);
    y_m = back.ys_m + w * (Acc(op_y_m_) - back.ys_m);
    return;
  }
  const Acc f = (s_m - at(0).s_m) / c_.h;
  if (!(f > 0)) {
    x_m = at(0).xs_m;
    y_m = at(0).ys_m;
    return;
  }
  const auto i0 = std::min(static_cast<std::size_t>(A::floor_int(f)), count_ - 2);
  const Acc w = std::clamp<Acc>(f - Acc(static_cast<long long>(i0)), 0, 1);
  const Sample& a = at(i0);
  const Sample& b = at(i0 + 1);
  x_m = a.xs_m + w * (Acc(b.xs_m) - a.xs_m);
  y_m = a.ys_m + w * (Acc(b.ys_m) - a.ys_m);
}

template <class A>
auto BasicPathShaper<A>::op_time_at(Acc s_m) const noexcept -> Acc {
  if (count_ == 0) {
    return t_op_s_;
  }
  const Sample& back = at(count_ - 1);
  if (s_m >= back.s_m) {
    const Acc span = Acc(s_op_m_) - back.s_m;
    const Acc w = span > A::lit(1e-12) ? std::clamp<Acc>((s_m - back.s_m) / span, 0, 1) : 1;
    return back.t_s + w * (Acc(t_op_s_) - back.t_s);
  }
  const Acc f = (s_m - at(0).s_m) / c_.h;
  if (!(f > 0)) {
    return at(0).t_s;
  }
  const auto i0 = std::min(static_cast<std::size_t>(A::floor_int(f)), count_ - 2);
  const Acc w = std::clamp<Acc>(f - Acc(static_cast<long long>(i0)), 0, 1);
  return at(i0).t_s + w * (Acc(at(i0 + 1).t_s) - at(i0).t_s);
}

template <class A>
bool BasicPathShaper<A>::time_wall(Acc age_s, Acc& s_wall_m, Acc& v_wall_mps) const noexcept {
  // Where the operator was age_s of motion time ago, and how fast that point moves. Behind the
  // oldest sample the wall is far behind the reference and does not act.
  const Acc t_wall = Acc(t_op_s_) - age_s;
  if (count_ == 0 || Acc(at(0).t_s) > t_wall) {
    return false;
  }
  std::size_t lo = 0;
  std::size_t hi = count_;  // at(lo).t <= t_wall < at(hi).t (hi == count_: the head)
  while (hi - lo > 1) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (Acc(at(mid).t_s) <= t_wall) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  const Sample& a = at(lo);
  const Acc sb = hi < count_ ? at(hi).s_m : s_op_m_;
  const Acc tb = hi < count_ ? at(hi).t_s : t_op_s_;
  const Acc dt = tb - a.t_s;
  if (!(dt > A::lit(1e-12))) {
    s_wall_m = sb;
    v_wall_mps = v_op_mps_;
    return true;
  }
  const Acc w = std::clamp<Acc>((t_wall - a.t_s) / dt, 0, 1);
  s_wall_m = a.s_m + w * (sb - a.s_m);
  v_wall_mps = finishing_ ? Acc(0) : (sb - a.s_m) / dt;
  return true;
}

template <class A>
auto BasicPathShaper<A>::braking_speed(Acc d_m) const noexcept -> Acc {
  // Largest speed, relative to a wall d ahead, from which braking at a_b after a reaction
  // (tau_v + a_b/jerk) stops at the wall: d = (v^2 + 2 c v) / (2 a_b). Odd in d.
  const Acc c = brake_c_mps_;
  const Acc v = A::sqrt(c * c + 2 * Acc(a_brake_mps2_) * A::abs(d_m)) - c;
  return d_m >= 0 ? v : -v;
}

template <class A>
auto BasicPathShaper<A>::braking_slope(Acc d_m) const noexcept -> Acc {
  // d(braking_speed)/dd = a_b / (|v| + c) > 0; c > 0.
  return Acc(a_brake_mps2_) / (A::abs(braking_speed(d_m)) + brake_c_mps_);
}

template <class A>
void BasicPathShaper<A>::rebase() noexcept {
  if (count_ == 0) {
    return;
  }
  if (Acc(s_op_m_) > A::lit(A::kArcRebase)) {
    const Acc shift = at(0).s_m;  // a multiple of h: the samples stay on the grid
    for (std::size_t i = 0; i < count_; ++i) {
      at(i).s_m = Acc(at(i).s_m) - shift;
    }
    s_op_m_ = Acc(s_op_m_) - shift;
    sigma_m_ = Acc(sigma_m_) - shift;
  }
  if (Acc(t_op_s_) > A::lit(A::kTimeRebase)) {
    const Acc shift = at(0).t_s;
    for (std::size_t i = 0; i < count_; ++i) {
      at(i).t_s = Acc(at(i).t_s) - shift;
    }
    t_op_s_ = Acc(t_op_s_) - shift;
  }
}

template <class A>
auto BasicPathShaper<A>::step(Num v_op_x_mps, Num v_op_y_mps, Num p_cmd_x_m, Num p_cmd_y_m,
                              Num dt_s) noexcept -> Output {
  A::clear_saturation();
  Output out = step_impl(v_op_x_mps, v_op_y_mps, p_cmd_x_m, p_cmd_y_m, dt_s);
  if (A::saturated()) {
    // SAFETY: an operation saturated (only possible outside the declared ranges): zero command,
    // the buffer dropped, as for a rejected input.
    const std::uint32_t flags = out.flags;
    reset();
    out = Output{};
    out.flags = flags | kPathOverflow | kPathIdle;
  }
  return out;
}

template <class A>
auto BasicPathShaper<A>::step_impl(Num v_op_x_mps, Num v_op_y_mps, Num p_cmd_x_m, Num p_cmd_y_m,
                                   Num dt_s) noexcept -> Output {
  Output out{};
  const Cached& p = c_;

  // SAFETY: boundary check. Anything non-finite or out of range is a fault: zero command, the
  // buffer dropped, and a clean start on the next good sample.
  if (!params_valid_ || !A::finite(v_op_x_mps) || !A::finite(v_op_y_mps) || !A::finite(p_cmd_x_m) ||
      !A::finite(p_cmd_y_m) || !A::finite(dt_s) || A::abs(v_op_x_mps) > p.input_limit ||
      A::abs(v_op_y_mps) > p.input_limit || A::abs(p_cmd_x_m) > p.position_limit ||
      A::abs(p_cmd_y_m) > p.position_limit) {
    reset();
    out.flags = kPathInputRejected | kPathIdle;
    return out;
  }
  Acc dt = dt_s;
  if (!(dt >= p.dt_min) || !(dt <= p.dt_max)) {
    dt = std::clamp<Acc>(dt, p.dt_min, p.dt_max);
    out.flags |= kPathDtClamped;
  }
  const Acc op_speed = A::hypot(v_op_x_mps, v_op_y_mps);
  const bool moving = op_speed >= p.deadband;

  if (idle_) {
    if (!moving) {
      // Hold the end point of the last stroke (nothing after a reset).
      Acc fx = 0;
      Acc fy = 0;
      if (has_hold_) {
        fx = p.k_pos * (Acc(hold_x_m_) - p_cmd_x_m);
        fy = p.k_pos * (Acc(hold_y_m_) - p_cmd_y_m);
        if (path_detail::cap_vector<A>(fx, fy, p.feedback_max)) {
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
    const Acc t0 = t_op_s_;
    t_op_s_ = Acc(t_op_s_) + dt;
    const Acc dx = Acc(v_op_x_mps) * dt;
    const Acc dy = Acc(v_op_y_mps) * dt;
    const std::size_t first_before = first_;
    push_operator(Acc(op_x_m_) + dx, Acc(op_y_m_) + dy, A::hypot(dx, dy), t0, t_op_s_);
    if (count_ == kPathBufferCapacity && first_ != first_before) {
      out.flags |= kPathBufferFull;
    }
    v_op_mps_ = op_speed;
    speed_level_mps_ =
        Acc(speed_level_mps_) + (dt / (Acc(p.tau_k) + dt)) * (op_speed - Acc(speed_level_mps_));
    smooth_open();
    update_curvatures();
  } else {
    finishing_ = true;
    v_op_mps_ = Num{};
    out.flags |= kPathFinishing;
  }
  // SAFETY: the buffer dropped samples the reference still needed: move it onto the buffer.
  if (count_ > 0 && Acc(sigma_m_) < at(0).s_m) {
    sigma_m_ = at(0).s_m;
    out.flags |= kPathBufferFull | kPathPositionClamped;
  }

  // K: the operator's own law constant over its recent path, with the prior (ref_prior_m of path
  // at curvature_ref, at the operator's speed level) in both sums. For an operator who already
  // follows the law it is that operator's K (idempotent); for a steady one, s_bar*<C^(1/3)>.
  // The prior's time is taken at the operator's current speed, not at s_bar: s_bar starts from
  // the first tick of a stroke (a stick still ramping up), and a prior timed at that speed held
  // K at a fraction of its value for seconds, the reference pinned at the lag bound meanwhile.
  const Acc level = std::max<Acc>(speed_level_mps_, p.deadband);
  const Acc prior_speed = moving ? std::max<Acc>(op_speed, p.deadband) : level;
  const Acc k_den = Acc(k_den_s_) + Acc(k_prior_m_) / prior_speed;
  Acc k_nom =
      k_den > 0 ? (Acc(k_num_) + Acc(k_prior_m_) * c13_ref_) / k_den : prior_speed * c13_ref_;
  k_nom = std::clamp<Acc>(k_nom, 0, p.k_max);
  // Unknown curvature (the first samples of a stroke): the curvature at which the law gives the
  // operator's speed level.
  const Acc neutral = std::clamp<Acc>(k_nom / level, c13_lo_, c13_hi_);

  const Acc sigma = sigma_m_;
  const Acc lag_now = Acc(s_op_m_) - sigma;
  const Acc v_hat = v_op_mps_;
  const Acc reserve_m = (v_hat * v_hat + 2 * Acc(brake_c_mps_) * v_hat) /
                        (2 * Acc(a_brake_mps2_));  // stop from v_hat

  // One pass over the known path ahead: the normal-acceleration look-ahead cap and, for the
  // horizon plan, the range of K that keeps the predicted lag inside the bounds at every sample
  // (law with constant K from here, operator holding v_hat).
  const bool plan = params_.plan == PathPlan::kHorizon && moving && v_hat > 0;
  Acc k_lo = 0;
  Acc k_hi = A::highest();
  Acc cap_normal = p.speed_max;
  {
    Acc s_prev = sigma;
    Acc c_prev = c13_at(sigma, neutral);
    Acc tau = 0;  // integral of C^(1/3) ds from sigma [m^(2/3)]
    const Acc s_first = count_ > 0 ? Acc(at(0).s_m) : Acc(0);
    const std::int64_t ahead = std::max<std::int64_t>(0, A::floor_int((sigma - s_first) / p.h) + 1);
    const auto first_ahead = static_cast<std::size_t>(ahead);
    for (std::size_t i = first_ahead; i <= count_; ++i) {
      const bool head = i == count_;
      const Acc s_i = head ? Acc(s_op_m_) : Acc(at(i).s_m);
      if (s_i <= s_prev) {
        continue;
      }
      const Acc c_i = head ? c_prev : sample_c13(i, neutral);
      const Acc t_i = head ? Acc(t_op_s_) : Acc(at(i).t_s);
      tau += (c_prev + c_i) * (s_i - s_prev) / 2;
      const Acc d_i = s_i - sigma;
      const Acc vn = A::sqrt(Acc(accel_normal_eff_mps2_) / (c_i * c_i * c_i));
      cap_normal = std::min<Acc>(cap_normal, A::sqrt(vn * vn + 2 * Acc(a_brake_mps2_) * d_i));
      if (plan && tau > 0) {
        const Acc behind_i = Acc(s_op_m_) - s_i;
        const Acc t_left = Acc(p.lag_plan_s) - (Acc(t_op_s_) - t_i);
        const Acc m_left = (Acc(p.lag_plan_m) - behind_i) / v_hat;
        k_lo = std::max<Acc>(k_lo, A::ratio_or(tau, t_left, p.k_big));
        k_lo = std::max<Acc>(k_lo, A::ratio_or(tau, m_left, p.k_big));
        const Acc early = (reserve_m - behind_i) / v_hat;
        if (early > 0) {
          k_hi = std::min<Acc>(k_hi, A::ratio_or(tau, early, p.k_big));
        }
      }
      s_prev = s_i;
      c_prev = c_i;
    }
  }
  Acc k = k_nom;
  if (plan) {
    k = std::min<Acc>(std::max<Acc>(k_nom, k_lo), k_hi);
    if (k != k_nom) {
      out.flags |= kPathPlanYielded;
    }
  }

  // The law at the reference, and its rate along the path (the path ahead is known) as the
  // tracker's feed-forward, so the speed follows the curvature without lag.
  const Acc c13_sig = c13_at(sigma, neutral);
  if (c13_sig <= Acc(c13_lo_) * A::lit(1.0 + 1e-12) ||
      c13_sig >= Acc(c13_hi_) * A::lit(1.0 - 1e-12)) {
    out.flags |= kPathCurvatureClamped;
  }
  Acc v_target = k / c13_sig;  // c13 >= curvature_min^(1/3) > 0
  const Acc grad = 2 * Acc(p.h);
  const Acc ahead_s = std::min<Acc>(sigma + grad, s_op_m_);
  const Acc dc13_ds =
      (c13_at(ahead_s, neutral) - c13_at(sigma - grad, neutral)) / (ahead_s - sigma + grad);
  Acc a_ff = -Acc(v_mps_) * k * dc13_ds / (c13_sig * c13_sig);

  // SAFETY: the guards. Floors keep the lag inside its bounds, caps keep the reference behind
  // the operator (able to stop if the operator stopped now) and inside the speed bounds. Caps
  // win. Each is a braking curve in the distance to its wall; its rate along the motion is the
  // feed-forward while it binds.
  const Acc floor_m = v_hat - braking_speed(Acc(p.lag_max) - lag_now);
  Acc floor_s = -1;
  Acc s_wall = -A::highest();
  Acc v_wall = 0;
  const bool has_wall = time_wall(p.lag_max_s, s_wall, v_wall);
  if (has_wall) {
    floor_s = v_wall - braking_speed(sigma - s_wall);
  }
  if (v_target < floor_m || v_target < floor_s) {
    if (floor_m >= floor_s) {
      out.flags |= kPathLagMetres;
      v_target = floor_m;
      a_ff = braking_slope(Acc(p.lag_max) - lag_now) * (v_hat - v_mps_);
    } else {
      out.flags |= kPathLagSeconds;
      v_target = floor_s;
      a_ff = braking_slope(sigma - s_wall) * (v_wall - v_mps_);
    }
  }
  const Acc cap_ahead = braking_speed(lag_now);
  if (v_target > cap_ahead) {
    v_target = cap_ahead;
    a_ff = braking_slope(lag_now) * (v_hat - v_mps_);
    out.flags |= kPathNotAhead;
  }
  // While the stick moves, the path's last samples are still open: a sample's smoothing is
  // final once the operator has gone about smoothing_s past it. The reference brakes against a
  // wall that far behind the operator, less the tracker's overshoot (the operator's speed times
  // tau_v and two ticks); the wall moves with the point where the operator was smoothing_s
  // ago. Soft: where it cannot hold, and within the last half window of the curvature (as
  // without smoothing), C is read from samples still open, which only costs accuracy. No fixed
  // distance: a slow, short correction moves the arm at once. A centred stick closes the path.
  if (moving) {
    Acc s_open = s_op_m_;
    Acc v_open = v_hat;
    if (!(Acc(c_.smooth_s) > 0) || time_wall(c_.smooth_s, s_open, v_open)) {
      const Acc to_known = s_open - v_hat * (Acc(p.tau_v) + 2 * dt) - sigma;
      const Acc cap_known = v_open + braking_speed(to_known);
      if (v_target > cap_known) {
        v_target = std::max<Acc>(cap_known, 0);
        a_ff = braking_slope(to_known) * (v_open - v_mps_);
        out.flags |= kPathNotAhead;
      }
    } else {
      v_target = 0;  // the stroke is younger than smoothing_s: nothing of it is final yet
      a_ff = 0;
      out.flags |= kPathNotAhead;
    }
  }
  if (v_target > cap_normal) {
    v_target = cap_normal;
    a_ff = 0;
    out.flags |= kPathSpeedLimited;
  }
  if (v_target < 0) {
    v_target = 0;
    a_ff = 0;
  }

  // Speed tracker: feed-forward plus first order at tau_v (backward Euler, stable for any dt),
  // then the acceleration and jerk bounds.
  const Acc accel_eff = accel_eff_mps2_;
  Acc a_des = a_ff + (v_target - v_mps_) / (Acc(p.tau_v) + dt);
  if (A::abs(a_des) > accel_eff) {
    a_des = std::clamp<Acc>(a_des, -accel_eff, accel_eff);
    out.flags |= kPathAccelLimited;
  }
  const Acc da_max = p.jerk_max * dt;
  Acc a_new = a_des;
  if (A::abs(a_des - a_mps2_) > da_max) {
    a_new = Acc(a_mps2_) + std::clamp<Acc>(a_des - a_mps2_, -da_max, da_max);
    out.flags |= kPathJerkLimited;
  }
  Acc v_new = Acc(v_mps_) + a_new * dt;
  if (v_new < 0) {
    v_new = 0;
    a_new = -Acc(v_mps_) / dt;
  } else if (v_new > p.speed_max) {
    v_new = p.speed_max;
    a_new = (v_new - v_mps_) / dt;
    out.flags |= kPathSpeedLimited;
  }
  Acc sigma_new = sigma + v_new * dt;

  // SAFETY: hard clamps, whatever the guards managed: never ahead of the operator, never beyond
  // lag_max_m or lag_max_s behind.
  if (sigma_new > s_op_m_) {
    sigma_new = s_op_m_;
    v_new = (sigma_new - sigma) / dt;
    a_new = (v_new - v_mps_) / dt;
    out.flags |= kPathNotAhead | kPathPositionClamped;
  }
  const Acc lo_m = Acc(s_op_m_) - p.lag_max;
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
  if (finishing_ && Acc(s_op_m_) - sigma_new < p.finish_distance && v_new < p.finish_speed) {
    sigma_new = s_op_m_;
    v_new = 0;
    a_new = 0;
    finished = true;
  }

  // Task velocity: the secant of the path over this tick (so an ideal follower stays on it)
  // plus the feedback from where the TCP is to where the reference was.
  Acc rx0 = 0;
  Acc ry0 = 0;
  Acc rx1 = 0;
  Acc ry1 = 0;
  point_at(sigma, rx0, ry0);
  point_at(sigma_new, rx1, ry1);
  Acc ffx = (rx1 - rx0) / dt;
  Acc ffy = (ry1 - ry0) / dt;
  if (path_detail::cap_vector<A>(ffx, ffy, p.speed_max)) {
    out.flags |= kPathSpeedLimited;
  }
  Acc fbx = p.k_pos * (rx0 - p_cmd_x_m);
  Acc fby = p.k_pos * (ry0 - p_cmd_y_m);
  if (path_detail::cap_vector<A>(fbx, fby, p.feedback_max)) {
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
  out.lag_m = Acc(s_op_m_) - sigma_new;
  out.lag_s = Acc(t_op_s_) - op_time_at(sigma_new);
  const Acc c13_ref_pt = c13_at(sigma_new, neutral);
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

  // Drop samples neither the reference (a curvature window behind it) nor the smoothing of the
  // open samples (a whole kernel behind the oldest) needs, then keep arc and time bounded.
  const Acc keep_from =
      std::min<Acc>(Acc(sigma_m_) - 2 * Acc(static_cast<long long>(half_window_samples_ + 1)) * p.h,
                    Acc(s_op_m_) - 2 * Acc(static_cast<long long>(smooth_cap_samples_ + 1)) * p.h);
  while (count_ > 2 && Acc(at(1).s_m) < keep_from) {
    first_ = (first_ + 1) % kPathBufferCapacity;
    --count_;
  }
  rebase();
  return out;
}

}  // namespace cr10::control
