// The path shaper in Q16.16 (control/path_shaping_q16.hpp) against the double one
// (control/path_shaping.hpp): the arithmetic's own operations against closed forms, the
// parameters it refuses, the study patterns (per sample where the double law is well
// conditioned, executed beta on all), fuzzed operator input, and the overflow flag.
#include <catch2/catch.hpp>

#include <fix16.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "control/path_shaping.hpp"
#include "control/path_shaping_q16.hpp"
#include "control/q16.hpp"
#include "estimation/beta.hpp"
#include "study_patterns_q16.hpp"

namespace {

namespace ctl = cr10::control;
namespace q16 = ctl::q16;
using ctl::PathOutput;
using ctl::PathOutputQ16;
using ctl::PathParams;
using ctl::PathShaper;
using ctl::PathShaperQ16;
using ctl::q16_t;
using q16::Acc;
using q16::Fix;

constexpr double kKv = 0.2;  // m/s per stick unit, the product's K_v
constexpr double kCm = 100.0;
constexpr double kPi = 3.14159265358979323846;

double cm_to_m(q16_t cm) {
  return q16::to_double(cm) / kCm;
}

q16_t m_to_cm(double m) {
  return q16::from_double(m * kCm);
}

// The study patterns' stick input (tests/support/study_patterns_q16.hpp).
using StudyPattern = cr10::test::StudyPatternQ16;

std::vector<StudyPattern> study_patterns() {
  return cr10::test::load_study_patterns_q16(std::string(CR10_SOURCE_DIR) +
                                             "/tests/unit/control/data/study_patterns_q16.txt");
}

// The core's path parameters at its defaults (speed_max capped at the TCP cap, 0.25 m/s).
PathParams core_params() {
  PathParams p;
  p.speed_max_mps = 0.25;
  return p;
}

//! Per-sample bound of the reference speed along the path, Q16 against double [m/s].
constexpr double kSpeedTol = 2e-3;

// One pattern through both shapers, fed the same quantized input: the operator's velocity
// K_v * stick in cm/s (Q16), the same commanded TCP (the Q16 shaper's ideal follower) and the
// same dt (0.008 s in Q16: 524/65536 s). Also a second double shaper whose input is scaled by
// (1 + 1e-9): its distance from the first is the double law's own conditioning.
struct Comparison {
  double max_dv = 0.0;         // max |v_q16 - v_double| per axis [m/s]
  double max_dref = 0.0;       // max |ref_q16 - ref_double| per axis [m]
  double max_dspeed = 0.0;     // max |speed_q16 - speed_double| along the path [m/s]
  std::size_t speed_off = 0;   // samples with |speed_q16 - speed_double| > kSpeedTol (reported)
  double max_dsigma = 0.0;     // max |sigma_q16 - sigma_double| [m]
  double max_dv_double = 0.0;  // max |v_double - v_double(1 + 1e-9)| per axis [m/s]
  std::size_t overflow = 0;    // ticks with kPathOverflow
  std::size_t over_lag = 0;    // Q16 ticks beyond the lag bounds (1 LSB of slack)
  std::size_t ahead = 0;       // Q16 ticks with the reference ahead of the operator
  double beta_double = 0.0;    // executed beta, each shaper closing its own ideal follower
  double beta_q16 = 0.0;
  double beta_double_perturbed = 0.0;
};

// Executed beta of a path sampled every dt: the project's estimator, over the steady part
// (speed above 0.03 m/s, 10 % trimmed at each end for the stroke's ramp and finish, the lowest
// 5 % of curvature dropped), the same for both arithmetics.
double executed_beta(const std::vector<double>& x, const std::vector<double>& y, double dt) {
  std::vector<double> t(x.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    t[i] = static_cast<double>(i) * dt;
  }
  cr10::estimation::BetaOptions bo;
  bo.speed_threshold = 0.03;
  bo.trim_fraction = 0.1;
  bo.drop_low_c_fraction = 0.05;
  bo.nonlinear = false;
  const cr10::estimation::BetaResult r = cr10::estimation::estimate_beta(t, x, y, bo);
  return r.ok ? r.beta : std::numeric_limits<double>::quiet_NaN();
}

Comparison compare(const StudyPattern& pat, const PathParams& p) {
  Comparison c;
  PathShaper d(p);
  PathShaper d2(p);
  PathShaperQ16 q(p);
  PathShaper d_own(p);
  PathShaper d2_own(p);
  const q16_t dt_q = q16::from_double(0.008);
  const double dt = q16::to_double(dt_q);
  q16_t xq = m_to_cm(0.4);
  q16_t yq = m_to_cm(0.1);
  // Each shaper's own follower, for the executed paths.
  double xd = 0.4;
  double yd = 0.1;
  double x2 = 0.4;
  double y2 = 0.1;
  std::vector<double> pd_x, pd_y, pq_x, pq_y, p2_x, p2_y;
  for (const auto& [sx, sy] : pat.stick) {
    const auto vxq = static_cast<q16_t>(std::lround(static_cast<double>(sx) * kKv * kCm));
    const auto vyq = static_cast<q16_t>(std::lround(static_cast<double>(sy) * kKv * kCm));
    const double vx = cm_to_m(vxq);
    const double vy = cm_to_m(vyq);
    const double px = cm_to_m(xq);
    const double py = cm_to_m(yq);
    const PathOutput od = d.step(vx, vy, px, py, dt);
    const PathOutput o2 = d2.step(vx * (1.0 + 1e-9), vy * (1.0 + 1e-9), px, py, dt);
    const PathOutputQ16 oq = q.step(vxq, vyq, xq, yq, dt_q);
    c.max_dv = std::max({c.max_dv, std::abs(cm_to_m(oq.vx_cmps) - od.vx_mps),
                         std::abs(cm_to_m(oq.vy_cmps) - od.vy_mps)});
    c.max_dref = std::max({c.max_dref, std::abs(cm_to_m(oq.ref_x_cm) - od.ref_x_m),
                           std::abs(cm_to_m(oq.ref_y_cm) - od.ref_y_m)});
    const double dspeed = std::abs(cm_to_m(oq.speed_cmps) - od.speed_mps);
    c.max_dspeed = std::max(c.max_dspeed, dspeed);
    c.speed_off += dspeed > kSpeedTol ? 1u : 0u;
    c.max_dsigma = std::max(c.max_dsigma, std::abs(cm_to_m(oq.sigma_cm) - od.sigma_m));
    c.max_dv_double = std::max(
        {c.max_dv_double, std::abs(o2.vx_mps - od.vx_mps), std::abs(o2.vy_mps - od.vy_mps)});
    if ((oq.flags & ctl::kPathOverflow) != 0u) {
      ++c.overflow;
    }
    if (oq.lag_cm > m_to_cm(p.lag_max_m) + 1 || oq.lag_s > q16::from_double(p.lag_max_s) + 1) {
      ++c.over_lag;
    }
    if (oq.sigma_cm > oq.s_op_cm) {
      ++c.ahead;
    }
    xq += static_cast<q16_t>(std::lround(static_cast<double>(oq.vx_cmps) * dt));
    yq += static_cast<q16_t>(std::lround(static_cast<double>(oq.vy_cmps) * dt));
    pq_x.push_back(cm_to_m(xq));
    pq_y.push_back(cm_to_m(yq));
    const PathOutput a = d_own.step(vx, vy, xd, yd, dt);
    const PathOutput b = d2_own.step(vx * (1.0 + 1e-9), vy * (1.0 + 1e-9), x2, y2, dt);
    xd += a.vx_mps * dt;
    yd += a.vy_mps * dt;
    x2 += b.vx_mps * dt;
    y2 += b.vy_mps * dt;
    pd_x.push_back(xd);
    pd_y.push_back(yd);
    p2_x.push_back(x2);
    p2_y.push_back(y2);
  }
  c.beta_double = executed_beta(pd_x, pd_y, dt);
  c.beta_q16 = executed_beta(pq_x, pq_y, dt);
  c.beta_double_perturbed = executed_beta(p2_x, p2_y, dt);
  return c;
}

}  // namespace

TEST_CASE("Q16 arithmetic: products, quotients and roots against double, saturation flagged",
          "[path_shaping][q16]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double worst_mul = 0.0;
  double worst_div = 0.0;
  double worst_sqrt = 0.0;
  double worst_cbrt = 0.0;
  double worst_hypot = 0.0;
  q16::clear_saturation();
  for (int i = 0; i < 200000; ++i) {
    // Magnitudes from 2^-10 to 2^20, both signs: the range the path law forms.
    const double a = std::ldexp(u(rng), static_cast<int>(std::lround(15.0 * u(rng))) + 5);
    const double b = std::ldexp(u(rng), static_cast<int>(std::lround(15.0 * u(rng))) + 5);
    const Acc qa = Acc::from_raw(std::llround(a * 65536.0));
    const Acc qb = Acc::from_raw(std::llround(b * 65536.0));
    const double ea = qa.to_double();
    const double eb = qb.to_double();
    if (std::abs(ea * eb) < 1e9) {
      worst_mul = std::max(worst_mul, std::abs((qa * qb).to_double() - ea * eb) * 65536.0);
    }
    if (eb != 0.0 && std::abs(ea / eb) < 1e9) {
      worst_div = std::max(worst_div, std::abs((qa / qb).to_double() - ea / eb) * 65536.0);
    }
    worst_sqrt =
        std::max(worst_sqrt,
                 std::abs(q16::sqrt(q16::abs(qa)).to_double() - std::sqrt(std::abs(ea))) * 65536.0);
    if (std::abs(ea) < 32768.0) {
      worst_cbrt =
          std::max(worst_cbrt, std::abs(q16::cbrt(qa).to_double() - std::cbrt(ea)) * 65536.0);
    }
    // Beyond 2^15 the operands are scaled down to fit the 64-bit square: relative 2^-31 there.
    const double h = std::hypot(ea, eb);
    worst_hypot = std::max(worst_hypot, std::abs(q16::hypot(qa, qb).to_double() - h) * 65536.0 /
                                            std::max(1.0, h * std::ldexp(1.0, -15)));
  }
  INFO("worst error [LSB]: mul " << worst_mul << ", div " << worst_div << ", sqrt " << worst_sqrt
                                 << ", cbrt " << worst_cbrt << ", hypot " << worst_hypot);
  CHECK(!q16::saturated());
  CHECK(worst_mul <= 0.5 + 1e-9);  // rounded to nearest
  CHECK(worst_div <= 0.5 + 1e-9);
  CHECK(worst_sqrt < 1.0 + 1e-9);  // floor
  CHECK(worst_cbrt < 1.0 + 1e-9);
  CHECK(worst_hypot < 4.5);  // floor; beyond 2^15 the scaled operands: relative 2^-29

  // Saturation: never a wrap-around, always the flag.
  const Acc big = Acc::from_raw(Acc::kRawMax);
  q16::clear_saturation();
  CHECK((big * Acc(4)).raw() == Acc::kRawMax);
  CHECK(q16::saturated());
  q16::clear_saturation();
  CHECK((-big - Acc(1)).raw() == -Acc::kRawMax);
  CHECK(q16::saturated());
  q16::clear_saturation();
  CHECK((Acc(1) / Acc(0)).raw() == Acc::kRawMax);
  CHECK(q16::saturated());
  q16::clear_saturation();
  const Fix stored = Acc(40000);  // beyond Q16.16
  CHECK(stored.raw() == 0x7FFFFFFF);
  CHECK(q16::saturated());
  q16::clear_saturation();
  const Fix fits = Acc(32767);
  CHECK(fits.raw() == 32767 * 65536);
  CHECK(!q16::saturated());
  CHECK(q16::sqrt(Acc(-1)).raw() == 0);
  CHECK(q16::saturated());
  q16::clear_saturation();
}

TEST_CASE("Q16 turning angle: CORDIC within 2^-15 rad of atan2, where fix16_atan2 is not",
          "[path_shaping][q16]") {
  // The chords of the curvature window: about 5 mm, in cm, at every angle; their turning angle
  // is the path's curvature times the arc.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  double worst = 0.0;
  double worst_fix16 = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double th0 = 2.0 * kPi * u(rng);
    const double turn = kPi * u(rng) * (i % 2 == 0 ? 1.0 : 0.01);  // also tiny turns
    const double r1 = 0.2 + 0.6 * u(rng);
    const double r2 = 0.2 + 0.6 * u(rng);
    const Acc ux = Acc::from_raw(std::llround(r1 * std::cos(th0) * 65536.0));
    const Acc uy = Acc::from_raw(std::llround(r1 * std::sin(th0) * 65536.0));
    const Acc wx = Acc::from_raw(std::llround(r2 * std::cos(th0 + turn) * 65536.0));
    const Acc wy = Acc::from_raw(std::llround(r2 * std::sin(th0 + turn) * 65536.0));
    const double cx = ux.to_double() * wy.to_double() - uy.to_double() * wx.to_double();
    const double dx = ux.to_double() * wx.to_double() + uy.to_double() * wy.to_double();
    const double exact = std::atan2(std::abs(cx), dx);  // of the quantized chords
    worst = std::max(worst, std::abs(q16::turn_angle(ux, uy, wx, wy).to_double() - exact));
    const fix16_t f = fix16_atan2(fix16_from_dbl(std::abs(cx)), fix16_from_dbl(dx));
    worst_fix16 = std::max(worst_fix16, std::abs(fix16_to_dbl(f) - exact));
  }
  INFO("worst CORDIC error " << worst << " rad, libfixmath fix16_atan2 " << worst_fix16 << " rad");
  CHECK(worst < 1.0 / 32768.0);
  // Why it is not libfixmath's: 0.01 rad over the 5 mm half window is 2 1/m of curvature.
  CHECK(worst_fix16 > 10.0 * worst);
}

TEST_CASE("validate_q16 for path: defaults valid, every refused field named",
          "[path_shaping][q16]") {
  CHECK(ctl::validate_q16(PathParams{}) == nullptr);
  CHECK(ctl::validate_q16(core_params()) == nullptr);
  struct Bad {
    const char* field;
    PathParams p;
  };
  std::vector<Bad> bad;
  PathParams p;
  p.jerk_max_mps3 = 400.0;
  bad.push_back({"jerk_max_mps3", p});
  p = PathParams{};
  p.curvature_min_per_m = 0.05;
  bad.push_back({"curvature_min_per_m", p});
  p = PathParams{};
  p.dt_min_s = 1e-4;
  bad.push_back({"dt_min_s", p});
  p = PathParams{};
  p.deadband_mps = 1e-6;
  bad.push_back({"deadband_mps", p});
  p = PathParams{};
  p.curvature_max_per_m = 1e6;
  p.tau_k_s = 20.0;
  p.input_limit_mps = 2.0;
  p.dt_max_s = 0.035;  // one tick of travel at the input limit within the buffer's 0.1 m
  bad.push_back({"tau_k_s", p});
  p = PathParams{};
  p.lag_max_m = -1.0;  // the double rules come first
  bad.push_back({"lag_max_m", p});
  for (const Bad& b : bad) {
    const char* e = ctl::validate_q16(b.p);
    REQUIRE(e != nullptr);
    INFO(e);
    CHECK(std::string(e).rfind(b.field, 0) == 0);
  }
  // Refused parameters give a shaper that rejects every input rather than one that saturates.
  PathShaperQ16 s(bad.front().p);
  const PathOutputQ16 o = s.step(m_to_cm(0.1), 0, 0, 0, q16::from_double(0.008));
  CHECK((o.flags & ctl::kPathInputRejected) != 0u);
  CHECK(o.vx_cmps == 0);
}

TEST_CASE("Q16 path shaper matches the double one on the study patterns", "[path_shaping][q16]") {
  const std::vector<StudyPattern> patterns = study_patterns();
  REQUIRE(patterns.size() == 10u);
  const PathParams p = core_params();
  // Where the double law is well conditioned (a 1e-9 relative change of its input moves its
  // output by less than 1e-6 m/s): since its path is smoothed, every study pattern but the
  // scribble, whose cusps start new strokes. There the Q16 shaper is held to: the reference
  // speed along the path within one tick of the acceleration bound on every sample (within
  // kSpeedTol on most; more only where a guard engages one tick apart in the two arithmetics);
  // the arc position within 2.5 mm (its quantization error integrates: the lag has no restoring
  // force between its bounds); the executed beta within 0.005.
  constexpr double kSigmaTol = 2.5e-3;  // [m] (measured at most 2.0 mm)
  constexpr double kBetaTol = 0.005;
  std::size_t well_conditioned = 0;
  for (const StudyPattern& pat : patterns) {
    const Comparison c = compare(pat, p);
    INFO(pat.id << ": max |dspeed| " << c.max_dspeed << " m/s (" << c.speed_off << " of "
                << pat.stick.size() << " samples beyond " << kSpeedTol << "), max |dsigma| "
                << c.max_dsigma << " m, max |dv| " << c.max_dv << " m/s, max |dref| " << c.max_dref
                << " m; double vs double(1+1e-9) " << c.max_dv_double << " m/s; beta double "
                << c.beta_double << " q16 " << c.beta_q16 << " double(1+1e-9) "
                << c.beta_double_perturbed);
    CHECK(c.overflow == 0u);
    CHECK(c.over_lag == 0u);
    CHECK(c.ahead == 0u);
    REQUIRE(std::isfinite(c.beta_double));
    REQUIRE(std::isfinite(c.beta_q16));
    if (c.max_dv_double < 1e-6) {
      ++well_conditioned;
      CHECK(c.max_dspeed <= p.accel_max_mps2 * 0.008);
      CHECK(c.max_dsigma <= kSigmaTol);
      CHECK(std::abs(c.beta_q16 - c.beta_double) <= kBetaTol);
    } else {
      // Where it is not, no per-sample bound exists for either arithmetic; the executed beta
      // must still agree as well as the double law agrees with itself (plus the bound above).
      CHECK(std::abs(c.beta_q16 - c.beta_double) <=
            std::abs(c.beta_double_perturbed - c.beta_double) + 2.0 * kBetaTol);
    }
    if (pat.id == "ellipse-1") {
      CHECK(c.max_dv_double < 1e-6);  // the must-show pattern is compared per sample
    }
  }
  CHECK(well_conditioned >= 9u);
}

TEST_CASE("Q16 path shaper on fuzzed operator input: bounded, never ahead, no overflow",
          "[path_shaping][q16][alloc]") {
  const PathParams p = core_params();
  PathShaperQ16 s(p);
  std::mt19937_64 rng(20261222);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double out_max = (p.speed_max_mps + p.feedback_max_mps) * kCm + 1e-3;
  double cx = 0.0;  // commanded TCP [cm]
  double cy = 0.0;
  double vx = 0.0;  // operator [cm/s]
  double vy = 0.0;
  long hold = 0;
  long bad_left = 0;
  std::size_t bad_output = 0;
  std::size_t ahead = 0;
  std::size_t over_lag = 0;
  std::size_t overflow = 0;
  std::size_t rejected = 0;
  std::size_t strokes = 0;
  double worst = 0.0;
  cr10::test::AllocationScope scope;
  // 5e5 ticks (about 3.5 s in Release); the sanitizer and Debug builds run 1e5.
  constexpr long kTicks = CR10_SLOW_BUILD != 0 ? 100000 : 500000;
  for (long k = 0; k < kTicks; ++k) {
    if (--hold <= 0) {
      const double pick = u(rng);
      hold = 1 + static_cast<long>(u(rng) * 100.0);
      if (pick < 0.2) {
        vx = vy = 0.0;  // centred
      } else if (pick < 0.3) {
        vx = -vx;  // reversal: a cusp
        vy = -vy;
      } else if (pick < 0.35) {
        hold = 1;  // zero-length stroke
        vx = 0.5;
        vy = 0.0;
      } else if (pick < 0.37) {
        bad_left = 1 + static_cast<long>(u(rng) * 5.0);  // NaN marker or beyond the limit
      } else if (pick < 0.40) {
        hold = 200;  // tremor at the Nyquist rate around a slow drift
        vx = 2.0;
        vy = 0.0;
      } else {
        const double a = 2.0 * kPi * u(rng);
        const double m = 30.0 * u(rng);
        vx = m * std::cos(a);
        vy = m * std::sin(a);
      }
    }
    double ux = vx;
    if (hold > 100 && vx == 2.0) {
      ux = (k % 2 == 0) ? 25.0 : -21.0;
    }
    q16_t in_x = q16::from_double(ux);
    if (bad_left > 0) {
      --bad_left;
      in_x = (bad_left % 2 == 0) ? INT32_MIN : q16::from_double(150.0);  // NaN, > input_limit
    }
    const double dt = 0.008 * (0.05 + 1.5 * u(rng));  // jitter, also outside the guard
    const PathOutputQ16 o = s.step(in_x, q16::from_double(vy), q16::from_double(cx),
                                   q16::from_double(cy), q16::from_double(dt));
    strokes += (o.flags & ctl::kPathStrokeStart) != 0u ? 1u : 0u;
    rejected += (o.flags & ctl::kPathInputRejected) != 0u ? 1u : 0u;
    overflow += (o.flags & ctl::kPathOverflow) != 0u ? 1u : 0u;
    const double speed = std::hypot(q16::to_double(o.vx_cmps), q16::to_double(o.vy_cmps));
    worst = std::max(worst, speed);
    if (speed > out_max) {
      ++bad_output;
    }
    if (o.sigma_cm > o.s_op_cm) {
      ++ahead;
    }
    if (o.lag_cm > m_to_cm(p.lag_max_m) + 1 || o.lag_s > q16::from_double(p.lag_max_s) + 1) {
      ++over_lag;
    }
    // A slow servo (70 % of the command), kept on the table.
    cx = std::clamp(cx + 0.7 * q16::to_double(o.vx_cmps) * dt, -100.0, 100.0);
    cy = std::clamp(cy + 0.7 * q16::to_double(o.vy_cmps) * dt, -100.0, 100.0);
  }
  const std::size_t allocations = scope.allocations();
  INFO("strokes " << strokes << ", rejected " << rejected << ", worst speed " << worst << " cm/s");
  CHECK(allocations == 0u);
  CHECK(overflow == 0u);
  CHECK(bad_output == 0u);
  CHECK(ahead == 0u);
  CHECK(over_lag == 0u);
  CHECK(strokes > static_cast<std::size_t>(kTicks / 1000));   // 782 in 5e5
  CHECK(rejected > static_cast<std::size_t>(kTicks / 2500));  // 555 in 5e5
}

TEST_CASE("Q16 path shaper: a stored value beyond Q16.16 gives kPathOverflow and a zero command",
          "[path_shaping][q16]") {
  // Parameters the double rules accept but validate_q16 refuses: K's sums, C_max^(1/3) times the
  // operator's arc over tau_k, outgrow Q16.16 for a fast operator on a folding path (every
  // sample at C_max). The template instance itself (not PathShaperQ16, which refuses them) must
  // then flag the overflow, stop, and start clean.
  PathParams p;
  p.curvature_max_per_m = 1e6;
  p.input_limit_mps = 2.0;
  p.speed_max_mps = 2.0;
  p.tau_k_s = 20.0;
  p.dt_max_s = 0.035;
  REQUIRE(p.validate() == nullptr);
  REQUIRE(ctl::validate_q16(p) != nullptr);
  ctl::BasicPathShaper<ctl::PathArithQ16> s(p);
  const Fix dt = Fix::from_double(0.004);
  std::size_t first_overflow = 0;
  std::size_t after = 0;
  for (std::size_t k = 1; k < 20000 && after == 0; ++k) {
    // Back and forth at the input limit: the path retraces itself, and every sample within half
    // a window of a reversal folds (C_max).
    const double sign = (k % 2 == 0) ? 1.0 : -1.0;
    const auto o = s.step(Fix::from_double(200.0 * sign), Fix{}, Fix{}, Fix{}, dt);
    if ((o.flags & ctl::kPathOverflow) != 0u && first_overflow == 0) {
      first_overflow = k;
      CHECK(o.vx_mps.raw() == 0);
      CHECK(o.vy_mps.raw() == 0);
      CHECK(s.idle());
    } else if (first_overflow != 0) {
      after = k;
      CHECK((o.flags & ctl::kPathStrokeStart) != 0u);  // the next tick starts a new stroke
    }
  }
  INFO("first overflow at tick " << first_overflow);
  CHECK(first_overflow > 0u);
  CHECK(after == first_overflow + 1);
}
