// Unit tests of the closed-loop operator metrics (analysis/operator_metrics.hpp), each against an
// independent analytic oracle.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "analysis/operator_metrics.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDt = 0.008;  // the controller's tick [s]

std::vector<double> times(double duration_s) {
  std::vector<double> t;
  const auto n = static_cast<std::size_t>(std::llround(duration_s / kDt));
  for (std::size_t k = 0; k <= n; ++k) {
    t.push_back(static_cast<double>(k) * kDt);
  }
  return t;
}

}  // namespace

TEST_CASE("a path at a constant offset from a circular target has that offset as target error",
          "[analysis][operator]") {
  constexpr double kRadius = 0.1;
  // Oracle: the distance to a circle about the origin is | |p| - R |.
  const cr10::analysis::TargetDistance circle = [](double x, double y) {
    return std::abs(std::hypot(x, y) - kRadius);
  };
  for (const double offset : {0.005, -0.003}) {
    std::vector<double> x;
    std::vector<double> y;
    for (int k = 0; k < 720; ++k) {
      const double u = 2.0 * kPi * k / 720.0;
      x.push_back((kRadius + offset) * std::cos(u));
      y.push_back((kRadius + offset) * std::sin(u));
    }
    const auto e = cr10::analysis::target_error(x, y, 0, x.size() - 1, circle);
    REQUIRE(e.ok);
    CHECK(e.n == 720);
    CHECK(e.mean_m == Approx(std::abs(offset)).margin(1e-12));
    CHECK(e.max_m == Approx(std::abs(offset)).margin(1e-12));
  }
  SECTION("half the samples 2 mm out, half 6 mm out: mean 4 mm, max 6 mm; the range counts") {
    std::vector<double> x;
    std::vector<double> y;
    for (int k = 0; k < 100; ++k) {
      const double r = kRadius + (k < 50 ? 0.002 : 0.006);
      x.push_back(r * std::cos(0.05 * k));
      y.push_back(r * std::sin(0.05 * k));
    }
    const auto all = cr10::analysis::target_error(x, y, 0, 99, circle);
    CHECK(all.mean_m == Approx(0.004).margin(1e-12));
    CHECK(all.max_m == Approx(0.006).margin(1e-12));
    const auto first_half = cr10::analysis::target_error(x, y, 0, 49, circle);
    CHECK(first_half.max_m == Approx(0.002).margin(1e-12));
  }
  SECTION("an empty range or a non-finite distance is not ok") {
    const std::vector<double> x = {0.1, 0.2};
    const std::vector<double> y = {0.0, 0.0};
    CHECK_FALSE(cr10::analysis::target_error(x, y, 1, 0, circle).ok);
    CHECK_FALSE(cr10::analysis::target_error(x, y, 0, 5, circle).ok);
    CHECK_FALSE(
        cr10::analysis::target_error(x, y, 0, 1, [](double, double) { return std::nan(""); }).ok);
  }
}

TEST_CASE("a stick sinusoid across a steady push has its analytic RMS rate and 2 f T reversals",
          "[analysis][operator]") {
  // u = (0.5, A sin(2 pi f t)): |du/dt| = 2 pi f A |cos|, RMS 2 pi f A / sqrt(2) over whole
  // periods; the rate normal to the stick direction has the sign of cos, which changes 2 f T
  // times in T (cos(0) = 1: no crossing at the start; T a whole number of periods).
  struct Case {
    double amplitude;
    double f_hz;
    double duration_s;
  };
  for (const Case c : {Case{0.2, 0.25, 8.0}, Case{0.1, 1.0, 5.0}, Case{0.3, 0.5, 6.0}}) {
    const std::vector<double> t = times(c.duration_s);
    std::vector<double> ux(t.size(), 0.5);
    std::vector<double> uy;
    for (const double ti : t) {
      uy.push_back(c.amplitude * std::sin(2.0 * kPi * c.f_hz * ti));
    }
    const double rms = 2.0 * kPi * c.f_hz * c.amplitude / std::sqrt(2.0);
    cr10::analysis::EffortOptions narrow;
    narrow.sg_window = 5;  // 40 ms: no measurable attenuation below 1 Hz
    const auto e = cr10::analysis::operator_effort(t, ux, uy, 0, t.size() - 1, narrow);
    INFO("A " << c.amplitude << ", f " << c.f_hz << " Hz");
    REQUIRE(e.ok);
    CHECK(e.rate_rms_per_s == Approx(rms).epsilon(0.005));
    CHECK(e.reversals == static_cast<std::size_t>(std::llround(2.0 * c.f_hz * c.duration_s)));
    CHECK(e.duration_s == Approx(c.duration_s));
    // The default frame (0.33 s) keeps the count and attenuates the rate as a local linear fit
    // does, by 3 (sin x - x cos x) / x^3 with x = 2 pi f x half-frame (within 2 %: the frames
    // shifted inward at the two ends attenuate less).
    const auto d = cr10::analysis::operator_effort(t, ux, uy, 0, t.size() - 1);
    const double x = 2.0 * kPi * c.f_hz * 20.0 * kDt;
    const double gain = 3.0 * (std::sin(x) - x * std::cos(x)) / (x * x * x);
    CHECK(d.reversals == e.reversals);
    CHECK(d.rate_rms_per_s == Approx(rms * gain).epsilon(0.02));
  }
}

TEST_CASE("10 Hz tremor on a steady stick is not counted as corrective reversals",
          "[analysis][operator]") {
  const std::vector<double> t = times(6.0);
  std::vector<double> ux;
  std::vector<double> uy;
  for (const double ti : t) {
    ux.push_back(0.6 + 0.01 * std::sin(2.0 * kPi * 10.0 * ti));
    uy.push_back(0.01 * std::cos(2.0 * kPi * 10.3 * ti));
  }
  const auto e = cr10::analysis::operator_effort(t, ux, uy, 0, t.size() - 1);
  REQUIRE(e.ok);
  CHECK(e.reversals == 0);
  // The unfiltered tremor rate would be 2 pi 10 x 0.01 = 0.63 1/s per axis; the default frame
  // leaves a few per cent of it.
  CHECK(e.rate_rms_per_s < 0.05);
}

TEST_CASE("the command lag of a TCP that follows the command 0.2 s late is 0.2 s",
          "[analysis][operator]") {
  constexpr double kDelay = 0.2;
  const std::vector<double> t = times(10.0);
  std::vector<double> vx;
  std::vector<double> vy;
  std::vector<double> x;
  std::vector<double> y;
  for (const double ti : t) {
    vx.push_back(0.1 * std::cos(2.0 * ti));
    vy.push_back(0.1 * std::sin(3.0 * ti) + 0.03 * std::cos(0.7 * ti));
    // Positions: the integral of the command, delayed by kDelay.
    const double s = ti - kDelay;
    x.push_back(0.05 * std::sin(2.0 * s));
    y.push_back(-0.1 / 3.0 * std::cos(3.0 * s) + 0.03 / 0.7 * std::sin(0.7 * s));
  }
  const auto lag = cr10::analysis::command_lag(t, vx, vy, x, y, 0, t.size() - 1);
  REQUIRE(lag.ok);
  CHECK(lag.lag_s == Approx(kDelay).margin(0.004));  // half a tick
  CHECK(lag.correlation > 0.99);
  SECTION("no motion: not ok") {
    const std::vector<double> zero(t.size(), 0.0);
    CHECK_FALSE(cr10::analysis::command_lag(t, vx, vy, zero, zero, 0, t.size() - 1).ok);
  }
}
