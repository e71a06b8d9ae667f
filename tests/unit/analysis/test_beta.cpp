// Known-answer tests of the beta estimator and its Savitzky-Golay stage (power-law reference,
// section 4), plus the human tracing recording.
#include <catch2/catch.hpp>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/reference_inputs.hpp"
#include "estimation/beta.hpp"
#include "estimation/savitzky_golay.hpp"

namespace {

namespace an = cr10::analysis;
constexpr double kPi = std::numbers::pi;

struct Path {
  std::vector<double> t, x, y;
};

Path harmonic_ellipse_path(double a, double b, double omega, double fs_hz, double cycles) {
  Path p;
  const auto n = static_cast<std::size_t>(std::llround(cycles * 2.0 * kPi / omega * fs_hz));
  for (std::size_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / fs_hz;
    p.t.push_back(t);
    p.x.push_back(a * std::cos(omega * t));
    p.y.push_back(b * std::sin(omega * t));
  }
  return p;
}

}  // namespace

TEST_CASE("Savitzky-Golay reproduces a polynomial and its derivatives, edges included",
          "[analysis][sg]") {
  const double h = 0.01;
  std::vector<double> y;
  for (int i = 0; i < 60; ++i) {
    const double t = i * h;
    y.push_back(1.0 - 2.0 * t + 3.0 * t * t - 0.5 * t * t * t);
  }
  const cr10::estimation::SavitzkyGolay sg(17, 4);
  const std::vector<double> s0 = sg.apply(y, h, 0);
  const std::vector<double> s1 = sg.apply(y, h, 1);
  const std::vector<double> s2 = sg.apply(y, h, 2);
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double t = static_cast<double>(i) * h;
    CHECK(s0[i] == Approx(y[i]).margin(1e-9));
    CHECK(s1[i] == Approx(-2.0 + 6.0 * t - 1.5 * t * t).margin(1e-6));
    CHECK(s2[i] == Approx(6.0 - 3.0 * t).margin(1e-4));
  }
  CHECK_THROWS_AS(cr10::estimation::SavitzkyGolay(16, 4), std::invalid_argument);
  CHECK_THROWS_AS(cr10::estimation::SavitzkyGolay(5, 5), std::invalid_argument);
}

TEST_CASE("Savitzky-Golay smoothing reduces white noise", "[analysis][sg]") {
  std::mt19937 rng(42u);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> y(2000);
  for (double& v : y) {
    v = noise(rng);
  }
  const std::vector<double> s = cr10::estimation::SavitzkyGolay(31, 2).apply(y, 0.01, 0);
  double var = 0.0;
  for (std::size_t i = 100; i < 1900; ++i) {
    var += s[i] * s[i];
  }
  var /= 1800.0;
  // Order 2, window 31: noise gain about 0.07 in variance.
  CHECK(var < 0.15);
  CHECK(var > 0.02);
}

TEST_CASE("linear resampling is exact on a linear signal and keeps the time span",
          "[analysis][resample]") {
  const std::vector<double> t = {0.0, 0.011, 0.023, 0.035, 0.046, 0.060};
  std::vector<double> v;
  for (double ti : t) {
    v.push_back(3.0 * ti - 1.0);
  }
  std::vector<double> tout;
  const std::vector<double> r = cr10::estimation::resample_linear(t, v, 0.005, &tout);
  REQUIRE(r.size() == 13u);
  for (std::size_t i = 0; i < r.size(); ++i) {
    CHECK(r[i] == Approx(3.0 * tout[i] - 1.0).margin(1e-12));
  }
  CHECK_FALSE(cr10::estimation::is_uniform(t));
  CHECK(cr10::estimation::is_uniform(tout));
  CHECK_THROWS_AS(cr10::estimation::resample_linear({0.0, 0.0}, {1.0, 2.0}, 0.1),
                  std::invalid_argument);
}

TEST_CASE("a harmonic ellipse gives beta -1/3 with R2 1 and K = w(ab)^(1/3)", "[analysis][beta]") {
  for (double omega : {2.0 * kPi * 0.67, 4.0}) {
    const Path p = harmonic_ellipse_path(0.1, 0.05, omega, 100.0, 3.0);
    const cr10::estimation::BetaResult r = cr10::estimation::estimate_beta(p.t, p.x, p.y);
    REQUIRE(r.ok);
    INFO("omega " << omega << " beta " << r.beta << " r2 " << r.r2);
    CHECK(r.beta == Approx(-1.0 / 3.0).margin(0.005));
    CHECK(r.r2 > 0.999);
    CHECK(r.k == Approx(omega * std::cbrt(0.1 * 0.05)).epsilon(2e-3));
    CHECK(r.beta_nonlinear == Approx(-1.0 / 3.0).margin(0.005));
    CHECK(r.n == p.t.size());
  }
}

TEST_CASE("a constant-speed ellipse gives beta 0 and the estimator survives var(ln v) = 0",
          "[analysis][beta]") {
  const an::VelocitySeries v = an::constant_speed_ellipse(0.1, 0.05, 1.5, 4.5, 0.01);
  const an::PathSeries p = an::integrate_velocity(v.t_s, v.vx, v.vy);
  cr10::estimation::BetaOptions o;
  o.trim_fraction = 0.02;
  const cr10::estimation::BetaResult r = cr10::estimation::estimate_beta(p.t_s, p.x, p.y, o);
  REQUIRE(r.ok);
  INFO("beta " << r.beta << " r2 " << r.r2);
  CHECK(std::abs(r.beta) < 0.01);
  CHECK(std::isfinite(r.r2));
  // From the velocity directly (exactly constant speed: R2 is 0/0 and reported as 0).
  const cr10::estimation::BetaResult rv =
      cr10::estimation::estimate_beta_from_velocity(v.t_s, v.vx, v.vy, o);
  REQUIRE(rv.ok);
  CHECK(std::abs(rv.beta) < 0.01);
}

TEST_CASE(
    "the 1:2 figure-eight at uniform phase gives -0.2173, and -0.2813 without its lowest "
    "10 % of curvature",
    "[analysis][beta]") {
  // x = sin t, y = sin 2t over one full cycle, uniform phase; the cycle starts at t = pi/2 so both
  // crossings (C -> 0) fall inside the record rather than on a filter edge.
  Path p;
  const std::size_t n = 4000;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = kPi / 2.0 + 2.0 * kPi * (static_cast<double>(i) + 0.5) / n;
    p.t.push_back(static_cast<double>(i) * 0.005);
    p.x.push_back(std::sin(t));
    p.y.push_back(std::sin(2.0 * t));
  }
  cr10::estimation::BetaOptions o;
  const cr10::estimation::BetaResult all = cr10::estimation::estimate_beta(p.t, p.x, p.y, o);
  REQUIRE(all.ok);
  o.drop_low_c_fraction = 0.10;
  const cr10::estimation::BetaResult cut = cr10::estimation::estimate_beta(p.t, p.x, p.y, o);
  REQUIRE(cut.ok);
  INFO("all " << all.beta << " (R2 " << all.r2 << "), drop 10 % " << cut.beta);
  CHECK(all.beta == Approx(-0.2173).margin(0.01));
  CHECK(all.r2 == Approx(0.878).margin(0.02));
  CHECK(cut.beta == Approx(-0.2813).margin(0.005));
}

TEST_CASE("beta is invariant to scale, rotation, translation, reversal and replay speed",
          "[analysis][beta]") {
  // A non-ellipse with a clear non-trivial beta: the figure-eight with A:B = 2:1.
  Path p;
  for (int i = 0; i < 3000; ++i) {
    const double t = 0.3 + 2.0 * kPi * (i + 0.5) / 3000.0;
    p.t.push_back(i * 0.004);
    p.x.push_back(2.0 * std::sin(t));
    p.y.push_back(std::sin(2.0 * t));
  }
  const double base = cr10::estimation::estimate_beta(p.t, p.x, p.y).beta;
  CHECK(base == Approx(-0.1737).margin(0.01));
  Path q = p;
  const double c = std::cos(0.65);
  const double s = std::sin(0.65);
  for (std::size_t i = 0; i < p.t.size(); ++i) {
    q.x[i] = 3.0 * (c * p.x[i] - s * p.y[i]) + 10.0;
    q.y[i] = 3.0 * (s * p.x[i] + c * p.y[i]) - 4.0;
    q.t[i] = p.t[i] * 0.5;  // replayed at 2x
  }
  CHECK(cr10::estimation::estimate_beta(q.t, q.x, q.y).beta == Approx(base).margin(1e-6));
  Path r = p;
  std::reverse(r.x.begin(), r.x.end());
  std::reverse(r.y.begin(), r.y.end());
  CHECK(cr10::estimation::estimate_beta(r.t, r.x, r.y).beta == Approx(base).margin(1e-6));
}

TEST_CASE("a cycloid gives beta -1 once its cusps are excluded", "[analysis][beta]") {
  Path p;
  for (int i = 0; i < 2000; ++i) {
    const double t = 2.0 * kPi * (i + 0.5) / 1000.0;
    p.t.push_back(i * 0.005);
    p.x.push_back(t - std::sin(t));
    p.y.push_back(1.0 - std::cos(t));
  }
  cr10::estimation::BetaOptions o;
  o.speed_threshold_fraction = 0.1;
  const cr10::estimation::BetaResult r = cr10::estimation::estimate_beta(p.t, p.x, p.y, o);
  REQUIRE(r.ok);
  CHECK(r.beta == Approx(-1.0).margin(0.01));
}

TEST_CASE("the nonlinear fit recovers a multiplicative power law", "[analysis][beta]") {
  std::mt19937 rng(5u);
  std::uniform_real_distribution<double> lc(-1.0, 3.0);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::vector<double> c;
  std::vector<double> v;
  for (int i = 0; i < 500; ++i) {
    c.push_back(std::exp(lc(rng)));
    v.push_back(0.8 * std::pow(c.back(), -0.4) * (1.0 + noise(rng)));
  }
  const cr10::estimation::BetaResult r = cr10::estimation::fit_power_law(c, v);
  REQUIRE(r.ok);
  CHECK(r.beta == Approx(-0.4).margin(0.005));
  CHECK(r.beta_nonlinear == Approx(-0.4).margin(0.005));
  CHECK(r.k_nonlinear == Approx(0.8).epsilon(0.01));
}

TEST_CASE("bad input gives ok = false with a reason", "[analysis][beta]") {
  const std::vector<double> t = {0.0, 0.1, 0.1, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1};
  const std::vector<double> x(t.size(), 1.0);
  const cr10::estimation::BetaResult r = cr10::estimation::estimate_beta(t, x, x);
  CHECK_FALSE(r.ok);
  CHECK(std::string(r.reason).find("increasing") != std::string::npos);
  const cr10::estimation::BetaResult few =
      cr10::estimation::estimate_beta({0.0, 0.1}, {0.0, 1.0}, {0.0, 1.0});
  CHECK_FALSE(few.ok);
  cr10::estimation::BetaOptions bad;
  bad.sg_window = 4;
  CHECK_FALSE(cr10::estimation::estimate_beta(t, x, x, bad).ok);
  // A straight line has no curvature at all.
  std::vector<double> tl;
  std::vector<double> xl;
  for (int i = 0; i < 100; ++i) {
    tl.push_back(i * 0.01);
    xl.push_back(i * 0.02);
  }
  CHECK_FALSE(cr10::estimation::estimate_beta(tl, xl, xl).ok);
}

TEST_CASE("the human ellipse tracing gives a beta between -0.36 and -0.30", "[analysis][beta]") {
  const std::string path = std::string(CR10_SOURCE_DIR) + "/data/human-tracing/tracing-ellipse.txt";
  std::ifstream in(path);
  REQUIRE(in.good());
  std::vector<double> t;
  std::vector<double> x;
  std::vector<double> y;
  double tm = 0.0;
  double xp = 0.0;
  double yp = 0.0;
  while (in >> tm >> xp >> yp) {
    t.push_back(tm * 1e-3);
    x.push_back(xp);
    y.push_back(yp);
  }
  REQUIRE(t.size() == 2443u);
  // Reference pipeline adapted to Savitzky-Golay: 200 Hz linear resampling, SG order 4 over
  // 35 samples (175 ms, Fraser's 17 at 100 Hz), v > 5 % of peak, 50 ms trimmed at each end.
  cr10::estimation::BetaOptions o;
  o.resample_dt_s = 0.005;
  o.sg_window = 35;
  o.sg_order = 4;
  o.speed_threshold_fraction = 0.05;
  o.trim_fraction = 0.05 / 29.0;
  const cr10::estimation::BetaResult r = cr10::estimation::estimate_beta(t, x, y, o);
  REQUIRE(r.ok);
  WARN("human tracing-ellipse: beta " << r.beta << ", R2 " << r.r2 << ", nonlinear "
                                      << r.beta_nonlinear << ", n " << r.n);
  CHECK(r.beta > -0.36);
  CHECK(r.beta < -0.30);
  CHECK(r.r2 > 0.8);
}
