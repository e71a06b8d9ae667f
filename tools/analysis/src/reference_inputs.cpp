#include "analysis/reference_inputs.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace cr10::analysis {

namespace {

struct Tangent {
  double dx;
  double dy;
};

std::size_t sample_count(double duration_s, double dt_s) {
  if (!(duration_s > 0.0) || !(dt_s > 0.0) || !std::isfinite(duration_s / dt_s)) {
    throw std::invalid_argument("reference input: duration and dt must be > 0");
  }
  return static_cast<std::size_t>(std::llround(duration_s / dt_s));
}

// Length of the curve u in [0, 2 pi) by Simpson's rule.
template <typename F>
double loop_length(F tangent) {
  constexpr int kN = 20000;
  const double h = 2.0 * std::numbers::pi / kN;
  double s = 0.0;
  for (int i = 0; i <= kN; ++i) {
    const Tangent t = tangent(i * h);
    const double w = (i == 0 || i == kN) ? 1.0 : (i % 2 == 1 ? 4.0 : 2.0);
    s += w * std::hypot(t.dx, t.dy);
  }
  return s * h / 3.0;
}

// Travels the curve with parameter u at constant speed: du/dt = speed/|p'(u)| (RK4 with substeps).
template <typename F>
VelocitySeries constant_speed(F tangent, double speed, double duration_s, double dt_s) {
  const std::size_t n = sample_count(duration_s, dt_s);
  VelocitySeries s;
  s.t_s.resize(n);
  s.vx.resize(n);
  s.vy.resize(n);
  auto rate = [&](double u) {
    const Tangent t = tangent(u);
    return speed / std::hypot(t.dx, t.dy);
  };
  constexpr int kSub = 8;
  const double h = dt_s / kSub;
  double u = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const Tangent t = tangent(u);
    const double norm = std::hypot(t.dx, t.dy);
    s.t_s[k] = static_cast<double>(k) * dt_s;
    s.vx[k] = speed * t.dx / norm;
    s.vy[k] = speed * t.dy / norm;
    for (int j = 0; j < kSub; ++j) {
      const double k1 = rate(u);
      const double k2 = rate(u + 0.5 * h * k1);
      const double k3 = rate(u + 0.5 * h * k2);
      const double k4 = rate(u + h * k3);
      u += h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0;
    }
  }
  return s;
}

}  // namespace

VelocitySeries constant_speed_ellipse(double a, double b, double period_s, double duration_s,
                                      double dt_s) {
  if (!(a > 0.0) || !(b > 0.0) || !(period_s > 0.0)) {
    throw std::invalid_argument("ellipse: semi-axes and period must be > 0");
  }
  auto tangent = [a, b](double u) { return Tangent{-a * std::sin(u), b * std::cos(u)}; };
  return constant_speed(tangent, loop_length(tangent) / period_s, duration_s, dt_s);
}

VelocitySeries constant_speed_figure_eight(double a, double b, double period_s, double duration_s,
                                           double dt_s) {
  if (!(a > 0.0) || !(b > 0.0) || !(period_s > 0.0)) {
    throw std::invalid_argument("figure-eight: sizes and period must be > 0");
  }
  auto tangent = [a, b](double u) { return Tangent{a * std::cos(u), 2.0 * b * std::cos(2.0 * u)}; };
  return constant_speed(tangent, loop_length(tangent) / period_s, duration_s, dt_s);
}

VelocitySeries constant_speed_sinusoid(double amplitude, double wavelength, double speed,
                                       double duration_s, double dt_s) {
  if (!(amplitude > 0.0) || !(wavelength > 0.0) || !(speed > 0.0)) {
    throw std::invalid_argument("sinusoid: amplitude, wavelength and speed must be > 0");
  }
  const double kw = 2.0 * std::numbers::pi / wavelength;
  auto tangent = [amplitude, kw](double u) {
    return Tangent{1.0, amplitude * kw * std::cos(kw * u)};
  };
  return constant_speed(tangent, speed, duration_s, dt_s);
}

VelocitySeries harmonic_ellipse(double a, double b, double omega_rad_s, double duration_s,
                                double dt_s) {
  const std::size_t n = sample_count(duration_s, dt_s);
  VelocitySeries s;
  s.t_s.resize(n);
  s.vx.resize(n);
  s.vy.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt_s;
    s.t_s[k] = t;
    s.vx[k] = -a * omega_rad_s * std::sin(omega_rad_s * t);
    s.vy[k] = b * omega_rad_s * std::cos(omega_rad_s * t);
  }
  return s;
}

PathSeries integrate_velocity(const std::vector<double>& t_s, const std::vector<double>& vx,
                              const std::vector<double>& vy) {
  if (vx.size() != t_s.size() || vy.size() != t_s.size()) {
    throw std::invalid_argument("integrate_velocity: vectors differ in length");
  }
  PathSeries p;
  p.t_s = t_s;
  p.x.assign(t_s.size(), 0.0);
  p.y.assign(t_s.size(), 0.0);
  for (std::size_t k = 1; k < t_s.size(); ++k) {
    const double dt = t_s[k] - t_s[k - 1];
    p.x[k] = p.x[k - 1] + vx[k - 1] * dt;
    p.y[k] = p.y[k - 1] + vy[k - 1] * dt;
  }
  return p;
}

}  // namespace cr10::analysis
