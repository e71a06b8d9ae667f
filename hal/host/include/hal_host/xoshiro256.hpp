#pragma once
// Xoshiro256: the host HAL's seeded random stream (splitmix64 seeding, xoshiro256** 1.0 by
// Blackman and Vigna 2018, Box-Muller Gaussians), used by ScriptedJoystick and TrackingJoystick
// (Cr10Plant keeps its own inline copy of the same definitions). Header-only so every simulated
// device can share one generator; the same seed gives the same stream on any compiler and standard library.
// Real-time safety: no allocation, no exceptions, no locks. Not thread-safe (one per user).
#include <cmath>
#include <cstdint>

namespace cr10::hal {

//! splitmix64 (Steele, Lea, Flood 2014): one step of the seed expander; advances `state`.
[[nodiscard]] inline std::uint64_t splitmix64_next(std::uint64_t& state) noexcept {
  std::uint64_t z = (state += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30U)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27U)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31U);
}

//! xoshiro256** seeded through splitmix64.
class Xoshiro256 {
 public:
  explicit Xoshiro256(std::uint64_t seed) noexcept {
    std::uint64_t sm = seed;
    for (auto& word : s_) {
      word = splitmix64_next(sm);
    }
  }
  //! Next 64 random bits.
  [[nodiscard]] std::uint64_t next() noexcept {
    const std::uint64_t result = rotl(s_[1] * 5U, 7) * 9U;
    const std::uint64_t t = s_[1] << 17U;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }
  //! Uniform in [0, 1).
  [[nodiscard]] double uniform() noexcept { return static_cast<double>(next() >> 11U) * 0x1.0p-53; }
  //! Standard normal by Box-Muller (one of the pair).
  [[nodiscard]] double gaussian() noexcept {
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << static_cast<unsigned>(k)) | (x >> static_cast<unsigned>(64 - k));
  }
  std::uint64_t s_[4]{};
};

}  // namespace cr10::hal
