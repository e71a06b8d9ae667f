#pragma once
// TargetPath: the shape a simulated operator is shown, as a planar curve in metres parameterized
// by arc length, repeated for a number of laps, with the lookups a tracking operator needs per
// tick (point, tangent, curvature, nearest point in a window).
#include <cstddef>
#include <string>
#include <vector>

namespace cr10::hal {

//! One node of a lap: position [m], unit tangent, unsigned curvature [1/m].
struct TargetNode {
  double x_m = 0.0;
  double y_m = 0.0;
  double tx = 1.0;
  double ty = 0.0;
  double curvature_1pm = 0.0;
};

//! A target curve. Built (allocating) from one lap sampled at uniform arc length; then every
//! query is a fixed-cost, allocation-free, noexcept lookup.
class TargetPath {
 public:
  TargetPath() = default;

  //! Builds from `lap` (at least 8 points, in order; any spacing), resampled to `nodes` nodes at
  //! uniform arc length. `closed`: the lap ends where it starts (the last point may repeat the
  //! first). `lap_offset_*` [m]: the shift from one lap to the next (a sinusoid advances by its
  //! wavelength; 0 for a closed shape). `laps` >= 1. `smooth_m` > 0: Gaussian smoothing of the
  //! positions along the arc with that standard deviation [m] (for recorded, noisy shapes).
  //! Returns false with a message on bad input.
  [[nodiscard]] bool build(const std::vector<double>& x_m, const std::vector<double>& y_m,
                           bool closed, double lap_offset_x_m, double lap_offset_y_m, int laps,
                           std::size_t nodes, double smooth_m, std::string& error);

  //! Moves the whole target so that its start point is (x0_m, y0_m) [m].
  void anchor_at(double x0_m, double y0_m) noexcept;

  [[nodiscard]] bool valid() const noexcept { return nodes_.size() >= 2; }
  [[nodiscard]] double lap_length_m() const noexcept { return lap_length_m_; }            //!< [m]
  [[nodiscard]] double total_length_m() const noexcept { return lap_length_m_ * laps_; }  //!< [m]
  [[nodiscard]] int laps() const noexcept { return static_cast<int>(laps_); }
  [[nodiscard]] bool closed() const noexcept { return closed_; }
  [[nodiscard]] double node_spacing_m() const noexcept { return ds_m_; }  //!< [m]
  //! The nodes of one lap, not anchored (the first lap starts at nodes()[0] + anchor()).
  [[nodiscard]] const std::vector<TargetNode>& lap_nodes() const noexcept { return nodes_; }

  //! Position at arc length s_m [m] from the start (clamped to [0, total_length_m()]).
  void point(double s_m, double& x_m, double& y_m) const noexcept;
  //! Unit tangent at s_m [m] (linear interpolation of the node tangents, renormalized).
  void tangent(double s_m, double& tx, double& ty) const noexcept;
  //! Curvature at s_m [m] [1/m].
  [[nodiscard]] double curvature(double s_m) const noexcept;
  //! Arc length [m] of the point of the target nearest to (x_m, y_m) among s in [s_lo, s_hi]
  //! (clamped to the target): a node scan, then the projection on the neighbouring segments.
  //! `distance_m` receives the distance [m]. Cost proportional to (s_hi - s_lo) / spacing.
  [[nodiscard]] double project(double x_m, double y_m, double s_lo, double s_hi,
                               double& distance_m) const noexcept;
  //! Distance [m] from (x_m, y_m) to the nearest point of the whole target (every lap).
  [[nodiscard]] double distance_to(double x_m, double y_m) const noexcept;

 private:
  void node_point(long index, double& x_m, double& y_m) const noexcept;

  std::vector<TargetNode> nodes_;  // one lap; closed: nodes_.size() nodes, the next wraps
  bool closed_ = false;
  double lap_length_m_ = 0.0;
  double ds_m_ = 0.0;
  double laps_ = 1.0;
  double offset_x_m_ = 0.0;
  double offset_y_m_ = 0.0;
  double anchor_x_m_ = 0.0;
  double anchor_y_m_ = 0.0;
};

}  // namespace cr10::hal
