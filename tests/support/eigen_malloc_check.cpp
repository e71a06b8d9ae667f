#include "eigen_malloc_check.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace cr10::test {
namespace {
std::atomic<unsigned long long> g_forbidden{0};
}  // namespace

void eigen_assert_failed(const char* condition, const char* file, int line) noexcept {
  if (std::strstr(condition, "heap allocation is forbidden") != nullptr) {
    // Report the first one where it happened; the count tells the rest.
    if (g_forbidden.fetch_add(1, std::memory_order_relaxed) == 0) {
      std::fprintf(stderr, "Eigen heap allocation while forbidden (%s:%d)\n", file, line);
    }
    return;
  }
  std::fprintf(stderr, "%s:%d: Eigen assertion failed: %s\n", file, line, condition);
  std::abort();
}

unsigned long long eigen_forbidden_allocations() noexcept {
  return g_forbidden.load(std::memory_order_relaxed);
}

}  // namespace cr10::test
