#pragma once
// Small CSV table reader for session and log files: header names map to columns, every row keeps
// its line number so errors can name it. Offline code (allocates).
//
// Format: comma-separated, no quoting; the first line that is neither blank nor a '#' comment is
// the header; blank and '#' lines are skipped; CR line ends and spaces around fields are dropped;
// every row must have as many fields as the header.
#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cr10::analysis {

//! Where and why reading failed. line is 1-based; 0 when no line applies.
struct CsvError {
  std::size_t line = 0;
  std::string message;
  //! "line N: message" (or just the message when line is 0).
  [[nodiscard]] std::string to_string() const;
};

//! A parsed CSV table of text cells.
class CsvTable {
 public:
  //! Column names in file order.
  [[nodiscard]] const std::vector<std::string>& header() const noexcept { return header_; }
  //! Index of the column with this exact name, if any.
  [[nodiscard]] std::optional<std::size_t> column(std::string_view name) const noexcept;
  //! Number of data rows.
  [[nodiscard]] std::size_t rows() const noexcept { return lines_.size(); }
  //! Cell text of data row `row`, column `col` (both 0-based, must be in range).
  [[nodiscard]] std::string_view cell(std::size_t row, std::size_t col) const noexcept;
  //! 1-based line number in the input of data row `row`.
  [[nodiscard]] std::size_t line(std::size_t row) const noexcept { return lines_[row]; }
  //! Line number of the header.
  [[nodiscard]] std::size_t header_line() const noexcept { return header_line_; }
  //! What was passed over while reading (e.g. a cut last line), one message per entry.
  [[nodiscard]] const std::vector<std::string>& warnings() const noexcept { return warnings_; }

 private:
  friend std::optional<CsvTable> read_csv(std::istream& in, CsvError& error);
  std::vector<std::string> header_;
  std::vector<std::string> cells_;  // row-major
  std::vector<std::size_t> lines_;
  std::size_t header_line_ = 0;
  std::vector<std::string> warnings_;
};

//! Reads a whole table. @return the table, or nullopt with error set (empty input, duplicate or
//! empty column name, wrong field count). A last line that has no line end and too few or too
//! many fields was cut by a writer that stopped (a crash, a full disk): it is left out with a
//! warning (CsvTable::warnings()), not an error.
[[nodiscard]] std::optional<CsvTable> read_csv(std::istream& in, CsvError& error);

//! Parses a finite decimal number (whole text, no trailing characters).
[[nodiscard]] bool parse_double(std::string_view text, double& out) noexcept;
//! True when the text is a number that is not finite ("nan", "-nan", "inf", as printf writes).
[[nodiscard]] bool is_nonfinite_number(std::string_view text) noexcept;

//! Extracts column `name` as finite numbers. @return false with error naming the line and column
//! if the column is missing or a field is not a finite number.
[[nodiscard]] bool numeric_column(const CsvTable& table, std::string_view name,
                                  std::vector<double>& out, CsvError& error);

//! Checks that values (one per row of table) strictly increase. @return false with error naming
//! the first offending line.
[[nodiscard]] bool check_strictly_increasing(const CsvTable& table,
                                             const std::vector<double>& values,
                                             std::string_view name, CsvError& error);

}  // namespace cr10::analysis
