// The Q16.16 shaper (control/shaping_q16.hpp) against Shaper<double>: the study patterns and the
// fuzzed inputs of test_shaping.cpp, quantization bounds, executed beta, overflow and out-of-range
// behaviour, saturating helpers.
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "control/shaping.hpp"
#include "control/shaping_q16.hpp"
#include "control/signal_ranges.hpp"
#include "study_patterns_q16.hpp"

namespace {

namespace ctl = cr10::control;
using ctl::q16_t;
using ctl::ShaperQ16;
using ctl::ShapingMode;
namespace q16 = ctl::q16;

constexpr double kDt = 0.008;  // the product tick
constexpr double kPi = 3.141592653589793;

// Quantization bounds (docs/numerics.md): the gain differs by at most kGainTol and each output
// axis by at most kOutTol units/s from the double shaper on every sample of every study pattern.
// Q16.16 resolves 1.5e-5; the filter states round by up to 1 LSB per tick, which their
// difference (tau*a, small on straight parts) turns into a curvature error of a few 1e-3 1/unit:
// large relative to curvature_min, so the error peaks where the law runs on its low-curvature
// clamp (sine inflections: 0.016 in g); on curved strokes it is below 2e-3.
constexpr double kGainTol = 0.02;
constexpr double kOutTol = 0.01;

struct Sample {
  double vx;
  double vy;
};

// Constant-speed ellipse 0.4 x 0.2 units, 3 s per loop: arc length parametrization.
std::vector<Sample> ellipse(double seconds) {
  constexpr int kTable = 20000;
  std::vector<double> arc(kTable + 1, 0.0);
  for (int i = 1; i <= kTable; ++i) {
    const double t0 = 2.0 * kPi * (i - 1) / kTable;
    const double t1 = 2.0 * kPi * i / kTable;
    arc[static_cast<std::size_t>(i)] =
        arc[static_cast<std::size_t>(i - 1)] +
        std::hypot(0.4 * (std::cos(t1) - std::cos(t0)), 0.2 * (std::sin(t1) - std::sin(t0)));
  }
  const double perimeter = arc.back();
  const double speed = perimeter / 3.0;
  std::vector<Sample> out;
  const auto n = static_cast<int>(seconds / kDt);
  for (int k = 0; k < n; ++k) {
    const double s = std::fmod(speed * k * kDt, perimeter);
    const auto it = std::lower_bound(arc.begin(), arc.end(), s);
    const auto i = static_cast<double>(std::distance(arc.begin(), it));
    const double th = 2.0 * kPi * i / kTable;
    // Tangent direction of the ellipse at th, scaled to the constant speed.
    const double tx = -0.4 * std::sin(th);
    const double ty = 0.2 * std::cos(th);
    const double tn = std::hypot(tx, ty);
    out.push_back({speed * tx / tn, speed * ty / tn});
  }
  return out;
}

// Figure-eight (Gerono lemniscate 0.4 x 0.2, 4 s per loop) and a sine stroke, harmonic timing.
std::vector<Sample> figure_eight(double seconds) {
  std::vector<Sample> out;
  const double w = 2.0 * kPi / 4.0;
  for (int k = 0; k < static_cast<int>(seconds / kDt); ++k) {
    const double t = k * kDt;
    out.push_back({0.4 * w * std::cos(w * t), 0.2 * 2.0 * w * std::cos(2.0 * w * t)});
  }
  return out;
}

std::vector<Sample> sine(double seconds) {
  std::vector<Sample> out;
  const double w = 2.0 * kPi / 2.0;  // 0.15 units amplitude, 2 s period, 0.3 units/s forward
  for (int k = 0; k < static_cast<int>(seconds / kDt); ++k) {
    const double t = k * kDt;
    // Back and forth every 8 s so the stroke stays on the stick.
    const double dir = std::fmod(t, 16.0) < 8.0 ? 1.0 : -1.0;
    out.push_back({0.3 * dir, 0.15 * w * std::cos(w * t)});
  }
  return out;
}

// The ten study patterns' stick input (tests/support/study_patterns_q16.hpp), as doubles.
struct StudyPattern {
  std::string id;
  std::vector<Sample> in;  // Q16 values, exactly representable in double
};

std::vector<StudyPattern> study_patterns() {
  std::vector<StudyPattern> out;
  for (const cr10::test::StudyPatternQ16& p : cr10::test::load_study_patterns_q16(
           std::string(CR10_SOURCE_DIR) + "/tests/unit/control/data/study_patterns_q16.txt")) {
    StudyPattern d;
    d.id = p.id;
    for (const auto& [vx, vy] : p.stick) {
      d.in.push_back({q16::to_double(vx), q16::to_double(vy)});
    }
    out.push_back(std::move(d));
  }
  return out;
}

// Start of a stroke: the study's operators ramp the stick up from the deadband (0.3 s). While
// |V| rises through the first few times the deadband, the estimator's seed V_f = v - 2*tau_a*a is
// near zero, so the heading rate |V_f x a_hat|/|V_f|^2 is ill-conditioned in both arithmetics
// and they take different clamps; the gains differ by up to 0.49 and the outputs by up to
// 0.11 units/s (paper, Sinusoidal 1). kStrokeStartTicks after a deadband sample both have
// settled and the bound above holds; inside it, kStartGainTol and kStartOutTol.
constexpr int kStrokeStartTicks = 25;  // 0.2 s at 8 ms
constexpr double kStartGainTol = 0.5;
constexpr double kStartOutTol = 0.12;

struct Run {
  std::vector<Sample> out_d;
  std::vector<Sample> out_q;
  double max_gain_err = 0.0;  // every sample
  double max_out_err = 0.0;
  double max_gain_err_settled = 0.0;  // more than kStrokeStartTicks into a stroke
  double max_out_err_settled = 0.0;
  bool overflow = false;
};

Run run_both(const std::vector<Sample>& in, ShapingMode mode) {
  ctl::ShapingParams<double> p = ctl::default_shaping_params<double>();
  p.mode = mode;
  ctl::Shaper<double> sd(p);
  ShaperQ16 sq(p);
  Run r;
  const q16_t dt_q = q16::from_double(kDt);
  int since_deadband = 0;
  for (const Sample& s : in) {
    // Both see the same quantized input: the stick delivers Q16 values.
    const q16_t vx = q16::from_double(s.vx);
    const q16_t vy = q16::from_double(s.vy);
    const auto od = sd.step(q16::to_double(vx), q16::to_double(vy), kDt);
    const auto oq = sq.step(vx, vy, dt_q);
    r.overflow = r.overflow || (oq.flags & ctl::kShapeOverflow) != 0U;
    r.out_d.push_back({od.vx, od.vy});
    r.out_q.push_back({q16::to_double(oq.vx), q16::to_double(oq.vy)});
    const double dg = std::abs(od.gain - q16::to_double(oq.gain));
    const double dv =
        std::max(std::abs(od.vx - q16::to_double(oq.vx)), std::abs(od.vy - q16::to_double(oq.vy)));
    r.max_gain_err = std::max(r.max_gain_err, dg);
    r.max_out_err = std::max(r.max_out_err, dv);
    since_deadband = (od.flags & ctl::kShapeDeadband) != 0U ? 0 : since_deadband + 1;
    if (since_deadband > kStrokeStartTicks) {
      r.max_gain_err_settled = std::max(r.max_gain_err_settled, dg);
      r.max_out_err_settled = std::max(r.max_out_err_settled, dv);
    }
  }
  return r;
}

// Executed beta: integrate the outputs to a path, speed and curvature by central differences,
// OLS of log speed on log curvature, the lowest 5 % of curvature left out, after `skip` samples.
// With `in`, only where the operator's input is at least min_in units/s on both sides (the
// motion window, as the study's own estimator takes it: stops and ramps are left out).
double beta(const std::vector<Sample>& v, std::size_t skip, const std::vector<Sample>* in = nullptr,
            double min_in = 0.0) {
  std::vector<double> px(v.size() + 1, 0.0);
  std::vector<double> py(v.size() + 1, 0.0);
  for (std::size_t i = 0; i < v.size(); ++i) {
    px[i + 1] = px[i] + v[i].vx * kDt;
    py[i + 1] = py[i] + v[i].vy * kDt;
  }
  std::vector<std::pair<double, double>> kc;  // (curvature, speed)
  for (std::size_t i = std::max<std::size_t>(skip, 1); i + 1 < px.size(); ++i) {
    const double vx = (px[i + 1] - px[i - 1]) / (2.0 * kDt);
    const double vy = (py[i + 1] - py[i - 1]) / (2.0 * kDt);
    const double ax = (px[i + 1] - 2.0 * px[i] + px[i - 1]) / (kDt * kDt);
    const double ay = (py[i + 1] - 2.0 * py[i] + py[i - 1]) / (kDt * kDt);
    const double sp = std::hypot(vx, vy);
    if (sp < 1e-6) {
      continue;
    }
    if (in != nullptr && (std::hypot((*in)[i - 1].vx, (*in)[i - 1].vy) < min_in ||
                          std::hypot((*in)[i].vx, (*in)[i].vy) < min_in)) {
      continue;
    }
    const double c = std::abs(vx * ay - vy * ax) / (sp * sp * sp);
    if (c > 0.0) {
      kc.emplace_back(c, sp);
    }
  }
  std::sort(kc.begin(), kc.end());
  const std::size_t from = kc.size() / 20;
  double sx = 0.0, sy = 0.0, sxx = 0.0, sxy = 0.0;
  double n = 0.0;
  for (std::size_t i = from; i < kc.size(); ++i) {
    const double x = std::log(kc[i].first);
    const double y = std::log(kc[i].second);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    n += 1.0;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace

TEST_CASE("Q16.16 shaper matches the double shaper on the study patterns", "[shaping][q16]") {
  struct Pattern {
    const char* name;
    std::vector<Sample> in;
  };
  const std::array<Pattern, 3> patterns = {
      {{"ellipse", ellipse(12.0)}, {"figure-eight", figure_eight(16.0)}, {"sine", sine(16.0)}}};
  for (ShapingMode mode : {ShapingMode::kDirect, ShapingMode::kPaper, ShapingMode::kHumanized}) {
    for (const Pattern& pat : patterns) {
      const Run r = run_both(pat.in, mode);
      const std::size_t skip = 3 * static_cast<std::size_t>(1.0 / kDt);  // C_ref settles
      const double bd = beta(r.out_d, skip);
      const double bq = beta(r.out_q, skip);
      INFO(ctl::to_string(mode) << " " << pat.name << ": max |dg| " << r.max_gain_err
                                << ", max |dv| " << r.max_out_err << " units/s, beta double " << bd
                                << " q16 " << bq << " (diff " << bq - bd << ")");
      WARN(ctl::to_string(mode) << " " << pat.name << ": max |dg| " << r.max_gain_err
                                << ", max |dv| " << r.max_out_err << ", beta double " << bd
                                << " q16 " << bq << " diff " << bq - bd);
      CHECK_FALSE(r.overflow);
      CHECK(r.max_gain_err <= kGainTol);
      CHECK(r.max_out_err <= kOutTol);
      CHECK(std::abs(bq - bd) <= 0.005);
    }
  }
}

TEST_CASE("Q16.16 shaper matches the double shaper on all ten study patterns", "[shaping][q16]") {
  // Beta over the motion: input at least a tenth of the study's stick peaks (0.6-0.9).
  constexpr double kBetaMinInput = 0.1;
  const std::vector<StudyPattern> patterns = study_patterns();
  REQUIRE(patterns.size() == 10);
  for (const StudyPattern& pat : patterns) {
    REQUIRE(pat.in.size() > 700);  // the shortest, Sinusoidal 1 and 3, last 6.5 s
  }
  for (ShapingMode mode : {ShapingMode::kDirect, ShapingMode::kPaper, ShapingMode::kHumanized}) {
    for (const StudyPattern& pat : patterns) {
      const Run r = run_both(pat.in, mode);
      const std::size_t skip = 3 * static_cast<std::size_t>(1.0 / kDt);  // C_ref settles
      const double bd = beta(r.out_d, skip, &pat.in, kBetaMinInput);
      const double bq = beta(r.out_q, skip, &pat.in, kBetaMinInput);
      INFO(ctl::to_string(mode) << " " << pat.id << ": max |dg| " << r.max_gain_err_settled
                                << " (stroke starts " << r.max_gain_err << "), max |dv| "
                                << r.max_out_err_settled << " (" << r.max_out_err
                                << ") units/s, beta double " << bd << " q16 " << bq << " (diff "
                                << bq - bd << ")");
      WARN(ctl::to_string(mode) << " " << pat.id << ": max |dg| " << r.max_gain_err_settled << " ("
                                << r.max_gain_err << ") max |dv| " << r.max_out_err_settled << " ("
                                << r.max_out_err << ") beta double " << bd << " q16 " << bq
                                << " diff " << bq - bd);
      CHECK_FALSE(r.overflow);
      CHECK(r.max_gain_err_settled <= kGainTol);
      CHECK(r.max_out_err_settled <= kOutTol);
      CHECK(r.max_gain_err <= kStartGainTol);
      CHECK(r.max_out_err <= kStartOutTol);
      REQUIRE(std::isfinite(bd));
      CHECK(std::abs(bq - bd) <= 0.005);
    }
  }
}

TEST_CASE("Q16.16 shaper on the fuzzed inputs: bounded, flagged, never an overflow in range",
          "[shaping][q16][fuzz]") {
  // The input stream of test_shaping.cpp's fuzz (seeded; specials, random steps, wandering).
  for (ShapingMode mode : {ShapingMode::kDirect, ShapingMode::kPaper, ShapingMode::kHumanized}) {
    ctl::ShapingParams<double> p = ctl::default_shaping_params<double>();
    p.mode = mode;
    REQUIRE(ctl::validate_q16(p) == nullptr);
    ctl::Shaper<double> sd(p);
    ShaperQ16 sq(p);
    std::mt19937 rng(7u + static_cast<std::uint32_t>(mode));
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
    int in_range = 0;
    int agree = 0;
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
        vx = std::isfinite(vx) && std::abs(vx) < 1.5 ? vx + 0.05 * (stick(rng)) : 0.5;
        vy = std::isfinite(vy) && std::abs(vy) < 1.5 ? vy + 0.05 * (stick(rng)) : -0.5;
      }
      const double dt = pick(rng) == 0 ? dt_specials[pick_dt(rng)] : dt_normal(rng);
      const q16_t qx = q16::from_double(vx);
      const q16_t qy = q16::from_double(vy);
      const q16_t qdt = q16::from_double(dt);
      const auto oq = sq.step(qx, qy, qdt);
      const auto od = sd.step(vx, vy, dt);
      const bool inside = std::isfinite(vx) && std::isfinite(vy) && std::abs(vx) <= 1.5 &&
                          std::abs(vy) <= 1.5 && std::isfinite(dt);
      // Never an overflow: in range by the scaling, out of range by the boundary check.
      REQUIRE((oq.flags & ctl::kShapeOverflow) == 0U);
      const double ox = q16::to_double(oq.vx);
      const double oy = q16::to_double(oq.vy);
      REQUIRE(std::hypot(ox, oy) <= p.speed_max + 1e-4);
      REQUIRE(q16::to_double(oq.gain) <= p.gain_max + 1e-4);
      REQUIRE(q16::to_double(oq.curvature) <= p.curvature_max + 1e-4);
      if (!inside &&
          (std::abs(vx) > 1.5001 || std::abs(vy) > 1.5001 || std::isnan(vx) || std::isnan(vy))) {
        // Outside the declared range: the flag and a zero command.
        REQUIRE((oq.flags & ctl::kShapeInputRejected) != 0U);
        REQUIRE(oq.vx == 0);
        REQUIRE(oq.vy == 0);
      }
      if ((oq.flags & (ctl::kShapeInputRejected | ctl::kShapeDeadband)) != 0U) {
        REQUIRE(oq.vx == 0);
        REQUIRE(oq.vy == 0);
      } else {
        REQUIRE(q16::to_double(oq.gain) >= p.gain_min - 1e-4);
        ++in_range;
        // Random steps make the curvature chaotic; the law still agrees most of the time.
        if (std::abs(od.gain - q16::to_double(oq.gain)) <= 0.01) {
          ++agree;
        }
      }
    }
    INFO(ctl::to_string(mode) << ": " << agree << " of " << in_range << " gains within 0.01");
    CHECK(in_range > 30000);
    CHECK(agree >= in_range * 9 / 10);
  }
}

TEST_CASE("Q16.16 shaper: out-of-range input gives the flag and a zero command", "[shaping][q16]") {
  ShaperQ16 s(ctl::default_shaping_params<double>());
  const q16_t dt = q16::from_double(kDt);
  for (int k = 0; k < 50; ++k) {
    (void)s.step(q16::from_double(0.5), q16::from_double(0.2), dt);
  }
  const std::array<std::array<q16_t, 3>, 5> bad = {{
      {q16::from_double(1.6), 0, dt},
      {0, q16::from_double(-40000.0), dt},  // saturated conversion, beyond the stick
      {q16::from_double(std::numeric_limits<double>::quiet_NaN()), 0, dt},  // overflow marker
      {q16::from_double(0.5), q16::from_double(0.2),
       q16::from_double(std::numeric_limits<double>::quiet_NaN())},
      {std::numeric_limits<q16_t>::max(), std::numeric_limits<q16_t>::max(), dt},
  }};
  for (const auto& b : bad) {
    const auto o = s.step(b[0], b[1], b[2]);
    CHECK((o.flags & ctl::kShapeInputRejected) != 0U);
    CHECK(o.vx == 0);
    CHECK(o.vy == 0);
    CHECK(o.gain == 0);
  }
  // A dt outside [dt_min_s, dt_max_s] is clamped and flagged, the output stays bounded.
  for (const q16_t bad_dt : {q16_t{0}, q16_t{-5}, std::numeric_limits<q16_t>::max()}) {
    const auto o = s.step(q16::from_double(0.5), q16::from_double(0.2), bad_dt);
    CHECK((o.flags & ctl::kShapeDtClamped) != 0U);
    CHECK((o.flags & ctl::kShapeOverflow) == 0U);
    CHECK(std::hypot(q16::to_double(o.vx), q16::to_double(o.vy)) <= 2.0 + 1e-4);
  }
}

TEST_CASE("Q16.16 helpers saturate instead of wrapping", "[shaping][q16]") {
  bool sat = false;
  CHECK(q16::mul(q16::from_double(30000.0), q16::from_double(30000.0), sat) ==
        std::numeric_limits<q16_t>::max());
  CHECK(sat);
  sat = false;
  CHECK(q16::mul(q16::from_double(-30000.0), q16::from_double(30000.0), sat) ==
        -std::numeric_limits<q16_t>::max());
  CHECK(sat);
  sat = false;
  CHECK(q16::add(std::numeric_limits<q16_t>::max(), q16::kOne, sat) ==
        std::numeric_limits<q16_t>::max());
  CHECK(sat);
  sat = false;
  CHECK(q16::div(q16::kOne, 0, sat) == std::numeric_limits<q16_t>::max());
  CHECK(sat);
  sat = false;
  CHECK(q16::div(q16::from_double(20000.0), q16::from_double(0.001), sat) ==
        std::numeric_limits<q16_t>::max());
  CHECK(sat);
  sat = false;
  CHECK(q16::mul(q16::from_double(1.5), q16::from_double(-2.0), sat) == q16::from_double(-3.0));
  CHECK_FALSE(sat);
  CHECK(q16::isqrt(std::uint64_t{1} << 62u) == (std::uint64_t{1} << 31u));
  CHECK(q16::icbrt(std::uint64_t{27} << 48u) == (std::uint64_t{3} << 16u));
  CHECK(q16::icbrt(std::numeric_limits<std::uint64_t>::max()) == 2642245u);
  // Parameters whose derived bounds would not fit Q16.16 are refused.
  ctl::ShapingParams<double> p = ctl::default_shaping_params<double>();
  p.input_limit = 100.0;  // valid for Shaper<double>, finite differences 4e5 units/s^2
  CHECK(p.validate() == nullptr);
  CHECK(ctl::validate_q16(p) != nullptr);
  ShaperQ16 s(p);
  const auto o = s.step(q16::from_double(0.5), 0, q16::from_double(kDt));
  CHECK((o.flags & ctl::kShapeInputRejected) != 0U);
  // The table's derived bounds fit Q16.16 for the defaults.
  CHECK(ctl::ranges::kAccAxis < 32767.0);
  CHECK(ctl::ranges::kF2Axis < 32767.0);
}
