// Unit tests of the path-preserving shaper (mode `path`): geometry kept, lag bounded, the law on
// the executed path, stops, robustness and real-time properties. Ideal tracking throughout: the
// commanded TCP integrates the output. Operators move at constant speed in the core's units
// (stick in [-1, 1] times K_v = 0.2 m/s), at 8 ms ticks, on the study shapes of
// hal/host/src/scripted_joystick.cpp scaled to metres.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "control/path_shaping.hpp"
#include "control/shaping.hpp"

namespace {

namespace ctl = cr10::control;
using ctl::PathOutput;
using ctl::PathParams;
using ctl::PathPlan;
using ctl::PathShaper;

constexpr double kDt = 0.008;
constexpr double kKv = 0.2;           // m/s per stick unit
constexpr double kSpeed = 0.8 * kKv;  // the study's steady stick, 0.16 m/s
constexpr double kPi = 3.14159265358979323846;

struct Vec2 {
  double x;
  double y;
};

// A planar curve, sampled densely, with its cumulative arc length.
struct Curve {
  std::vector<double> x, y, s;
  [[nodiscard]] double length() const { return s.back(); }
  [[nodiscard]] Vec2 at(double arc) const {
    const double a = std::clamp(arc, 0.0, s.back());
    const auto it = std::upper_bound(s.begin(), s.end(), a);
    std::size_t i = it == s.begin() ? 0 : static_cast<std::size_t>(it - s.begin()) - 1;
    i = std::min(i, s.size() - 2);
    const double w = (a - s[i]) / std::max(s[i + 1] - s[i], 1e-15);
    return {x[i] + w * (x[i + 1] - x[i]), y[i] + w * (y[i + 1] - y[i])};
  }
};

Curve make_curve(const std::function<Vec2(double)>& f, double u_end, std::size_t n) {
  Curve c;
  for (std::size_t i = 0; i <= n; ++i) {
    const Vec2 p = f(u_end * static_cast<double>(i) / static_cast<double>(n));
    if (!c.s.empty()) {
      c.s.push_back(c.s.back() + std::hypot(p.x - c.x.back(), p.y - c.y.back()));
    } else {
      c.s.push_back(0.0);
    }
    c.x.push_back(p.x);
    c.y.push_back(p.y);
  }
  return c;
}

// The study shapes in metres, started at the origin. Ellipse 0.13 x 0.065 m; figure-eight and
// sine scaled so a 6 s lap and a 2 s wave take the study's 0.16 m/s (0.96 m and 0.32 m).
Curve ellipse(double laps) {
  return make_curve(
      [](double u) {
        return Vec2{0.13 * std::cos(u) - 0.13, 0.065 * std::sin(u)};
      },
      2.0 * kPi * laps, static_cast<std::size_t>(20000 * laps));
}
Curve figure_eight(double laps) {
  const double a = 0.1574;
  return make_curve(
      [a](double u) {
        return Vec2{a * std::sin(u), 0.5 * a * std::sin(2.0 * u)};
      },
      2.0 * kPi * laps, static_cast<std::size_t>(20000 * laps));
}
Curve sine(double waves) {
  const double a = 0.1388;
  return make_curve(
      [a](double u) {
        return Vec2{a * u / (2.0 * kPi), 0.5 * a * std::sin(u)};
      },
      2.0 * kPi * waves, static_cast<std::size_t>(20000 * waves));
}
Curve line(double length) {
  return make_curve([](double u) { return Vec2{u * 0.8, u * 0.6}; }, length, 1000);
}

// Operator velocities that move along c at constant speed; their integral hits the curve at
// every tick.
std::vector<Vec2> constant_speed(const Curve& c, double speed) {
  std::vector<Vec2> v;
  const auto n = static_cast<std::size_t>(c.length() / (speed * kDt));
  for (std::size_t k = 0; k < n; ++k) {
    const Vec2 a = c.at(speed * kDt * static_cast<double>(k));
    const Vec2 b = c.at(speed * kDt * static_cast<double>(k + 1));
    v.push_back({(b.x - a.x) / kDt, (b.y - a.y) / kDt});
  }
  return v;
}

// Harmonic ellipse x = a cos wt, y = b sin wt: its own beta is exactly -1/3.
std::vector<Vec2> harmonic_ellipse(double a, double b, double period_s, double laps) {
  std::vector<Vec2> v;
  const double w = 2.0 * kPi / period_s;
  const auto n = static_cast<std::size_t>(laps * period_s / kDt);
  for (std::size_t k = 0; k < n; ++k) {
    const double t0 = kDt * static_cast<double>(k);
    const double t1 = t0 + kDt;
    v.push_back({(a * std::cos(w * t1) - a * std::cos(w * t0)) / kDt,
                 (b * std::sin(w * t1) - b * std::sin(w * t0)) / kDt});
  }
  return v;
}

struct Run {
  std::vector<Vec2> op;      // operator's intended point after each tick (test's own integral)
  std::vector<double> s_op;  // its arc length
  std::vector<Vec2> cmd;     // executed point after each tick
  std::vector<PathOutput> out;
  std::size_t moving_ticks = 0;
};

// Ideal tracking: p_cmd integrates the output. `tail` centred-stick ticks after the input.
Run run(const std::vector<Vec2>& v_op, const PathParams& p, std::size_t tail = 0) {
  PathShaper shaper(p);
  Run r;
  Vec2 cmd{0.0, 0.0};
  Vec2 op{0.0, 0.0};
  double s = 0.0;
  const std::size_t n = v_op.size() + tail;
  for (std::size_t k = 0; k < n; ++k) {
    const Vec2 v = k < v_op.size() ? v_op[k] : Vec2{0.0, 0.0};
    const PathOutput o = shaper.step(v.x, v.y, cmd.x, cmd.y, kDt);
    if (std::hypot(v.x, v.y) >= p.deadband_mps) {
      op.x += v.x * kDt;
      op.y += v.y * kDt;
      s += std::hypot(v.x, v.y) * kDt;
    }
    cmd.x += o.vx_mps * kDt;
    cmd.y += o.vy_mps * kDt;
    r.op.push_back(op);
    r.s_op.push_back(s);
    r.cmd.push_back(cmd);
    r.out.push_back(o);
  }
  r.moving_ticks = v_op.size();
  return r;
}

double point_segment(Vec2 p, Vec2 a, Vec2 b) {
  const double dx = b.x - a.x;
  const double dy = b.y - a.y;
  const double l2 = dx * dx + dy * dy;
  const double w =
      l2 > 0.0 ? std::clamp(((p.x - a.x) * dx + (p.y - a.y) * dy) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - a.x - w * dx, p.y - a.y - w * dy);
}

// Distance of every executed point from the operator's polyline (start point included).
struct PathError {
  double mean_m = 0.0;
  double max_m = 0.0;
};
PathError path_error(const Run& r) {
  std::vector<Vec2> poly{{0.0, 0.0}};
  poly.insert(poly.end(), r.op.begin(), r.op.end());
  PathError e;
  for (const Vec2& c : r.cmd) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i + 1 < poly.size(); ++i) {
      best = std::min(best, point_segment(c, poly[i], poly[i + 1]));
    }
    e.mean_m += best;
    e.max_m = std::max(e.max_m, best);
  }
  e.mean_m /= static_cast<double>(r.cmd.size());
  return e;
}

// Independent beta: central differences of positions sampled at kDt over [from, to), C =
// |v x a|/|v|^3, drop the lowest 5 % of C, OLS of ln v on ln C.
double beta_of(const std::vector<Vec2>& p, std::size_t from, std::size_t to) {
  struct VC {
    double v;
    double c;
  };
  std::vector<VC> s;
  for (std::size_t k = std::max<std::size_t>(from, 1); k + 1 < std::min(to, p.size()); ++k) {
    const double vx = (p[k + 1].x - p[k - 1].x) / (2.0 * kDt);
    const double vy = (p[k + 1].y - p[k - 1].y) / (2.0 * kDt);
    const double ax = (p[k + 1].x - 2.0 * p[k].x + p[k - 1].x) / (kDt * kDt);
    const double ay = (p[k + 1].y - 2.0 * p[k].y + p[k - 1].y) / (kDt * kDt);
    const double v = std::hypot(vx, vy);
    const double c = std::abs(vx * ay - vy * ax) / (v * v * v);
    if (v > 1e-4 && c > 0.0 && std::isfinite(c)) {
      s.push_back({v, c});
    }
  }
  std::sort(s.begin(), s.end(), [](const VC& a, const VC& b) { return a.c < b.c; });
  const auto drop = static_cast<std::size_t>(0.05 * static_cast<double>(s.size()));
  double sx = 0.0;
  double sy = 0.0;
  double sxx = 0.0;
  double sxy = 0.0;
  double n = 0.0;
  for (std::size_t i = drop; i < s.size(); ++i) {
    const double x = std::log(s[i].c);
    const double y = std::log(s[i].v);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    n += 1.0;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

PathParams with_plan(PathPlan plan) {
  PathParams p;
  p.plan = plan;
  return p;
}

// Every tick: sigma <= s_op, and both lag bounds, checked against the test's own record (the
// operator's arc, and the time at which the operator was at the reference's arc).
void check_lag(const Run& r, const PathParams& p) {
  double worst_m = 0.0;
  double worst_s = 0.0;
  double worst_ahead = -1.0;
  double worst_sop = 0.0;
  for (std::size_t k = 0; k < r.out.size(); ++k) {
    const PathOutput& o = r.out[k];
    if ((o.flags & ctl::kPathIdle) != 0u) {
      continue;
    }
    worst_sop = std::max(worst_sop, std::abs(o.s_op_m - r.s_op[k]));
    worst_ahead = std::max(worst_ahead, o.sigma_m - r.s_op[k]);
    worst_m = std::max(worst_m, r.s_op[k] - o.sigma_m);
    // Operator-motion time at which the operator passed sigma: first tick whose arc reaches it.
    const auto it = std::lower_bound(r.s_op.begin(), r.s_op.begin() + static_cast<long>(k) + 1,
                                     o.sigma_m - 1e-9);
    const auto j = static_cast<std::size_t>(it - r.s_op.begin());
    const double t_moving_now = kDt * static_cast<double>(std::min(k, r.moving_ticks - 1) + 1);
    const double t_at_sigma = kDt * static_cast<double>(j + 1);
    worst_s = std::max(worst_s, t_moving_now - t_at_sigma);
  }
  INFO("max lag " << worst_m * 1e3 << " mm, " << worst_s << " s; sigma - s_op " << worst_ahead);
  CHECK(worst_sop < 1e-9);
  CHECK(worst_ahead <= 1e-12);
  CHECK(worst_m <= p.lag_max_m + 1e-12);
  CHECK(worst_s <= p.lag_max_s + kDt);  // the test's clock resolves one tick
}

struct Figures {
  double beta;
  PathError err;
  double max_lag_m;
  double max_lag_s;
};

Figures figures(const std::vector<Vec2>& v, const PathParams& p, std::size_t skip) {
  const Run r = run(v, p);
  Figures f{beta_of(r.cmd, skip, r.moving_ticks), path_error(r), 0.0, 0.0};
  for (const PathOutput& o : r.out) {
    f.max_lag_m = std::max(f.max_lag_m, o.lag_m);
    f.max_lag_s = std::max(f.max_lag_s, o.lag_s);
  }
  return f;
}

}  // namespace

TEST_CASE("mode name path round-trips and Shaper passes V unchanged in it", "[path_shaping]") {
  ctl::ShapingMode m = ctl::ShapingMode::kDirect;
  REQUIRE(ctl::parse_shaping_mode("path", m));
  CHECK(m == ctl::ShapingMode::kPath);
  CHECK(std::string(ctl::to_string(ctl::ShapingMode::kPath)) == "path");
  ctl::ShapingParams<double> sp;
  sp.mode = ctl::ShapingMode::kPath;
  REQUIRE(sp.validate() == nullptr);
  ctl::Shaper<double> shaper(sp);
  for (int k = 0; k < 500; ++k) {
    const double t = 0.004 * k;
    const double vx = -0.6 * std::sin(2.0 * t);
    const double vy = 0.6 * std::cos(2.0 * t);
    const auto o = shaper.step(vx, vy, 0.004);
    CHECK(o.vx == Approx(vx).margin(1e-12));
    CHECK(o.vy == Approx(vy).margin(1e-12));
  }
}

TEST_CASE("path parameters: defaults valid, every bad field named", "[path_shaping]") {
  const PathParams ok;
  REQUIRE(ok.validate() == nullptr);
  struct Bad {
    const char* field;
    std::function<void(PathParams&)> set;
  };
  const std::vector<Bad> bad = {
      {"lag_max_m", [](PathParams& p) { p.lag_max_m = 0.0; }},
      {"lag_max_m", [](PathParams& p) { p.lag_max_m = 0.25; }},
      {"lag_max_s", [](PathParams& p) { p.lag_max_s = std::nan(""); }},
      {"window_m", [](PathParams& p) { p.window_m = 0.001; }},
      {"speed_max_mps", [](PathParams& p) { p.speed_max_mps = -1.0; }},
      {"accel_max_mps2", [](PathParams& p) { p.accel_max_mps2 = 0.0; }},
      {"jerk_max_mps3",
       [](PathParams& p) { p.jerk_max_mps3 = std::numeric_limits<double>::infinity(); }},
      {"k_pos_per_s", [](PathParams& p) { p.k_pos_per_s = 30.0; }},  // k*dt_max >= 1
      {"tau_k_s", [](PathParams& p) { p.tau_k_s = 0.0; }},
      {"curvature_max_per_m", [](PathParams& p) { p.curvature_max_per_m = 0.5; }},
      {"curvature_ref_per_m", [](PathParams& p) { p.curvature_ref_per_m = 1e4; }},
      {"deadband_mps", [](PathParams& p) { p.deadband_mps = 0.0; }},
      {"period_s", [](PathParams& p) { p.period_s = 0.2; }},
      {"input_limit_mps", [](PathParams& p) { p.input_limit_mps = 2.0; }},  // one tick > 0.1 m
  };
  for (const Bad& b : bad) {
    PathParams p;
    b.set(p);
    const char* msg = p.validate();
    INFO(b.field);
    REQUIRE(msg != nullptr);
    CHECK(std::string(msg).rfind(b.field, 0) == 0);
  }
  // The buffer check: the largest lag with the largest window and travel still fits.
  PathParams big;
  big.lag_max_m = ctl::kPathLagLimitM;
  big.window_m = ctl::kPathWindowLimitM;
  big.input_limit_mps = 1.4;
  big.dt_max_s = 0.05;
  CHECK(big.validate() == nullptr);
  CHECK(static_cast<double>(ctl::kPathBufferCapacity) * ctl::kPathSampleSpacingM >=
        ctl::kPathLagLimitM + ctl::kPathWindowLimitM + ctl::kPathStepLimitM);
}

TEST_CASE("the executed path stays on the intended path on the study shapes", "[path_shaping]") {
  const PathParams p;
  struct Case {
    const char* name;
    std::vector<Vec2> v;
  };
  const std::vector<Case> cases = {
      {"ellipse", constant_speed(ellipse(3.0), kSpeed)},
      {"figure-eight", constant_speed(figure_eight(2.0), kSpeed)},
      {"sine", constant_speed(sine(3.0), kSpeed)},
      {"line", constant_speed(line(0.6), kSpeed)},
      {"harmonic ellipse", harmonic_ellipse(0.13, 0.065, 4.0, 3.0)},
  };
  for (const Case& c : cases) {
    const Run r = run(c.v, p, 200);
    const PathError e = path_error(r);
    INFO(c.name << ": mean " << e.mean_m * 1e3 << " mm, max " << e.max_m * 1e3 << " mm");
    CHECK(e.mean_m <= 0.002);
    CHECK(e.max_m <= 0.006);
    check_lag(r, p);
  }
}

TEST_CASE("lag bounds hold on every tick for several bounds and operator speeds",
          "[path_shaping]") {
  for (const double lag_m : {0.02, 0.05, 0.1}) {
    for (const double lag_s : {0.15, 0.3, 0.6}) {
      for (const double stick : {0.3, 0.8, 1.0}) {
        PathParams p;
        p.lag_max_m = lag_m;
        p.lag_max_s = lag_s;
        INFO("lag_max " << lag_m << " m, " << lag_s << " s, stick " << stick);
        check_lag(run(constant_speed(figure_eight(1.0), stick * kKv), p, 100), p);
        check_lag(run(constant_speed(sine(2.0), stick * kKv), p, 100), p);
      }
    }
  }
}

TEST_CASE("the arm's capability bounds the reference's acceleration, unknown means the parameter",
          "[path_shaping]") {
  const PathParams p;
  SECTION("bounds in use") {
    PathShaper shaper(p);
    CHECK(shaper.accel_bound_mps2() == p.accel_max_mps2);  // until told otherwise
    CHECK(shaper.accel_normal_bound_mps2() == p.accel_normal_max_mps2);
    shaper.set_arm_capability(0.7, 0.7);
    CHECK(shaper.accel_bound_mps2() == 0.7);
    CHECK(shaper.accel_normal_bound_mps2() == 0.7);
    shaper.set_arm_capability(100.0, 100.0);  // never above the parameters
    CHECK(shaper.accel_bound_mps2() == p.accel_max_mps2);
    CHECK(shaper.accel_normal_bound_mps2() == p.accel_normal_max_mps2);
    shaper.set_arm_capability(1e-12, 1e-12);  // never below the floor
    CHECK(shaper.accel_bound_mps2() == ctl::kPathCapabilityFloor * p.accel_max_mps2);
    CHECK(shaper.accel_normal_bound_mps2() == ctl::kPathCapabilityFloor * p.accel_normal_max_mps2);
    for (const double unknown : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(),
                                 std::numeric_limits<double>::infinity()}) {
      shaper.set_arm_capability(0.7, 0.7);
      shaper.set_arm_capability(unknown, unknown);
      CHECK(shaper.accel_bound_mps2() == p.accel_max_mps2);
      CHECK(shaper.accel_normal_bound_mps2() == p.accel_normal_max_mps2);
    }
  }
  SECTION("on a figure-eight the reference never accelerates beyond the capability") {
    // Under the law the eight asks for tangential accelerations up to about 2.4 m/s^2; with a
    // capability of 0.8 m/s^2 the reference stays within it on every tick (finite differences of
    // its arc position, an independent oracle of its accel state). Below about 0.6 m/s^2 the lag
    // bound cannot be kept with that acceleration and its hard clamp acts (flagged).
    const double cap = 0.8;
    const std::vector<Vec2> v_op = constant_speed(figure_eight(2.0), kSpeed);
    PathShaper free_shaper(p);
    PathShaper capped(p);
    Vec2 cf{0.0, 0.0};
    Vec2 cc{0.0, 0.0};
    std::vector<double> sig_f;
    std::vector<double> sig_c;
    std::vector<bool> clamped;
    for (const Vec2& v : v_op) {
      capped.set_arm_capability(cap, cap);
      const PathOutput of = free_shaper.step(v.x, v.y, cf.x, cf.y, kDt);
      const PathOutput oc = capped.step(v.x, v.y, cc.x, cc.y, kDt);
      cf.x += of.vx_mps * kDt;
      cf.y += of.vy_mps * kDt;
      cc.x += oc.vx_mps * kDt;
      cc.y += oc.vy_mps * kDt;
      sig_f.push_back(of.sigma_m);
      sig_c.push_back(oc.sigma_m);
      clamped.push_back((oc.flags & ctl::kPathPositionClamped) != 0U);
      CHECK(std::abs(oc.accel_mps2) <= cap + 1e-12);
      CHECK(oc.lag_m <= p.lag_max_m + 1e-12);
    }
    std::size_t n_clamped = 0;
    // A hard lag clamp (flagged) moves sigma whatever the bounds (the lag bound wins): those ticks
    // of the capped run are counted apart.
    const auto max_accel = [&clamped, &n_clamped](const std::vector<double>& sig, bool skip) {
      double worst = 0.0;
      for (std::size_t k = 2; k < sig.size(); ++k) {
        if (skip && (clamped[k] || clamped[k - 1])) {
          ++n_clamped;
          continue;
        }
        const double a = (sig[k] - 2.0 * sig[k - 1] + sig[k - 2]) / (kDt * kDt);
        worst = std::max(worst, std::abs(a));
      }
      return worst;
    };
    const double a_free = max_accel(sig_f, false);
    const double a_capped = max_accel(sig_c, true);
    INFO("max |d2 sigma/dt2|: free " << a_free << " m/s^2, capped " << a_capped << " m/s^2 ("
                                     << n_clamped << " of " << sig_c.size()
                                     << " ticks near a hard clamp)");
    CHECK(n_clamped == 0U);     // feasible at this capability: the lag bound never overrides it
    CHECK(a_free > 2.0 * cap);  // the law asks for more than the capability...
    CHECK(a_capped <= cap * (1.0 + 1e-6) + 1e-9);  // ...and the capped reference never does it
  }
}

TEST_CASE("the executed ellipse follows the two-thirds power law", "[path_shaping]") {
  const PathParams p;
  const Run r = run(constant_speed(ellipse(4.0), kSpeed), p);
  const auto lap = static_cast<std::size_t>(ellipse(1.0).length() / (kSpeed * kDt));
  const double beta_in = beta_of(r.op, lap, r.moving_ticks);
  const double beta = beta_of(r.cmd, lap, r.moving_ticks);
  INFO("input beta " << beta_in << ", executed beta " << beta);
  CHECK(std::abs(beta_in) < 0.02);  // the operator's constant speed: beta ~ 0
  CHECK(beta == Approx(-1.0 / 3.0).margin(0.02));
  // Mean speed kept: the reference covers the operator's path in the operator's time + lag.
  const PathOutput& last = r.out.back();
  CHECK(last.lag_m <= p.lag_max_m);
  CHECK(last.sigma_m / last.s_op_m > 0.9);
}

TEST_CASE("an input that already follows the law is left nearly alone", "[path_shaping]") {
  const PathParams p;
  const std::vector<Vec2> v = harmonic_ellipse(0.13, 0.065, 4.0, 4.0);
  const Run r = run(v, p);
  const auto lap = static_cast<std::size_t>(4.0 / kDt);
  const double beta_in = beta_of(r.op, lap, r.moving_ticks);
  const double beta = beta_of(r.cmd, lap, r.moving_ticks);
  INFO("input beta " << beta_in << ", executed beta " << beta);
  CHECK(beta_in == Approx(-1.0 / 3.0).margin(0.01));
  CHECK(beta == Approx(beta_in).margin(0.03));
}

TEST_CASE("a straight constant-speed stroke passes unchanged", "[path_shaping]") {
  const PathParams p;
  const Run r = run(constant_speed(line(0.8), kSpeed), p);
  double worst = 0.0;
  double worst_dir = 0.0;
  for (std::size_t k = static_cast<std::size_t>(1.0 / kDt); k < r.moving_ticks; ++k) {
    const double vx = (r.cmd[k].x - r.cmd[k - 1].x) / kDt;
    const double vy = (r.cmd[k].y - r.cmd[k - 1].y) / kDt;
    worst = std::max(worst, std::abs(std::hypot(vx, vy) - kSpeed));
    worst_dir = std::max(worst_dir, std::abs(vx * 0.6 - vy * 0.8) / std::hypot(vx, vy));
  }
  INFO("worst speed error " << worst << " m/s, direction error " << worst_dir);
  CHECK(worst < 1e-3 * kSpeed);
  CHECK(worst_dir < 1e-9);
}

// Response of the path smoothing to a lateral wiggle of wavelength lambda along a straight
// stroke: the triangle of half-width m (weights m+1-|j| over samples h apart) has the gain
// (sin((m+1)kh/2) / ((m+1) sin(kh/2)))^2 at k = 2 pi/lambda; the shaper blends the triangles of
// m and m+1 samples by the fractional part of its half-width.
double triangle_gain(double half_width_samples, double lambda_m) {
  const double h = ctl::kPathSampleSpacingM;
  const double k = 2.0 * kPi / lambda_m;
  const auto gain = [&](double m) {
    const double g = std::sin((m + 1.0) * k * h / 2.0) / ((m + 1.0) * std::sin(k * h / 2.0));
    return g * g;
  };
  const double m = std::floor(half_width_samples);
  const double f = half_width_samples - m;
  return (1.0 - f) * gain(m) + f * gain(m + 1.0);
}

TEST_CASE("the path smoothing removes a tremor from the reference's path as its kernel predicts",
          "[path_shaping]") {
  // A straight stroke along x at 0.16 m/s with a lateral tremor of 64 um (the study's tremor
  // size) at 8, 10 and 12 Hz: the reference's lateral excursion, once steady, against the
  // kernel's closed-form gain at that wavelength; with the smoothing off the tremor passes.
  for (const double f_hz : {8.0, 10.0, 12.0}) {
    for (const bool on : {true, false}) {
      PathParams p;
      if (!on) {
        p.smoothing_s = 0.0;
      }
      PathShaper shaper(p);
      const double a_m = 64e-6;
      const double w = 2.0 * kPi * f_hz;
      Vec2 cmd{0.0, 0.0};
      double worst = 0.0;
      for (int k = 0; k < static_cast<int>(4.0 / kDt); ++k) {
        const double t0 = kDt * k;
        const double vy = a_m * (std::sin(w * (t0 + kDt)) - std::sin(w * t0)) / kDt;
        const PathOutput o = shaper.step(kSpeed, vy, cmd.x, cmd.y, kDt);
        cmd.x += o.vx_mps * kDt;
        cmd.y += o.vy_mps * kDt;
        if (t0 >= 1.5) {  // the reference in the steady part (final samples)
          worst = std::max(worst, std::abs(o.ref_y_m));
        }
      }
      // Half-width: smoothing_s of travel each side (the tremor adds < 1e-3 to the arc speed).
      const double expected =
          on ? triangle_gain(p.smoothing_s * kSpeed / ctl::kPathSampleSpacingM, kSpeed / f_hz)
             : 1.0;
      INFO(f_hz << " Hz, smoothing " << (on ? "on" : "off") << ": lateral excursion " << worst / a_m
                << " of the tremor, kernel gain " << expected);
      CHECK(worst / a_m == Approx(expected).margin(0.02));
    }
  }
}

TEST_CASE("the path smoothing keeps a reversal's tip and both ends of a stroke", "[path_shaping]") {
  // Out 50 mm along x, back at once (the stick through the reversal without a stop), then
  // centred: the reference gets as close to the tip as without the smoothing (the kernel
  // narrows where the path folds; the ticks sample the reference 1.3 mm apart either way), and
  // the arm holds at the operator's end point.
  std::vector<Vec2> v(static_cast<std::size_t>(0.05 / (kSpeed * kDt)), Vec2{kSpeed, 0.0});
  v.resize(2 * v.size(), Vec2{-kSpeed, 0.0});
  double tip[2] = {0.0, 0.0};
  for (const bool on : {true, false}) {
    PathParams p;
    if (!on) {
      p.smoothing_s = 0.0;
    }
    const Run r = run(v, p, static_cast<std::size_t>(2.0 / kDt));
    for (const PathOutput& o : r.out) {
      tip[on ? 0 : 1] = std::max(tip[on ? 0 : 1], o.ref_x_m);
      CHECK(std::abs(o.ref_y_m) < 1e-12);  // on the operator's line
    }
    CHECK(std::hypot(r.cmd.back().x - r.op.back().x, r.cmd.back().y - r.op.back().y) < 1e-4);
    CHECK((r.out.back().flags & ctl::kPathIdle) != 0u);
  }
  INFO("farthest point of the reference: smoothed " << tip[0] * 1e3 << " mm, unsmoothed "
                                                    << tip[1] * 1e3 << " mm, the tip 50 mm");
  CHECK(tip[0] >= tip[1] - 1e-4);
  CHECK(tip[1] <= 0.05 + 1e-9);  // never beyond the operator's path
}

TEST_CASE("a centred stick finishes the buffered lag smoothly and holds", "[path_shaping]") {
  const PathParams p;
  for (const bool abrupt : {true, false}) {
    std::vector<Vec2> v = constant_speed(ellipse(1.0), kSpeed);
    v.resize(static_cast<std::size_t>(2.3 / kDt));
    if (!abrupt) {  // a 0.1 s release ramp
      for (std::size_t i = 0; i < 12; ++i) {
        const double w = 1.0 - static_cast<double>(i + 1) / 13.0;
        v.push_back({v.back().x * w / (w + 1.0 / 13.0), v.back().y * w / (w + 1.0 / 13.0)});
      }
    }
    const std::size_t release = v.size();
    const Run r = run(v, p, static_cast<std::size_t>(2.0 / kDt));
    INFO((abrupt ? "abrupt" : "ramped") << " release");
    const PathOutput& at_release = r.out[release - 1];
    const double braking = at_release.speed_mps * at_release.speed_mps / (2.0 * p.accel_max_mps2);
    double travel = 0.0;
    double worst_a = 0.0;
    double worst_j = 0.0;
    std::size_t idle_at = 0;
    for (std::size_t k = release; k < r.out.size(); ++k) {
      travel += std::hypot(r.cmd[k].x - r.cmd[k - 1].x, r.cmd[k].y - r.cmd[k - 1].y);
      const double a = (r.out[k].speed_mps - r.out[k - 1].speed_mps) / kDt;
      const double a_prev = (r.out[k - 1].speed_mps - r.out[k - 2].speed_mps) / kDt;
      worst_a = std::max(worst_a, std::abs(a));
      worst_j = std::max(worst_j, std::abs(a - a_prev) / kDt);
      if (idle_at == 0 && (r.out[k].flags & ctl::kPathIdle) != 0u) {
        idle_at = k;
      }
    }
    INFO("lag at release " << at_release.lag_m * 1e3 << " mm, travel " << travel * 1e3 << " mm, a "
                           << worst_a << ", j " << worst_j << ", idle after "
                           << static_cast<double>(idle_at - release) * kDt << " s");
    CHECK(travel <= at_release.lag_m + braking + 1e-4);
    CHECK(worst_a <= p.accel_max_mps2 * (1.0 + 1e-9));
    CHECK(worst_j <= p.jerk_max_mps3 * (1.0 + 1e-9));
    REQUIRE(idle_at > 0);
    CHECK(static_cast<double>(idle_at - release) * kDt < 1.0);
    // Holds at the operator's end point.
    const Vec2 end = r.op.back();
    CHECK(std::hypot(r.cmd.back().x - end.x, r.cmd.back().y - end.y) < 1e-4);
    for (std::size_t k = idle_at + 1; k < r.out.size(); ++k) {
      CHECK(std::hypot(r.out[k].vx_mps, r.out[k].vy_mps) < 1e-3);
    }
  }
}

TEST_CASE("the next stroke starts a new buffer at the current TCP", "[path_shaping]") {
  const PathParams p;
  PathShaper s(p);
  // A short stroke, finished.
  for (int k = 0; k < 50; ++k) {
    (void)s.step(0.1, 0.0, 0.0, 0.0, kDt);
  }
  for (int k = 0; k < 200 && !s.idle(); ++k) {
    (void)s.step(0.0, 0.0, 0.0, 0.0, kDt);
  }
  REQUIRE(s.idle());
  // The TCP is elsewhere now (say the limits held it back): the new buffer starts there.
  const PathOutput o = s.step(0.0, 0.1, 0.3, -0.2, kDt);
  CHECK((o.flags & ctl::kPathStrokeStart) != 0u);
  CHECK(o.op_x_m == Approx(0.3).margin(1e-12));
  CHECK(o.op_y_m == Approx(-0.2 + 0.1 * kDt).margin(1e-12));
  CHECK(o.sigma_m < 0.1 * kDt * 0.1);  // at most a fraction of the operator's first step
  CHECK(o.ref_x_m == Approx(0.3).margin(1e-12));
  CHECK(o.ref_y_m == Approx(-0.2 + o.sigma_m).margin(1e-12));
}

TEST_CASE("reset and rejected input drop the buffer and give zero", "[path_shaping]") {
  const PathParams p;
  PathShaper s(p);
  for (int k = 0; k < 100; ++k) {
    (void)s.step(0.1, 0.05, 0.001 * k, 0.0, kDt);
  }
  REQUIRE_FALSE(s.idle());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (const Vec2 bad : {Vec2{nan, 0.0}, Vec2{0.0, inf}, Vec2{5.0, 0.0}}) {
    const PathOutput o = s.step(bad.x, bad.y, 0.0, 0.0, kDt);
    CHECK((o.flags & ctl::kPathInputRejected) != 0u);
    CHECK(o.vx_mps == 0.0);
    CHECK(o.vy_mps == 0.0);
    CHECK(s.idle());
    // Idle after a fault: no hold point, zero output while centred.
    const PathOutput z = s.step(0.0, 0.0, 0.2, 0.2, kDt);
    CHECK(z.vx_mps == 0.0);
    CHECK(z.vy_mps == 0.0);
    (void)s.step(0.1, 0.0, 0.0, 0.0, kDt);
  }
  const PathOutput bad_dt = s.step(0.1, 0.0, 0.0, 0.0, nan);
  CHECK((bad_dt.flags & ctl::kPathInputRejected) != 0u);
  (void)s.step(0.1, 0.0, 0.0, 0.0, kDt);
  s.reset();
  CHECK(s.idle());
  const PathOutput z = s.step(0.0, 0.0, 0.1, 0.1, kDt);
  CHECK(z.vx_mps == 0.0);
  CHECK(z.vy_mps == 0.0);
}

TEST_CASE("fuzzed operator input: finite, bounded, never ahead, no allocation",
          "[path_shaping][alloc]") {
  PathParams p;
  PathShaper s(p);
  std::mt19937_64 rng(20240518);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double out_max = p.speed_max_mps + p.feedback_max_mps + 1e-9;
  Vec2 cmd{0.0, 0.0};
  Vec2 v{0.0, 0.0};
  long hold = 0;
  long nan_left = 0;
  std::size_t bad_output = 0;
  std::size_t ahead = 0;
  std::size_t over_lag = 0;
  std::size_t strokes = 0;
  double worst_speed = 0.0;
  cr10::test::AllocationScope scope;
  for (long k = 0; k < 1000000; ++k) {
    if (--hold <= 0) {
      const double pick = u(rng);
      hold = 1 + static_cast<long>(u(rng) * 100.0);
      if (pick < 0.2) {
        v = {0.0, 0.0};  // centred
      } else if (pick < 0.3) {
        v = {-v.x, -v.y};  // reversal: a cusp in the path
      } else if (pick < 0.35) {
        hold = 1;  // zero-length stroke: one tick out of the deadband
        v = {0.005, 0.0};
      } else if (pick < 0.37) {
        nan_left = 1 + static_cast<long>(u(rng) * 5.0);
      } else {
        const double a = 2.0 * kPi * u(rng);
        const double m = 0.3 * u(rng);
        v = {m * std::cos(a), m * std::sin(a)};
      }
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const bool burst = nan_left > 0;
    if (burst) {
      --nan_left;
    }
    const double dt = kDt * (0.5 + u(rng));  // jitter, also outside the guard now and then
    const PathOutput o = s.step(burst ? nan : v.x, v.y, cmd.x, cmd.y, dt);
    if ((o.flags & ctl::kPathStrokeStart) != 0u) {
      ++strokes;
    }
    if (!std::isfinite(o.vx_mps) || !std::isfinite(o.vy_mps) || !std::isfinite(o.sigma_m) ||
        !std::isfinite(o.lag_s) || std::hypot(o.vx_mps, o.vy_mps) > out_max) {
      ++bad_output;
    }
    worst_speed = std::max(worst_speed, std::hypot(o.vx_mps, o.vy_mps));
    if (o.sigma_m > o.s_op_m) {
      ++ahead;
    }
    if (o.lag_m > p.lag_max_m + 1e-12 || o.lag_s > p.lag_max_s + 1e-9) {
      ++over_lag;
    }
    // The TCP follows with a slow servo (30 % of the command), and is kept on the table.
    cmd.x = std::clamp(cmd.x + 0.7 * o.vx_mps * dt, -1.0, 1.0);
    cmd.y = std::clamp(cmd.y + 0.7 * o.vy_mps * dt, -1.0, 1.0);
  }
  const std::size_t allocations = scope.allocations();
  INFO("strokes " << strokes << ", worst output speed " << worst_speed);
  CHECK(allocations == 0u);
  CHECK(bad_output == 0u);
  CHECK(ahead == 0u);
  CHECK(over_lag == 0u);
  CHECK(strokes > 1000u);
}

// The measured choice of the default plan: at the default bounds the horizon plan yields earlier
// and more often than the bare law, so it is never closer to -1/3 (they tie at looser bounds).
TEST_CASE("the bare law is at least as close to -1/3 as the horizon plan", "[path_shaping]") {
  struct Case {
    const char* name;
    std::vector<Vec2> v;
    std::size_t skip;
  };
  const std::vector<Case> cases = {
      {"ellipse", constant_speed(ellipse(4.0), kSpeed), 490},
      {"figure-eight", constant_speed(figure_eight(2.0), kSpeed), 375},
      {"sine", constant_speed(sine(4.0), kSpeed), 250},
  };
  for (const Case& c : cases) {
    const Figures bare = figures(c.v, with_plan(PathPlan::kBareLaw), c.skip);
    const Figures plan = figures(c.v, with_plan(PathPlan::kHorizon), c.skip);
    INFO(c.name << ": bare " << bare.beta << ", horizon " << plan.beta);
    CHECK(std::abs(bare.beta + 1.0 / 3.0) <= std::abs(plan.beta + 1.0 / 3.0) + 0.005);
  }
}

// Not run by default: prints the figures of the report (beta per shape and plan, path error,
// lag) and the lag-bound curve. `test_path_shaping "[.figures]" -s`
TEST_CASE("figures: beta and fidelity per shape, plan and lag bound", "[.figures]") {
  struct Case {
    const char* name;
    std::vector<Vec2> v;
    std::size_t skip;
  };
  const std::vector<Case> cases = {
      {"ellipse", constant_speed(ellipse(4.0), kSpeed), 490},
      {"figure-eight", constant_speed(figure_eight(2.0), kSpeed), 375},
      {"sine", constant_speed(sine(4.0), kSpeed), 250},
      {"harmonic", harmonic_ellipse(0.13, 0.065, 4.0, 4.0), 500},
  };
  for (const double scale : {0.4, 0.6, 1.0, 1.5, 2.0}) {
    for (const PathPlan plan : {PathPlan::kBareLaw, PathPlan::kHorizon}) {
      PathParams p = with_plan(plan);
      p.lag_max_m *= scale;
      p.lag_max_s *= scale;
      for (const Case& c : cases) {
        const Figures f = figures(c.v, p, c.skip);
        std::printf(
            "lag %5.1f mm %4.2f s  %-8s %-13s beta %+.3f  err mean %.2f max %.2f mm  "
            "max lag %5.1f mm %.3f s\n",
            p.lag_max_m * 1e3, p.lag_max_s, ctl::to_string(plan), c.name, f.beta,
            f.err.mean_m * 1e3, f.err.max_m * 1e3, f.max_lag_m * 1e3, f.max_lag_s);
      }
    }
  }
  CHECK(true);
}
