#pragma once
// Metrics of one teleoperation run (docs/evaluation.md): completion time, beta of the executed
// path, torque-rate sums as the paper prints them, path fidelity, limit activity and latency.
// Offline code: allocates; throws only std::bad_alloc.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "analysis/cancel.hpp"
#include "analysis/operator_metrics.hpp"
#include "analysis/run_log.hpp"
#include "estimation/beta.hpp"
#include "estimation/motion_window.hpp"

namespace cr10::analysis {

//! Torque-rate sums over a window of samples.
struct TorqueRateMetrics {
  //! Σ_j max_t |dτ_j/dt| [N·m/s] (the paper's "Σ peak").
  double sum_peak_abs_nmps = 0.0;
  //! sqrt(mean_t((Σ_j dτ_j/dt)²)) [N·m/s]: the paper's RMS, printed as the RMS of the signed sum
  //! of the joint torque rates.
  double rms_signed_sum_nmps = 0.0;
  //! Σ_j sqrt(mean_t((dτ_j/dt)²)) [N·m/s]: the sum of per-joint RMS (what the RMS usually means).
  double sum_joint_rms_nmps = 0.0;
  std::array<double, kLogJoints> peak_abs_nmps{};  //!< per joint max |dτ_j/dt| [N·m/s]
  std::array<double, kLogJoints> rms_nmps{};       //!< per joint RMS of dτ_j/dt [N·m/s]
  std::size_t n = 0;                               //!< samples in the window
};

//! Torque rates dτ_j/dt by central differences on the time stamps (one-sided at the window
//! ends; with sg_window > 0 a Savitzky-Golay derivative of order 2 over that many samples, odd,
//! on the median spacing), then the sums over samples [first, last]. tau[j] has one value per t.
[[nodiscard]] TorqueRateMetrics torque_rate_metrics(
    const std::vector<double>& t_s, const std::array<std::vector<double>, kLogJoints>& tau_nm,
    std::size_t first, std::size_t last, int sg_window = 0);

//! Distance between the executed path and the operator's intended path.
struct PathFidelity {
  bool ok = false;
  double mean_m = 0.0;     //!< mean over executed samples of the distance to the intended path [m]
  double max_m = 0.0;      //!< largest such distance [m]
  std::size_t onset = 0;   //!< sample where the operator's command began (the alignment point)
  bool cancelled = false;  //!< the cancel check stopped it (ok is false)
};

//! The intended path: the operator command scaled by k_v_mps [m/s per stick unit] and
//! integrated with a zero-order hold, p_{k+1} = p_k + k_v·V_k·(t_{k+1} − t_k), starting at the
//! executed position at the command onset (the last sample at or before `window.first` with a
//! zero command: the arm rests there, so the two paths are aligned at the motion start). For each
//! executed sample of the window, the distance to the nearest point of the intended polyline
//! (from the onset to the end of the log); mean and max of these. Zero for a perfect follower.
//! Exactly the result of path_fidelity_brute_force, in O(n log n) for a path that stays near the
//! intended one (PolylineDistance); a non-finite coordinate falls back to the brute force.
//! `cancel` is asked every kCancelCheckInterval samples (true: cancelled, not ok).
[[nodiscard]] PathFidelity path_fidelity(
    const std::vector<double>& t_s, const std::vector<double>& x_m, const std::vector<double>& y_m,
    const std::vector<double>& joy_vx, const std::vector<double>& joy_vy, double k_v_mps,
    const estimation::MotionWindow& window, const CancelCheck& cancel = {});

//! The same by testing every executed sample against every intended segment, O(n²): the
//! definition that path_fidelity is tested against (10^5 samples take minutes).
[[nodiscard]] PathFidelity path_fidelity_brute_force(
    const std::vector<double>& t_s, const std::vector<double>& x_m, const std::vector<double>& y_m,
    const std::vector<double>& joy_vx, const std::vector<double>& joy_vy, double k_v_mps,
    const estimation::MotionWindow& window);

//! Median, 99th percentile (nearest rank) and max of the non-negative values.
struct LatencyStats {
  std::size_t n = 0;
  double median_ns = 0.0;
  double p99_ns = 0.0;
  double max_ns = 0.0;
};
[[nodiscard]] LatencyStats latency_stats(const std::vector<double>& latency_ns);

//! Options of compute_run_metrics.
struct MetricsOptions {
  double k_v_mps = 0.2;  //!< stick unit -> m/s, for the intended path
  double speed_threshold_mps = estimation::kMotionThreshold_mps;  //!< motion window threshold [m/s]
  double beta_trim_fraction = estimation::kBetaTrim;  //!< trimmed at each end of the beta fit
  int torque_sg_window = 0;                           //!< 0: central differences (see above)
  //! Asked between the metrics and inside the long ones (path fidelity, command lag): true
  //! stops compute_run_metrics early with RunMetrics::cancelled set. Empty: never.
  CancelCheck cancel;
};

//! Every metric of one run.
struct RunMetrics {
  estimation::MotionWindow motion;
  double completion_time_s = 0.0;     //!< motion.duration_s() [s]
  double path_length_m = 0.0;         //!< executed path length in the window [m]
  double mean_speed_mps = 0.0;        //!< path_length / completion time [m/s]
  estimation::BetaResult beta;        //!< executed TCP path (OLS + nonlinear sensitivity)
  estimation::BetaResult beta_input;  //!< the intended path over the same window
  TorqueRateMetrics torque;
  PathFidelity fidelity;
  double limit_active_fraction = 0.0;  //!< ACTIVE ticks with any limit flag / ACTIVE ticks
  std::uint32_t limit_flags_seen = 0;  //!< union of the limit flags of ACTIVE ticks
  std::size_t active_ticks = 0;
  LatencyStats latency;
  OperatorEffort effort;   //!< the stick over the motion window (analysis/operator_metrics.hpp)
  CommandLag lag;          //!< executed motion behind K_v x stick over the motion window
  bool cancelled = false;  //!< options.cancel stopped the computation: the metrics are partial
};

//! All metrics of a run log. When the arm never moved, motion.found is false and the motion
//! metrics are zero / not ok.
[[nodiscard]] RunMetrics compute_run_metrics(const RunLog& log, const MetricsOptions& options = {});

}  // namespace cr10::analysis
