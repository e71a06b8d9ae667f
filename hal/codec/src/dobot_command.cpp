#include "hal_codec/dobot_command.hpp"

#include <charconv>
#include <cmath>
#include <cstring>

namespace cr10::hal::dobot {

std::size_t format_real(double value, char* out, std::size_t capacity) noexcept {
  if (!std::isfinite(value) || std::fabs(value) > kMaxAbsValue || capacity == 0) {
    return 0;
  }
  // 1e9 with 10 decimals is at most 1 + 10 + 1 + 10 characters.
  char tmp[40];
  const auto res =
      std::to_chars(tmp, tmp + sizeof(tmp), value, std::chars_format::fixed, kFractionDigits);
  if (res.ec != std::errc{}) {
    return 0;
  }
  std::size_t n = static_cast<std::size_t>(res.ptr - tmp);
  // Trim trailing zeros of the fraction, then a bare point.
  while (n > 0 && tmp[n - 1] == '0') {
    --n;
  }
  if (n > 0 && tmp[n - 1] == '.') {
    --n;
  }
  const char* start = tmp;
  if (n == 2 && tmp[0] == '-' && tmp[1] == '0') {
    start = tmp + 1;  // -0 and tiny negatives rounded to zero are written "0"
    n = 1;
  }
  if (n > capacity) {
    return 0;
  }
  std::memcpy(out, start, n);
  return n;
}

CommandWriter::CommandWriter(char* buffer, std::size_t capacity) noexcept
    : buf_(buffer), cap_(capacity) {
  if (buf_ == nullptr || cap_ == 0) {
    ok_ = false;
  }
}

bool CommandWriter::put(std::string_view s) noexcept {
  if (!ok_ || s.size() > cap_ - len_) {
    ok_ = false;
    return false;
  }
  std::memcpy(buf_ + len_, s.data(), s.size());
  len_ += s.size();
  return true;
}

bool CommandWriter::put_real(double value) noexcept {
  if (!ok_) {
    return false;
  }
  const std::size_t n = format_real(value, buf_ + len_, cap_ - len_);
  if (n == 0) {
    ok_ = false;
    return false;
  }
  len_ += n;
  return true;
}

bool CommandWriter::separator() noexcept {
  if (!started_ || closed_) {
    ok_ = false;
    return false;
  }
  const bool ok = args_ == 0 || put(",");
  ++args_;
  return ok;
}

CommandWriter& CommandWriter::begin(std::string_view name) noexcept {
  if (started_ || name.empty()) {
    ok_ = false;
    return *this;
  }
  started_ = true;
  put(name);
  put("(");
  return *this;
}

CommandWriter& CommandWriter::arg(double value) noexcept {
  if (separator()) {
    put_real(value);
  }
  return *this;
}

CommandWriter& CommandWriter::arg_int(std::int64_t value) noexcept {
  if (!separator()) {
    return *this;
  }
  char tmp[24];
  const auto res = std::to_chars(tmp, tmp + sizeof(tmp), value);
  put(std::string_view(tmp, static_cast<std::size_t>(res.ptr - tmp)));
  return *this;
}

CommandWriter& CommandWriter::arg_raw(std::string_view token) noexcept {
  if (separator()) {
    put(token);
  }
  return *this;
}

CommandWriter& CommandWriter::named(std::string_view key, double value) noexcept {
  if (separator() && put(key) && put("=")) {
    put_real(value);
  }
  return *this;
}

CommandWriter& CommandWriter::named_int(std::string_view key, std::int64_t value) noexcept {
  if (!separator() || !put(key) || !put("=")) {
    return *this;
  }
  char tmp[24];
  const auto res = std::to_chars(tmp, tmp + sizeof(tmp), value);
  put(std::string_view(tmp, static_cast<std::size_t>(res.ptr - tmp)));
  return *this;
}

CommandWriter& CommandWriter::end() noexcept {
  if (!started_ || closed_) {
    ok_ = false;
    return *this;
  }
  put(")");
  closed_ = true;
  return *this;
}

std::string_view CommandWriter::view() const noexcept {
  if (!ok_) {
    return {};
  }
  return {buf_, len_};
}

std::size_t format_servoj(Dialect dialect, const ServoJParams& p, char* out,
                          std::size_t capacity) noexcept {
  CommandWriter w(out, capacity);
  w.begin("ServoJ");
  for (const double q : p.q_deg) {
    w.arg(q);
  }
  w.named("t", p.t_s).named(lookahead_key(dialect), p.lookahead).named("gain", p.gain).end();
  return w.complete() ? w.size() : 0;
}

std::size_t format_simple(std::string_view name, char* out, std::size_t capacity) noexcept {
  CommandWriter w(out, capacity);
  w.begin(name).end();
  return w.complete() ? w.size() : 0;
}

}  // namespace cr10::hal::dobot
