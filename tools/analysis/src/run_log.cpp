#include "analysis/run_log.hpp"

#include <fstream>
#include <istream>

namespace cr10::analysis {

bool parse_run_log(std::istream& in, RunLog& out, CsvError& error) {
  const std::optional<CsvTable> table = read_csv(in, error);
  if (!table) {
    return false;
  }
  out = RunLog{};
  out.warnings = table->warnings();
  struct Numeric {
    const char* name;
    std::vector<double>* dest;
    bool measured;  // may be "nan" in a FAULT with invalid feedback: the row is left out
  };
  const Numeric columns[] = {
      {"t_s", &out.t_s, false},
      {"joy_vx", &out.joy_vx, false},
      {"joy_vy", &out.joy_vy, false},
      {"curvature", &out.curvature, false},
      {"gain", &out.gain, false},
      {"cmd_vx_mps", &out.cmd_vx_mps, false},
      {"cmd_vy_mps", &out.cmd_vy_mps, false},
      {"tcp_x_m", &out.tcp_x_m, true},
      {"tcp_y_m", &out.tcp_y_m, true},
      {"latency_ns", &out.latency_ns, false},
      {"tau1_nm", &out.tau_nm[0], true},
      {"tau2_nm", &out.tau_nm[1], true},
      {"tau3_nm", &out.tau_nm[2], true},
      {"tau4_nm", &out.tau_nm[3], true},
      {"tau5_nm", &out.tau_nm[4], true},
      {"tau6_nm", &out.tau_nm[5], true},
      {"limit_flags", nullptr, false},
  };
  std::vector<std::size_t> cols;
  for (const Numeric& c : columns) {
    const std::optional<std::size_t> col = table->column(c.name);
    if (!col) {
      error = {table->header_line(), "missing column '" + std::string(c.name) + "'"};
      return false;
    }
    cols.push_back(*col);
  }
  // Rows kept: every numeric field finite; a non-finite measured field leaves the row out.
  std::vector<std::size_t> keep;
  keep.reserve(table->rows());
  std::size_t left_out = 0;
  for (std::size_t r = 0; r < table->rows(); ++r) {
    bool row_ok = true;
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const std::string_view cell = table->cell(r, cols[k]);
      double v = 0.0;
      if (parse_double(cell, v)) {
        continue;
      }
      if (columns[k].measured && is_nonfinite_number(cell)) {
        row_ok = false;
        continue;
      }
      error = {table->line(r), "column '" + std::string(columns[k].name) + "': '" +
                                   std::string(cell) + "' is not a finite number"};
      return false;
    }
    if (row_ok) {
      keep.push_back(r);
    } else {
      ++left_out;
    }
  }
  if (left_out > 0) {
    out.warnings.push_back(std::to_string(left_out) +
                           " rows with non-finite measured values (invalid robot feedback) "
                           "left out");
  }
  std::vector<double> flags;
  for (std::size_t k = 0; k < cols.size(); ++k) {
    std::vector<double>& dest = columns[k].dest != nullptr ? *columns[k].dest : flags;
    dest.resize(keep.size());
    for (std::size_t i = 0; i < keep.size(); ++i) {
      (void)parse_double(table->cell(keep[i], cols[k]), dest[i]);
    }
  }
  if (keep.size() < 2) {
    error = CsvError{table->header_line(), "a run log needs at least 2 rows"};
    return false;
  }
  for (std::size_t i = 1; i < keep.size(); ++i) {
    if (!(out.t_s[i] > out.t_s[i - 1])) {
      error = {table->line(keep[i]), "column 't_s' does not strictly increase"};
      return false;
    }
  }
  const std::optional<std::size_t> state = table->column("state");
  const std::optional<std::size_t> mode = table->column("mode");
  if (!state || !mode) {
    error = CsvError{table->header_line(), "missing column state or mode"};
    return false;
  }
  out.limit_flags.resize(flags.size());
  out.active.resize(flags.size());
  for (std::size_t i = 0; i < flags.size(); ++i) {
    if (flags[i] < 0.0 || flags[i] > 4294967295.0) {
      error = CsvError{table->line(keep[i]), "limit_flags out of range"};
      return false;
    }
    out.limit_flags[i] = static_cast<std::uint32_t>(flags[i]);
    out.active[i] = table->cell(keep[i], *state) == "ACTIVE" ? 1 : 0;
    if (out.mode.empty() && out.active[i] != 0) {
      out.mode = std::string(table->cell(keep[i], *mode));
    }
  }
  if (out.mode.empty()) {
    out.mode = std::string(table->cell(keep[0], *mode));
  }
  return true;
}

bool load_run_log(const std::string& path, RunLog& out, std::string& error) {
  std::ifstream in(path);
  if (!in) {
    error = "cannot open run log '" + path + "'";
    return false;
  }
  CsvError e;
  if (!parse_run_log(in, out, e)) {
    error = path + ": " + e.to_string();
    return false;
  }
  return true;
}

}  // namespace cr10::analysis
