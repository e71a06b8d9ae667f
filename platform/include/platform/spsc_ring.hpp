#pragma once
// SpscRing: a bounded lock-free single-producer / single-consumer queue.
#include <array>
#include <atomic>
#include <cstddef>
#include <type_traits>

namespace cr10::platform {

//! Size of a cache line, for padding indices shared between two cores [bytes].
inline constexpr std::size_t kCacheLineBytes = 64;

//! Bounded FIFO of N elements (N a power of two) between exactly one producer thread and one
//! consumer thread. Storage is inline (std::array); nothing is allocated after construction.
//!
//! Memory ordering: head_ (next slot to write) is written only by the producer, tail_ (next slot
//! to read) only by the consumer; both only grow (wrap-around is harmless on unsigned indices).
//!  - try_push writes the slot, then publishes it with head_.store(release); try_pop reads head_
//!    with acquire, so the slot's contents happen-before the consumer's copy.
//!  - try_pop copies the slot, then frees it with tail_.store(release); try_push reads tail_
//!    with acquire, so the producer never overwrites a slot that is still being read.
//! Each side also keeps a cached copy of the other's index to avoid touching the other core's
//! cache line on every call. Indices sit on separate cache lines (no false sharing).
//! Real-time safety: both operations are wait-free, noexcept and allocate nothing (as long as
//! T's copy assignment does not).
template <typename T, std::size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "SpscRing capacity must be a power of two >= 2");
  static_assert(std::is_default_constructible_v<T>, "SpscRing<T> needs a default-constructible T");
  static_assert(std::is_nothrow_copy_assignable_v<T>, "SpscRing<T> needs a noexcept copy");

 public:
  SpscRing() = default;
  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  //! Number of elements the ring can hold.
  [[nodiscard]] static constexpr std::size_t capacity() noexcept { return N; }

  //! Appends a copy of `value`. Producer thread only. Returns false if the ring is full (the
  //! value is not stored; the caller counts the drop).
  [[nodiscard]] bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - cached_tail_ >= N) {
      cached_tail_ = tail_.load(std::memory_order_acquire);
      if (head - cached_tail_ >= N) {
        return false;
      }
    }
    slots_[head & kMask] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  //! Moves the oldest element into `out`. Consumer thread only. Returns false if empty.
  [[nodiscard]] bool try_pop(T& out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == cached_head_) {
      cached_head_ = head_.load(std::memory_order_acquire);
      if (tail == cached_head_) {
        return false;
      }
    }
    out = slots_[tail & kMask];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  //! Number of elements queued; exact when neither side is running, approximate otherwise.
  //! Any thread.
  [[nodiscard]] std::size_t size_approx() const noexcept {
    const std::size_t tail = tail_.load(std::memory_order_acquire);
    const std::size_t head = head_.load(std::memory_order_acquire);
    return head >= tail ? head - tail : 0;
  }

  //! True if size_approx() == 0.
  [[nodiscard]] bool empty_approx() const noexcept { return size_approx() == 0; }

 private:
  static constexpr std::size_t kMask = N - 1;

  alignas(kCacheLineBytes) std::atomic<std::size_t> head_{0};  // producer writes
  std::size_t cached_tail_ = 0;                                // producer's view of tail_
  alignas(kCacheLineBytes) std::atomic<std::size_t> tail_{0};  // consumer writes
  std::size_t cached_head_ = 0;                                // consumer's view of head_
  alignas(kCacheLineBytes) std::array<T, N> slots_{};
};

}  // namespace cr10::platform
