#include "platform/clock.hpp"

#include <cerrno>
#include <ctime>

namespace cr10::platform {

namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;

std::int64_t read_ns(clockid_t id) noexcept {
  timespec ts{};
  // Both clocks always exist on Linux; the call cannot fail with a valid pointer.
  ::clock_gettime(id, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
}

}  // namespace

std::int64_t monotonic_ns() noexcept {
  return read_ns(CLOCK_MONOTONIC);
}

std::int64_t realtime_ns() noexcept {
  return read_ns(CLOCK_REALTIME);
}

std::int64_t MonotonicClock::now_ns() const noexcept {
  return monotonic_ns();
}

void MonotonicClock::sleep_until_ns(std::int64_t deadline_ns) noexcept {
  if (deadline_ns < 0) {
    return;
  }
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(deadline_ns % kNsPerS);
  // With TIMER_ABSTIME a restart after a signal keeps the same deadline, so EINTR is harmless.
  // clock_nanosleep returns the error number instead of setting errno.
  int rc = 0;
  do {
    rc = ::clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  } while (rc == EINTR);
}

void ManualClock::sleep_until_ns(std::int64_t deadline_ns) noexcept {
  std::int64_t t = now_ns_.load(std::memory_order_relaxed);
  if (deadline_ns > t) {
    t = deadline_ns;
  }
  t += wake_delay_ns_.load(std::memory_order_relaxed);
  t += next_wake_delay_ns_.exchange(0, std::memory_order_relaxed);
  now_ns_.store(t, std::memory_order_release);
  sleeps_.fetch_add(1, std::memory_order_relaxed);
}

void ManualClock::set_ns(std::int64_t t_ns) noexcept {
  if (t_ns > now_ns_.load(std::memory_order_relaxed)) {
    now_ns_.store(t_ns, std::memory_order_release);
  }
}

void ManualClock::advance_ns(std::int64_t dt_ns) noexcept {
  if (dt_ns > 0) {
    now_ns_.store(now_ns_.load(std::memory_order_relaxed) + dt_ns, std::memory_order_release);
  }
}

void ManualClock::set_wake_delay_ns(std::int64_t delay_ns) noexcept {
  wake_delay_ns_.store(delay_ns > 0 ? delay_ns : 0, std::memory_order_relaxed);
}

void ManualClock::inject_next_wake_delay_ns(std::int64_t delay_ns) noexcept {
  if (delay_ns > 0) {
    next_wake_delay_ns_.fetch_add(delay_ns, std::memory_order_relaxed);
  }
}

}  // namespace cr10::platform
