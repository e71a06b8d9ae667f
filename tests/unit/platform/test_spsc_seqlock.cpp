#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <thread>

#include "platform/seqlock.hpp"
#include "platform/spsc_ring.hpp"

using cr10::platform::Seqlock;
using cr10::platform::SpscRing;

TEST_CASE("spsc ring reports empty and full and keeps FIFO order across wrap-around",
          "[platform][ring]") {
  SpscRing<int, 8> ring;
  int out = -1;
  CHECK(ring.capacity() == 8);
  CHECK_FALSE(ring.try_pop(out));
  CHECK(ring.empty_approx());
  int next_in = 0;
  int next_out = 0;
  // Several rounds with different fill levels so the indices wrap many times.
  for (int round = 0; round < 50; ++round) {
    const int fill = 1 + round % 8;
    for (int i = 0; i < fill; ++i) {
      REQUIRE(ring.try_push(next_in));
      ++next_in;
    }
    CHECK(ring.size_approx() == static_cast<std::size_t>(fill));
    for (int i = 0; i < fill; ++i) {
      REQUIRE(ring.try_pop(out));
      CHECK(out == next_out);
      ++next_out;
    }
    CHECK_FALSE(ring.try_pop(out));
  }
  for (int i = 0; i < 8; ++i) {
    REQUIRE(ring.try_push(i));
  }
  CHECK_FALSE(ring.try_push(99));  // full: refused, nothing overwritten
  CHECK(ring.size_approx() == 8);
  REQUIRE(ring.try_pop(out));
  CHECK(out == 0);
  CHECK(ring.try_push(8));
  for (int i = 1; i <= 8; ++i) {
    REQUIRE(ring.try_pop(out));
    CHECK(out == i);
  }
}

namespace {
struct Record {
  std::uint64_t sequence;
  std::uint64_t check;  // derived from sequence, detects a torn or corrupted copy
  double payload[6];
};
std::uint64_t mix(std::uint64_t x) {
  x ^= x >> 33U;
  x *= 0xff51afd7ed558ccdULL;
  x ^= x >> 33U;
  return x;
}
}  // namespace

TEST_CASE("spsc ring between two threads delivers in order and loses only counted drops",
          "[platform][ring][threads]") {
  constexpr std::uint64_t kCount = 400000;
  SpscRing<Record, 256> ring;
  std::uint64_t drops = 0;
  std::uint64_t received = 0;
  std::uint64_t out_of_order = 0;
  std::uint64_t corrupt = 0;
  std::atomic<bool> producer_done{false};

  std::thread consumer([&]() {
    std::uint64_t last = 0;
    bool have_last = false;
    Record r{};
    std::uint64_t spin = 0;
    for (;;) {
      if (ring.try_pop(r)) {
        ++received;
        if (have_last && r.sequence <= last) {
          ++out_of_order;
        }
        if (r.check != mix(r.sequence) || r.payload[5] != static_cast<double>(r.sequence)) {
          ++corrupt;
        }
        last = r.sequence;
        have_last = true;
        // A slow consumer now and then forces the ring to fill up.
        if ((++spin % 4096U) == 0U) {
          std::this_thread::yield();
        }
      } else if (producer_done.load(std::memory_order_acquire)) {
        if (!ring.try_pop(r)) {
          break;
        }
        ++received;
        if (have_last && r.sequence <= last) {
          ++out_of_order;
        }
        last = r.sequence;
      }
    }
  });

  std::uint64_t pushed = 0;
  for (std::uint64_t i = 1; i <= kCount; ++i) {
    Record r{};
    r.sequence = i;
    r.check = mix(i);
    for (double& p : r.payload) {
      p = static_cast<double>(i);
    }
    if (ring.try_push(r)) {
      ++pushed;
    } else {
      ++drops;
    }
  }
  producer_done.store(true, std::memory_order_release);
  consumer.join();
  CHECK(pushed + drops == kCount);
  CHECK(received == pushed);
  CHECK(out_of_order == 0);
  CHECK(corrupt == 0);
}

namespace {
// Every field is a function of `a`; a torn copy mixes two writes and breaks the relation.
struct Snapshot {
  std::uint64_t a;
  std::uint64_t b;  // ~a
  double c;         // a * 0.5
  std::uint32_t d;  // low bits of a
  std::uint64_t e;  // a * 3 + 1
};
}  // namespace

TEST_CASE("seqlock readers never see a torn value while the writer keeps storing",
          "[platform][seqlock][threads]") {
  Seqlock<Snapshot> slot(Snapshot{0, ~0ULL, 0.0, 0, 1});
  CHECK(slot.version() == 0);
  std::atomic<bool> done{false};
  std::uint64_t torn = 0;
  std::uint64_t reads = 0;
  std::uint64_t went_back = 0;
  std::atomic<bool> reader_running{false};
  std::thread reader([&]() {
    reader_running.store(true, std::memory_order_release);
    std::uint64_t last = 0;
    while (!done.load(std::memory_order_acquire)) {
      Snapshot s{};
      if (!slot.try_load(s)) {
        continue;
      }
      ++reads;
      if (s.b != ~s.a || s.c != static_cast<double>(s.a) * 0.5 ||
          s.d != static_cast<std::uint32_t>(s.a) || s.e != s.a * 3 + 1) {
        ++torn;
      }
      if (s.a < last) {
        ++went_back;
      }
      last = s.a;
      const Snapshot l = slot.load();
      if (l.b != ~l.a) {
        ++torn;
      }
    }
  });
  constexpr std::uint64_t kWrites = 2'000'000;
  while (!reader_running.load(std::memory_order_acquire)) {
    std::this_thread::yield();
  }
  for (std::uint64_t i = 1; i <= kWrites; ++i) {
    slot.store(
        Snapshot{i, ~i, static_cast<double>(i) * 0.5, static_cast<std::uint32_t>(i), i * 3 + 1});
  }
  done.store(true, std::memory_order_release);
  reader.join();
  CHECK(reads > 0);
  CHECK(torn == 0);
  CHECK(went_back == 0);
  CHECK(slot.version() == kWrites);
  CHECK(slot.load().a == kWrites);
}
