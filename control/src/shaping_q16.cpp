#include "control/shaping_q16.hpp"

#include <fix16.h>

#include <cmath>
#include <limits>

namespace cr10::control {

namespace {

using q16::kOne;

constexpr std::uint64_t kQ16MaxU = 0x7FFFFFFFu;
constexpr std::int64_t kOneQ32 = std::int64_t{1} << 32;

[[nodiscard]] q16_t clamp_q(q16_t x, q16_t lo, q16_t hi) noexcept {
  return x < lo ? lo : (x > hi ? hi : x);
}

[[nodiscard]] q16_t abs_q(q16_t x) noexcept {
  return x < 0 ? -x : x;  // x != INT32_MIN (rejected at the boundary, never produced)
}

//! Q16 of a non-negative ratio of two values on the same scale.
[[nodiscard]] q16_t ratio_q16(std::int64_t num, std::int64_t den, bool& sat) noexcept {
  return static_cast<q16_t>(q16::ratio(static_cast<std::uint64_t>(num),
                                       static_cast<std::uint64_t>(den), 16u, kQ16MaxU, sat));
}

//! a * b >> 32 for a >= 0 (2^-32) and 0 <= b <= 2^32 (2^-32), without overflow.
[[nodiscard]] std::int64_t mul_q32(std::int64_t a, std::int64_t b) noexcept {
  const auto ua = static_cast<std::uint64_t>(a);
  const auto ub = static_cast<std::uint64_t>(b);
  const std::uint64_t hi = (ua >> 32u) * ub;
  const std::uint64_t lo = ((ua & 0xFFFFFFFFu) * ub + 0x80000000u) >> 32u;
  return static_cast<std::int64_t>(hi + lo);
}

[[nodiscard]] double fits(double bound) noexcept {
  return bound < 32767.0 ? bound : -1.0;
}

}  // namespace

const char* validate_q16(const ShapingParams<double>& p) noexcept {
  if (const char* e = p.validate(); e != nullptr) {
    return e;
  }
  // The derivations of control/signal_ranges.hpp, for these parameters.
  const double diff = 2.0 * p.input_limit / p.dt_min_s;
  const double f1 = p.input_limit + p.accel_tau_s * diff;
  const double f2 = p.input_limit + 2.0 * p.accel_tau_s * diff;
  const double acc = std::max(diff, (f1 + f2) / (p.accel_tau_s + p.dt_min_s));
  if (fits(diff) < 0.0 || fits(f2) < 0.0 || fits(acc) < 0.0) {
    return "input_limit/dt_min_s: finite differences or filter seeds exceed Q16.16";
  }
  if (fits(p.curvature_max * std::sqrt(2.0) * p.input_limit) < 0.0) {
    return "curvature_max: C_max*|V|max exceeds Q16.16 (heading-rate saturation argument)";
  }
  if (fits(p.curvature_ref / p.curvature_min) < 0.0) {
    return "curvature_ref/curvature_min: paper ratio exceeds Q16.16";
  }
  if (p.dt_min_s < 4.0 / 65536.0) {
    return "dt_min_s: below 4 LSB of Q16.16";
  }
  return nullptr;
}

ShaperQ16::ShaperQ16(const ShapingParams<double>& p) noexcept
    : params_(p), valid_(validate_q16(p) == nullptr) {
  cache_params();
  reset_state();
}

bool ShaperQ16::set_params(const ShapingParams<double>& p) noexcept {
  if (validate_q16(p) != nullptr) {
    return false;
  }
  params_ = p;
  valid_ = true;
  cache_params();
  gain_ = clamp_q(gain_, g_min_, g_max_);
  return true;
}

void ShaperQ16::cache_params() noexcept {
  if (!valid_) {
    return;
  }
  const ShapingParams<double>& p = params_;
  alpha_ = q16::from_double(p.alpha);
  tau_a_ = q16::from_double(p.accel_tau_s);
  deadband_ = q16::from_double(p.deadband);
  c_min_ = q16::from_double(p.curvature_min);
  c_max_ = q16::from_double(p.curvature_max);
  c_ref_ = q16::from_double(p.curvature_ref);
  tau_ref_ = q16::from_double(p.tau_ref_s);
  g_min_ = q16::from_double(p.gain_min);
  g_max_ = q16::from_double(p.gain_max);
  g_rate_ = q16::from_double(std::min(p.gain_rate_max, 30000.0));
  g_accel_ = q16::from_double(std::min(p.gain_accel_max, 30000.0));
  v_max_ = q16::from_double(std::min(p.speed_max, 30000.0));
  tau_k_ = q16::from_double(p.tau_k_s);
  dt_min_ = q16::from_double(p.dt_min_s);
  dt_max_ = q16::from_double(p.dt_max_s);
  v_limit_ = q16::from_double(p.input_limit);
  rsqrt_cfg_ = q16::from_double(1.0 / std::sqrt(p.curvature_ref));
  rsqrt_lo_ = q16::from_double(1.0 / std::sqrt(p.curvature_max));
  rsqrt_hi_ = q16::from_double(1.0 / std::sqrt(p.curvature_min));
  sqrt_ref_ = q16::from_double(std::sqrt(p.curvature_ref));
  db2_q32_ = static_cast<std::int64_t>(deadband_) * deadband_;
  prior_q32_ = static_cast<std::int64_t>(std::llround(p.ref_prior_path_units * 4294967296.0));
}

void ShaperQ16::reset() noexcept {
  reset_state();
}

void ShaperQ16::reset_state() noexcept {
  has_prev_ = false;
  seeded_ = false;
  prev_vx_ = prev_vy_ = 0;
  acc_x_ = acc_y_ = 0;
  f1_x_ = f1_y_ = f2_x_ = f2_y_ = 0;
  speed_level_ = 0;
  ref_num_ = ref_den_ = 0;
  ref_prior_ = valid_ ? prior_q32_ : kOneQ32;
  ref_eff_num_ = static_cast<std::int64_t>(rsqrt_cfg_) << 16u;
  ref_eff_den_ = kOneQ32;
  gain_rate_ = 0;
  gain_ = valid_ ? clamp_q(kOne, g_min_, g_max_) : kOne;
}

q16_t ShaperQ16::curvature_ref() const noexcept {
  bool sat = false;
  const q16_t r = ratio_q16(ref_eff_den_, ref_eff_num_, sat);  // C_ref^(1/2)
  return q16::mul(r, r, sat);
}

ShapingOutputQ16 ShaperQ16::step(q16_t vx, q16_t vy, q16_t dt_in) noexcept {
  const ShapingParams<double>& p = params_;
  ShapingOutputQ16 out{0, 0, 0, 0, 0u};

  // SAFETY: boundary check. The overflow marker or a value beyond the stick range: zero command,
  // flag, clean restart (the Q16 counterpart of NaN/Inf rejection).
  if (!valid_ || vx == fix16_overflow || vy == fix16_overflow || dt_in == fix16_overflow ||
      abs_q(vx) > v_limit_ || abs_q(vy) > v_limit_) {
    out.flags |= kShapeInputRejected;
    reset_state();
    return out;
  }
  q16_t dt = dt_in;
  if (dt < dt_min_ || dt > dt_max_) {
    dt = clamp_q(dt, dt_min_, dt_max_);
    out.flags |= kShapeDtClamped;
  }

  // SAFETY: deadband, compared on |V|^2 at 2^-32 (exact).
  const std::int64_t v2 = static_cast<std::int64_t>(vx) * vx + static_cast<std::int64_t>(vy) * vy;
  if (v2 < db2_q32_) {
    out.flags |= kShapeDeadband;
    reset_state();
    return out;
  }
  const auto speed = static_cast<q16_t>(q16::isqrt(static_cast<std::uint64_t>(v2)));

  bool sat = false;  // any saturation below: kShapeOverflow, zero output
  const bool first = !has_prev_;
  const bool lowpass = tau_a_ > 0;
  if (has_prev_) {
    const q16_t ax = q16::div(vx - prev_vx_, dt, sat);  // |dv| <= 2*input_limit: no wrap
    const q16_t ay = q16::div(vy - prev_vy_, dt, sat);
    if (lowpass) {
      const q16_t tau_dt = q16::add(tau_a_, dt, sat);
      if (seeded_) {
        const q16_t k = q16::div(dt, tau_dt, sat);
        f1_x_ = q16::add(f1_x_, q16::mul(k, vx - f1_x_, sat), sat);
        f1_y_ = q16::add(f1_y_, q16::mul(k, vy - f1_y_, sat), sat);
        acc_x_ = q16::div(f1_x_ - f2_x_, tau_dt, sat);
        acc_y_ = q16::div(f1_y_ - f2_y_, tau_dt, sat);
        f2_x_ = q16::add(f2_x_, q16::mul(k, f1_x_ - f2_x_, sat), sat);
        f2_y_ = q16::add(f2_y_, q16::mul(k, f1_y_ - f2_y_, sat), sat);
      } else {
        acc_x_ = ax;
        acc_y_ = ay;
        f1_x_ = q16::add(vx, -q16::mul(tau_a_, ax, sat), sat);
        f1_y_ = q16::add(vy, -q16::mul(tau_a_, ay, sat), sat);
        f2_x_ = q16::add(vx, -q16::mul(2 * tau_a_, ax, sat), sat);
        f2_y_ = q16::add(vy, -q16::mul(2 * tau_a_, ay, sat), sat);
      }
    } else {
      const q16_t w = seeded_ ? alpha_ : kOne;
      acc_x_ = q16::add(q16::mul(w, ax, sat), q16::mul(kOne - w, acc_x_, sat), sat);
      acc_y_ = q16::add(q16::mul(w, ay, sat), q16::mul(kOne - w, acc_y_, sat), sat);
    }
    seeded_ = true;
    if (tau_k_ > 0) {
      const q16_t k = q16::div(dt, q16::add(tau_k_, dt, sat), sat);
      speed_level_ = q16::add(speed_level_, q16::mul(k, speed - speed_level_, sat), sat);
    } else {
      speed_level_ = speed;
    }
  } else {
    acc_x_ = acc_y_ = 0;
    f1_x_ = f2_x_ = vx;
    f1_y_ = f2_y_ = vy;
    speed_level_ = speed;
  }
  prev_vx_ = vx;
  prev_vy_ = vy;
  has_prev_ = true;

  // Heading rate w = |e x a|/max(|e|^2, db^2), both at 2^-32 in int64, as a Q16 ratio. It
  // saturates only beyond 32767 rad/s, where C = w/level > 32767/|V|max > curvature_max
  // (validate_q16): the clamp below gives the exact result, so that is no overflow.
  const q16_t ex = lowpass ? f2_x_ : vx;
  const q16_t ey = lowpass ? f2_y_ : vy;
  std::int64_t cross =
      static_cast<std::int64_t>(ex) * acc_y_ - static_cast<std::int64_t>(ey) * acc_x_;
  cross = cross < 0 ? -cross : cross;
  std::int64_t e2 = static_cast<std::int64_t>(ex) * ex + static_cast<std::int64_t>(ey) * ey;
  e2 = e2 > db2_q32_ ? e2 : db2_q32_;
  bool w_big = false;
  const q16_t heading_rate = ratio_q16(cross, e2, w_big);

  const bool humanized = p.mode == ShapingMode::kHumanized;
  const q16_t level = humanized ? (speed_level_ > deadband_ ? speed_level_ : deadband_) : speed;
  bool c_big = w_big;
  q16_t curvature = w_big ? c_max_ : ratio_q16(heading_rate, level, c_big);
  if (c_big || curvature < c_min_ || curvature > c_max_) {
    curvature = c_big ? c_max_ : clamp_q(curvature, c_min_, c_max_);
    if (p.mode != ShapingMode::kDirect && p.mode != ShapingMode::kPath && !first) {
      out.flags |= kShapeCurvatureClamped;
    }
  }
  out.curvature = first ? 0 : curvature;

  q16_t gain_target = first ? gain_ : kOne;
  bool target_big = false;
  switch (first ? ShapingMode::kDirect : p.mode) {
    case ShapingMode::kDirect:
    case ShapingMode::kPath:
      break;
    case ShapingMode::kPaper: {
      // (C_ref/C)^(1/3): the ratio <= C_ref/C_min < 32768 (validate_q16); cbrt of x*2^48.
      const q16_t r = ratio_q16(c_ref_, curvature, sat);
      gain_target = static_cast<q16_t>(q16::icbrt(static_cast<std::uint64_t>(r) << 32u));
      break;
    }
    case ShapingMode::kHumanized: {
      // C^(-1/2) = sqrt(2^48/C_q16) in Q16; C >= curvature_min > 0.
      const auto rsqrt_c = static_cast<q16_t>(
          q16::isqrt((std::uint64_t{1} << 48u) / static_cast<std::uint64_t>(curvature)));
      const std::int64_t lvl_rs = static_cast<std::int64_t>(level) * rsqrt_c;  // 2^-32
      if (p.curvature_ref_adaptive) {
        const auto keep = static_cast<std::int64_t>(
            q16::ratio(static_cast<std::uint64_t>(tau_ref_),
                       static_cast<std::uint64_t>(tau_ref_) + static_cast<std::uint64_t>(dt), 32u,
                       std::uint64_t{1} << 32u, sat));
        ref_num_ = mul_q32(ref_num_, keep) + ((lvl_rs * dt + 0x8000) >> 16u);
        ref_den_ = mul_q32(ref_den_, keep) + static_cast<std::int64_t>(level) * dt;
        ref_prior_ = mul_q32(ref_prior_, keep);
        std::int64_t num = ref_num_ + ((ref_prior_ * rsqrt_cfg_ + 0x8000) >> 16u);
        const std::int64_t den = ref_den_ + ref_prior_;  // > 0: prior or level*dt > 0
        const std::int64_t lo = (den * rsqrt_lo_) >> 16u;
        const std::int64_t hi = (den * rsqrt_hi_) >> 16u;
        num = num < lo ? lo : (num > hi ? hi : num);
        ref_eff_num_ = num;
        ref_eff_den_ = den;
      } else {
        ref_eff_num_ = static_cast<std::int64_t>(rsqrt_cfg_) << 16u;
        ref_eff_den_ = kOneQ32;
      }
      // g = level*C^(-1/2)*C_ref^(1/2)/|V|: C_ref^(1/2) = den/num <= C_min^(-1/2)... in Q16.
      const q16_t sqrt_ref =
          p.curvature_ref_adaptive ? ratio_q16(ref_eff_den_, ref_eff_num_, sat) : sqrt_ref_;
      const std::int64_t numer = (lvl_rs >> 8u) * sqrt_ref;  // 2^-40, <= 2^51
      gain_target = ratio_q16(numer, static_cast<std::int64_t>(speed) << 24u, target_big);
      break;
    }
  }
  if (target_big || gain_target < g_min_ || gain_target > g_max_) {
    gain_target = target_big ? g_max_ : clamp_q(gain_target, g_min_, g_max_);
    out.flags |= kShapeGainClamped;
  }

  // SAFETY: gain rate (and acceleration) limit; |target - gain| <= gain_max <= 10.
  q16_t rate = q16::div(gain_target - gain_, dt, sat);
  if (g_accel_ > 0) {
    const q16_t max_change = q16::mul(g_accel_, dt, sat);
    const q16_t up = q16::add(gain_rate_, max_change, sat);
    const q16_t down = q16::add(gain_rate_, -max_change, sat);
    if (rate > up) {
      rate = up;
      out.flags |= kShapeGainAccelLimited;
    } else if (rate < down) {
      rate = down;
      out.flags |= kShapeGainAccelLimited;
    }
  }
  if (rate > g_rate_) {
    rate = g_rate_;
    out.flags |= kShapeGainRateLimited;
  } else if (rate < -g_rate_) {
    rate = -g_rate_;
    out.flags |= kShapeGainRateLimited;
  }
  const q16_t gain_prev = gain_;
  gain_ = clamp_q(q16::add(gain_, q16::mul(rate, dt, sat), sat), g_min_, g_max_);
  gain_rate_ = q16::div(gain_ - gain_prev, dt, sat);

  q16_t g = gain_;
  // SAFETY: output speed cap; g*|V| compared at 2^-32 (no rounding at the cap).
  if (static_cast<std::int64_t>(g) * speed > static_cast<std::int64_t>(v_max_) * kOne) {
    g = q16::div(v_max_, speed, sat);
    out.flags |= kShapeSpeedCapped;
  }
  if (sat) {
    // Never inside the declared range (tests/unit/control/test_shaping_q16.cpp); safe output.
    out.flags |= kShapeOverflow;
    reset_state();
    out.vx = out.vy = out.gain = 0;
    return out;
  }
  out.vx = q16::mul(g, vx, sat);
  out.vy = q16::mul(g, vy, sat);
  out.gain = g;
  return out;
}

}  // namespace cr10::control
