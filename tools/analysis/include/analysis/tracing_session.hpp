#pragma once
// A recorded human tracing (time-stamped pixel positions) turned into a joystick session: the
// velocity an operator's stick would command to draw the same stroke (data/sessions/README.md).
// Offline code (allocates).
#include <iosfwd>
#include <string>

#include "analysis/reference_inputs.hpp"

namespace cr10::analysis {

//! Reads a tracing file: one sample per line, "t_ms x y" (whitespace separated; t in ms,
//! strictly increasing; x, y in pixels). @return false with "<path>:<line>: <what>" on error.
[[nodiscard]] bool load_tracing(const std::string& path, PathSeries& out, std::string& error);
//! Parses tracing text from `in`, as load_tracing does; `source` names it in error messages.
[[nodiscard]] bool parse_tracing(std::istream& in, const std::string& source, PathSeries& out,
                                 std::string& error);

//! How a tracing becomes a session.
struct TracingSessionOptions {
  double dt_s = 0.008;           //!< session sample period [s] (the controller tick)
  double sg_window_s = 0.17;     //!< Savitzky-Golay frame [s] (order 4), about 17 samples at 100 Hz
  double peak_deflection = 0.8;  //!< stick magnitude at the peak speed, (0, 1]
  double lead_s = 0.5;           //!< deadman held, stick centred, before the stroke [s]
  double tail_s = 0.5;           //!< deadman held, stick centred, after the stroke [s]
  double ramp_s = 0.3;           //!< raised-cosine fade of the command at both ends [s]
  bool flip_y = true;            //!< screen y grows downward: flip so stick up = +y
  //! Longest tracing accepted [s]: the work and memory grow with span / dt_s, so one wrong time
  //! stamp must not ask for hours of samples.
  double max_span_s = 3600.0;
};

//! Resamples the positions to dt_s (linear), differentiates with Savitzky-Golay (order 4, frame
//! sg_window_s), flips y, scales so the peak speed is peak_deflection stick units, fades in and
//! out over ramp_s and pads lead_s / tail_s of rest. Times start at 0.
//! @throws std::invalid_argument on fewer than 8 samples, a tracing longer than max_span_s or bad
//! options.
[[nodiscard]] VelocitySeries tracing_to_session(const PathSeries& tracing,
                                                const TracingSessionOptions& options = {});

//! Writes a session CSV (docs/session-format.md): header t_s,vx,vy,buttons; the deadman is
//! released on rows before deadman_from_s [s] and held from then on (a press after a release
//! arms the controller even where a deadman held at start-up is refused). `comment` lines are
//! written first, each prefixed with "# ".
void write_session_csv(std::ostream& out, const VelocitySeries& session,
                       const std::string& comment = {}, double deadman_from_s = 0.1);

}  // namespace cr10::analysis
