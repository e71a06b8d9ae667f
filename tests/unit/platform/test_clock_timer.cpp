#include <catch2/catch.hpp>

#include <cstdint>

#include "platform/clock.hpp"
#include "platform/periodic_timer.hpp"

using cr10::platform::ManualClock;
using cr10::platform::MonotonicClock;
using cr10::platform::PeriodicTimer;
using cr10::platform::TickInfo;

namespace {
constexpr std::int64_t kMs = 1'000'000;
}

TEST_CASE("manual clock moves only forward and sleeps jump to the deadline", "[platform][clock]") {
  ManualClock clock(5 * kMs);
  CHECK(clock.now_ns() == 5 * kMs);
  clock.advance_ns(3 * kMs);
  CHECK(clock.now_ns() == 8 * kMs);
  clock.advance_ns(-kMs);
  CHECK(clock.now_ns() == 8 * kMs);
  clock.set_ns(2 * kMs);  // in the past: ignored
  CHECK(clock.now_ns() == 8 * kMs);
  clock.set_ns(20 * kMs);
  CHECK(clock.now_ns() == 20 * kMs);

  clock.sleep_until_ns(28 * kMs);
  CHECK(clock.now_ns() == 28 * kMs);
  clock.sleep_until_ns(10 * kMs);  // already passed: returns at once
  CHECK(clock.now_ns() == 28 * kMs);
  CHECK(clock.sleep_count() == 2);
}

TEST_CASE("manual clock adds the injected wake-up delays", "[platform][clock]") {
  ManualClock clock(0);
  clock.set_wake_delay_ns(50'000);
  clock.sleep_until_ns(kMs);
  CHECK(clock.now_ns() == kMs + 50'000);
  clock.inject_next_wake_delay_ns(3 * kMs);
  clock.sleep_until_ns(2 * kMs);
  CHECK(clock.now_ns() == 2 * kMs + 50'000 + 3 * kMs);
  clock.sleep_until_ns(6 * kMs);  // the one-shot delay is gone
  CHECK(clock.now_ns() == 6 * kMs + 50'000);
}

TEST_CASE("monotonic clock never goes back and sleeps at least to the deadline",
          "[platform][clock]") {
  MonotonicClock clock;
  const std::int64_t t0 = clock.now_ns();
  CHECK(t0 > 0);
  const std::int64_t deadline = t0 + 2 * kMs;
  clock.sleep_until_ns(deadline);
  const std::int64_t t1 = clock.now_ns();
  CHECK(t1 >= deadline);
  clock.sleep_until_ns(t0);  // in the past
  CHECK(clock.now_ns() >= t1);
}

TEST_CASE("periodic timer ticks on the absolute grid with zero latency on a manual clock",
          "[platform][timer]") {
  ManualClock clock(1000);
  PeriodicTimer timer(clock, 8 * kMs);
  timer.start(10 * kMs);
  for (std::uint64_t i = 0; i < 100; ++i) {
    const TickInfo t = timer.wait_next();
    CHECK(t.tick_index == i);
    CHECK(t.deadline_ns == 10 * kMs + static_cast<std::int64_t>(i) * 8 * kMs);
    CHECK(t.latency_ns == 0);
    CHECK(t.missed == 0);
    clock.advance_ns(3 * kMs);  // work shorter than the period
  }
  CHECK(timer.ticks() == 100);
  CHECK(timer.overruns() == 0);
  CHECK(timer.missed_total() == 0);
}

TEST_CASE("periodic timer reports wake-up latency without drifting off the grid",
          "[platform][timer]") {
  ManualClock clock(0);
  clock.set_wake_delay_ns(40'000);
  PeriodicTimer timer(clock, 4 * kMs);
  timer.start(4 * kMs);
  for (int i = 0; i < 50; ++i) {
    const TickInfo t = timer.wait_next();
    CHECK(t.latency_ns == 40'000);
    CHECK(t.deadline_ns == 4 * kMs * (i + 1));
  }
  CHECK(timer.overruns() == 0);
}

TEST_CASE("periodic timer skips missed periods after a clock jump instead of bursting",
          "[platform][timer]") {
  const std::int64_t period = 8 * kMs;
  // Jump sizes in periods, including exact multiples (a deadline hit exactly is not missed).
  const auto jump = GENERATE(as<std::int64_t>{}, 1, 3, 7, 25);
  const auto extra_ns = GENERATE(as<std::int64_t>{}, 1, period / 2);
  ManualClock clock(0);
  PeriodicTimer timer(clock, period);
  timer.start(period);
  const TickInfo first = timer.wait_next();
  REQUIRE(first.deadline_ns == period);

  // The work of this tick (or a stall) takes `jump` periods and a bit more.
  clock.advance_ns(jump * period + extra_ns);
  const std::int64_t stalled_until = clock.now_ns();
  const TickInfo late = timer.wait_next();
  // Deadlines 2P .. (jump+1)P are in the past: skipped; the tick lands on the next future one.
  CHECK(late.missed == static_cast<std::uint64_t>(jump));
  CHECK(late.deadline_ns == first.deadline_ns + (jump + 1) * period);
  CHECK(late.deadline_ns > stalled_until);
  CHECK(late.deadline_ns - first.deadline_ns ==
        static_cast<std::int64_t>(late.missed + 1) * period);
  CHECK(late.latency_ns == 0);
  CHECK(late.tick_index == 1);

  // No burst: the following ticks are one period apart again.
  const TickInfo next = timer.wait_next();
  CHECK(next.missed == 0);
  CHECK(next.deadline_ns == late.deadline_ns + period);
  CHECK(timer.ticks() == 3);
  CHECK(timer.overruns() == 1);
  CHECK(timer.missed_total() == static_cast<std::uint64_t>(jump));
}

TEST_CASE("periodic timer counts a late wake-up that spans deadlines on the next tick",
          "[platform][timer]") {
  const std::int64_t period = 5 * kMs;
  ManualClock clock(0);
  PeriodicTimer timer(clock, period);
  timer.start(period);
  (void)timer.wait_next();
  clock.inject_next_wake_delay_ns(2 * period + kMs);  // woke 2.2 periods late
  const TickInfo late = timer.wait_next();
  CHECK(late.deadline_ns == 2 * period);
  CHECK(late.latency_ns == 2 * period + kMs);
  CHECK(late.missed == 0);
  const TickInfo after = timer.wait_next();
  CHECK(after.missed == 2);
  CHECK(after.deadline_ns == 5 * period);
  CHECK(after.latency_ns == 0);
  CHECK(timer.overruns() == 1);
  CHECK(timer.missed_total() == 2);
}

TEST_CASE("periodic timer runs a first deadline that already passed at once", "[platform][timer]") {
  ManualClock clock(100 * kMs);
  PeriodicTimer timer(clock, 10 * kMs);
  timer.start(95 * kMs);
  const TickInfo t = timer.wait_next();
  CHECK(t.deadline_ns == 95 * kMs);
  CHECK(t.latency_ns == 5 * kMs);
  CHECK(t.missed == 0);
  const TickInfo u = timer.wait_next();
  CHECK(u.deadline_ns == 105 * kMs);
}

TEST_CASE("periodic timer overrun counters follow a seeded random workload", "[platform][timer]") {
  const std::int64_t period = 8 * kMs;
  ManualClock clock(0);
  PeriodicTimer timer(clock, period);
  timer.start(period);
  std::uint64_t state = 0x1234'5678'9abc'def0ULL;
  auto next_random = [&state]() {
    state ^= state << 13U;
    state ^= state >> 7U;
    state ^= state << 17U;
    return state;
  };
  std::uint64_t expected_missed = 0;
  std::uint64_t expected_overruns = 0;
  std::int64_t previous_deadline = 0;
  for (int i = 0; i < 2000; ++i) {
    const TickInfo t = timer.wait_next();
    if (i > 0) {
      CHECK(t.deadline_ns - previous_deadline == static_cast<std::int64_t>(t.missed + 1) * period);
      CHECK(t.deadline_ns > t.wake_ns - period);
    }
    expected_missed += t.missed;
    expected_overruns += t.missed > 0 ? 1 : 0;
    previous_deadline = t.deadline_ns;
    // Work between 0 and 2.5 periods; most ticks fit.
    const auto work = static_cast<std::int64_t>(next_random() % 100U) < 90
                          ? static_cast<std::int64_t>(next_random() % 6'000'000U)
                          : static_cast<std::int64_t>(next_random() % 20'000'000U);
    clock.advance_ns(work);
  }
  CHECK(expected_overruns > 0);
  CHECK(timer.missed_total() == expected_missed);
  CHECK(timer.overruns() == expected_overruns);
  CHECK(timer.ticks() == 2000);
}

TEST_CASE("periodic timer replaces a non-positive period", "[platform][timer]") {
  ManualClock clock(0);
  PeriodicTimer timer(clock, 0);
  CHECK(timer.period_ns() > 0);
  const TickInfo t = timer.wait_next();  // not started: first deadline is now + period
  CHECK(t.deadline_ns == timer.period_ns());
}
