#pragma once
// Analytic operator inputs (joystick velocity series) for tests, demos and benchmarks of the
// shaping law, and integration of a velocity series to its path. Offline code (allocates).
#include <cstddef>
#include <vector>

namespace cr10::analysis {

//! A uniformly sampled velocity series: t_s [s], vx, vy [units/s].
struct VelocitySeries {
  std::vector<double> t_s;
  std::vector<double> vx;
  std::vector<double> vy;
};

//! A sampled planar path: t_s [s], x, y [units].
struct PathSeries {
  std::vector<double> t_s;
  std::vector<double> x;
  std::vector<double> y;
};

//! Ellipse x = a cos u, y = b sin u (counter-clockwise from (a, 0)) at constant speed, one loop
//! per period_s. @param a, b semi-axes [units] > 0; duration_s, dt_s [s] > 0 (samples at k*dt_s,
//! k = 0 .. round(duration_s/dt_s) - 1). The speed is perimeter/period_s.
[[nodiscard]] VelocitySeries constant_speed_ellipse(double a, double b, double period_s,
                                                    double duration_s, double dt_s);

//! 1:2 Lissajous figure-eight x = a sin u, y = b sin 2u at constant speed, one loop per period_s.
[[nodiscard]] VelocitySeries constant_speed_figure_eight(double a, double b, double period_s,
                                                         double duration_s, double dt_s);

//! Sinusoid y = amplitude * sin(2 pi x / wavelength), travelled along +x at constant speed
//! [units/s].
[[nodiscard]] VelocitySeries constant_speed_sinusoid(double amplitude, double wavelength,
                                                     double speed, double duration_s, double dt_s);

//! Harmonic ellipse path x = a cos(omega t), y = b sin(omega t): velocity (-a w sin, b w cos);
//! its path has beta = -1/3 exactly. @param omega_rad_s [rad/s].
[[nodiscard]] VelocitySeries harmonic_ellipse(double a, double b, double omega_rad_s,
                                              double duration_s, double dt_s);

//! The path executed by a velocity command held over each sample interval (zero-order hold):
//! p_0 = 0, p_{k+1} = p_k + v_k * (t_{k+1} - t_k). Same length and times as the input.
[[nodiscard]] PathSeries integrate_velocity(const std::vector<double>& t_s,
                                            const std::vector<double>& vx,
                                            const std::vector<double>& vy);

}  // namespace cr10::analysis
