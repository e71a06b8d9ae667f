#pragma once
// Tables of run metrics: one row per run log (cr10-analyze, cr10-replay) and the study tables
// (cr10-study: the reference paper's two tables, with the Δ% columns). Offline code (allocates).
#include <cstddef>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/operator_metrics.hpp"

namespace cr10::analysis {

//! A named run: where it came from and its metrics.
struct NamedRun {
  std::string name;     //!< log file or "<pattern>/<mode>/<rep>"
  std::string pattern;  //!< motion-set name ("" outside a study)
  std::string mode;     //!< shaping mode (from the log)
  int rep = 0;          //!< repetition index
  RunMetrics metrics;
  //! Closed-loop operator runs (cr10-study --operator tracking): the speed persona ("" for other
  //! runs), the target error against the displayed target, the share of the target's length the
  //! executed path got through in order [0, 1] (NaN when there is no target) and the beta of the
  //! operator's own stick input (tremor filtered, the persona's exponent).
  std::string persona;
  TargetError target;
  double target_progress = -1.0;
  estimation::BetaResult stick_beta;
};

//! Column names of the per-run table, in order (also the CSV header and the JSON keys).
[[nodiscard]] const std::vector<std::string>& run_columns();
//! Cells of one row of the per-run table, as text (numbers with fixed precision, "nan" if n/a).
[[nodiscard]] std::vector<std::string> run_cells(const NamedRun& run);

//! Aligned text table of runs (one line each).
void write_runs_text(std::ostream& out, const std::vector<NamedRun>& runs);
//! CSV of runs with run_columns() as header.
void write_runs_csv(std::ostream& out, const std::vector<NamedRun>& runs);
//! JSON array of objects keyed by run_columns() (numbers as numbers, n/a as null).
void write_runs_json(std::ostream& out, const std::vector<NamedRun>& runs);
//! One summary line per run, as cr10-replay prints it.
[[nodiscard]] std::string summary_line(const NamedRun& run);

//! Mean and sample standard deviation (n - 1; 0 for one value) of the finite values.
struct MeanStd {
  double mean = 0.0;
  double std = 0.0;
  std::size_t n = 0;
};
[[nodiscard]] MeanStd mean_std(const std::vector<double>& values);

//! Statistics of one (pattern, mode) cell over its repetitions.
struct ModeStats {
  MeanStd beta, beta_nonlinear, beta_input, completion_s, sum_peak, rms_signed, sum_joint_rms,
      fidelity_mean_m, fidelity_max_m, mean_speed_mps, limit_fraction;
  // Operator metrics (NaN-free only for runs that have them).
  MeanStd target_mean_m, target_max_m, target_progress, effort_rms, reversals, lag_s, stick_beta;
};

//! The statistics of every mode of one pattern (and persona).
struct PatternStats {
  std::string pattern;
  std::string persona;                     //!< "" for scripted runs
  std::map<std::string, ModeStats> modes;  //!< by mode name
};

//! Groups runs by pattern (in the order of `patterns`), persona (in the order of `personas`;
//! the default {""} is the scripted study) and mode.
[[nodiscard]] std::vector<PatternStats> summarize(const std::vector<NamedRun>& runs,
                                                  const std::vector<std::string>& patterns,
                                                  const std::vector<std::string>& personas = {""});

//! Δ% reduction of the deviation from −1/3: 100·(|β_ref + 1/3| − |β + 1/3|)/|β_ref + 1/3|;
//! positive = closer to −1/3 than the reference. NaN when the reference deviation is 0.
[[nodiscard]] double beta_deviation_reduction_pct(double beta_ref, double beta);
//! Relative change 100·(x − ref)/ref [%]; negative = lower than the reference. NaN if ref = 0.
[[nodiscard]] double change_pct(double ref, double x);

//! The study tables in Markdown: beta (mean ± std per mode, Δ% of paper and humanized against
//! direct), completion time / Σ peak |dτ/dt| / Σ RMS dτ/dt (with Δ%), the extra metrics (sum
//! of per-joint RMS, path fidelity, limit activity), and a tally against the goals.
void write_study_markdown(std::ostream& out, const std::vector<PatternStats>& stats,
                          std::size_t repetitions);
//! The same numbers as one CSV table: one row per (pattern, persona, mode).
void write_study_csv(std::ostream& out, const std::vector<PatternStats>& stats);

//! The closed-loop study tables in Markdown (cr10-study --operator tracking): per pattern and
//! persona and mode, the executed beta (and the stick's), target error, operator effort (RMS
//! stick rate, corrective reversals) relative to direct, completion time, lag, Σ RMS dτ/dt; the
//! noise-only controls (`noise`: one PatternStats with persona "noise") beside them; a tally of
//! which mode costs least target error and effort.
void write_tracking_markdown(std::ostream& out, const std::vector<PatternStats>& stats,
                             const std::vector<PatternStats>& noise, std::size_t repetitions);

}  // namespace cr10::analysis
