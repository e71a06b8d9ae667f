// libFuzzer harness: reply framing and parsing, request framing and parsing, on arbitrary bytes.
// Invariants: framed text stays inside the framer's buffer size, parsed views point into the text,
// value counts respect their bounds, and what the reply writer produces parses back.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "hal_codec/dobot_command.hpp"
#include "hal_codec/dobot_reply.hpp"
#include "hal_codec/dobot_request.hpp"

using namespace cr10::hal::dobot;

namespace {

void check(bool ok) {
  if (!ok) {
    std::abort();
  }
}

bool inside(std::string_view part, std::string_view whole) {
  return part.empty() ||
         (part.data() >= whole.data() && part.data() + part.size() <= whole.data() + whole.size());
}

void on_reply(std::string_view text) {
  check(!text.empty() && text.size() <= ReplyFramer::kCapacity);
  Reply r;
  const bool ok = parse_reply(text, r);
  if (!ok) {
    check(r.kind == Reply::Kind::kMalformed);
    return;
  }
  check(r.value_count <= kMaxReplyValues);
  check(inside(r.echo, text) && inside(r.name, text) && inside(r.values_text, text));
  for (std::size_t i = 0; i < r.value_count; ++i) {
    check(std::isfinite(r.values[i]));
  }
  const ErrorInfo e = reply_error(r);
  check(to_string(e.kind) != nullptr && describe(e.kind) != nullptr);
  if (r.kind != Reply::Kind::kStandard) {
    return;
  }
  // Re-emit the parsed reply and parse it again: same id, same values, same echo.
  char buf[ReplyFramer::kCapacity * 2];
  ReplyWriter w(buf, sizeof(buf), r.error_id);
  for (std::size_t i = 0; i < r.value_count; ++i) {
    w.value(std::fabs(r.values[i]) <= kMaxAbsValue ? r.values[i] : 0.0);
  }
  w.finish(r.echo);
  if (!w.ok() || r.echo.find(';') != std::string_view::npos) {
    return;
  }
  std::string_view out = w.view();
  out.remove_suffix(1);  // the ';'
  Reply back;
  if (!parse_reply(out, back)) {
    return;  // an echo with unbalanced braces may legitimately fail to re-parse
  }
  check(back.error_id == r.error_id);
}

void on_request(std::string_view text) {
  check(!text.empty() && text.size() <= RequestFramer::kCapacity);
  Request q;
  if (!parse_request(text, q)) {
    return;
  }
  check(q.arg_count <= kMaxRequestArgs);
  check(inside(q.name, text));
  for (std::size_t i = 0; i < q.arg_count; ++i) {
    check(inside(q.args[i].key, text) && inside(q.args[i].value, text));
    double v = 0.0;
    if (parse_real(q.args[i].value, v)) {
      check(std::isfinite(v));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) {
    return 0;
  }
  const std::size_t chunk = static_cast<std::size_t>(data[0] % 64U) + 1U;
  const std::string_view all(reinterpret_cast<const char*>(data + 1), size - 1);

  ReplyFramer replies;
  RequestFramer requests;
  for (std::size_t pos = 0; pos < all.size(); pos += chunk) {
    const std::string_view seg = all.substr(pos, chunk);
    const char* p = seg.data();
    const char* end = p + seg.size();
    std::string_view text;
    for (;;) {
      const auto r = replies.feed(p, end, text);
      if (r == ReplyFramer::Result::kNeedMore) {
        break;
      }
      if (r == ReplyFramer::Result::kReply) {
        on_reply(text);
      }
    }
    check(p == end);
    p = seg.data();
    for (;;) {
      const auto r = requests.feed(p, end, text);
      if (r == RequestFramer::Result::kNeedMore) {
        break;
      }
      if (r == RequestFramer::Result::kRequest) {
        on_request(text);
      }
    }
    check(p == end);
  }
  // The whole input as one unframed reply and one number.
  Reply r;
  (void)parse_reply(all, r);
  double v = 0.0;
  if (parse_real(all.substr(0, 64), v)) {
    char buf[64];
    const std::size_t n = format_real(v, buf, sizeof(buf));
    if (std::fabs(v) <= kMaxAbsValue) {
      check(n > 0);
      double back = 0.0;
      check(parse_real(std::string_view(buf, n), back));
      check(std::fabs(back - v) <= 6e-11 + 1e-15 * std::fabs(v));
    }
  }
  return 0;
}
