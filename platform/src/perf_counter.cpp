#include "platform/perf_counter.hpp"

#include <cmath>

namespace cr10::platform {

double PerfStats::stddev_ns() const noexcept {
  return variance_ns2 > 0.0 ? std::sqrt(variance_ns2) : 0.0;
}

PerfCounter::PerfCounter(std::int64_t budget_ns) noexcept {
  stats_.budget_ns = budget_ns > 0 ? budget_ns : 0;
  published_.store(stats_);
}

void PerfCounter::add(std::int64_t sample_ns) noexcept {
  PerfStats& s = stats_;
  ++s.count;
  s.last_ns = sample_ns;
  if (s.count == 1) {
    s.min_ns = sample_ns;
    s.max_ns = sample_ns;
  } else {
    if (sample_ns < s.min_ns) {
      s.min_ns = sample_ns;
    }
    if (sample_ns > s.max_ns) {
      s.max_ns = sample_ns;
    }
  }
  if (s.budget_ns > 0 && sample_ns > s.budget_ns) {
    ++s.over_budget;
  }
  // Welford: numerically stable running mean and variance; count >= 1 here, so no division by 0.
  const auto x = static_cast<double>(sample_ns);
  const double delta = x - s.mean_ns;
  s.mean_ns += delta / static_cast<double>(s.count);
  m2_ += delta * (x - s.mean_ns);
  s.variance_ns2 = s.count > 1 ? m2_ / static_cast<double>(s.count - 1) : 0.0;
  published_.store(s);
}

void PerfCounter::reset() noexcept {
  const std::int64_t budget = stats_.budget_ns;
  stats_ = PerfStats{};
  stats_.budget_ns = budget;
  m2_ = 0.0;
  published_.store(stats_);
}

}  // namespace cr10::platform
