// shaper-bench: N steps of one shaper (Shaper<double>, Shaper<float> or ShaperQ16) in humanized
// mode with the product defaults, on a circle at 0.646 units/s (the reference stroke's speed)
// sampled every 8 ms, for instruction counts (docs/performance.md section 5); or of the path
// shaper (PathShaper, PathShaperQ16, mode path, the core's defaults) on the same circle at
// K_v = 0.2 m/s per unit, with an ideal follower (the commanded TCP integrates the output, in
// the loop). Not a test: an instruction counter runs it twice, with N and with 0 steps, and
// divides the difference by N.
//
//   shaper-bench double|float|q16|path-double|path-q16 N
//
// The inputs (one lap of 360 samples, radius 0.2961 units, so C = 3.38 1/unit) are computed for
// all three shapers before the loop, whatever the arguments, so the set-up is the same for N and
// 0; the loop adds its own few instructions per step (index, checksum) to the shaper's.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <numbers>

#include "control/path_shaping.hpp"
#include "control/path_shaping_q16.hpp"
#include "control/shaping.hpp"
#include "control/shaping_q16.hpp"

namespace {

namespace ctl = cr10::control;

constexpr int kLap = 360;         // samples per lap
constexpr double kDt = 0.008;     // [s]
constexpr double kSpeed = 0.646;  // [units/s]
constexpr double kKv = 0.2;       // [m/s per unit] (path mode)

struct Inputs {
  std::array<double, kLap> vx_d{};
  std::array<double, kLap> vy_d{};
  std::array<float, kLap> vx_f{};
  std::array<float, kLap> vy_f{};
  std::array<ctl::q16_t, kLap> vx_q{};
  std::array<ctl::q16_t, kLap> vy_q{};
  std::array<ctl::q16_t, kLap> vx_cm{};  //!< path mode: K_v * V in cm/s, Q16
  std::array<ctl::q16_t, kLap> vy_cm{};
};

Inputs make_inputs() {
  Inputs in;
  for (int k = 0; k < kLap; ++k) {
    const double th = 2.0 * std::numbers::pi * k / kLap;
    const auto i = static_cast<std::size_t>(k);
    in.vx_d[i] = -kSpeed * std::sin(th);
    in.vy_d[i] = kSpeed * std::cos(th);
    in.vx_f[i] = static_cast<float>(in.vx_d[i]);
    in.vy_f[i] = static_cast<float>(in.vy_d[i]);
    in.vx_q[i] = ctl::q16::from_double(in.vx_d[i]);
    in.vy_q[i] = ctl::q16::from_double(in.vy_d[i]);
    in.vx_cm[i] = ctl::q16::from_double(in.vx_d[i] * kKv * 100.0);
    in.vy_cm[i] = ctl::q16::from_double(in.vy_d[i] * kKv * 100.0);
  }
  return in;
}

template <typename T, typename Step>
double run(long n, const std::array<T, kLap>& vx, const std::array<T, kLap>& vy, Step&& step) {
  double sum = 0.0;
  std::size_t i = 0;
  for (long k = 0; k < n; ++k) {
    sum += step(vx[i], vy[i]);
    i = i + 1 == kLap ? 0 : i + 1;
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: shaper-bench double|float|q16|path-double|path-q16 N\n");
    return 2;
  }
  const char* which = argv[1];
  char* end = nullptr;
  const long n = std::strtol(argv[2], &end, 10);
  if (end == argv[2] || *end != '\0' || n < 0) {
    std::fprintf(stderr, "shaper-bench: N must be a non-negative integer\n");
    return 2;
  }
  const Inputs in = make_inputs();
  // Constructed whatever the choice, so that only the loop depends on the arguments.
  ctl::Shaper<double> sd(ctl::default_shaping_params<double>());
  ctl::Shaper<float> sf(ctl::default_shaping_params<float>());
  ctl::ShaperQ16 sq(ctl::default_shaping_params<double>());
  ctl::PathParams pp;
  pp.speed_max_mps = 0.25;  // the core's cap at its defaults
  ctl::PathShaper pd(pp);
  ctl::PathShaperQ16 pq(pp);
  double sum = 0.0;
  if (std::strcmp(which, "double") == 0) {
    sum = run(n, in.vx_d, in.vy_d, [&sd](double x, double y) { return sd.step(x, y, kDt).gain; });
  } else if (std::strcmp(which, "float") == 0) {
    const auto dt = static_cast<float>(kDt);
    sum = run(n, in.vx_f, in.vy_f,
              [&sf, dt](float x, float y) { return static_cast<double>(sf.step(x, y, dt).gain); });
  } else if (std::strcmp(which, "q16") == 0) {
    const ctl::q16_t dt = ctl::q16::from_double(kDt);
    sum = run(n, in.vx_q, in.vy_q, [&sq, dt](ctl::q16_t x, ctl::q16_t y) {
      return ctl::q16::to_double(sq.step(x, y, dt).gain);
    });
  } else if (std::strcmp(which, "path-double") == 0) {
    double px = 0.4;
    double py = 0.1;
    sum = run(n, in.vx_d, in.vy_d, [&pd, &px, &py](double x, double y) {
      const ctl::PathOutput o = pd.step(kKv * x, kKv * y, px, py, kDt);
      px += o.vx_mps * kDt;
      py += o.vy_mps * kDt;
      return o.speed_mps;
    });
  } else if (std::strcmp(which, "path-q16") == 0) {
    const ctl::q16_t dt = ctl::q16::from_double(kDt);
    ctl::q16_t px = ctl::q16::from_double(40.0);
    ctl::q16_t py = ctl::q16::from_double(10.0);
    sum = run(n, in.vx_cm, in.vy_cm, [&pq, &px, &py, dt](ctl::q16_t x, ctl::q16_t y) {
      const ctl::PathOutputQ16 o = pq.step(x, y, px, py, dt);
      px += static_cast<ctl::q16_t>((static_cast<std::int64_t>(o.vx_cmps) * dt) >> 16);
      py += static_cast<ctl::q16_t>((static_cast<std::int64_t>(o.vy_cmps) * dt) >> 16);
      return static_cast<double>(o.speed_cmps) / 6553600.0;
    });
  } else {
    std::fprintf(stderr,
                 "shaper-bench: unknown shaper '%s' (double, float, q16, path-double, path-q16)\n",
                 which);
    return 2;
  }
  // The checksum keeps the steps from being optimized away; same output format for every N.
  std::printf("%s %ld steps, mean gain %.6f\n", which, n,
              n > 0 ? sum / static_cast<double>(n) : 0.0);
  return 0;
}
