#pragma once
// Metrics of a closed-loop (tracking) operator's run (docs/evaluation.md section 8): how far the
// executed TCP path lies from the target shown to the operator, how hard the operator worked the
// stick, and how far the executed motion lags the operator's command. Offline code: allocates;
// throws only std::bad_alloc.
#include <cstddef>
#include <functional>
#include <vector>

#include "analysis/cancel.hpp"

namespace cr10::analysis {

//! Distance [m] from a point (x_m, y_m) [m] to the displayed target (e.g. hal::TargetPath).
using TargetDistance = std::function<double(double x_m, double y_m)>;

//! Distance of the executed path from the displayed target.
struct TargetError {
  bool ok = false;
  double mean_m = 0.0;  //!< mean over samples [first, last] of the distance to the target [m]
  double max_m = 0.0;   //!< largest such distance [m]
  std::size_t n = 0;    //!< samples
};

//! Target error of the executed path (x_m, y_m) [m] over samples [first, last], each sample's
//! distance given by `distance`. Not ok when the range is empty or a distance is not finite.
[[nodiscard]] TargetError target_error(const std::vector<double>& x_m,
                                       const std::vector<double>& y_m, std::size_t first,
                                       std::size_t last, const TargetDistance& distance);

//! Options of operator_effort.
struct EffortOptions {
  //! Savitzky-Golay frame (odd) of the stick's value and rate, order 2 [samples]. 41 samples at
  //! 8 ms (0.33 s) remove the 8-12 Hz tremor band, which is involuntary and the same in every
  //! mode, so what remains is the operator's deliberate stick motion.
  int sg_window = 41;
  //! A reversal is counted when the normal rate crosses from below -h to above +h or back
  //! (hysteresis h [stick units/s]), so residual noise around zero is not counted.
  double reversal_hysteresis_per_s = 0.05;
  //! Below this stick deflection the stick has no direction: the normal rate is not evaluated
  //! there [stick units].
  double min_deflection = 0.05;
};

//! How hard the operator worked the stick.
struct OperatorEffort {
  bool ok = false;
  //! sqrt(mean(|du/dt|^2)) of the smoothed stick u = (joy_vx, joy_vy) [stick units/s].
  double rate_rms_per_s = 0.0;
  //! Corrective reversals: sign changes (with hysteresis) of the stick's rate normal to its own
  //! direction, r_n = du/dt . perp(u/|u|) = |u| dtheta/dt (turning left vs right).
  std::size_t reversals = 0;
  double duration_s = 0.0;  //!< t[last] - t[first] [s]
  std::size_t n = 0;        //!< samples
};

//! Operator effort over samples [first, last] of the stick log (t_s uniform within 1 %, joy in
//! stick units). The smoothing runs over the whole window, shifted inward at its ends.
[[nodiscard]] OperatorEffort operator_effort(const std::vector<double>& t_s,
                                             const std::vector<double>& joy_vx,
                                             const std::vector<double>& joy_vy, std::size_t first,
                                             std::size_t last, const EffortOptions& options = {});

//! Delay of the executed motion behind the operator's command.
struct CommandLag {
  bool ok = false;
  double lag_s = 0.0;        //!< delay maximizing the correlation [s], parabolic refinement
  double correlation = 0.0;  //!< normalized correlation at that delay [-1, 1]
  bool cancelled = false;    //!< the cancel check stopped it (ok is false)
};

//! The delay d in [0, max_lag_s] that maximizes the normalized correlation of the command
//! velocity v_cmd(t) (vx_mps, vy_mps) [m/s] with the executed TCP velocity v_tcp(t + d) (the
//! Savitzky-Golay derivative, order 2, `sg_window` samples, of tcp_x_m, tcp_y_m) over samples
//! [first, last] (t_s uniform). Not ok when the window is shorter than 2 max_lag_s or either
//! velocity is zero throughout. `cancel` is asked once per delay (true: not ok, cancelled).
[[nodiscard]] CommandLag command_lag(const std::vector<double>& t_s,
                                     const std::vector<double>& vx_mps,
                                     const std::vector<double>& vy_mps,
                                     const std::vector<double>& tcp_x_m,
                                     const std::vector<double>& tcp_y_m, std::size_t first,
                                     std::size_t last, double max_lag_s = 1.0, int sg_window = 17,
                                     const CancelCheck& cancel = {});

}  // namespace cr10::analysis
