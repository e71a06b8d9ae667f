// FrameResync on streams with truncated frames: a frame is never built from two frames.
#include <catch2/catch.hpp>
#include <cstdint>
#include <random>
#include <vector>

#include "hal_codec/dobot_frame.hpp"

namespace dobot = cr10::hal::dobot;

namespace {

// Frame k: every field that identifies it carries k, so a frame built from two is visible.
std::vector<std::uint8_t> make_frame(std::uint64_t k) {
  dobot::FeedbackFrame f;
  f.timestamp_ms = k;
  f.current_command_id = k;
  for (std::size_t j = 0; j < 6; ++j) {
    f.q_actual_deg[j] = static_cast<double>(k) + 0.1 * static_cast<double>(j);
    f.m_actual[j] = -static_cast<double>(k);
  }
  f.safety_state = static_cast<std::uint8_t>(k);
  std::vector<std::uint8_t> bytes(dobot::kFrameSize);
  dobot::encode_frame(f, bytes.data());
  return bytes;
}

// The frame index if the bytes are one whole frame of make_frame(), else -1.
long long intact_index(const std::uint8_t* bytes) {
  dobot::FeedbackFrame f;
  if (!dobot::decode_frame(bytes, f)) {
    return -1;
  }
  const std::uint64_t k = f.timestamp_ms;
  return make_frame(k) == std::vector<std::uint8_t>(bytes, bytes + dobot::kFrameSize)
             ? static_cast<long long>(k)
             : -1;
}

// Feeds `stream` in seeded random chunks of 1..max_chunk bytes; returns the frame indices found
// (-1 for a frame that is not one whole frame).
std::vector<long long> run(dobot::FrameResync& r, const std::vector<std::uint8_t>& stream,
                           std::uint64_t seed, std::size_t max_chunk) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> chunk(1, max_chunk);
  std::vector<long long> found;
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min(chunk(rng), stream.size() - pos);
    const std::uint8_t* p = stream.data() + pos;
    const std::uint8_t* end = p + n;
    const std::uint8_t* frame = nullptr;
    while (r.feed(p, end, frame)) {
      found.push_back(intact_index(frame));
    }
    REQUIRE(p == end);
    pos += n;
  }
  return found;
}

void append(std::vector<std::uint8_t>& s, const std::vector<std::uint8_t>& bytes,
            std::size_t n = dobot::kFrameSize) {
  s.insert(s.end(), bytes.begin(), bytes.begin() + static_cast<std::ptrdiff_t>(n));
}

}  // namespace

TEST_CASE("a frame cut short at any length is dropped, never joined with the next frame",
          "[codec][resync]") {
  for (std::size_t cut = 1; cut < dobot::kFrameSize; ++cut) {
    INFO("frame 2 cut to " << cut << " bytes");
    std::vector<std::uint8_t> s;
    append(s, make_frame(1));
    append(s, make_frame(2), cut);
    append(s, make_frame(3));
    append(s, make_frame(4));
    append(s, make_frame(5));
    dobot::FrameResync r;
    const auto found = run(r, s, cut, cut % 2 == 0 ? 2000 : 97);
    CHECK(found == std::vector<long long>{1, 3, 4, 5});
    // Cut within the marker span, the markers already disagree (a plain resync); beyond it, the
    // next frame's start is found inside the candidate.
    CHECK(r.truncated() == (cut >= dobot::kFrameMarkerSpan ? 1U : 0U));
    CHECK(r.resyncs() == 1);
    CHECK(r.dropped_bytes() == cut);
  }
}

TEST_CASE("a truncated 1000-byte frame in one segment with the next frame is not a frame",
          "[codec][resync]") {
  // The reported case: 1000 bytes of frame 2, then frame 3, arriving together.
  std::vector<std::uint8_t> s;
  append(s, make_frame(2), 1000);
  append(s, make_frame(3));
  append(s, make_frame(4));
  dobot::FrameResync r;
  const auto found = run(r, s, 7, s.size());
  CHECK(found == std::vector<long long>{3, 4});
  CHECK(r.truncated() == 1);
}

TEST_CASE(
    "a frame whose tail looks like a frame start is delivered whole once the next bytes "
    "arrive",
    "[codec][resync]") {
  // The last bytes of a frame are reserved on V3 and partly on V4; here they hold the first
  // bytes of a frame start (MessageSize, and for the longer tails the zero bytes after it).
  for (const std::size_t tail : {1U, 2U, 10U, 40U, 50U}) {
    INFO("marker-like tail of " << tail << " bytes");
    std::vector<std::uint8_t> first = make_frame(1);
    const std::vector<std::uint8_t> start = make_frame(9);
    std::copy(start.begin(), start.begin() + static_cast<std::ptrdiff_t>(tail),
              first.end() - static_cast<std::ptrdiff_t>(tail));
    dobot::FrameResync r;
    const std::uint8_t* p = first.data();
    const std::uint8_t* frame = nullptr;
    CHECK_FALSE(r.feed(p, first.data() + first.size(), frame));  // undecided: held
    const std::vector<std::uint8_t> second = make_frame(2);
    const std::vector<std::uint8_t> third = make_frame(3);
    std::vector<std::uint8_t> rest;
    append(rest, second);
    append(rest, third);
    p = rest.data();
    const std::uint8_t* end = rest.data() + rest.size();
    REQUIRE(r.feed(p, end, frame));
    CHECK(std::vector<std::uint8_t>(frame, frame + dobot::kFrameSize) == first);
    REQUIRE(r.feed(p, end, frame));
    CHECK(intact_index(frame) == 2);
    CHECK(r.truncated() == 0);
    CHECK(r.resyncs() == 0);
  }
}

TEST_CASE(
    "on a random stream of whole, cut, corrupt and garbage-led frames only whole frames "
    "come out, in order",
    "[codec][resync]") {
  std::mt19937_64 rng(20261207);
  std::uniform_int_distribution<int> what(0, 9);
  std::uniform_int_distribution<std::size_t> cut(1, dobot::kFrameSize - 1);
  std::uniform_int_distribution<int> byte(0, 255);
  std::vector<std::uint8_t> s;
  std::vector<long long> whole;
  const std::uint64_t n = 3000;
  int previous = -1;
  for (std::uint64_t k = 1; k <= n; ++k) {
    std::vector<std::uint8_t> f = make_frame(k);
    int w = what(rng);
    if (previous == 0 && w == 2) {
      // Not generated: a cut frame whose rest is filled by garbage is byte for byte a whole
      // frame followed by garbage (the frame has no checksum); only a following frame start
      // (whole or with a damaged TestValue) proves the cut.
      w = 3;
    }
    previous = w;
    if (w == 0) {
      append(s, f, cut(rng));  // truncated
      continue;
    }
    if (w == 1) {
      f[dobot::offset::kTestValue + 3] ^= 0x40U;  // corrupt: dropped, and a cut frame before it
      f[dobot::offset::kTestValue + 6] ^= 0x01U;  // is not joined with it
      append(s, f);
      continue;
    }
    if (w == 2) {
      for (std::size_t i = cut(rng) % 200; i > 0; --i) {
        s.push_back(static_cast<std::uint8_t>(byte(rng)));
      }
    }
    append(s, f);
    whole.push_back(static_cast<long long>(k));
  }
  append(s, make_frame(n + 1));
  whole.push_back(static_cast<long long>(n + 1));
  dobot::FrameResync r;
  const auto found = run(r, s, 5, 3000);
  CHECK(found == whole);
}
