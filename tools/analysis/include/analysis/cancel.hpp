#pragma once
// Cooperative cancellation of the long offline analyses (reading a run log, the metrics of a
// million-row run): the caller passes a predicate, the analysis asks it every few thousand
// samples and, when it answers true, stops early and says so in its result. A tool sets a flag
// from its SIGINT/SIGTERM handler and passes a predicate that reads it, so an interrupted
// analysis ends within a fraction of a second instead of running to the end.
#include <atomic>
#include <cstddef>
#include <functional>

namespace cr10::analysis {

//! True: stop the analysis now. Empty: never. Called on the analysis's own thread only, about
//! every 4096 samples (so it may be a std::function; it must not throw).
using CancelCheck = std::function<bool()>;

//! Samples between two calls of the cancel check in the analysis loops.
inline constexpr std::size_t kCancelCheckInterval = 4096;

//! True when the check exists and asks to stop.
[[nodiscard]] inline bool cancel_requested(const CancelCheck& cancel) {
  return cancel && cancel();
}

//! A check that reads `flag` (e.g. set by a signal handler; a lock-free std::atomic<bool> is
//! async-signal-safe). The flag must outlive the check.
[[nodiscard]] inline CancelCheck cancel_on(const std::atomic<bool>& flag) {
  return [&flag] { return flag.load(std::memory_order_relaxed); };
}

}  // namespace cr10::analysis
