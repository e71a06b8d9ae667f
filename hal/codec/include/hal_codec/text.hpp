#pragma once
// Text helpers shared by every parser of the tree: the codecs, the host HAL's file readers and the
// tools. One trim and one strict number parser, so that a value that one reader accepts is
// accepted by all of them.
//
// Header-only, no dependency beyond the standard library, so any layer may include it.
// Real-time safety: noexcept, no allocation, no locale, no I/O.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace cr10::hal::text {

//! True for the C locale's white space: ' ', '\t', '\n', '\v', '\f', '\r'.
[[nodiscard]] constexpr bool is_space(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

//! `s` without leading and trailing white space (is_space); a view into `s`.
[[nodiscard]] constexpr std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && is_space(s.front())) {
    s.remove_prefix(1);
  }
  while (!s.empty() && is_space(s.back())) {
    s.remove_suffix(1);
  }
  return s;
}

//! What parse_number found. The house wording of an error is `'<text>' <describe(status)>`.
enum class NumberStatus : std::uint8_t {
  kOk,         //!< a finite number filling the whole text
  kNotNumber,  //!< empty, trailing garbage, or out of the type's range
  kNotFinite,  //!< NaN or Inf
};

//! "is not a number" / "is not a finite number" / "" for kOk: static text.
[[nodiscard]] constexpr const char* describe(NumberStatus s) noexcept {
  switch (s) {
    case NumberStatus::kOk:
      return "";
    case NumberStatus::kNotNumber:
      return "is not a number";
    case NumberStatus::kNotFinite:
      return "is not a finite number";
  }
  return "is not a number";
}

//! Parses a real number that fills the whole of `text`: white space around it and one leading
//! '+' are allowed, nothing else (no hex, no ',' decimal, no trailing unit). `out` is written only
//! on kOk.
[[nodiscard]] inline NumberStatus parse_number(std::string_view text, double& out) noexcept {
  text = trim(text);
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
  }
  if (text.empty()) {
    return NumberStatus::kNotNumber;
  }
  double v = 0.0;
  const char* const end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v);
  if (ec != std::errc() || ptr != end) {
    return NumberStatus::kNotNumber;
  }
  if (!std::isfinite(v)) {
    return NumberStatus::kNotFinite;
  }
  out = v;
  return NumberStatus::kOk;
}

//! parse_number() == kOk: a finite real filling the whole token.
[[nodiscard]] inline bool parse_real(std::string_view text, double& out) noexcept {
  return parse_number(text, out) == NumberStatus::kOk;
}

//! Parses an integer of type T in `base` (2..36, no "0x" prefix) that fills the whole of `text`:
//! white space around it is allowed, a '+' is not, a '-' only for a signed T. False (and `out`
//! unchanged) for empty text, trailing garbage or a value outside T.
template <typename T>
[[nodiscard]] bool parse_integer(std::string_view text, T& out, int base = 10) noexcept {
  static_assert(std::is_integral_v<T> && !std::is_same_v<T, bool>, "an integer type");
  text = trim(text);
  if (text.empty()) {
    return false;
  }
  T v{};
  const char* const end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, v, base);
  if (ec != std::errc() || ptr != end) {
    return false;
  }
  out = v;
  return true;
}

}  // namespace cr10::hal::text
