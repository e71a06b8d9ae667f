#pragma once
// Heap-allocation counter for the no-allocation tests.
//
// Linking this library replaces the global operator new/delete family and interposes malloc,
// calloc, realloc, posix_memalign, aligned_alloc and memalign for the whole process (the
// executable's definitions forward to glibc's __libc_* entry points), so that allocations made
// inside shared libraries (libstdc++, glibc's own stdio, getaddrinfo, ...) are seen too. The
// link option --wrap=malloc of tests/CMakeLists.txt is kept as a pass-through. Under a sanitizer
// (which owns malloc) only the --wrap'ed callers and operator new are counted.
//
// Two kinds of scope:
//  - AllocationScope counts only the allocations of the thread that opened it (a logger thread
//    does not disturb a figure taken on the tick's thread);
//  - ProcessAllocationScope counts the allocations of every thread of the process (the tick, the
//    links' I/O threads, the logger) while it is open.
// Counting is an atomic increment (relaxed) and never allocates.
//
// Debugging: with the environment variable CR10_ALLOC_TRACE=N (N > 0) set when a scope opens,
// the first N counted allocations print a backtrace to stderr (resolve the "binary(+0xOFFSET)"
// frames with `addr2line -C -f -e binary 0xOFFSET`).
#include <cstddef>
#include <cstdint>

namespace cr10::test {

//! Opens a counting scope on this thread; allocations() reports what happened inside it.
class AllocationScope {
 public:
  AllocationScope() noexcept;
  ~AllocationScope();
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;

  //! Number of heap allocations (new, new[], malloc, calloc, realloc, aligned) on this thread so
  //! far.
  [[nodiscard]] std::size_t allocations() const noexcept;

 private:
  std::size_t start_;
};

//! Total allocations counted on this thread while any AllocationScope was open.
[[nodiscard]] std::size_t thread_allocation_count() noexcept;

//! Opens a counting scope for the whole process: allocations of every thread are counted until it
//! closes. Scopes may nest and overlap (from any threads); each reports its own span.
class ProcessAllocationScope {
 public:
  ProcessAllocationScope() noexcept;
  ~ProcessAllocationScope();
  ProcessAllocationScope(const ProcessAllocationScope&) = delete;
  ProcessAllocationScope& operator=(const ProcessAllocationScope&) = delete;

  //! Heap allocations by any thread since this scope opened.
  [[nodiscard]] std::uint64_t allocations() const noexcept;

 private:
  std::uint64_t start_;
};

//! Total allocations counted process-wide while any ProcessAllocationScope was open.
[[nodiscard]] std::uint64_t process_allocation_count() noexcept;

//! Counts the allocations of the threads named `name` (pthread_setname_np; at most 15
//! characters) apart: they are left out of ProcessAllocationScope and process_allocation_count()
//! and counted in process_allocations_apart() instead (e.g. a link's activation thread, a
//! lifecycle call that may allocate by contract). A thread's name is read at its first counted
//! allocation: it must be set before. nullptr: none. Call before a scope opens.
void count_apart_threads_named(const char* name) noexcept;
//! Allocations of the threads counted apart while any ProcessAllocationScope was open.
[[nodiscard]] std::uint64_t process_allocations_apart() noexcept;

//! True when malloc is interposed for the whole process (allocations inside shared libraries are
//! counted); false under a sanitizer, which owns malloc: then only statically linked callers
//! (--wrap) and operator new are seen.
[[nodiscard]] bool counts_shared_library_allocations() noexcept;

}  // namespace cr10::test
