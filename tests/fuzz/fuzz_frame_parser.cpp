// libFuzzer harness: the feedback-frame resynchroniser and decoder on arbitrary byte streams.
// Invariants: every frame found carries both markers and decodes; decode -> encode -> decode is
// stable; the resynchroniser accounts for every byte it was given.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <vector>

#include "hal_codec/dobot_frame.hpp"

using namespace cr10::hal::dobot;

namespace {

void check(bool ok) {
  if (!ok) {
    std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) {
    return 0;
  }
  // The first byte chooses the chunk size, so the input also explores segment boundaries.
  const std::size_t chunk = static_cast<std::size_t>(data[0]) * 13U + 1U;
  const std::uint8_t* p = data + 1;
  const std::uint8_t* const end = data + size;

  // A valid frame in front of the data makes the frame paths reachable from any input.
  static std::vector<std::uint8_t> stream;
  stream.assign(kFrameSize, 0);
  FeedbackFrame seed;
  seed.timestamp_ms = size;
  encode_frame(seed, stream.data());
  stream.insert(stream.end(), p, end);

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
      check(has_frame_markers(frame));
      FeedbackFrame f;
      check(decode_frame(frame, f));
      check(f.message_size == kFrameSize && f.test_value == kTestValue);
      std::uint8_t again[kFrameSize];
      encode_frame(f, again);
      FeedbackFrame g;
      check(decode_frame(again, g));
      std::uint8_t third[kFrameSize];
      encode_frame(g, third);
      for (std::size_t i = 0; i < kFrameSize; ++i) {
        check(again[i] == third[i]);
      }
    }
    check(q == qend);
    consumed += n;
  }
  check(found >= 1);  // the seed frame is always found
  check(rs.frames() == found);
  check(rs.dropped_bytes() + found * kFrameSize <= stream.size());
  if (size >= kFrameSize) {
    FeedbackFrame f;
    (void)decode_frame(data, f);
  }
  return 0;
}
