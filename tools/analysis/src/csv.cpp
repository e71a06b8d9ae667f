#include "analysis/csv.hpp"

#include <charconv>
#include <cmath>
#include <istream>
#include <system_error>

namespace cr10::analysis {

namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) {
    s.remove_prefix(1);
  }
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> fields;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string_view f =
        comma == std::string_view::npos ? line.substr(start) : line.substr(start, comma - start);
    fields.emplace_back(trim(f));
    if (comma == std::string_view::npos) {
      break;
    }
    start = comma + 1;
  }
  return fields;
}

}  // namespace

std::string CsvError::to_string() const {
  if (line == 0) {
    return message;
  }
  return "line " + std::to_string(line) + ": " + message;
}

std::optional<std::size_t> CsvTable::column(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) {
      return i;
    }
  }
  return std::nullopt;
}

std::string_view CsvTable::cell(std::size_t row, std::size_t col) const noexcept {
  return cells_[row * header_.size() + col];
}

std::optional<CsvTable> read_csv(std::istream& in, CsvError& error) {
  CsvTable table;
  std::string raw;
  std::size_t line_no = 0;
  bool have_header = false;
  while (std::getline(in, raw)) {
    ++line_no;
    const bool has_line_end = !in.eof();
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') {
      continue;
    }
    std::vector<std::string> fields = split(line);
    if (!have_header) {
      for (std::size_t i = 0; i < fields.size(); ++i) {
        if (fields[i].empty()) {
          error = {line_no, "header: column " + std::to_string(i + 1) + " has no name"};
          return std::nullopt;
        }
        for (std::size_t j = 0; j < i; ++j) {
          if (fields[j] == fields[i]) {
            error = {line_no, "header: duplicate column '" + fields[i] + "'"};
            return std::nullopt;
          }
        }
      }
      table.header_ = std::move(fields);
      table.header_line_ = line_no;
      have_header = true;
      continue;
    }
    if (fields.size() != table.header_.size() && !has_line_end) {
      table.warnings_.push_back(
          "line " + std::to_string(line_no) + ": last line cut (" + std::to_string(fields.size()) +
          " of " + std::to_string(table.header_.size()) + " fields, no line end): left out");
      break;
    }
    if (fields.size() != table.header_.size()) {
      error = {line_no, "expected " + std::to_string(table.header_.size()) + " fields, found " +
                            std::to_string(fields.size())};
      return std::nullopt;
    }
    for (std::string& f : fields) {
      table.cells_.push_back(std::move(f));
    }
    table.lines_.push_back(line_no);
  }
  if (in.bad()) {
    error = {line_no, "read error"};
    return std::nullopt;
  }
  if (!have_header) {
    error = {line_no == 0 ? 1 : line_no, "empty input: no header line"};
    return std::nullopt;
  }
  return table;
}

bool parse_double(std::string_view text, double& out) noexcept {
  text = trim(text);
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
  }
  if (text.empty()) {
    return false;
  }
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(v)) {
    return false;
  }
  out = v;
  return true;
}

bool is_nonfinite_number(std::string_view text) noexcept {
  text = trim(text);
  if (!text.empty() && (text.front() == '+' || text.front() == '-')) {
    text.remove_prefix(1);
  }
  return text == "nan" || text == "inf" || text == "infinity" || text == "NaN" || text == "Inf" ||
         text == "NAN" || text == "INF";
}

bool numeric_column(const CsvTable& table, std::string_view name, std::vector<double>& out,
                    CsvError& error) {
  const auto col = table.column(name);
  if (!col) {
    error = {table.header_line(), "missing column '" + std::string(name) + "'"};
    return false;
  }
  out.resize(table.rows());
  for (std::size_t r = 0; r < table.rows(); ++r) {
    if (!parse_double(table.cell(r, *col), out[r])) {
      error = {table.line(r), "column '" + std::string(name) + "': '" +
                                  std::string(table.cell(r, *col)) + "' is not a finite number"};
      return false;
    }
  }
  return true;
}

bool check_strictly_increasing(const CsvTable& table, const std::vector<double>& values,
                               std::string_view name, CsvError& error) {
  for (std::size_t r = 1; r < values.size() && r < table.rows(); ++r) {
    if (!(values[r] > values[r - 1])) {
      error = {table.line(r), "column '" + std::string(name) + "' does not strictly increase"};
      return false;
    }
  }
  return true;
}

}  // namespace cr10::analysis
