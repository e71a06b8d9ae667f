// The fast path fidelity against its definition: PolylineDistance and path_fidelity must give
// the brute force's numbers to the last bit (==, not Approx) on seeded random polylines made to
// be hard for a spatial index: many laps over the same place (exactly repeated and jittered by
// 1e-9 m), rests (zero-length segments), back-and-forth strokes, points a metre away from a
// dense cluster, large and tiny coordinates, wrong hints. Also the cancel checks of the long
// metrics.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/operator_metrics.hpp"
#include "analysis/polyline_distance.hpp"

using namespace cr10::analysis;

namespace {

constexpr double kPi = std::numbers::pi;

struct Polyline {
  std::vector<double> x;
  std::vector<double> y;
};

// The definition: the smallest distance over every segment (the single vertex if only one).
double brute_distance(const Polyline& p, double qx, double qy) {
  if (p.x.size() == 1) {
    return std::hypot(qx - p.x[0], qy - p.y[0]);
  }
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < p.x.size(); ++k) {
    best = std::min(best, point_segment_distance_m(qx, qy, p.x[k - 1], p.y[k - 1], p.x[k], p.y[k]));
  }
  return best;
}

std::uint64_t bits(double v) {
  std::uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

// Polylines of the kinds a run log gives, each scaled by `scale` and shifted by `offset`.
Polyline make_polyline(int kind, std::mt19937_64& rng, std::size_t n, double scale, double offset) {
  std::normal_distribution<double> noise(0.0, 1.0);
  Polyline p;
  p.x.resize(n);
  p.y.resize(n);
  double x = 0.0;
  double y = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const double s = 2.0 * kPi * static_cast<double>(k) / 97.0;  // 97 vertices per lap
    switch (kind) {
      case 0:  // random walk
        x += 0.01 * noise(rng);
        y += 0.01 * noise(rng);
        break;
      case 1:  // the same ellipse lap after lap, exactly
        x = 0.2 * std::cos(s);
        y = 0.1 * std::sin(s);
        break;
      case 2:  // figure-eight laps 1e-9 apart: nearly coincident, never equal
        x = 0.2 * std::sin(s) + 1e-9 * noise(rng);
        y = 0.1 * std::sin(2.0 * s) + 1e-9 * noise(rng);
        break;
      case 3:  // drifting laps with rests: runs of repeated vertices (zero-length segments)
        if (k % 50 < 35) {
          x = 0.2 * std::cos(s) + 1e-4 * static_cast<double>(k) / 97.0;
          y = 0.1 * std::sin(s);
        }
        break;
      case 4:  // a straight stroke back and forth over itself
        x = 0.3 * std::abs(std::fmod(static_cast<double>(k) / 40.0, 2.0) - 1.0);
        y = 1e-12 * noise(rng);
        break;
      default:  // grid-aligned zig-zag: many exact ties in distance
        x = 0.01 * static_cast<double>(k % 7);
        y = 0.01 * static_cast<double>((k / 7) % 3);
        break;
    }
    p.x[k] = offset + scale * x;
    p.y[k] = offset + scale * y;
  }
  return p;
}

}  // namespace

TEST_CASE("PolylineDistance equals the brute force to the last bit", "[metrics][fidelity]") {
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::uniform_int_distribution<std::size_t> any_index(0, 5000);
  struct Scale {
    double scale;
    double offset;
  };
  const Scale scales[] = {{1.0, 0.0}, {1.0, 0.5}, {1e-4, 0.0}, {3.0, 1000.0}};
  std::size_t queries = 0;
  std::size_t far_from_hint = 0;  // answers outside the hint's neighbourhood: the tree found them
  for (int kind = 0; kind <= 5; ++kind) {
    for (const Scale& sc : scales) {
      for (const std::size_t n :
           {std::size_t{1}, std::size_t{2}, std::size_t{3}, std::size_t{40}, std::size_t{1500}}) {
        const Polyline p = make_polyline(kind, rng, n, sc.scale, sc.offset);
        const PolylineDistance index(p.x, p.y);
        REQUIRE(index.segments() == n - 1);
        std::size_t hint = 0;
        for (int q = 0; q < 300; ++q) {
          // Near the path, on a vertex, on a segment's midpoint, and far away from it.
          const std::size_t v = static_cast<std::size_t>(q) % n;
          double qx = p.x[v];
          double qy = p.y[v];
          switch (q % 4) {
            case 0:
              qx += sc.scale * 0.003 * unit(rng);
              qy += sc.scale * 0.003 * unit(rng);
              break;
            case 1:
              break;
            case 2:
              if (v + 1 < n) {
                qx = 0.5 * (p.x[v] + p.x[v + 1]);
                qy = 0.5 * (p.y[v] + p.y[v + 1]);
              }
              break;
            default:
              qx = sc.offset + sc.scale * 2.0 * unit(rng);
              qy = sc.offset + sc.scale * 2.0 * unit(rng);
              break;
          }
          if (q % 5 == 0) {
            hint = any_index(rng);  // a wrong hint, or one past the end
          }
          const std::size_t hint_in = hint;
          const double fast = index.distance(qx, qy, hint);
          const double slow = brute_distance(p, qx, qy);
          INFO("kind " << kind << " n " << n << " scale " << sc.scale << " query " << q);
          REQUIRE(bits(fast) == bits(slow));
          if (n >= 2) {
            // The hint comes back as a nearest segment.
            REQUIRE(hint < n - 1);
            CHECK(bits(point_segment_distance_m(qx, qy, p.x[hint], p.y[hint], p.x[hint + 1],
                                                p.y[hint + 1])) == bits(fast));
            far_from_hint += hint + 2 < hint_in || hint > hint_in + 2 ? 1 : 0;
          }
          ++queries;
        }
      }
    }
  }
  CHECK(queries == 6 * 4 * 5 * 300);
  CHECK(far_from_hint > queries / 10);
}

TEST_CASE("an empty polyline is at infinite distance", "[metrics][fidelity]") {
  const PolylineDistance none({}, {});
  std::size_t hint = 3;
  CHECK(none.segments() == 0);
  CHECK(std::isinf(none.distance(0.1, 0.2, hint)));
}

namespace {

// A run of n ticks: rest, then laps of an ellipse-like stick over the same place, then rest;
// the executed path follows the intended one with lag, noise and a slow drift away from it.
struct Run {
  std::vector<double> t, x, y, jx, jy;
};

Run make_run(std::mt19937_64& rng, std::size_t n, double drift_mps) {
  std::normal_distribution<double> noise(0.0, 1.0);
  Run r;
  const double dt = 0.008;
  const double k_v = 0.2;
  r.t.resize(n);
  r.x.resize(n);
  r.y.resize(n);
  r.jx.assign(n, 0.0);
  r.jy.assign(n, 0.0);
  const std::size_t start = n / 20;
  const std::size_t stop = n - n / 20;
  for (std::size_t k = 0; k < n; ++k) {
    r.t[k] = static_cast<double>(k) * dt;
    if (k >= start && k < stop) {
      const double s = 2.0 * kPi * static_cast<double>(k - start) * dt / 4.0;
      r.jx[k] = -0.6 * std::sin(s) + 0.01 * noise(rng);
      r.jy[k] = 0.6 * std::cos(2.0 * s) + 0.01 * noise(rng);
    }
  }
  r.x[0] = 0.5;
  r.y[0] = -0.2;
  for (std::size_t k = 1; k < n; ++k) {
    const std::size_t lag = k > 5 ? k - 5 : 0;  // the arm follows 5 ticks late
    r.x[k] = r.x[k - 1] + k_v * r.jx[lag] * dt + drift_mps * dt + 1e-5 * noise(rng);
    r.y[k] = r.y[k - 1] + k_v * r.jy[lag] * dt + 1e-5 * noise(rng);
  }
  return r;
}

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || bits(a) == bits(b);
}

}  // namespace

TEST_CASE("path fidelity equals the brute force on laps, drift and non-finite input",
          "[metrics][fidelity]") {
  std::mt19937_64 rng(7);
  const double k_v = 0.2;
  int compared = 0;
  for (const double drift : {0.0, 1e-3, 0.05}) {
    for (const std::size_t n : {std::size_t{60}, std::size_t{900}, std::size_t{4000}}) {
      Run r = make_run(rng, n, drift);
      const cr10::estimation::MotionWindow w = cr10::estimation::find_motion_window(
          r.t, r.x, r.y, cr10::estimation::kMotionThreshold_mps);
      REQUIRE(w.found);
      const PathFidelity fast = path_fidelity(r.t, r.x, r.y, r.jx, r.jy, k_v, w);
      const PathFidelity slow = path_fidelity_brute_force(r.t, r.x, r.y, r.jx, r.jy, k_v, w);
      INFO("drift " << drift << " n " << n);
      REQUIRE(slow.ok);
      CHECK(fast.ok);
      CHECK_FALSE(fast.cancelled);
      CHECK(fast.onset == slow.onset);
      CHECK(bits(fast.mean_m) == bits(slow.mean_m));
      CHECK(bits(fast.max_m) == bits(slow.max_m));
      ++compared;
      if (n == 900) {
        // A NaN in the executed path or in the stick takes the brute force's way.
        r.x[w.first + 10] = std::numeric_limits<double>::quiet_NaN();
        const PathFidelity fn = path_fidelity(r.t, r.x, r.y, r.jx, r.jy, k_v, w);
        const PathFidelity sn = path_fidelity_brute_force(r.t, r.x, r.y, r.jx, r.jy, k_v, w);
        CHECK(same(fn.mean_m, sn.mean_m));
        CHECK(same(fn.max_m, sn.max_m));
        r.x[w.first + 10] = 0.5;
        r.jy[w.first + 20] = std::numeric_limits<double>::infinity();
        const PathFidelity fi = path_fidelity(r.t, r.x, r.y, r.jx, r.jy, k_v, w);
        const PathFidelity si = path_fidelity_brute_force(r.t, r.x, r.y, r.jx, r.jy, k_v, w);
        CHECK(same(fi.mean_m, si.mean_m));
        CHECK(same(fi.max_m, si.max_m));
      }
    }
  }
  CHECK(compared == 9);
}

TEST_CASE("the cancel check stops the path fidelity, the command lag and the run metrics",
          "[metrics][cancel]") {
  std::mt19937_64 rng(11);
  const Run r = make_run(rng, 30000, 1e-3);
  const double k_v = 0.2;
  const cr10::estimation::MotionWindow w =
      cr10::estimation::find_motion_window(r.t, r.x, r.y, cr10::estimation::kMotionThreshold_mps);
  REQUIRE(w.found);
  REQUIRE(w.last - w.first > 3 * kCancelCheckInterval);

  // A check that answers true from its n-th call on, counting the calls.
  struct Tripwire {
    int calls = 0;
    int trip_at = 0;
    CancelCheck check() {
      return [this] { return ++calls >= trip_at; };
    }
  };

  Tripwire never{0, 1 << 30};
  const PathFidelity whole = path_fidelity(r.t, r.x, r.y, r.jx, r.jy, k_v, w, never.check());
  REQUIRE(whole.ok);
  CHECK(never.calls >= 3);  // asked along the way, not only at the start
  Tripwire second{0, 2};
  const PathFidelity cut = path_fidelity(r.t, r.x, r.y, r.jx, r.jy, k_v, w, second.check());
  CHECK(cut.cancelled);
  CHECK_FALSE(cut.ok);
  CHECK(second.calls == 2);

  std::vector<double> cx(r.t.size());
  std::vector<double> cy(r.t.size());
  for (std::size_t i = 0; i < r.t.size(); ++i) {
    cx[i] = k_v * r.jx[i];
    cy[i] = k_v * r.jy[i];
  }
  const CommandLag lag = command_lag(r.t, cx, cy, r.x, r.y, w.first, w.last);
  REQUIRE(lag.ok);
  CHECK(lag.lag_s == Approx(0.04).margin(0.01));  // the 5 ticks of make_run
  Tripwire lag_trip{0, 3};
  const CommandLag lag_cut =
      command_lag(r.t, cx, cy, r.x, r.y, w.first, w.last, 1.0, 17, lag_trip.check());
  CHECK(lag_cut.cancelled);
  CHECK_FALSE(lag_cut.ok);

  // compute_run_metrics: a check tripping at call n either cancels, or (past the last call) the
  // result is the uncancelled one.
  RunLog log;
  log.t_s = r.t;
  log.tcp_x_m = r.x;
  log.tcp_y_m = r.y;
  log.joy_vx = r.jx;
  log.joy_vy = r.jy;
  log.latency_ns.assign(r.t.size(), 1000.0);
  log.limit_flags.assign(r.t.size(), 0U);
  log.active.assign(r.t.size(), 1);
  for (auto& tau : log.tau_nm) {
    tau.assign(r.t.size(), 1.0);
  }
  const RunMetrics reference = compute_run_metrics(log, MetricsOptions{});
  REQUIRE_FALSE(reference.cancelled);
  REQUIRE(reference.fidelity.ok);
  MetricsOptions counting;
  Tripwire count{0, 1 << 30};
  counting.cancel = count.check();
  const RunMetrics counted = compute_run_metrics(log, counting);
  CHECK_FALSE(counted.cancelled);
  CHECK(bits(counted.fidelity.mean_m) == bits(reference.fidelity.mean_m));
  CHECK(bits(counted.lag.lag_s) == bits(reference.lag.lag_s));
  const int total_calls = count.calls;
  REQUIRE(total_calls > 10);
  std::vector<int> trips;
  for (int trip = 1; trip <= total_calls + 1; ++trip) {
    // Every stage boundary early on, then a sample of the command lag's calls, and both ends.
    if (trip <= 16 || trip % 23 == 0 || trip >= total_calls - 1) {
      trips.push_back(trip);
    }
  }
  for (const int trip : trips) {
    MetricsOptions o;
    Tripwire t{0, trip};
    o.cancel = t.check();
    const RunMetrics m = compute_run_metrics(log, o);
    INFO("trip at call " << trip << " of " << total_calls);
    CHECK(m.cancelled == (trip <= total_calls));
    CHECK(t.calls == std::min(trip, total_calls));  // nothing is asked after it said stop
    if (!m.cancelled) {
      CHECK(bits(m.fidelity.mean_m) == bits(reference.fidelity.mean_m));
      CHECK(bits(m.beta.beta) == bits(reference.beta.beta));
    }
  }
}
