#pragma once
// Statistics of cr10-jitter: wake-up latency percentiles, a microsecond histogram shared with
// cyclictest's output format, the cyclictest output parser and the pass/fail decision.
//
// Namespace cr10::jitter, apart from the analysis library's (cr10-jitter links both).
// Not real-time code: everything here runs after a measurement and may allocate.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace cr10::jitter {

//! Exact distribution figures of a set of latency samples. All values in ns.
struct SampleStats {
  std::uint64_t count = 0;   //!< samples
  std::int64_t min_ns = 0;   //!< smallest sample (0 when empty)
  std::int64_t p50_ns = 0;   //!< median (nearest rank)
  std::int64_t p99_ns = 0;   //!< 99th percentile (nearest rank)
  std::int64_t p999_ns = 0;  //!< 99.9th percentile (nearest rank)
  std::int64_t max_ns = 0;   //!< largest sample
  double mean_ns = 0.0;      //!< arithmetic mean
};

//! Nearest-rank q-quantile of ascending `sorted` samples: the smallest sample such that at least
//! ceil(q * n) samples are <= it (q clamped to [0, 1]; q = 0 gives the minimum). 0 when empty.
[[nodiscard]] std::int64_t percentile_sorted(const std::vector<std::int64_t>& sorted, double q);

//! Count, min, p50, p99, p99.9, max and mean of `samples_ns` (taken by value and sorted).
[[nodiscard]] SampleStats sample_stats(std::vector<std::int64_t> samples_ns);

//! Linear histogram of bucket_ns-wide buckets [i * bucket_ns, (i + 1) * bucket_ns), an overflow
//! count above the last bucket, and the exact extremes. With bucket_ns = 1000 a bucket index is
//! the latency truncated to whole microseconds, which is how cyclictest bins its histogram, so
//! both tools' percentiles can be read off the same kind of histogram.
struct Histogram {
  std::int64_t bucket_ns = 1000;      //!< bucket width [ns], > 0
  std::vector<std::uint64_t> counts;  //!< samples per bucket
  std::uint64_t overflow = 0;         //!< samples >= counts.size() * bucket_ns
  std::int64_t min_ns = 0;            //!< exact smallest sample [ns] (0 when empty)
  std::int64_t max_ns = 0;            //!< exact largest sample [ns] (0 when empty)
  std::uint64_t added = 0;            //!< samples added with add() (for min/max bookkeeping)

  //! An empty histogram of `buckets` buckets of bucket_ns [ns] (values <= 0 become 1).
  Histogram(std::size_t buckets = 0, std::int64_t bucket_width_ns = 1000);

  //! Adds one sample [ns]; negative samples count in bucket 0.
  void add(std::int64_t sample_ns);
  //! Samples in buckets plus the overflow.
  [[nodiscard]] std::uint64_t total() const;
  //! Adds all counts of `other` (same bucket width; extra buckets are appended) and merges the
  //! extremes. Returns false (nothing changed) if the bucket widths differ.
  bool merge(const Histogram& other);
};

//! Nearest-rank q-quantile read off a histogram [ns]: the lower edge of the first bucket whose
//! cumulative count reaches ceil(q * total), i.e. the value truncated to the bucket width, as
//! cyclictest reports it; a rank inside the overflow gives max_ns (an upper bound). 0 when empty.
[[nodiscard]] std::int64_t histogram_percentile_ns(const Histogram& h, double q);

//! A text rendering: one row per 1-2-5 decade range in microseconds with the count, the share
//! and a bar of '#' proportional to the share (at least one '#' for a non-empty row).
[[nodiscard]] std::string render_histogram(const Histogram& h, int bar_width = 40);

//! What cyclictest printed, parsed. Latencies as cyclictest reports them, converted to ns.
struct CyclictestResult {
  bool ok = false;               //!< a histogram or a summary line was found
  std::string error;             //!< why not, when !ok
  bool have_histogram = false;   //!< the -h histogram was parsed
  Histogram histogram{0, 1000};  //!< first thread's histogram (1 us buckets), when parsed
  std::uint64_t count = 0;       //!< cycles (histogram total incl. overflows, or C: of T: line)
  std::int64_t min_ns = 0;       //!< minimum latency
  std::int64_t avg_ns = 0;       //!< average latency (whole us, as printed)
  std::int64_t max_ns = 0;       //!< maximum latency
  std::uint64_t overflows = 0;   //!< samples above the histogram range
};

//! Parses the standard output of `cyclictest -q` for one thread, with or without `-h US`
//! (histogram lines "000123 000045", then "# Total:", "# Min Latencies:", "# Avg Latencies:",
//! "# Max Latencies:", "# Histogram Overflows:"), and the summary line
//! "T: 0 ( 1234) P:80 I:1000 C:   1000 Min:     19 Act:   37 Avg:   39 Max:    2176".
//! Values are microseconds unless `nanoseconds` (cyclictest -N). Unknown lines are ignored;
//! several threads are not supported (the first column / first T: line is used).
[[nodiscard]] CyclictestResult parse_cyclictest_output(std::string_view text,
                                                       bool nanoseconds = false);

//! The figures of one latency measurement as compared: from a 1 us histogram, so that ours and
//! cyclictest's use the same quantization and the same percentile rule. All in ns.
struct ComparedFigures {
  std::int64_t p50_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t p999_ns = 0;
  std::int64_t max_ns = 0;
};

//! p50 / p99 / p99.9 from histogram_percentile_ns, and the max of `h` truncated to its bucket
//! width (whole us for 1 us buckets, as cyclictest prints it).
[[nodiscard]] ComparedFigures compared_figures(const Histogram& h);

//! ours / theirs, or a negative value when theirs <= 0 (no meaningful ratio).
[[nodiscard]] double latency_ratio(std::int64_t ours_ns, std::int64_t theirs_ns);

//! The pass/fail of --max-latency-us: true when max_ns exceeds limit_us (strictly); a limit
//! <= 0 or non-finite disables the check (false).
[[nodiscard]] bool exceeds_max_latency(std::int64_t max_ns, double limit_us);

}  // namespace cr10::jitter
