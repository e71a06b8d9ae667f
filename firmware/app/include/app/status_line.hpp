#pragma once
// The operator's status line on a terminal during real-time runs: state, mode, TCP speed, gain,
// lag (mode path), faults and missed periods, redrawn in place about four times a second.
//
// Not real-time code: fed by the CSV logger's record observer (the logger thread in real-time
// runs), never by the tick. Formats into a fixed buffer and writes with stdio; no allocation.
#include <cstdint>
#include <cstdio>

#include "control/cr10_model.hpp"
#include "firmware/tick_record.hpp"

namespace cr10::app {

//! Refresh interval of the status line [s] of record time (about 4 Hz).
inline constexpr double kStatusLineRefresh_s = 0.25;

//! One line redrawn with a carriage return; finish() ends it with a newline.
class StatusLine {
 public:
  //! @param out where to draw (a terminal); nullptr: off, every call does nothing.
  StatusLine(std::FILE* out, const control::Cr10Model& model,
             double refresh_s = kStatusLineRefresh_s) noexcept;

  //! Takes one record (in order); redraws when refresh_s of record time has passed.
  void update(const firmware::TickRecord& r) noexcept;
  //! Clears a drawn line so that another message on the same stream starts at column 0; the
  //! next update() draws again.
  void interrupt() noexcept;
  //! Ends a drawn line with a newline (before the summary). Idempotent.
  void finish() noexcept;

  //! Formats the line for a record (no carriage return, no newline) into buf; returns its length.
  //! tcp_speed_mps: the measured TCP speed to show. Exposed for tests.
  static std::size_t format(const firmware::TickRecord& r, double tcp_speed_mps,
                            std::uint64_t missed_total, char* buf, std::size_t capacity) noexcept;

 private:
  std::FILE* out_;
  const control::Cr10Model& model_;
  std::int64_t refresh_ns_;
  std::int64_t next_ns_ = 0;
  bool started_ = false;
  bool shown_ = false;
  std::uint64_t missed_total_ = 0;
  bool have_prev_ = false;
  double prev_t_s_ = 0.0, prev_x_m_ = 0.0, prev_y_m_ = 0.0;
};

}  // namespace cr10::app
