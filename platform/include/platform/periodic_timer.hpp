#pragma once
// PeriodicTimer: a fixed-period sleeper on absolute deadlines with skip-on-overrun.
#include <cstdint>

#include "platform/clock.hpp"

namespace cr10::platform {

//! What one wake-up of the timer looked like.
struct TickInfo {
  std::int64_t deadline_ns = 0;  //!< the absolute deadline this tick was scheduled for [ns]
  std::int64_t wake_ns = 0;      //!< clock time right after the wake-up [ns]
  std::int64_t latency_ns = 0;   //!< wake_ns - deadline_ns [ns]; >= 0 on a monotonic clock
  std::uint64_t missed = 0;      //!< deadlines skipped between the previous tick and this one
  std::uint64_t tick_index = 0;  //!< 0 for the first tick, then +1 per tick (skips not counted)
};

//! Wakes the calling thread once per period on absolute deadlines (next += period).
//!
//! Overrun policy (skip and keep phase): when wait_next() is called after the next deadline
//! has already passed (the previous tick's work, or its wake-up, ran too long), every deadline
//! that is already in the past is counted as missed and the timer sleeps to the first deadline
//! still ahead. There is never a burst of catch-up ticks, and deadlines stay on the grid
//! first_deadline + k * period, so deadline_ns of consecutive ticks differ by exactly
//! (missed + 1) * period.
//!
//! Threads: one thread (the tick) calls start() and wait_next(); the counters are plain values
//! for that thread. Real-time safety: wait_next() blocks only in Clock::sleep_until_ns(), and
//! allocates, throws and locks nothing.
class PeriodicTimer {
 public:
  //! period_ns [ns] must be > 0; a non-positive period is replaced by 1 ms (see period_ns()).
  PeriodicTimer(Clock& clock, std::int64_t period_ns) noexcept;

  //! Sets the first deadline [ns, absolute] and resets the counters. The first tick runs at
  //! that deadline, or at once (late, with latency > 0) if it has already passed.
  void start(std::int64_t first_deadline_ns) noexcept;

  //! Sleeps to the next deadline and reports the wake-up. Starts at now + period if start()
  //! was not called.
  [[nodiscard]] TickInfo wait_next() noexcept;

  //! The period [ns].
  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }
  //! The deadline the next wait_next() aims at, before any skip [ns].
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept { return next_ns_; }
  //! Ticks delivered since start().
  [[nodiscard]] std::uint64_t ticks() const noexcept { return ticks_; }
  //! Ticks that had missed > 0.
  [[nodiscard]] std::uint64_t overruns() const noexcept { return overruns_; }
  //! Sum of missed over all ticks since start().
  [[nodiscard]] std::uint64_t missed_total() const noexcept { return missed_total_; }

 private:
  Clock& clock_;
  std::int64_t period_ns_;
  std::int64_t next_ns_ = 0;
  bool started_ = false;
  std::uint64_t ticks_ = 0;
  std::uint64_t overruns_ = 0;
  std::uint64_t missed_total_ = 0;
};

}  // namespace cr10::platform
