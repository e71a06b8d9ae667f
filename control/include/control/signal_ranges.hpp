#pragma once
// The declared range of every signal of the tick, and every division of the shaping and the tick
// with the reason its divisor cannot reach zero: ONE table, used by the range property test
// (tests/functional/test_ranges.cpp, every signal on every tick), by the Q16.16 shaper's scaling
// (shaping_q16.hpp) and by the check that docs/numerics.md shows exactly this table.
//
// Bounds are for the product defaults (ShapingParams<double>{}, PathParams{}, CoreConfig{} and
// the default CR10 model, tick 8 ms); the guard column names the parameters, so another
// configuration scales them. Shaper-internal bounds hold for the shaper's whole declared input
// range (|v| <= input_limit per axis, dt in [dt_min_s, dt_max_s]), not only for the tick's.
// constexpr data only: no code runs in the tick from here.
#include <array>
#include <cstddef>
#include <cstdint>

#include "control/path_shaping.hpp"
#include "control/shaping.hpp"

namespace cr10::control::ranges {

//! Signals of the tick, in tick order.
enum class Signal : std::uint8_t {
  kJoyAxis,
  kTickDt,
  kShaperDt,
  kSpeed,
  kFiniteDiff,
  kFilterF1,
  kFilterF2,
  kAccelEstimate,
  kHeadingRate,
  kCurvature,
  kCurvatureRef,
  kSpeedLevel,
  kGain,
  kGainRate,
  kShapedSpeed,
  kRecordCurvature,
  kTaskSpeed,
  kTwistLinearZ,
  kTwistAngular,
  kLambda,
  kJointSpeed,
  kJointAccel,
  kJointJerk,
  kQCmd,
  kPathLag,
  kPathLagTime,
  kPathSigma,
  kPathK,
  kPathRefSpeed,
  kPathRefAccel,
  kPathCurvature,
  kCount
};

//! One row of the range table. [lo, hi] is the declared closed bound.
struct SignalRange {
  Signal id;
  const char* name;     //!< as in the code or the record
  const char* unit;     //!< SI, or joystick units ("units", DESIGN.md 3)
  double lo;            //!< declared lower bound
  double hi;            //!< declared upper bound
  const char* observe;  //!< where the property test reads it
  const char* guard;    //!< the guard that enforces it, or the derivation that implies it
  const char* q16;      //!< how the Q16.16 shaper holds it (shaper signals only), or "-"
};

// The product defaults the bounds are computed from.
inline constexpr ShapingParams<double> kShaping{};
inline constexpr PathParams kPath{};
inline constexpr double kPeriodS = 0.008;              //!< CoreConfig::period_s
inline constexpr double kKvMps = 0.2;                  //!< CoreConfig::k_v_mps
inline constexpr double kTcpCapMps = 0.25;             //!< min(speed_max_mps, model TCP cap)
inline constexpr double kHoldZMps = 0.05;              //!< PlanarTaskParams::max_correction_mps
inline constexpr double kHoldWRadps = 0.25;            //!< ... max_correction_radps
inline constexpr double kLambdaMin = 1e-3;             //!< DlsParams::lambda_min
inline constexpr double kLambdaMax = 0.05;             //!< DlsParams::lambda_max
inline constexpr double kQdMaxRadps = 1.0;             //!< model qd_max (every joint)
inline constexpr double kQddMaxRadps2 = 2.0;           //!< model qdd_max
inline constexpr double kQdddMaxRadps3 = 20.0;         //!< model qddd_max (soft)
inline constexpr double kQMaxRad = 6.27;               //!< widest model position limit
inline constexpr double kTickDtMinS = 0.5 * kPeriodS;  //!< core dt guard
inline constexpr double kTickDtMaxS = 4.0 * kPeriodS;

// Derived shaper bounds (per axis unless named |.|), over the shaper's whole input range.
inline constexpr double kSqrt2 = 1.4142135623730951;
inline constexpr double kVAxis = kShaping.input_limit;
inline constexpr double kVNorm = kSqrt2 * kVAxis;
//! (v - v_prev)/dt: two accepted samples differ by at most 2*input_limit, dt >= dt_min_s.
inline constexpr double kDiffAxis = 2.0 * kVAxis / kShaping.dt_min_s;
//! Seed f1 = v - tau*a; then convex updates.
inline constexpr double kF1Axis = kVAxis + kShaping.accel_tau_s * kDiffAxis;
//! Seed f2 = v - 2*tau*a; then convex updates.
inline constexpr double kF2Axis = kVAxis + 2.0 * kShaping.accel_tau_s * kDiffAxis;
//! a_hat = (f1 - f2)/(tau + dt), or the seed a, or the EMA of a (convex).
inline constexpr double kAccAxis = (kF1Axis + kF2Axis) /
                                               (kShaping.accel_tau_s + kShaping.dt_min_s) >
                                           kDiffAxis
                                       ? (kF1Axis + kF2Axis) /
                                             (kShaping.accel_tau_s + kShaping.dt_min_s)
                                       : kDiffAxis;
//! |e x a|/max(|e|^2, db^2) <= |a|/db.
inline constexpr double kHeadingMax = kSqrt2 * kAccAxis / kShaping.deadband;
//! Jerk when the soft jerk limit yields (position envelope, stop, reset): two accelerations of
//! opposite sign at the limit, one tick apart.
inline constexpr double kJerkHard = 2.0 * kQddMaxRadps2 / kTickDtMinS;
//! K of the bare law, clamped to speed_max * curvature_max^(1/3) (10 m^(-1/3) at 1000 1/m).
inline constexpr double kPathKMax = kTcpCapMps * 10.0;

inline constexpr std::size_t kSignalCount = static_cast<std::size_t>(Signal::kCount);

inline constexpr std::array<SignalRange, kSignalCount> kSignalRanges = {{
    {Signal::kJoyAxis, "joy_vx, joy_vy", "units/s", -1.5, 1.5, "TickRecord::joy_vx/vy",
     "core: finite_in(-1.5, 1.5), else FAULT numeric and the shaper is not run", "Q16 (±1.5)"},
    {Signal::kTickDt, "dt_s (tick)", "s", kTickDtMinS, kTickDtMaxS, "tick times (same formula)",
     "core: clamp((now - last)*1e-9, 0.5*period_s, 4*period_s)", "-"},
    {Signal::kShaperDt, "dt (shaper)", "s", kShaping.dt_min_s, kShaping.dt_max_s, "derived",
     "Shaper: clamp to [dt_min_s, dt_max_s] (kShapeDtClamped); NaN rejected", "Q16 (33..3277 LSB)"},
    {Signal::kSpeed, "|V| = hypot(vx, vy)", "units/s", 0.0, kVNorm, "derived",
     "input_limit per axis (kShapeInputRejected beyond); < deadband -> zero output",
     "Q16; |V|^2 in int64 Q32"},
    {Signal::kFiniteDiff, "a = (v - v_prev)/dt", "units/s^2", -kDiffAxis, kDiffAxis, "derived",
     "2*input_limit/dt_min_s", "Q16 (6000 < 32768)"},
    {Signal::kFilterF1, "f1_x, f1_y", "units/s", -kF1Axis, kF1Axis, "Shaper::state()",
     "seed v - tau_a*a, then convex (backward Euler k in (0,1))", "Q16"},
    {Signal::kFilterF2, "f2_x, f2_y (V_f)", "units/s", -kF2Axis, kF2Axis, "Shaper::state()",
     "seed v - 2*tau_a*a, then convex", "Q16; |V_f|^2 in int64 Q32"},
    {Signal::kAccelEstimate, "acc_x, acc_y (a_hat)", "units/s^2", -kAccAxis, kAccAxis,
     "Shaper::state()", "(|f1|max + |f2|max)/(tau_a + dt_min_s); EMA: convex in a",
     "Q16; cross product in int64 Q32"},
    {Signal::kHeadingRate, "heading_rate w", "rad/s", 0.0, kHeadingMax, "Shaper::state()",
     "|a_hat|/deadband (divisor max(|V_f|^2, deadband^2))",
     "not held: C compared with C_max*|V_f|^2*level in int64 first"},
    {Signal::kCurvature, "curvature C (law)", "1/unit", 0.0, kShaping.curvature_max,
     "ShapingOutput::curvature (record*k_v)",
     "clamp [curvature_min, curvature_max]; 0 first sample", "Q16 (1000)"},
    {Signal::kCurvatureRef, "C_ref", "1/unit", kShaping.curvature_min, kShaping.curvature_max,
     "Shaper::curvature_ref()", "num/den clamped into [C_max^-1/2, C_min^-1/2]*den",
     "sums int64 Q32"},
    {Signal::kSpeedLevel, "s_bar", "units/s", 0.0, kVNorm, "Shaper::state()",
     "convex low-pass of |V|", "Q16"},
    {Signal::kGain, "gain g", "-", 0.0, kShaping.gain_max, "TickRecord::gain, Shaper::state()",
     "clamp [gain_min, gain_max] (target and state); 0 when the output is zero",
     "Q16 (target saturated)"},
    {Signal::kGainRate, "gain rate dg/dt", "1/s", -kShaping.gain_rate_max, kShaping.gain_rate_max,
     "Shaper::state()", "rate limit gain_rate_max (after the accel limit)", "Q16"},
    {Signal::kShapedSpeed, "|V_out| (shaped)", "units/s", 0.0, kShaping.speed_max,
     "|cmd|/k_v bound", "speed cap speed_max, direction kept", "Q16"},
    {Signal::kRecordCurvature, "record curvature", "1/m", 0.0, kShaping.curvature_max / kKvMps,
     "TickRecord::curvature", "shaper C/k_v (<= 5000) or path C (<= curvature_max_per_m)", "-"},
    {Signal::kTaskSpeed, "|(cmd_vx, cmd_vy)| = twist xy", "m/s", 0.0, kTcpCapMps,
     "TickRecord::cmd_v*_mps", "core: cap at min(speed_max_mps, model TCP cap); workspace box",
     "-"},
    {Signal::kTwistLinearZ, "twist vz (z hold)", "m/s", -kHoldZMps, kHoldZMps,
     "planar_task_twist on the record", "cap max_correction_mps", "-"},
    {Signal::kTwistAngular, "|twist w| (orientation hold)", "rad/s", 0.0, kHoldWRadps,
     "planar_task_twist on the record", "norm cap max_correction_radps", "-"},
    {Signal::kLambda, "lambda (DLS)", "-", 0.0, kLambdaMax, "TickRecord::lambda",
     "[lambda_min, lambda_max] when solved (C1 schedule), 0 outside ACTIVE", "-"},
    {Signal::kJointSpeed, "qd_cmd", "rad/s", -kQdMaxRadps, kQdMaxRadps, "TickRecord::qd_cmd_radps",
     "JointLimiter: uniform scaling to qd_max (hard)", "-"},
    {Signal::kJointAccel, "qdd_cmd", "rad/s^2", -kQddMaxRadps2, kQddMaxRadps2,
     "JointLimiter::qdd_cmd_radps2()", "JointLimiter: uniform scaling to qdd_max", "-"},
    {Signal::kJointJerk, "(qdd - qdd_prev)/dt", "rad/s^3", -kJerkHard, kJerkHard,
     "from qdd of two ticks", "soft limit qddd_max (20); yields to position/stop: 2*qdd_max/dt_min",
     "-"},
    {Signal::kQCmd, "q_cmd", "rad", -kQMaxRad, kQMaxRad, "TickRecord::q_cmd_rad",
     "braking envelope to each position limit (per joint; joint3 +-2.861)", "-"},
    {Signal::kPathLag, "lag_m = s_op - sigma", "m", 0.0, kPath.lag_max_m, "TickRecord::lag_m",
     "lag_max_m wall (braking floor) + hard clamp (kPathPositionClamped)", "Fix, cm (7.5)"},
    {Signal::kPathLagTime, "lag_s", "s", 0.0, kPath.lag_max_s, "TickRecord::lag_s",
     "lag_max_s wall + hard clamp", "Fix (0.47)"},
    {Signal::kPathSigma, "sigma (ref_s_m)", "m", 0.0, 1000.0 + kPathStepLimitM,
     "TickRecord::ref_s_m", "rebased past 1000 m; sigma <= s_op",
     "Fix, cm, rebased past 1e4 cm (100 m)"},
    {Signal::kPathK, "K (law constant)", "m^(2/3)/s", 0.0, kPathKMax, "PathShaper::gain_k()",
     "k_nom clamped to [0, speed_max*C_max^(1/3)] (plan bare)",
     "Fix, cm^(2/3)/s (<= 2*speed_max*C_max^(1/3) = 233)"},
    {Signal::kPathRefSpeed, "reference speed v", "m/s", 0.0, kTcpCapMps,
     "PathShaper::reference_speed_mps()", "speed_max_mps (core: <= TCP cap), braking caps",
     "Fix, cm/s (25)"},
    {Signal::kPathRefAccel, "reference accel a", "m/s^2", -kPath.accel_max_mps2,
     kPath.accel_max_mps2, "PathShaper::reference_accel_mps2()",
     "tracker accel limit; not on a kPathPositionClamped tick nor the next (found: up to -4.9)",
     "Acc (int64), cm/s^2: speed_max/dt on a clamp"},
    {Signal::kPathCurvature, "path curvature C(sigma)", "1/m", 0.0, kPath.curvature_max_per_m,
     "TickRecord::path_curvature_per_m", "clamp [curvature_min_per_m, _max]; 0 idle",
     "Fix, 1/cm (10); C^(1/3) stored"},
}};

[[nodiscard]] constexpr bool rows_in_order() noexcept {
  for (std::size_t i = 0; i < kSignalRanges.size(); ++i) {
    if (static_cast<std::size_t>(kSignalRanges[i].id) != i || kSignalRanges[i].name == nullptr) {
      return false;
    }
  }
  return true;
}
static_assert(rows_in_order(), "kSignalRanges: one row per Signal, in enum order");

//! The row of a signal.
[[nodiscard]] constexpr const SignalRange& range(Signal s) noexcept {
  return kSignalRanges[static_cast<std::size_t>(s)];
}

//! One division (or a group of equal ones) and why its divisor is never zero. `expr` is a
//! fragment of the source line, found verbatim in `file`; `count` the '/' operators it stands for.
struct Division {
  const char* file;  //!< path from the repository root
  const char* expr;  //!< verbatim fragment of the code
  int count;         //!< division operators this row covers
  const char* why;   //!< why the divisor is bounded away from zero
};

inline constexpr const char* kShapingCpp = "control/src/shaping.cpp";
inline constexpr const char* kShapingQ16Cpp = "control/src/shaping_q16.cpp";
inline constexpr const char* kCoreCpp = "firmware/core/src/control_core.cpp";
inline constexpr const char* kPathCpp = "control/src/path_shaping.cpp";
//! The path law, once for both arithmetics (double; Q16.16, where every '/' is q16::Acc's,
//! which also flags a zero divisor: kPathOverflow).
inline constexpr const char* kPathImpl = "control/src/path_shaping_impl.hpp";
inline constexpr const char* kPathQ16Cpp = "control/src/path_shaping_q16.cpp";
inline constexpr const char* kQ16Cpp = "control/src/q16.cpp";
inline constexpr const char* kQ16Hpp = "control/include/control/q16.hpp";
inline constexpr const char* kPathHpp = "control/include/control/path_shaping.hpp";
inline constexpr const char* kPathQ16Hpp = "control/include/control/path_shaping_q16.hpp";

inline constexpr std::array<Division, 82> kDivisions = {{
    // Shaper<T> (float and double).
    {kShapingCpp, "T(1) / std::sqrt(params_.curvature_", 3,
     "curvature_ref, _max, _min >= curvature_min > 0 (validate); only with valid params"},
    {kShapingCpp, "ref_eff_den_ / ref_eff_num_", 1,
     "num >= C_max^(-1/2)*den > 0, den = sums + prior > 0 (s_bar >= deadband); reset: C_ref^-1/2"},
    {kShapingCpp, "cross / std::max(ex * ex + ey * ey, params_.deadband", 1,
     "max(|V_f|^2, deadband^2) >= deadband^2 > 0 (state())"},
    {kShapingCpp, "(vx - prev_vx_) / dt", 2, "dt >= dt_min_s > 0 after the dt guard"},
    {kShapingCpp, "dt / (tau_a + dt)", 1, "tau_a >= 0, dt >= dt_min_s"},
    {kShapingCpp, "(f1_x_ - f2_x_) / (tau_a + dt)", 2, "tau_a + dt >= dt_min_s"},
    {kShapingCpp, "(dt / (p.tau_k_s + dt))", 1, "tau_k_s > 0 on this branch, dt >= dt_min_s"},
    {kShapingCpp, "cross / std::max(ex * ex + ey * ey, p.deadband", 1,
     "max(|V_f|^2, deadband^2) >= deadband^2 > 0"},
    {kShapingCpp, "heading_rate / level", 1,
     "level = |V| >= deadband (deadband guard) or max(s_bar, deadband)"},
    {kShapingCpp, "std::cbrt(p.curvature_ref / curvature)", 1, "C clamped >= curvature_min > 0"},
    {kShapingCpp, "std::sqrt(T(1) / curvature)", 1, "C clamped >= curvature_min > 0"},
    {kShapingCpp, "p.tau_ref_s / (p.tau_ref_s + dt)", 1, "tau_ref_s >= 0.5 (validate)"},
    {kShapingCpp, "/ (speed * ref_eff_num_)", 1, "|V| >= deadband; num >= C_max^(-1/2)*den > 0"},
    {kShapingCpp, "(gain_target - gain_) / dt", 1, "dt >= dt_min_s"},
    {kShapingCpp, "(gain_ - gain_prev) / dt", 1, "dt >= dt_min_s"},
    {kShapingCpp, "p.speed_max / speed", 1, "only when g*|V| > speed_max > 0, so |V| > 0"},
    // ShaperQ16 (counted: '/', fix16_sdiv, q16::div, ratio_q16, q16::ratio).
    {kShapingQ16Cpp, "2.0 * p.input_limit / p.dt_min_s", 1, "configuration: dt_min_s > 0"},
    {kShapingQ16Cpp, "(f1 + f2) / (p.accel_tau_s + p.dt_min_s)", 1, "configuration: dt_min_s > 0"},
    {kShapingQ16Cpp, "p.curvature_ref / p.curvature_min", 1, "configuration: curvature_min > 0"},
    {kShapingQ16Cpp, "4.0 / 65536.0", 1, "constant"},
    {kShapingQ16Cpp, "1.0 / std::sqrt(p.curvature_", 3, "configuration: curvatures > 0"},
    {kShapingQ16Cpp, "/ static_cast<std::uint64_t>(curvature)", 1, "C clamped >= C_min >= 1 LSB"},
    {kShapingQ16Cpp, "q16::div(", 9,
     "dt >= dt_min_s (33 LSB), tau + dt >= dt, |V| >= deadband (speed cap); 0 would saturate"},
    {kShapingQ16Cpp, "ratio_q16(", 7,
     "definition + 6: C_ref num > 0, max(|e|^2, db^2), level >= deadband, C >= C_min, |V| >= db"},
    {kShapingQ16Cpp, "q16::ratio(", 2, "wrapper; tau_ref + dt >= 0.5 s"},
    // The tick.
    {kCoreCpp, "v_cap / vo", 2, "only when vo > v_cap > 0"},
    {kCoreCpp, "std::hypot(vx_mps, vy_mps) / vo_now", 1, "guarded: vo_now > 1e-9"},
    {kCoreCpp, "v_cap / v", 2, "only when v > v_cap > 0"},
    {kCoreCpp, "v_cap / v_box", 2, "only when v_box > v_cap > 0"},
    {kCoreCpp, "vx_mps / v_path", 1, "only when v_path > 1e-3"},
    {kCoreCpp, "vy_mps / v_path", 1, "only when v_path > 1e-3"},
    {kCoreCpp, "shaped.curvature / config_.k_v_mps", 1, "k_v_mps >= 1e-6 (validate)"},
    {kCoreCpp, "to_double(cm) / 100.0", 1, "constant (cm -> m)"},
    {kCoreCpp, "to_double(q.gain_k) / kCmPerM23", 1, "constant 100^(2/3)"},
    // The Q16.16 helpers (q16::div, q16::ratio, q16::Acc).
    {kQ16Cpp, "fix16_sdiv(a, b)", 1, "b == 0 returns saturated (flag) just before"},
    {kQ16Cpp, "num / den", 1, "den == 0 returns saturated (flag) first"},
    {kQ16Cpp, "den / 2u) / den", 2, "den > 0 (checked above)"},
    {kQ16Hpp, "static_cast<double>(x) / 65536.0", 1, "constant (conversion for tests)"},
    {kQ16Hpp, "static_cast<double>(raw_) / 65536.0", 1, "constant (conversion for tests)"},
    {kQ16Hpp, "operator/(Acc a, Acc b)", 1, "b == 0 returns saturated (flag) first"},
    {kQ16Hpp, "q = n / d", 1, "d = |b| > 0 (checked above)"},
    // PathShaper and PathShaperQ16 (mode path): validation, then the law.
    {kPathCpp, "step_m) / kH", 1, "kH = kPathSampleSpacingM, a constant > 0"},
    {kPathHpp, "kPathStepLimitM) /", 1, "constant kPathSampleSpacingM > 0 (compile time)"},
    {kPathHpp, "x * (num / den)", 1, "scale: only from cap_vector, where den = len > max_len > 0"},
    {kPathHpp, "den > 0.0 ? num / den : big", 1, "guarded: den > 0"},
    {kPathQ16Hpp, "x * num / den", 1, "scale: only from cap_vector, where den = len > max_len > 0"},
    {kPathQ16Hpp, "num < big * den ? num / den : big", 1, "guarded: den > 0"},
    {kPathQ16Cpp, "16.0 / 65536.0", 1, "constant"},
    {kPathQ16Cpp, "a_b / (p.jerk_max_mps3 * L)", 1, "jerk_max_mps3 >= 1e-3 (validate)"},
    {kPathQ16Cpp, "p.curvature_max_per_m / L", 1, "constant L = 100"},
    {kPathImpl, "per_metre / L", 1, "constant L (1 or 100)"},
    {kPathImpl, "0.5 * p.window_m / kPathSampleSpacingM", 1, "constant > 0"},
    {kPathImpl, "0.5 * p.lag_max_m / kPathSampleSpacingM", 1, "constant > 0"},
    {kPathImpl, "_per_m / L)", 3, "constant L (1 or 100)"},
    {kPathImpl, "Acc(a_brake_mps2_) / Acc(c_.jerk_max)", 1,
     "jerk_max_mps3 >= 1e-3 (validate); q16: >= 6.5 LSB in cm"},
    {kPathImpl, "A::round_int(last_s / h)", 1, "h = sample spacing, a constant > 0"},
    {kPathImpl, "(s - s0) / ds_m", 1, "resampling runs only for a step ds_m > 0"},
    {kPathImpl, "c = A::turn(ux, uy, wx, wy) / arc", 1, "arc = m*h with m >= 2 (m < 2 skipped)"},
    {kPathImpl, "/ n0;", 2, "n0 = (m + 1)^2 >= 1"},
    {kPathImpl, "/ n1 - e", 2, "n1 = (m + 2)^2 >= 4"},
    {kPathImpl, "(span - span0) / (span1 - span0)", 1,
     "span1 > span >= span0: the loop stopped at m because span(m + 1) > span"},
    {kPathImpl, "Acc(c_.tau_k) / (Acc(c_.tau_k) + dt_i)", 1, "tau_k_s >= 0.1 (validate)"},
    {kPathImpl, "(s_m - at(0).s_m) / c_.h", 3, "h constant > 0"},
    {kPathImpl, "(s_m - back.s_m) / span", 2, "guarded: span > 1e-12 (q16: > 0)"},
    {kPathImpl, "lo + (hi - lo) / 2", 1, "integer constant 2"},
    {kPathImpl, "(t_wall - a.t_s) / dt", 1,
     "guarded: dt > 1e-12 (q16: > 0; else the wall is the operator point)"},
    {kPathImpl, "(sb - a.s_m) / dt", 1, "same dt as above"},
    {kPathImpl, "Acc(a_brake_mps2_) / (A::abs(braking_speed(d_m)) + brake_c_mps_)", 1,
     "brake_c > 0 (tau_v_s >= 0.004, a_brake > 0; q16: >= 16 LSB at the capability floor)"},
    {kPathImpl, "(dt / (Acc(p.tau_k) + dt))", 1, "tau_k_s >= 0.1"},
    {kPathImpl, "Acc(k_prior_m_) / prior_speed", 1,
     "prior_speed = max(|v_op|, deadband_mps) moving, else level >= deadband_mps > 0"},
    {kPathImpl, "(Acc(k_num_) + Acc(k_prior_m_) * c13_ref_) / k_den", 1, "guarded: k_den > 0"},
    {kPathImpl, "k_nom / level", 1, "level >= deadband_mps > 0"},
    {kPathImpl, "2 * Acc(brake_c_mps_) * v_hat) /", 1,
     "by 2*a_brake, a_brake = brake_fraction*accel bound >= 0.2*0.05*accel_max > 0"},
    {kPathImpl, "(sigma - s_first) / p.h", 1, "h constant > 0"},
    {kPathImpl, "(s_i - s_prev) / 2", 1, "constant 2"},
    {kPathImpl, "Acc(accel_normal_eff_mps2_) / (c_i * c_i * c_i)", 1,
     "c13 >= curvature_min^(1/3) > 0 (q16: curvature_min_per_m >= 0.1, cube >= 65 LSB)"},
    {kPathImpl, "behind_i) / v_hat", 2, "plan branch only when v_hat > 0"},
    {kPathImpl, "Acc v_target = k / c13_sig", 1, "c13 >= curvature_min^(1/3) > 0"},
    {kPathImpl, "/ (ahead_s - sigma + grad)", 1, "min(sigma + 2h, s_op) - sigma + 2h >= 2h > 0"},
    {kPathImpl, "/ (c13_sig * c13_sig)", 1, "c13 >= curvature_min^(1/3) > 0"},
    {kPathImpl, "/ (Acc(p.tau_v) + dt)", 1, "tau_v_s >= 0.004"},
    {kPathImpl, "/ dt;", 6, "dt >= dt_min_s > 0 after the dt guard"},
}};
static_assert(kDivisions.back().file != nullptr, "kDivisions: array size larger than its rows");

}  // namespace cr10::control::ranges
