#pragma once
// Q16.16 fixed point (libfixmath's fix16_t format: value * 65536 in an int32) for the shapers of
// control_q16: the saturating scalar helpers of ShaperQ16, and the two types the path shaper's
// Q16 instantiation computes with.
//
//  - q16::Fix: a stored value (state, buffer sample, parameter, output), Q16.16 in an int32.
//    It has no arithmetic of its own: every operation widens it to Acc.
//  - q16::Acc: an intermediate, Q16 in an int64 (|raw| < 2^47: 31 integer bits, the same 2^-16
//    resolution), as a DSP accumulator is wider than its registers. Products and quotients are
//    rounded to nearest and use 64-bit integers only (no __int128, which 32-bit MCU compilers
//    lack).
//
// Saturation is never silent: storing an Acc outside Q16.16 into a Fix, an Acc operation
// outside int64, a division by zero or a root of a value out of its domain saturates and sets
// this thread's saturation flag (q16::clear_saturation(), q16::saturated()). A shaper clears it
// at the start of its step and gives a zero command and an overflow flag if it is set at the
// end. On an MCU the flag is a plain global; here it is thread_local so that shapers on
// different threads do not share it.
//
// Real-time safety: everything here is allocation-free, exception-free and uses no floating
// point, except from_double/to_double and Fix::from_double, which are for configuration and tests.
#include <compare>
#include <cstdint>

namespace cr10::control {

using q16_t = std::int32_t;  //!< libfixmath fix16_t: value * 65536

namespace q16 {
inline constexpr q16_t kOne = 65536;
//! Saturating conversion for configuration and tests: NaN -> fix16_overflow (INT32_MIN),
//! beyond +-32767.99998 -> INT32_MAX / INT32_MIN + 1. Not for the tick.
[[nodiscard]] q16_t from_double(double x) noexcept;
[[nodiscard]] constexpr double to_double(q16_t x) noexcept {
  return static_cast<double>(x) / 65536.0;
}
//! Saturating helpers (exposed for tests). `sat` is set when the result saturated.
[[nodiscard]] q16_t mul(q16_t a, q16_t b, bool& sat) noexcept;
[[nodiscard]] q16_t add(q16_t a, q16_t b, bool& sat) noexcept;
//! a/b in Q16 with rounding; b == 0 saturates (sat). Uses fix16_sdiv.
[[nodiscard]] q16_t div(q16_t a, q16_t b, bool& sat) noexcept;
//! num/den * 2^frac_bits for non-negative 64-bit num, den (same scale), rounded; saturates at
//! INT64 / (2^31 - 1 when frac_bits = 16 and the result is a q16_t). den == 0 saturates.
[[nodiscard]] std::uint64_t ratio(std::uint64_t num, std::uint64_t den, unsigned frac_bits,
                                  std::uint64_t max, bool& sat) noexcept;
//! floor(sqrt(x)) of a 64-bit integer.
[[nodiscard]] std::uint64_t isqrt(std::uint64_t x) noexcept;
//! floor(cbrt(x)) of a 64-bit integer.
[[nodiscard]] std::uint64_t icbrt(std::uint64_t x) noexcept;

//! This thread's saturation flag (see the file comment).
inline thread_local bool t_saturated = false;
inline void clear_saturation() noexcept {
  t_saturated = false;
}
[[nodiscard]] inline bool saturated() noexcept {
  return t_saturated;
}

class Acc;

//! A stored Q16.16 value. Raw range [-(2^31 - 1), 2^31 - 1]; INT32_MIN is libfixmath's overflow
//! marker and is never stored (a raw value from outside that is INT32_MIN is read as saturated).
class Fix {
 public:
  constexpr Fix() noexcept = default;
  //! Saturating narrowing of an intermediate (sets the saturation flag when out of range).
  constexpr Fix(Acc a) noexcept;  // NOLINT(google-explicit-constructor): every store is checked
  [[nodiscard]] static constexpr Fix from_raw(q16_t raw) noexcept {
    Fix f;
    f.raw_ = raw;
    return f;
  }
  //! For configuration and tests (floating point; not for the tick).
  [[nodiscard]] static Fix from_double(double x) noexcept { return from_raw(q16::from_double(x)); }
  [[nodiscard]] constexpr q16_t raw() const noexcept { return raw_; }
  [[nodiscard]] constexpr double to_double() const noexcept { return q16::to_double(raw_); }

 private:
  q16_t raw_ = 0;
};

//! An intermediate: Q16 in an int64.
class Acc {
 public:
  static constexpr std::int64_t kRawMax = (std::int64_t{1} << 47) - 1;  //!< saturation bound

  constexpr Acc() noexcept = default;
  constexpr Acc(Fix f) noexcept : raw_(f.raw()) {}  // NOLINT(google-explicit-constructor)
  //! An integer, exactly.
  constexpr Acc(int i) noexcept : raw_(static_cast<std::int64_t>(i) * 65536) {}  // NOLINT
  //! An integer, exactly; |i| >= 2^31 saturates (flag).
  constexpr Acc(long long i) noexcept  // NOLINT(google-explicit-constructor)
      : raw_(i >= (1LL << 31)    ? sat_flag(kRawMax)
             : i <= -(1LL << 31) ? sat_flag(-kRawMax)
                                 : static_cast<std::int64_t>(i) * 65536) {}
  [[nodiscard]] static constexpr Acc from_raw(std::int64_t raw) noexcept {
    Acc a;
    a.raw_ = raw;
    return a;
  }
  //! A compile-time constant, rounded to nearest (consteval: no floating point at run time).
  [[nodiscard]] static consteval Acc lit(double x) noexcept {
    return from_raw(static_cast<std::int64_t>(x * 65536.0 + (x >= 0.0 ? 0.5 : -0.5)));
  }
  [[nodiscard]] constexpr std::int64_t raw() const noexcept { return raw_; }
  [[nodiscard]] constexpr double to_double() const noexcept {
    return static_cast<double>(raw_) / 65536.0;
  }
  //! x clamped to +-kRawMax (flag when it was outside); |x| < 2^62 expected.
  [[nodiscard]] static constexpr std::int64_t sat_raw(std::int64_t x) noexcept {
    if (x > kRawMax) {
      return sat_flag(kRawMax);
    }
    if (x < -kRawMax) {
      return sat_flag(-kRawMax);
    }
    return x;
  }
  //! Sets the saturation flag and returns bound (never a constant expression, so not constexpr).
  [[nodiscard]] static std::int64_t sat_flag(std::int64_t bound) noexcept {
    t_saturated = true;
    return bound;
  }

 private:
  std::int64_t raw_ = 0;
};

// Namespace-scope operators (not hidden friends), so that argument-dependent lookup finds them
// for a Fix too, which converts to Acc. Operands are within +-kRawMax (2^47), so sums and
// a << 16 fit int64; products are split into 24-bit halves.
[[nodiscard]] constexpr Acc operator+(Acc a, Acc b) noexcept {
  return Acc::from_raw(Acc::sat_raw(a.raw() + b.raw()));
}
[[nodiscard]] constexpr Acc operator-(Acc a, Acc b) noexcept {
  return Acc::from_raw(Acc::sat_raw(a.raw() - b.raw()));
}
[[nodiscard]] constexpr Acc operator-(Acc a) noexcept {
  return Acc::from_raw(-a.raw());
}
//! a * b, rounded to nearest (halves away from zero).
[[nodiscard]] constexpr Acc operator*(Acc a, Acc b) noexcept {
  const bool neg = (a.raw() < 0) != (b.raw() < 0);
  const auto ua = static_cast<std::uint64_t>(a.raw() < 0 ? -a.raw() : a.raw());  // < 2^47
  const auto ub = static_cast<std::uint64_t>(b.raw() < 0 ? -b.raw() : b.raw());
  constexpr std::uint64_t kLow = (std::uint64_t{1} << 24) - 1;
  const std::uint64_t ah = ua >> 24;  // < 2^23
  const std::uint64_t al = ua & kLow;
  const std::uint64_t bh = ub >> 24;
  const std::uint64_t bl = ub & kLow;
  const std::uint64_t hh = ah * bh;  // weight 2^48; result weight 2^32 after >> 16
  if (hh >= (std::uint64_t{1} << 15)) {
    return Acc::from_raw(Acc::sat_flag(neg ? -Acc::kRawMax : Acc::kRawMax));
  }
  const std::uint64_t mid = ah * bl + al * bh;  // weight 2^24, < 2^48
  const std::uint64_t low = (al * bl + (std::uint64_t{1} << 15)) >> 16;
  const std::uint64_t r = (hh << 32) + (mid << 8) + low;  // < 2^47 + 2^56 + 2^32
  const auto sr = static_cast<std::int64_t>(r);
  return Acc::from_raw(Acc::sat_raw(neg ? -sr : sr));
}
//! a / b, rounded to nearest (halves away from zero); b == 0 saturates towards the sign of a
//! (flag).
[[nodiscard]] constexpr Acc operator/(Acc a, Acc b) noexcept {
  if (b.raw() == 0) {
    return Acc::from_raw(Acc::sat_flag(a.raw() >= 0 ? Acc::kRawMax : -Acc::kRawMax));
  }
  const bool neg = (a.raw() < 0) != (b.raw() < 0);
  const auto n = static_cast<std::uint64_t>(a.raw() < 0 ? -a.raw() : a.raw()) << 16u;  // < 2^63
  const auto d = static_cast<std::uint64_t>(b.raw() < 0 ? -b.raw() : b.raw());
  std::uint64_t q = n / d;
  if (2u * (n - q * d) >= d) {
    ++q;
  }
  if (q > static_cast<std::uint64_t>(Acc::kRawMax)) {
    return Acc::from_raw(Acc::sat_flag(neg ? -Acc::kRawMax : Acc::kRawMax));
  }
  const auto sq = static_cast<std::int64_t>(q);
  return Acc::from_raw(neg ? -sq : sq);
}
[[nodiscard]] constexpr bool operator==(Acc a, Acc b) noexcept {
  return a.raw() == b.raw();
}
[[nodiscard]] constexpr std::strong_ordering operator<=>(Acc a, Acc b) noexcept {
  return a.raw() <=> b.raw();
}
inline Acc& operator+=(Acc& a, Acc b) noexcept {
  return a = a + b;
}

constexpr Fix::Fix(Acc a) noexcept {
  constexpr std::int64_t kMax = 0x7FFFFFFF;
  const std::int64_t r = a.raw();
  if (r > kMax) {
    t_saturated = true;
    raw_ = static_cast<q16_t>(kMax);
  } else if (r < -kMax) {
    t_saturated = true;
    raw_ = static_cast<q16_t>(-kMax);
  } else {
    raw_ = static_cast<q16_t>(r);
  }
}

//! |a|.
[[nodiscard]] constexpr Acc abs(Acc a) noexcept {
  return a < Acc{} ? -a : a;
}
//! sqrt(a), floor to 2^-16; a < 0 gives 0 and the flag.
[[nodiscard]] Acc sqrt(Acc a) noexcept;
//! cbrt(a), floor to 2^-16 in magnitude, odd; |a| >= 2^31 saturates (flag).
[[nodiscard]] Acc cbrt(Acc a) noexcept;
//! sqrt(x^2 + y^2), floor to 2^-16, without intermediate overflow.
[[nodiscard]] Acc hypot(Acc x, Acc y) noexcept;
//! The turning angle in [0, pi] from the chord u to the chord w: atan2(|u x w|, u . w), the
//! products exact in 64 bits (the chords scaled below 2^30 first), by 31-step CORDIC with an
//! atan(2^-i) table at 2^-30 rad: error below 2^-16 rad plus the rounding of the result, against
//! 0.01 rad measured for libfixmath's fix16_atan2, which would be twice the curvature clamp's
//! floor over the path shaper's window.
[[nodiscard]] Acc turn_angle(Acc ux, Acc uy, Acc wx, Acc wy) noexcept;
//! floor(a) as an integer (a >= 0 expected).
[[nodiscard]] constexpr std::int64_t floor_int(Acc a) noexcept {
  return a.raw() >> 16;
}
//! round(a) to the nearest integer, halves away from zero.
[[nodiscard]] constexpr std::int64_t round_int(Acc a) noexcept {
  return a.raw() >= 0 ? (a.raw() + 32768) >> 16 : -((-a.raw() + 32768) >> 16);
}

}  // namespace q16
}  // namespace cr10::control
