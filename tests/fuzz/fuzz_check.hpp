#pragma once
// The one assertion of the fuzz harnesses: a broken invariant prints where and what, then aborts,
// so libFuzzer records the input as a crash. Independent of NDEBUG (harnesses may be optimized).
// And the one reader of fixed-size values off a fuzz input.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#define CR10_FUZZ_CHECK(cond)                                                           \
  do {                                                                                  \
    if (!(cond)) {                                                                      \
      std::fprintf(stderr, "%s:%d: invariant failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                     \
    }                                                                                   \
  } while (false)

namespace cr10::fuzz {

//! Reads fixed-size values off the input; zeros once it runs out.
class Bytes {
 public:
  Bytes(const std::uint8_t* p, std::size_t n) : p_(p), n_(n) {}
  template <typename T>
  T take() {
    T v{};
    const std::size_t k = std::min(sizeof(T), n_);
    std::memcpy(&v, p_, k);
    p_ += k;
    n_ -= k;
    return v;
  }
  [[nodiscard]] std::size_t left() const { return n_; }
  [[nodiscard]] bool empty() const { return n_ == 0; }

 private:
  const std::uint8_t* p_;
  std::size_t n_;
};

}  // namespace cr10::fuzz
