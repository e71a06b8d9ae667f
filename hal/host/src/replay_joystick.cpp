#include "hal_host/replay_joystick.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <utility>

#include "hal_codec/text.hpp"

namespace cr10::hal {

namespace {

using text::trim;

// Splits on commas into `fields` (views into `line`); reuses the vector's storage.
void split(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    if (comma == std::string_view::npos) {
      fields.push_back(trim(line.substr(start)));
      return;
    }
    fields.push_back(trim(line.substr(start, comma - start)));
    start = comma + 1;
  }
}

bool parse_buttons(std::string_view s, std::uint32_t& out) {
  int base = 10;
  if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
    s.remove_prefix(2);
    base = 16;
  }
  return text::parse_integer(s, out, base);
}

std::string where(std::string_view source, std::size_t line) {
  std::string s(source);
  s += ':';
  s += std::to_string(line);
  s += ": ";
  return s;
}

bool check_rows(const std::vector<ReplayRow>& rows, std::string& error) {
  if (rows.empty()) {
    error = "replay session has no rows";
    return false;
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const ReplayRow& r = rows[i];
    if (!std::isfinite(r.vx) || !std::isfinite(r.vy) ||
        std::fabs(static_cast<double>(r.vx)) > kReplayMaxAbsAxis ||
        std::fabs(static_cast<double>(r.vy)) > kReplayMaxAbsAxis) {
      error = "replay row " + std::to_string(i) + ": axis value out of range";
      return false;
    }
    if (i > 0 && r.t_ns <= rows[i - 1].t_ns) {
      error = "replay row " + std::to_string(i) + ": time is not strictly increasing";
      return false;
    }
  }
  return true;
}

}  // namespace

bool parse_session_csv(std::string_view text, std::string_view source, std::vector<ReplayRow>& rows,
                       std::string& error) {
  rows.clear();
  std::vector<std::string_view> fields;
  int col_t = -1;
  int col_vx = -1;
  int col_vy = -1;
  int col_buttons = -1;
  std::size_t columns = 0;
  bool have_header = false;
  double first_t = 0.0;
  double last_t = 0.0;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') {
      continue;
    }
    split(line, fields);
    if (!have_header) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const auto c = static_cast<int>(i);
        const std::string_view f = fields[i];
        int* slot = f == "t_s"       ? &col_t
                    : f == "vx"      ? &col_vx
                    : f == "vy"      ? &col_vy
                    : f == "buttons" ? &col_buttons
                                     : nullptr;
        if (slot != nullptr) {
          if (*slot >= 0) {
            error = where(source, line_no) + "column '" + std::string(f) + "' appears twice";
            return false;
          }
          *slot = c;
        }
      }
      const char* missing = col_t < 0         ? "t_s"
                            : col_vx < 0      ? "vx"
                            : col_vy < 0      ? "vy"
                            : col_buttons < 0 ? "buttons"
                                              : nullptr;
      if (missing != nullptr) {
        error = where(source, line_no) + "header lacks column '" + missing +
                "' (needs t_s,vx,vy,buttons)";
        return false;
      }
      columns = fields.size();
      have_header = true;
      continue;
    }
    if (fields.size() != columns) {
      error = where(source, line_no) + "expected " + std::to_string(columns) + " fields, got " +
              std::to_string(fields.size());
      return false;
    }
    double t = 0.0;
    double vx = 0.0;
    double vy = 0.0;
    std::uint32_t buttons = 0;
    const struct {
      const char* name;
      int col;
      double* out;
    } numbers[] = {{"t_s", col_t, &t}, {"vx", col_vx, &vx}, {"vy", col_vy, &vy}};
    for (const auto& n : numbers) {
      const std::string_view f = fields[static_cast<std::size_t>(n.col)];
      const text::NumberStatus st = text::parse_number(f, *n.out);
      if (st == text::NumberStatus::kNotNumber) {
        error = where(source, line_no) + n.name + " is not a number: '" + std::string(f) + "'";
        return false;
      }
      if (st == text::NumberStatus::kNotFinite) {
        error = where(source, line_no) + n.name + " is not finite: '" + std::string(f) + "'";
        return false;
      }
    }
    const std::string_view bf = fields[static_cast<std::size_t>(col_buttons)];
    if (!parse_buttons(bf, buttons)) {
      error = where(source, line_no) + "buttons is not a non-negative integer: '" +
              std::string(bf) + "'";
      return false;
    }
    if (std::fabs(vx) > kReplayMaxAbsAxis || std::fabs(vy) > kReplayMaxAbsAxis) {
      error = where(source, line_no) + "axis value beyond +-1.5: vx=" +
              std::string(fields[static_cast<std::size_t>(col_vx)]) +
              " vy=" + std::string(fields[static_cast<std::size_t>(col_vy)]);
      return false;
    }
    if (rows.empty()) {
      first_t = t;
    } else if (!(t > last_t)) {
      error = where(source, line_no) + "t_s " +
              std::string(fields[static_cast<std::size_t>(col_t)]) +
              " is not after the previous row";
      return false;
    }
    ReplayRow row;
    row.t_ns = std::llround((t - first_t) * 1e9);
    if (!rows.empty() && row.t_ns <= rows.back().t_ns) {
      error = where(source, line_no) + "t_s is less than 1 ns after the previous row";
      return false;
    }
    row.vx = static_cast<float>(vx);
    row.vy = static_cast<float>(vy);
    row.buttons = buttons;
    rows.push_back(row);
    last_t = t;
  }
  if (!have_header) {
    error = where(source, line_no) + "no header (needs t_s,vx,vy,buttons)";
    return false;
  }
  if (rows.empty()) {
    error = where(source, line_no) + "no data rows";
    return false;
  }
  return true;
}

bool load_session_csv(const std::string& path, std::vector<ReplayRow>& rows, std::string& error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = path + ": cannot open the session file";
    return false;
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return parse_session_csv(buffer.str(), path, rows, error);
}

ReplayJoystick::ReplayJoystick(std::string path)
    : path_(std::move(path)), name_("replay:" + path_) {}

ReplayJoystick::ReplayJoystick(std::vector<ReplayRow> rows)
    : name_("replay:memory"), rows_(std::move(rows)) {}

bool ReplayJoystick::init(std::string& error) {
  initialized_ = false;
  if (!path_.empty()) {
    if (!load_session_csv(path_, rows_, error)) {
      return false;
    }
  } else if (!check_rows(rows_, error)) {
    return false;
  }
  // Hold the last row for one typical row interval so a tick grid not aligned with the
  // recording still sees it.
  std::int64_t hold_ns = 0;
  if (rows_.size() >= 2) {
    std::vector<std::int64_t> gaps;
    gaps.reserve(rows_.size() - 1);
    for (std::size_t i = 1; i < rows_.size(); ++i) {
      gaps.push_back(rows_[i].t_ns - rows_[i - 1].t_ns);
    }
    std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2),
                     gaps.end());
    hold_ns = gaps[gaps.size() / 2];
  }
  end_ns_ = rows_.back().t_ns + hold_ns;
  max_interp_gap_ns_ = 3 * hold_ns;
  initialized_ = true;
  shut_down_ = false;
  started_ = false;
  finished_ = false;
  index_ = 0;
  sequence_ = 0;
  return true;
}

std::int64_t ReplayJoystick::last_row_ns() const noexcept {
  return rows_.empty() ? 0 : rows_.back().t_ns;
}

DeviceStatus ReplayJoystick::read(std::int64_t now_ns, JoystickState& out) noexcept {
  if (shut_down_) {
    out = JoystickState{};
    out.receive_time_ns = now_ns;
    return DeviceStatus::kDisconnected;
  }
  if (!initialized_) {
    out = JoystickState{};
    return DeviceStatus::kNoData;
  }
  if (!started_) {
    started_ = true;
    t0_ns_ = now_ns;
    index_ = 0;
    sequence_ = 1;
  }
  const std::int64_t rel = now_ns - t0_ns_;
  out.connected = true;
  if (finished_ || rel > end_ns_) {
    if (!finished_) {
      finished_ = true;
      ++sequence_;
    }
    out.vx = 0.0F;
    out.vy = 0.0F;
    out.buttons = 0;
    out.receive_time_ns = now_ns;  // a fresh "operator let go" sample, not a stale one
    out.sequence = sequence_;
    return DeviceStatus::kOk;
  }
  // The index only moves forward: a monotonic tick clock never needs an earlier row.
  std::size_t i = index_;
  while (i + 1 < rows_.size() && rows_[i + 1].t_ns <= rel) {
    ++i;
  }
  if (i != index_) {
    sequence_ += 1;
    index_ = i;
  }
  const ReplayRow& row = rows_[index_];
  if (row.t_ns > rel) {
    // Only possible if now went backwards before the first row: nothing recorded yet.
    out = JoystickState{};
    out.connected = true;
    return DeviceStatus::kNoData;
  }
  out.buttons = row.buttons;
  if (interpolate_ && index_ + 1 < rows_.size() &&
      rows_[index_ + 1].t_ns - row.t_ns <= max_interp_gap_ns_) {
    // The operator's stick is continuous: between two recorded samples it is sampled where the
    // tick falls, so a tick grid not aligned with the recording sees no repeated or skipped
    // samples (which would read as acceleration spikes). Longer gaps are held, not bridged.
    const ReplayRow& next = rows_[index_ + 1];
    const float f = static_cast<float>(rel - row.t_ns) / static_cast<float>(next.t_ns - row.t_ns);
    out.vx = row.vx + f * (next.vx - row.vx);
    out.vy = row.vy + f * (next.vy - row.vy);
    out.receive_time_ns = now_ns;
    out.sequence = ++sequence_;
    return DeviceStatus::kOk;
  }
  out.vx = row.vx;
  out.vy = row.vy;
  out.receive_time_ns = t0_ns_ + row.t_ns;
  out.sequence = sequence_;
  return DeviceStatus::kOk;
}

void ReplayJoystick::shutdown() noexcept {
  shut_down_ = true;
}

}  // namespace cr10::hal
