#include "control/q16.hpp"

#include <fix16.h>

#include <cmath>
#include <limits>

namespace cr10::control {
namespace q16 {

namespace {
constexpr std::int64_t kQ16Max = std::numeric_limits<q16_t>::max();
constexpr std::int64_t kQ16Min = -kQ16Max;  // INT32_MIN is libfixmath's overflow marker

[[nodiscard]] q16_t sat32(std::int64_t x, bool& sat) noexcept {
  if (x > kQ16Max) {
    sat = true;
    return static_cast<q16_t>(kQ16Max);
  }
  if (x < kQ16Min) {
    sat = true;
    return static_cast<q16_t>(kQ16Min);
  }
  return static_cast<q16_t>(x);
}

[[nodiscard]] unsigned bit_length(std::uint64_t x) noexcept {
  unsigned n = 0;
  while (x != 0u) {
    x >>= 1u;
    ++n;
  }
  return n;
}
}  // namespace

q16_t from_double(double x) noexcept {
  if (std::isnan(x)) {
    return fix16_overflow;
  }
  if (x >= 32767.99998) {
    return static_cast<q16_t>(kQ16Max);
  }
  if (x <= -32767.99998) {
    return static_cast<q16_t>(kQ16Min);
  }
  return fix16_from_dbl(x);
}

q16_t mul(q16_t a, q16_t b, bool& sat) noexcept {
  const fix16_t r = fix16_smul(a, b);  // saturates at fix16_maximum / fix16_minimum
  if (r == fix16_maximum || r == fix16_minimum) {
    sat = true;
    return r == fix16_maximum ? r : static_cast<q16_t>(kQ16Min);
  }
  return r;
}

q16_t add(q16_t a, q16_t b, bool& sat) noexcept {
  return sat32(static_cast<std::int64_t>(a) + b, sat);
}

q16_t div(q16_t a, q16_t b, bool& sat) noexcept {
  if (b == 0) {
    sat = true;
    return static_cast<q16_t>(a >= 0 ? kQ16Max : kQ16Min);
  }
  const fix16_t r = fix16_sdiv(a, b);
  if (r == fix16_maximum || r == fix16_minimum) {
    sat = true;
    return r == fix16_maximum ? r : static_cast<q16_t>(kQ16Min);
  }
  return r;
}

std::uint64_t ratio(std::uint64_t num, std::uint64_t den, unsigned frac_bits, std::uint64_t max,
                    bool& sat) noexcept {
  if (den == 0u) {
    sat = true;
    return max;
  }
  // Keep den below 2^(63 - frac_bits) so that remainder << frac_bits cannot overflow; the shift
  // drops only bits far below the result's resolution.
  const unsigned room = 63u - frac_bits;
  const unsigned len = bit_length(den);
  if (len > room) {
    num >>= len - room;
    den >>= len - room;
  }
  const std::uint64_t q = num / den;
  if (q > (max >> frac_bits)) {
    sat = true;
    return max;
  }
  const std::uint64_t r = num - q * den;
  const std::uint64_t frac = ((r << frac_bits) + den / 2u) / den;
  const std::uint64_t out = (q << frac_bits) + frac;
  if (out > max) {
    sat = true;
    return max;
  }
  return out;
}

std::uint64_t isqrt(std::uint64_t x) noexcept {
  std::uint64_t res = 0;
  std::uint64_t bit = std::uint64_t{1} << 62u;
  while (bit > x) {
    bit >>= 2u;
  }
  while (bit != 0u) {
    if (x >= res + bit) {
      x -= res + bit;
      res = (res >> 1u) + bit;
    } else {
      res >>= 1u;
    }
    bit >>= 2u;
  }
  return res;
}

std::uint64_t icbrt(std::uint64_t x) noexcept {
  std::uint64_t y = 0;
  for (int s = 63; s >= 0; s -= 3) {
    y <<= 1u;
    const std::uint64_t b = 3u * y * (y + 1u) + 1u;
    if ((x >> static_cast<unsigned>(s)) >= b) {
      x -= b << static_cast<unsigned>(s);
      ++y;
    }
  }
  return y;
}

namespace {
//! atan(2^-i) at 2^-30 rad, i = 0..30 (rounded; the mathematical constants).
constexpr std::int64_t kAtanQ30[31] = {
    843314857, 497837829, 263043837, 133525159, 67021687, 33543516, 16775851, 8388437,
    4194283,   2097149,   1048576,   524288,    262144,   131072,   65536,    32768,
    16384,     8192,      4096,      2048,      1024,     512,      256,      128,
    64,        32,        16,        8,         4,        2,        1};
//! pi/2 at 2^-30 rad.
constexpr std::int64_t kHalfPiQ30 = 1686629713;

//! Number of significant bits of x.
unsigned bits_of(std::uint64_t x) noexcept {
  unsigned n = 0;
  while (x != 0u) {
    x >>= 1u;
    ++n;
  }
  return n;
}

//! atan2(y, x) at 2^-30 rad for y >= 0, any x, both at the same (any) scale, |.| < 2^62.
std::int64_t cordic_atan2_q30(std::int64_t y, std::int64_t x) noexcept {
  if (y == 0 && x == 0) {
    return 0;
  }
  // Scale both to at most 2^40 so that the iteration (gain 1.65) stays far inside int64, and
  // at least 2^38 for resolution. Shifting both alike keeps the angle.
  const auto ax = static_cast<std::uint64_t>(x < 0 ? -x : x);
  const unsigned n =
      bits_of(static_cast<std::uint64_t>(y) > ax ? static_cast<std::uint64_t>(y) : ax);
  std::int64_t yy = y;
  std::int64_t xx = x;
  if (n > 40u) {
    yy >>= (n - 40u);
    xx >>= (n - 40u);
  } else if (n < 38u) {
    yy *= std::int64_t{1} << (38u - n);
    xx *= std::int64_t{1} << (38u - n);
  }
  std::int64_t z = 0;
  if (xx < 0) {
    // Rotate by -pi/2 into the right half plane: (x, y) -> (y, -x).
    const std::int64_t t = xx;
    xx = yy;
    yy = -t;
    z = kHalfPiQ30;
  }
  for (int i = 0; i < 31; ++i) {
    const std::int64_t dx = yy >> i;
    const std::int64_t dy = xx >> i;
    if (yy > 0) {
      xx += dx;
      yy -= dy;
      z += kAtanQ30[i];
    } else if (yy < 0) {
      xx -= dx;
      yy += dy;
      z -= kAtanQ30[i];
    } else {
      break;
    }
  }
  return z;
}

//! z at 2^-30 to Acc (2^-16), rounded.
Acc from_q30(std::int64_t z) noexcept {
  return Acc::from_raw(z >= 0 ? (z + (1 << 13)) >> 14 : -((-z + (1 << 13)) >> 14));
}

std::uint64_t magnitude(Acc a) noexcept {
  return static_cast<std::uint64_t>(a.raw() < 0 ? -a.raw() : a.raw());
}
}  // namespace

Acc sqrt(Acc a) noexcept {
  if (a.raw() < 0) {
    t_saturated = true;
    return Acc{};
  }
  // sqrt(r / 2^16) * 2^16 = sqrt(r * 2^16); r < 2^47, so r * 2^16 < 2^63.
  return Acc::from_raw(
      static_cast<std::int64_t>(isqrt(static_cast<std::uint64_t>(a.raw()) << 16u)));
}

Acc cbrt(Acc a) noexcept {
  const std::int64_t r = a.raw();
  const std::uint64_t m = magnitude(a);
  if (m >= (std::uint64_t{1} << 31u)) {
    t_saturated = true;
    return Acc::from_raw(r < 0 ? -(std::int64_t{1} << 31) : (std::int64_t{1} << 31));
  }
  // cbrt(m / 2^16) * 2^16 = cbrt(m * 2^32).
  const auto c = static_cast<std::int64_t>(icbrt(m << 32u));
  return Acc::from_raw(r < 0 ? -c : c);
}

Acc hypot(Acc x, Acc y) noexcept {
  std::uint64_t ax = magnitude(x);
  std::uint64_t ay = magnitude(y);
  unsigned k = 0;
  while ((ax >> 31u) != 0u || (ay >> 31u) != 0u) {
    ax >>= 1u;
    ay >>= 1u;
    ++k;
  }
  return Acc::from_raw(static_cast<std::int64_t>(isqrt(ax * ax + ay * ay) << k));  // < 2^63
}

Acc turn_angle(Acc ux, Acc uy, Acc wx, Acc wy) noexcept {
  // Scale the chords alike until every component is below 2^30, so that the products (< 2^60)
  // and their sums fit int64; the angle does not change.
  std::int64_t c[4] = {ux.raw(), uy.raw(), wx.raw(), wy.raw()};
  std::uint64_t m = 0;
  for (const std::int64_t v : c) {
    const auto a = static_cast<std::uint64_t>(v < 0 ? -v : v);
    m = a > m ? a : m;
  }
  const unsigned n = bits_of(m);
  if (n > 30u) {
    for (std::int64_t& v : c) {
      v >>= (n - 30u);
    }
  }
  const std::int64_t cross = c[0] * c[3] - c[1] * c[2];
  const std::int64_t dot = c[0] * c[2] + c[1] * c[3];
  return from_q30(cordic_atan2_q30(cross < 0 ? -cross : cross, dot));
}

}  // namespace q16
}  // namespace cr10::control
