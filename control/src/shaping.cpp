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

}  // namespace

template <typename T>
const char* ShapingParams<T>::validate() const noexcept {
  if (mode != ShapingMode::kDirect && mode != ShapingMode::kPaper &&
      mode != ShapingMode::kHumanized) {
    return "mode: not a known shaping mode";
  }
  if (!finite(alpha) || !(alpha > T(0)) || alpha > T(1)) {
    return "alpha: must be in (0, 1]";
  }
  if (!finite(deadband) || !(deadband > T(0)) || !(deadband < T(1))) {
    return "deadband: must be in (0, 1) units/s";
  }
  if (!finite(curvature_min) || !(curvature_min > T(0))) {
    return "curvature_min: must be > 0 1/unit";
  }
  if (!finite(curvature_max) || !(curvature_max > curvature_min)) {
    return "curvature_max: must be finite and > curvature_min";
  }
  if (!finite(curvature_ref) || curvature_ref < curvature_min || curvature_ref > curvature_max) {
    return "curvature_ref: must be in [curvature_min, curvature_max]";
  }
  if (!finite(gain_min) || !(gain_min > T(0)) || gain_min > T(1)) {
    return "gain_min: must be in (0, 1]";
  }
  if (!finite(gain_max) || gain_max < T(1) || gain_max > T(10)) {
    return "gain_max: must be in [1, 10]";
  }
  if (!finite(gain_rate_max) || !(gain_rate_max > T(0))) {
    return "gain_rate_max: must be > 0 1/s";
  }
  if (!finite(speed_max) || !(speed_max > T(0))) {
    return "speed_max: must be > 0 units/s";
  }
  if (!finite(tau_k_s) || tau_k_s < T(0) || tau_k_s > T(10)) {
    return "tau_k_s: must be in [0, 10] s";
  }
  if (!finite(dt_min_s) || !(dt_min_s > T(0))) {
    return "dt_min_s: must be > 0 s";
  }
  if (!finite(dt_max_s) || !(dt_max_s > dt_min_s) || dt_max_s > T(1)) {
    return "dt_max_s: must be in (dt_min_s, 1] s";
  }
  if (!finite(input_limit) || !(input_limit > T(0)) || input_limit > T(100)) {
    return "input_limit: must be in (0, 100] units/s";
  }
  return nullptr;
}

template <typename T>
Shaper<T>::Shaper(const ShapingParams<T>& p) noexcept
    : params_(p), params_valid_(p.validate() == nullptr) {
  reset();
}

template <typename T>
bool Shaper<T>::set_params(const ShapingParams<T>& p) noexcept {
  if (p.validate() != nullptr) {
    return false;
  }
  params_ = p;
  params_valid_ = true;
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
  speed_level_ = T(0);
  gain_ = params_valid_ ? std::clamp(T(1), params_.gain_min, params_.gain_max) : T(1);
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

  // Acceleration by finite difference, smoothed by the EMA. The first difference after a reset
  // seeds the EMA (a zero seed would read as a straight stroke and push the gain up).
  const bool first = !has_prev_;
  if (has_prev_) {
    const T ax = (vx - prev_vx_) / dt;
    const T ay = (vy - prev_vy_) / dt;
    const T w = seeded_ ? p.alpha : T(1);
    acc_x_ = w * ax + (T(1) - w) * acc_x_;
    acc_y_ = w * ay + (T(1) - w) * acc_y_;
    seeded_ = true;
    // Operator speed level s_bar; first-order low-pass, unconditionally stable for any dt.
    speed_level_ =
        p.tau_k_s > T(0) ? speed_level_ + (dt / (p.tau_k_s + dt)) * (speed - speed_level_) : speed;
  } else {
    acc_x_ = T(0);
    acc_y_ = T(0);
    speed_level_ = speed;
  }
  prev_vx_ = vx;
  prev_vy_ = vy;
  has_prev_ = true;

  // Heading rate w = |V x a|/|V|^2 [rad/s]; speed >= deadband > 0 so the divisions are guarded.
  const T cross = std::abs(vx * acc_y_ - vy * acc_x_);
  const T heading_rate = cross / (speed * speed);

  // The curvature the law sees: C_hat = w/|V| (direct, paper) or w/s_bar (humanized).
  const T level = p.mode == ShapingMode::kHumanized ? std::max(speed_level_, p.deadband) : speed;
  T curvature = heading_rate / level;
  if (!(curvature >= p.curvature_min) || !(curvature <= p.curvature_max)) {
    curvature = std::clamp(finite(curvature) ? curvature : p.curvature_max, p.curvature_min,
                           p.curvature_max);
    if (p.mode != ShapingMode::kDirect && !first) {
      out.flags |= kShapeCurvatureClamped;
    }
  }
  out.curvature = first ? T(0) : curvature;

  // No acceleration yet on the first sample after a reset: hold the gain (1 after a reset).
  T gain_target = first ? gain_ : T(1);
  switch (first ? ShapingMode::kDirect : p.mode) {
    case ShapingMode::kDirect:
      break;
    case ShapingMode::kPaper:
      gain_target = std::cbrt(p.curvature_ref / curvature);
      break;
    case ShapingMode::kHumanized:
      gain_target = (level / speed) * std::sqrt(p.curvature_ref / curvature);
      break;
  }
  if (!(gain_target >= p.gain_min) || !(gain_target <= p.gain_max)) {
    gain_target =
        std::clamp(finite(gain_target) ? gain_target : p.gain_min, p.gain_min, p.gain_max);
    out.flags |= kShapeGainClamped;
  }

  // SAFETY: the gain moves at most gain_rate_max*dt per sample, so a noisy curvature estimate
  // cannot step the output. It scales V, so it can never delay a stop.
  const T max_step = p.gain_rate_max * dt;
  const T delta = gain_target - gain_;
  if (delta > max_step) {
    gain_ += max_step;
    out.flags |= kShapeGainRateLimited;
  } else if (delta < -max_step) {
    gain_ -= max_step;
    out.flags |= kShapeGainRateLimited;
  } else {
    gain_ = gain_target;
  }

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
template class Shaper<double>;
template class Shaper<float>;

}  // namespace cr10::control
