#include "control/shaping.hpp"

#include <algorithm>
#include <cmath>

namespace cr10::control {

const char* to_string(ShapingMode mode) noexcept {
  switch (mode) {
    case ShapingMode::kDirect:
      return "direct";
    case ShapingMode::kPaper:
      return "paper";
    case ShapingMode::kHumanized:
      return "humanized";
    case ShapingMode::kPath:
      return "path";
  }
  return "unknown";
}

bool parse_shaping_mode(std::string_view text, ShapingMode& out) noexcept {
  if (text == "direct") {
    out = ShapingMode::kDirect;
  } else if (text == "paper") {
    out = ShapingMode::kPaper;
  } else if (text == "humanized") {
    out = ShapingMode::kHumanized;
  } else if (text == "path") {
    out = ShapingMode::kPath;
  } else {
    return false;
  }
  return true;
}

namespace {

template <typename T>
bool finite(T v) noexcept {
  return std::isfinite(v);
}

template <typename T>
bool in_range(T v, T lo, T hi) noexcept {
  return finite(v) && v >= lo && v <= hi;
}

}  // namespace

template <typename T>
const char* ShapingParams<T>::validate() const noexcept {
  if (mode != ShapingMode::kDirect && mode != ShapingMode::kPaper &&
      mode != ShapingMode::kHumanized && mode != ShapingMode::kPath) {
    return "mode: not a known shaping mode";
  }
  // Ranges: the `shaping` table of the configuration (docs/configuration.md), closed intervals.
  if (!in_range(alpha, T(1e-4), T(1))) {
    return "alpha: must be in [0.0001, 1]";
  }
  if (!in_range(accel_tau_s, T(0), T(0.5))) {
    return "accel_tau_s: must be in [0, 0.5] s";
  }
  if (!in_range(deadband, T(1e-6), T(0.99))) {
    return "deadband: must be in [1e-06, 0.99] units/s";
  }
  if (!in_range(curvature_min, T(1e-6), T(1e5))) {
    return "curvature_min: must be in [1e-06, 1e+05] 1/unit";
  }
  if (!in_range(curvature_max, T(1e-5), T(1e6))) {
    return "curvature_max: must be in [1e-05, 1e+06] 1/unit";
  }
  if (!(curvature_max > curvature_min)) {
    return "curvature_max: must be > curvature_min";
  }
  if (!in_range(curvature_ref, T(1e-6), T(1e6))) {
    return "curvature_ref: must be in [1e-06, 1e+06] 1/unit";
  }
  if (curvature_ref < curvature_min || curvature_ref > curvature_max) {
    return "curvature_ref: must be in [curvature_min, curvature_max]";
  }
  if (!in_range(tau_ref_s, T(0.5), T(100))) {
    return "tau_ref_s: must be in [0.5, 100] s";
  }
  if (!in_range(ref_prior_path_units, T(1e-3), T(100))) {
    return "ref_prior_path_units: must be in [0.001, 100] units";
  }
  if (!in_range(gain_min, T(1e-3), T(1))) {
    return "gain_min: must be in [0.001, 1]";
  }
  if (!in_range(gain_max, T(1), T(10))) {
    return "gain_max: must be in [1, 10]";
  }
  if (!in_range(gain_rate_max, T(1e-3), T(1e4))) {
    return "gain_rate_max: must be in [0.001, 10000] 1/s";
  }
  if (!in_range(gain_accel_max, T(0), T(1e6))) {
    return "gain_accel_max: must be in [0, 1e+06] 1/s^2";
  }
  if (!in_range(speed_max, T(1e-3), T(100))) {
    return "speed_max: must be in [0.001, 100] units/s";
  }
  if (!in_range(tau_k_s, T(0), T(10))) {
    return "tau_k_s: must be in [0, 10] s";
  }
  if (!in_range(dt_min_s, T(1e-6), T(0.5))) {
    return "dt_min_s: must be in [1e-06, 0.5] s";
  }
  if (!in_range(dt_max_s, T(1e-5), T(1))) {
    return "dt_max_s: must be in [1e-05, 1] s";
  }
  if (!(dt_max_s > dt_min_s)) {
    return "dt_max_s: must be > dt_min_s";
  }
  if (!in_range(input_limit, T(1e-3), T(100))) {
    return "input_limit: must be in [0.001, 100] units/s";
  }
  return nullptr;
}

template <typename T>
Shaper<T>::Shaper(const ShapingParams<T>& p) noexcept
    : params_(p), params_valid_(p.validate() == nullptr) {
  cache_params();
  reset();
}

template <typename T>
void Shaper<T>::cache_params() noexcept {
  if (!params_valid_) {
    return;
  }
  ref_rsqrt_cfg_ = T(1) / std::sqrt(params_.curvature_ref);
  ref_rsqrt_lo_ = T(1) / std::sqrt(params_.curvature_max);
  ref_rsqrt_hi_ = T(1) / std::sqrt(params_.curvature_min);
}

template <typename T>
bool Shaper<T>::set_params(const ShapingParams<T>& p) noexcept {
  if (p.validate() != nullptr) {
    return false;
  }
  params_ = p;
  params_valid_ = true;
  cache_params();
  gain_ = std::clamp(gain_, p.gain_min, p.gain_max);
  return true;
}

template <typename T>
void Shaper<T>::reset() noexcept {
  has_prev_ = false;
  seeded_ = false;
  prev_vx_ = T(0);
  prev_vy_ = T(0);
  acc_x_ = T(0);
  acc_y_ = T(0);
  f1_x_ = T(0);
  f1_y_ = T(0);
  f2_x_ = T(0);
  f2_y_ = T(0);
  speed_level_ = T(0);
  ref_num_ = T(0);
  ref_den_ = T(0);
  ref_prior_ = params_valid_ ? params_.ref_prior_path_units : T(1);
  ref_eff_num_ = ref_rsqrt_cfg_;
  ref_eff_den_ = T(1);
  gain_rate_ = T(0);
  gain_ = params_valid_ ? std::clamp(T(1), params_.gain_min, params_.gain_max) : T(1);
}

template <typename T>
T Shaper<T>::curvature_ref() const noexcept {
  const T r = ref_eff_den_ / ref_eff_num_;
  return r * r;
}

template <typename T>
ShaperState<T> Shaper<T>::state() const noexcept {
  const bool lowpass = params_.accel_tau_s > T(0);
  const T ex = lowpass ? f2_x_ : prev_vx_;
  const T ey = lowpass ? f2_y_ : prev_vy_;
  const T cross = std::abs(ex * acc_y_ - ey * acc_x_);
  const T heading_rate = cross / std::max(ex * ex + ey * ey, params_.deadband * params_.deadband);
  return ShaperState<T>{f1_x_,        f1_y_,        f2_x_, f2_y_,      acc_x_,         acc_y_,
                        heading_rate, speed_level_, gain_, gain_rate_, curvature_ref()};
}

template <typename T>
ShapingOutput<T> Shaper<T>::step(T vx, T vy, T dt_s) noexcept {
  const ShapingParams<T>& p = params_;
  ShapingOutput<T> out{T(0), T(0), T(0), T(0), 0u};

  // SAFETY: boundary check. Anything non-finite or beyond the stick range is a fault: zero command,
  // flag, and a clean restart on the next good sample.
  if (!params_valid_ || !finite(vx) || !finite(vy) || !finite(dt_s) ||
      std::abs(vx) > p.input_limit || std::abs(vy) > p.input_limit) {
    out.flags |= kShapeInputRejected;
    reset();
    return out;
  }
  T dt = dt_s;
  if (!(dt >= p.dt_min_s) || !(dt <= p.dt_max_s)) {
    dt = std::clamp(dt, p.dt_min_s, p.dt_max_s);
    out.flags |= kShapeDtClamped;
  }

  // SAFETY: deadband. A released stick gives zero in this very sample in every mode, and the whole
  // history is dropped so the next stroke starts without a derivative spike.
  const T speed = std::hypot(vx, vy);
  if (!(speed >= p.deadband)) {
    out.flags |= kShapeDeadband;
    reset();
    return out;
  }

  // Acceleration by finite difference, smoothed by the EMA or by the critically damped low-pass.
  // The first difference after a reset seeds the estimator (a zero seed would read as a straight
  // stroke and push the gain up).
  const bool first = !has_prev_;
  const bool lowpass = p.accel_tau_s > T(0);
  const T tau_a = p.accel_tau_s;
  if (has_prev_) {
    const T ax = (vx - prev_vx_) / dt;
    const T ay = (vy - prev_vy_) / dt;
    if (lowpass) {
      if (seeded_) {
        // Backward-Euler sections, stable for any dt; a_hat is the exact rate of the output.
        const T k = dt / (tau_a + dt);
        f1_x_ += k * (vx - f1_x_);
        f1_y_ += k * (vy - f1_y_);
        acc_x_ = (f1_x_ - f2_x_) / (tau_a + dt);
        acc_y_ = (f1_y_ - f2_y_) / (tau_a + dt);
        f2_x_ += k * (f1_x_ - f2_x_);
        f2_y_ += k * (f1_y_ - f2_y_);
      } else {
        // Steady state of the cascade on a ramp of slope a: lags tau*a and 2*tau*a.
        acc_x_ = ax;
        acc_y_ = ay;
        f1_x_ = vx - tau_a * ax;
        f1_y_ = vy - tau_a * ay;
        f2_x_ = vx - T(2) * tau_a * ax;
        f2_y_ = vy - T(2) * tau_a * ay;
      }
    } else {
      const T w = seeded_ ? p.alpha : T(1);
      acc_x_ = w * ax + (T(1) - w) * acc_x_;
      acc_y_ = w * ay + (T(1) - w) * acc_y_;
    }
    seeded_ = true;
    // Operator speed level s_bar; first-order low-pass, unconditionally stable for any dt.
    speed_level_ =
        p.tau_k_s > T(0) ? speed_level_ + (dt / (p.tau_k_s + dt)) * (speed - speed_level_) : speed;
  } else {
    acc_x_ = T(0);
    acc_y_ = T(0);
    f1_x_ = vx;
    f1_y_ = vy;
    f2_x_ = vx;
    f2_y_ = vy;
    speed_level_ = speed;
  }
  prev_vx_ = vx;
  prev_vy_ = vy;
  has_prev_ = true;

  // Heading rate w = |V x a|/|V|^2 [rad/s], on V_f with the low-pass. speed >= deadband > 0, and
  // |V_f|^2 is bounded below by deadband^2, so the divisions are guarded.
  const T ex = lowpass ? f2_x_ : vx;
  const T ey = lowpass ? f2_y_ : vy;
  const T cross = std::abs(ex * acc_y_ - ey * acc_x_);
  const T heading_rate = cross / std::max(ex * ex + ey * ey, p.deadband * p.deadband);

  // The curvature the law sees: C_hat = w/|V| (direct, paper) or w/s_bar (humanized).
  const T level = p.mode == ShapingMode::kHumanized ? std::max(speed_level_, p.deadband) : speed;
  T curvature = heading_rate / level;
  if (!(curvature >= p.curvature_min) || !(curvature <= p.curvature_max)) {
    curvature = std::clamp(finite(curvature) ? curvature : p.curvature_max, p.curvature_min,
                           p.curvature_max);
    if (p.mode != ShapingMode::kDirect && p.mode != ShapingMode::kPath && !first) {
      out.flags |= kShapeCurvatureClamped;
    }
  }
  out.curvature = first ? T(0) : curvature;

  // No acceleration yet on the first sample after a reset: hold the gain (1 after a reset).
  T gain_target = first ? gain_ : T(1);
  switch (first ? ShapingMode::kDirect : p.mode) {
    case ShapingMode::kDirect:
    case ShapingMode::kPath:  // the path shaper retimes along the path; here g = 1
      break;
    case ShapingMode::kPaper:
      gain_target = std::cbrt(p.curvature_ref / curvature);
      break;
    case ShapingMode::kHumanized: {
      const T rsqrt_c = std::sqrt(T(1) / curvature);  // C^(-1/2), C >= curvature_min > 0
      if (p.curvature_ref_adaptive) {
        // Arc-length-weighted running mean sum(s_bar*C^(-1/2)*dt)/sum(s_bar*dt) = C_ref^(-1/2):
        // the mean of g*|V| equals the mean of s_bar, which is the operator's mean speed. s_bar
        // (not |V|) weights both sums, so the lag of s_bar at a stroke start (w/s_bar large) does
        // not bias the estimate. The prior is forgotten alike (backward-Euler factor, in (0, 1)
        // for any dt; the linear 1 - dt/tau_ref was measured to move the scribble's result).
        const T keep = p.tau_ref_s / (p.tau_ref_s + dt);
        ref_num_ = keep * ref_num_ + level * rsqrt_c * dt;
        ref_den_ = keep * ref_den_ + level * dt;
        ref_prior_ *= keep;
        T num = ref_num_ + ref_prior_ * ref_rsqrt_cfg_;
        const T den = ref_den_ + ref_prior_;  // > 0: the prior or a sample with s_bar > 0
        // C_ref in [curvature_min, curvature_max] <=> num/den in the reversed bounds; no division.
        if (!(num >= ref_rsqrt_lo_ * den)) {
          num = ref_rsqrt_lo_ * den;
        } else if (!(num <= ref_rsqrt_hi_ * den)) {
          num = ref_rsqrt_hi_ * den;
        }
        ref_eff_num_ = num;
        ref_eff_den_ = den;
      } else {
        ref_eff_num_ = ref_rsqrt_cfg_;
        ref_eff_den_ = T(1);
      }
      // g = (s_bar/|V|) * C^(-1/2) / C_ref^(-1/2), one division; |V| >= deadband, num > 0.
      gain_target = (level * rsqrt_c * ref_eff_den_) / (speed * ref_eff_num_);
      break;
    }
  }
#ifndef CR10_TEST_NO_GAIN_CLAMP  // only test_ranges_no_gain_clamp removes it (must trip the check)
  if (!(gain_target >= p.gain_min) || !(gain_target <= p.gain_max)) {
    gain_target =
        std::clamp(finite(gain_target) ? gain_target : p.gain_min, p.gain_min, p.gain_max);
    out.flags |= kShapeGainClamped;
  }
#endif

  // SAFETY: the gain moves at most gain_rate_max*dt per sample, so a noisy curvature estimate
  // cannot step the output; with gain_accel_max its rate changes by at most gain_accel_max*dt.
  // It scales V, so it can never delay a stop.
  T rate = (gain_target - gain_) / dt;
  if (p.gain_accel_max > T(0)) {
    const T max_change = p.gain_accel_max * dt;
    if (rate > gain_rate_ + max_change) {
      rate = gain_rate_ + max_change;
      out.flags |= kShapeGainAccelLimited;
    } else if (rate < gain_rate_ - max_change) {
      rate = gain_rate_ - max_change;
      out.flags |= kShapeGainAccelLimited;
    }
  }
  if (rate > p.gain_rate_max) {
    rate = p.gain_rate_max;
    out.flags |= kShapeGainRateLimited;
  } else if (rate < -p.gain_rate_max) {
    rate = -p.gain_rate_max;
    out.flags |= kShapeGainRateLimited;
  }
  const T gain_prev = gain_;
#ifndef CR10_TEST_NO_GAIN_CLAMP
  gain_ = std::clamp(gain_ + rate * dt, p.gain_min, p.gain_max);
#else
  gain_ = gain_ + rate * dt;
#endif
  gain_rate_ = (gain_ - gain_prev) / dt;

  T g = gain_;
  // SAFETY: output speed cap (keeps the direction of V).
  if (g * speed > p.speed_max) {
    g = p.speed_max / speed;
    out.flags |= kShapeSpeedCapped;
  }
  out.vx = g * vx;
  out.vy = g * vy;
  out.gain = g;
  return out;
}

template struct ShapingParams<double>;
template struct ShapingParams<float>;
template struct ShaperState<double>;
template struct ShaperState<float>;
template class Shaper<double>;
template class Shaper<float>;

}  // namespace cr10::control
