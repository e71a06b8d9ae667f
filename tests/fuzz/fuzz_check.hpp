#pragma once
// The one assertion of the fuzz harnesses: a broken invariant prints where and what, then aborts,
// so libFuzzer records the input as a crash. Independent of NDEBUG (harnesses may be optimized).
#include <cstdio>
#include <cstdlib>

#define CR10_FUZZ_CHECK(cond)                                                           \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)
