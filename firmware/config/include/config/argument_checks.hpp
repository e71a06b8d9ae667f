#pragma once
// Checks of command-line values that the option parser lets through: CLI11's Range passes NaN,
// and its unsigned conversion wraps "-1" and saturates numbers beyond 2^64 without an error.
// Each returns "" if the text is acceptable, else the reason, as a CLI11 check expects:
//   cli.add_option("--seed", seed)->check(CLI::Validator(cr10::config::check_uint64_text, "UINT"));
//
// Start-up time only: allocates.
#include <string>

namespace cr10::config {

//! "" if `text` is a decimal integer in [0, 2^64 - 1] (digits only, no sign), else the reason.
[[nodiscard]] std::string check_uint64_text(const std::string& text);

//! "" if `text` is a finite number (decimal notation) in [min, max], else the reason.
[[nodiscard]] std::string check_number_text(const std::string& text, double min, double max);

}  // namespace cr10::config
