// libFuzzer harness: reply framing and parsing, request framing and parsing, on arbitrary bytes.
// Invariants: framed text stays inside the framer's buffer and holds no terminator, parsed views
// point into the text, value and argument counts respect their bounds, every parsed number is
// finite, a reply re-emitted by the reply writer parses back to the same id, echo, name and
// values (to the written resolution), and a request built by the command writer frames and
// parses back to the same name and arguments.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>

#include "fuzz_check.hpp"
#include "hal_codec/dobot_command.hpp"
#include "hal_codec/dobot_reply.hpp"
#include "hal_codec/dobot_request.hpp"

using namespace cr10::hal::dobot;

namespace {

bool inside(std::string_view part, std::string_view whole) {
  return part.empty() ||
         (part.data() >= whole.data() && part.data() + part.size() <= whole.data() + whole.size());
}

// The resolution format_real keeps (kFractionDigits decimals) plus the double's own rounding.
bool close(double a, double b) {
  return std::fabs(a - b) <= 6e-11 + 1e-15 * std::fabs(a);
}

void on_reply(std::string_view text) {
  CR10_FUZZ_CHECK(!text.empty() && text.size() <= ReplyFramer::kCapacity);
  CR10_FUZZ_CHECK(text.find(';') == std::string_view::npos);
  Reply r;
  const bool ok = parse_reply(text, r);
  const ErrorInfo e = reply_error(r);
  CR10_FUZZ_CHECK(to_string(e.kind) != nullptr && describe(e.kind) != nullptr);
  if (!ok) {
    CR10_FUZZ_CHECK(r.kind == Reply::Kind::kMalformed);
    CR10_FUZZ_CHECK(e.kind == ErrorKind::kUnknownCode);
    return;
  }
  CR10_FUZZ_CHECK(r.kind != Reply::Kind::kMalformed);
  CR10_FUZZ_CHECK(r.value_count <= kMaxReplyValues);
  CR10_FUZZ_CHECK(!r.values_truncated || r.value_count == kMaxReplyValues);
  CR10_FUZZ_CHECK(inside(r.echo, text) && inside(r.name, text) && inside(r.values_text, text));
  CR10_FUZZ_CHECK(inside(r.name, r.echo));
  for (std::size_t i = 0; i < r.value_count; ++i) {
    CR10_FUZZ_CHECK(std::isfinite(r.values[i]));
  }
  if (e.kind == ErrorKind::kParameterType || e.kind == ErrorKind::kParameterRange ||
      e.kind == ErrorKind::kOptionalParameterType || e.kind == ErrorKind::kOptionalParameterRange) {
    // -3000X ... -6000X: X is what is left after the kind's base (1 ... 999).
    const int base = e.kind == ErrorKind::kParameterType           ? 30000
                     : e.kind == ErrorKind::kParameterRange        ? 40000
                     : e.kind == ErrorKind::kOptionalParameterType ? 50000
                                                                   : 60000;
    CR10_FUZZ_CHECK(e.parameter >= 1 && e.parameter <= 999);
    CR10_FUZZ_CHECK(-static_cast<std::int64_t>(r.error_id) == base + e.parameter);
  } else {
    CR10_FUZZ_CHECK(e.parameter == 0);
  }
  if (r.kind != Reply::Kind::kStandard) {
    CR10_FUZZ_CHECK(e.kind == ErrorKind::kNotTcpMode);
    return;
  }
  CR10_FUZZ_CHECK(!r.echo.empty());
  // Re-emit the parsed reply and parse it again: same id, echo, name and values. Values beyond
  // what the writer accepts are replaced by 0 (the writer refuses them, by contract).
  char buf[ReplyFramer::kCapacity * 2];
  ReplyWriter w(buf, sizeof(buf), r.error_id);
  std::array<double, kMaxReplyValues> sent{};
  for (std::size_t i = 0; i < r.value_count; ++i) {
    sent[i] = std::fabs(r.values[i]) <= kMaxAbsValue ? r.values[i] : 0.0;
    w.value(sent[i]);
  }
  w.finish(r.echo);
  CR10_FUZZ_CHECK(w.ok());  // 32 bounded values and a <= 2 KiB echo fit in 4 KiB
  std::string_view out = w.view();
  CR10_FUZZ_CHECK(!out.empty() && out.back() == ';');
  out.remove_suffix(1);
  Reply back;
  CR10_FUZZ_CHECK(parse_reply(out, back));
  CR10_FUZZ_CHECK(back.kind == Reply::Kind::kStandard);
  CR10_FUZZ_CHECK(back.error_id == r.error_id);
  CR10_FUZZ_CHECK(back.echo == r.echo && back.name == r.name);
  CR10_FUZZ_CHECK(back.values_numeric && !back.values_truncated);
  CR10_FUZZ_CHECK(back.value_count == r.value_count);
  for (std::size_t i = 0; i < r.value_count; ++i) {
    CR10_FUZZ_CHECK(close(sent[i], back.values[i]));
  }
}

void on_request(std::string_view text) {
  CR10_FUZZ_CHECK(!text.empty() && text.size() <= RequestFramer::kCapacity);
  Request q;
  if (!parse_request(text, q)) {
    return;
  }
  CR10_FUZZ_CHECK(!q.name.empty());
  CR10_FUZZ_CHECK(q.arg_count <= kMaxRequestArgs);
  CR10_FUZZ_CHECK(!q.too_many_args || q.arg_count == kMaxRequestArgs);
  CR10_FUZZ_CHECK(inside(q.name, text) && inside(q.text, text));
  for (std::size_t i = 0; i < q.arg_count; ++i) {
    CR10_FUZZ_CHECK(inside(q.args[i].key, text) && inside(q.args[i].value, text));
    double v = 0.0;
    if (parse_real(q.args[i].value, v)) {
      CR10_FUZZ_CHECK(std::isfinite(v));
    }
  }
}

using cr10::fuzz::Bytes;

// Builds a request with the command writer from input bytes, frames it (split in two at a byte
// the input chooses) and parses it back: the writer's output is what the server side reads.
void command_round_trip(const std::uint8_t* data, std::size_t size) {
  static constexpr std::array<std::string_view, 6> kNames = {
      "ServoJ", "MovJ", "EnableRobot", "SpeedFactor", "GetAngle", "RobotMode"};
  static constexpr std::array<std::string_view, 4> kKeys = {"t", "gain", "aheadtime", "user"};
  Bytes in(data, size);
  char buf[kMaxCommandLength];
  CommandWriter w(buf, sizeof(buf));
  const std::string_view name = kNames[in.take<std::uint8_t>() % kNames.size()];
  w.begin(name);
  const std::size_t n = in.take<std::uint8_t>() % (kMaxRequestArgs + 1);
  std::array<double, kMaxRequestArgs> value{};
  std::array<std::string_view, kMaxRequestArgs> key{};
  bool expect_ok = true;
  for (std::size_t i = 0; i < n; ++i) {
    const auto how = in.take<std::uint8_t>();
    if (how % 3 == 0) {
      const auto v = in.take<std::int32_t>();
      value[i] = v;
      (how & 4U) != 0 ? (void)w.named_int(key[i] = kKeys[how % kKeys.size()], v)
                      : (void)w.arg_int(v);
    } else {
      const auto v = in.take<double>();
      value[i] = v;
      expect_ok = expect_ok && std::isfinite(v) && std::fabs(v) <= kMaxAbsValue;
      (how & 4U) != 0 ? (void)w.named(key[i] = kKeys[how % kKeys.size()], v) : (void)w.arg(v);
    }
  }
  w.end();
  // Sixteen bounded numbers always fit in kMaxCommandLength; only a bad value may fail.
  CR10_FUZZ_CHECK(w.complete() == expect_ok);
  if (!expect_ok) {
    return;
  }
  const std::string_view text = w.view();
  RequestFramer framer;
  const std::size_t cut = in.take<std::uint16_t>() % (text.size() + 1);
  const char* p = text.data();
  std::string_view framed;
  std::size_t found = 0;
  for (const char* end : {text.data() + cut, text.data() + text.size()}) {
    for (;;) {
      const auto r = framer.feed(p, end, framed);
      if (r == RequestFramer::Result::kNeedMore) {
        break;
      }
      CR10_FUZZ_CHECK(r == RequestFramer::Result::kRequest);
      ++found;
      CR10_FUZZ_CHECK(framed == text);
    }
    CR10_FUZZ_CHECK(p == end);
  }
  CR10_FUZZ_CHECK(found == 1);
  Request q;
  CR10_FUZZ_CHECK(parse_request(text, q));
  CR10_FUZZ_CHECK(q.name == name && q.arg_count == n && !q.too_many_args);
  for (std::size_t i = 0; i < n; ++i) {
    CR10_FUZZ_CHECK(q.args[i].key == key[i]);
    double v = 0.0;
    CR10_FUZZ_CHECK(parse_real(q.args[i].value, v));
    CR10_FUZZ_CHECK(close(value[i], v));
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
    CR10_FUZZ_CHECK(p == end);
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
    CR10_FUZZ_CHECK(p == end);
  }
  // The whole input as one unframed reply and request, and as one number.
  Reply r;
  if (parse_reply(all, r)) {
    CR10_FUZZ_CHECK(r.value_count <= kMaxReplyValues);
    CR10_FUZZ_CHECK(inside(r.echo, all) && inside(r.values_text, all));
  }
  Request q;
  if (parse_request(all, q)) {
    CR10_FUZZ_CHECK(q.arg_count <= kMaxRequestArgs && inside(q.name, all));
  }
  double v = 0.0;
  if (parse_real(all.substr(0, 64), v)) {
    CR10_FUZZ_CHECK(std::isfinite(v));
    char buf[64];
    const std::size_t n = format_real(v, buf, sizeof(buf));
    if (std::fabs(v) <= kMaxAbsValue) {
      CR10_FUZZ_CHECK(n > 0);
      double back = 0.0;
      CR10_FUZZ_CHECK(parse_real(std::string_view(buf, n), back));
      CR10_FUZZ_CHECK(close(v, back));
    } else {
      CR10_FUZZ_CHECK(n == 0);
    }
  }
  command_round_trip(data, size);
  return 0;
}
