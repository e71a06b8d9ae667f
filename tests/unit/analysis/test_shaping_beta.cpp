// The shaping law judged where it matters: on the executed path. Each operator input (4 ms
// samples, about 6 s) is shaped, the command is integrated to the path the robot would follow, and
// beta is estimated on that path. Figures are printed with WARN so they appear in the test log.
#include <catch2/catch.hpp>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "analysis/reference_inputs.hpp"
#include "control/shaping.hpp"
#include "estimation/beta.hpp"

namespace {

namespace an = cr10::analysis;
namespace ctl = cr10::control;
using ctl::ShapingMode;

constexpr double kDt = 0.004;
constexpr double kDuration = 6.0;

struct Executed {
  cr10::estimation::BetaResult beta;
  cr10::estimation::BetaResult beta_all;  // no curvature cut
  double mean_speed_ratio;                // mean |V_out| / mean |V_in|
};

template <typename T>
Executed execute(const an::VelocitySeries& in, ctl::ShapingParams<T> p, double drop_low_c) {
  ctl::Shaper<T> shaper(p);
  std::vector<double> ox(in.t_s.size());
  std::vector<double> oy(in.t_s.size());
  double sum_in = 0.0;
  double sum_out = 0.0;
  for (std::size_t k = 0; k < in.t_s.size(); ++k) {
    const ctl::ShapingOutput<T> o =
        shaper.step(static_cast<T>(in.vx[k]), static_cast<T>(in.vy[k]), static_cast<T>(kDt));
    ox[k] = static_cast<double>(o.vx);
    oy[k] = static_cast<double>(o.vy);
    sum_in += std::hypot(in.vx[k], in.vy[k]);
    sum_out += std::hypot(ox[k], oy[k]);
  }
  const an::PathSeries path = an::integrate_velocity(in.t_s, ox, oy);
  cr10::estimation::BetaOptions o;
  o.trim_fraction = 0.1;  // start-up of the EMA and the speed level, and the filter edges
  Executed e;
  e.beta_all = cr10::estimation::estimate_beta(path.t_s, path.x, path.y, o);
  o.drop_low_c_fraction = drop_low_c;
  e.beta = cr10::estimation::estimate_beta(path.t_s, path.x, path.y, o);
  e.mean_speed_ratio = sum_out / sum_in;
  return e;
}

ctl::ShapingParams<double> with_mode(ShapingMode m) {
  ctl::ShapingParams<double> p = ctl::default_shaping_params<double>();
  p.mode = m;
  return p;
}

// The bundled reference stroke (see ShapingParams: C_ref is chosen on it).
an::VelocitySeries ellipse() {
  return an::constant_speed_ellipse(0.4, 0.2, 3.0, kDuration, kDt);
}

}  // namespace

TEST_CASE("on a constant-speed ellipse the executed beta is 0 direct, -1/4 paper, -1/3 humanized",
          "[shaping][beta]") {
  const an::VelocitySeries in = ellipse();
  const Executed d = execute(in, with_mode(ShapingMode::kDirect), 0.0);
  const Executed p = execute(in, with_mode(ShapingMode::kPaper), 0.0);
  const Executed h = execute(in, with_mode(ShapingMode::kHumanized), 0.0);
  REQUIRE(d.beta.ok);
  REQUIRE(p.beta.ok);
  REQUIRE(h.beta.ok);
  WARN("ellipse executed beta: direct "
       << d.beta.beta << ", paper " << p.beta.beta << " (R2 " << p.beta.r2 << "), humanized "
       << h.beta.beta << " (R2 " << h.beta.r2 << ", nonlinear " << h.beta.beta_nonlinear << ")");
  CHECK(d.beta.beta == Approx(0.0).margin(0.02));
  CHECK(p.beta.beta == Approx(-0.25).margin(0.02));
  CHECK(h.beta.beta == Approx(-1.0 / 3.0).margin(0.02));
}

TEST_CASE("humanized keeps the mean speed of direct within 2 % on the ellipse", "[shaping][beta]") {
  const an::VelocitySeries in = ellipse();
  const Executed h = execute(in, with_mode(ShapingMode::kHumanized), 0.0);
  const Executed p = execute(in, with_mode(ShapingMode::kPaper), 0.0);
  WARN("ellipse mean speed / direct: humanized " << h.mean_speed_ratio << ", paper "
                                                 << p.mean_speed_ratio);
  CHECK(h.mean_speed_ratio == Approx(1.0).margin(0.02));
}

TEST_CASE("figure-eight and sinusoid: humanized near -1/3, paper near -1/4 on the executed path",
          "[shaping][beta]") {
  // Both have inflections where C -> 0 and the gain sits in its clamp; the fit drops the lowest
  // 5 % of curvature there (reference pipeline, exclusions), the all-samples value is reported.
  struct Input {
    const char* name;
    an::VelocitySeries v;
  };
  const std::vector<Input> inputs = {
      {"figure-eight 0.4 x 0.2, 3 s loop",
       an::constant_speed_figure_eight(0.4, 0.2, 3.0, kDuration, kDt)},
      {"sinusoid A 0.1, wavelength 0.8, 0.65 units/s",
       an::constant_speed_sinusoid(0.1, 0.8, 0.65, kDuration, kDt)},
  };
  for (const Input& in : inputs) {
    const Executed p = execute(in.v, with_mode(ShapingMode::kPaper), 0.05);
    const Executed h = execute(in.v, with_mode(ShapingMode::kHumanized), 0.05);
    REQUIRE(p.beta.ok);
    REQUIRE(h.beta.ok);
    WARN(in.name << ": humanized " << h.beta.beta << " (all samples " << h.beta_all.beta
                 << "), paper " << p.beta.beta << " (all samples " << p.beta_all.beta
                 << "), humanized mean speed x" << h.mean_speed_ratio);
    INFO(in.name);
    CHECK(h.beta.beta == Approx(-1.0 / 3.0).margin(0.04));
    CHECK(p.beta.beta > -0.28);
    CHECK(p.beta.beta < -0.20);
  }
}

TEST_CASE("an input that already follows the law stays near -1/3 in humanized mode",
          "[shaping][beta]") {
  // Harmonic ellipse x = 0.4 cos 2t, y = 0.2 sin 2t (beta -1/3; speed 0.4 .. 0.8 units/s).
  const an::VelocitySeries in = an::harmonic_ellipse(0.4, 0.2, 2.0, 2.0 * std::numbers::pi, kDt);
  const Executed h = execute(in, with_mode(ShapingMode::kHumanized), 0.0);
  ctl::ShapingParams<double> instant = with_mode(ShapingMode::kHumanized);
  instant.tau_k_s = 0.0;
  const Executed hi = execute(in, instant, 0.0);
  REQUIRE(h.beta.ok);
  REQUIRE(hi.beta.ok);
  WARN("harmonic ellipse executed beta: humanized tau_K 1 s " << h.beta.beta << ", tau_K 0 "
                                                              << hi.beta.beta);
  CHECK(h.beta.beta == Approx(-1.0 / 3.0).margin(0.03));
  // Without the speed level the law is applied on top of the operator's own: clearly steeper.
  CHECK(hi.beta.beta < h.beta.beta - 0.1);
}

TEST_CASE("float and double shapers give the same executed beta on the ellipse",
          "[shaping][beta]") {
  const an::VelocitySeries in = ellipse();
  for (ShapingMode m : {ShapingMode::kDirect, ShapingMode::kPaper, ShapingMode::kHumanized}) {
    ctl::ShapingParams<float> pf = ctl::default_shaping_params<float>();
    pf.mode = m;
    const Executed d = execute(in, with_mode(m), 0.0);
    const Executed f = execute(in, pf, 0.0);
    INFO("mode " << ctl::to_string(m) << ": double " << d.beta.beta << ", float " << f.beta.beta);
    CHECK(f.beta.beta == Approx(d.beta.beta).margin(1e-3));
    CHECK(f.mean_speed_ratio == Approx(d.mean_speed_ratio).margin(1e-4));
  }
}
