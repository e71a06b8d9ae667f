#include "hal_codec/dobot_reply.hpp"

#include <charconv>
#include <cstring>

#include "hal_codec/dobot_command.hpp"
#include "hal_codec/dobot_request.hpp"
#include "hal_codec/text.hpp"

namespace cr10::hal::dobot {
namespace {

using text::is_space;
using text::trim;

char lower(char c) noexcept {
  return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
}

}  // namespace

bool iequals(std::string_view a, std::string_view b) noexcept {
  if (a.size() != b.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (lower(a[i]) != lower(b[i])) {
      return false;
    }
  }
  return true;
}

ErrorInfo classify_error(std::int32_t error_id) noexcept {
  switch (error_id) {
    case 0:
      return {ErrorKind::kOk, 0};
    case -1:
      return {ErrorKind::kFailed, 0};
    case -2:
      return {ErrorKind::kAlarm, 0};
    case -3:
      return {ErrorKind::kEmergencyStop, 0};
    case -4:
      return {ErrorKind::kPowerOff, 0};
    case -5:
      return {ErrorKind::kScriptRunning, 0};
    case -6:
      return {ErrorKind::kJogCoordMismatch, 0};
    case -7:
      return {ErrorKind::kScriptPaused, 0};
    case -8:
      return {ErrorKind::kAuthorisationExpired, 0};
    case -10000:
      return {ErrorKind::kUnknownCommand, 0};
    case -20000:
      return {ErrorKind::kWrongParameterCount, 0};
    default:
      break;
  }
  // -3000X ... -6000X: the parameter index X is the remainder (X may exceed 9 for long commands).
  struct Range {
    std::int32_t base;
    ErrorKind kind;
  };
  static constexpr Range kRanges[] = {{30000, ErrorKind::kParameterType},
                                      {40000, ErrorKind::kParameterRange},
                                      {50000, ErrorKind::kOptionalParameterType},
                                      {60000, ErrorKind::kOptionalParameterRange}};
  if (error_id < 0 && error_id > -100000) {
    const std::int32_t magnitude = -error_id;
    for (const Range& r : kRanges) {
      if (magnitude > r.base && magnitude < r.base + 1000) {
        return {r.kind, static_cast<int>(magnitude - r.base)};
      }
    }
  }
  return {ErrorKind::kUnknownCode, 0};
}

const char* to_string(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::kOk:
      return "ok";
    case ErrorKind::kFailed:
      return "failed";
    case ErrorKind::kAlarm:
      return "alarm";
    case ErrorKind::kEmergencyStop:
      return "emergency-stop";
    case ErrorKind::kPowerOff:
      return "power-off";
    case ErrorKind::kScriptRunning:
      return "script-running";
    case ErrorKind::kJogCoordMismatch:
      return "jog-coord-mismatch";
    case ErrorKind::kScriptPaused:
      return "script-paused";
    case ErrorKind::kAuthorisationExpired:
      return "authorisation-expired";
    case ErrorKind::kUnknownCommand:
      return "unknown-command";
    case ErrorKind::kWrongParameterCount:
      return "wrong-parameter-count";
    case ErrorKind::kParameterType:
      return "parameter-type";
    case ErrorKind::kParameterRange:
      return "parameter-range";
    case ErrorKind::kOptionalParameterType:
      return "optional-parameter-type";
    case ErrorKind::kOptionalParameterRange:
      return "optional-parameter-range";
    case ErrorKind::kNotTcpMode:
      return "not-tcp-mode";
    case ErrorKind::kUnknownCode:
      return "unknown-code";
  }
  return "?";
}

const char* describe(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::kOk:
      return "command accepted";
    case ErrorKind::kFailed:
      return "command received but failed to execute";
    case ErrorKind::kAlarm:
      return "robot in alarm state; clear the alarm first";
    case ErrorKind::kEmergencyStop:
      return "robot in emergency-stop state";
    case ErrorKind::kPowerOff:
      return "robot powered off";
    case ErrorKind::kScriptRunning:
      return "a script is running; command refused";
    case ErrorKind::kJogCoordMismatch:
      return "MoveJog axis does not match coordtype";
    case ErrorKind::kScriptPaused:
      return "a script is paused; command refused";
    case ErrorKind::kAuthorisationExpired:
      return "robot authorisation expired";
    case ErrorKind::kUnknownCommand:
      return "command does not exist";
    case ErrorKind::kWrongParameterCount:
      return "wrong number of parameters";
    case ErrorKind::kParameterType:
      return "a required parameter has the wrong type";
    case ErrorKind::kParameterRange:
      return "a required parameter is out of range";
    case ErrorKind::kOptionalParameterType:
      return "an optional parameter has the wrong type";
    case ErrorKind::kOptionalParameterRange:
      return "an optional parameter is out of range";
    case ErrorKind::kNotTcpMode:
      return "the controller is not in TCP mode (switch it in DobotStudio Pro, or "
             "RequestControl() on V4.6+)";
    case ErrorKind::kUnknownCode:
      return "unknown error code";
  }
  return "?";
}

bool is_robot_state_error(ErrorKind kind) noexcept {
  switch (kind) {
    case ErrorKind::kAlarm:
    case ErrorKind::kEmergencyStop:
    case ErrorKind::kPowerOff:
    case ErrorKind::kScriptRunning:
    case ErrorKind::kScriptPaused:
    case ErrorKind::kAuthorisationExpired:
    case ErrorKind::kNotTcpMode:
      return true;
    default:
      return false;
  }
}

ReplyFramer::Result ReplyFramer::feed(const char*& p, const char* end,
                                      std::string_view& reply) noexcept {
  if (pending_clear_) {
    len_ = 0;
    pending_clear_ = false;
  }
  while (p < end) {
    const char c = *p++;
    if (discarding_) {
      discarding_ = c != ';';
      continue;
    }
    if (c == ';') {
      const std::string_view text = trim(std::string_view(buf_.data(), len_));
      if (text.empty()) {
        len_ = 0;
        continue;
      }
      pending_clear_ = true;
      reply = text;
      return Result::kReply;
    }
    if (len_ == 0 && is_space(c)) {
      continue;
    }
    if (len_ == kCapacity) {
      discarding_ = true;
      len_ = 0;
      ++overflows_;
      return Result::kOverflow;
    }
    buf_[len_++] = c;
    // The not-TCP-mode reply may come without a terminator: recognise the text itself.
    if (len_ == kNotTcpModeText.size() &&
        iequals(std::string_view(buf_.data(), len_), kNotTcpModeText)) {
      pending_clear_ = true;
      reply = std::string_view(buf_.data(), len_);
      return Result::kReply;
    }
  }
  return Result::kNeedMore;
}

void ReplyFramer::reset() noexcept {
  len_ = 0;
  discarding_ = false;
  pending_clear_ = false;
}

bool parse_reply(std::string_view text, Reply& out) noexcept {
  out = Reply{};
  text = trim(text);
  if (!text.empty() && text.back() == ';') {
    text = trim(text.substr(0, text.size() - 1));
  }
  if (iequals(text, kNotTcpModeText)) {
    out.kind = Reply::Kind::kNotTcpMode;
    return true;
  }
  std::int32_t id = 0;
  const char* const first = text.data();
  const char* const last = text.data() + text.size();
  const auto res = std::from_chars(first, last, id);
  if (res.ec != std::errc{} || res.ptr == last || *res.ptr != ',') {
    return false;
  }
  std::string_view rest = trim(text.substr(static_cast<std::size_t>(res.ptr - first) + 1));
  if (rest.empty() || rest.front() != '{') {
    return false;
  }
  int depth = 0;
  std::size_t close = std::string_view::npos;
  for (std::size_t i = 0; i < rest.size(); ++i) {
    if (rest[i] == '{') {
      ++depth;
    } else if (rest[i] == '}' && --depth == 0) {
      close = i;
      break;
    }
  }
  if (close == std::string_view::npos) {
    return false;
  }
  out.values_text = rest.substr(1, close - 1);
  rest = trim(rest.substr(close + 1));
  if (rest.empty() || rest.front() != ',') {
    return false;
  }
  out.echo = trim(rest.substr(1));
  if (out.echo.empty()) {
    return false;
  }
  out.name = trim(out.echo.substr(0, out.echo.find('(')));

  // Numbers between the braces, separated by commas and any bracket nesting.
  const std::string_view v = out.values_text;
  std::size_t i = 0;
  while (i < v.size()) {
    const std::size_t start = v.find_first_not_of(", []{}\t\r\n", i);
    if (start == std::string_view::npos) {
      break;
    }
    std::size_t stop = v.find_first_of(", []{}\t\r\n", start);
    if (stop == std::string_view::npos) {
      stop = v.size();
    }
    double number = 0.0;
    if (!parse_real(v.substr(start, stop - start), number)) {
      out.values_numeric = false;
    } else if (out.value_count < kMaxReplyValues) {
      out.values[out.value_count++] = number;
    } else {
      out.values_truncated = true;
    }
    i = stop;
  }
  out.error_id = id;
  out.kind = Reply::Kind::kStandard;
  return true;
}

ErrorInfo reply_error(const Reply& reply) noexcept {
  switch (reply.kind) {
    case Reply::Kind::kStandard:
      return classify_error(reply.error_id);
    case Reply::Kind::kNotTcpMode:
      return {ErrorKind::kNotTcpMode, 0};
    case Reply::Kind::kMalformed:
      break;
  }
  return {ErrorKind::kUnknownCode, 0};
}

ReplyWriter::ReplyWriter(char* buffer, std::size_t capacity, std::int32_t error_id) noexcept
    : buf_(buffer), cap_(capacity) {
  if (buf_ == nullptr || cap_ == 0) {
    ok_ = false;
    return;
  }
  char tmp[16];
  const auto res = std::to_chars(tmp, tmp + sizeof(tmp), error_id);
  put(std::string_view(tmp, static_cast<std::size_t>(res.ptr - tmp)));
  put(",{");
}

bool ReplyWriter::put(std::string_view s) noexcept {
  if (!ok_ || s.size() > cap_ - len_) {
    ok_ = false;
    return false;
  }
  std::memcpy(buf_ + len_, s.data(), s.size());
  len_ += s.size();
  return true;
}

ReplyWriter& ReplyWriter::value(double v) noexcept {
  if (values_++ > 0 && !put(",")) {
    return *this;
  }
  if (!ok_) {
    return *this;
  }
  const std::size_t n = format_real(v, buf_ + len_, cap_ - len_);
  if (n == 0) {
    ok_ = false;
  }
  len_ += n;
  return *this;
}

ReplyWriter& ReplyWriter::value_int(std::int64_t v) noexcept {
  if (values_++ > 0 && !put(",")) {
    return *this;
  }
  char tmp[24];
  const auto res = std::to_chars(tmp, tmp + sizeof(tmp), v);
  put(std::string_view(tmp, static_cast<std::size_t>(res.ptr - tmp)));
  return *this;
}

ReplyWriter& ReplyWriter::raw(std::string_view text) noexcept {
  if (values_++ > 0 && !put(",")) {
    return *this;
  }
  put(text);
  return *this;
}

ReplyWriter& ReplyWriter::finish(std::string_view echo) noexcept {
  put("},");
  put(echo);
  put(";");
  return *this;
}

std::string_view ReplyWriter::view() const noexcept {
  return ok_ ? std::string_view(buf_, len_) : std::string_view{};
}

}  // namespace cr10::hal::dobot
