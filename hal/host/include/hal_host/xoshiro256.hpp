#pragma once
// Xoshiro256: the one seeded random stream of the host HAL and the simulator tools (splitmix64
// seeding, xoshiro256** 1.0 by Blackman and Vigna 2018; Gaussians by Box-Muller or by Marsaglia's
// polar method), used by ScriptedJoystick, TrackingJoystick, Cr10Plant, DobotControllerSim and
// cr10-sim. Header-only so every simulated device can share one generator; the same seed gives the
// same stream on any compiler and standard library (no std::*_distribution).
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
  //! Uniform integer in [lo, hi] (lo <= hi), by rejection: no modulo bias.
  [[nodiscard]] std::uint64_t uniform_int(std::uint64_t lo, std::uint64_t hi) noexcept {
    const std::uint64_t span = hi - lo;
    if (span == ~std::uint64_t{0}) {
      return next();
    }
    const std::uint64_t n = span + 1U;
    // Values below 2^64 mod n would make the low residues more likely; draw again (O'Neill's PCG).
    const std::uint64_t threshold = (std::uint64_t{0} - n) % n;
    std::uint64_t x = next();
    while (x < threshold) {
      x = next();
    }
    return lo + x % n;
  }
  //! Uniform in [lo, hi).
  [[nodiscard]] double uniform(double lo, double hi) noexcept { return lo + (hi - lo) * uniform(); }
  //! Exponential deviate of the given rate (> 0) [1/unit]: mean 1/rate.
  [[nodiscard]] double exponential(double rate) noexcept {
    return -std::log(1.0 - uniform()) / rate;  // 1 - u in (0, 1]: log is finite
  }
  //! Standard normal by Box-Muller (one of the pair).
  [[nodiscard]] double gaussian() noexcept {
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  //! Standard normal by Marsaglia's polar method (only sqrt and log, no sin/cos): each call pair
  //! draws one accepted point of the unit disc and returns its two deviates, the second one from
  //! a spare kept here. A separate stream from gaussian(); do not mix the two on one generator.
  [[nodiscard]] double gaussian_polar() noexcept {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u = 0.0;
    double v = 0.0;
    double s = 0.0;
    do {
      u = static_cast<double>(next() >> 11U) * 0x1.0p-52 - 1.0;  // [-1, 1)
      v = static_cast<double>(next() >> 11U) * 0x1.0p-52 - 1.0;
      s = u * u + v * v;
    } while (s >= 1.0 || s == 0.0);
    const double f = std::sqrt(-2.0 * std::log(s) / s);
    spare_ = v * f;
    has_spare_ = true;
    return u * f;
  }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) noexcept {
    return (x << static_cast<unsigned>(k)) | (x >> static_cast<unsigned>(64 - k));
  }
  std::uint64_t s_[4]{};
  double spare_ = 0.0;  // second deviate of the last gaussian_polar() pair
  bool has_spare_ = false;
};

}  // namespace cr10::hal
