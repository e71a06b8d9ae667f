#pragma once
// Dobot TCP/IP replies: framing on ';', parsing of `ErrorID,{values},Name(args);`, error codes,
// and a writer for the server side (the controller simulator).
//
// Protocol facts (Dobot TCP/IP Remote Control Interface Guide V3 2024-01-05, V4.5.1 2024-08-15,
// V4.6.5 2025-10-15): every reply is `ErrorID,{v1,...,vN},Name(p1,...,pN);`, terminated by ';';
// `{}` means no value. A V4 controller outside TCP mode answers every request with the text
// `Control Mode Is Not Tcp` (whether a ';' follows is not documented; both are accepted here).
//
// Real-time safety: noexcept, no allocation, no I/O.
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

namespace cr10::hal::dobot {

//! The non-standard reply of a V4 controller that is not in TCP mode.
inline constexpr std::string_view kNotTcpModeText = "Control Mode Is Not Tcp";

//! Meaning of a reply's ErrorID (table of the V4.6.5 guide; V3 uses a subset).
enum class ErrorKind : std::uint8_t {
  kOk,                      //!< 0: accepted
  kFailed,                  //!< -1: received but failed to execute
  kAlarm,                   //!< -2: robot in alarm state (V4)
  kEmergencyStop,           //!< -3: robot in emergency-stop state (V4)
  kPowerOff,                //!< -4: robot powered off (V4)
  kScriptRunning,           //!< -5: script running, command refused (V4)
  kJogCoordMismatch,        //!< -6: MoveJog axis does not match coordtype (V4.6.5)
  kScriptPaused,            //!< -7: script paused, command refused (V4.6.5)
  kAuthorisationExpired,    //!< -8: robot authorisation expired (V4.6.5)
  kUnknownCommand,          //!< -10000: command does not exist
  kWrongParameterCount,     //!< -20000: wrong number of parameters
  kParameterType,           //!< -3000X: required parameter X has the wrong type
  kParameterRange,          //!< -4000X: required parameter X out of range
  kOptionalParameterType,   //!< -5000X: optional parameter X has the wrong type (V4)
  kOptionalParameterRange,  //!< -6000X: optional parameter X out of range (V4)
  kNotTcpMode,              //!< the `Control Mode Is Not Tcp` reply (not a numeric code)
  kUnknownCode,             //!< any other number
};

//! A classified ErrorID: its kind and, for -3000X ... -6000X, the 1-based parameter index X.
struct ErrorInfo {
  ErrorKind kind = ErrorKind::kUnknownCode;
  int parameter = 0;  //!< X of -3000X ... -6000X, else 0
};

//! Classifies a numeric ErrorID.
[[nodiscard]] ErrorInfo classify_error(std::int32_t error_id) noexcept;

//! Short stable name of a kind ("ok", "alarm", "parameter-range", ...).
[[nodiscard]] const char* to_string(ErrorKind kind) noexcept;

//! One-line English description of a kind, for operator messages.
[[nodiscard]] const char* describe(ErrorKind kind) noexcept;

//! True for errors that describe the robot's state (alarm, e-stop, power-off, not TCP mode, script
//! running/paused), as opposed to a malformed or out-of-range request.
[[nodiscard]] bool is_robot_state_error(ErrorKind kind) noexcept;

//! Incremental framer of replies from a byte stream, with a fixed buffer.
//! A reply may span many segments and a segment may hold several replies. A reply longer than
//! kCapacity is dropped up to its next ';' (resync) and reported once as kOverflow.
class ReplyFramer {
 public:
  static constexpr std::size_t kCapacity = 2048;

  enum class Result : std::uint8_t {
    kNeedMore,  //!< all input consumed, no complete reply
    kReply,     //!< `reply` holds one reply without its ';' (valid until the next feed/reset)
    kOverflow,  //!< an overlong reply was dropped; framing resumes after its next ';'
  };

  //! Consumes bytes from [p, end), advancing p, until one reply is complete or p == end.
  //! Leading whitespace is skipped and empty replies are ignored. Call in a loop until kNeedMore.
  Result feed(const char*& p, const char* end, std::string_view& reply) noexcept;

  //! Drops any partial reply (after a reconnect).
  void reset() noexcept;

  //! Number of overlong replies dropped since construction.
  [[nodiscard]] std::uint64_t overflows() const noexcept { return overflows_; }

 private:
  std::array<char, kCapacity> buf_{};
  std::size_t len_ = 0;
  bool discarding_ = false;
  bool pending_clear_ = false;
  std::uint64_t overflows_ = 0;
};

//! Upper bound on numeric values kept from one reply (GetErrorID may list more; see truncated).
inline constexpr std::size_t kMaxReplyValues = 32;

//! A parsed reply. The string views point into the text given to parse_reply().
struct Reply {
  enum class Kind : std::uint8_t {
    kStandard,    //!< `ErrorID,{values},Name(args)`
    kNotTcpMode,  //!< `Control Mode Is Not Tcp`
    kMalformed,   //!< anything else (echo-only or `could not understand` replies of old firmware)
  };
  Kind kind = Kind::kMalformed;
  std::int32_t error_id = 0;                     //!< ErrorID (0 = ok)
  std::array<double, kMaxReplyValues> values{};  //!< numbers found between the braces, in order
  std::size_t value_count = 0;                   //!< valid entries of values
  bool values_numeric = true;     //!< false if a non-numeric token was between the braces
  bool values_truncated = false;  //!< true if more than kMaxReplyValues numbers
  std::string_view values_text;   //!< the raw text between the braces
  std::string_view echo;          //!< echoed request, `Name(args)`
  std::string_view name;          //!< echoed request name, `Name`
};

//! Parses one framed reply (without its ';'). Returns false (kind kMalformed) if it is neither a
//! standard reply nor the not-TCP-mode text.
bool parse_reply(std::string_view text, Reply& out) noexcept;

//! Classification of a parsed reply (kNotTcpMode for the text reply, kUnknownCode if malformed).
[[nodiscard]] ErrorInfo reply_error(const Reply& reply) noexcept;

//! Case-insensitive ASCII comparison (command names are case-insensitive).
[[nodiscard]] bool iequals(std::string_view a, std::string_view b) noexcept;

//! Builds a reply `ErrorID,{v1,...},Echo;` into a fixed buffer (server side).
class ReplyWriter {
 public:
  //! `buffer` of `capacity` bytes is owned by the caller; writes `error_id,{`.
  ReplyWriter(char* buffer, std::size_t capacity, std::int32_t error_id) noexcept;
  //! Appends a real value (fixed notation, trimmed).
  ReplyWriter& value(double v) noexcept;
  //! Appends an integer value.
  ReplyWriter& value_int(std::int64_t v) noexcept;
  //! Appends raw text inside the braces (e.g. `[[],[],[],[],[],[],[]]`).
  ReplyWriter& raw(std::string_view text) noexcept;
  //! Writes `},echo;`. After this, view() is the complete reply.
  ReplyWriter& finish(std::string_view echo) noexcept;
  //! False after an overflow or a non-finite value.
  [[nodiscard]] bool ok() const noexcept { return ok_; }
  //! The reply (complete after finish()); empty if !ok().
  [[nodiscard]] std::string_view view() const noexcept;

 private:
  bool put(std::string_view s) noexcept;
  char* buf_;
  std::size_t cap_;
  std::size_t len_ = 0;
  std::size_t values_ = 0;
  bool ok_ = true;
};

}  // namespace cr10::hal::dobot
