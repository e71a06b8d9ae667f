#include "analysis/tracing_session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "estimation/savitzky_golay.hpp"

namespace cr10::analysis {

bool load_tracing(const std::string& path, PathSeries& out, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = "cannot open tracing '" + path + "'";
    return false;
  }
  return parse_tracing(in, path, out, error);
}

bool parse_tracing(std::istream& in, const std::string& source, PathSeries& out,
                   std::string& error) {
  out = PathSeries{};
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') {
      continue;
    }
    std::istringstream fields(line);
    double t_ms = 0.0;
    double x = 0.0;
    double y = 0.0;
    if (!(fields >> t_ms >> x >> y) || !std::isfinite(t_ms) || !std::isfinite(x) ||
        !std::isfinite(y)) {
      error = source + ":" + std::to_string(line_no) + ": expected 't_ms x y'";
      return false;
    }
    const double t_s = t_ms * 1e-3;
    if (!out.t_s.empty() && t_s <= out.t_s.back()) {
      error = source + ":" + std::to_string(line_no) + ": time does not increase";
      return false;
    }
    out.t_s.push_back(t_s);
    out.x.push_back(x);
    out.y.push_back(y);
  }
  if (out.t_s.size() < 8) {
    error = source + ": fewer than 8 samples";
    return false;
  }
  return true;
}

VelocitySeries tracing_to_session(const PathSeries& tracing, const TracingSessionOptions& o) {
  if (tracing.t_s.size() < 8 || tracing.x.size() != tracing.t_s.size() ||
      tracing.y.size() != tracing.t_s.size()) {
    throw std::invalid_argument("tracing_to_session: need >= 8 samples of t, x, y");
  }
  if (!(o.dt_s > 0.0) || !(o.peak_deflection > 0.0 && o.peak_deflection <= 1.0) ||
      !(o.sg_window_s > 0.0) || o.lead_s < 0.0 || o.tail_s < 0.0 || o.ramp_s < 0.0) {
    throw std::invalid_argument("tracing_to_session: bad options");
  }
  if (!(tracing.t_s.back() - tracing.t_s.front() <= o.max_span_s)) {
    throw std::invalid_argument("tracing_to_session: the tracing spans more than max_span_s");
  }
  std::vector<double> t;
  const std::vector<double> x = estimation::resample_linear(tracing.t_s, tracing.x, o.dt_s, &t);
  const std::vector<double> y = estimation::resample_linear(tracing.t_s, tracing.y, o.dt_s);
  int window = static_cast<int>(std::lround(o.sg_window_s / o.dt_s));
  window = std::max(window | 1, 7);
  const estimation::SavitzkyGolay sg(window, 4);
  std::vector<double> vx = sg.apply(x, o.dt_s, 1);
  std::vector<double> vy = sg.apply(y, o.dt_s, 1);
  double peak = 0.0;
  for (std::size_t i = 0; i < vx.size(); ++i) {
    if (o.flip_y) {
      vy[i] = -vy[i];
    }
    peak = std::max(peak, std::hypot(vx[i], vy[i]));
  }
  const double scale = peak > 0.0 ? o.peak_deflection / peak : 0.0;
  const double duration = t.back() - t.front();
  VelocitySeries s;
  const auto lead = static_cast<std::size_t>(std::lround(o.lead_s / o.dt_s));
  const auto tail = static_cast<std::size_t>(std::lround(o.tail_s / o.dt_s));
  const std::size_t n = lead + vx.size() + tail;
  s.t_s.resize(n);
  s.vx.assign(n, 0.0);
  s.vy.assign(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    s.t_s[k] = static_cast<double>(k) * o.dt_s;
  }
  for (std::size_t i = 0; i < vx.size(); ++i) {
    const double tau = t[i] - t.front();
    const double edge = std::min(tau, duration - tau);
    double fade = 1.0;
    if (o.ramp_s > 0.0 && edge < o.ramp_s) {
      fade = 0.5 - 0.5 * std::cos(std::numbers::pi * std::max(edge, 0.0) / o.ramp_s);
    }
    s.vx[lead + i] = scale * fade * vx[i];
    s.vy[lead + i] = scale * fade * vy[i];
  }
  return s;
}

void write_session_csv(std::ostream& out, const VelocitySeries& session, const std::string& comment,
                       double deadman_from_s) {
  std::istringstream lines(comment);
  std::string line;
  while (std::getline(lines, line)) {
    out << "# " << line << '\n';
  }
  out << "t_s,vx,vy,buttons\n";
  char buf[96];
  for (std::size_t k = 0; k < session.t_s.size(); ++k) {
    const int len =
        std::snprintf(buf, sizeof buf, "%.6f,%.6f,%.6f,%d\n", session.t_s[k], session.vx[k],
                      session.vy[k], session.t_s[k] + 1e-9 >= deadman_from_s ? 1 : 0);
    if (len > 0) {
      out.write(buf, std::min<std::streamsize>(len, static_cast<std::streamsize>(sizeof buf) - 1));
    }
  }
}

}  // namespace cr10::analysis
