#pragma once
// Heap-allocation counter for the no-allocation tests.
//
// Linking this library replaces the global operator new/delete family and wraps malloc, calloc and
// realloc (link option --wrap, see tests/CMakeLists.txt) so that every heap allocation made while a
// counting scope is open is counted. Counting is per thread: only allocations of the thread that
// opened the scope are counted, so a logger thread does not disturb the tick's figure.
#include <cstddef>

namespace cr10::test {

//! Opens a counting scope on this thread; allocations() reports what happened inside it.
class AllocationScope {
 public:
  AllocationScope() noexcept;
  ~AllocationScope();
  AllocationScope(const AllocationScope&) = delete;
  AllocationScope& operator=(const AllocationScope&) = delete;

  //! Number of heap allocations (new, new[], malloc, calloc, realloc) on this thread so far.
  [[nodiscard]] std::size_t allocations() const noexcept;

 private:
  std::size_t start_;
};

//! Total allocations counted on this thread while any scope was open.
[[nodiscard]] std::size_t thread_allocation_count() noexcept;

}  // namespace cr10::test
