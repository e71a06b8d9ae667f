#pragma once
// Fixed-size performance counters: running statistics and a latency histogram.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

#include "platform/seqlock.hpp"

namespace cr10::platform {

//! A consistent copy of a PerfCounter's statistics. All durations in ns.
struct PerfStats {
  std::uint64_t count = 0;        //!< samples added
  std::uint64_t over_budget = 0;  //!< samples strictly greater than budget_ns (if budget > 0)
  std::int64_t budget_ns = 0;     //!< the budget; 0 = none
  std::int64_t last_ns = 0;       //!< most recent sample
  std::int64_t min_ns = 0;        //!< smallest sample (0 when count == 0)
  std::int64_t max_ns = 0;        //!< largest sample (0 when count == 0)
  double mean_ns = 0.0;           //!< arithmetic mean
  double variance_ns2 = 0.0;      //!< sample variance, divisor count - 1 [ns^2]; 0 if count < 2

  //! Standard deviation [ns] (sqrt of variance_ns2).
  [[nodiscard]] double stddev_ns() const noexcept;
};

//! Running min / max / mean / variance (Welford) / over-budget count of a duration.
//!
//! Threads: add() and reset() from one thread (the tick); snapshot() from any thread, through a
//! Seqlock, so a reader never sees a half-updated set. Real-time safety: add() is O(1), noexcept,
//! allocation-free and lock-free.
class PerfCounter {
 public:
  //! budget_ns [ns]: samples above it are counted in over_budget; 0 disables the count.
  explicit PerfCounter(std::int64_t budget_ns = 0) noexcept;

  //! Adds one sample [ns]. Owning thread only.
  void add(std::int64_t sample_ns) noexcept;

  //! Forgets all samples (keeps the budget). Owning thread only.
  void reset() noexcept;

  //! A consistent copy of the statistics. Any thread; never blocks the owner.
  [[nodiscard]] PerfStats snapshot() const noexcept { return published_.load(); }

  //! The owner's own view, without the seqlock. Owning thread only.
  [[nodiscard]] const PerfStats& local() const noexcept { return stats_; }

 private:
  PerfStats stats_;
  double m2_ = 0.0;  // Welford's sum of squared deviations
  Seqlock<PerfStats> published_;
};

//! A consistent-enough view of a LatencyHistogram: the percentiles it was asked for.
struct LatencySummary {
  std::uint64_t count = 0;     //!< samples in the histogram
  std::uint64_t overflow = 0;  //!< samples at or above the top bucket's upper edge
  std::int64_t min_ns = 0;     //!< exact smallest sample (0 when empty)
  std::int64_t max_ns = 0;     //!< exact largest sample (0 when empty)
  std::int64_t p50_ns = 0;     //!< median, to one bucket width (upper bucket edge, <= max)
  std::int64_t p99_ns = 0;     //!< 99th percentile, same resolution
  std::int64_t p999_ns = 0;    //!< 99.9th percentile, same resolution
};

//! Histogram of N linear buckets of width bucket_ns [ns] covering [0, N * bucket_ns), an
//! overflow count above, and exact min / max. Negative samples count in bucket 0.
//!
//! Percentiles are read off the cumulative counts: the upper edge of the first bucket whose
//! cumulative count reaches ceil(q * count), capped at the exact max; so the error is below one
//! bucket width and never an underestimate within the covered range. A percentile that falls in
//! the overflow returns max_ns.
//!
//! Threads: add() and reset() from one thread; percentile()/summary()/bucket() from any thread.
//! Buckets are individual relaxed atomics, so a reader sees whole counts, possibly a few samples
//! behind the writer. Real-time safety: add() is O(1), noexcept, no allocation, no lock.
template <std::size_t N>
class LatencyHistogram {
  static_assert(N >= 1, "LatencyHistogram needs at least one bucket");

 public:
  //! bucket_ns [ns] is the width of one bucket; values <= 0 become 1.
  explicit LatencyHistogram(std::int64_t bucket_ns = 1000) noexcept
      : bucket_ns_(bucket_ns > 0 ? bucket_ns : 1) {}

  //! Number of buckets (without the overflow).
  [[nodiscard]] static constexpr std::size_t bucket_count() noexcept { return N; }
  //! Width of one bucket [ns].
  [[nodiscard]] std::int64_t bucket_ns() const noexcept { return bucket_ns_; }

  //! Adds one sample [ns]. Owning thread only.
  void add(std::int64_t sample_ns) noexcept {
    const std::int64_t v = sample_ns > 0 ? sample_ns : 0;
    const auto index = static_cast<std::uint64_t>(v / bucket_ns_);
    if (index < N) {
      bump(buckets_[static_cast<std::size_t>(index)]);
    } else {
      bump(overflow_);
    }
    const std::uint64_t n = count_.load(std::memory_order_relaxed);
    if (n == 0 || sample_ns < min_ns_.load(std::memory_order_relaxed)) {
      min_ns_.store(sample_ns, std::memory_order_relaxed);
    }
    if (n == 0 || sample_ns > max_ns_.load(std::memory_order_relaxed)) {
      max_ns_.store(sample_ns, std::memory_order_relaxed);
    }
    count_.store(n + 1, std::memory_order_release);
  }

  //! Clears all counts. Owning thread only.
  void reset() noexcept {
    for (auto& b : buckets_) {
      b.store(0, std::memory_order_relaxed);
    }
    overflow_.store(0, std::memory_order_relaxed);
    min_ns_.store(0, std::memory_order_relaxed);
    max_ns_.store(0, std::memory_order_relaxed);
    count_.store(0, std::memory_order_release);
  }

  //! Samples added. Any thread.
  [[nodiscard]] std::uint64_t count() const noexcept {
    return count_.load(std::memory_order_acquire);
  }
  //! Count of bucket i (i < N), i.e. samples in [i * bucket_ns, (i + 1) * bucket_ns). Any thread.
  [[nodiscard]] std::uint64_t bucket(std::size_t i) const noexcept {
    return i < N ? buckets_[i].load(std::memory_order_relaxed) : 0;
  }
  //! Samples >= N * bucket_ns. Any thread.
  [[nodiscard]] std::uint64_t overflow() const noexcept {
    return overflow_.load(std::memory_order_relaxed);
  }
  //! Exact largest sample [ns] (0 when empty). Any thread.
  [[nodiscard]] std::int64_t max_ns() const noexcept {
    return max_ns_.load(std::memory_order_relaxed);
  }
  //! Exact smallest sample [ns] (0 when empty). Any thread.
  [[nodiscard]] std::int64_t min_ns() const noexcept {
    return min_ns_.load(std::memory_order_relaxed);
  }

  //! The q-quantile [ns] for q in [0, 1] (q outside is clamped; NaN gives the max), see the class
  //! comment for the resolution. 0 when empty. Any thread; O(N).
  [[nodiscard]] std::int64_t percentile(double q) const noexcept {
    std::uint64_t total = overflow();
    for (const auto& b : buckets_) {
      total += b.load(std::memory_order_relaxed);
    }
    if (total == 0) {
      return 0;
    }
    if (!(q >= 0.0)) {
      q = q < 0.0 ? 0.0 : 1.0;
    }
    if (q > 1.0) {
      q = 1.0;
    }
    const double wanted = q * static_cast<double>(total);
    auto rank = static_cast<std::uint64_t>(wanted);
    if (static_cast<double>(rank) < wanted) {
      ++rank;
    }
    if (rank == 0) {
      rank = 1;
    }
    const std::int64_t top = max_ns();
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < N; ++i) {
      cumulative += buckets_[i].load(std::memory_order_relaxed);
      if (cumulative >= rank) {
        const std::int64_t edge = static_cast<std::int64_t>(i + 1) * bucket_ns_;
        return edge < top ? edge : top;
      }
    }
    return top;
  }

  //! Count, overflow, min, max and p50 / p99 / p99.9. Any thread.
  [[nodiscard]] LatencySummary summary() const noexcept {
    LatencySummary s;
    s.count = count();
    s.overflow = overflow();
    s.min_ns = min_ns();
    s.max_ns = max_ns();
    s.p50_ns = percentile(0.50);
    s.p99_ns = percentile(0.99);
    s.p999_ns = percentile(0.999);
    return s;
  }

 private:
  // Single writer: a relaxed load + store is enough and cheaper than fetch_add.
  static void bump(std::atomic<std::uint64_t>& a) noexcept {
    a.store(a.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }

  std::int64_t bucket_ns_;
  std::array<std::atomic<std::uint64_t>, N> buckets_{};
  std::atomic<std::uint64_t> overflow_{0};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> min_ns_{0};
  std::atomic<std::int64_t> max_ns_{0};
};

}  // namespace cr10::platform
