#include "platform/periodic_timer.hpp"

namespace cr10::platform {

namespace {
constexpr std::int64_t kFallbackPeriodNs = 1'000'000;
}  // namespace

PeriodicTimer::PeriodicTimer(Clock& clock, std::int64_t period_ns) noexcept
    : clock_(clock), period_ns_(period_ns > 0 ? period_ns : kFallbackPeriodNs) {}

void PeriodicTimer::start(std::int64_t first_deadline_ns) noexcept {
  next_ns_ = first_deadline_ns;
  started_ = true;
  ticks_ = 0;
  overruns_ = 0;
  missed_total_ = 0;
}

TickInfo PeriodicTimer::wait_next() noexcept {
  if (!started_) {
    start(clock_.now_ns() + period_ns_);
  }
  std::uint64_t missed = 0;
  if (ticks_ > 0) {
    // Skip every deadline already behind us; the first tick is exempt (it runs late instead).
    const std::int64_t now = clock_.now_ns();
    if (now > next_ns_) {
      const std::int64_t behind = (now - next_ns_) / period_ns_ + 1;
      missed = static_cast<std::uint64_t>(behind);
      next_ns_ += behind * period_ns_;
    }
  }
  clock_.sleep_until_ns(next_ns_);
  TickInfo info;
  info.wake_ns = clock_.now_ns();
  info.deadline_ns = next_ns_;
  info.latency_ns = info.wake_ns - next_ns_;
  info.missed = missed;
  info.tick_index = ticks_;

  ++ticks_;
  if (missed > 0) {
    ++overruns_;
    missed_total_ += missed;
  }
  next_ns_ += period_ns_;
  return info;
}

}  // namespace cr10::platform
