#pragma once
// Dobot TCP/IP request formatting: `Name(arg,arg,key=value)` into a caller-provided buffer.
//
// Protocol facts (Dobot TCP/IP Remote Control Interface Guide V3 2024-01-05 and V4.5.1
// 2024-08-15): requests are ASCII `Name(p1,...,pN)` ending at the closing parenthesis, no
// newline; optional parameters are `key=value`; joints in degrees, x/y/z in mm.
// Numbers are written in fixed notation with kFractionDigits decimals (trailing zeros trimmed),
// never with a 6-significant-digit default.
//
// Real-time safety: every function here is noexcept, allocation-free and does no I/O.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace cr10::hal::dobot {

//! Protocol dialect: V3 (CR series, motion on 30003) or V4 (CR A series, motion on 29999).
enum class Dialect : std::uint8_t { kV3, kV4 };

//! Human-readable dialect name ("V3", "V4").
[[nodiscard]] constexpr const char* to_string(Dialect d) noexcept {
  return d == Dialect::kV3 ? "V3" : "V4";
}

//! Decimals written for every real number: 1e-10 resolution, far below 1e-9 deg.
inline constexpr int kFractionDigits = 10;
//! Largest magnitude a number may have (keeps a formatted number short and bounded).
inline constexpr double kMaxAbsValue = 1e9;
//! Buffer size that holds any command this module formats (ServoJ with all options fits easily).
inline constexpr std::size_t kMaxCommandLength = 512;

//! Builds one request into a fixed buffer. Any failure (overflow, NaN/Inf, |x| > kMaxAbsValue)
//! makes ok() false and the result unusable; calls after a failure are ignored.
class CommandWriter {
 public:
  //! `buffer` of `capacity` bytes is owned by the caller and must outlive the writer.
  CommandWriter(char* buffer, std::size_t capacity) noexcept;

  //! Starts `Name(`. Must be called first, exactly once.
  CommandWriter& begin(std::string_view name) noexcept;
  //! Appends a positional real argument (fixed notation, see kFractionDigits).
  CommandWriter& arg(double value) noexcept;
  //! Appends a positional integer argument.
  CommandWriter& arg_int(std::int64_t value) noexcept;
  //! Appends a raw positional token (an axis name such as `J1+`); no checking.
  CommandWriter& arg_raw(std::string_view token) noexcept;
  //! Appends `key=value` with a real value.
  CommandWriter& named(std::string_view key, double value) noexcept;
  //! Appends `key=value` with an integer value.
  CommandWriter& named_int(std::string_view key, std::int64_t value) noexcept;
  //! Closes the parenthesis. After this, view() is the complete request.
  CommandWriter& end() noexcept;

  //! True while nothing has failed (and, after end(), the request is complete).
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  //! True after a successful end().
  [[nodiscard]] bool complete() const noexcept { return ok_ && closed_; }
  //! The request written so far (complete after end()); empty if !ok().
  [[nodiscard]] std::string_view view() const noexcept;
  //! Length written so far [bytes].
  [[nodiscard]] std::size_t size() const noexcept { return len_; }

 private:
  bool put(std::string_view s) noexcept;
  bool put_real(double value) noexcept;
  bool separator() noexcept;

  char* buf_;
  std::size_t cap_;
  std::size_t len_ = 0;
  std::size_t args_ = 0;
  bool ok_ = true;
  bool started_ = false;
  bool closed_ = false;
};

//! Writes `value` in fixed notation with kFractionDigits decimals, trailing zeros and a trailing
//! point trimmed, "-0" written as "0". Returns the length, or 0 if it does not fit, is not finite
//! or exceeds kMaxAbsValue.
[[nodiscard]] std::size_t format_real(double value, char* out, std::size_t capacity) noexcept;

//! ServoJ parameters in protocol units.
struct ServoJParams {
  std::array<double, 6> q_deg{};  //!< joint targets [deg]
  double t_s = 0.1;  //!< "running time of the point" [s]; V3 [0.02, 3600], V4.6+ [0.004, 3600]
  double lookahead = 50.0;  //!< V3 `lookahead_time`, V4 `aheadtime`, [20, 100] ("like a D term")
  double gain = 500.0;      //!< `gain`, [200, 1000] ("like a P term")
};

//! Formats `ServoJ(j1,...,j6,t=..,lookahead_time=..,gain=..)` (V3) or
//! `ServoJ(j1,...,j6,t=..,aheadtime=..,gain=..)` (V4) into `out`.
//! Returns the length, or 0 on overflow or a non-finite value. Ranges are not checked here.
[[nodiscard]] std::size_t format_servoj(Dialect dialect, const ServoJParams& p, char* out,
                                        std::size_t capacity) noexcept;

//! Formats a request without arguments, `Name()`. Returns the length or 0 on overflow.
[[nodiscard]] std::size_t format_simple(std::string_view name, char* out,
                                        std::size_t capacity) noexcept;

//! Name of the look-ahead option of ServoJ/ServoP in `dialect` ("lookahead_time" / "aheadtime").
[[nodiscard]] constexpr std::string_view lookahead_key(Dialect d) noexcept {
  return d == Dialect::kV3 ? std::string_view{"lookahead_time"} : std::string_view{"aheadtime"};
}

}  // namespace cr10::hal::dobot
