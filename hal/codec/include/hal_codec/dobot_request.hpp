#pragma once
// Dobot TCP/IP requests as a server sees them: framing at the closing parenthesis and parsing
// of `Name(p1,...,key=value)`. Used by the controller simulator and by tests of the link.
//
// Protocol facts (Dobot TCP/IP Remote Control Interface Guide V4.5.1, §"Message format"): a request
// ends at its closing parenthesis, no newline is required, names are case-insensitive, optional
// parameters are positional or `key=value`; points may be written `joint={...}` / `pose={...}`.
//
// Real-time safety: noexcept, no allocation, no I/O.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "hal_codec/text.hpp"

namespace cr10::hal::dobot {

//! Incremental framer of requests from a byte stream, with a fixed buffer. A request ends at the
//! ')' that closes its first '('. Whitespace, ';' and newlines between requests are skipped. A
//! request longer than kCapacity is dropped up to its closing ')' and reported once as kOverflow.
class RequestFramer {
 public:
  static constexpr std::size_t kCapacity = 1024;

  enum class Result : std::uint8_t { kNeedMore, kRequest, kOverflow };

  //! Consumes bytes from [p, end), advancing p, until one request is complete or p == end.
  //! `request` is valid until the next feed/reset.
  Result feed(const char*& p, const char* end, std::string_view& request) noexcept;

  //! Drops any partial request.
  void reset() noexcept;

  //! Number of overlong requests dropped.
  [[nodiscard]] std::uint64_t overflows() const noexcept { return overflows_; }

 private:
  std::array<char, kCapacity> buf_{};
  std::size_t len_ = 0;
  int depth_ = 0;
  bool discarding_ = false;
  bool pending_clear_ = false;
  std::uint64_t overflows_ = 0;
};

//! One argument: `value` alone (positional, key empty) or `key=value`.
struct RequestArg {
  std::string_view key;
  std::string_view value;
};

//! Most arguments kept from one request (ServoJ with all options has 9).
inline constexpr std::size_t kMaxRequestArgs = 16;

//! A parsed request; views point into the text given to parse_request().
struct Request {
  std::string_view name;                           //!< command name as written
  std::string_view text;                           //!< the whole request `Name(...)`
  std::array<RequestArg, kMaxRequestArgs> args{};  //!< arguments in order
  std::size_t arg_count = 0;                       //!< valid entries of args
  bool too_many_args = false;                      //!< more than kMaxRequestArgs were given
};

//! Parses `Name(a,b,key=value)`. Returns false if there is no name, no '(' or no final ')'.
bool parse_request(std::string_view text, Request& out) noexcept;

//! Parses a finite real number filling the whole token (surrounding spaces and a leading '+'
//! allowed). Returns false for empty text, trailing garbage, NaN or Inf. The tree's one number
//! parser, text::parse_real (hal_codec/text.hpp).
using text::parse_real;

}  // namespace cr10::hal::dobot
