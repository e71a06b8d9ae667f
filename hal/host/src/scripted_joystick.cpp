#include "hal_host/scripted_joystick.hpp"

#include "hal_host/xoshiro256.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace cr10::hal {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kStopPressS = 0.1;
constexpr std::size_t kArcNodes = 4096;
constexpr std::size_t kPeakSamples = 8192;
constexpr double kProgressStepS = 0.002;
constexpr std::size_t kMaxProgressNodes = std::size_t{1} << 20U;

// Minimum-jerk position profile on [0, 1] and its derivative.
double min_jerk(double x) {
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}
double min_jerk_rate(double x) {
  return 30.0 * x * x * (1.0 - x) * (1.0 - x);
}

// Cubic Hermite on [0, 1] with end values p0, p1 and end slopes m0, m1 (already scaled by h).
double hermite(double p0, double p1, double m0, double m1, double x) {
  const double x2 = x * x;
  const double x3 = x2 * x;
  return (2.0 * x3 - 3.0 * x2 + 1.0) * p0 + (x3 - 2.0 * x2 + x) * m0 + (-2.0 * x3 + 3.0 * x2) * p1 +
         (x3 - x2) * m1;
}

bool finite_in(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

}  // namespace

const char* to_string(Pattern pattern) noexcept {
  switch (pattern) {
    case Pattern::kEllipse:
      return "ellipse";
    case Pattern::kFigureEight:
      return "figure-eight";
    case Pattern::kSinusoid:
      return "sinusoid";
    case Pattern::kLine:
      return "line";
    case Pattern::kStopAndGo:
      return "stop-and-go";
  }
  return "?";
}

bool parse_pattern_name(std::string_view name, Pattern& out) {
  if (name == "ellipse") {
    out = Pattern::kEllipse;
  } else if (name == "figure-eight" || name == "infinity") {
    out = Pattern::kFigureEight;
  } else if (name == "sinusoid") {
    out = Pattern::kSinusoid;
  } else if (name == "line") {
    out = Pattern::kLine;
  } else if (name == "stop-and-go") {
    out = Pattern::kStopAndGo;
  } else {
    return false;
  }
  return true;
}

const char* to_string(SpeedProfile profile) noexcept {
  switch (profile) {
    case SpeedProfile::kConstant:
      return "constant";
    case SpeedProfile::kHarmonic:
      return "harmonic";
  }
  return "?";
}

bool parse_speed_profile(std::string_view name, SpeedProfile& out) {
  if (name == "constant") {
    out = SpeedProfile::kConstant;
  } else if (name == "harmonic") {
    out = SpeedProfile::kHarmonic;
  } else {
    return false;
  }
  return true;
}

bool validate(const PatternParams& p, std::string& error) {
  struct Check {
    const char* name;
    double value;
    double lo;
    double hi;
  };
  const Check checks[] = {
      {"size_x", p.size_x, 1e-9, 1e9},
      {"size_y", p.size_y, 0.0, 1e9},
      {"period_s", p.period_s, 0.05, 3600.0},
      {"duration_s", p.duration_s, 0.0, 86400.0},
      {"start_delay_s", p.start_delay_s, 0.0, 3600.0},
      {"ramp_s", p.ramp_s, 0.0, 60.0},
      {"peak_deflection", p.peak_deflection, 1e-6, 1.0},
      {"stop_fraction", p.stop_fraction, 0.0, 0.9},
      {"speed_variation", p.speed_variation, 0.0, 0.9},
      {"speed_variation_hz", p.speed_variation_hz, 1e-3, 10.0},
      {"tremor_rms", p.tremor_rms, 0.0, 0.2},
      {"tremor_low_hz", p.tremor_low_hz, 0.1, 100.0},
      {"tremor_high_hz", p.tremor_high_hz, 0.1, 100.0},
      {"quantization", p.quantization, 0.0, 0.1},
      {"deadzone", p.deadzone, 0.0, 0.5},
      {"disconnect_at_s", p.disconnect_at_s, -1e12, 1e12},
      {"release_deadman_at_s", p.release_deadman_at_s, -1e12, 1e12},
      {"press_stop_at_s", p.press_stop_at_s, -1e12, 1e12},
  };
  for (const Check& c : checks) {
    if (!finite_in(c.value, c.lo, c.hi)) {
      std::ostringstream s;
      s << "pattern parameter " << c.name << " = " << c.value << " is outside [" << c.lo << ", "
        << c.hi << "]";
      error = s.str();
      return false;
    }
  }
  if (p.tremor_high_hz < p.tremor_low_hz) {
    error = "pattern parameter tremor_high_hz is below tremor_low_hz";
    return false;
  }
  if (p.segments_per_lap < 1 || p.segments_per_lap > 64) {
    error = "pattern parameter segments_per_lap = " + std::to_string(p.segments_per_lap) +
            " is outside [1, 64]";
    return false;
  }
  if (2.0 * p.ramp_s > p.duration_s && p.duration_s > 0.0) {
    error = "pattern parameter ramp_s is longer than half of duration_s";
    return false;
  }
  return true;
}

ScriptedJoystick::ScriptedJoystick(const PatternParams& params, std::uint64_t seed)
    : params_(params), name_(std::string("pattern:") + to_string(params.pattern)) {
  params_valid_ = validate(params_, params_error_);

  // All random draws happen here, in a fixed order, whatever the parameters.
  Xoshiro256 rng(seed);
  double weight_sum = 0.0;
  for (Wave& w : rate_waves_) {
    w.amplitude = 0.2 + rng.uniform();
    w.omega_radps = kTwoPi * params_.speed_variation_hz * (0.5 + rng.uniform());
    w.phase_rad = kTwoPi * rng.uniform();
    weight_sum += w.amplitude;
  }
  for (Wave& w : rate_waves_) {
    w.amplitude /= weight_sum;  // sum of weights 1: the rate stays within 1 +- speed_variation
  }
  for (Wave* axis : {tremor_x_, tremor_y_}) {
    double power = 0.0;
    for (int i = 0; i < kTremorTerms; ++i) {
      Wave& w = axis[i];
      w.amplitude = rng.gaussian();
      w.omega_radps = kTwoPi * (params_.tremor_low_hz +
                                (params_.tremor_high_hz - params_.tremor_low_hz) * rng.uniform());
      w.phase_rad = kTwoPi * rng.uniform();
      power += 0.5 * w.amplitude * w.amplitude;
    }
    const double norm = power > 0.0 ? params_.tremor_rms / std::sqrt(power) : 0.0;
    for (int i = 0; i < kTremorTerms; ++i) {
      axis[i].amplitude *= norm;
    }
  }
  if (params_valid_) {
    build_tables();
  }
}

void ScriptedJoystick::path_at(double s, double& x, double& y, double& dx,
                               double& dy) const noexcept {
  const double a = params_.size_x;
  const double b = params_.size_y;
  switch (params_.pattern) {
    case Pattern::kEllipse:
    case Pattern::kStopAndGo:
      x = a * std::cos(s);
      y = b * std::sin(s);
      dx = -a * std::sin(s);
      dy = b * std::cos(s);
      return;
    case Pattern::kFigureEight:
      x = a * std::sin(s);
      y = b * std::sin(2.0 * s);
      dx = a * std::cos(s);
      dy = 2.0 * b * std::cos(2.0 * s);
      return;
    case Pattern::kSinusoid:
      x = a * s / kTwoPi;
      y = b * std::sin(s);
      dx = a / kTwoPi;
      dy = b * std::cos(s);
      return;
    case Pattern::kLine:
      x = a * std::sin(s);
      y = b * std::sin(s);
      dx = a * std::cos(s);
      dy = b * std::cos(s);
      return;
  }
  x = y = dx = dy = 0.0;
}

void ScriptedJoystick::build_tables() {
  // Arc length over one lap of s in [0, 2 pi], Simpson per node interval, normalized to [0, 1].
  arc_table_.assign(kArcNodes + 1, 0.0);
  auto speed = [this](double s) {
    double x = 0.0;
    double y = 0.0;
    double dx = 0.0;
    double dy = 0.0;
    path_at(s, x, y, dx, dy);
    return std::hypot(dx, dy);
  };
  const double ds = kTwoPi / static_cast<double>(kArcNodes);
  for (std::size_t i = 0; i < kArcNodes; ++i) {
    const double s0 = ds * static_cast<double>(i);
    arc_table_[i + 1] =
        arc_table_[i] + ds / 6.0 * (speed(s0) + 4.0 * speed(s0 + 0.5 * ds) + speed(s0 + ds));
  }
  lap_length_ = arc_table_.back();
  for (double& v : arc_table_) {
    v /= lap_length_;
  }

  // Progress (nominal seconds travelled) at fixed steps of motion time, Simpson per step.
  const double duration = params_.duration_s;
  progress_step_s_ = std::max(kProgressStepS, duration / static_cast<double>(kMaxProgressNodes));
  const auto steps = static_cast<std::size_t>(std::ceil(duration / progress_step_s_)) + 1;
  progress_table_.assign(steps + 1, 0.0);
  const double h = progress_step_s_;
  for (std::size_t i = 0; i < steps; ++i) {
    const double t = h * static_cast<double>(i);
    progress_table_[i + 1] =
        progress_table_[i] + h / 6.0 * (rate_at(t) + 4.0 * rate_at(t + 0.5 * h) + rate_at(t + h));
  }

  // Scale: the nominal (unmodulated) peak path speed maps to peak_deflection.
  double peak = 0.0;
  for (std::size_t i = 0; i < kPeakSamples; ++i) {
    double x = 0.0;
    double y = 0.0;
    double dx = 0.0;
    double dy = 0.0;
    shape_at(static_cast<double>(i) / static_cast<double>(kPeakSamples), x, y, dx, dy);
    peak = std::max(peak, std::hypot(dx, dy));
  }
  const double peak_path_speed = peak / params_.period_s;
  scale_ = peak_path_speed > 0.0 ? params_.peak_deflection / peak_path_speed : 0.0;
}

double ScriptedJoystick::rate_at(double t) const noexcept {
  const double duration = params_.duration_s;
  if (t < 0.0 || t > duration) {
    return 0.0;
  }
  double envelope = 1.0;
  const double ramp = params_.ramp_s;
  if (ramp > 0.0) {
    const double edge = std::min(t, duration - t);
    if (edge < ramp) {
      envelope = min_jerk(std::max(edge, 0.0) / ramp);
    }
  }
  double modulation = 0.0;
  for (const Wave& w : rate_waves_) {
    modulation += w.amplitude * std::cos(w.omega_radps * t + w.phase_rad);
  }
  return envelope * (1.0 + params_.speed_variation * modulation);
}

double ScriptedJoystick::progress_at(double t) const noexcept {
  if (t <= 0.0 || progress_table_.size() < 2) {
    return 0.0;
  }
  const double h = progress_step_s_;
  const double pos = t / h;
  auto i = static_cast<std::size_t>(pos);
  if (i >= progress_table_.size() - 1) {
    i = progress_table_.size() - 2;
  }
  const double t0 = h * static_cast<double>(i);
  const double x = std::clamp((t - t0) / h, 0.0, 1.0);
  return hermite(progress_table_[i], progress_table_[i + 1], rate_at(t0) * h, rate_at(t0 + h) * h,
                 x);
}

double ScriptedJoystick::phase_of_arc(double f, double& ds_df) const noexcept {
  // Inverse of the normalized arc length: binary search, then a cubic Hermite whose end slopes
  // are the exact ds/df = L / |p'(s)|, so s(f) is C1 and the heading has no kinks.
  const auto it = std::upper_bound(arc_table_.begin(), arc_table_.end(), f);
  std::size_t i =
      it == arc_table_.begin() ? 0 : static_cast<std::size_t>(it - arc_table_.begin()) - 1;
  if (i >= kArcNodes) {
    i = kArcNodes - 1;
  }
  const double ds = kTwoPi / static_cast<double>(kArcNodes);
  const double s0 = ds * static_cast<double>(i);
  const double f0 = arc_table_[i];
  const double df = arc_table_[i + 1] - f0;
  if (!(df > 0.0)) {
    ds_df = 0.0;
    return s0;
  }
  auto speed = [this](double s) {
    double x = 0.0;
    double y = 0.0;
    double dx = 0.0;
    double dy = 0.0;
    path_at(s, x, y, dx, dy);
    return std::max(std::hypot(dx, dy), 1e-12);  // these shapes have no point of zero speed
  };
  const double m0 = lap_length_ * df / speed(s0);
  const double m1 = lap_length_ * df / speed(s0 + ds);
  const double x = std::clamp((f - f0) / df, 0.0, 1.0);
  const double s = s0 + hermite(0.0, ds, m0, m1, x);
  ds_df = lap_length_ / speed(s);
  return s;
}

void ScriptedJoystick::shape_at(double u, double& x, double& y, double& dx_du,
                                double& dy_du) const noexcept {
  // u: progress in laps (segments for stop-and-go). Outputs the path position and d/du.
  const bool constant = params_.speed_profile == SpeedProfile::kConstant;
  double lap_u = u;
  double dlap_du = 1.0;
  if (params_.pattern == Pattern::kStopAndGo) {
    const double segment = std::floor(u);
    const double f = u - segment;
    const double go = 1.0 - params_.stop_fraction;
    double w = 1.0;
    double dw = 0.0;
    if (f < go) {
      w = min_jerk(f / go);
      dw = min_jerk_rate(f / go) / go;
    }
    const double n = static_cast<double>(params_.segments_per_lap);
    lap_u = (segment + w) / n;
    dlap_du = dw / n;
  }
  double s = 0.0;
  double ds_dlap = 0.0;
  if (params_.pattern == Pattern::kLine || !constant) {
    s = kTwoPi * lap_u;
    ds_dlap = kTwoPi;
  } else {
    const double lap = std::floor(lap_u);
    s = phase_of_arc(lap_u - lap, ds_dlap) + kTwoPi * lap;
  }
  double dx = 0.0;
  double dy = 0.0;
  path_at(s, x, y, dx, dy);
  if (params_.pattern == Pattern::kLine || !constant) {
    dx_du = dx * ds_dlap * dlap_du;
    dy_du = dy * ds_dlap * dlap_du;
  } else {
    // Constant speed: exact unit tangent times the lap length, so |d/dlap| == L exactly.
    const double norm = std::hypot(dx, dy);
    const double k = norm > 0.0 ? lap_length_ / norm : 0.0;
    dx_du = dx * k * dlap_du;
    dy_du = dy * k * dlap_du;
  }
}

PatternPoint ScriptedJoystick::reference_at(double t_s) const noexcept {
  PatternPoint p;
  if (!params_valid_) {
    return p;
  }
  const double tau = std::clamp(t_s - params_.start_delay_s, 0.0, params_.duration_s);
  p.moving = t_s >= params_.start_delay_s && t_s <= end_s();
  const double u = progress_at(tau) / params_.period_s;
  double dx = 0.0;
  double dy = 0.0;
  shape_at(u, p.x, p.y, dx, dy);
  if (p.moving) {
    const double du_dt = rate_at(tau) / params_.period_s;
    p.vx = scale_ * dx * du_dt;
    p.vy = scale_ * dy * du_dt;
  }
  return p;
}

DeviceStatus ScriptedJoystick::sample_at(double t_s, JoystickState& out) const noexcept {
  const double t = std::isfinite(t_s) && t_s > 0.0 ? t_s : 0.0;
  out.vx = 0.0F;
  out.vy = 0.0F;
  out.buttons = 0;
  if (!params_valid_) {
    out.connected = false;
    return DeviceStatus::kFault;
  }
  if (params_.disconnect_at_s >= 0.0 && t >= params_.disconnect_at_s) {
    out.connected = false;
    return DeviceStatus::kDisconnected;
  }
  out.connected = true;
  const bool released = params_.release_deadman_at_s >= 0.0 && t >= params_.release_deadman_at_s;
  if (t < end_s() && !released) {
    out.buttons |= kButtonDeadman;
  }
  if (params_.press_stop_at_s >= 0.0 && t >= params_.press_stop_at_s &&
      t < params_.press_stop_at_s + kStopPressS) {
    out.buttons |= kButtonStop;
  }

  const PatternPoint ref = reference_at(t);
  if (!ref.moving) {
    return DeviceStatus::kOk;
  }
  double vx = ref.vx;
  double vy = ref.vy;
  if (params_.tremor_rms > 0.0) {
    // The tremor fades in and out with the speed ramp, so the stick is quiet at rest.
    const double tau = t - params_.start_delay_s;
    double envelope = 1.0;
    const double edge = std::min(tau, params_.duration_s - tau);
    if (params_.ramp_s > 0.0 && edge < params_.ramp_s) {
      envelope = min_jerk(std::max(edge, 0.0) / params_.ramp_s);
    }
    double tx = 0.0;
    double ty = 0.0;
    for (int i = 0; i < kTremorTerms; ++i) {
      tx +=
          tremor_x_[i].amplitude * std::sin(tremor_x_[i].omega_radps * t + tremor_x_[i].phase_rad);
      ty +=
          tremor_y_[i].amplitude * std::sin(tremor_y_[i].omega_radps * t + tremor_y_[i].phase_rad);
    }
    vx += envelope * tx;
    vy += envelope * ty;
  }
  // What a gamepad mapping delivers: radial deadzone (rescaled), per-axis saturation, then the
  // axis resolution.
  if (params_.deadzone > 0.0) {
    const double m = std::hypot(vx, vy);
    if (m <= params_.deadzone) {
      vx = 0.0;
      vy = 0.0;
    } else {
      const double k = (m - params_.deadzone) / ((1.0 - params_.deadzone) * m);
      vx *= k;
      vy *= k;
    }
  }
  vx = std::clamp(vx, -1.0, 1.0);
  vy = std::clamp(vy, -1.0, 1.0);
  if (params_.quantization > 0.0) {
    vx = std::nearbyint(vx / params_.quantization) * params_.quantization;
    vy = std::nearbyint(vy / params_.quantization) * params_.quantization;
    vx = std::clamp(vx, -1.0, 1.0);
    vy = std::clamp(vy, -1.0, 1.0);
  }
  if (!std::isfinite(vx) || !std::isfinite(vy)) {
    vx = 0.0;
    vy = 0.0;
  }
  out.vx = static_cast<float>(vx);
  out.vy = static_cast<float>(vy);
  return DeviceStatus::kOk;
}

bool ScriptedJoystick::init(std::string& error) {
  if (!params_valid_) {
    error = params_error_;
    return false;
  }
  initialized_ = true;
  shut_down_ = false;
  started_ = false;
  sequence_ = 0;
  return true;
}

DeviceStatus ScriptedJoystick::read(std::int64_t now_ns, JoystickState& out) noexcept {
  if (shut_down_) {
    out = JoystickState{};
    out.receive_time_ns = now_ns;
    return DeviceStatus::kDisconnected;
  }
  if (!initialized_) {
    out = JoystickState{};
    return DeviceStatus::kNoData;
  }
  if (!started_) {
    started_ = true;
    t0_ns_ = now_ns;
  }
  const double t = static_cast<double>(now_ns - t0_ns_) * 1e-9;
  const DeviceStatus status = sample_at(t, out);
  out.receive_time_ns = now_ns;
  out.sequence = ++sequence_;
  return status;
}

void ScriptedJoystick::shutdown() noexcept {
  shut_down_ = true;
}

}  // namespace cr10::hal
