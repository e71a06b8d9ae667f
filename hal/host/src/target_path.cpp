#include "hal_host/target_path.hpp"

#include <algorithm>
#include <cmath>

namespace cr10::hal {

namespace {

// Curvature of the circle through three points [1/distance unit]; 0 when collinear.
double three_point_curvature(double ax, double ay, double bx, double by, double cx, double cy) {
  const double abx = bx - ax;
  const double aby = by - ay;
  const double acx = cx - ax;
  const double acy = cy - ay;
  const double cross = std::abs(abx * acy - aby * acx);
  const double d = std::hypot(abx, aby) * std::hypot(cx - bx, cy - by) * std::hypot(acx, acy);
  return d > 0.0 ? 2.0 * cross / d : 0.0;
}

}  // namespace

bool TargetPath::build(const std::vector<double>& x_m, const std::vector<double>& y_m, bool closed,
                       double lap_offset_x_m, double lap_offset_y_m, int laps, std::size_t nodes,
                       double smooth_m, std::string& error) {
  const std::size_t n_in = x_m.size();
  if (n_in < 8 || y_m.size() != n_in) {
    error = "target: fewer than 8 points";
    return false;
  }
  if (laps < 1 || nodes < 16) {
    error = "target: laps < 1 or fewer than 16 nodes";
    return false;
  }
  const bool periodic = closed || lap_offset_x_m != 0.0 || lap_offset_y_m != 0.0;
  if (!periodic && laps != 1) {
    error = "target: an open shape has exactly one lap";
    return false;
  }
  // Cumulative chord length of the input, with the closing chord of a periodic lap.
  std::vector<double> px(x_m);
  std::vector<double> py(y_m);
  if (closed && std::hypot(px.back() - px.front(), py.back() - py.front()) < 1e-12) {
    px.pop_back();
    py.pop_back();
  }
  if (periodic) {
    px.push_back(px.front() + lap_offset_x_m);
    py.push_back(py.front() + lap_offset_y_m);
  }
  std::vector<double> arc(px.size(), 0.0);
  double length = 0.0;
  for (std::size_t i = 1; i < px.size(); ++i) {
    if (!std::isfinite(px[i]) || !std::isfinite(py[i])) {
      error = "target: non-finite point";
      return false;
    }
    length += std::hypot(px[i] - px[i - 1], py[i] - py[i - 1]);
    arc[i] = length;
  }
  if (!(length > 1e-6)) {
    error = "target: the shape has no length";
    return false;
  }
  // Uniform resampling by arc length.
  const double ds =
      periodic ? length / static_cast<double>(nodes) : length / static_cast<double>(nodes - 1);
  std::vector<double> rx(nodes);
  std::vector<double> ry(nodes);
  std::size_t j = 0;
  for (std::size_t k = 0; k < nodes; ++k) {
    const double s = std::min(ds * static_cast<double>(k), length);
    while (j + 2 < arc.size() && arc[j + 1] < s) {
      ++j;
    }
    const double seg = arc[j + 1] - arc[j];
    const double f = seg > 0.0 ? std::clamp((s - arc[j]) / seg, 0.0, 1.0) : 0.0;
    rx[k] = px[j] + f * (px[j + 1] - px[j]);
    ry[k] = py[j] + f * (py[j + 1] - py[j]);
  }
  nodes_.assign(nodes, TargetNode{});
  closed_ = closed;
  lap_length_m_ = length;
  ds_m_ = ds;
  laps_ = static_cast<double>(laps);
  offset_x_m_ = periodic ? lap_offset_x_m : 0.0;
  offset_y_m_ = periodic ? lap_offset_y_m : 0.0;
  // Periodic lookups wrap with the lap offset; open ones clamp at the ends.
  const auto n = static_cast<long>(nodes);
  const auto raw = [&](long i, double& x, double& y) {
    if (periodic) {
      const long lap = i >= 0 ? i / n : -((-i + n - 1) / n);
      const long k = i - lap * n;
      x = rx[static_cast<std::size_t>(k)] + static_cast<double>(lap) * offset_x_m_;
      y = ry[static_cast<std::size_t>(k)] + static_cast<double>(lap) * offset_y_m_;
    } else {
      const long k = std::clamp(i, 0L, n - 1);
      x = rx[static_cast<std::size_t>(k)];
      y = ry[static_cast<std::size_t>(k)];
    }
  };
  if (smooth_m > 0.0) {
    const double sigma = smooth_m / ds;
    const long half = std::max(1L, static_cast<long>(std::ceil(3.0 * sigma)));
    std::vector<double> sx(nodes);
    std::vector<double> sy(nodes);
    for (long k = 0; k < n; ++k) {
      double wsum = 0.0;
      double ax = 0.0;
      double ay = 0.0;
      for (long d = -half; d <= half; ++d) {
        if (!periodic && (k + d < 0 || k + d >= n)) {
          continue;  // truncated and renormalized at the ends of an open shape
        }
        const double w = std::exp(-0.5 * static_cast<double>(d * d) / (sigma * sigma));
        double x = 0.0;
        double y = 0.0;
        raw(k + d, x, y);
        ax += w * x;
        ay += w * y;
        wsum += w;
      }
      sx[static_cast<std::size_t>(k)] = ax / wsum;
      sy[static_cast<std::size_t>(k)] = ay / wsum;
    }
    rx.swap(sx);
    ry.swap(sy);
  }
  // Tangent and curvature over about +-1 mm of arc.
  const long m = std::max(1L, static_cast<long>(std::lround(0.001 / ds)));
  for (long k = 0; k < n; ++k) {
    long a = k - m;
    long c = k + m;
    if (!periodic) {
      a = std::max(0L, a);
      c = std::min(n - 1, c);
      if (a == k) {
        c = std::min(n - 1, k + 2 * m);
        a = 0;
      } else if (c == k) {
        a = std::max(0L, k - 2 * m);
      }
    }
    double ax = 0.0;
    double ay = 0.0;
    double bx = 0.0;
    double by = 0.0;
    double cx = 0.0;
    double cy = 0.0;
    raw(a, ax, ay);
    raw(k, bx, by);
    raw(c, cx, cy);
    TargetNode& node = nodes_[static_cast<std::size_t>(k)];
    node.x_m = bx;
    node.y_m = by;
    const double tn = std::hypot(cx - ax, cy - ay);
    node.tx = tn > 0.0 ? (cx - ax) / tn : 1.0;
    node.ty = tn > 0.0 ? (cy - ay) / tn : 0.0;
    node.curvature_1pm = (a == k || c == k) ? 0.0 : three_point_curvature(ax, ay, bx, by, cx, cy);
  }
  anchor_x_m_ = 0.0;
  anchor_y_m_ = 0.0;
  return true;
}

void TargetPath::anchor_at(double x0_m, double y0_m) noexcept {
  if (nodes_.empty()) {
    return;
  }
  anchor_x_m_ = x0_m - nodes_.front().x_m;
  anchor_y_m_ = y0_m - nodes_.front().y_m;
}

void TargetPath::node_point(long index, double& x_m, double& y_m) const noexcept {
  const auto n = static_cast<long>(nodes_.size());
  const bool periodic = closed_ || offset_x_m_ != 0.0 || offset_y_m_ != 0.0;
  const long last = periodic ? static_cast<long>(laps_) * n : n - 1;
  const long g = std::clamp(index, 0L, last);
  const long lap = g / n;
  const long k = g - lap * n;
  const TargetNode& node = nodes_[static_cast<std::size_t>(k)];
  x_m = node.x_m + static_cast<double>(lap) * offset_x_m_ + anchor_x_m_;
  y_m = node.y_m + static_cast<double>(lap) * offset_y_m_ + anchor_y_m_;
}

void TargetPath::point(double s_m, double& x_m, double& y_m) const noexcept {
  if (nodes_.empty()) {
    x_m = y_m = 0.0;
    return;
  }
  const double s = std::clamp(std::isfinite(s_m) ? s_m : 0.0, 0.0, total_length_m());
  const double pos = s / ds_m_;
  const auto g = static_cast<long>(std::floor(pos));
  const double f = pos - static_cast<double>(g);
  double x0 = 0.0;
  double y0 = 0.0;
  double x1 = 0.0;
  double y1 = 0.0;
  node_point(g, x0, y0);
  node_point(g + 1, x1, y1);
  x_m = x0 + f * (x1 - x0);
  y_m = y0 + f * (y1 - y0);
}

void TargetPath::tangent(double s_m, double& tx, double& ty) const noexcept {
  tx = 1.0;
  ty = 0.0;
  if (nodes_.empty()) {
    return;
  }
  const auto n = static_cast<long>(nodes_.size());
  const double s = std::clamp(std::isfinite(s_m) ? s_m : 0.0, 0.0, total_length_m());
  const double pos = s / ds_m_;
  const auto g = static_cast<long>(std::floor(pos));
  const double f = pos - static_cast<double>(g);
  const bool periodic = closed_ || offset_x_m_ != 0.0 || offset_y_m_ != 0.0;
  const auto at = [&](long i) -> const TargetNode& {
    const long k = periodic ? ((i % n) + n) % n : std::clamp(i, 0L, n - 1);
    return nodes_[static_cast<std::size_t>(k)];
  };
  const TargetNode& a = at(g);
  const TargetNode& b = at(g + 1);
  const double x = a.tx + f * (b.tx - a.tx);
  const double y = a.ty + f * (b.ty - a.ty);
  const double norm = std::hypot(x, y);
  if (norm > 0.0) {
    tx = x / norm;
    ty = y / norm;
  }
}

double TargetPath::curvature(double s_m) const noexcept {
  if (nodes_.empty()) {
    return 0.0;
  }
  const auto n = static_cast<long>(nodes_.size());
  const double s = std::clamp(std::isfinite(s_m) ? s_m : 0.0, 0.0, total_length_m());
  const double pos = s / ds_m_;
  const auto g = static_cast<long>(std::floor(pos));
  const double f = pos - static_cast<double>(g);
  const bool periodic = closed_ || offset_x_m_ != 0.0 || offset_y_m_ != 0.0;
  const auto at = [&](long i) {
    const long k = periodic ? ((i % n) + n) % n : std::clamp(i, 0L, n - 1);
    return nodes_[static_cast<std::size_t>(k)].curvature_1pm;
  };
  return at(g) + f * (at(g + 1) - at(g));
}

double TargetPath::project(double x_m, double y_m, double s_lo, double s_hi,
                           double& distance_m) const noexcept {
  distance_m = 0.0;
  if (nodes_.empty()) {
    return 0.0;
  }
  const double total = total_length_m();
  const double lo = std::clamp(std::min(s_lo, s_hi), 0.0, total);
  const double hi = std::clamp(std::max(s_lo, s_hi), 0.0, total);
  const auto g_lo = static_cast<long>(std::floor(lo / ds_m_));
  const auto g_hi = static_cast<long>(std::ceil(hi / ds_m_));
  long best = g_lo;
  double best_d2 = 1e300;
  for (long g = g_lo; g <= g_hi; ++g) {
    double nx = 0.0;
    double ny = 0.0;
    node_point(g, nx, ny);
    const double d2 = (nx - x_m) * (nx - x_m) + (ny - y_m) * (ny - y_m);
    if (d2 < best_d2) {
      best_d2 = d2;
      best = g;
    }
  }
  // Refine on the two segments beside the best node.
  double best_s = static_cast<double>(best) * ds_m_;
  for (long g = best - 1; g <= best; ++g) {
    if (g < g_lo - 1 || g + 1 > g_hi + 1) {
      continue;
    }
    double ax = 0.0;
    double ay = 0.0;
    double bx = 0.0;
    double by = 0.0;
    node_point(g, ax, ay);
    node_point(g + 1, bx, by);
    const double ex = bx - ax;
    const double ey = by - ay;
    const double len2 = ex * ex + ey * ey;
    if (!(len2 > 0.0)) {
      continue;
    }
    const double f = std::clamp(((x_m - ax) * ex + (y_m - ay) * ey) / len2, 0.0, 1.0);
    const double px = ax + f * ex;
    const double py = ay + f * ey;
    const double d2 = (px - x_m) * (px - x_m) + (py - y_m) * (py - y_m);
    if (d2 <= best_d2) {
      best_d2 = d2;
      best_s = (static_cast<double>(g) + f) * ds_m_;
    }
  }
  distance_m = std::sqrt(best_d2);
  return std::clamp(best_s, lo, hi);
}

double TargetPath::distance_to(double x_m, double y_m) const noexcept {
  double d = 0.0;
  (void)project(x_m, y_m, 0.0, total_length_m(), d);
  return d;
}

}  // namespace cr10::hal
