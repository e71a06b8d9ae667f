#pragma once
// Distance from points to a fixed planar polyline, exact and fast: the path fidelity asks it for
// every executed sample of a run against the intended path of the same run (10^6 x 10^6 segment
// tests by brute force). Offline code: allocates at construction, queries do not allocate.
#include <cstddef>
#include <limits>
#include <vector>

namespace cr10::analysis {

//! Distance [m] from p to the segment a-b (a point when a = b). The one formula both the brute
//! force and PolylineDistance use, so that they agree to the last bit.
[[nodiscard]] double point_segment_distance_m(double px, double py, double ax, double ay, double bx,
                                              double by) noexcept;

//! Nearest distance from a point to the polyline through vertices (x_m[k], y_m[k]).
//!
//! The result is exactly (bit for bit) the minimum of point_segment_distance_m over every
//! segment, or the distance to the single vertex of a one-vertex polyline; only how many
//! segments are looked at differs. The segments are ordered by median splits of their midpoints
//! (a k-d order, so that the laps of a path that passes the same place many times share tree
//! nodes) under a binary tree of oriented boxes, each aligned with the mean direction of the
//! segments below it: a node holding many nearly parallel laps is a thin box, so a point sees
//! the laps apart even from a metre away. A query descends the tree nearer child first and
//! skips every box farther than the best distance found so far plus a rounding margin, so that
//! no segment whose computed distance could be smaller is ever skipped. Coordinates must be
//! finite (path_fidelity falls back to the brute force otherwise). Memory: about 56 bytes per
//! segment besides the vertices.
class PolylineDistance {
 public:
  //! Indexes the polyline through x_m, y_m [m] (equal lengths; the shorter one counts).
  PolylineDistance(std::vector<double> x_m, std::vector<double> y_m);

  //! Distance [m] from (px, py) [m] to the polyline; +inf for an empty one. `hint` is a segment
  //! index near the answer (the previous query's, for a point that moved little): the search
  //! starts there, which only makes it faster; it is set to the nearest segment found.
  [[nodiscard]] double distance(double px, double py, std::size_t& hint) const noexcept;

  //! Number of segments (vertices - 1; 0 for fewer than 2 vertices).
  [[nodiscard]] std::size_t segments() const noexcept { return x_.size() < 2 ? 0 : x_.size() - 1; }

 private:
  // A box in the frame of the direction (c, s): u = (x, y)·(c, s), v = (x, y)·(-s, c).
  struct Box {
    double c = 1.0;
    double s = 0.0;
    double u_lo = std::numeric_limits<double>::infinity();
    double u_hi = -std::numeric_limits<double>::infinity();
    double v_lo = std::numeric_limits<double>::infinity();
    double v_hi = -std::numeric_limits<double>::infinity();
  };
  [[nodiscard]] static double box_distance2(const Box& b, double px, double py) noexcept;
  void visit(std::size_t k, double px, double py, double& best, std::size_t& best_k, double& cut2,
             double margin) const noexcept;
  void order_segments(std::size_t lo, std::size_t hi, std::size_t capacity);
  void fit_box(Box& b, std::size_t lo, std::size_t hi) const;

  std::vector<double> x_;
  std::vector<double> y_;
  std::vector<std::size_t> order_;  // segment at leaf position i (tree order)
  std::size_t leaves_ = 0;          // power of two >= the number of segments
  std::vector<Box> tree_;  // internal nodes, heap layout: 1 is the root, children 2i and 2i+1
                           // (a child >= leaves_ is the leaf position child - leaves_)
  double margin_m_ = 0.0;  // bound on the rounding errors of one distance [m]
};

}  // namespace cr10::analysis
