#include "hal_host/tracking_joystick.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "hal_codec/text.hpp"

namespace cr10::hal {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr std::size_t kLapNodes = 4096;       // analytic shapes: nodes per lap
constexpr std::size_t kShapeSamples = 16384;  // analytic shapes: input samples per lap
constexpr double kSearchBack_m = 0.01;        // projection window behind the last projection
constexpr double kSearchAhead_m = 0.08;       // ... and ahead
constexpr double kNmsSubstep_s = 0.001;
constexpr double kDtMax_s = 0.05;
constexpr double kSettleS = 0.6;  // after the end of the target, before letting go [s]
constexpr int kMinJerkHarmonics = 8;
constexpr int kMinJerkSamples = 256;

double min_jerk(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10.0 + x * (-15.0 + 6.0 * x));
}

bool finite_in(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

const char* shape_name(TargetShape shape) {
  switch (shape) {
    case TargetShape::kEllipse:
      return "ellipse";
    case TargetShape::kFigureEight:
      return "figure-eight";
    case TargetShape::kSinusoid:
      return "sinusoid";
    case TargetShape::kTracing:
      return "tracing";
    case TargetShape::kNoise:
      return "noise";
  }
  return "?";
}

bool load_tracing_file(const std::string& path, std::vector<double>& x, std::vector<double>& y,
                       std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = "cannot open tracing file '" + path + "'";
    return false;
  }
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') {
      continue;
    }
    std::istringstream s(line);
    double t = 0.0;
    double px = 0.0;
    double py = 0.0;
    if (!(s >> t >> px >> py) || !std::isfinite(px) || !std::isfinite(py)) {
      error = path + ":" + std::to_string(line_no) + ": expected 't_ms x y'";
      return false;
    }
    if (!x.empty() && px == x.back() && -py == y.back()) {
      continue;  // the finger rested: no new point of the shape
    }
    x.push_back(px);
    y.push_back(-py);  // screen y grows downward
  }
  if (x.size() < 8) {
    error = path + ": fewer than 8 distinct points";
    return false;
  }
  return true;
}

}  // namespace

bool validate(const TrackingParams& p, std::string& error) {
  struct Check {
    const char* name;
    double value;
    double lo;
    double hi;
  };
  const Check checks[] = {
      {"size_x", p.size_x_m, 0.005, 1.0},
      {"size_y", p.size_y_m, 0.0, 1.0},
      {"laps", static_cast<double>(p.laps), 1.0, 100.0},
      {"smooth", p.tracing_smooth_m, 0.0, 0.05},
      {"persona beta", p.persona_beta, -0.6, 0.0},
      {"speed", p.mean_speed_mps, 0.005, 0.25},
      {"c_floor", p.curvature_floor_1pm, 0.01, 1000.0},
      {"speed_cap", p.speed_cap_ratio, 1.0, 10.0},
      {"delay", p.start_delay_s, 0.0, 60.0},
      {"ramp", p.ramp_s, 0.01, 10.0},
      {"margin", p.end_margin_s, 0.0, 60.0},
      {"duration", p.duration_s, 0.1, 3600.0},
      {"perception", p.perception_delay_s, 0.0, 0.5},
      {"preview", p.preview_s, 0.0, 2.0},
      {"preview_lp", p.preview_lowpass_s, 0.0, 1.0},
      {"gain", p.feedback_gain_per_s, 0.0, 10.0},
      {"wait", p.wait_s, 0.0, 10.0},
      {"k_v", p.stick_gain_mps, 0.01, 1.0},
      {"intermittent", p.intermittent_s, 0.0, 1.0},
      {"nms_w", p.nms_omega_radps, 1.0, 100.0},
      {"nms_z", p.nms_zeta, 0.05, 2.0},
      {"remnant", p.remnant_rms, 0.0, 0.3},
      {"remnant_tau", p.remnant_tau_s, 0.01, 2.0},
      {"tremor", p.tremor_rms, 0.0, 0.2},
      {"tremor_low", p.tremor_low_hz, 0.1, 100.0},
      {"tremor_high", p.tremor_high_hz, 0.1, 100.0},
      {"noise", p.noise_rms, 0.0, 1.0},
      {"home_gain", p.noise_home_gain_per_s, 0.0, 5.0},
      {"quantization", p.quantization, 0.0, 0.1},
  };
  for (const Check& c : checks) {
    if (!finite_in(c.value, c.lo, c.hi)) {
      std::ostringstream s;
      s << "operator parameter " << c.name << " = " << c.value << " is outside [" << c.lo << ", "
        << c.hi << "]";
      error = s.str();
      return false;
    }
  }
  if (p.tremor_high_hz < p.tremor_low_hz) {
    error = "operator parameter tremor_high is below tremor_low";
    return false;
  }
  if ((p.shape == TargetShape::kEllipse || p.shape == TargetShape::kFigureEight ||
       p.shape == TargetShape::kSinusoid) &&
      !(p.size_y_m > 0.0)) {
    error = "operator parameter size_y must be > 0 for this shape";
    return false;
  }
  if (p.shape == TargetShape::kTracing && p.tracing_file.empty()) {
    error = "operator:tracing needs a file (operator:tracing:FILE)";
    return false;
  }
  if (p.shape == TargetShape::kTracing && p.persona == SpeedPersona::kMinJerk) {
    error = "persona min-jerk needs a closed or periodic shape (not a tracing)";
    return false;
  }
  return true;
}

std::string persona_name(const TrackingParams& p) {
  switch (p.persona) {
    case SpeedPersona::kConstant:
      return "constant";
    case SpeedPersona::kMinJerk:
      return "min-jerk";
    case SpeedPersona::kPowerLaw: {
      std::ostringstream s;
      s << "power:" << p.persona_beta;
      return s.str();
    }
  }
  return "?";
}

const char* tracking_spec_help() noexcept {
  return "operator keys (operator:SHAPE,key=value,...; SHAPE ellipse, figure-eight, sinusoid,\n"
         "tracing:FILE or noise; defaults and sources in docs/operator-model.md):\n"
         "  size_x, size_y     semi-axes / wave length and amplitude [m] (0.13, 0.065)\n"
         "  laps               laps (waves) of the shape (3); smooth: tracing smoothing [m]\n"
         "  persona            constant | min-jerk | power:BETA (BETA in [-0.6, 0])\n"
         "  speed              persona mean speed along the target [m/s] (0.12)\n"
         "  c_floor, speed_cap power persona: curvature floor [1/m] (2), speed cap ratio (2.5)\n"
         "  delay, ramp, margin  start delay, speed ramp, session margin [s] (0.5, 0.5, 1.5)\n"
         "  duration           noise: motion length [s] (12)\n"
         "  perception         visual delay [s] (0.2); preview: look-ahead [s] (0.6)\n"
         "  preview_lp         feed-forward low-pass [s] (0.2); gain: error gain [1/s] (2.5)\n"
         "  wait               the intention waits for the robot beyond this lead [s] (0.5)\n"
         "  k_v                the operator's stick gain model [m/s] (0.2)\n"
         "  intermittent       command hold between corrections [s] (0 = continuous)\n"
         "  nms_w, nms_z       neuromuscular filter [rad/s] (10.5), damping (0.35)\n"
         "  remnant, remnant_tau  remnant RMS [stick] (0.005), coloring [s] (0.23)\n"
         "  tremor, tremor_low, tremor_high  tremor RMS [stick] (0.01), band [Hz] (8, 12)\n"
         "  noise, home_gain   noise shape: noise RMS [stick] (0.4), pull to start [1/s] (0.5)\n"
         "  quantization       axis resolution [stick units]\n";
}

bool parse_tracking_spec(std::string_view spec, TrackingParams& p, std::string& error) {
  std::string_view rest;
  const std::size_t comma = spec.find(',');
  std::string_view shape = spec.substr(0, comma);
  rest = comma == std::string_view::npos ? std::string_view{} : spec.substr(comma + 1);
  if (shape == "ellipse") {
    p.shape = TargetShape::kEllipse;
  } else if (shape == "figure-eight" || shape == "infinity") {
    p.shape = TargetShape::kFigureEight;
  } else if (shape == "sinusoid") {
    p.shape = TargetShape::kSinusoid;
  } else if (shape == "noise") {
    p.shape = TargetShape::kNoise;
  } else if (shape.starts_with("tracing:")) {
    p.shape = TargetShape::kTracing;
    p.tracing_file = std::string(shape.substr(8));
    p.laps = 1;
  } else {
    error.assign("unknown operator shape ")
        .append(shape)
        .append(" (ellipse, figure-eight, sinusoid, tracing:FILE, noise)");
    return false;
  }
  struct Key {
    std::string_view name;
    double TrackingParams::*field;
  };
  static constexpr Key kKeys[] = {
      {"size_x", &TrackingParams::size_x_m},
      {"size_y", &TrackingParams::size_y_m},
      {"smooth", &TrackingParams::tracing_smooth_m},
      {"speed", &TrackingParams::mean_speed_mps},
      {"c_floor", &TrackingParams::curvature_floor_1pm},
      {"speed_cap", &TrackingParams::speed_cap_ratio},
      {"delay", &TrackingParams::start_delay_s},
      {"ramp", &TrackingParams::ramp_s},
      {"margin", &TrackingParams::end_margin_s},
      {"duration", &TrackingParams::duration_s},
      {"perception", &TrackingParams::perception_delay_s},
      {"preview", &TrackingParams::preview_s},
      {"preview_lp", &TrackingParams::preview_lowpass_s},
      {"gain", &TrackingParams::feedback_gain_per_s},
      {"wait", &TrackingParams::wait_s},
      {"k_v", &TrackingParams::stick_gain_mps},
      {"intermittent", &TrackingParams::intermittent_s},
      {"nms_w", &TrackingParams::nms_omega_radps},
      {"nms_z", &TrackingParams::nms_zeta},
      {"remnant", &TrackingParams::remnant_rms},
      {"remnant_tau", &TrackingParams::remnant_tau_s},
      {"tremor", &TrackingParams::tremor_rms},
      {"tremor_low", &TrackingParams::tremor_low_hz},
      {"tremor_high", &TrackingParams::tremor_high_hz},
      {"noise", &TrackingParams::noise_rms},
      {"home_gain", &TrackingParams::noise_home_gain_per_s},
      {"quantization", &TrackingParams::quantization},
  };
  while (!rest.empty()) {
    const std::size_t c = rest.find(',');
    const std::string_view item = rest.substr(0, c);
    rest = c == std::string_view::npos ? std::string_view{} : rest.substr(c + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      error.assign(item).append(": expected key=value");
      return false;
    }
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (key == "persona") {
      if (value == "constant") {
        p.persona = SpeedPersona::kConstant;
      } else if (value == "min-jerk") {
        p.persona = SpeedPersona::kMinJerk;
      } else if (value.starts_with("power:") && text::parse_real(value.substr(6), p.persona_beta)) {
        p.persona = SpeedPersona::kPowerLaw;
      } else {
        error.assign("persona=").append(value).append(": constant, min-jerk or power:BETA");
        return false;
      }
      continue;
    }
    double v = 0.0;
    if (!text::parse_real(value, v)) {
      error.assign(key).append("=").append(value).append(": not a number");
      return false;
    }
    if (key == "laps") {
      if (v != std::floor(v) || v < 1.0 || v > 100.0) {
        error.assign("laps=").append(value).append(": an integer in [1, 100]");
        return false;
      }
      p.laps = static_cast<int>(v);
      continue;
    }
    bool found = false;
    for (const Key& k : kKeys) {
      if (k.name == key) {
        p.*(k.field) = v;
        found = true;
        break;
      }
    }
    if (!found) {
      error.assign("unknown operator key ").append(key).append(" (see --help)");
      return false;
    }
  }
  if (p.shape == TargetShape::kTracing && p.laps != 1) {
    error = "operator:tracing is traced once (laps must be 1)";
    return false;
  }
  return validate(p, error);
}

TrackingJoystick::TrackingJoystick(const TrackingParams& params, std::uint64_t seed,
                                   const TcpObserver& observer)
    : params_(params),
      seed_(seed),
      observer_(observer),
      name_(std::string("operator:") + shape_name(params.shape)),
      rng_(seed) {
  // The tremor is drawn here, in a fixed order; the remnant stream is restarted by init().
  Xoshiro256 rng(seed ^ 0x7472656D6F72ULL);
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
}

bool TrackingJoystick::build_target(std::string& error) {
  const double a = params_.size_x_m;
  const double b = params_.size_y_m;
  std::vector<double> x;
  std::vector<double> y;
  bool closed = true;
  double offset_x = 0.0;
  std::size_t nodes = kLapNodes;
  double smooth = 0.0;
  int laps = params_.laps;
  if (params_.shape == TargetShape::kTracing) {
    std::vector<double> px;
    std::vector<double> py;
    if (!load_tracing_file(params_.tracing_file, px, py, error)) {
      return false;
    }
    const auto [xmin, xmax] = std::minmax_element(px.begin(), px.end());
    const auto [ymin, ymax] = std::minmax_element(py.begin(), py.end());
    const double extent = std::max(*xmax - *xmin, *ymax - *ymin);
    if (!(extent > 0.0)) {
      error = params_.tracing_file + ": the tracing does not move";
      return false;
    }
    const double k = 2.0 * a / extent;
    for (std::size_t i = 0; i < px.size(); ++i) {
      x.push_back(k * (px[i] - px[0]));
      y.push_back(k * (py[i] - py[0]));
    }
    closed = false;
    laps = 1;
    smooth = params_.tracing_smooth_m;
    double length = 0.0;
    for (std::size_t i = 1; i < x.size(); ++i) {
      length += std::hypot(x[i] - x[i - 1], y[i] - y[i - 1]);
    }
    nodes = static_cast<std::size_t>(std::clamp(length / 0.00025, 256.0, 65536.0));
  } else {
    x.resize(kShapeSamples);
    y.resize(kShapeSamples);
    for (std::size_t i = 0; i < kShapeSamples; ++i) {
      const double u = kTwoPi * static_cast<double>(i) / static_cast<double>(kShapeSamples);
      switch (params_.shape) {
        case TargetShape::kEllipse:
          x[i] = a * std::cos(u);
          y[i] = b * std::sin(u);
          break;
        case TargetShape::kFigureEight:
          x[i] = a * std::sin(u);
          y[i] = b * std::sin(2.0 * u);
          break;
        default:  // kSinusoid
          x[i] = a * u / kTwoPi;
          y[i] = b * std::sin(u);
          break;
      }
    }
    if (params_.shape == TargetShape::kSinusoid) {
      closed = false;
      offset_x = a;
    }
  }
  return target_.build(x, y, closed, offset_x, 0.0, laps, nodes, smooth, error);
}

bool TrackingJoystick::build_persona(std::string& error) {
  const auto& nodes = target_.lap_nodes();
  const std::size_t n = nodes.size();
  const double v_mean = params_.mean_speed_mps;
  // The persona never asks for more than 95 % of full stick.
  const double v_cap = std::min(params_.speed_cap_ratio * v_mean, 0.95 * params_.stick_gain_mps);
  const double ds = target_.node_spacing_m();
  const double lap_time = target_.lap_length_m() / v_mean;
  speed_table_.assign(n, v_mean);
  if (params_.persona == SpeedPersona::kMinJerk) {
    return build_min_jerk(error);
  }
  if (params_.persona != SpeedPersona::kPowerLaw) {
    return true;
  }
  // v = K C^beta, capped; K chosen so that the lap takes lap_length / mean speed.
  std::vector<double> shape(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double c = std::max(nodes[i].curvature_1pm, params_.curvature_floor_1pm);
    shape[i] = std::pow(c, params_.persona_beta);
  }
  double k = 1.0;
  for (int iter = 0; iter < 60; ++iter) {
    double time = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      time += ds / std::min(k * shape[i], v_cap);
    }
    k *= time / lap_time;
  }
  for (std::size_t i = 0; i < n; ++i) {
    speed_table_[i] = std::min(k * shape[i], v_cap);
  }
  return true;
}

bool TrackingJoystick::build_min_jerk(std::string& error) {
  // Periodic progress s(t) = (L/T)(t + sum_k (a_k sin kwt + b_k (1 - cos kwt)) / (kw)) over one
  // lap time T, its coefficients chosen by Levenberg-Marquardt to minimize the integral of the
  // squared jerk of the point moving along the target (Todorov & Jordan 1998: minimum jerk along
  // a given path; Richardson & Flash 2002 on ellipses).
  const double length = target_.lap_length_m();
  const double period = length / params_.mean_speed_mps;
  const double w = kTwoPi / period;
  const int np = 2 * kMinJerkHarmonics;
  const int m = kMinJerkSamples;
  const double h = period / m;
  // Position along the target with periodic extension (the lap offset carries over).
  double lap_dx = 0.0;
  double lap_dy = 0.0;
  {
    double x0 = 0.0;
    double y0 = 0.0;
    double x1 = 0.0;
    double y1 = 0.0;
    if (target_.laps() >= 2) {
      target_.point(0.0, x0, y0);
      target_.point(length, x1, y1);
      lap_dx = x1 - x0;
      lap_dy = y1 - y0;
    } else if (!target_.closed()) {
      error = "persona min-jerk needs two or more laps of a periodic shape";
      return false;
    }
  }
  const auto pos = [&](double s, double& x, double& y) {
    const double lap = std::floor(s / length);
    target_.point(s - lap * length, x, y);
    x += lap * lap_dx;
    y += lap * lap_dy;
  };
  const auto progress = [&](const Eigen::VectorXd& c, double t, double& rate) {
    double s = t;
    rate = 1.0;
    for (int k = 1; k <= kMinJerkHarmonics; ++k) {
      const double kw = k * w;
      const double ak = c[2 * (k - 1)];
      const double bk = c[2 * (k - 1) + 1];
      s += (ak * std::sin(kw * t) + bk * (1.0 - std::cos(kw * t))) / kw;
      rate += ak * std::cos(kw * t) + bk * std::sin(kw * t);
    }
    return s * length / period;
  };
  const auto residuals = [&](const Eigen::VectorXd& c, Eigen::VectorXd& r) {
    r.resize(2 * m);
    double min_rate = 1e9;
    for (int j = 0; j < m; ++j) {
      const double t = h * j;
      double px[5];
      double py[5];
      for (int q = 0; q < 5; ++q) {
        double rate = 0.0;
        pos(progress(c, t + h * (q - 2), rate), px[q], py[q]);
        min_rate = std::min(min_rate, rate);
      }
      const double scale = std::sqrt(h) / (2.0 * h * h * h);
      r[2 * j] = scale * (px[4] - 2.0 * px[3] + 2.0 * px[1] - px[0]);
      r[2 * j + 1] = scale * (py[4] - 2.0 * py[3] + 2.0 * py[1] - py[0]);
    }
    return min_rate;
  };
  Eigen::VectorXd c = Eigen::VectorXd::Zero(np);
  Eigen::VectorXd r;
  (void)residuals(c, r);
  double cost = r.squaredNorm();
  double mu = 1e-3;
  Eigen::MatrixXd jac(2 * m, np);
  Eigen::VectorXd r2;
  for (int iter = 0; iter < 60; ++iter) {
    for (int q = 0; q < np; ++q) {
      Eigen::VectorXd cq = c;
      cq[q] += 1e-6;
      (void)residuals(cq, r2);
      jac.col(q) = (r2 - r) / 1e-6;
    }
    const Eigen::MatrixXd jtj = jac.transpose() * jac;
    const Eigen::VectorXd jtr = jac.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::MatrixXd a = jtj;
      a.diagonal() += mu * jtj.diagonal().cwiseMax(1e-12);
      const Eigen::VectorXd step = a.ldlt().solve(-jtr);
      const Eigen::VectorXd cn = c + step;
      const double min_rate = residuals(cn, r2);
      const double cost_n = r2.squaredNorm();
      if (min_rate > 0.05 && cost_n < cost) {
        c = cn;
        r = r2;
        improved = true;
        const bool converged = cost - cost_n < 1e-9 * cost;
        cost = cost_n;
        mu = std::max(mu * 0.3, 1e-9);
        if (converged) {
          iter = 1000;
        }
      } else {
        mu *= 10.0;
      }
    }
    if (!improved) {
      break;
    }
  }
  // Speed per node: invert s(t) on a fine grid (s is increasing).
  const auto& nodes = target_.lap_nodes();
  const std::size_t n = nodes.size();
  const int fine = 8192;
  std::vector<double> s_fine(fine + 1);
  std::vector<double> v_fine(fine + 1);
  for (int j = 0; j <= fine; ++j) {
    double rate = 0.0;
    s_fine[static_cast<std::size_t>(j)] = progress(c, period * j / fine, rate);
    v_fine[static_cast<std::size_t>(j)] = rate * length / period;
  }
  std::size_t j = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double s = target_.node_spacing_m() * static_cast<double>(i);
    while (j + 1 < s_fine.size() - 1 && s_fine[j + 1] < s) {
      ++j;
    }
    const double span = s_fine[j + 1] - s_fine[j];
    const double f = span > 0.0 ? std::clamp((s - s_fine[j]) / span, 0.0, 1.0) : 0.0;
    speed_table_[i] = std::min(
        v_fine[j] + f * (v_fine[j + 1] - v_fine[j]),
        std::min(params_.speed_cap_ratio * params_.mean_speed_mps, 0.95 * params_.stick_gain_mps));
  }
  return true;
}

bool TrackingJoystick::init(std::string& error) {
  initialized_ = false;
  if (!validate(params_, error)) {
    return false;
  }
  double x0 = 0.0;
  double y0 = 0.0;
  if (!observer_.tcp_xy(0, x0, y0)) {
    error = "operator: the TCP observer has no position";
    return false;
  }
  start_x_m_ = x0;
  start_y_m_ = y0;
  if (params_.shape == TargetShape::kNoise) {
    motion_end_s_ = params_.start_delay_s + params_.duration_s;
    end_s_ = motion_end_s_ + params_.end_margin_s;
  } else {
    if (!build_target(error) || !build_persona(error)) {
      return false;
    }
    target_.anchor_at(x0, y0);
    // The persona's plan: time at each node of a lap (the lap time is longer than nominal
    // where a cap acts). An open shape's last node ends the lap.
    const std::size_t n = speed_table_.size();
    const bool periodic = target_.closed() || params_.shape == TargetShape::kSinusoid;
    const std::size_t intervals = periodic ? n : n - 1;
    time_table_.assign(intervals + 1, 0.0);
    for (std::size_t i = 0; i < intervals; ++i) {
      const double v0 = speed_table_[i];
      const double v1 = speed_table_[(i + 1) % n];
      time_table_[i + 1] = time_table_[i] + 2.0 * target_.node_spacing_m() / (v0 + v1);
    }
    lap_time_s_ = time_table_.back();
    motion_end_s_ = params_.start_delay_s + params_.ramp_s + lap_time_s_ * target_.laps();
    end_s_ = motion_end_s_ + params_.end_margin_s;
  }
  rng_ = Xoshiro256(seed_);
  history_head_ = 0;
  history_size_ = 0;
  s_hat_m_ = 0.0;
  s_max_m_ = 0.0;
  s_plan_m_ = 0.0;
  done_s_ = 1e300;
  head_x_ = head_y_ = ff_speed_ = 0.0;
  held_ux_ = held_uy_ = 0.0;
  next_hold_s_ = 0.0;
  last_correction_s_ = 0.0;
  nms_x_ = nms_y_ = nms_vx_ = nms_vy_ = 0.0;
  remnant_x_ = remnant_y_ = 0.0;
  last_t_s_ = 0.0;
  started_ = false;
  shut_down_ = false;
  sequence_ = 0;
  initialized_ = true;
  return true;
}

double TrackingJoystick::plan_time_at(double s_m) const noexcept {
  const double length = target_.lap_length_m();
  const double s = std::clamp(s_m, 0.0, target_.total_length_m());
  const double lap = std::min(std::floor(s / length), static_cast<double>(target_.laps() - 1));
  const double f = (s - lap * length) / target_.node_spacing_m();
  const auto last = static_cast<long>(time_table_.size()) - 1;
  const long i = std::clamp(static_cast<long>(std::floor(f)), 0L, last - 1);
  const double frac = std::clamp(f - static_cast<double>(i), 0.0, 1.0);
  const double a = time_table_[static_cast<std::size_t>(i)];
  const double b = time_table_[static_cast<std::size_t>(i + 1)];
  return lap * lap_time_s_ + a + frac * (b - a);
}

double TrackingJoystick::plan_progress_at(double t_s) const noexcept {
  if (!(lap_time_s_ > 0.0)) {
    return 0.0;
  }
  const double laps = static_cast<double>(target_.laps());
  const double tt = std::clamp(t_s, 0.0, laps * lap_time_s_);
  const double lap = std::min(std::floor(tt / lap_time_s_), laps - 1.0);
  const double tau = tt - lap * lap_time_s_;
  const auto it = std::upper_bound(time_table_.begin(), time_table_.end(), tau);
  const auto last = static_cast<long>(time_table_.size()) - 1;
  const long i = std::clamp(static_cast<long>(it - time_table_.begin()) - 1, 0L, last - 1);
  const double a = time_table_[static_cast<std::size_t>(i)];
  const double b = time_table_[static_cast<std::size_t>(i + 1)];
  const double frac = b > a ? std::clamp((tau - a) / (b - a), 0.0, 1.0) : 0.0;
  return lap * target_.lap_length_m() + (static_cast<double>(i) + frac) * target_.node_spacing_m();
}

double TrackingJoystick::persona_speed(double s_m) const noexcept {
  if (speed_table_.empty() || !target_.valid()) {
    return params_.mean_speed_mps;
  }
  const auto n = static_cast<long>(speed_table_.size());
  const double pos = std::max(0.0, s_m) / target_.node_spacing_m();
  const auto g = static_cast<long>(std::floor(pos));
  const double f = pos - static_cast<double>(g);
  const bool periodic =
      target_.laps() > 1 || target_.closed() || params_.shape == TargetShape::kSinusoid;
  const auto at = [&](long i) {
    const long k = periodic ? i % n : std::min(i, n - 1);
    return speed_table_[static_cast<std::size_t>(k)];
  };
  return at(g) + f * (at(g + 1) - at(g));
}

void TrackingJoystick::perceived(double t_s, double& x_m, double& y_m,
                                 double& s_plan_m) const noexcept {
  // Newest sample at or before t_s, interpolated toward the next one; the oldest if none.
  std::size_t idx = (history_head_ + kHistory - 1) % kHistory;
  for (std::size_t k = 0; k < history_size_; ++k) {
    const Sample& s = history_[idx];
    const bool oldest = k + 1 == history_size_;
    if (s.t_s <= t_s || oldest) {
      double f = 0.0;
      const Sample& nx = history_[(idx + 1) % kHistory];
      if (k > 0 && s.t_s <= t_s) {
        const double span = nx.t_s - s.t_s;
        f = span > 0.0 ? std::clamp((t_s - s.t_s) / span, 0.0, 1.0) : 0.0;
      }
      x_m = s.x_m + f * (nx.x_m - s.x_m);
      y_m = s.y_m + f * (nx.y_m - s.y_m);
      s_plan_m = s.s_plan_m + f * (nx.s_plan_m - s.s_plan_m);
      return;
    }
    idx = (idx + kHistory - 1) % kHistory;
  }
}

void TrackingJoystick::advance_plan(double t, double dt) noexcept {
  const TrackingParams& p = params_;
  if (p.shape == TargetShape::kNoise || t < p.start_delay_s) {
    return;
  }
  const double total = target_.total_length_m();
  s_plan_m_ += persona_speed(s_plan_m_) * plan_envelope(t, s_plan_m_) * dt;
  // The intention waits for a robot that falls behind: never more than wait_s of the mean
  // speed ahead of the TCP (which is about perception_delay_s ahead of what is seen).
  const double limit = s_max_m_ + p.mean_speed_mps * (p.perception_delay_s + p.wait_s);
  s_plan_m_ = std::min({s_plan_m_, limit, total});
}

double TrackingJoystick::plan_envelope(double t, double s) const noexcept {
  const TrackingParams& p = params_;
  const double env_start = min_jerk((t - p.start_delay_s) / p.ramp_s);
  // Constant deceleration over the last mean_speed * ramp_s / 2 of the target.
  const double d_end = 0.5 * p.mean_speed_mps * p.ramp_s;
  const double env_end = std::sqrt(std::clamp((target_.total_length_m() - s) / d_end, 0.0, 1.0));
  return env_start * env_end;
}

void TrackingJoystick::intended_command(double t, double dt, double px, double py, double s_seen,
                                        double& ux, double& uy) noexcept {
  const TrackingParams& p = params_;
  if (p.shape == TargetShape::kNoise) {
    ux = p.noise_home_gain_per_s * (start_x_m_ - px) / p.stick_gain_mps;
    uy = p.noise_home_gain_per_s * (start_y_m_ - py) / p.stick_gain_mps;
    return;
  }
  // Perceived progress along the target (only for waiting): a person does not run backwards
  // along the shape, nor does its eye jump along it, so the window reaches back one tick of the
  // fastest persona and ahead three.
  const double v_fast = p.speed_cap_ratio * p.mean_speed_mps;
  const double back = std::min(kSearchBack_m, v_fast * dt);
  const double ahead = std::min(kSearchAhead_m, std::max(0.002, 3.0 * v_fast * dt));
  const double lo = std::max(s_hat_m_ - back, s_max_m_ - kSearchBack_m);
  double dist = 0.0;
  s_hat_m_ = target_.project(px, py, lo, s_hat_m_ + ahead, dist);
  s_max_m_ = std::max(s_max_m_, s_hat_m_);

  // Everything is seen perception_delay_s late: the intended point then (s_seen), and the far
  // point preview_s further along the persona's own timing.
  const double t_seen = t - p.perception_delay_s;
  // The persona's plan time covered in preview_s: less while it is still speeding up.
  double lead_s = 0.0;
  for (int k = 0; k < 4; ++k) {
    lead_s += 0.25 * p.preview_s *
              min_jerk((t_seen + (k + 0.5) * 0.25 * p.preview_s - p.start_delay_s) / p.ramp_s);
  }
  const double s_ff =
      std::min(plan_progress_at(plan_time_at(s_seen) + lead_s), target_.total_length_m());
  const double speed = persona_speed(s_ff) * plan_envelope(t_seen + p.preview_s, s_ff);
  double tx = 0.0;
  double ty = 0.0;
  target_.tangent(s_ff, tx, ty);
  // Far-point low-pass, on the heading and on the speed separately: a low-pass of the velocity
  // vector would shorten it in turns (a speed law the persona does not have).
  const double a = p.preview_lowpass_s > 0.0 ? 1.0 - std::exp(-dt / p.preview_lowpass_s) : 1.0;
  head_x_ += a * (tx - head_x_);
  head_y_ += a * (ty - head_y_);
  ff_speed_ += a * (speed - ff_speed_);
  const double hn = std::hypot(head_x_, head_y_);
  const double fx = hn > 1e-9 ? ff_speed_ * head_x_ / hn : 0.0;
  const double fy = hn > 1e-9 ? ff_speed_ * head_y_ / hn : 0.0;
  // Pursuit error: the intended point against the TCP, both as seen.
  double gx = 0.0;
  double gy = 0.0;
  target_.point(s_seen, gx, gy);
  ux = (fx + p.feedback_gain_per_s * (gx - px)) / p.stick_gain_mps;
  uy = (fy + p.feedback_gain_per_s * (gy - py)) / p.stick_gain_mps;
}

DeviceStatus TrackingJoystick::read(std::int64_t now_ns, JoystickState& out) noexcept {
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
  const double dt = std::clamp(t - last_t_s_, 0.0, kDtMax_s);
  last_t_s_ = t;
  out.vx = 0.0F;
  out.vy = 0.0F;
  out.buttons = t < end_s_ ? kButtonDeadman : 0U;
  out.connected = true;
  out.receive_time_ns = now_ns;
  out.sequence = ++sequence_;

  // Perception: the observed TCP enters the history; the operator sees it delayed.
  double ox = 0.0;
  double oy = 0.0;
  const bool have = observer_.tcp_xy(now_ns, ox, oy);
  if (have || history_size_ > 0) {
    if (!have) {
      const Sample& last = history_[(history_head_ + kHistory - 1) % kHistory];
      ox = last.x_m;
      oy = last.y_m;
    }
    advance_plan(t, dt);
    history_[history_head_] = Sample{t, ox, oy, s_plan_m_};
    history_head_ = (history_head_ + 1) % kHistory;
    history_size_ = std::min(history_size_ + 1, kHistory);
  }
  // Done: a settle time after the intention reached the end of the target, the operator lets
  // go of the stick (the deadman stays held until end_s()).
  if (t < params_.start_delay_s || t >= end_s_ || t >= done_s_ || history_size_ == 0) {
    return DeviceStatus::kOk;
  }
  if (params_.shape != TargetShape::kNoise && done_s_ > 1e299 &&
      s_plan_m_ >= target_.total_length_m()) {
    done_s_ = t + params_.perception_delay_s + kSettleS;
  }
  double px = ox;
  double py = oy;
  double s_seen = s_plan_m_;
  perceived(t - params_.perception_delay_s, px, py, s_seen);

  double ux = 0.0;
  double uy = 0.0;
  if (params_.intermittent_s > 0.0) {
    if (t >= next_hold_s_) {
      // One correction: the feed-forward filter advances by the time since the last one.
      intended_command(t, std::clamp(t - last_correction_s_, 0.0, kDtMax_s), px, py, s_seen,
                       held_ux_, held_uy_);
      last_correction_s_ = t;
      next_hold_s_ = std::max(next_hold_s_ + params_.intermittent_s, t);
    }
    ux = held_ux_;
    uy = held_uy_;
  } else {
    intended_command(t, dt, px, py, s_seen, ux, uy);
  }

  // Neuromuscular filter w^2 / (s^2 + 2 z w s + w^2), semi-implicit Euler substeps.
  const double w = params_.nms_omega_radps;
  const double z = params_.nms_zeta;
  const int steps = std::max(1, static_cast<int>(std::ceil(dt / kNmsSubstep_s)));
  const double hs = dt / steps;
  for (int i = 0; i < steps; ++i) {
    nms_vx_ += hs * (w * w * (ux - nms_x_) - 2.0 * z * w * nms_vx_);
    nms_vy_ += hs * (w * w * (uy - nms_y_) - 2.0 * z * w * nms_vy_);
    nms_x_ += hs * nms_vx_;
    nms_y_ += hs * nms_vy_;
  }

  // Remnant: Gaussian noise colored by 1/(tau s + 1), exact discretization, stationary RMS.
  const bool noise_shape = params_.shape == TargetShape::kNoise;
  const double rms = noise_shape ? params_.noise_rms : params_.remnant_rms;
  const double ar = std::exp(-dt / params_.remnant_tau_s);
  const double br = std::sqrt(std::max(0.0, 1.0 - ar * ar)) * rms;
  const double g1 = rng_.gaussian();
  const double g2 = rng_.gaussian();
  remnant_x_ = ar * remnant_x_ + br * g1;
  remnant_y_ = ar * remnant_y_ + br * g2;
  double tx = 0.0;
  double ty = 0.0;
  for (int i = 0; i < kTremorTerms; ++i) {
    tx += tremor_x_[i].amplitude * std::sin(tremor_x_[i].omega_radps * t + tremor_x_[i].phase_rad);
    ty += tremor_y_[i].amplitude * std::sin(tremor_y_[i].omega_radps * t + tremor_y_[i].phase_rad);
  }
  // The noise fades in with the start ramp (the hand is quiet before it moves).
  const double env = min_jerk((t - params_.start_delay_s) / params_.ramp_s);
  double vx = nms_x_ + env * (remnant_x_ + tx);
  double vy = nms_y_ + env * (remnant_y_ + ty);
  if (noise_shape && t >= motion_end_s_) {
    vx = 0.0;
    vy = 0.0;
  }
  vx = std::clamp(vx, -1.0, 1.0);
  vy = std::clamp(vy, -1.0, 1.0);
  if (params_.quantization > 0.0) {
    vx = std::clamp(std::nearbyint(vx / params_.quantization) * params_.quantization, -1.0, 1.0);
    vy = std::clamp(std::nearbyint(vy / params_.quantization) * params_.quantization, -1.0, 1.0);
  }
  if (!std::isfinite(vx) || !std::isfinite(vy)) {
    vx = 0.0;
    vy = 0.0;
  }
  out.vx = static_cast<float>(vx);
  out.vy = static_cast<float>(vy);
  return DeviceStatus::kOk;
}

}  // namespace cr10::hal
