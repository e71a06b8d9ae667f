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
  struct Numeric {
    const char* name;
    std::vector<double>* dest;
  };
  const Numeric columns[] = {
      {"t_s", &out.t_s},
      {"joy_vx", &out.joy_vx},
      {"joy_vy", &out.joy_vy},
      {"curvature", &out.curvature},
      {"gain", &out.gain},
      {"cmd_vx_mps", &out.cmd_vx_mps},
      {"cmd_vy_mps", &out.cmd_vy_mps},
      {"tcp_x_m", &out.tcp_x_m},
      {"tcp_y_m", &out.tcp_y_m},
      {"latency_ns", &out.latency_ns},
      {"tau1_nm", &out.tau_nm[0]},
      {"tau2_nm", &out.tau_nm[1]},
      {"tau3_nm", &out.tau_nm[2]},
      {"tau4_nm", &out.tau_nm[3]},
      {"tau5_nm", &out.tau_nm[4]},
      {"tau6_nm", &out.tau_nm[5]},
  };
  for (const Numeric& c : columns) {
    if (!numeric_column(*table, c.name, *c.dest, error)) {
      return false;
    }
  }
  if (table->rows() < 2) {
    error = CsvError{table->header_line(), "a run log needs at least 2 rows"};
    return false;
  }
  if (!check_strictly_increasing(*table, out.t_s, "t_s", error)) {
    return false;
  }
  std::vector<double> flags;
  if (!numeric_column(*table, "limit_flags", flags, error)) {
    return false;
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
      error = CsvError{table->line(i), "limit_flags out of range"};
      return false;
    }
    out.limit_flags[i] = static_cast<std::uint32_t>(flags[i]);
    out.active[i] = table->cell(i, *state) == "ACTIVE" ? 1 : 0;
    if (out.mode.empty() && out.active[i] != 0) {
      out.mode = std::string(table->cell(i, *mode));
    }
  }
  if (out.mode.empty()) {
    out.mode = std::string(table->cell(0, *mode));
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
