#include "alloc_counter.hpp"

#include <cstdlib>
#include <new>

namespace {
thread_local std::size_t g_count = 0;
thread_local int g_depth = 0;

inline void note() noexcept {
  if (g_depth > 0) {
    ++g_count;
  }
}
}  // namespace

extern "C" {
void* __real_malloc(std::size_t size);
void* __real_calloc(std::size_t n, std::size_t size);
void* __real_realloc(void* p, std::size_t size);

void* __wrap_malloc(std::size_t size) {
  note();
  return __real_malloc(size);
}
void* __wrap_calloc(std::size_t n, std::size_t size) {
  note();
  return __real_calloc(n, size);
}
void* __wrap_realloc(void* p, std::size_t size) {
  note();
  return __real_realloc(p, size);
}
}

namespace cr10::test {

AllocationScope::AllocationScope() noexcept : start_(g_count) {
  ++g_depth;
}
AllocationScope::~AllocationScope() {
  --g_depth;
}
std::size_t AllocationScope::allocations() const noexcept {
  return g_count - start_;
}
std::size_t thread_allocation_count() noexcept {
  return g_count;
}

}  // namespace cr10::test

// Replacement global allocation functions: count, then allocate with malloc.
namespace {
void* counted_alloc(std::size_t size) {
  note();
  if (size == 0) {
    size = 1;
  }
  void* p = __real_malloc(size);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  return p;
}
void* counted_aligned(std::size_t size, std::align_val_t al) {
  note();
  const auto a = static_cast<std::size_t>(al);
  void* p = std::aligned_alloc(a, ((size + a - 1) / a) * a);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  return p;
}
}  // namespace

void* operator new(std::size_t size) {
  return counted_alloc(size);
}
void* operator new[](std::size_t size) {
  return counted_alloc(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted_alloc(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return counted_alloc(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t al) {
  return counted_aligned(size, al);
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return counted_aligned(size, al);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  std::free(p);
}
