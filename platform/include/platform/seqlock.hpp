#pragma once
// Seqlock: a single-writer latest-value snapshot that readers copy without ever blocking it.
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <type_traits>

namespace cr10::platform {

//! Latest-value slot for a trivially copyable T: one writer thread, any number of readers.
//!
//! The writer is wait-free (a fixed number of atomic stores). Readers retry while a write is in
//! progress and never see a torn value.
//!
//! Why it is race-free (H.-J. Boehm, "Can seqlocks get along with programming language memory
//! models?", MSPC 2012): the payload lives in std::atomic words accessed with relaxed loads and
//! stores, so there is no data race in the C++ sense (ThreadSanitizer sees only atomics).
//! Ordering comes from the sequence counter:
//!  - writer: seq = odd (relaxed), release fence, payload stores (relaxed), seq = even (release).
//!    The fence keeps the payload stores after the odd seq; the release store keeps them before
//!    the even seq.
//!  - reader: s1 = seq (acquire), payload loads (relaxed), acquire fence, s2 = seq (relaxed).
//!    The acquire load keeps the payload loads after s1; the fence keeps them before s2. If any
//!    payload load saw a store of a later write, the fence synchronizes with the writer's release
//!    fence, so s2 sees at least that write's odd value and s1 != s2: the copy is discarded.
//!    If s1 == s2 and s1 is even, every word came from the same completed write.
//! Real-time safety: store(), try_load() and load() are noexcept and allocate nothing; load()
//! spins only while the writer is inside store() (a few dozen instructions).
template <typename T>
class Seqlock {
  static_assert(std::is_trivially_copyable_v<T>, "Seqlock<T> copies T bytewise");
  static_assert(std::atomic<std::uint64_t>::is_always_lock_free, "needs lock-free 64-bit atomics");

 public:
  static constexpr std::size_t kWords =
      (sizeof(T) + sizeof(std::uint64_t) - 1) / sizeof(std::uint64_t);

  //! Holds T{} (or `initial`) until the first store().
  explicit Seqlock(const T& initial = T{}) noexcept { write_words(initial); }

  Seqlock(const Seqlock&) = delete;
  Seqlock& operator=(const Seqlock&) = delete;

  //! Publishes `value`. Writer thread only (one writer at a time). Wait-free.
  void store(const T& value) noexcept {
    const std::uint64_t s = seq_.load(std::memory_order_relaxed);
    seq_.store(s + 1, std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    write_words(value);
    seq_.store(s + 2, std::memory_order_release);
  }

  //! One attempt to copy the latest value into `out`. Returns false (out unchanged) if a write
  //! was in progress or happened during the copy; the caller may retry. Any thread.
  [[nodiscard]] bool try_load(T& out) const noexcept {
    std::array<std::uint64_t, kWords> buf{};
    const std::uint64_t s1 = seq_.load(std::memory_order_acquire);
    if ((s1 & 1U) != 0U) {
      return false;
    }
    for (std::size_t i = 0; i < kWords; ++i) {
      buf[i] = words_[i].load(std::memory_order_relaxed);
    }
    std::atomic_thread_fence(std::memory_order_acquire);
    const std::uint64_t s2 = seq_.load(std::memory_order_relaxed);
    if (s1 != s2) {
      return false;
    }
    std::memcpy(static_cast<void*>(&out), buf.data(), sizeof(T));
    return true;
  }

  //! Copies the latest value, retrying until a consistent copy is obtained. Any thread.
  [[nodiscard]] T load() const noexcept {
    T out{};
    while (!try_load(out)) {
    }
    return out;
  }

  //! Number of store() calls so far (0: only the initial value). Any thread.
  [[nodiscard]] std::uint64_t version() const noexcept {
    return seq_.load(std::memory_order_acquire) / 2U;
  }

 private:
  void write_words(const T& value) noexcept {
    std::array<std::uint64_t, kWords> buf{};
    std::memcpy(buf.data(), &value, sizeof(T));
    for (std::size_t i = 0; i < kWords; ++i) {
      words_[i].store(buf[i], std::memory_order_relaxed);
    }
  }

  alignas(64) std::atomic<std::uint64_t> seq_{0};
  std::array<std::atomic<std::uint64_t>, kWords> words_{};
};

}  // namespace cr10::platform
