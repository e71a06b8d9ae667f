// The estimation library's percentile and motion window against independent oracles: a full
// sort for the nearest rank, and the definition of the window written out for the streaming test
// the run summary uses.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "estimation/motion_window.hpp"
#include "estimation/percentile.hpp"

namespace est = cr10::estimation;

TEST_CASE("the nearest-rank percentile is the smallest value with a share q at or below it",
          "[estimation]") {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> value(-5.0, 5.0);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = 1 + rng() % 97;
    std::vector<double> v(n);
    for (double& x : v) {
      x = std::round(value(rng));  // ties on purpose
    }
    std::vector<double> sorted = v;
    std::sort(sorted.begin(), sorted.end());
    for (const double q : {0.0, 0.01, 0.25, 0.5, 0.9, 0.99, 1.0}) {
      const double got = est::nearest_rank(v, q);
      // Oracle from the definition: the smallest sorted value whose rank k (1-based) has k/n >= q.
      double want = sorted.back();
      for (std::size_t k = 1; k <= n; ++k) {
        if (static_cast<double>(k) >= q * static_cast<double>(n) - 1e-12) {
          want = sorted[k - 1];
          break;
        }
      }
      INFO("n " << n << " q " << q);
      CHECK(got == want);
    }
  }
  CHECK(est::nearest_rank({}, 0.5) == 0.0);
  CHECK(est::nearest_rank({3.0, 1.0, 2.0}, -1.0) == 1.0);
  CHECK(est::nearest_rank({3.0, 1.0, 2.0}, 2.0) == 3.0);
  CHECK(est::nearest_rank({3.0, 1.0, 2.0}, std::numeric_limits<double>::quiet_NaN()) == 3.0);
}

TEST_CASE(
    "the motion window is the first to last step faster than the threshold, and the "
    "streaming test agrees with it",
    "[estimation]") {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> step(0.0, 2.0 * est::kMotionThreshold_mps);
  for (int trial = 0; trial < 100; ++trial) {
    const std::size_t n = 2 + rng() % 300;
    std::vector<double> t(n);
    std::vector<double> x(n);
    std::vector<double> y(n, 0.1);
    for (std::size_t i = 1; i < n; ++i) {
      const double dt = (rng() % 10 == 0) ? 0.0 : 0.008;  // repeated stamps are skipped
      t[i] = t[i - 1] + dt;
      x[i] = x[i - 1] + step(rng) * 0.008;
    }
    const est::MotionWindow w = est::find_motion_window(t, x, y);
    // Oracle: the definition, written out.
    bool found = false;
    std::size_t first = 0;
    std::size_t last = 0;
    for (std::size_t i = 1; i < n; ++i) {
      const double dt = t[i] - t[i - 1];
      if (dt > 0.0 && std::abs(x[i] - x[i - 1]) / dt > est::kMotionThreshold_mps) {
        first = found ? first : i;
        found = true;
        last = i;
      }
    }
    REQUIRE(w.found == found);
    if (found) {
      CHECK(w.first == first);
      CHECK(w.last == last);
      CHECK(w.duration_s() == t[last] - t[first]);
    }
    // The streaming form (the run summary's completion time) sees the same first and last step.
    double start = -1.0;
    double end = -1.0;
    for (std::size_t i = 1; i < n; ++i) {
      if (est::is_moving(x[i - 1], y[i - 1], x[i], y[i], t[i] - t[i - 1])) {
        start = start < 0.0 ? t[i] : start;
        end = t[i];
      }
    }
    if (found) {
      CHECK(start == w.start_s);
      CHECK(end == w.end_s);
    } else {
      CHECK(start < 0.0);
    }
  }
  CHECK_FALSE(est::find_motion_window({}, {}, {}).found);
  CHECK_FALSE(est::is_moving(0.0, 0.0, 1.0, 0.0, 0.0));  // no time step: not motion
}
