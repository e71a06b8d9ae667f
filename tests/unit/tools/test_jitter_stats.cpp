// Statistics of cr10-jitter on known samples: percentiles, histogram, the cyclictest output
// parser on captured text, and the --max-latency-us decision.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "jitter_stats.hpp"

using namespace cr10::jitter;

namespace {

// Captured from `cyclictest -m -q -p 80 -i 1000 -a 1 -t 1 -l 2000 -h 200` (rt-tests 2.4),
// shortened: the buckets in between are zero in this excerpt.
const char* kHistogramOutput =
    "# /dev/cpu_dma_latency set to 0us\n"
    "# Histogram\n"
    "000000 000000\n"
    "000014 000000\n"
    "000015 000003\n"
    "000016 000010\n"
    "000020 000900\n"
    "000040 000700\n"
    "000100 000300\n"
    "000187 000001\n"
    "000199 000000\n"
    "# Total: 000001914\n"
    "# Min Latencies: 00015\n"
    "# Avg Latencies: 00055\n"
    "# Max Latencies: 02351\n"
    "# Histogram Overflows: 00086\n"
    "# Histogram Overflow at cycle number:\n"
    "# Thread 0: 00023 00024 00028 00032 00035 00126 00187\n";

// Captured from `cyclictest -m -q -p 80 -i 1000 -a 1 -t 1 -l 1000` (no histogram).
const char* kSummaryOutput =
    "# /dev/cpu_dma_latency set to 0us\n"
    "T: 0 (30678) P:80 I:1000 C:   1000 Min:     19 Act:   37 Avg:   39 Max:    2176\n";

}  // namespace

TEST_CASE("nearest-rank percentiles of known samples", "[jitter]") {
  std::vector<std::int64_t> v(1000);
  for (std::size_t i = 0; i < v.size(); ++i) {
    v[i] = static_cast<std::int64_t>(i + 1);  // 1 .. 1000
  }
  std::mt19937_64 rng(11);
  std::shuffle(v.begin(), v.end(), rng);
  const SampleStats s = sample_stats(v);
  CHECK(s.count == 1000U);
  CHECK(s.min_ns == 1);
  CHECK(s.p50_ns == 500);   // ceil(0.5 * 1000) = 500th value
  CHECK(s.p99_ns == 990);   // 990th
  CHECK(s.p999_ns == 999);  // 999th
  CHECK(s.max_ns == 1000);
  CHECK(s.mean_ns == Approx(500.5));

  std::vector<std::int64_t> sorted{10, 20, 30};
  CHECK(percentile_sorted(sorted, 0.0) == 10);
  CHECK(percentile_sorted(sorted, 0.34) == 20);  // ceil(1.02) = 2nd
  CHECK(percentile_sorted(sorted, 1.0) == 30);
  CHECK(percentile_sorted(sorted, 7.0) == 30);  // clamped
  CHECK(percentile_sorted({}, 0.5) == 0);
  CHECK(sample_stats({}).count == 0U);
}

TEST_CASE("histogram percentiles agree with exact percentiles to one bucket", "[jitter]") {
  std::mt19937_64 rng(5);
  std::lognormal_distribution<double> d(3.5, 0.6);  // tens of us, a long tail, like a VM
  std::vector<std::int64_t> samples;
  Histogram h(2000, 1000);
  for (int i = 0; i < 20000; ++i) {
    const auto ns = static_cast<std::int64_t>(d(rng) * 1000.0);
    samples.push_back(ns);
    h.add(ns);
  }
  const SampleStats exact = sample_stats(samples);
  CHECK(h.total() == 20000U);
  for (const double q : {0.5, 0.9, 0.99, 0.999}) {
    std::vector<std::int64_t> sorted = samples;
    std::sort(sorted.begin(), sorted.end());
    const std::int64_t e = percentile_sorted(sorted, q);
    const std::int64_t b = histogram_percentile_ns(h, q);
    // The histogram gives the value truncated to whole us: e in [b, b + 1 us).
    CHECK(b <= e);
    CHECK(e < b + 1000);
  }
  CHECK(h.max_ns == exact.max_ns);
  CHECK(h.min_ns == exact.min_ns);
}

TEST_CASE("a percentile that falls in the overflow is the exact maximum", "[jitter]") {
  Histogram h(10, 1000);  // 0 .. 10 us
  for (int i = 0; i < 98; ++i) {
    h.add(2500);
  }
  h.add(50'000);
  h.add(70'123);
  CHECK(h.overflow == 2U);
  CHECK(histogram_percentile_ns(h, 0.5) == 2000);
  CHECK(histogram_percentile_ns(h, 0.99) == 70'123);
  const ComparedFigures f = compared_figures(h);
  CHECK(f.p50_ns == 2000);
  CHECK(f.max_ns == 70'000);  // truncated to whole us, as cyclictest prints it
  const std::string text = render_histogram(h, 20);
  CHECK(text.find(">= 10 us") != std::string::npos);
  CHECK(text.find("98.000%") != std::string::npos);
}

TEST_CASE("merging histograms adds counts and keeps the extremes", "[jitter]") {
  Histogram a(5, 1000);
  Histogram b(8, 1000);
  a.add(1200);
  a.add(3300);
  b.add(7100);
  b.add(400);
  b.add(90'000);
  REQUIRE(a.merge(b));
  CHECK(a.counts.size() == 8U);
  CHECK(a.total() == 5U);
  CHECK(a.min_ns == 400);
  CHECK(a.max_ns == 90'000);
  CHECK(a.counts[7] == 1U);
  Histogram c(5, 10);
  CHECK_FALSE(a.merge(c));
  Histogram empty(0, 1000);
  REQUIRE(empty.merge(a));
  CHECK(empty.min_ns == 400);
}

TEST_CASE("the cyclictest histogram output is parsed with its footer", "[jitter][cyclictest]") {
  const CyclictestResult r = parse_cyclictest_output(kHistogramOutput);
  REQUIRE(r.ok);
  REQUIRE(r.have_histogram);
  CHECK(r.histogram.counts.size() == 200U);
  CHECK(r.histogram.counts[15] == 3U);
  CHECK(r.histogram.counts[187] == 1U);
  CHECK(r.overflows == 86U);
  CHECK(r.count == 3U + 10U + 900U + 700U + 300U + 1U + 86U);
  CHECK(r.min_ns == 15'000);
  CHECK(r.avg_ns == 55'000);
  CHECK(r.max_ns == 2'351'000);
  // Nearest rank over 2000 samples: p50 is the 1000th (bucket 40), p99.9 lies in the overflow.
  CHECK(histogram_percentile_ns(r.histogram, 0.5) == 40'000);
  CHECK(histogram_percentile_ns(r.histogram, 0.9) == 100'000);
  CHECK(histogram_percentile_ns(r.histogram, 0.999) == 2'351'000);
}

TEST_CASE("the cyclictest summary line is parsed when there is no histogram",
          "[jitter][cyclictest]") {
  const CyclictestResult r = parse_cyclictest_output(kSummaryOutput);
  REQUIRE(r.ok);
  CHECK_FALSE(r.have_histogram);
  CHECK(r.count == 1000U);
  CHECK(r.min_ns == 19'000);
  CHECK(r.avg_ns == 39'000);
  CHECK(r.max_ns == 2'176'000);
  // -N prints nanoseconds.
  const CyclictestResult n = parse_cyclictest_output(
      "T: 0 ( 4242) P:80 I:1000 C:  5000 Min:   1900 Act: 3700 Avg: 3900 Max:  21760\n", true);
  REQUIRE(n.ok);
  CHECK(n.max_ns == 21'760);
}

TEST_CASE("the cyclictest parser rejects output it does not understand", "[jitter][cyclictest]") {
  CHECK_FALSE(parse_cyclictest_output("").ok);
  CHECK_FALSE(parse_cyclictest_output("Unable to change scheduling policy!\n").ok);
  CHECK_FALSE(
      parse_cyclictest_output("T: 0 ( 1) P:80 I:1000 C: 0 Min: 0 Act: 0 Avg: 0 Max: 0\n").ok);
  // An overflowing histogram without its max line cannot give an upper percentile.
  CHECK_FALSE(parse_cyclictest_output("000001 000010\n# Histogram Overflows: 00003\n").ok);
  // Windows line ends and stray text are tolerated.
  const CyclictestResult r = parse_cyclictest_output(
      "# Histogram\r\n000003 000007\r\nnoise here\r\n# Max Latencies: 00003\r\n");
  REQUIRE(r.ok);
  CHECK(r.count == 7U);
  CHECK(r.max_ns == 3000);
}

TEST_CASE("ratios and the --max-latency-us decision", "[jitter]") {
  CHECK(latency_ratio(120, 100) == Approx(1.2));
  CHECK(latency_ratio(5, 0) < 0.0);
  CHECK_FALSE(exceeds_max_latency(100'000, 100.0));  // equal passes
  CHECK(exceeds_max_latency(100'001, 100.0));
  CHECK_FALSE(exceeds_max_latency(1'000'000'000, 0.0));  // no limit given
  CHECK_FALSE(exceeds_max_latency(5, -3.0));
}
