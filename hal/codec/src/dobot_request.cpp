#include "hal_codec/dobot_request.hpp"

#include "hal_codec/text.hpp"

namespace cr10::hal::dobot {
namespace {

using text::is_space;
using text::trim;

}  // namespace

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
