#include <catch2/catch.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "platform/perf_counter.hpp"

using cr10::platform::LatencyHistogram;
using cr10::platform::PerfCounter;
using cr10::platform::PerfStats;

namespace {
// xorshift64*: a tiny seeded generator for test inputs.
struct TestRng {
  std::uint64_t s;
  std::uint64_t next() {
    s ^= s >> 12U;
    s ^= s << 25U;
    s ^= s >> 27U;
    return s * 0x2545F4914F6CDD1DULL;
  }
  std::int64_t below(std::int64_t n) {
    return static_cast<std::int64_t>(next() % static_cast<std::uint64_t>(n));
  }
};
}  // namespace

TEST_CASE("perf counter statistics match a direct two-pass computation", "[platform][perf]") {
  const auto seed = GENERATE(as<std::uint64_t>{}, 1, 42, 0xdeadbeef);
  TestRng rng{seed};
  const std::int64_t budget = 900'000;
  PerfCounter counter(budget);
  std::vector<std::int64_t> samples;
  for (int i = 0; i < 5000; ++i) {
    // Large offset stresses the numerical stability of the running variance.
    const std::int64_t v =
        1'000'000'000 + rng.below(1'000'000) - 500'000 + (i % 7 == 0 ? 800'000 : 0);
    samples.push_back(v - 1'000'000'000 + 400'000);
    counter.add(samples.back());
  }
  double sum = 0.0;
  for (const auto v : samples) {
    sum += static_cast<double>(v);
  }
  const double mean = sum / static_cast<double>(samples.size());
  double ss = 0.0;
  for (const auto v : samples) {
    ss += (static_cast<double>(v) - mean) * (static_cast<double>(v) - mean);
  }
  const double variance = ss / static_cast<double>(samples.size() - 1);
  const auto over =
      std::count_if(samples.begin(), samples.end(), [&](std::int64_t v) { return v > budget; });

  const PerfStats s = counter.snapshot();
  CHECK(s.count == samples.size());
  CHECK(s.min_ns == *std::min_element(samples.begin(), samples.end()));
  CHECK(s.max_ns == *std::max_element(samples.begin(), samples.end()));
  CHECK(s.last_ns == samples.back());
  CHECK(s.mean_ns == Approx(mean).epsilon(1e-12));
  CHECK(s.variance_ns2 == Approx(variance).epsilon(1e-9));
  CHECK(s.stddev_ns() == Approx(std::sqrt(variance)).epsilon(1e-9));
  CHECK(s.over_budget == static_cast<std::uint64_t>(over));
  CHECK(s.budget_ns == budget);
}

TEST_CASE("perf counter starts empty, handles one sample and resets", "[platform][perf]") {
  PerfCounter counter(0);
  CHECK(counter.snapshot().count == 0);
  counter.add(-5);
  PerfStats s = counter.snapshot();
  CHECK(s.count == 1);
  CHECK(s.min_ns == -5);
  CHECK(s.max_ns == -5);
  CHECK(s.variance_ns2 == 0.0);
  CHECK(s.over_budget == 0);  // no budget
  counter.add(7);
  CHECK(counter.snapshot().variance_ns2 == Approx(72.0));
  counter.reset();
  s = counter.snapshot();
  CHECK(s.count == 0);
  CHECK(s.mean_ns == 0.0);
}

TEST_CASE("perf counter add does not allocate", "[platform][perf][alloc]") {
  PerfCounter counter(1000);
  LatencyHistogram<256> histogram(100);
  cr10::test::AllocationScope scope;
  for (int i = 0; i < 10000; ++i) {
    counter.add(i);
    histogram.add(i);
  }
  const auto stats = counter.snapshot();
  const auto summary = histogram.summary();
  CHECK(scope.allocations() == 0);
  CHECK(stats.count == 10000);
  CHECK(summary.count == 10000);
}

TEST_CASE("perf counter snapshots read from another thread are consistent",
          "[platform][perf][threads]") {
  PerfCounter counter(0);
  std::atomic<bool> done{false};
  std::uint64_t inconsistent = 0;
  std::uint64_t reads = 0;
  std::atomic<bool> reader_running{false};
  std::thread reader([&]() {
    reader_running.store(true, std::memory_order_release);
    while (!done.load(std::memory_order_acquire)) {
      const PerfStats s = counter.snapshot();
      ++reads;
      // Samples are 1, 2, 3, ... so a consistent snapshot has last == max == count, min == 1.
      if (s.count > 0 && (s.last_ns != static_cast<std::int64_t>(s.count) ||
                          s.max_ns != s.last_ns || s.min_ns != 1)) {
        ++inconsistent;
      }
    }
  });
  while (!reader_running.load(std::memory_order_acquire)) {
    std::this_thread::yield();
  }
  for (std::int64_t i = 1; i <= 300000; ++i) {
    counter.add(i);
  }
  done.store(true, std::memory_order_release);
  reader.join();
  CHECK(reads > 0);
  CHECK(inconsistent == 0);
}

TEST_CASE("latency histogram percentiles agree with sorted samples to one bucket",
          "[platform][perf][histogram]") {
  const auto seed = GENERATE(as<std::uint64_t>{}, 3, 77);
  TestRng rng{seed};
  constexpr std::int64_t kBucket = 1000;
  LatencyHistogram<500> h(kBucket);  // covers [0, 500 us)
  std::vector<std::int64_t> samples;
  for (int i = 0; i < 20000; ++i) {
    // Mostly 10-60 us, a tail up to 400 us, a few beyond the range.
    std::int64_t v = 10'000 + rng.below(50'000);
    if (i % 100 == 0) {
      v = 100'000 + rng.below(300'000);
    }
    if (i % 5000 == 1) {
      v = 2'000'000 + rng.below(1000);
    }
    samples.push_back(v);
    h.add(v);
  }
  std::sort(samples.begin(), samples.end());
  auto exact = [&](double q) {
    auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(samples.size())));
    rank = std::max<std::size_t>(rank, 1);
    return samples[rank - 1];
  };
  for (const double q : {0.5, 0.9, 0.99, 0.999}) {
    const std::int64_t got = h.percentile(q);
    const std::int64_t want = exact(q);
    CHECK(got >= want);
    CHECK(got - want < kBucket);
  }
  const auto s = h.summary();
  CHECK(s.count == samples.size());
  CHECK(s.overflow == 4);
  CHECK(s.max_ns == samples.back());
  CHECK(s.min_ns == samples.front());
  CHECK(h.percentile(1.0) == samples.back());
  CHECK(s.p50_ns <= s.p99_ns);
  CHECK(s.p99_ns <= s.p999_ns);
  CHECK(s.p999_ns <= s.max_ns);
}

TEST_CASE("latency histogram is empty-safe and clamps odd inputs", "[platform][perf][histogram]") {
  LatencyHistogram<10> h(0);  // width replaced by 1
  CHECK(h.bucket_ns() == 1);
  CHECK(h.percentile(0.5) == 0);
  h.add(-3);  // counted in bucket 0
  CHECK(h.bucket(0) == 1);
  CHECK(h.min_ns() == -3);
  CHECK(h.percentile(std::nan("")) == h.percentile(1.0));
  h.reset();
  CHECK(h.count() == 0);
}
