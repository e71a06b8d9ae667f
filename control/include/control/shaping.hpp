#pragma once
// Velocity shaping: operator joystick velocity V -> shaped velocity command (DESIGN.md section 3).
//
// Units: V is in joystick units per second ("units/s"; full stick on one axis = 1). Integrating V
// over time gives the operator's path in "units", so curvatures are in 1/unit and heading rates in
// rad/s. The caller scales the result to m/s (V_d = K_v * V_h) and caps it again in task space.
//
// Real-time safety: Shaper::step() and everything it calls are allocation-free, exception-free,
// lock-free, read no clock (dt is an argument) and reject NaN/Inf. Implemented for float and double
// (explicit instantiations in shaping.cpp).
#include <array>
#include <cstdint>
#include <string_view>

namespace cr10::control {

//! Shaping law selector. kDirect: traditional teleoperation; kPaper: the published law;
//! kHumanized: the law on the executed path (beta = -1/3), the default; kPath: the law along the
//! buffered intended path with bounded lag (control/path_shaping.hpp; Shaper passes V unchanged).
enum class ShapingMode : std::uint8_t { kDirect, kPaper, kHumanized, kPath };

//! Every ShapingMode, in declaration order (kDirect first: the reference of comparisons). The one
//! list that tools iterate (cr10-study, the study tables); extend it with the enum.
inline constexpr std::array<ShapingMode, 4> kShapingModes = {
    ShapingMode::kDirect, ShapingMode::kPaper, ShapingMode::kHumanized, ShapingMode::kPath};

//! Name of a mode: "direct", "paper", "humanized", "path". Never null.
[[nodiscard]] const char* to_string(ShapingMode mode) noexcept;

//! Parses "direct", "paper", "humanized" or "path" (exact, lower case) into out.
//! @return true on success; on failure out is left unchanged.
[[nodiscard]] bool parse_shaping_mode(std::string_view text, ShapingMode& out) noexcept;

//! Bits of ShapingOutput::flags: which guard acted on this sample.
enum ShapingFlag : std::uint32_t {
  kShapeDeadband = 1u << 0,          //!< |V| below deadband: zero output, state reset
  kShapeCurvatureClamped = 1u << 1,  //!< curvature estimate clamped to [curvature_min, _max]
  kShapeGainClamped = 1u << 2,       //!< gain clamped to [gain_min, gain_max]
  kShapeSpeedCapped = 1u << 3,       //!< output speed capped at speed_max
  kShapeGainRateLimited = 1u << 4,   //!< gain change limited by gain_rate_max
  kShapeInputRejected = 1u << 5,     //!< NaN/Inf/out-of-range V or non-finite dt: zero, fault
  kShapeDtClamped = 1u << 6,         //!< dt outside [dt_min_s, dt_max_s], clamped
  kShapeGainAccelLimited = 1u << 7,  //!< gain rate change limited by gain_accel_max
};

//! Parameters of the shaper. Defaults are the product defaults; validate() checks the ranges of
//! the configuration's `shaping` table (docs/configuration.md), closed intervals.
//!
//! Choice of curvature_ref (C_ref, where the gain is 1): the reference stroke is the bundled
//! constant-speed ellipse (semi-axes 0.4 x 0.2 units, 3 s per loop, so 0.646 units/s). In
//! humanized mode with a steady operator speed the gain is (C/C_ref)^(-1/2), so the mean output
//! speed equals the operator's when C_ref = (mean over arc length of C^(-1/2))^(-2); for that
//! ellipse this is 2.27 1/unit (simulated with all
//! guards: mean speed 1.002 x direct). Holding the mean speed holds the completion time: the
//! executed path keeps the operator's heading over time, so it is traversed in the same time at the
//! same mean speed. Strokes that are much tighter (larger C) run slower and wider ones faster, in
//! proportion (C_typical/C_ref)^(-1/2), as human strokes do; tune C_ref per application if needed.
//! Paper mode uses the same C_ref as a normaliser (see Shaper).
template <typename T>
struct ShapingParams {
  ShapingMode mode = ShapingMode::kHumanized;  //!< law selector
  //! EMA factor of the acceleration estimate, [1e-4, 1]; per sample (0.15 at 4 ms is a 23 ms lag).
  //! Used only when accel_tau_s is 0 (the published estimator).
  T alpha = T(0.15);
  //! Time constant of each of the two equal first-order sections of the critically damped
  //! low-pass through which the curvature estimator sees V [s], [0, 0.5]; 0 -> alpha EMA.
  //! Stated in seconds, so it does not depend on the tick. At 8-12 Hz operator tremor it
  //! attenuates the acceleration by 1 + (2 pi f tau)^2 (0.04 s: 7x at 10 Hz, 0.08 s delay).
  T accel_tau_s = T(0.04);
  //! |V| below this gives zero output and resets the state [units/s], [1e-6, 0.99].
  T deadband = T(0.02);
  //! Clamp of the curvature estimate [1/unit], min in [1e-6, 1e5], max in [1e-5, 1e6], min < max.
  //! min bounds the gain on straight strokes and at inflections, max bounds it in cusps and
  //! reversals.
  T curvature_min = T(0.05);
  T curvature_max = T(1000);
  //! C_ref: curvature at which the gain is 1 [1/unit], [1e-6, 1e6] and inside
  //! [curvature_min, curvature_max].
  T curvature_ref = T(2.27);
  //! Adapt C_ref to the stroke (humanized mode only): C_ref = (mean over arc length of the law's
  //! C^(-1/2))^(-2), a running estimate forgetting with tau_ref_s, so the mean gain stays 1 for
  //! any stroke size. Starts from curvature_ref, which counts as ref_prior_path_units of path
  //! (forgotten like the rest); bounded to [curvature_min, curvature_max]; reset on the deadband.
  bool curvature_ref_adaptive = true;
  //! Forgetting time constant of the adaptive C_ref [s], [0.5, 100].
  T tau_ref_s = T(4);
  //! Path the configured curvature_ref is worth at the start of a stroke [units], [1e-3, 100].
  T ref_prior_path_units = T(1);
  //! Clamp of the gain g = |V_out|/|V| [-], gain_min in [1e-3, 1], gain_max in [1, 10].
  T gain_min = T(0.25);
  T gain_max = T(2.5);
  //! Maximum |dg/dt| [1/s], [1e-3, 1e4]. A released stick is never delayed by it (zero input ->
  //! zero).
  T gain_rate_max = T(25);
  //! Maximum |d2g/dt2| [1/s^2], [0, 1e6]; 0 -> off. Bounds the sign changes of dg/dt that a rate
  //! limit alone lets through. Never delays a stop either.
  T gain_accel_max = T(0);
  //! Output speed cap [units/s], [1e-3, 100].
  T speed_max = T(2);
  //! Time constant of the operator speed level s_bar [s], [0, 10]; 0 -> s_bar = |V|.
  T tau_k_s = T(1);
  //! dt guard [s], dt_min_s in [1e-6, 0.5], dt_max_s in [1e-5, 1], dt_min_s < dt_max_s; dt outside
  //! is clamped (flag kShapeDtClamped).
  T dt_min_s = T(0.0005);
  T dt_max_s = T(0.05);
  //! |vx| or |vy| beyond this is rejected [units/s], [1e-3, 100].
  T input_limit = T(1.5);

  //! Checks every field. @return nullptr if valid, else a static string naming the field.
  [[nodiscard]] const char* validate() const noexcept;
};

//! The product defaults (same as a default-constructed ShapingParams).
template <typename T>
[[nodiscard]] ShapingParams<T> default_shaping_params() noexcept {
  return ShapingParams<T>{};
}

//! Result of one shaping step.
template <typename T>
struct ShapingOutput {
  T vx;                 //!< shaped command [units/s]
  T vy;                 //!< shaped command [units/s]
  T curvature;          //!< curvature estimate used by the law, after clamping [1/unit]; 0 if none
  T gain;               //!< |V_out|/|V| applied on this sample [-]; 0 when the output is zero
  std::uint32_t flags;  //!< ShapingFlag bits
};

//! Internal state of a Shaper after its last step, for range checks and diagnostics
//! (docs/numerics.md). Units as in Shaper; all zero (gain 1) after a reset.
template <typename T>
struct ShaperState {
  T f1_x, f1_y;     //!< first low-pass section [units/s]
  T f2_x, f2_y;     //!< second section, V_f [units/s]
  T acc_x, acc_y;   //!< acceleration estimate a_hat [units/s^2]
  T heading_rate;   //!< |V_f x a_hat|/max(|V_f|^2, deadband^2) of the state [rad/s]
  T speed_level;    //!< s_bar [units/s]
  T gain;           //!< rate-limited gain state [-]
  T gain_rate;      //!< dg/dt of the last sample [1/s]
  T curvature_ref;  //!< C_ref in use [1/unit]
};

//! Stateful shaper, one per operator input stream.
//!
//! Per step, with accel_tau_s > 0: V_f = L(V) with L two first-order sections of time constant
//! accel_tau_s in cascade, a_hat = dV_f/dt (exact derivative of the filter state), and
//! w_hat = |V_f x a_hat|/|V_f|^2 (heading rate). Filtering V and a alike keeps them in phase, so
//! w_hat is exact on a circle at any tau, only delayed. With accel_tau_s = 0 (published):
//! a = (V - V_prev)/dt (dt guarded), a_hat = alpha*a + (1-alpha)*a_hat, w_hat = |V x a_hat|/|V|^2.
//! C_hat = w_hat/|V|. Then, by mode:
//!  - direct:    g = 1. Also path: its timing is done by PathShaper, so Shaper passes V through.
//!  - paper:     g = (C/C_ref)^(-1/3), C = clamp(C_hat): the published v_h = |V|*C^(-1/3), whose
//!               constant factor C_ref^(1/3) is part of the published K_v; normalising by C_ref
//!               keeps g near 1 and leaves the exponent as published (beta = -1/4 executed).
//!  - humanized: v_out = s_bar*(w_hat/(s_bar*C_ref))^(-1/2), i.e. g = (s_bar/|V|)*(C/C_ref)^(-1/2)
//!               with C = clamp(w_hat/s_bar) and s_bar a first-order low-pass of |V| (tau_k_s).
//! C_ref is curvature_ref, or its adaptive estimate (curvature_ref_adaptive, humanized only).
//! g is clamped to [gain_min, gain_max], rate (and optionally acceleration) limited, and
//! V_out = g*V (direction of V) is capped
//! at speed_max. After a reset g restarts from 1: the first sample passes V unchanged, the first
//! finite difference seeds the EMA, and g then moves at the gain rate, so a restart cannot jump.
template <typename T>
class Shaper {
 public:
  //! @param p valid parameters (check with validate() first; invalid ones give zero output).
  explicit Shaper(const ShapingParams<T>& p) noexcept;

  //! Replaces the parameters, keeping the state; call between ticks. Invalid p are ignored.
  //! @return true if p was valid and applied.
  bool set_params(const ShapingParams<T>& p) noexcept;

  //! Forgets the history (as after a deadband sample).
  void reset() noexcept;

  //! One sample. @param vx, vy operator velocity [units/s]; @param dt_s time since the previous
  //! sample [s]. @return the shaped command; finite and bounded by speed_max for any input.
  [[nodiscard]] ShapingOutput<T> step(T vx, T vy, T dt_s) noexcept;

  //! Current parameters.
  [[nodiscard]] const ShapingParams<T>& params() const noexcept { return params_; }

  //! C_ref used on the last sample [1/unit]: curvature_ref, or the adaptive estimate.
  [[nodiscard]] T curvature_ref() const noexcept;

  //! Read-only view of the internal state (range checks, docs/numerics.md). Real-time safe.
  [[nodiscard]] ShaperState<T> state() const noexcept;

 private:
  void cache_params() noexcept;

  ShapingParams<T> params_;
  bool params_valid_ = false;
  bool has_prev_ = false;  //!< V_prev valid (false after a reset)
  bool seeded_ = false;    //!< EMA holds at least one finite difference
  T prev_vx_ = T(0);
  T prev_vy_ = T(0);
  T acc_x_ = T(0);  //!< EMA acceleration [units/s^2]
  T acc_y_ = T(0);
  T f1_x_ = T(0);  //!< first section of the estimator low-pass [units/s]
  T f1_y_ = T(0);
  T f2_x_ = T(0);  //!< second section, V_f [units/s]
  T f2_y_ = T(0);
  T ref_num_ = T(0);      //!< forgotten sum of s_bar*C^(-1/2)*dt [units^(3/2)]
  T ref_den_ = T(0);      //!< forgotten sum of s_bar*dt, the path seen [units]
  T ref_prior_ = T(0);    //!< remaining weight of the configured C_ref [units]
  T ref_eff_num_ = T(1);  //!< C_ref^(-1/2) in use = ref_eff_num_/ref_eff_den_ [unit^(1/2)]
  T ref_eff_den_ = T(1);
  T ref_rsqrt_cfg_ = T(1);  //!< curvature_ref^(-1/2), cached with the parameters
  T ref_rsqrt_lo_ = T(1);   //!< curvature_max^(-1/2)
  T ref_rsqrt_hi_ = T(1);   //!< curvature_min^(-1/2)
  T gain_rate_ = T(0);      //!< dg/dt of the last sample [1/s]
  T speed_level_ = T(0);    //!< s_bar [units/s]
  T gain_ = T(1);           //!< rate-limited gain state [-]
};

extern template struct ShapingParams<double>;
extern template struct ShapingParams<float>;
extern template class Shaper<double>;
extern template class Shaper<float>;

}  // namespace cr10::control
