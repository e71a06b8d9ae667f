// Unit tests of the Dobot TCP/IP codec on byte vectors, both dialects.
#include <catch2/catch.hpp>

#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "hal_codec/dobot_command.hpp"
#include "hal_codec/dobot_frame.hpp"
#include "hal_codec/dobot_reply.hpp"
#include "hal_codec/dobot_request.hpp"

using namespace cr10::hal::dobot;

namespace {

std::string fmt(double v) {
  char buf[64];
  const std::size_t n = format_real(v, buf, sizeof(buf));
  return std::string(buf, n);
}

std::vector<std::string> frame_replies(ReplyFramer& framer, const std::string& bytes,
                                       int* overflows = nullptr) {
  std::vector<std::string> out;
  const char* p = bytes.data();
  const char* end = p + bytes.size();
  std::string_view reply;
  for (;;) {
    const auto r = framer.feed(p, end, reply);
    if (r == ReplyFramer::Result::kNeedMore) {
      break;
    }
    if (r == ReplyFramer::Result::kReply) {
      out.emplace_back(reply);
    } else if (overflows != nullptr) {
      ++*overflows;
    }
  }
  return out;
}

FeedbackFrame random_frame(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> deg(-360.0, 360.0);
  std::uniform_int_distribution<int> byte(0, 255);
  FeedbackFrame f;
  f.robot_mode = static_cast<std::uint64_t>(byte(rng) % 12);
  f.timestamp_ms = rng();
  f.digital_inputs = rng();
  f.current_command_id = rng();
  for (std::size_t i = 0; i < 6; ++i) {
    f.q_actual_deg[i] = deg(rng);
    f.q_target_deg[i] = deg(rng);
    f.qd_actual_degps[i] = deg(rng);
    f.m_actual[i] = deg(rng);
    f.tool_vector_actual[i] = deg(rng) * 3.0;
  }
  f.robot_type = static_cast<std::uint8_t>(byte(rng));
  f.enable_status = 1;
  f.safety_state = static_cast<std::uint8_t>(byte(rng));
  f.auto_manual_mode = static_cast<std::uint16_t>(rng() & 0xFFFFU);
  f.actual_quaternion = {deg(rng), deg(rng), deg(rng), deg(rng)};
  return f;
}

std::vector<std::uint8_t> encoded(const FeedbackFrame& f) {
  std::vector<std::uint8_t> bytes(kFrameSize);
  encode_frame(f, bytes.data());
  return bytes;
}

double le_double_at(const std::vector<std::uint8_t>& b, std::size_t off) {
  std::uint64_t u = 0;
  for (std::size_t i = 0; i < 8; ++i) {
    u |= static_cast<std::uint64_t>(b[off + i]) << (8U * i);
  }
  double d = 0.0;
  std::memcpy(&d, &u, sizeof(d));
  return d;
}

// Feeds `stream` in random chunks; returns the decoded frames in order.
std::vector<FeedbackFrame> resync_all(FrameResync& rs, const std::vector<std::uint8_t>& stream,
                                      std::mt19937_64& rng, std::size_t max_chunk) {
  std::vector<FeedbackFrame> out;
  std::uniform_int_distribution<std::size_t> chunk(1, max_chunk);
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min(chunk(rng), stream.size() - pos);
    const std::uint8_t* p = stream.data() + pos;
    const std::uint8_t* end = p + n;
    const std::uint8_t* frame = nullptr;
    while (rs.feed(p, end, frame)) {
      FeedbackFrame f;
      REQUIRE(decode_frame(frame, f));
      out.push_back(f);
    }
    pos += n;
  }
  return out;
}

}  // namespace

TEST_CASE("numbers are written with ten decimals and parse back within 1e-10", "[codec]") {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> deg(-720.0, 720.0);
  for (int i = 0; i < 10000; ++i) {
    const double v = deg(rng);
    const std::string s = fmt(v);
    REQUIRE(!s.empty());
    REQUIRE(s.find('e') == std::string::npos);
    double back = 0.0;
    REQUIRE(parse_real(s, back));
    REQUIRE(std::fabs(back - v) <= 5.1e-11);
  }
  CHECK(fmt(1234.5678) == "1234.5678");  // the 6-significant-digit bug would give 1234.57
  CHECK(fmt(90.0) == "90");
  CHECK(fmt(-0.0) == "0");
  CHECK(fmt(-1e-12) == "0");
  CHECK(fmt(0.004) == "0.004");
}

TEST_CASE("non-finite and huge numbers are refused by the formatter", "[codec]") {
  char buf[64];
  CHECK(format_real(std::numeric_limits<double>::quiet_NaN(), buf, sizeof(buf)) == 0);
  CHECK(format_real(std::numeric_limits<double>::infinity(), buf, sizeof(buf)) == 0);
  CHECK(format_real(1e300, buf, sizeof(buf)) == 0);
  CHECK(format_real(12.5, buf, 3) == 0);  // "12.5" needs 4 bytes
  CHECK(format_real(12.5, buf, 4) == 4);
}

TEST_CASE("ServoJ is formatted with the option names of each dialect", "[codec]") {
  ServoJParams p;
  p.q_deg = {10.0, -20.5, 30.25, 0.0, 1234.5678, -179.999999999};
  p.t_s = 0.008;
  p.lookahead = 50.0;
  p.gain = 500.0;
  char buf[kMaxCommandLength];
  const std::size_t n3 = format_servoj(Dialect::kV3, p, buf, sizeof(buf));
  CHECK(std::string(buf, n3) ==
        "ServoJ(10,-20.5,30.25,0,1234.5678,-179.999999999,t=0.008,lookahead_time=50,gain=500)");
  const std::size_t n4 = format_servoj(Dialect::kV4, p, buf, sizeof(buf));
  CHECK(std::string(buf, n4) ==
        "ServoJ(10,-20.5,30.25,0,1234.5678,-179.999999999,t=0.008,aheadtime=50,gain=500)");

  // What the codec writes, the request parser reads back to the same numbers.
  Request req;
  REQUIRE(parse_request(std::string_view(buf, n4), req));
  REQUIRE(req.arg_count == 9);
  for (std::size_t i = 0; i < 6; ++i) {
    double v = 0.0;
    REQUIRE(parse_real(req.args[i].value, v));
    CHECK(std::fabs(v - p.q_deg[i]) < 1e-9);
    CHECK(req.args[i].key.empty());
  }
  CHECK(req.args[6].key == "t");
  CHECK(req.args[7].key == "aheadtime");
  CHECK(req.args[8].key == "gain");
}

TEST_CASE("a ServoJ with a NaN joint or a too small buffer is not formatted", "[codec]") {
  ServoJParams p;
  p.q_deg[3] = std::numeric_limits<double>::quiet_NaN();
  char buf[kMaxCommandLength];
  CHECK(format_servoj(Dialect::kV4, p, buf, sizeof(buf)) == 0);
  p.q_deg[3] = 1.0;
  CHECK(format_servoj(Dialect::kV4, p, buf, 20) == 0);
  CHECK(format_servoj(Dialect::kV4, p, buf, sizeof(buf)) > 20);
  CHECK(format_simple("EnableRobot", buf, sizeof(buf)) == 13);
  CHECK(std::string(buf, 13) == "EnableRobot()");
}

TEST_CASE("the command writer writes positional, integer and named arguments", "[codec]") {
  char buf[128];
  CommandWriter w(buf, sizeof(buf));
  w.begin("MoveJog").arg_raw("J1+").named_int("coordtype", 0).named("user", 1.5).end();
  REQUIRE(w.complete());
  CHECK(w.view() == "MoveJog(J1+,coordtype=0,user=1.5)");
  CommandWriter twice(buf, sizeof(buf));
  twice.begin("A").end().end();
  CHECK(!twice.ok());
}

TEST_CASE("a reply split at every byte position is framed once and intact", "[codec]") {
  const std::string reply = "0,{4},RobotMode();";
  for (std::size_t cut = 1; cut < reply.size(); ++cut) {
    ReplyFramer framer;
    auto a = frame_replies(framer, reply.substr(0, cut));
    auto b = frame_replies(framer, reply.substr(cut));
    REQUIRE(a.empty());
    REQUIRE(b.size() == 1);
    CHECK(b[0] == "0,{4},RobotMode()");
  }
}

TEST_CASE("two replies in one segment give two replies", "[codec]") {
  ReplyFramer framer;
  const auto r = frame_replies(framer, "0,{},EnableRobot();\r\n-2,{},ServoJ(1,2,3,4,5,6);0,{7}");
  REQUIRE(r.size() == 2);
  CHECK(r[0] == "0,{},EnableRobot()");
  CHECK(r[1] == "-2,{},ServoJ(1,2,3,4,5,6)");
  const auto rest = frame_replies(framer, ",GetCurrentCommandID();");
  REQUIRE(rest.size() == 1);
  CHECK(rest[0] == "0,{7},GetCurrentCommandID()");
}

TEST_CASE("overlong garbage is reported and framing resumes after the next ','", "[codec]") {
  ReplyFramer framer;
  std::string garbage(ReplyFramer::kCapacity + 100, 'x');
  int overflows = 0;
  const auto r = frame_replies(framer, garbage + "tail;0,{},ClearError();", &overflows);
  CHECK(overflows == 1);
  CHECK(framer.overflows() == 1);
  REQUIRE(r.size() == 1);
  CHECK(r[0] == "0,{},ClearError()");
}

TEST_CASE("the not-TCP-mode text is a reply with or without a terminator", "[codec]") {
  ReplyFramer framer;
  auto r = frame_replies(framer, "Control Mode Is Not Tcp");
  REQUIRE(r.size() == 1);
  Reply parsed;
  REQUIRE(parse_reply(r[0], parsed));
  CHECK(parsed.kind == Reply::Kind::kNotTcpMode);
  CHECK(reply_error(parsed).kind == ErrorKind::kNotTcpMode);
  r = frame_replies(framer, ";Control Mode Is Not Tcp;0,{},RobotMode();");
  REQUIRE(r.size() == 2);
  CHECK(r[1] == "0,{},RobotMode()");
}

TEST_CASE("a standard reply is parsed into id, values and echoed command", "[codec]") {
  Reply r;
  REQUIRE(parse_reply("0,{1.5,-2,3e2,4,5,6},GetAngle()", r));
  CHECK(r.kind == Reply::Kind::kStandard);
  CHECK(r.error_id == 0);
  REQUIRE(r.value_count == 6);
  CHECK(r.values[0] == 1.5);
  CHECK(r.values[1] == -2.0);
  CHECK(r.values[2] == 300.0);
  CHECK(r.values_numeric);
  CHECK(r.echo == "GetAngle()");
  CHECK(r.name == "GetAngle");

  REQUIRE(parse_reply("-40003,{},ServoJ(0,0,999,0,0,0,t=0.1);", r));
  CHECK(r.error_id == -40003);
  CHECK(r.value_count == 0);
  CHECK(r.name == "ServoJ");
  const ErrorInfo e = reply_error(r);
  CHECK(e.kind == ErrorKind::kParameterRange);
  CHECK(e.parameter == 3);

  REQUIRE(parse_reply("0,{[[22,23],[],[],[101],[],[],[]]},GetErrorID()", r));
  REQUIRE(r.value_count == 3);
  CHECK(r.values[2] == 101.0);

  REQUIRE(parse_reply("0,{abc},Foo()", r));
  CHECK(!r.values_numeric);
}

TEST_CASE("malformed replies are refused", "[codec]") {
  Reply r;
  CHECK(!parse_reply("", r));
  CHECK(!parse_reply("could not understand:'Foo()'", r));
  CHECK(r.kind == Reply::Kind::kMalformed);
  CHECK(!parse_reply("0,{1,2", r));
  CHECK(!parse_reply("0,{1,2},", r));
  CHECK(!parse_reply("EnableRobot()", r));
  CHECK(!parse_reply("x,{},EnableRobot()", r));
}

TEST_CASE("error codes map to named statuses", "[codec]") {
  struct Row {
    std::int32_t code;
    ErrorKind kind;
    int parameter;
  };
  const Row rows[] = {
      {0, ErrorKind::kOk, 0},
      {-1, ErrorKind::kFailed, 0},
      {-2, ErrorKind::kAlarm, 0},
      {-3, ErrorKind::kEmergencyStop, 0},
      {-4, ErrorKind::kPowerOff, 0},
      {-5, ErrorKind::kScriptRunning, 0},
      {-6, ErrorKind::kJogCoordMismatch, 0},
      {-7, ErrorKind::kScriptPaused, 0},
      {-8, ErrorKind::kAuthorisationExpired, 0},
      {-10000, ErrorKind::kUnknownCommand, 0},
      {-20000, ErrorKind::kWrongParameterCount, 0},
      {-30001, ErrorKind::kParameterType, 1},
      {-40006, ErrorKind::kParameterRange, 6},
      {-50001, ErrorKind::kOptionalParameterType, 1},
      {-60002, ErrorKind::kOptionalParameterRange, 2},
      {-60012, ErrorKind::kOptionalParameterRange, 12},
      {-9, ErrorKind::kUnknownCode, 0},
      {-30000, ErrorKind::kUnknownCode, 0},
      {5, ErrorKind::kUnknownCode, 0},
  };
  for (const Row& row : rows) {
    INFO("code " << row.code);
    const ErrorInfo e = classify_error(row.code);
    CHECK(e.kind == row.kind);
    CHECK(e.parameter == row.parameter);
    CHECK(std::strlen(describe(e.kind)) > 0);
  }
  CHECK(is_robot_state_error(ErrorKind::kAlarm));
  CHECK(is_robot_state_error(ErrorKind::kNotTcpMode));
  CHECK(!is_robot_state_error(ErrorKind::kParameterRange));
}

TEST_CASE("a reply written by the server side parses back to the same fields", "[codec]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> deg(-180.0, 180.0);
  char buf[512];
  for (int k = 0; k < 200; ++k) {
    const double a = deg(rng);
    const double b = deg(rng);
    ReplyWriter w(buf, sizeof(buf), -k);
    w.value(a).value(b).value_int(k).finish("GetAngle()");
    REQUIRE(w.ok());
    ReplyFramer framer;
    const auto framed = frame_replies(framer, std::string(w.view()));
    REQUIRE(framed.size() == 1);
    Reply r;
    REQUIRE(parse_reply(framed[0], r));
    CHECK(r.error_id == -k);
    REQUIRE(r.value_count == 3);
    CHECK(std::fabs(r.values[0] - a) < 1e-9);
    CHECK(std::fabs(r.values[1] - b) < 1e-9);
    CHECK(r.values[2] == static_cast<double>(k));
  }
}

TEST_CASE("requests are framed at the closing parenthesis, split or joined", "[codec]") {
  const std::string stream =
      "ClearError()EnableRobot(1.5,0,0,0) ServoJ(1,2,3,4,5,6,t=0.03,joint={1,2})\nRobotMode()";
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 50; ++trial) {
    RequestFramer framer;
    std::vector<std::string> got;
    std::uniform_int_distribution<std::size_t> chunk(1, 9);
    std::size_t pos = 0;
    while (pos < stream.size()) {
      const std::size_t n = std::min(chunk(rng), stream.size() - pos);
      const char* p = stream.data() + pos;
      std::string_view req;
      while (framer.feed(p, stream.data() + pos + n, req) == RequestFramer::Result::kRequest) {
        got.emplace_back(req);
      }
      pos += n;
    }
    REQUIRE(got.size() == 4);
    CHECK(got[0] == "ClearError()");
    CHECK(got[2] == "ServoJ(1,2,3,4,5,6,t=0.03,joint={1,2})");
    Request r;
    REQUIRE(parse_request(got[2], r));
    CHECK(r.name == "ServoJ");
    REQUIRE(r.arg_count == 8);
    CHECK(r.args[6].key == "t");
    CHECK(r.args[6].value == "0.03");
    CHECK(r.args[7].key == "joint");
    CHECK(r.args[7].value == "{1,2}");
    REQUIRE(parse_request(got[3], r));
    CHECK(r.arg_count == 0);
  }
}

TEST_CASE("parse_real accepts finite numbers only", "[codec]") {
  double v = 0.0;
  CHECK(parse_real(" 12.5 ", v));
  CHECK(v == 12.5);
  CHECK(parse_real("+3", v));
  CHECK(v == 3.0);
  CHECK(!parse_real("nan", v));
  CHECK(!parse_real("inf", v));
  CHECK(!parse_real("1.5x", v));
  CHECK(!parse_real("", v));
  CHECK(iequals("servoj", "ServoJ"));
  CHECK(!iequals("servo", "ServoJ"));
}

TEST_CASE("a frame encodes at the documented byte offsets and decodes back", "[codec]") {
  std::mt19937_64 rng(11);
  for (int k = 0; k < 50; ++k) {
    const FeedbackFrame f = random_frame(rng);
    const auto b = encoded(f);
    REQUIRE(b.size() == 1440);
    CHECK(b[0] == 0xA0);  // 1440 = 0x05A0, little endian
    CHECK(b[1] == 0x05);
    const std::uint8_t test_le[8] = {0xEF, 0xCD, 0xAB, 0x89, 0x67, 0x45, 0x23, 0x01};
    CHECK(std::memcmp(b.data() + 48, test_le, 8) == 0);
    CHECK(b[24] == static_cast<std::uint8_t>(f.robot_mode));
    CHECK(le_double_at(b, 432) == f.q_actual_deg[0]);
    CHECK(le_double_at(b, 432 + 40) == f.q_actual_deg[5]);
    CHECK(le_double_at(b, 192) == f.q_target_deg[0]);
    CHECK(le_double_at(b, 480) == f.qd_actual_degps[0]);
    CHECK(le_double_at(b, 624) == f.tool_vector_actual[0]);
    CHECK(le_double_at(b, 1120) == f.m_actual[0]);
    CHECK(le_double_at(b, 1120 + 40) == f.m_actual[5]);
    CHECK(b[1031] == f.robot_type);
    CHECK(b[1420] == f.safety_state);
    CHECK(b[1112] == static_cast<std::uint8_t>(f.current_command_id & 0xFFU));
    CHECK(b[1416] == static_cast<std::uint8_t>(f.auto_manual_mode & 0xFFU));
    // Reserved bytes stay zero.
    CHECK(b[2] == 0);
    CHECK(b[56] == 0);
    CHECK(b[1439] == 0);

    FeedbackFrame back;
    REQUIRE(decode_frame(b.data(), back));
    CHECK(back.q_actual_deg == f.q_actual_deg);
    CHECK(back.m_actual == f.m_actual);
    CHECK(back.tool_vector_actual == f.tool_vector_actual);
    CHECK(back.timestamp_ms == f.timestamp_ms);
    CHECK(back.current_command_id == f.current_command_id);
    CHECK(back.actual_quaternion == f.actual_quaternion);
    CHECK(back.robot_mode == f.robot_mode);
    CHECK(encoded(back) == b);
  }
}

TEST_CASE("a frame with a wrong size or test value is not decoded", "[codec]") {
  std::mt19937_64 rng(5);
  FeedbackFrame f = random_frame(rng);
  f.test_value = 0x0123456789ABCDEEULL;
  FeedbackFrame out;
  out.timestamp_ms = 99;
  CHECK(!decode_frame(encoded(f).data(), out));
  CHECK(out.timestamp_ms == 99);
  f.test_value = kTestValue;
  f.message_size = 1044;
  CHECK(!decode_frame(encoded(f).data(), out));
}

TEST_CASE("the resynchroniser finds every frame in a randomly chunked stream", "[codec]") {
  std::mt19937_64 rng(1234);
  std::vector<std::uint8_t> stream;
  std::vector<FeedbackFrame> sent;
  for (int k = 0; k < 40; ++k) {
    FeedbackFrame f = random_frame(rng);
    f.timestamp_ms = static_cast<std::uint64_t>(k);
    sent.push_back(f);
    const auto b = encoded(f);
    stream.insert(stream.end(), b.begin(), b.end());
  }
  for (const std::size_t max_chunk :
       {std::size_t{1}, std::size_t{7}, std::size_t{1439}, std::size_t{1441}, std::size_t{5000}}) {
    FrameResync rs;
    const auto got = resync_all(rs, stream, rng, max_chunk);
    REQUIRE(got.size() == sent.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      CHECK(got[i].timestamp_ms == i);
      CHECK(got[i].q_actual_deg == sent[i].q_actual_deg);
    }
    CHECK(rs.resyncs() == 0);
    CHECK(rs.dropped_bytes() == 0);
  }
}

TEST_CASE("the resynchroniser drops garbage, a mid-frame start and corrupt frames", "[codec]") {
  std::mt19937_64 rng(99);
  std::vector<std::uint8_t> stream;
  // Start mid-frame: the tail of a frame.
  {
    const auto b = encoded(random_frame(rng));
    stream.insert(stream.end(), b.begin() + 700, b.end());
  }
  std::vector<std::uint64_t> expected;
  std::uniform_int_distribution<int> byte(0, 255);
  for (int k = 0; k < 30; ++k) {
    FeedbackFrame f = random_frame(rng);
    f.timestamp_ms = static_cast<std::uint64_t>(1000 + k);
    if (k % 10 == 5) {
      f.test_value ^= 1U;  // corrupt marker: this frame must be dropped
    } else {
      expected.push_back(f.timestamp_ms);
    }
    const auto b = encoded(f);
    stream.insert(stream.end(), b.begin(), b.end());
    if (k % 7 == 3) {
      // Garbage, including a fake MessageSize without TestValue.
      stream.push_back(0xA0);
      stream.push_back(0x05);
      for (int g = 0; g < 37; ++g) {
        stream.push_back(static_cast<std::uint8_t>(byte(rng)));
      }
    }
  }
  FrameResync rs;
  const auto got = resync_all(rs, stream, rng, 3000);
  REQUIRE(got.size() == expected.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    CHECK(got[i].timestamp_ms == expected[i]);
  }
  CHECK(rs.resyncs() >= 1);
  CHECK(rs.dropped_bytes() >= 740);
  CHECK(rs.frames() == expected.size());
}
