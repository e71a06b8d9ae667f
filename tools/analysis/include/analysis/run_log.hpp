#pragma once
// Reader of the controller's run log (docs/log-format.md): the columns the metrics need, by name,
// so extra or reordered columns are accepted. One pass over the text that keeps only those
// columns as numbers (memory about 140 bytes per row, whatever the width of the log). Offline
// code (allocates).
#include <array>
#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <string>
#include <vector>

#include "analysis/cancel.hpp"
#include "analysis/csv.hpp"

namespace cr10::analysis {

//! Number of joints in a run log (tau1_nm .. tau6_nm).
inline constexpr std::size_t kLogJoints = 6;

//! The columns of one run log used by the analysis, one entry per tick row.
struct RunLog {
  std::vector<double> t_s;         //!< tick time [s], strictly increasing
  std::vector<double> joy_vx;      //!< operator command [-1, 1]
  std::vector<double> joy_vy;      //!< operator command [-1, 1]
  std::vector<double> curvature;   //!< the shaper's curvature estimate [1/unit]
  std::vector<double> gain;        //!< shaping gain [-]
  std::vector<double> cmd_vx_mps;  //!< commanded task velocity [m/s]
  std::vector<double> cmd_vy_mps;  //!< commanded task velocity [m/s]
  std::vector<double> tcp_x_m;     //!< measured TCP position in base_link [m]
  std::vector<double> tcp_y_m;     //!< measured TCP position in base_link [m]
  std::vector<double> latency_ns;  //!< joystick sample receipt -> command sent [ns]; < 0: none
  std::vector<std::uint32_t> limit_flags;              //!< control::LimitFlag mask
  std::vector<std::uint8_t> active;                    //!< 1 when the state column is ACTIVE
  std::array<std::vector<double>, kLogJoints> tau_nm;  //!< measured joint torques [N·m]
  std::string mode;  //!< shaping mode of the first ACTIVE row (else of the first row)
  //! What the reader passed over: a cut last line, rows whose measured values were not finite
  //! (the robot's feedback was invalid, a FAULT the log records as "nan").
  std::vector<std::string> warnings;

  [[nodiscard]] std::size_t size() const noexcept { return t_s.size(); }
};

//! How reading a run log ended.
enum class LogReadResult {
  kOk,
  kFailed,     //!< the input is not a run log; the error says where and why
  kCancelled,  //!< the cancel check stopped the reading; `out` is incomplete
};

//! Parses a run log from `in`. @return kFailed with error (line and column) on a missing
//! column, a non-numeric field, non-increasing t_s or fewer than 2 (kept) rows; the format
//! rules are those of read_csv (csv.hpp), and so are its errors. Accepts every log the
//! controller writes: a cut last line and rows with non-finite measured columns (tcp_*, tau*)
//! are left out with a warning in out.warnings. `cancel` is asked every kCancelCheckInterval
//! lines (true: kCancelled, error.line the line reached).
[[nodiscard]] LogReadResult read_run_log(std::istream& in, RunLog& out, CsvError& error,
                                         const CancelCheck& cancel);

//! Reads the run log at `path` (as read_run_log). On kFailed or kCancelled, error is a message
//! naming the file.
[[nodiscard]] LogReadResult read_run_log_file(const std::string& path, RunLog& out,
                                              std::string& error, const CancelCheck& cancel);

//! read_run_log without cancellation. @return true on success.
[[nodiscard]] bool parse_run_log(std::istream& in, RunLog& out, CsvError& error);

//! read_run_log_file without cancellation. @return false with a message naming the file.
[[nodiscard]] bool load_run_log(const std::string& path, RunLog& out, std::string& error);

}  // namespace cr10::analysis
