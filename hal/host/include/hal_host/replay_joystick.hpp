#pragma once
// ReplayJoystick: a recorded operator session played back with its original timing.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hal/joystick.hpp"

namespace cr10::hal {

//! One recorded joystick sample.
struct ReplayRow {
  std::int64_t t_ns = 0;      //!< time of the row relative to the first row [ns]
  float vx = 0.0F;            //!< stick x [stick units], |vx| <= kReplayMaxAbsAxis
  float vy = 0.0F;            //!< stick y [stick units], |vy| <= kReplayMaxAbsAxis
  std::uint32_t buttons = 0;  //!< ButtonBit mask
};

//! Largest axis magnitude a session may contain. Values in (1, 1.5] are replayed unchanged so
//! the core's own range checks can be exercised.
inline constexpr double kReplayMaxAbsAxis = 1.5;

//! Parses a session CSV: a header naming at least t_s, vx, vy, buttons (any order, extra columns
//! ignored), then one row per sample. Blank lines and lines starting with '#' are skipped.
//! Validates: numeric and finite fields, t_s strictly increasing, |vx|, |vy| <= 1.5, buttons a
//! non-negative integer (decimal or 0x hex), at least one row. On failure returns false and
//! sets `error` to "<source>:<line>: <what>". Row times are stored relative to the first row.
//! Start-up only: allocates.
[[nodiscard]] bool parse_session_csv(std::string_view text, std::string_view source,
                                     std::vector<ReplayRow>& rows, std::string& error);

//! Reads the file at `path` and parses it with parse_session_csv. Start-up only.
[[nodiscard]] bool load_session_csv(const std::string& path, std::vector<ReplayRow>& rows,
                                    std::string& error);

//! A Joystick replaying a session: read(now) returns the latest row with
//! t_row <= now - t0, where t0 is the time of the first read (so the first read gets the first
//! row). After the last row's time has passed by one median row interval the session is over:
//! the stick is released and the deadman dropped (still kOk, connected, receive_time_ns = now).
//!
//! With interpolation (the default) a read between two rows at most 3 median row intervals apart
//! returns the linear interpolation of the two, received now (sequence +1 per read), so a tick
//! grid not aligned with the recording sees neither repeated nor skipped samples. Without it, or
//! across a longer gap, the latest row is held: receive_time_ns is then t0 + t_row (its recorded
//! arrival time, so input-age watchdogs see the recorded gaps) and the sequence increments only
//! when a new row is selected. Buttons always come from the latest row.
//! Threads: read() from the tick thread only. Real-time safety: read() neither allocates nor
//! throws nor locks (O(1) amortized: the row index only moves forward).
class ReplayJoystick final : public Joystick {
 public:
  //! A replay of the CSV file at `path`, loaded by init().
  explicit ReplayJoystick(std::string path);
  //! A replay of rows already in memory (t_ns relative, strictly increasing, non-empty).
  explicit ReplayJoystick(std::vector<ReplayRow> rows);

  //! Loads and validates the session (file constructor) or checks the rows.
  [[nodiscard]] bool init(std::string& error) override;

  //! The recorded sample for now_ns [ns]. kNoData before a successful init().
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, JoystickState& out) noexcept override;

  //! Later reads report kDisconnected. Idempotent.
  void shutdown() noexcept override;

  //! "replay:<path>" or "replay:memory".
  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }

  //! Turns interpolation between rows on (default) or off (zero-order hold). Before the first read.
  void set_interpolate(bool on) noexcept { interpolate_ = on; }

  //! The loaded rows.
  [[nodiscard]] const std::vector<ReplayRow>& rows() const noexcept { return rows_; }
  //! Time of the last row relative to the first [ns].
  [[nodiscard]] std::int64_t last_row_ns() const noexcept;
  //! True once the session has ended (see the class comment).
  [[nodiscard]] bool finished() const noexcept { return finished_; }

 private:
  std::string path_;
  std::string name_;
  std::vector<ReplayRow> rows_;
  std::int64_t end_ns_ = 0;
  std::int64_t max_interp_gap_ns_ = 0;  // rows further apart are held, not interpolated
  bool interpolate_ = true;             // relative time at which the session counts as over
  bool initialized_ = false;
  bool shut_down_ = false;
  bool started_ = false;
  bool finished_ = false;
  std::int64_t t0_ns_ = 0;
  std::size_t index_ = 0;
  std::uint64_t sequence_ = 0;
};

}  // namespace cr10::hal
