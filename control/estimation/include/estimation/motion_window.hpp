#pragma once
// The span of a run in which the arm moves, and the constants that define it for every figure of
// the project (the run summary of cr10-teleop, cr10-analyze, the study): one definition, so that
// a program's summary and the analysis of its log agree (docs/evaluation.md). Offline code.
#include <cstddef>
#include <vector>

namespace cr10::estimation {

//! TCP speed above which the arm counts as moving [m/s].
inline constexpr double kMotionThreshold_mps = 0.01;
//! Fraction of the motion samples left out of the beta fit at each end: the operator's speed
//! ramps at the start and the end are not part of the stroke [-].
inline constexpr double kBetaTrim = 0.05;

//! First to last sample whose speed, from the backward difference to the previous sample,
//! exceeds the threshold.
struct MotionWindow {
  bool found = false;     //!< false: the arm never moved faster than the threshold
  std::size_t first = 0;  //!< index of the first moving sample
  std::size_t last = 0;   //!< index of the last moving sample
  double start_s = 0.0;   //!< t[first] [s]
  double end_s = 0.0;     //!< t[last] [s]
  [[nodiscard]] double duration_s() const noexcept { return end_s - start_s; }  //!< [s]
};

//! Motion window of the path (t_s [s] increasing, x, y [m]) for threshold_mps [m/s]. Samples with
//! a non-positive time step are skipped; unequal lengths use the shortest.
[[nodiscard]] MotionWindow find_motion_window(const std::vector<double>& t_s,
                                              const std::vector<double>& x,
                                              const std::vector<double>& y,
                                              double threshold_mps = kMotionThreshold_mps);

//! True when the step from (x0, y0) to (x1, y1) over dt_s counts as motion: dt_s > 0 and the
//! speed exceeds threshold_mps. The one test behind find_motion_window, for streaming use.
[[nodiscard]] bool is_moving(double x0, double y0, double x1, double y1, double dt_s,
                             double threshold_mps = kMotionThreshold_mps) noexcept;

}  // namespace cr10::estimation
