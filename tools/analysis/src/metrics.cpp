#include "analysis/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "analysis/polyline_distance.hpp"
#include "estimation/percentile.hpp"
#include "estimation/savitzky_golay.hpp"

namespace cr10::analysis {
namespace {

// dy/dt on the samples [first, last]: central differences on the time stamps, one-sided at the
// ends of the window.
std::vector<double> rate_central(const std::vector<double>& t, const std::vector<double>& y,
                                 std::size_t first, std::size_t last) {
  std::vector<double> r;
  r.reserve(last - first + 1);
  for (std::size_t i = first; i <= last; ++i) {
    const std::size_t a = i > first ? i - 1 : i;
    const std::size_t b = i < last ? i + 1 : i;
    const double dt = t[b] - t[a];
    r.push_back(dt > 0.0 ? (y[b] - y[a]) / dt : 0.0);
  }
  return r;
}

std::vector<double> slice(const std::vector<double>& v, std::size_t first, std::size_t last) {
  return {v.begin() + static_cast<std::ptrdiff_t>(first),
          v.begin() + static_cast<std::ptrdiff_t>(last + 1)};
}

// The intended path of path_fidelity: the stick integrated at k_v from the measured TCP at the
// stroke's onset (the last sample before the window with the stick at rest). False when the
// inputs do not fit together (no window, unequal lengths, k_v not finite).
bool intended_path(const std::vector<double>& t_s, const std::vector<double>& x_m,
                   const std::vector<double>& y_m, const std::vector<double>& joy_vx,
                   const std::vector<double>& joy_vy, double k_v_mps,
                   const estimation::MotionWindow& window, std::size_t& onset,
                   std::vector<double>& ix, std::vector<double>& iy) {
  const std::size_t n = t_s.size();
  if (!window.found || window.last >= n || x_m.size() != n || y_m.size() != n ||
      joy_vx.size() != n || joy_vy.size() != n || !std::isfinite(k_v_mps)) {
    return false;
  }
  onset = window.first;
  while (onset > 0 && (joy_vx[onset] != 0.0 || joy_vy[onset] != 0.0)) {
    --onset;
  }
  ix.reserve(n - onset);
  iy.reserve(n - onset);
  double px = x_m[onset];
  double py = y_m[onset];
  ix.push_back(px);
  iy.push_back(py);
  for (std::size_t k = onset + 1; k < n; ++k) {
    const double dt = t_s[k] - t_s[k - 1];
    px += k_v_mps * joy_vx[k - 1] * dt;
    py += k_v_mps * joy_vy[k - 1] * dt;
    ix.push_back(px);
    iy.push_back(py);
  }
  return true;
}

}  // namespace

TorqueRateMetrics torque_rate_metrics(const std::vector<double>& t_s,
                                      const std::array<std::vector<double>, kLogJoints>& tau_nm,
                                      std::size_t first, std::size_t last, int sg_window) {
  TorqueRateMetrics m;
  if (t_s.empty() || last >= t_s.size() || first > last) {
    return m;
  }
  for (const auto& col : tau_nm) {
    if (col.size() != t_s.size()) {
      return m;
    }
  }
  const std::size_t n = last - first + 1;
  m.n = n;
  std::array<std::vector<double>, kLogJoints> rate;
  for (std::size_t j = 0; j < kLogJoints; ++j) {
    if (sg_window > 2 && n >= 3) {
      const std::vector<double> ts = slice(t_s, first, last);
      const double dt = estimation::median_spacing(ts);
      const int w = sg_window % 2 == 1 ? sg_window : sg_window + 1;
      rate[j] = dt > 0.0
                    ? estimation::SavitzkyGolay(w, 2).apply(slice(tau_nm[j], first, last), dt, 1)
                    : std::vector<double>(n, 0.0);
    } else {
      rate[j] = rate_central(t_s, tau_nm[j], first, last);
    }
  }
  double sum_sq_signed = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    double s = 0.0;
    for (std::size_t j = 0; j < kLogJoints; ++j) {
      s += rate[j][k];
    }
    sum_sq_signed += s * s;
  }
  m.rms_signed_sum_nmps = std::sqrt(sum_sq_signed / static_cast<double>(n));
  for (std::size_t j = 0; j < kLogJoints; ++j) {
    double peak = 0.0;
    double sq = 0.0;
    for (double r : rate[j]) {
      peak = std::max(peak, std::abs(r));
      sq += r * r;
    }
    m.peak_abs_nmps[j] = peak;
    m.rms_nmps[j] = std::sqrt(sq / static_cast<double>(n));
    m.sum_peak_abs_nmps += peak;
    m.sum_joint_rms_nmps += m.rms_nmps[j];
  }
  return m;
}

PathFidelity path_fidelity(const std::vector<double>& t_s, const std::vector<double>& x_m,
                           const std::vector<double>& y_m, const std::vector<double>& joy_vx,
                           const std::vector<double>& joy_vy, double k_v_mps,
                           const estimation::MotionWindow& window, const CancelCheck& cancel) {
  PathFidelity f;
  std::vector<double> ix;
  std::vector<double> iy;
  if (!intended_path(t_s, x_m, y_m, joy_vx, joy_vy, k_v_mps, window, f.onset, ix, iy)) {
    return f;
  }
  // A NaN or Inf in the intended path stays to its end.
  bool finite = std::isfinite(ix.front()) && std::isfinite(iy.front()) &&
                std::isfinite(ix.back()) && std::isfinite(iy.back());
  for (std::size_t i = window.first; i <= window.last && finite; ++i) {
    finite = std::isfinite(x_m[i]) && std::isfinite(y_m[i]);
  }
  if (!finite) {
    // The index needs finite boxes; the brute force defines what a NaN does to the minimum.
    return path_fidelity_brute_force(t_s, x_m, y_m, joy_vx, joy_vy, k_v_mps, window);
  }
  const PolylineDistance intended(std::move(ix), std::move(iy));
  double sum = 0.0;
  std::size_t count = 0;
  std::size_t hint = window.first - f.onset;  // the intended point of the same tick
  for (std::size_t i = window.first; i <= window.last; ++i) {
    if ((i - window.first) % kCancelCheckInterval == 0 && cancel_requested(cancel)) {
      f.cancelled = true;
      return f;
    }
    const double best = intended.distance(x_m[i], y_m[i], hint);
    sum += best;
    f.max_m = std::max(f.max_m, best);
    ++count;
  }
  f.mean_m = count > 0 ? sum / static_cast<double>(count) : 0.0;
  f.ok = count > 0;
  return f;
}

PathFidelity path_fidelity_brute_force(const std::vector<double>& t_s,
                                       const std::vector<double>& x_m,
                                       const std::vector<double>& y_m,
                                       const std::vector<double>& joy_vx,
                                       const std::vector<double>& joy_vy, double k_v_mps,
                                       const estimation::MotionWindow& window) {
  PathFidelity f;
  std::vector<double> ix;
  std::vector<double> iy;
  if (!intended_path(t_s, x_m, y_m, joy_vx, joy_vy, k_v_mps, window, f.onset, ix, iy)) {
    return f;
  }
  double sum = 0.0;
  std::size_t count = 0;
  for (std::size_t i = window.first; i <= window.last; ++i) {
    double best = std::numeric_limits<double>::infinity();
    if (ix.size() == 1) {
      best = std::hypot(x_m[i] - ix[0], y_m[i] - iy[0]);
    }
    for (std::size_t k = 1; k < ix.size(); ++k) {
      best = std::min(best,
                      point_segment_distance_m(x_m[i], y_m[i], ix[k - 1], iy[k - 1], ix[k], iy[k]));
    }
    sum += best;
    f.max_m = std::max(f.max_m, best);
    ++count;
  }
  f.mean_m = count > 0 ? sum / static_cast<double>(count) : 0.0;
  f.ok = count > 0;
  return f;
}

LatencyStats latency_stats(const std::vector<double>& latency_ns) {
  LatencyStats s;
  std::vector<double> v;
  v.reserve(latency_ns.size());
  for (double x : latency_ns) {
    if (std::isfinite(x) && x >= 0.0) {
      v.push_back(x);
    }
  }
  s.n = v.size();
  if (v.empty()) {
    return s;
  }
  s.median_ns = estimation::nearest_rank(v, 0.5);
  s.p99_ns = estimation::nearest_rank(v, 0.99);
  s.max_ns = *std::max_element(v.begin(), v.end());
  return s;
}

RunMetrics compute_run_metrics(const RunLog& log, const MetricsOptions& options) {
  RunMetrics m;
  // Asked between the stages; the long ones (fidelity, lag) also ask inside.
  const auto stop = [&] {
    m.cancelled = m.cancelled || cancel_requested(options.cancel);
    return m.cancelled;
  };
  const std::size_t n = log.size();
  std::size_t limited = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (log.active[i] != 0) {
      ++m.active_ticks;
      if (log.limit_flags[i] != 0U) {
        ++limited;
        m.limit_flags_seen |= log.limit_flags[i];
      }
    }
  }
  m.limit_active_fraction =
      m.active_ticks > 0 ? static_cast<double>(limited) / static_cast<double>(m.active_ticks) : 0.0;
  m.latency = latency_stats(log.latency_ns);

  m.motion = estimation::find_motion_window(log.t_s, log.tcp_x_m, log.tcp_y_m,
                                            options.speed_threshold_mps);
  if (!m.motion.found || m.motion.last <= m.motion.first) {
    m.motion.found = false;
    return m;
  }
  const std::size_t a = m.motion.first;
  const std::size_t b = m.motion.last;
  m.completion_time_s = m.motion.duration_s();
  for (std::size_t i = a + 1; i <= b; ++i) {
    m.path_length_m +=
        std::hypot(log.tcp_x_m[i] - log.tcp_x_m[i - 1], log.tcp_y_m[i] - log.tcp_y_m[i - 1]);
  }
  m.mean_speed_mps = m.completion_time_s > 0.0 ? m.path_length_m / m.completion_time_s : 0.0;
  if (stop()) {
    return m;
  }

  estimation::BetaOptions bo;
  bo.speed_threshold = options.speed_threshold_mps;
  bo.trim_fraction = options.beta_trim_fraction;
  bo.nonlinear = true;
  const std::vector<double> t = slice(log.t_s, a, b);
  m.beta = estimation::estimate_beta(t, slice(log.tcp_x_m, a, b), slice(log.tcp_y_m, a, b), bo);
  if (stop()) {
    return m;
  }
  std::vector<double> vx(t.size());
  std::vector<double> vy(t.size());
  for (std::size_t i = a; i <= b; ++i) {
    vx[i - a] = options.k_v_mps * log.joy_vx[i];
    vy[i - a] = options.k_v_mps * log.joy_vy[i];
  }
  m.beta_input = estimation::estimate_beta_from_velocity(t, vx, vy, bo);
  if (stop()) {
    return m;
  }
  m.torque = torque_rate_metrics(log.t_s, log.tau_nm, a, b, options.torque_sg_window);
  if (stop()) {
    return m;
  }
  m.fidelity = path_fidelity(log.t_s, log.tcp_x_m, log.tcp_y_m, log.joy_vx, log.joy_vy,
                             options.k_v_mps, m.motion, options.cancel);
  if (m.fidelity.cancelled || stop()) {
    m.cancelled = true;
    return m;
  }
  m.effort = operator_effort(log.t_s, log.joy_vx, log.joy_vy, a, b);
  if (stop()) {
    return m;
  }
  std::vector<double> cmd_x(n);
  std::vector<double> cmd_y(n);
  for (std::size_t i = 0; i < n; ++i) {
    cmd_x[i] = options.k_v_mps * log.joy_vx[i];
    cmd_y[i] = options.k_v_mps * log.joy_vy[i];
  }
  m.lag =
      command_lag(log.t_s, cmd_x, cmd_y, log.tcp_x_m, log.tcp_y_m, a, b, 1.0, 17, options.cancel);
  m.cancelled = m.lag.cancelled;
  return m;
}

}  // namespace cr10::analysis
