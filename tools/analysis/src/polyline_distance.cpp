#include "analysis/polyline_distance.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace cr10::analysis {
namespace {

// Relative bound on the rounding error of a computed distance or box distance. The
// error of point_segment_distance_m is a few ulps of the coordinates' magnitude (about 1e-15
// relative); 1e-9 leaves six orders of magnitude of room and costs nothing in pruning at the
// millimetre scale of the metrics.
constexpr double kRelMargin = 1e-9;

struct Offset {
  double x;
  double y;
};

// p minus its nearest point on the segment a-b. The one expression of that nearest point: the
// brute force and the index both take hypot of this (x86-64 has no implicit FMA and the aarch64
// toolchain sets -ffp-contract=off, so inlining does not change a bit).
inline Offset segment_offset(double px, double py, double ax, double ay, double bx,
                             double by) noexcept {
  const double dx = bx - ax;
  const double dy = by - ay;
  const double len2 = dx * dx + dy * dy;
  double u = 0.0;
  if (len2 > 0.0) {
    u = std::clamp(((px - ax) * dx + (py - ay) * dy) / len2, 0.0, 1.0);
  }
  return {px - (ax + u * dx), py - (ay + u * dy)};
}

// Squared distance above which hypot cannot come out below `best` (hypot and the rounded sum of
// squares are within a few ulps of each other; 1e-12 relative is far beyond that). +inf when
// best is so small or large that its square could lose precision.
double square_limit(double best) noexcept {
  if (!(best > 1e-100 && best < 1e100)) {
    return std::numeric_limits<double>::infinity();
  }
  return best * best * (1.0 + 1e-12);
}

}  // namespace

double point_segment_distance_m(double px, double py, double ax, double ay, double bx,
                                double by) noexcept {
  const Offset o = segment_offset(px, py, ax, ay, bx, by);
  return std::hypot(o.x, o.y);
}

PolylineDistance::PolylineDistance(std::vector<double> x_m, std::vector<double> y_m)
    : x_(std::move(x_m)), y_(std::move(y_m)) {
  const std::size_t n = std::min(x_.size(), y_.size());
  x_.resize(n);
  y_.resize(n);
  double scale = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    scale = std::max({scale, std::abs(x_[k]), std::abs(y_[k])});
  }
  margin_m_ = kRelMargin * (1.0 + scale);
  const std::size_t count = segments();
  if (count == 0) {
    return;
  }
  order_.resize(count);
  for (std::size_t k = 0; k < count; ++k) {
    order_[k] = k;
  }
  leaves_ = 1;
  while (leaves_ < count) {
    leaves_ *= 2;
  }
  order_segments(0, count, leaves_);
  // Nodes over padding only keep the empty box (+inf bounds): never visited.
  tree_.assign(leaves_, Box{});
  for (std::size_t i = 1; i < leaves_; ++i) {
    // Node i covers the leaf positions [i·2^h, (i+1)·2^h) - leaves_, h its height.
    std::size_t lo = i;
    std::size_t hi = i + 1;
    while (lo < leaves_) {
      lo *= 2;
      hi *= 2;
    }
    lo -= leaves_;
    hi = std::min(hi - leaves_, count);
    if (lo < hi) {
      fit_box(tree_[i], lo, hi);
    }
  }
}

// The box over the segments at leaf positions [lo, hi): aligned with their mean direction (a
// doubled-angle mean, so that a lap and its way back add up instead of cancelling), holding
// both ends of each.
void PolylineDistance::fit_box(Box& b, std::size_t lo, std::size_t hi) const {
  double a2x = 0.0;  // Σ (cos 2θ, sin 2θ)·length
  double a2y = 0.0;
  for (std::size_t i = lo; i < hi; ++i) {
    const std::size_t k = order_[i];
    const double dx = x_[k + 1] - x_[k];
    const double dy = y_[k + 1] - y_[k];
    const double len = std::hypot(dx, dy);
    if (len > 0.0) {
      a2x += (dx * dx - dy * dy) / len;
      a2y += 2.0 * dx * dy / len;
    }
  }
  const double len = std::hypot(a2x, a2y);
  if (len > 0.0) {
    // Half the doubled angle: cos θ = sqrt((1 + cos 2θ)/2), sin θ with the sign of sin 2θ.
    const double c2 = std::clamp(a2x / len, -1.0, 1.0);
    b.c = std::sqrt(0.5 * (1.0 + c2));
    b.s = std::copysign(std::sqrt(0.5 * (1.0 - c2)), a2y);
  }
  for (std::size_t i = lo; i < hi; ++i) {
    const std::size_t k = order_[i];
    for (std::size_t j = k; j <= k + 1; ++j) {
      const double u = x_[j] * b.c + y_[j] * b.s;
      const double v = y_[j] * b.c - x_[j] * b.s;
      b.u_lo = std::min(b.u_lo, u);
      b.u_hi = std::max(b.u_hi, u);
      b.v_lo = std::min(b.v_lo, v);
      b.v_hi = std::max(b.v_hi, v);
    }
  }
}

// Orders order_[lo, hi) for a subtree of `capacity` leaves (a power of two): the left subtree
// is filled first, split from the right one at the median of the segments' midpoints along the
// wider axis. So the leaves of a node lie together in the plane, whichever lap they are of.
void PolylineDistance::order_segments(std::size_t lo, std::size_t hi, std::size_t capacity) {
  if (hi - lo <= 1 || capacity <= 1) {
    return;
  }
  const std::size_t half = capacity / 2;
  if (hi - lo <= half) {
    order_segments(lo, hi, half);
    return;
  }
  // Midpoints times two: x_[k] + x_[k + 1].
  double x_lo = std::numeric_limits<double>::infinity();
  double x_hi = -x_lo;
  double y_lo = x_lo;
  double y_hi = -x_lo;
  for (std::size_t i = lo; i < hi; ++i) {
    const std::size_t k = order_[i];
    x_lo = std::min(x_lo, x_[k] + x_[k + 1]);
    x_hi = std::max(x_hi, x_[k] + x_[k + 1]);
    y_lo = std::min(y_lo, y_[k] + y_[k + 1]);
    y_hi = std::max(y_hi, y_[k] + y_[k + 1]);
  }
  const std::vector<double>& axis = x_hi - x_lo >= y_hi - y_lo ? x_ : y_;
  const auto begin = order_.begin();
  std::nth_element(begin + static_cast<std::ptrdiff_t>(lo),
                   begin + static_cast<std::ptrdiff_t>(lo + half),
                   begin + static_cast<std::ptrdiff_t>(hi), [&axis](std::size_t a, std::size_t b) {
                     return axis[a] + axis[a + 1] < axis[b] + axis[b + 1];
                   });
  order_segments(lo, lo + half, half);
  order_segments(lo + half, hi, half);
}

double PolylineDistance::box_distance2(const Box& b, double px, double py) noexcept {
  const double u = px * b.c + py * b.s;
  const double v = py * b.c - px * b.s;
  const double du = std::max({b.u_lo - u, u - b.u_hi, 0.0});
  const double dv = std::max({b.v_lo - v, v - b.v_hi, 0.0});
  return du * du + dv * dv;
}

// Takes segment k into the minimum.
void PolylineDistance::visit(std::size_t k, double px, double py, double& best, std::size_t& best_k,
                             double& cut2, double margin) const noexcept {
  const Offset o = segment_offset(px, py, x_[k], y_[k], x_[k + 1], y_[k + 1]);
  if (o.x * o.x + o.y * o.y > square_limit(best)) {
    return;  // hypot would be >= best: cannot change the minimum
  }
  const double d = std::hypot(o.x, o.y);
  if (d < best) {
    best = d;
    best_k = k;
    cut2 = (best + margin) * (best + margin);
  }
}

double PolylineDistance::distance(double px, double py, std::size_t& hint) const noexcept {
  if (x_.empty()) {
    return std::numeric_limits<double>::infinity();
  }
  if (x_.size() == 1) {
    hint = 0;
    return std::hypot(px - x_[0], py - y_[0]);
  }
  // A box may be skipped only when no segment in it can have a computed distance below `best`:
  // its squared distance then exceeds (best + margin)², the margin covering every rounding (of
  // the frame, the projections, the squares and the segment distance).
  const double margin = margin_m_ + kRelMargin * (std::abs(px) + std::abs(py));
  double best = std::numeric_limits<double>::infinity();
  double cut2 = best;
  std::size_t best_k = std::min(hint, segments() - 1);
  // The hinted segment and its neighbours first: a tight bound prunes most of the tree at once.
  const std::size_t seed_lo = best_k > 2 ? best_k - 2 : 0;
  const std::size_t seed_hi = std::min(best_k + 3, segments());
  for (std::size_t k = seed_lo; k < seed_hi; ++k) {
    visit(k, px, py, best, best_k, cut2, margin);
  }
  struct Entry {
    std::size_t node;
    double lower_bound2;
  };
  // Depth-first with the nearer child on top: at most one entry more per tree level.
  std::array<Entry, 2 * 64> stack{};
  std::size_t top = 0;
  if (leaves_ > 1) {
    stack[top++] = {1, box_distance2(tree_[1], px, py)};
  }
  const std::size_t count = segments();
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.lower_bound2 >= cut2) {
      continue;
    }
    const std::size_t l = 2 * e.node;
    if (l >= leaves_) {
      // Leaves: the segments themselves (a segment's own box is no cheaper than its distance).
      for (std::size_t pos = l - leaves_; pos <= l + 1 - leaves_ && pos < count; ++pos) {
        visit(order_[pos], px, py, best, best_k, cut2, margin);
      }
      continue;
    }
    const double dl = box_distance2(tree_[l], px, py);
    const double dr = box_distance2(tree_[l + 1], px, py);
    const Entry near = dl <= dr ? Entry{l, dl} : Entry{l + 1, dr};
    const Entry far = dl <= dr ? Entry{l + 1, dr} : Entry{l, dl};
    if (far.lower_bound2 < cut2) {
      stack[top++] = far;
    }
    if (near.lower_bound2 < cut2) {
      stack[top++] = near;
    }
  }
  hint = best_k;
  return best;
}

}  // namespace cr10::analysis
