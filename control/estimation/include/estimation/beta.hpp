#pragma once
// Estimation of the speed-curvature power-law exponent beta in v = K * C^beta from a planar path
// (or from its velocity). Offline code: allocates, throws only std::bad_alloc.
//
// Pipeline (reference power-law.md, section 2.2):
//  1. Uniform time base: input that is not uniformly sampled (or when resample_dt_s > 0) is
//     linearly interpolated to a uniform step (resample_dt_s, else the median input spacing).
//  2. Derivatives: Savitzky-Golay smoothing-differentiation (sg_window samples, sg_order) or, with
//     smooth = false, plain central differences (one-sided at the ends).
//  3. Kinematics: v = |r'|, D = |x'y'' - y'x''|, C = D/v^3.
//  4. Selection, in this order: drop trim_fraction of the samples at each end (filter edges and
//     start-up transients); drop samples with v = 0, D = 0 or non-finite C (C = 0 has no log);
//     drop v < speed_threshold and v < speed_threshold_fraction * (peak v of the trimmed span);
//     keep C in [c_min, c_max]; then drop the lowest drop_low_c_fraction of the remaining C
//     (near-inflection samples have unbounded leverage in log C).
//  5. Fit: OLS of ln v on ln C with intercept -> beta, K = exp(intercept), R^2 of that v-form fit.
//     Sensitivity: least squares of v = K*C^beta on untransformed v (Levenberg-Marquardt on
//     (ln K, beta), seeded from OLS) -> beta_nonlinear, k_nonlinear.
// When var(ln v) is ~0 (constant speed) the slope is ~0 and R^2 is undefined; r2 is reported as 0.
#include <cstddef>
#include <limits>
#include <vector>

namespace cr10::estimation {

//! Options of the beta pipeline; defaults suit 100-250 Hz data of smooth strokes.
struct BetaOptions {
  double trim_fraction = 0.0;             //!< fraction of samples dropped at each end, [0, 0.45]
  double speed_threshold = 0.0;           //!< samples with v below this are dropped [units/s]
  double speed_threshold_fraction = 0.0;  //!< ... and below this fraction of the peak v, [0, 1)
  double c_min = 0.0;                     //!< lowest curvature kept [1/unit]
  double c_max = std::numeric_limits<double>::infinity();  //!< highest curvature kept [1/unit]
  double drop_low_c_fraction = 0.0;  //!< fraction of lowest-C samples dropped after the above
  int sg_window = 17;                //!< Savitzky-Golay window [samples], odd, > sg_order
  int sg_order = 4;                  //!< Savitzky-Golay polynomial degree
  bool smooth = true;                //!< false: central differences instead of Savitzky-Golay
  double resample_dt_s = 0.0;        //!< > 0: resample to this step [s]; 0: only if non-uniform
  bool nonlinear = true;             //!< also run the nonlinear fit
};

//! Result of a beta estimate. When ok is false, reason says why and the numbers are NaN/0.
struct BetaResult {
  double beta = std::numeric_limits<double>::quiet_NaN();  //!< OLS slope of ln v on ln C
  double r2 = 0.0;                                         //!< R^2 of the log-log fit
  std::size_t n = 0;                                       //!< samples used in the fit
  double k = std::numeric_limits<double>::quiet_NaN();     //!< K = exp(intercept) [units^(1+b)/s]
  double beta_nonlinear = std::numeric_limits<double>::quiet_NaN();  //!< LM fit on raw v
  double k_nonlinear = std::numeric_limits<double>::quiet_NaN();     //!< K of the LM fit
  std::size_t n_input = 0;  //!< samples after resampling, before selection
  bool ok = false;
  const char* reason = "not run";  //!< static text; "ok" when ok
};

//! Beta of a path sampled at times t_s [s] (strictly increasing) with positions x, y [units].
[[nodiscard]] BetaResult estimate_beta(const std::vector<double>& t_s, const std::vector<double>& x,
                                       const std::vector<double>& y,
                                       const BetaOptions& options = {});

//! Beta from a known velocity vx, vy [units/s] at times t_s [s]: the velocity is smoothed (if
//! options.smooth) and differentiated once for the acceleration; otherwise as estimate_beta.
[[nodiscard]] BetaResult estimate_beta_from_velocity(const std::vector<double>& t_s,
                                                     const std::vector<double>& vx,
                                                     const std::vector<double>& vy,
                                                     const BetaOptions& options = {});

//! Selection (step 4) and fit (step 5) from uniformly sampled derivatives of equal length.
[[nodiscard]] BetaResult beta_from_derivatives(const std::vector<double>& vx,
                                               const std::vector<double>& vy,
                                               const std::vector<double>& ax,
                                               const std::vector<double>& ay,
                                               const BetaOptions& options = {});

//! Fit only (step 5) on paired samples c > 0, v > 0; other pairs are skipped.
[[nodiscard]] BetaResult fit_power_law(const std::vector<double>& c, const std::vector<double>& v,
                                       bool nonlinear = true);

//! Central differences of y with step dt_s [s] (one-sided at the ends); same length as y.
[[nodiscard]] std::vector<double> central_difference(const std::vector<double>& y, double dt_s);

}  // namespace cr10::estimation
