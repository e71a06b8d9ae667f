#include "app/status_line.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "control/kinematics.hpp"
#include "control/shaping.hpp"

namespace cr10::app {

StatusLine::StatusLine(std::FILE* out, const control::Cr10Model& model, double refresh_s) noexcept
    : out_(out), model_(model), refresh_ns_(static_cast<std::int64_t>(refresh_s * 1e9)) {}

std::size_t StatusLine::format(const firmware::TickRecord& r, double tcp_speed_mps,
                               std::uint64_t missed_total, char* buf,
                               std::size_t capacity) noexcept {
  const auto mode = static_cast<control::ShapingMode>(r.mode);
  char lag[40] = "";
  if (mode == control::ShapingMode::kPath) {
    std::snprintf(lag, sizeof lag, " lag %4.1f mm %4.2f s", r.lag_m * 1e3, r.lag_s);
  }
  // The first cause by name and how many more: the line must not wrap on a terminal.
  char faults[40] = "none";
  if (r.faults != 0U) {
    const std::uint32_t first = firmware::first_fault(r.faults);
    const int more = __builtin_popcount(r.faults) - 1;
    if (more > 0) {
      std::snprintf(faults, sizeof faults, "%s+%d", firmware::fault_name(first), more);
    } else {
      std::snprintf(faults, sizeof faults, "%s", firmware::fault_name(first));
    }
  }
  const int n = std::snprintf(
      buf, capacity, "%6.1f s %-8s %-9s v %5.3f m/s gain %4.2f%s faults %s missed %llu",
      static_cast<double>(r.t_ns) * 1e-9, firmware::to_string(r.state), control::to_string(mode),
      std::isfinite(tcp_speed_mps) ? tcp_speed_mps : 0.0, r.gain, lag, faults,
      static_cast<unsigned long long>(missed_total));
  if (n < 0 || capacity == 0) {
    return 0;
  }
  return std::min(static_cast<std::size_t>(n), capacity - 1);
}

void StatusLine::update(const firmware::TickRecord& r) noexcept {
  if (out_ == nullptr) {
    return;
  }
  missed_total_ += r.missed;
  if (started_ && r.t_ns < next_ns_) {
    return;
  }
  started_ = true;
  next_ns_ = r.t_ns + refresh_ns_;
  // Mean TCP speed since the previous redraw: forward kinematics 4 times a second, not per tick.
  control::Vec6 q;
  for (int i = 0; i < control::kJoints; ++i) {
    q[i] = r.q_rad[static_cast<std::size_t>(i)];
  }
  double v_mps = 0.0;
  const double t_s = static_cast<double>(r.t_ns) * 1e-9;
  if (q.allFinite()) {
    const control::Vec3 p = control::tcp_pose(model_, q).translation();
    if (have_prev_ && t_s > prev_t_s_) {
      v_mps = std::hypot(p.x() - prev_x_m_, p.y() - prev_y_m_) / (t_s - prev_t_s_);
    }
    have_prev_ = true;
    prev_t_s_ = t_s;
    prev_x_m_ = p.x();
    prev_y_m_ = p.y();
  } else {
    have_prev_ = false;
  }
  char line[160];
  const std::size_t n = format(r, v_mps, missed_total_, line, sizeof line);
  // \r and "erase to end of line": redraw in place, whatever the previous line's length.
  std::fputs("\r\033[K", out_);
  std::fwrite(line, 1, n, out_);
  std::fflush(out_);
  shown_ = true;
}

void StatusLine::interrupt() noexcept {
  if (out_ != nullptr && shown_) {
    std::fputs("\r\033[K", out_);
    shown_ = false;
    started_ = false;  // draw again at the next record
  }
}

void StatusLine::finish() noexcept {
  if (out_ != nullptr && shown_) {
    std::fputs("\n", out_);
    std::fflush(out_);
    shown_ = false;
  }
}

}  // namespace cr10::app
