// Unit tests of the shaping core: guards, modes, numerical robustness, real-time properties.
// The power-law bars on the executed path live in tests/unit/analysis/test_shaping_beta.cpp.
#include <catch2/catch.hpp>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "alloc_counter.hpp"
#include "control/shaping.hpp"

namespace {

using cr10::control::Shaper;
using cr10::control::ShapingMode;
using cr10::control::ShapingOutput;
using cr10::control::ShapingParams;
namespace ctl = cr10::control;

constexpr std::array<ShapingMode, 3> kModes = {ShapingMode::kDirect, ShapingMode::kPaper,
                                               ShapingMode::kHumanized};
constexpr double kDt = 0.004;

template <typename T>
ShapingParams<T> params_for(ShapingMode mode) {
  ShapingParams<T> p = ctl::default_shaping_params<T>();
  p.mode = mode;
  return p;
}

// Operator drawing a circle at constant speed: V = v0 (-sin wt, cos wt).
struct Circle {
  double speed = 0.6;
  double omega = 2.0;
  [[nodiscard]] double vx(double t) const { return -speed * std::sin(omega * t); }
  [[nodiscard]] double vy(double t) const { return speed * std::cos(omega * t); }
};

double norm(double x, double y) {
  return std::hypot(x, y);
}

}  // namespace

TEST_CASE("shaping mode names round-trip and unknown names are refused", "[shaping]") {
  for (ShapingMode m : kModes) {
    ShapingMode parsed = ShapingMode::kDirect;
    REQUIRE(ctl::parse_shaping_mode(ctl::to_string(m), parsed));
    CHECK(parsed == m);
  }
  ShapingMode out = ShapingMode::kPaper;
  CHECK_FALSE(ctl::parse_shaping_mode("Humanized", out));
  CHECK_FALSE(ctl::parse_shaping_mode("", out));
  CHECK(out == ShapingMode::kPaper);
  CHECK(std::string(ctl::to_string(ShapingMode::kHumanized)) == "humanized");
}

TEST_CASE("default parameters are valid and each bad field is named by validate", "[shaping]") {
  CHECK(ctl::default_shaping_params<double>().validate() == nullptr);
  CHECK(ctl::default_shaping_params<float>().validate() == nullptr);
  CHECK(ctl::default_shaping_params<double>().mode == ShapingMode::kHumanized);

  struct Case {
    const char* field;
    void (*mutate)(ShapingParams<double>&);
  };
  const std::vector<Case> cases = {
      {"alpha", [](ShapingParams<double>& p) { p.alpha = 0.0; }},
      {"alpha", [](ShapingParams<double>& p) { p.alpha = 1.5; }},
      {"alpha",
       [](ShapingParams<double>& p) { p.alpha = std::numeric_limits<double>::quiet_NaN(); }},
      {"accel_tau_s", [](ShapingParams<double>& p) { p.accel_tau_s = -0.01; }},
      {"accel_tau_s", [](ShapingParams<double>& p) { p.accel_tau_s = 0.6; }},
      {"tau_ref_s", [](ShapingParams<double>& p) { p.tau_ref_s = 0.1; }},
      {"ref_prior_path_units", [](ShapingParams<double>& p) { p.ref_prior_path_units = 0.0; }},
      {"gain_accel_max", [](ShapingParams<double>& p) { p.gain_accel_max = -1.0; }},
      {"deadband", [](ShapingParams<double>& p) { p.deadband = 0.0; }},
      {"curvature_min", [](ShapingParams<double>& p) { p.curvature_min = -1.0; }},
      {"curvature_max", [](ShapingParams<double>& p) { p.curvature_max = 0.01; }},
      {"curvature_ref", [](ShapingParams<double>& p) { p.curvature_ref = 1e6; }},
      {"gain_min", [](ShapingParams<double>& p) { p.gain_min = 1.2; }},
      {"gain_max", [](ShapingParams<double>& p) { p.gain_max = 0.5; }},
      {"gain_rate_max", [](ShapingParams<double>& p) { p.gain_rate_max = 0.0; }},
      {"speed_max", [](ShapingParams<double>& p) { p.speed_max = -1.0; }},
      {"tau_k_s", [](ShapingParams<double>& p) { p.tau_k_s = -0.1; }},
      {"dt_min_s", [](ShapingParams<double>& p) { p.dt_min_s = 0.0; }},
      {"dt_max_s", [](ShapingParams<double>& p) { p.dt_max_s = p.dt_min_s; }},
      {"input_limit",
       [](ShapingParams<double>& p) { p.input_limit = std::numeric_limits<double>::quiet_NaN(); }},
  };
  for (const Case& c : cases) {
    ShapingParams<double> p = ctl::default_shaping_params<double>();
    c.mutate(p);
    const char* reason = p.validate();
    INFO("field " << c.field);
    REQUIRE(reason != nullptr);
    CHECK(std::string(reason).rfind(c.field, 0) == 0);
  }
}

TEST_CASE("invalid parameters are refused by set_params and give zero output", "[shaping]") {
  ShapingParams<double> bad = ctl::default_shaping_params<double>();
  bad.alpha = -1.0;
  Shaper<double> shaper(bad);
  const ShapingOutput<double> o = shaper.step(0.5, 0.2, kDt);
  CHECK(o.vx == 0.0);
  CHECK(o.vy == 0.0);
  CHECK((o.flags & ctl::kShapeInputRejected) != 0u);

  Shaper<double> good(ctl::default_shaping_params<double>());
  CHECK_FALSE(good.set_params(bad));
  CHECK(good.params().alpha == ctl::default_shaping_params<double>().alpha);
  ShapingParams<double> other = ctl::default_shaping_params<double>();
  other.mode = ShapingMode::kPaper;
  CHECK(good.set_params(other));
  CHECK(good.params().mode == ShapingMode::kPaper);
}

TEST_CASE("direct mode passes the operator velocity through unchanged", "[shaping]") {
  Shaper<double> shaper(params_for<double>(ShapingMode::kDirect));
  const Circle c;
  for (int k = 0; k < 1000; ++k) {
    const double t = k * kDt;
    const ShapingOutput<double> o = shaper.step(c.vx(t), c.vy(t), kDt);
    REQUIRE(o.vx == c.vx(t));
    REQUIRE(o.vy == c.vy(t));
    REQUIRE(o.gain == 1.0);
  }
}

TEST_CASE("a steady circle settles to the law's gain in paper and humanized mode", "[shaping]") {
  // Circle of radius v/w: C = w/v. Humanized (s_bar = |V| at steady speed): g = (C/C_ref)^(-1/2);
  // paper: g = (C/C_ref)^(-1/3).
  const Circle c;
  const double curvature = c.omega / c.speed;
  for (ShapingMode m : {ShapingMode::kPaper, ShapingMode::kHumanized}) {
    ShapingParams<double> p = params_for<double>(m);
    p.curvature_ref_adaptive = false;  // the fixed-C_ref law; the adaptive one is tested below
    Shaper<double> shaper(p);
    ShapingOutput<double> o{};
    for (int k = 0; k < 2500; ++k) {
      const double t = k * kDt;
      o = shaper.step(c.vx(t), c.vy(t), kDt);
    }
    const double expected = m == ShapingMode::kPaper ? std::cbrt(p.curvature_ref / curvature)
                                                     : std::sqrt(p.curvature_ref / curvature);
    INFO("mode " << ctl::to_string(m));
    // The EMA lag rotates a_hat slightly; a 2 % band covers it at alpha = 0.15, 4 ms.
    CHECK(o.curvature == Approx(curvature).epsilon(0.02));
    CHECK(o.gain == Approx(expected).epsilon(0.02));
    CHECK(norm(o.vx, o.vy) == Approx(expected * c.speed).epsilon(0.02));
  }
}

TEST_CASE("a released stick gives zero output in the same sample in every mode", "[shaping]") {
  const Circle c{0.9, 3.0};
  for (ShapingMode m : kModes) {
    {
      Shaper<double> shaper(params_for<double>(m));
      for (int k = 0; k < 600; ++k) {
        const double t = k * kDt;
        const ShapingOutput<double> o = shaper.step(c.vx(t), c.vy(t), kDt);
        REQUIRE(norm(o.vx, o.vy) > 0.0);
      }
      const ShapingOutput<double> stop = shaper.step(0.0, 0.0, kDt);
      INFO("mode " << ctl::to_string(m));
      CHECK(stop.vx == 0.0);
      CHECK(stop.vy == 0.0);
      CHECK((stop.flags & ctl::kShapeDeadband) != 0u);
      // Stays stopped while released, whatever dt does.
      for (double dt : {kDt, 0.0, 1.0}) {
        const ShapingOutput<double> again = shaper.step(0.0, 0.0, dt);
        CHECK(norm(again.vx, again.vy) == 0.0);
      }
    }
    // Same for float.
    Shaper<float> shaper_f(params_for<float>(m));
    for (int k = 0; k < 600; ++k) {
      const double t = k * kDt;
      (void)shaper_f.step(static_cast<float>(c.vx(t)), static_cast<float>(c.vy(t)), 0.004f);
    }
    const ShapingOutput<float> stop_f = shaper_f.step(0.0f, 0.0f, 0.004f);
    CHECK(stop_f.vx == 0.0f);
    CHECK(stop_f.vy == 0.0f);
  }
}

TEST_CASE("a straight line and a sharp reversal stay bounded by speed_max", "[shaping]") {
  for (ShapingMode m : kModes) {
    ShapingParams<double> p = params_for<double>(m);
    p.speed_max = 1.2;
    Shaper<double> shaper(p);
    INFO("mode " << ctl::to_string(m));
    double peak = 0.0;
    // Straight line at full stick diagonal (C -> 0: the gain goes to its clamp).
    for (int k = 0; k < 500; ++k) {
      const ShapingOutput<double> o = shaper.step(1.0, 1.0, kDt);
      REQUIRE(std::isfinite(o.vx));
      REQUIRE(std::isfinite(o.vy));
      REQUIRE(std::isfinite(o.gain));
      peak = std::max(peak, norm(o.vx, o.vy));
      // 0 only on the first sample after a reset (no acceleration known yet).
      REQUIRE((o.curvature >= p.curvature_min || (k == 0 && o.curvature == 0.0)));
    }
    // Reversal within one sample, then back and forth every sample (a chattering stick).
    for (int k = 0; k < 500; ++k) {
      const double s = (k % 2 == 0) ? -1.0 : 1.0;
      const ShapingOutput<double> o = shaper.step(0.9 * s, -0.4 * s, kDt);
      REQUIRE(std::isfinite(o.vx));
      REQUIRE(std::isfinite(o.vy));
      peak = std::max(peak, norm(o.vx, o.vy));
      REQUIRE(o.curvature <= p.curvature_max);
    }
    CHECK(peak <= p.speed_max * (1.0 + 1e-12));
    CHECK(peak > 0.0);
  }
}

TEST_CASE("stop-and-go restarts exactly like a fresh shaper, without an output spike",
          "[shaping]") {
  for (ShapingMode m : kModes) {
    const ShapingParams<double> p = params_for<double>(m);
    Shaper<double> shaper(p);
    Shaper<double> fresh(p);
    const Circle c{0.7, 2.5};
    for (int k = 0; k < 750; ++k) {
      const double t = k * kDt;
      (void)shaper.step(c.vx(t), c.vy(t), kDt);
    }
    for (int k = 0; k < 100; ++k) {
      (void)shaper.step(0.0, 0.0, kDt);
    }
    INFO("mode " << ctl::to_string(m));
    double prev_gain = 1.0;
    for (int k = 0; k < 500; ++k) {
      const double t = 1.3 + k * kDt;
      const ShapingOutput<double> a = shaper.step(c.vx(t), c.vy(t), kDt);
      const ShapingOutput<double> b = fresh.step(c.vx(t), c.vy(t), kDt);
      REQUIRE(a.vx == b.vx);
      REQUIRE(a.vy == b.vy);
      if (k == 0) {
        // The restart sample is never amplified: the gain starts from 1.
        CHECK(norm(a.vx, a.vy) <= norm(c.vx(t), c.vy(t)) * (1.0 + 1e-12));
      } else {
        REQUIRE(std::abs(a.gain - prev_gain) <= p.gain_rate_max * kDt * (1.0 + 1e-9));
      }
      prev_gain = a.gain;
    }
  }
}

TEST_CASE("the gain never moves faster than gain_rate_max on a noisy stick", "[shaping]") {
  std::mt19937 rng(20240611u);
  std::normal_distribution<double> noise(0.0, 0.05);
  const Circle c{0.6, 2.0};
  for (ShapingMode m : {ShapingMode::kPaper, ShapingMode::kHumanized}) {
    ShapingParams<double> p = params_for<double>(m);
    p.speed_max = 10.0;  // no cap, so the reported gain is the rate-limited state
    Shaper<double> shaper(p);
    double prev = 1.0;
    std::size_t limited = 0;
    for (int k = 0; k < 5000; ++k) {
      const double t = k * kDt;
      const ShapingOutput<double> o = shaper.step(c.vx(t) + noise(rng), c.vy(t) + noise(rng), kDt);
      REQUIRE((o.flags & ctl::kShapeDeadband) == 0u);
      REQUIRE(std::abs(o.gain - prev) <= p.gain_rate_max * kDt * (1.0 + 1e-9));
      limited += (o.flags & ctl::kShapeGainRateLimited) != 0u ? 1u : 0u;
      prev = o.gain;
    }
    INFO("mode " << ctl::to_string(m) << ", rate-limited samples " << limited);
    CHECK(limited > 0u);  // the noise is strong enough that the limiter has work to do
  }
}

TEST_CASE("dt outside its range is clamped and a non-finite dt is rejected", "[shaping]") {
  Shaper<double> shaper(ctl::default_shaping_params<double>());
  CHECK((shaper.step(0.5, 0.0, kDt).flags & ctl::kShapeDtClamped) == 0u);
  for (double dt : {0.0, -1.0, 1e-9, 10.0, 1e300}) {
    const ShapingOutput<double> o = shaper.step(0.5, 0.1, dt);
    INFO("dt " << dt);
    CHECK((o.flags & ctl::kShapeDtClamped) != 0u);
    CHECK(std::isfinite(o.vx));
  }
  for (double dt :
       {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    const ShapingOutput<double> o = shaper.step(0.5, 0.1, dt);
    CHECK((o.flags & ctl::kShapeInputRejected) != 0u);
    CHECK(o.vx == 0.0);
    CHECK(o.vy == 0.0);
  }
}

TEST_CASE("out-of-range and non-finite inputs give a zero command and the fault flag",
          "[shaping]") {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (ShapingMode m : kModes) {
    Shaper<double> shaper(params_for<double>(m));
    for (const auto& v : std::vector<std::array<double, 2>>{
             {nan, 0.1}, {0.1, nan}, {inf, 0.0}, {0.0, -inf}, {1.6, 0.0}, {0.0, -1e30}}) {
      (void)shaper.step(0.5, 0.5, kDt);
      const ShapingOutput<double> o = shaper.step(v[0], v[1], kDt);
      CHECK(o.vx == 0.0);
      CHECK(o.vy == 0.0);
      CHECK((o.flags & ctl::kShapeInputRejected) != 0u);
    }
  }
}

template <typename T>
void fuzz_mode(ShapingMode mode, std::uint32_t seed) {
  ShapingParams<T> p = params_for<T>(mode);
  Shaper<T> shaper(p);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, 9);
  std::uniform_real_distribution<double> stick(-1.6, 1.6);
  std::uniform_real_distribution<double> dt_normal(0.001, 0.02);
  const std::array<double, 8> specials = {std::numeric_limits<double>::quiet_NaN(),
                                          std::numeric_limits<double>::infinity(),
                                          -std::numeric_limits<double>::infinity(),
                                          1e30,
                                          -1e30,
                                          1e-30,
                                          0.0,
                                          std::numeric_limits<double>::denorm_min()};
  const std::array<double, 7> dt_specials = {
      0.0, -0.004, -1e9, 1e9, 1e-12, std::numeric_limits<double>::quiet_NaN(), 1e300};
  std::uniform_int_distribution<std::size_t> pick_special(0, specials.size() - 1);
  std::uniform_int_distribution<std::size_t> pick_dt(0, dt_specials.size() - 1);
  double vx = 0.3;
  double vy = 0.2;
  const T slack = std::is_same_v<T, float> ? T(1e-5) : T(1e-12);
  for (int k = 0; k < 100000; ++k) {
    const int r = pick(rng);
    if (r == 0) {
      vx = specials[pick_special(rng)];
    } else if (r == 1) {
      vy = specials[pick_special(rng)];
    } else if (r < 5) {
      vx = stick(rng);
      vy = stick(rng);
    } else {
      // Smooth-ish wandering so the curvature path is exercised too.
      vx = std::isfinite(vx) && std::abs(vx) < 1.5 ? vx + 0.05 * (stick(rng)) : 0.5;
      vy = std::isfinite(vy) && std::abs(vy) < 1.5 ? vy + 0.05 * (stick(rng)) : -0.5;
    }
    const double dt = pick(rng) == 0 ? dt_specials[pick_dt(rng)] : dt_normal(rng);
    const ShapingOutput<T> o =
        shaper.step(static_cast<T>(vx), static_cast<T>(vy), static_cast<T>(dt));
    REQUIRE(std::isfinite(o.vx));
    REQUIRE(std::isfinite(o.vy));
    REQUIRE(std::isfinite(o.gain));
    REQUIRE(std::isfinite(o.curvature));
    REQUIRE(std::hypot(o.vx, o.vy) <= p.speed_max * (T(1) + slack));
    REQUIRE(o.gain >= T(0));
    REQUIRE(o.gain <= p.gain_max * (T(1) + slack));
    if ((o.flags & (ctl::kShapeInputRejected | ctl::kShapeDeadband)) != 0u) {
      REQUIRE(o.vx == T(0));
      REQUIRE(o.vy == T(0));
    } else {
      REQUIRE((o.curvature >= p.curvature_min || o.curvature == T(0)));
      REQUIRE(o.curvature <= p.curvature_max);
      REQUIRE(o.gain >= p.gain_min * (T(1) - slack));
    }
  }
}

TEST_CASE("seeded fuzz with NaN, Inf, huge values and bad dt keeps every output bounded",
          "[shaping][fuzz]") {
  std::uint32_t seed = 7u;
  for (ShapingMode m : kModes) {
    INFO("mode " << ctl::to_string(m));
    fuzz_mode<double>(m, seed++);
    fuzz_mode<float>(m, seed++);
  }
}

TEST_CASE("float and double agree on a circle within 1e-4 units/s", "[shaping]") {
  // Tolerance: float carries ~7 digits; the EMA and the sqrt/cbrt keep the relative error near
  // 1e-6, so 1e-4 units/s (1e-4 of full stick) has a wide margin while catching real divergence.
  for (ShapingMode m : kModes) {
    Shaper<double> sd(params_for<double>(m));
    Shaper<float> sf(params_for<float>(m));
    const Circle c{0.646, 3.0};
    double worst = 0.0;
    for (int k = 0; k < 1500; ++k) {
      const double t = k * kDt;
      const float vxf = static_cast<float>(c.vx(t));
      const float vyf = static_cast<float>(c.vy(t));
      const ShapingOutput<double> od = sd.step(vxf, vyf, kDt);
      const ShapingOutput<float> of = sf.step(vxf, vyf, static_cast<float>(kDt));
      worst = std::max(
          worst, norm(od.vx - static_cast<double>(of.vx), od.vy - static_cast<double>(of.vy)));
    }
    INFO("mode " << ctl::to_string(m) << ": worst float/double difference " << worst);
    CHECK(worst < 1e-4);
  }
}

TEST_CASE("Shaper::step does not allocate", "[shaping][alloc]") {
  Shaper<double> sd(ctl::default_shaping_params<double>());
  Shaper<float> sf(ctl::default_shaping_params<float>());
  const Circle c;
  double sink = 0.0;
  cr10::test::AllocationScope scope;
  for (int k = 0; k < 20000; ++k) {
    const double t = k * kDt;
    const ShapingOutput<double> o = sd.step(c.vx(t), c.vy(t), kDt);
    const ShapingOutput<float> of =
        sf.step(static_cast<float>(c.vx(t)), static_cast<float>(c.vy(t)), 0.004f);
    sink += o.vx + static_cast<double>(of.vy);
    if (k % 1000 == 999) {
      (void)sd.step(0.0, 0.0, kDt);
      sd.reset();
    }
  }
  CHECK(scope.allocations() == 0u);
  CHECK(std::isfinite(sink));
}

TEST_CASE("adaptive C_ref settles on the stroke's curvature so the mean gain is 1", "[shaping]") {
  // Steady circles of two sizes: the fixed C_ref gives them different mean speeds, the adaptive
  // one brings both to the operator's speed.
  for (const Circle c : {Circle{0.6, 2.0}, Circle{0.8, 0.8}}) {
    ShapingParams<double> p = params_for<double>(ShapingMode::kHumanized);
    p.curvature_ref_adaptive = true;
    Shaper<double> shaper(p);
    ShapingOutput<double> o{};
    CHECK(shaper.curvature_ref() == Approx(p.curvature_ref));
    for (int k = 0; k < 10000; ++k) {
      const double t = k * kDt;
      o = shaper.step(c.vx(t), c.vy(t), kDt);
    }
    const double curvature = c.omega / c.speed;
    INFO("circle C " << curvature << ", adaptive C_ref " << shaper.curvature_ref());
    CHECK(shaper.curvature_ref() == Approx(curvature).epsilon(0.02));
    CHECK(o.gain == Approx(1.0).epsilon(0.02));
    // A release resets the estimate to the configured value.
    (void)shaper.step(0.0, 0.0, kDt);
    (void)shaper.step(c.vx(0.0), c.vy(0.0), kDt);
    CHECK(shaper.curvature_ref() == Approx(p.curvature_ref));
  }
}

TEST_CASE("adaptive C_ref stays within [curvature_min, curvature_max]", "[shaping]") {
  ShapingParams<double> p = params_for<double>(ShapingMode::kHumanized);
  p.curvature_ref_adaptive = true;
  p.curvature_min = 1.0;
  p.curvature_max = 3.0;
  p.curvature_ref = 2.0;
  for (const Circle c : {Circle{0.9, 0.2}, Circle{0.3, 6.0}}) {  // C = 0.22 and 20 1/unit
    Shaper<double> shaper(p);
    for (int k = 0; k < 5000; ++k) {
      const double t = k * kDt;
      (void)shaper.step(c.vx(t), c.vy(t), kDt);
      REQUIRE(shaper.curvature_ref() >= p.curvature_min * (1.0 - 1e-9));
      REQUIRE(shaper.curvature_ref() <= p.curvature_max * (1.0 + 1e-9));
    }
  }
}

TEST_CASE("the low-pass estimator attenuates 10 Hz tremor in the gain", "[shaping]") {
  // Circle plus 10 Hz tremor of 0.002 units RMS per axis (seeded phases): the gain's sample-to-
  // sample variation with the second-order estimator is clearly below the per-sample EMA's.
  std::mt19937 rng(77u);
  std::uniform_real_distribution<double> phase(0.0, 6.283185307179586);
  const double px = phase(rng);
  const double py = phase(rng);
  const double amp = 0.002 * std::sqrt(2.0);
  const Circle c{0.6, 2.0};
  auto gain_jitter = [&](double accel_tau_s) {
    ShapingParams<double> p = params_for<double>(ShapingMode::kHumanized);
    p.accel_tau_s = accel_tau_s;
    p.curvature_ref_adaptive = false;
    Shaper<double> shaper(p);
    double prev = 1.0;
    double sum_sq = 0.0;
    int n = 0;
    const double dt = 0.008;
    for (int k = 0; k < 1500; ++k) {
      const double t = k * dt;
      const double w = 2.0 * 3.141592653589793 * 10.0;
      const ShapingOutput<double> o = shaper.step(c.vx(t) + amp * std::sin(w * t + px),
                                                  c.vy(t) + amp * std::sin(w * t + py), dt);
      if (k > 250) {
        sum_sq += (o.gain - prev) * (o.gain - prev);
        ++n;
      }
      prev = o.gain;
    }
    return std::sqrt(sum_sq / n);
  };
  const double ema = gain_jitter(0.0);
  const double lowpass = gain_jitter(0.04);
  INFO("RMS gain step per sample: EMA " << ema << ", low-pass " << lowpass);
  CHECK(lowpass < 0.7 * ema);  // measured: about 0.56
}

TEST_CASE("the gain acceleration limit bounds the change of the gain rate", "[shaping]") {
  std::mt19937 rng(99u);
  std::normal_distribution<double> noise(0.0, 0.05);
  ShapingParams<double> p = params_for<double>(ShapingMode::kHumanized);
  p.gain_accel_max = 200.0;
  p.speed_max = 10.0;
  Shaper<double> shaper(p);
  const Circle c{0.6, 2.0};
  double g1 = 1.0;
  double g0 = 1.0;
  std::size_t limited = 0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * kDt;
    const ShapingOutput<double> o = shaper.step(c.vx(t) + noise(rng), c.vy(t) + noise(rng), kDt);
    if (k >= 2) {
      const double d2 = (o.gain - 2.0 * g1 + g0) / (kDt * kDt);
      // Where the gain clamp acts the rate may stop at once (it only lowers |rate|).
      const auto inside = [&p](double g) { return g > p.gain_min && g < p.gain_max; };
      if (inside(g0) && inside(g1) && inside(o.gain)) {
        REQUIRE(std::abs(d2) <= p.gain_accel_max * (1.0 + 1e-6));
      }
    }
    limited += (o.flags & ctl::kShapeGainAccelLimited) != 0u ? 1u : 0u;
    g0 = g1;
    g1 = o.gain;
  }
  CHECK(limited > 0u);
}
