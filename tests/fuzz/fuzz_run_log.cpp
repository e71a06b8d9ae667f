// libFuzzer harness: the CSV table reader and the run-log reader of the offline analysis.
// Invariants: read_csv either fails with a message or returns a table whose header names are
// unique and non-empty and whose every row has one cell per column, with line numbers that
// increase; parse_run_log either fails with a message or returns at least 2 rows, every column
// of the same length, finite values, strictly increasing t_s, 0/1 in active; and the run log
// written back as CSV (17 significant digits) parses to the same values.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>
#include <unordered_set>
#include <vector>

#include "analysis/csv.hpp"
#include "analysis/run_log.hpp"
#include "fuzz_check.hpp"

using namespace cr10::analysis;

namespace {

void check_table(const std::string& text) {
  std::istringstream in(text);
  CsvError error;
  const std::optional<CsvTable> t = read_csv(in, error);
  if (!t) {
    CR10_FUZZ_CHECK(!error.message.empty() && !error.to_string().empty());
    return;
  }
  const std::vector<std::string>& h = t->header();
  CR10_FUZZ_CHECK(!h.empty());
  std::unordered_set<std::string> names;
  for (std::size_t c = 0; c < h.size(); ++c) {
    CR10_FUZZ_CHECK(!h[c].empty() && names.insert(h[c]).second);
    CR10_FUZZ_CHECK(t->column(h[c]) == c);
  }
  std::size_t last_line = t->header_line();
  for (std::size_t r = 0; r < t->rows(); ++r) {
    CR10_FUZZ_CHECK(t->line(r) > last_line);
    last_line = t->line(r);
    for (std::size_t c = 0; c < h.size(); ++c) {
      const std::string_view cell = t->cell(r, c);
      double v = 0.0;
      if (parse_double(cell, v)) {
        CR10_FUZZ_CHECK(std::isfinite(v) && !is_nonfinite_number(cell));
      }
    }
  }
  std::vector<double> column;
  CsvError e2;
  if (numeric_column(*t, h.front(), column, e2)) {
    CR10_FUZZ_CHECK(column.size() == t->rows());
    for (const double v : column) {
      CR10_FUZZ_CHECK(std::isfinite(v));
    }
    CsvError e3;
    const bool inc = check_strictly_increasing(*t, column, h.front(), e3);
    for (std::size_t i = 1; inc && i < column.size(); ++i) {
      CR10_FUZZ_CHECK(column[i] > column[i - 1]);
    }
  }
}

std::vector<const std::vector<double>*> numeric(const RunLog& log) {
  std::vector<const std::vector<double>*> v = {
      &log.t_s,        &log.joy_vx,     &log.joy_vy,  &log.curvature, &log.gain,
      &log.cmd_vx_mps, &log.cmd_vy_mps, &log.tcp_x_m, &log.tcp_y_m,   &log.latency_ns};
  for (const auto& tau : log.tau_nm) {
    v.push_back(&tau);
  }
  return v;
}

std::string write_back(const RunLog& log) {
  std::string out =
      "t_s,joy_vx,joy_vy,curvature,gain,cmd_vx_mps,cmd_vy_mps,tcp_x_m,tcp_y_m,latency_ns,"
      "tau1_nm,tau2_nm,tau3_nm,tau4_nm,tau5_nm,tau6_nm,limit_flags,state,mode\n";
  const auto cols = numeric(log);
  char buf[64];
  for (std::size_t i = 0; i < log.size(); ++i) {
    for (const auto* c : cols) {
      std::snprintf(buf, sizeof(buf), "%.17g,", (*c)[i]);
      out += buf;
    }
    std::snprintf(buf, sizeof(buf), "%u,", static_cast<unsigned>(log.limit_flags[i]));
    out += buf;
    out += log.active[i] != 0 ? "ACTIVE," : "IDLE,";
    out += (i == 0 || log.active[i] != 0) ? log.mode : std::string("direct");
    out += "\n";
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  check_table(text);

  std::istringstream in(text);
  RunLog log;
  CsvError error;
  if (!parse_run_log(in, log, error)) {
    CR10_FUZZ_CHECK(!error.message.empty());
    return 0;
  }
  const std::size_t n = log.size();
  CR10_FUZZ_CHECK(n >= 2);
  for (const auto* c : numeric(log)) {
    CR10_FUZZ_CHECK(c->size() == n);
    for (const double v : *c) {
      CR10_FUZZ_CHECK(std::isfinite(v));
    }
  }
  CR10_FUZZ_CHECK(log.limit_flags.size() == n && log.active.size() == n);
  for (std::size_t i = 0; i < n; ++i) {
    CR10_FUZZ_CHECK(i == 0 || log.t_s[i] > log.t_s[i - 1]);
    CR10_FUZZ_CHECK(log.active[i] <= 1);
  }

  // Only a mode without separators and blanks at its ends survives being written as a cell.
  if (log.mode.find_first_of(",\r\n#") != std::string::npos || log.mode.empty() ||
      log.mode.front() == ' ' || log.mode.front() == '\t' || log.mode.back() == ' ' ||
      log.mode.back() == '\t') {
    return 0;
  }
  std::istringstream in2(write_back(log));
  RunLog back;
  CsvError error2;
  if (!parse_run_log(in2, back, error2)) {
    std::fprintf(stderr, "re-parse failed: %s\n", error2.to_string().c_str());
    CR10_FUZZ_CHECK(false);
  }
  CR10_FUZZ_CHECK(back.size() == n && back.mode == log.mode);
  const auto a = numeric(log);
  const auto b = numeric(back);
  for (std::size_t k = 0; k < a.size(); ++k) {
    CR10_FUZZ_CHECK(*a[k] == *b[k]);
  }
  CR10_FUZZ_CHECK(back.limit_flags == log.limit_flags && back.active == log.active);
  return 0;
}
