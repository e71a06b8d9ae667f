#include "config/argument_checks.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <system_error>

#include "config/yaml_reader.hpp"

namespace cr10::config {

std::string check_uint64_text(const std::string& text) {
  std::uint64_t value = 0;
  const char* end = text.data() + text.size();
  // from_chars takes no sign and reports overflow, unlike strtoull.
  const auto [ptr, ec] = std::from_chars(text.data(), end, value, 10);
  if (text.empty() || ec != std::errc() || ptr != end) {
    return "'" + text + "' is not an integer in [0, 18446744073709551615]";
  }
  return "";
}

std::string check_number_text(const std::string& text, double min, double max) {
  double value = 0.0;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty() || ec != std::errc() || ptr != end) {
    return "'" + text + "' is not a number";
  }
  if (!std::isfinite(value)) {
    return "'" + text + "' is not a finite number";
  }
  if (!(value >= min && value <= max)) {
    return text + " is out of range [" + format_number(min) + ", " + format_number(max) + "]";
  }
  return "";
}

}  // namespace cr10::config
