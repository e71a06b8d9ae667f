#include "hal_codec/dobot_request.hpp"

#include <charconv>
#include <cmath>

namespace cr10::hal::dobot {
namespace {

bool is_space(char c) noexcept {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

std::string_view trim(std::string_view s) noexcept {
  while (!s.empty() && is_space(s.front())) {
    s.remove_prefix(1);
  }
  while (!s.empty() && is_space(s.back())) {
    s.remove_suffix(1);
  }
  return s;
}

}  // namespace

bool parse_real(std::string_view text, double& out) noexcept {
  text = trim(text);
  if (!text.empty() && text.front() == '+') {
    text.remove_prefix(1);
  }
  if (text.empty()) {
    return false;
  }
  double v = 0.0;
  const auto res = std::from_chars(text.data(), text.data() + text.size(), v);
  if (res.ec != std::errc{} || res.ptr != text.data() + text.size() || !std::isfinite(v)) {
    return false;
  }
  out = v;
  return true;
}

RequestFramer::Result RequestFramer::feed(const char*& p, const char* end,
                                          std::string_view& request) noexcept {
  if (pending_clear_) {
    len_ = 0;
    depth_ = 0;
    pending_clear_ = false;
  }
  while (p < end) {
    const char c = *p++;
    if (discarding_) {
      if (c == '(') {
        ++depth_;
      } else if (c == ')' && --depth_ <= 0) {
        discarding_ = false;
        depth_ = 0;
      }
      continue;
    }
    if (len_ == 0 && (is_space(c) || c == ';')) {
      continue;
    }
    if (len_ == kCapacity) {
      discarding_ = true;
      len_ = 0;
      ++overflows_;
      if (c == '(') {
        ++depth_;
      } else if (c == ')' && --depth_ <= 0) {
        discarding_ = false;
        depth_ = 0;
      }
      return Result::kOverflow;
    }
    buf_[len_++] = c;
    if (c == '(') {
      ++depth_;
    } else if (c == ')') {
      if (depth_ > 0) {
        --depth_;
      }
      if (depth_ == 0) {
        pending_clear_ = true;
        request = std::string_view(buf_.data(), len_);
        return Result::kRequest;
      }
    }
  }
  return Result::kNeedMore;
}

void RequestFramer::reset() noexcept {
  len_ = 0;
  depth_ = 0;
  discarding_ = false;
  pending_clear_ = false;
}

bool parse_request(std::string_view text, Request& out) noexcept {
  out = Request{};
  text = trim(text);
  out.text = text;
  const std::size_t lparen = text.find('(');
  if (lparen == std::string_view::npos || text.back() != ')') {
    return false;
  }
  out.name = trim(text.substr(0, lparen));
  if (out.name.empty()) {
    return false;
  }
  const std::string_view inner = text.substr(lparen + 1, text.size() - lparen - 2);
  if (trim(inner).empty()) {
    return true;
  }
  std::size_t start = 0;
  int depth = 0;
  for (std::size_t i = 0; i <= inner.size(); ++i) {
    const char c = i < inner.size() ? inner[i] : ',';
    if (c == '{' || c == '[' || c == '(') {
      ++depth;
    } else if (c == '}' || c == ']' || c == ')') {
      --depth;
    }
    if (c != ',' || (depth > 0 && i < inner.size())) {
      continue;
    }
    const std::string_view token = trim(inner.substr(start, i - start));
    start = i + 1;
    if (out.arg_count == kMaxRequestArgs) {
      out.too_many_args = true;
      continue;
    }
    RequestArg& arg = out.args[out.arg_count++];
    const std::size_t eq = token.find('=');
    const std::size_t brace = token.find_first_of("{[");
    if (eq != std::string_view::npos && (brace == std::string_view::npos || eq < brace)) {
      arg.key = trim(token.substr(0, eq));
      arg.value = trim(token.substr(eq + 1));
    } else {
      arg.value = token;
    }
  }
  return true;
}

}  // namespace cr10::hal::dobot
