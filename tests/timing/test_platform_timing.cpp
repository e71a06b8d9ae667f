// Timing measurements of the platform layer on the machine at hand. Hidden: run by tag, e.g.
//   test_platform_timing "[.timing]"
// Nothing here is pass/fail on the numbers; results are printed for the report.
// (CATCH_CONFIG_ENABLE_BENCHMARKING comes from cr10_test() for every suite.)
#include <catch2/catch.hpp>

#include <cstdint>
#include <sstream>
#include <thread>

#include "platform/clock.hpp"
#include "platform/perf_counter.hpp"
#include "platform/periodic_timer.hpp"
#include "platform/realtime.hpp"
#include "platform/seqlock.hpp"
#include "platform/spsc_ring.hpp"

using namespace cr10::platform;

namespace {
double us(std::int64_t ns) {
  return static_cast<double>(ns) / 1000.0;
}
}  // namespace

TEST_CASE("wake-up latency of the periodic timer on the monotonic clock", "[.timing]") {
  constexpr std::int64_t kPeriodNs = 1'000'000;
  constexpr int kTicks = 3000;
  LatencyHistogram<2000> histogram(1000);  // 1 us buckets up to 2 ms
  PerfCounter counter(100'000);
  RealtimeReport report;
  std::thread worker([&]() {
    RealtimeRequest request;
    request.priority = 80;
    report = enter_realtime(request);
    MonotonicClock clock;
    PeriodicTimer timer(clock, kPeriodNs);
    timer.start(clock.now_ns() + kPeriodNs);
    for (int i = 0; i < kTicks; ++i) {
      const TickInfo t = timer.wait_next();
      histogram.add(t.latency_ns);
      counter.add(t.latency_ns);
    }
  });
  worker.join();
  const auto s = histogram.summary();
  const auto c = counter.snapshot();
  std::ostringstream out;
  out << "setup: " << report.summary() << "\n"
      << kernel_preemption_model() << "\n"
      << "period 1 ms, " << s.count << " ticks: latency min " << us(s.min_ns) << " us, mean "
      << c.mean_ns / 1000.0 << " us, p50 " << us(s.p50_ns) << " us, p99 " << us(s.p99_ns)
      << " us, p99.9 " << us(s.p999_ns) << " us, max " << us(s.max_ns)
      << " us, > 100 us: " << c.over_budget;
  WARN(out.str());
  CHECK(s.count == kTicks);
}

TEST_CASE("throughput of the SPSC ring and the seqlock", "[.timing]") {
  struct Record {
    double v[16];
  };
  static SpscRing<Record, 1024> ring;
  Seqlock<Record> slot;
  Record r{};
  Record out{};
  BENCHMARK("spsc push + pop (one thread)") {
    (void)ring.try_push(r);
    (void)ring.try_pop(out);
    return out.v[0];
  };
  BENCHMARK("seqlock store (128 bytes)") {
    r.v[0] += 1.0;
    slot.store(r);
    return r.v[0];
  };
  BENCHMARK("seqlock load (128 bytes)") {
    return slot.load().v[0];
  };
}
