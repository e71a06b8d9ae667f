#include "control/path_shaping.hpp"

#include <cmath>
#include <limits>

#include "path_shaping_impl.hpp"

namespace cr10::control {

namespace {

constexpr double kH = kPathSampleSpacingM;

bool in_range(double v, double lo, double hi) noexcept {
  return std::isfinite(v) && v >= lo && v <= hi;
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
  if (!in_range(smoothing_s, 0.0, 0.2)) {
    return "smoothing_s: must be in [0, 0.2] s";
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
  const double needed =
      (lag_max_m + window_m + step_m) / kH + 2.0 * static_cast<double>(kPathSmoothMaxSamples) + 4.0;
  if (!(needed <= static_cast<double>(kPathBufferCapacity))) {
    return "lag_max_m: lag_max_m + window_m + one tick of travel exceed kPathBufferCapacity";
  }
  return nullptr;
}

bool PathArithDouble::finite(Num x) noexcept {
  return std::isfinite(x);
}
double PathArithDouble::abs(Acc x) noexcept {
  return std::abs(x);
}
double PathArithDouble::sqrt(Acc x) noexcept {
  return std::sqrt(x);
}
double PathArithDouble::cbrt(Acc x) noexcept {
  return std::cbrt(x);
}
double PathArithDouble::hypot(Acc x, Acc y) noexcept {
  return std::hypot(x, y);
}
double PathArithDouble::turn(Acc ux, Acc uy, Acc wx, Acc wy) noexcept {
  return std::atan2(std::abs(ux * wy - uy * wx), ux * wx + uy * wy);
}
std::int64_t PathArithDouble::floor_int(Acc x) noexcept {
  return static_cast<std::int64_t>(std::floor(x));
}
std::int64_t PathArithDouble::round_int(Acc x) noexcept {
  return static_cast<std::int64_t>(std::round(x));
}
double PathArithDouble::highest() noexcept {
  return std::numeric_limits<double>::infinity();
}

template class BasicPathShaper<PathArithDouble>;

}  // namespace cr10::control
