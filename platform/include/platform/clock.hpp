#pragma once
// Clocks: the one place the program reads time. Everything else receives time as an argument.
#include <atomic>
#include <cstdint>

namespace cr10::platform {

//! clock_gettime(CLOCK_MONOTONIC) [ns]: the time of every deadline, stamp and timeout. Never
//! decreases. For code that reads the clock itself (I/O threads, simulators); the tick gets its
//! time from a Clock. noexcept, no allocation, no lock; one vDSO call on common platforms.
[[nodiscard]] std::int64_t monotonic_ns() noexcept;

//! clock_gettime(CLOCK_REALTIME) [ns since the Unix epoch]: wall time, only to stamp data for
//! others (it may jump); never for a deadline or an age. noexcept, no allocation, no lock.
[[nodiscard]] std::int64_t realtime_ns() noexcept;

//! A monotonic time source with an absolute sleep. Times are CLOCK_MONOTONIC nanoseconds.
//!
//! Real-time safety: both methods are noexcept, allocate nothing and take no lock.
class Clock {
 public:
  virtual ~Clock() = default;

  //! Current time [ns]. Never decreases.
  [[nodiscard]] virtual std::int64_t now_ns() const noexcept = 0;

  //! Blocks until now_ns() >= deadline_ns [ns, absolute]. Returns at once if it has passed.
  virtual void sleep_until_ns(std::int64_t deadline_ns) noexcept = 0;
};

//! The system's CLOCK_MONOTONIC; sleeps with clock_nanosleep(TIMER_ABSTIME), restarted on EINTR.
class MonotonicClock final : public Clock {
 public:
  //! monotonic_ns() [ns].
  [[nodiscard]] std::int64_t now_ns() const noexcept override;

  //! Absolute sleep to deadline_ns [ns]; a signal does not shorten it.
  void sleep_until_ns(std::int64_t deadline_ns) noexcept override;
};

//! A clock that moves only when told to: deterministic simulation and tests.
//!
//! sleep_until_ns() jumps the time to the deadline (never backwards), then adds the injected
//! wake-up delay, which models a late wake-up or an overrun. Time is stored atomically, so
//! another thread may read now_ns() while the owning thread advances it.
class ManualClock final : public Clock {
 public:
  //! Starts at start_ns [ns].
  explicit ManualClock(std::int64_t start_ns = 0) noexcept : now_ns_(start_ns) {}

  //! Current simulated time [ns].
  [[nodiscard]] std::int64_t now_ns() const noexcept override {
    return now_ns_.load(std::memory_order_acquire);
  }

  //! Jumps to max(now, deadline_ns), then adds the pending one-shot delay and the per-sleep
  //! delay [ns]. Counts the call in sleep_count().
  void sleep_until_ns(std::int64_t deadline_ns) noexcept override;

  //! Sets the time to t_ns [ns]. A value in the past is ignored (the clock is monotonic).
  void set_ns(std::int64_t t_ns) noexcept;

  //! Moves the time forward by dt_ns [ns]; negative values are ignored.
  void advance_ns(std::int64_t dt_ns) noexcept;

  //! Extra delay [ns, >= 0] added after every sleep (a constant wake-up latency).
  void set_wake_delay_ns(std::int64_t delay_ns) noexcept;

  //! Extra delay [ns, >= 0] added after the next sleep only (one late wake-up); accumulates.
  void inject_next_wake_delay_ns(std::int64_t delay_ns) noexcept;

  //! Number of sleep_until_ns() calls so far.
  [[nodiscard]] std::uint64_t sleep_count() const noexcept {
    return sleeps_.load(std::memory_order_relaxed);
  }

 private:
  std::atomic<std::int64_t> now_ns_;
  std::atomic<std::int64_t> wake_delay_ns_{0};
  std::atomic<std::int64_t> next_wake_delay_ns_{0};
  std::atomic<std::uint64_t> sleeps_{0};
};

}  // namespace cr10::platform
