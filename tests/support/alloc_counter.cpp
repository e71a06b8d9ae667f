#include "alloc_counter.hpp"

#include <execinfo.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <new>

// Under a sanitizer the sanitizer owns malloc: the counter then only sees the calls --wrap
// redirects (statically linked callers) and the replaced operator new.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define CR10_ALLOC_INTERPOSE 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || \
    __has_feature(memory_sanitizer)
#define CR10_ALLOC_INTERPOSE 0
#endif
#endif
#ifndef CR10_ALLOC_INTERPOSE
#define CR10_ALLOC_INTERPOSE 1
#endif

extern "C" {
void* __real_malloc(std::size_t size);
void* __real_calloc(std::size_t n, std::size_t size);
void* __real_realloc(void* p, std::size_t size);
#if CR10_ALLOC_INTERPOSE
// glibc's own allocator entry points: the interposed functions below count, then forward here.
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
#endif
}

namespace {

thread_local std::size_t g_thread_count = 0;
thread_local int g_thread_depth = 0;

// Process-wide: relaxed is enough, the figures are read after the counted threads synchronized
// with the reader (join, or the acquire of whatever ended their work).
std::atomic<std::uint64_t> g_process_count{0};
std::atomic<int> g_process_depth{0};
// Threads counted apart, by name: the name (set before the scopes open), whether this thread is
// one of them (-1: not looked up yet), and their count.
char g_apart_name[16] = {};
std::atomic<bool> g_apart_set{false};
thread_local int g_thread_apart = -1;
std::atomic<std::uint64_t> g_apart_count{0};

bool thread_counted_apart() noexcept {
  if (!g_apart_set.load(std::memory_order_acquire)) {
    return false;
  }
  if (g_thread_apart < 0) {
    char name[16] = {};
    (void)::prctl(PR_GET_NAME, name, 0, 0, 0);  // this thread's name; no allocation
    g_thread_apart = std::strncmp(name, g_apart_name, sizeof name) == 0 ? 1 : 0;
  }
  return g_thread_apart == 1;
}

// CR10_ALLOC_TRACE: backtraces left to print (read when a scope opens, never in the allocator).
std::atomic<long> g_trace_left{0};
thread_local bool g_in_trace = false;

void trace() noexcept {
  if (g_in_trace || g_trace_left.fetch_sub(1, std::memory_order_relaxed) <= 0) {
    return;
  }
  g_in_trace = true;  // backtrace() itself may allocate the first time
  void* frames[32];
  const int n = ::backtrace(frames, 32);
  static const char kHead[] = "alloc_counter: counted allocation at\n";
  (void)!::write(2, kHead, sizeof kHead - 1);
  ::backtrace_symbols_fd(frames, n, 2);
  g_in_trace = false;
}

inline void note() noexcept {
  if (g_thread_depth > 0) {
    ++g_thread_count;
  }
  if (g_process_depth.load(std::memory_order_relaxed) > 0) {
    if (thread_counted_apart()) {
      g_apart_count.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    g_process_count.fetch_add(1, std::memory_order_relaxed);
    if (g_trace_left.load(std::memory_order_relaxed) > 0) {
      trace();
    }
  }
}

void arm_trace() noexcept {
  const char* env = std::getenv("CR10_ALLOC_TRACE");
  const long n = env != nullptr ? std::strtol(env, nullptr, 10) : 0;
  if (n > 0 && g_trace_left.load() <= 0) {
    void* frames[4];
    g_in_trace = true;
    (void)::backtrace(frames, 4);  // loads the unwinder now, outside any scope
    g_in_trace = false;
    g_trace_left.store(n);
  }
}

}  // namespace

#if CR10_ALLOC_INTERPOSE
extern "C" {
// The process's allocator: the executable's definitions take precedence over libc's for every
// caller, shared libraries included.
void* malloc(std::size_t size) noexcept {
  note();
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) noexcept {
  note();
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  note();
  return __libc_realloc(p, size);
}
void* memalign(std::size_t alignment, std::size_t size) noexcept {
  note();
  return __libc_memalign(alignment, size);
}
void* aligned_alloc(std::size_t alignment, std::size_t size) noexcept {
  note();
  return __libc_memalign(alignment, size);
}
int posix_memalign(void** out, std::size_t alignment, std::size_t size) noexcept {
  if (alignment < sizeof(void*) || (alignment & (alignment - 1)) != 0) {
    return EINVAL;
  }
  note();
  void* p = __libc_memalign(alignment, size);
  if (p == nullptr) {
    return ENOMEM;
  }
  *out = p;
  return 0;
}

// --wrap=malloc (tests/CMakeLists.txt) sends the statically linked callers here; __real_malloc is
// then the interposed malloc above, which counts once.
void* __wrap_malloc(std::size_t size) {
  return __real_malloc(size);
}
void* __wrap_calloc(std::size_t n, std::size_t size) {
  return __real_calloc(n, size);
}
void* __wrap_realloc(void* p, std::size_t size) {
  return __real_realloc(p, size);
}
}
inline void* raw_malloc(std::size_t size) noexcept {
  return __libc_malloc(size);
}
inline void* raw_aligned(std::size_t alignment, std::size_t size) noexcept {
  return __libc_memalign(alignment, size);
}
#else
extern "C" {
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
inline void* raw_malloc(std::size_t size) noexcept {
  return __real_malloc(size);
}
inline void* raw_aligned(std::size_t alignment, std::size_t size) noexcept {
  return std::aligned_alloc(alignment, ((size + alignment - 1) / alignment) * alignment);
}
#endif

namespace cr10::test {

AllocationScope::AllocationScope() noexcept : start_(g_thread_count) {
  arm_trace();
  ++g_thread_depth;
}
AllocationScope::~AllocationScope() {
  --g_thread_depth;
}
std::size_t AllocationScope::allocations() const noexcept {
  return g_thread_count - start_;
}
std::size_t thread_allocation_count() noexcept {
  return g_thread_count;
}

ProcessAllocationScope::ProcessAllocationScope() noexcept {
  arm_trace();
  start_ = g_process_count.load(std::memory_order_relaxed);
  g_process_depth.fetch_add(1, std::memory_order_seq_cst);
}
ProcessAllocationScope::~ProcessAllocationScope() {
  g_process_depth.fetch_sub(1, std::memory_order_seq_cst);
}
std::uint64_t ProcessAllocationScope::allocations() const noexcept {
  return g_process_count.load(std::memory_order_relaxed) - start_;
}
std::uint64_t process_allocation_count() noexcept {
  return g_process_count.load(std::memory_order_relaxed);
}
void count_apart_threads_named(const char* name) noexcept {
  if (name == nullptr) {
    g_apart_set.store(false, std::memory_order_release);
    return;
  }
  std::strncpy(g_apart_name, name, sizeof g_apart_name - 1);
  g_apart_set.store(true, std::memory_order_release);
}
std::uint64_t process_allocations_apart() noexcept {
  return g_apart_count.load(std::memory_order_relaxed);
}
bool counts_shared_library_allocations() noexcept {
  return CR10_ALLOC_INTERPOSE != 0;
}

}  // namespace cr10::test

// Replacement global allocation functions: count, then allocate with glibc's malloc.
namespace {
void* counted_alloc(std::size_t size) {
  note();
  if (size == 0) {
    size = 1;
  }
  void* p = raw_malloc(size);
  if (p == nullptr) {
    throw std::bad_alloc();
  }
  return p;
}
void* counted_aligned(std::size_t size, std::align_val_t al) {
  note();
  void* p = raw_aligned(static_cast<std::size_t>(al), size == 0 ? 1 : size);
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
