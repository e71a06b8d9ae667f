// libFuzzer harness: the feedback-frame resynchroniser and decoder on arbitrary byte streams.
// Invariants: every frame found carries both markers and decodes; decode -> encode -> decode is
// stable; the resynchroniser accounts for every byte it was given (bytes in frames + bytes
// dropped + bytes held for the next frame == bytes fed, with less than one frame held), and the
// way the stream is cut into segments changes nothing it finds.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fuzz_check.hpp"
#include "hal_codec/dobot_frame.hpp"

using namespace cr10::hal::dobot;

namespace {

constexpr std::size_t kHeldMax = kFrameSize + offset::kTestValue + 8;

struct Totals {
  std::uint64_t frames = 0;
  std::uint64_t dropped = 0;
  std::uint64_t resyncs = 0;
};

void check_frame(const std::uint8_t* frame) {
  CR10_FUZZ_CHECK(has_frame_markers(frame));
  FeedbackFrame f;
  CR10_FUZZ_CHECK(decode_frame(frame, f));
  CR10_FUZZ_CHECK(f.message_size == kFrameSize && f.test_value == kTestValue);
  std::uint8_t again[kFrameSize];
  encode_frame(f, again);
  CR10_FUZZ_CHECK(has_frame_markers(again));
  FeedbackFrame g;
  CR10_FUZZ_CHECK(decode_frame(again, g));
  std::uint8_t third[kFrameSize];
  encode_frame(g, third);
  CR10_FUZZ_CHECK(std::memcmp(again, third, kFrameSize) == 0);
}

// Feeds `stream` in segments of `chunk` bytes, checking each frame and the byte balance after
// every segment.
Totals run(const std::vector<std::uint8_t>& stream, std::size_t chunk) {
  FrameResync rs;
  std::size_t consumed = 0;
  std::uint64_t found = 0;
  while (consumed < stream.size()) {
    const std::size_t n = std::min(chunk, stream.size() - consumed);
    const std::uint8_t* q = stream.data() + consumed;
    const std::uint8_t* const qend = q + n;
    const std::uint8_t* frame = nullptr;
    while (rs.feed(q, qend, frame)) {
      ++found;
      check_frame(frame);
      CR10_FUZZ_CHECK(q <= qend);
    }
    CR10_FUZZ_CHECK(q == qend);
    consumed += n;
    // What is neither in a frame nor dropped is held: less than one frame plus the marker span
    // of the frame after it (the resynchroniser may look that far ahead before it hands a frame
    // out).
    const std::uint64_t accounted = rs.dropped_bytes() + found * kFrameSize;
    CR10_FUZZ_CHECK(accounted <= consumed);
    CR10_FUZZ_CHECK(consumed - accounted < kHeldMax);
  }
  CR10_FUZZ_CHECK(rs.frames() == found);
  CR10_FUZZ_CHECK(rs.resyncs() <= rs.dropped_bytes());
  return Totals{found, rs.dropped_bytes(), rs.resyncs()};
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) {
    return 0;
  }
  // The first byte chooses the chunk size, so the input also explores segment boundaries.
  const std::size_t chunk = static_cast<std::size_t>(data[0]) * 13U + 1U;

  // A valid frame in front of the data makes the frame paths reachable from any input. The tail
  // of 0xFF bytes (never a frame's first byte, 0xA0) completes or drops whatever is held, so at
  // the end every byte must be in a frame or dropped: the balance is exact.
  static std::vector<std::uint8_t> stream;
  stream.assign(kFrameSize, 0);
  FeedbackFrame seed;
  seed.timestamp_ms = size;
  encode_frame(seed, stream.data());
  stream.insert(stream.end(), data + 1, data + size);
  stream.insert(stream.end(), 2 * kFrameSize, 0xFF);

  const Totals chunked = run(stream, chunk);
  CR10_FUZZ_CHECK(chunked.frames >= 1);  // the seed frame is always found
  CR10_FUZZ_CHECK(chunked.dropped + chunked.frames * kFrameSize == stream.size());

  // Segmentation must not matter: one segment, and segments of a size the last byte chooses, find
  // the same frames. (A first byte of 0 feeds one byte at a time above.)
  const Totals whole = run(stream, stream.size());
  CR10_FUZZ_CHECK(whole.frames == chunked.frames && whole.dropped == chunked.dropped &&
                  whole.resyncs == chunked.resyncs);
  const Totals other = run(stream, static_cast<std::size_t>(data[size - 1]) + 17U);
  CR10_FUZZ_CHECK(other.frames == chunked.frames && other.dropped == chunked.dropped &&
                  other.resyncs == chunked.resyncs);

  if (size >= kFrameSize) {
    FeedbackFrame f;
    if (decode_frame(data, f)) {
      check_frame(data);
    }
  }
  return 0;
}
