#include "estimation/beta.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "estimation/savitzky_golay.hpp"

namespace cr10::estimation {

namespace {

constexpr std::size_t kMinSamples = 10;

BetaResult failed(const char* reason, std::size_t n_input = 0) {
  BetaResult r;
  r.reason = reason;
  r.n_input = n_input;
  return r;
}

// Checks the time base and returns the uniform step, resampling the signals when needed.
// Returns 0 (and sets reason) on bad input.
double uniform_time_base(const std::vector<double>& t_s, std::vector<double>& a,
                         std::vector<double>& b, const BetaOptions& options, const char*& reason) {
  if (t_s.size() != a.size() || t_s.size() != b.size()) {
    reason = "input vectors differ in length";
    return 0.0;
  }
  if (t_s.size() < kMinSamples) {
    reason = "too few samples";
    return 0.0;
  }
  for (std::size_t i = 0; i < t_s.size(); ++i) {
    if (!std::isfinite(t_s[i]) || !std::isfinite(a[i]) || !std::isfinite(b[i])) {
      reason = "non-finite sample";
      return 0.0;
    }
    if (i > 0 && !(t_s[i] > t_s[i - 1])) {
      reason = "time is not strictly increasing";
      return 0.0;
    }
  }
  double h = median_spacing(t_s);
  if (options.resample_dt_s > 0.0 || !is_uniform(t_s, 1e-6)) {
    if (options.resample_dt_s > 0.0) {
      h = options.resample_dt_s;
    }
    a = resample_linear(t_s, a, h);
    b = resample_linear(t_s, b, h);
  }
  return h;
}

std::vector<double> derivative(const std::vector<double>& y, double h, int order,
                               const BetaOptions& options) {
  if (options.smooth) {
    return SavitzkyGolay(options.sg_window, options.sg_order).apply(y, h, order);
  }
  std::vector<double> d = y;
  for (int i = 0; i < order; ++i) {
    d = central_difference(d, h);
  }
  return d;
}

const char* check_options(const BetaOptions& o) {
  if (!(o.trim_fraction >= 0.0 && o.trim_fraction <= 0.45)) {
    return "trim_fraction must be in [0, 0.45]";
  }
  if (!(o.speed_threshold >= 0.0) || !(o.speed_threshold_fraction >= 0.0) ||
      !(o.speed_threshold_fraction < 1.0)) {
    return "speed thresholds must be >= 0 (fraction < 1)";
  }
  if (!(o.c_min >= 0.0) || !(o.c_max > o.c_min)) {
    return "curvature range must satisfy 0 <= c_min < c_max";
  }
  if (!(o.drop_low_c_fraction >= 0.0 && o.drop_low_c_fraction < 1.0)) {
    return "drop_low_c_fraction must be in [0, 1)";
  }
  if (o.smooth && (o.sg_order < 2 || o.sg_window <= o.sg_order || o.sg_window % 2 == 0)) {
    return "Savitzky-Golay needs an odd window > order >= 2";
  }
  if (!(o.resample_dt_s >= 0.0)) {
    return "resample_dt_s must be >= 0";
  }
  return nullptr;
}

}  // namespace

std::vector<double> central_difference(const std::vector<double>& y, double dt_s) {
  std::vector<double> d(y.size(), 0.0);
  const std::size_t n = y.size();
  if (n < 2 || !(dt_s > 0.0)) {
    return d;
  }
  d[0] = (y[1] - y[0]) / dt_s;
  d[n - 1] = (y[n - 1] - y[n - 2]) / dt_s;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    d[i] = (y[i + 1] - y[i - 1]) / (2.0 * dt_s);
  }
  return d;
}

BetaResult fit_power_law(const std::vector<double>& c, const std::vector<double>& v,
                         bool nonlinear) {
  std::vector<double> lc;
  std::vector<double> lv;
  std::vector<double> cc;
  std::vector<double> vv;
  const std::size_t n_in = std::min(c.size(), v.size());
  for (std::size_t i = 0; i < n_in; ++i) {
    if (c[i] > 0.0 && v[i] > 0.0 && std::isfinite(c[i]) && std::isfinite(v[i])) {
      lc.push_back(std::log(c[i]));
      lv.push_back(std::log(v[i]));
      cc.push_back(c[i]);
      vv.push_back(v[i]);
    }
  }
  const std::size_t n = lc.size();
  if (n < kMinSamples) {
    return failed("too few samples after selection", n_in);
  }
  const double nd = static_cast<double>(n);
  double mx = 0.0;
  double my = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    mx += lc[i];
    my += lv[i];
  }
  mx /= nd;
  my /= nd;
  double sxx = 0.0;
  double syy = 0.0;
  double sxy = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dx = lc[i] - mx;
    const double dy = lv[i] - my;
    sxx += dx * dx;
    syy += dy * dy;
    sxy += dx * dy;
  }
  if (!(sxx > 1e-12 * nd)) {
    return failed("curvature does not vary: slope undefined", n_in);
  }
  BetaResult r;
  r.n = n;
  r.n_input = n_in;
  r.beta = sxy / sxx;
  r.k = std::exp(my - r.beta * mx);
  // Constant speed: var(ln v) ~ 0 makes R^2 0/0; report 0.
  r.r2 = syy > 1e-14 * nd ? (sxy * sxy) / (sxx * syy) : 0.0;
  r.ok = true;
  r.reason = "ok";

  if (nonlinear) {
    // Levenberg-Marquardt on p = (ln K, beta), residual v_i - exp(ln K + beta ln C_i).
    double lk = std::log(r.k);
    double b = r.beta;
    auto cost = [&](double lk_, double b_) {
      double s = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        const double e = vv[i] - std::exp(lk_ + b_ * lc[i]);
        s += e * e;
      }
      return s;
    };
    double f = cost(lk, b);
    double lambda = 1e-3;
    bool done = false;
    for (int it = 0; it < 200 && !done; ++it) {
      double j11 = 0.0;
      double j12 = 0.0;
      double j22 = 0.0;
      double g1 = 0.0;
      double g2 = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        const double m = std::exp(lk + b * lc[i]);
        const double e = vv[i] - m;
        const double d1 = m;
        const double d2 = m * lc[i];
        j11 += d1 * d1;
        j12 += d1 * d2;
        j22 += d2 * d2;
        g1 += d1 * e;
        g2 += d2 * e;
      }
      bool improved = false;
      for (int tries = 0; tries < 20 && !improved; ++tries) {
        const double a11 = j11 * (1.0 + lambda);
        const double a22 = j22 * (1.0 + lambda);
        const double det = a11 * a22 - j12 * j12;
        if (!(std::abs(det) > 0.0)) {
          lambda *= 10.0;
          continue;
        }
        const double s1 = (a22 * g1 - j12 * g2) / det;
        const double s2 = (a11 * g2 - j12 * g1) / det;
        const double f_new = cost(lk + s1, b + s2);
        if (std::isfinite(f_new) && f_new <= f) {
          const bool converged = std::abs(s1) < 1e-12 && std::abs(s2) < 1e-12;
          lk += s1;
          b += s2;
          const double df = f - f_new;
          f = f_new;
          lambda = std::max(lambda * 0.3, 1e-12);
          improved = true;
          if (converged || df <= 1e-15 * std::max(f, 1e-300)) {
            done = true;
          }
        } else {
          lambda *= 10.0;
        }
      }
      done = done || !improved;
    }
    r.beta_nonlinear = b;
    r.k_nonlinear = std::exp(lk);
  }
  return r;
}

BetaResult beta_from_derivatives(const std::vector<double>& vx, const std::vector<double>& vy,
                                 const std::vector<double>& ax, const std::vector<double>& ay,
                                 const BetaOptions& options) {
  if (const char* bad = check_options(options)) {
    return failed(bad);
  }
  const std::size_t n = vx.size();
  if (vy.size() != n || ax.size() != n || ay.size() != n) {
    return failed("derivative vectors differ in length");
  }
  const auto trim =
      static_cast<std::size_t>(std::floor(options.trim_fraction * static_cast<double>(n)));
  if (2 * trim >= n) {
    return failed("nothing left after trimming", n);
  }
  const std::size_t lo = trim;
  const std::size_t hi = n - trim;
  double peak = 0.0;
  for (std::size_t i = lo; i < hi; ++i) {
    peak = std::max(peak, std::hypot(vx[i], vy[i]));
  }
  const double v_min = std::max(options.speed_threshold, options.speed_threshold_fraction * peak);
  std::vector<double> c;
  std::vector<double> v;
  for (std::size_t i = lo; i < hi; ++i) {
    const double speed = std::hypot(vx[i], vy[i]);
    const double d = std::abs(vx[i] * ay[i] - vy[i] * ax[i]);
    if (!(speed > 0.0) || !(d > 0.0) || speed < v_min) {
      continue;
    }
    const double curv = d / (speed * speed * speed);
    if (!std::isfinite(curv) || curv < options.c_min || curv > options.c_max) {
      continue;
    }
    c.push_back(curv);
    v.push_back(speed);
  }
  if (options.drop_low_c_fraction > 0.0 && !c.empty()) {
    std::vector<double> sorted = c;
    const auto k = static_cast<std::size_t>(
        std::floor(options.drop_low_c_fraction * static_cast<double>(sorted.size())));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
    const double cut = sorted[k];
    std::vector<double> c2;
    std::vector<double> v2;
    for (std::size_t i = 0; i < c.size(); ++i) {
      if (c[i] >= cut) {
        c2.push_back(c[i]);
        v2.push_back(v[i]);
      }
    }
    c.swap(c2);
    v.swap(v2);
  }
  BetaResult r = fit_power_law(c, v, options.nonlinear);
  r.n_input = n;
  return r;
}

BetaResult estimate_beta(const std::vector<double>& t_s, const std::vector<double>& x,
                         const std::vector<double>& y, const BetaOptions& options) {
  if (const char* bad = check_options(options)) {
    return failed(bad);
  }
  std::vector<double> px = x;
  std::vector<double> py = y;
  const char* reason = "ok";
  const double h = uniform_time_base(t_s, px, py, options, reason);
  if (!(h > 0.0)) {
    return failed(reason, t_s.size());
  }
  return beta_from_derivatives(derivative(px, h, 1, options), derivative(py, h, 1, options),
                               derivative(px, h, 2, options), derivative(py, h, 2, options),
                               options);
}

BetaResult estimate_beta_from_velocity(const std::vector<double>& t_s,
                                       const std::vector<double>& vx, const std::vector<double>& vy,
                                       const BetaOptions& options) {
  if (const char* bad = check_options(options)) {
    return failed(bad);
  }
  std::vector<double> ux = vx;
  std::vector<double> uy = vy;
  const char* reason = "ok";
  const double h = uniform_time_base(t_s, ux, uy, options, reason);
  if (!(h > 0.0)) {
    return failed(reason, t_s.size());
  }
  std::vector<double> sx = options.smooth ? derivative(ux, h, 0, options) : ux;
  std::vector<double> sy = options.smooth ? derivative(uy, h, 0, options) : uy;
  return beta_from_derivatives(sx, sy, derivative(ux, h, 1, options), derivative(uy, h, 1, options),
                               options);
}

}  // namespace cr10::estimation
