// The one-pass run-log reader against the reader it replaced, kept here as the oracle: a whole
// CsvTable (read_csv) and then the column checks. Seeded random logs and seeded random damage
// (cut lines, deleted or doubled fields, nan, non-increasing times, missing or duplicate
// columns, blank and comment lines, CR line ends) must give the same verdict, the same error
// line and message, and on success the same columns, warnings and mode. Also the cancel check.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/csv.hpp"
#include "analysis/run_log.hpp"

using namespace cr10::analysis;

namespace {

// The reader before the one-pass version, verbatim.
bool reference_parse_run_log(std::istream& in, RunLog& out, CsvError& error) {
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

std::string make_log(std::mt19937_64& rng, int rows, bool shuffled_columns) {
  std::vector<std::string> names = {
      "t_s",       "tick",       "state",       "mode",       "joy_vx",      "joy_vy",
      "curvature", "gain",       "cmd_vx_mps",  "cmd_vy_mps", "limit_flags", "tau1_nm",
      "tau2_nm",   "tau3_nm",    "tau4_nm",     "tau5_nm",    "tau6_nm",     "tcp_x_m",
      "tcp_y_m",   "latency_ns", "fault_causes"};
  if (shuffled_columns) {
    std::shuffle(names.begin(), names.end(), rng);
  }
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::string text;
  for (std::size_t c = 0; c < names.size(); ++c) {
    if (c > 0) {
      text += ',';
    }
    text += names[c];
  }
  text += '\n';
  const char* states[] = {"IDLE", "ACTIVE", "STOPPING", "FAULT"};
  const char* modes[] = {"direct", "paper", "humanized", "path"};
  for (int r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < names.size(); ++c) {
      char cell[64];
      const std::string& n = names[c];
      if (n == "t_s") {
        std::snprintf(cell, sizeof cell, "%.6f", 0.008 * r);
      } else if (n == "tick") {
        std::snprintf(cell, sizeof cell, "%d", r);
      } else if (n == "state") {
        std::snprintf(cell, sizeof cell, "%s", states[(r / 7) % 4]);
      } else if (n == "mode") {
        std::snprintf(cell, sizeof cell, "%s", modes[(r / 11) % 4]);
      } else if (n == "limit_flags") {
        std::snprintf(cell, sizeof cell, "%d", (r % 5) * 3);
      } else if (n == "fault_causes") {
        std::snprintf(cell, sizeof cell, "%s", r % 3 == 0 ? "none" : "robot-alarm+tracking");
      } else {
        std::snprintf(cell, sizeof cell, "%.9f", u(rng));
      }
      if (c > 0) {
        text += ',';
      }
      text += cell;
    }
    text += '\n';
  }
  return text;
}

// Sets the cell of `column` (found by the header's first line) in data line `row` (0-based,
// counting lines after the header) to `value`; no change when either is not there.
std::string set_cell(std::string text, std::size_t row, const std::string& column,
                     const std::string& value) {
  const std::size_t header_end = text.find('\n');
  if (header_end == std::string::npos) {
    return text;
  }
  std::size_t col = 0;
  std::size_t start = 0;
  bool found = false;
  while (start <= header_end) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string::npos || comma > header_end) {
      comma = header_end;
    }
    if (text.substr(start, comma - start) == column) {
      found = true;
      break;
    }
    ++col;
    start = comma + 1;
  }
  std::size_t line = header_end + 1;
  for (std::size_t r = 0; r < row && line < text.size(); ++r) {
    const std::size_t next = text.find('\n', line);
    line = next == std::string::npos ? text.size() : next + 1;
  }
  if (!found || line >= text.size()) {
    return text;
  }
  std::size_t cell = line;
  for (std::size_t c = 0; c < col; ++c) {
    const std::size_t comma = text.find(',', cell);
    if (comma == std::string::npos || comma > text.find('\n', line)) {
      return text;
    }
    cell = comma + 1;
  }
  const std::size_t end = std::min(text.find(',', cell), text.find('\n', cell));
  text.replace(cell, end == std::string::npos ? std::string::npos : end - cell, value);
  return text;
}

// One random damage of the text, of the kinds a crashed writer, a hand edit or a wrong file give.
std::string damage(std::string text, std::mt19937_64& rng) {
  std::uniform_int_distribution<std::size_t> pos(0, text.size() - 1);
  std::uniform_int_distribution<int> kind(0, 17);
  std::uniform_int_distribution<std::size_t> row(0, 12);
  const std::size_t p = pos(rng);
  const std::size_t line_start =
      text.rfind('\n', p) == std::string::npos ? 0 : text.rfind('\n', p) + 1;
  const std::size_t comma = text.find(',', p);
  switch (kind(rng)) {
    case 0:  // cut anywhere (a crash), with or without the line end
      return text.substr(0, p);
    case 1:  // a field removed
      if (comma != std::string::npos) {
        text.erase(comma, 1);
      }
      return text;
    case 2:  // a field added
      text.insert(p, ",");
      return text;
    case 3:  // a measured or unmeasured value made nan
      if (comma != std::string::npos) {
        text.insert(comma + 1, "nan");
      }
      return text;
    case 4:  // a value replaced by text
      text.insert(p, "x");
      return text;
    case 5:  // a blank line, a comment line, spaces
      text.insert(line_start, p % 2 == 0 ? "\n" : "# note\n");
      return text;
    case 6:  // CR line ends and padding
      text.insert(line_start, "  ");
      if (const std::size_t end = text.find('\n', line_start); end != std::string::npos) {
        text.insert(end, " \r");
      }
      return text;
    case 7: {  // a line doubled: t_s no longer increases
      const std::size_t end = text.find('\n', line_start);
      if (end != std::string::npos) {
        text.insert(line_start, text.substr(line_start, end - line_start + 1));
      }
      return text;
    }
    case 8: {  // a column renamed in the header (missing), or doubled (duplicate)
      const std::size_t hc = text.find(',', std::min(p, text.find('\n')));
      if (hc != std::string::npos && hc < text.find('\n')) {
        text.insert(hc, p % 2 == 0 ? "_x" : "");
        if (p % 2 == 1) {
          text.insert(0, "t_s,");
        }
      }
      return text;
    }
    case 9:  // -nan and inf as printf writes them
      if (comma != std::string::npos) {
        text.insert(comma + 1, p % 2 == 0 ? "-nan" : "inf");
      }
      return text;
    case 10:  // limit flags out of range
      text.insert(p, "-");
      return text;
    case 11:  // only the header and a row
      return text.substr(0, text.find('\n', text.find('\n') + 1) + 1);
    case 12:  // nothing
      return std::string();
    case 14:  // limit flags out of range in one row
      return set_cell(text, row(rng), "limit_flags", p % 2 == 0 ? "-3" : "5e9");
    case 15:  // time going back in one row
      return set_cell(text, row(rng), "t_s", p % 2 == 0 ? "0" : "-1");
    case 16:  // a measured value invalid (left out) or an unmeasured one (an error)
      return set_cell(text, row(rng), p % 2 == 0 ? "tcp_y_m" : "gain", "nan");
    case 17: {  // the state or mode column renamed (its name is in the header only)
      const std::string name = p % 2 == 0 ? "state" : "mode";
      const std::size_t at = text.find(name);
      if (at != std::string::npos && at < text.find('\n')) {
        text.replace(at, name.size(), "x");
      }
      return text;
    }
    default:  // the last line end removed
      if (!text.empty() && text.back() == '\n') {
        text.pop_back();
      }
      return text;
  }
}

void require_same(const std::string& text) {
  std::istringstream a(text);
  std::istringstream b(text);
  RunLog ra;
  RunLog rb;
  CsvError ea;
  CsvError eb;
  const bool ok_ref = reference_parse_run_log(a, ra, ea);
  const bool ok_new = parse_run_log(b, rb, eb);
  REQUIRE(ok_new == ok_ref);
  if (!ok_ref) {
    REQUIRE(eb.line == ea.line);
    REQUIRE(eb.message == ea.message);
    return;
  }
  REQUIRE(rb.size() == ra.size());
  CHECK(rb.t_s == ra.t_s);
  CHECK(rb.joy_vx == ra.joy_vx);
  CHECK(rb.joy_vy == ra.joy_vy);
  CHECK(rb.curvature == ra.curvature);
  CHECK(rb.gain == ra.gain);
  CHECK(rb.cmd_vx_mps == ra.cmd_vx_mps);
  CHECK(rb.cmd_vy_mps == ra.cmd_vy_mps);
  CHECK(rb.tcp_x_m == ra.tcp_x_m);
  CHECK(rb.tcp_y_m == ra.tcp_y_m);
  CHECK(rb.latency_ns == ra.latency_ns);
  CHECK(rb.limit_flags == ra.limit_flags);
  CHECK(rb.active == ra.active);
  for (std::size_t j = 0; j < kLogJoints; ++j) {
    CHECK(rb.tau_nm[j] == ra.tau_nm[j]);
  }
  CHECK(rb.mode == ra.mode);
  CHECK(rb.warnings == ra.warnings);
}

}  // namespace

TEST_CASE("the one-pass run-log reader agrees with the table reader on damaged logs", "[run_log]") {
  std::mt19937_64 rng(424242);
  int failures = 0;
  int successes = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = make_log(rng, 3 + trial % 25, trial % 3 == 0);
    const int damages = trial % 4;  // 0: intact
    for (int d = 0; d < damages && !text.empty(); ++d) {
      text = damage(text, rng);
    }
    INFO("trial " << trial << ":\n" << text);
    require_same(text);
    std::istringstream in(text);
    RunLog l;
    CsvError e;
    (parse_run_log(in, l, e) ? successes : failures) += 1;
  }
  // Both verdicts occur often enough for the comparison to mean something.
  CHECK(successes > 800);
  CHECK(failures > 800);
}

TEST_CASE("reading a run log stops at the cancel check", "[run_log][cancel]") {
  std::mt19937_64 rng(5);
  const std::string text = make_log(rng, 3 * static_cast<int>(kCancelCheckInterval), false);
  int calls = 0;
  std::istringstream whole(text);
  RunLog log;
  CsvError e;
  REQUIRE(read_run_log(whole, log, e, [&] { return ++calls > 100; }) == LogReadResult::kOk);
  CHECK(calls == 3);  // every kCancelCheckInterval lines
  CHECK(log.size() == 3 * kCancelCheckInterval);
  calls = 0;
  std::istringstream cut(text);
  CHECK(read_run_log(cut, log, e, [&] { return ++calls >= 2; }) == LogReadResult::kCancelled);
  CHECK(e.line == 2 * kCancelCheckInterval);
  CHECK(calls == 2);
}
