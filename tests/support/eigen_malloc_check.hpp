#pragma once
// Eigen's runtime no-malloc check, made countable. Force-included (-include) into every
// translation unit of the no-allocation test build, ahead of Eigen, together with
// EIGEN_RUNTIME_NO_MALLOC and without NDEBUG (tests/functional/CMakeLists.txt).
//
// With Eigen::internal::set_is_malloc_allowed(false), an Eigen heap allocation fails the
// eigen_assert in Eigen/src/Core/util/Memory.h (check_that_malloc_is_allowed). This eigen_assert
// counts that failure, so the test can report it as a number; any other failed Eigen assertion
// prints its condition and aborts, like assert().

namespace cr10::test {

//! Called by eigen_assert when `condition` is false. Counts forbidden heap allocations; aborts on
//! every other assertion. Thread-safe.
void eigen_assert_failed(const char* condition, const char* file, int line) noexcept;

//! Eigen heap allocations attempted while they were forbidden, since the start of the program.
[[nodiscard]] unsigned long long eigen_forbidden_allocations() noexcept;

}  // namespace cr10::test

#define eigen_assert(x)                                          \
  do {                                                           \
    if (!static_cast<bool>(x)) {                                 \
      ::cr10::test::eigen_assert_failed(#x, __FILE__, __LINE__); \
    }                                                            \
  } while (false)
