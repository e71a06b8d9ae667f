#pragma once
// The run loop shared by cr10-teleop, cr10-replay, cr10-study and cr10-jitter: ticks a
// ControlCore on its devices, in lockstep (manual clock, as fast as possible, deterministic) or in
// real time (monotonic clock, absolute deadlines, logger thread), and summarizes the run.
//
// Not real-time code itself except the loop body; set-up, logging and the summary allocate.
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "app/telemetry.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "hal/joystick.hpp"
#include "hal/robot_link.hpp"
#include "platform/realtime.hpp"

namespace cr10::app {

struct RunOptions {
  double duration_s = 0.0;      //!< run length [s]; 0: until the input ends and the arm rests
  double session_end_s = -1.0;  //!< when the input source ends [s] (< 0: unknown / live)
  double settle_s = 1.0;        //!< extra time after session_end_s [s]
  bool realtime = false;        //!< wall-clock ticks (else lockstep on a manual clock)
  bool enter_realtime = false;  //!< with realtime: SCHED_FIFO, mlockall, affinity
  platform::RealtimeRequest realtime_request{};
  bool measure_compute = true;  //!< time the stages (compute_ns); false: logs are identical
  std::string log_path;         //!< CSV run log ("" = none, "-" = stdout)
  const std::atomic<bool>* stop_flag = nullptr;  //!< set (e.g. by SIGINT): controlled stop, end
  std::function<void(double t_s)> progress;      //!< called about every simulated second
  //! Where operator notices go (each new fault cause, a refused re-arm); nullptr: nowhere.
  //! Written by the logger's thread in real-time runs, never by the tick.
  std::FILE* notices = nullptr;
  //! Live telemetry (app/telemetry.hpp); off unless options.telemetry.target.port is set.
  TelemetryOptions telemetry{};
  //! Where the status line is drawn (a terminal, app/status_line.hpp); nullptr: none. Written
  //! by the logger's thread in real-time runs, never by the tick.
  std::FILE* status_line = nullptr;
};

struct RunSummary {
  std::uint64_t ticks = 0;
  std::uint64_t overruns = 0;  //!< ticks that followed skipped periods
  std::uint64_t missed_periods = 0;
  std::uint64_t record_drops = 0;
  std::uint64_t faults_entered = 0;
  std::uint64_t commands_sent = 0;     //!< written and accepted by the link
  std::uint64_t commands_out = 0;      //!< reported sent by the link
  std::uint64_t commands_dropped = 0;  //!< written, never sent (superseded, refused, stale)
  //! The tick clock at the log's time 0 (the first tick) [ns]: CLOCK_MONOTONIC in real time, so
  //! the log's times can be paired with other processes' (cr10-sim --servoj-log); the manual
  //! clock in lockstep.
  std::int64_t t0_ns = 0;
  bool realtime = false;  //!< the run ticked in real time (print_summary shows t0_ns then)
  firmware::CoreState final_state = firmware::CoreState::kIdle;
  std::uint32_t faults = 0;             //!< FaultBit mask at the end
  std::uint32_t fault_causes_seen = 0;  //!< union of every fault bit during the run
  double compute_median_ns = 0.0;
  double compute_p99_ns = 0.0;
  double compute_max_ns = 0.0;
  double completion_time_s = 0.0;  //!< motion start to end (TCP speed threshold)
  double beta = 0.0;               //!< beta of the executed TCP path
  double beta_r2 = 0.0;
  std::size_t beta_n = 0;
  //! Executed-path samples of the run, and those kept for beta (the first kSummaryPathSamples:
  //! the summary's memory is bounded in a run of any length; cr10-analyze reads the whole log).
  std::uint64_t path_samples_total = 0;
  std::uint64_t path_samples_used = 0;
  bool beta_ok = false;
  //! Joystick sample receipt -> the command made from it sent by the link (its send stamp).
  double latency_median_ns = 0.0;
  double latency_max_ns = 0.0;
  double limit_active_fraction = 0.0;  //!< ticks with any limit flag, of ACTIVE ticks
  std::string stop_reason;             //!< what requested the stop that ended the run ("" if none)
  double stop_time_s = 0.0;            //!< stop request -> commanded motion at rest [s]
  std::string log_path;                //!< the run log ("" = none)
  std::uint64_t log_rows = 0;          //!< rows written to the run log
  std::string log_error;     //!< first write error of the run log ("" = none); exit code 1
  std::string stop_error;    //!< the controlled stop did not complete ("" = it did); exit 1
  std::string link_fault;    //!< the link's latched cause and text at the end ("" = none)
  std::string error;         //!< set when the run could not start
  TelemetryStats telemetry;  //!< live telemetry counts (enabled = false: none)
};

//! Runs a session. `joystick` and `link` must be init()ed; the link is activate()d here.
//! Returns the summary; on a start-up failure summary.error is set.
[[nodiscard]] RunSummary run_session(const config::TeleopConfig& config, hal::Joystick& joystick,
                                     hal::RobotLink& link, const RunOptions& options);

//! Prints the summary as the programs show it (a few aligned lines).
void print_summary(const RunSummary& s, std::FILE* out);

//! Longest a controlled stop may take before the run is ended as a failure [s]; a stop takes
//! well under a second at the CR10's limits, so this is reached only if something is broken.
inline constexpr double kStopTimeout_s = 5.0;

//! Executed-path samples the summary keeps for its beta: 2^18, 35 min at the 8 ms tick (6 MiB).
inline constexpr std::size_t kSummaryPathSamples = std::size_t{1} << 18;
//! Samples kept per timing figure of the summary (compute, latency) before thinning to a uniform
//! subsample of the run (512 KiB each).
inline constexpr std::size_t kSummaryStatSamples = std::size_t{1} << 16;

// The motion window (its speed threshold, the beta trim) is estimation's
// (estimation/motion_window.hpp): the summary and cr10-analyze share it.

}  // namespace cr10::app
