#include "analysis/run_log.hpp"

#include <array>
#include <fstream>
#include <istream>
#include <optional>
#include <string_view>

namespace cr10::analysis {
namespace {

// The numeric columns, in the order their errors are reported.
struct Numeric {
  const char* name;
  bool measured;  // may be "nan" in a FAULT with invalid feedback: the row is left out
};
constexpr std::array<Numeric, 17> kNumeric = {{
    {"t_s", false},
    {"joy_vx", false},
    {"joy_vy", false},
    {"curvature", false},
    {"gain", false},
    {"cmd_vx_mps", false},
    {"cmd_vy_mps", false},
    {"tcp_x_m", true},
    {"tcp_y_m", true},
    {"latency_ns", false},
    {"tau1_nm", true},
    {"tau2_nm", true},
    {"tau3_nm", true},
    {"tau4_nm", true},
    {"tau5_nm", true},
    {"tau6_nm", true},
    {"limit_flags", false},
}};
constexpr std::size_t kFlagsColumn = 16;

std::array<std::vector<double>*, kNumeric.size() - 1> destinations(RunLog& out) {
  return {&out.t_s,       &out.joy_vx,     &out.joy_vy,     &out.curvature,
          &out.gain,      &out.cmd_vx_mps, &out.cmd_vy_mps, &out.tcp_x_m,
          &out.tcp_y_m,   &out.latency_ns, &out.tau_nm[0],  &out.tau_nm[1],
          &out.tau_nm[2], &out.tau_nm[3],  &out.tau_nm[4],  &out.tau_nm[5]};
}

bool is_blank(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && is_blank(s.front())) {
    s.remove_prefix(1);
  }
  while (!s.empty() && is_blank(s.back())) {
    s.remove_suffix(1);
  }
  return s;
}

// Splits a line into trimmed fields (views into the line), as read_csv does.
void split(std::string_view line, std::vector<std::string_view>& fields) {
  fields.clear();
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string_view f =
        comma == std::string_view::npos ? line.substr(start) : line.substr(start, comma - start);
    fields.push_back(trim(f));
    if (comma == std::string_view::npos) {
      break;
    }
    start = comma + 1;
  }
}

}  // namespace

// One pass over the stream, keeping only the columns the metrics use (a 10^6-row log of 80
// columns is 0.6 GB of text; a table of every cell would be several GB). The errors are those of
// read_csv followed by the column checks, in the same order of precedence: a structural error
// anywhere (field count, header) before a missing column, before the first bad number, before
// too few rows, before t_s not increasing, before a missing state or mode column, before a bad
// limit_flags value. So the first error of each later kind is remembered while the pass goes on.
LogReadResult read_run_log(std::istream& in, RunLog& out, CsvError& error,
                           const CancelCheck& cancel) {
  out = RunLog{};
  std::string raw;
  std::size_t line_no = 0;
  std::size_t header_line = 0;
  bool have_header = false;
  std::vector<std::string_view> fields;
  std::size_t width = 0;
  std::array<std::size_t, kNumeric.size()> cols{};
  std::optional<CsvError> missing;  // a missing numeric column
  std::optional<std::size_t> state_col;
  std::optional<std::size_t> mode_col;
  std::optional<CsvError> bad_number;
  std::optional<CsvError> not_increasing;
  std::optional<CsvError> bad_flags;
  std::string first_mode;  // mode of the first kept row
  std::size_t left_out = 0;
  const auto dest = destinations(out);
  while (std::getline(in, raw)) {
    ++line_no;
    if (line_no % kCancelCheckInterval == 0 && cancel_requested(cancel)) {
      error = {line_no, "cancelled"};
      return LogReadResult::kCancelled;
    }
    const bool has_line_end = !in.eof();
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') {
      continue;
    }
    split(line, fields);
    if (!have_header) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (fields[i].empty()) {
          error = {line_no, "header: column " + std::to_string(i + 1) + " has no name"};
          return LogReadResult::kFailed;
        }
        for (std::size_t j = 0; j < i; ++j) {
          if (fields[j] == fields[i]) {
            error = {line_no, "header: duplicate column '" + std::string(fields[i]) + "'"};
            return LogReadResult::kFailed;
          }
        }
      }
      width = fields.size();
      header_line = line_no;
      have_header = true;
      const auto find = [&](std::string_view name) -> std::optional<std::size_t> {
        for (std::size_t i = 0; i < fields.size(); ++i) {
          if (fields[i] == name) {
            return i;
          }
        }
        return std::nullopt;
      };
      for (std::size_t k = 0; k < kNumeric.size() && !missing; ++k) {
        const std::optional<std::size_t> c = find(kNumeric[k].name);
        if (!c) {
          missing = CsvError{line_no, "missing column '" + std::string(kNumeric[k].name) + "'"};
        } else {
          cols[k] = *c;
        }
      }
      state_col = find("state");
      mode_col = find("mode");
      continue;
    }
    if (fields.size() != width && !has_line_end) {
      out.warnings.push_back("line " + std::to_string(line_no) + ": last line cut (" +
                             std::to_string(fields.size()) + " of " + std::to_string(width) +
                             " fields, no line end): left out");
      break;
    }
    if (fields.size() != width) {
      error = {line_no, "expected " + std::to_string(width) + " fields, found " +
                            std::to_string(fields.size())};
      return LogReadResult::kFailed;
    }
    if (missing || bad_number) {
      continue;  // only the structure is still checked
    }
    std::array<double, kNumeric.size()> v{};
    bool row_ok = true;
    for (std::size_t k = 0; k < kNumeric.size() && !bad_number; ++k) {
      const std::string_view cell = fields[cols[k]];
      if (parse_double(cell, v[k])) {
        continue;
      }
      if (kNumeric[k].measured && is_nonfinite_number(cell)) {
        row_ok = false;
        continue;
      }
      bad_number = CsvError{line_no, "column '" + std::string(kNumeric[k].name) + "': '" +
                                         std::string(cell) + "' is not a finite number"};
    }
    if (bad_number) {
      continue;
    }
    if (!row_ok) {
      ++left_out;
      continue;
    }
    if (!not_increasing && !out.t_s.empty() && !(v[0] > out.t_s.back())) {
      not_increasing = CsvError{line_no, "column 't_s' does not strictly increase"};
    }
    for (std::size_t k = 0; k < dest.size(); ++k) {
      dest[k]->push_back(v[k]);
    }
    const double flags = v[kFlagsColumn];
    if (!bad_flags && (flags < 0.0 || flags > 4294967295.0)) {
      bad_flags = CsvError{line_no, "limit_flags out of range"};
    }
    out.limit_flags.push_back(bad_flags ? 0U : static_cast<std::uint32_t>(flags));
    if (state_col && mode_col) {
      const bool active = fields[*state_col] == "ACTIVE";
      out.active.push_back(active ? 1 : 0);
      if (out.mode.empty() && active) {
        out.mode = std::string(fields[*mode_col]);
      }
      if (out.t_s.size() == 1) {
        first_mode = std::string(fields[*mode_col]);
      }
    }
  }
  if (in.bad()) {
    error = {line_no, "read error"};
    return LogReadResult::kFailed;
  }
  if (!have_header) {
    error = {line_no == 0 ? 1 : line_no, "empty input: no header line"};
    return LogReadResult::kFailed;
  }
  if (missing) {
    error = *missing;
    return LogReadResult::kFailed;
  }
  if (bad_number) {
    error = *bad_number;
    return LogReadResult::kFailed;
  }
  if (left_out > 0) {
    out.warnings.push_back(std::to_string(left_out) +
                           " rows with non-finite measured values (invalid robot feedback) "
                           "left out");
  }
  if (out.t_s.size() < 2) {
    error = CsvError{header_line, "a run log needs at least 2 rows"};
    return LogReadResult::kFailed;
  }
  if (not_increasing) {
    error = *not_increasing;
    return LogReadResult::kFailed;
  }
  if (!state_col || !mode_col) {
    error = CsvError{header_line, "missing column state or mode"};
    return LogReadResult::kFailed;
  }
  if (bad_flags) {
    error = *bad_flags;
    return LogReadResult::kFailed;
  }
  if (out.mode.empty()) {
    out.mode = first_mode;
  }
  return LogReadResult::kOk;
}

LogReadResult read_run_log_file(const std::string& path, RunLog& out, std::string& error,
                                const CancelCheck& cancel) {
  std::ifstream in(path);
  if (!in) {
    error = "cannot open run log '" + path + "'";
    return LogReadResult::kFailed;
  }
  CsvError e;
  const LogReadResult r = read_run_log(in, out, e, cancel);
  if (r == LogReadResult::kFailed) {
    error = path + ": " + e.to_string();
  } else if (r == LogReadResult::kCancelled) {
    error = path + ": reading cancelled at line " + std::to_string(e.line);
  }
  return r;
}

bool parse_run_log(std::istream& in, RunLog& out, CsvError& error) {
  return read_run_log(in, out, error, {}) == LogReadResult::kOk;
}

bool load_run_log(const std::string& path, RunLog& out, std::string& error) {
  return read_run_log_file(path, out, error, {}) == LogReadResult::kOk;
}

}  // namespace cr10::analysis
