#include "analysis/operator_metrics.hpp"

#include <algorithm>
#include <cmath>

#include "estimation/savitzky_golay.hpp"

namespace cr10::analysis {
namespace {

std::vector<double> slice(const std::vector<double>& v, std::size_t first, std::size_t last) {
  return {v.begin() + static_cast<std::ptrdiff_t>(first),
          v.begin() + static_cast<std::ptrdiff_t>(last + 1)};
}

bool valid_range(std::size_t size, std::size_t first, std::size_t last) {
  return size > 0 && first <= last && last < size;
}

int odd_window(int w) {
  return w % 2 == 1 ? w : w + 1;
}

}  // namespace

TargetError target_error(const std::vector<double>& x_m, const std::vector<double>& y_m,
                         std::size_t first, std::size_t last, const TargetDistance& distance) {
  TargetError e;
  if (!distance || x_m.size() != y_m.size() || !valid_range(x_m.size(), first, last)) {
    return e;
  }
  double sum = 0.0;
  for (std::size_t i = first; i <= last; ++i) {
    const double d = distance(x_m[i], y_m[i]);
    if (!std::isfinite(d)) {
      return e;
    }
    sum += d;
    e.max_m = std::max(e.max_m, d);
  }
  e.n = last - first + 1;
  e.mean_m = sum / static_cast<double>(e.n);
  e.ok = true;
  return e;
}

OperatorEffort operator_effort(const std::vector<double>& t_s, const std::vector<double>& joy_vx,
                               const std::vector<double>& joy_vy, std::size_t first,
                               std::size_t last, const EffortOptions& options) {
  OperatorEffort e;
  if (joy_vx.size() != t_s.size() || joy_vy.size() != t_s.size() ||
      !valid_range(t_s.size(), first, last) || last - first < 2) {
    return e;
  }
  const std::vector<double> t = slice(t_s, first, last);
  if (!estimation::is_uniform(t, 0.01)) {
    return e;
  }
  const double dt = estimation::median_spacing(t);
  const estimation::SavitzkyGolay sg(odd_window(std::max(3, options.sg_window)), 2);
  const std::vector<double> ux = sg.apply(slice(joy_vx, first, last), dt, 0);
  const std::vector<double> uy = sg.apply(slice(joy_vy, first, last), dt, 0);
  const std::vector<double> rx = sg.apply(slice(joy_vx, first, last), dt, 1);
  const std::vector<double> ry = sg.apply(slice(joy_vy, first, last), dt, 1);
  const double h = options.reversal_hysteresis_per_s;
  double sq = 0.0;
  int side = 0;  // sign of the normal rate last seen beyond the hysteresis band
  for (std::size_t k = 0; k < t.size(); ++k) {
    sq += rx[k] * rx[k] + ry[k] * ry[k];
    const double m = std::hypot(ux[k], uy[k]);
    if (m < options.min_deflection) {
      continue;
    }
    const double r_n = (ux[k] * ry[k] - uy[k] * rx[k]) / m;
    const int now = r_n > h ? 1 : (r_n < -h ? -1 : 0);
    if (now != 0) {
      if (side != 0 && now != side) {
        ++e.reversals;
      }
      side = now;
    }
  }
  e.n = t.size();
  e.rate_rms_per_s = std::sqrt(sq / static_cast<double>(e.n));
  e.duration_s = t.back() - t.front();
  e.ok = std::isfinite(e.rate_rms_per_s);
  return e;
}

CommandLag command_lag(const std::vector<double>& t_s, const std::vector<double>& vx_mps,
                       const std::vector<double>& vy_mps, const std::vector<double>& tcp_x_m,
                       const std::vector<double>& tcp_y_m, std::size_t first, std::size_t last,
                       double max_lag_s, int sg_window, const CancelCheck& cancel) {
  CommandLag c;
  const std::size_t n_all = t_s.size();
  if (vx_mps.size() != n_all || vy_mps.size() != n_all || tcp_x_m.size() != n_all ||
      tcp_y_m.size() != n_all || !valid_range(n_all, first, last) || !(max_lag_s > 0.0)) {
    return c;
  }
  const std::vector<double> t = slice(t_s, first, last);
  if (t.size() < 3 || !estimation::is_uniform(t, 0.01)) {
    return c;
  }
  const double dt = estimation::median_spacing(t);
  const auto max_k = static_cast<std::size_t>(std::floor(max_lag_s / dt));
  if (t.size() < 2 * max_k + 3) {
    return c;
  }
  const estimation::SavitzkyGolay sg(odd_window(std::max(3, sg_window)), 2);
  const std::vector<double> wx = sg.apply(slice(tcp_x_m, first, last), dt, 1);
  const std::vector<double> wy = sg.apply(slice(tcp_y_m, first, last), dt, 1);
  const std::vector<double> ux = slice(vx_mps, first, last);
  const std::vector<double> uy = slice(vy_mps, first, last);
  // The same command samples (the first n - max_k) for every delay, so the correlations compare.
  const std::size_t m = t.size() - max_k;
  std::vector<double> corr(max_k + 1, 0.0);
  for (std::size_t k = 0; k <= max_k; ++k) {
    if (cancel_requested(cancel)) {
      c.cancelled = true;
      return c;
    }
    double dot = 0.0;
    double nu = 0.0;
    double nw = 0.0;
    for (std::size_t i = 0; i < m; ++i) {
      dot += ux[i] * wx[i + k] + uy[i] * wy[i + k];
      nu += ux[i] * ux[i] + uy[i] * uy[i];
      nw += wx[i + k] * wx[i + k] + wy[i + k] * wy[i + k];
    }
    if (!(nu > 0.0) || !(nw > 0.0)) {
      return c;
    }
    corr[k] = dot / std::sqrt(nu * nw);
  }
  const auto best =
      static_cast<std::size_t>(std::max_element(corr.begin(), corr.end()) - corr.begin());
  double offset = 0.0;
  if (best > 0 && best < max_k) {
    const double a = corr[best - 1];
    const double b = corr[best];
    const double d = corr[best + 1];
    const double den = a - 2.0 * b + d;
    if (den < 0.0) {
      offset = std::clamp(0.5 * (a - d) / den, -0.5, 0.5);
    }
  }
  c.lag_s = (static_cast<double>(best) + offset) * dt;
  c.correlation = corr[best];
  c.ok = std::isfinite(c.lag_s);
  return c;
}

}  // namespace cr10::analysis
