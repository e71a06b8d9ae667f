#pragma once
// The path shaper of path_shaping.hpp (mode `path`) in Q16.16 fixed point, for an MCU without an
// FPU: the same law, guards, plan and buffer, from the same source (the template
// BasicPathShaper, instantiated here with PathArithQ16), no floating point in step().
//
// Units: centimetres and seconds (cm, cm/s, cm/s^2, 1/cm). In metres, Q16.16's 2^-16 would be
// 15 um: a chord of the 10 mm curvature window would then turn by up to 0.003 rad of rounding,
// 0.6 1/m of curvature, on the order of the clamp's floor (1 1/m). In centimetres the same
// rounding is 0.15 um, and every stored value still fits (docs/numerics.md, "The path shaper in
// Q16.16").
//
// Scaling: stored values (buffer samples, states, cached parameters, outputs) are q16::Fix;
// every expression is formed in q16::Acc (int64 at 2^-16), and a store that does not fit, a
// division by zero or a root out of its domain sets the saturation flag, which step() turns into
// kPathOverflow, a zero command and a dropped buffer. validate_q16() refuses the parameters whose
// stored values would not fit or whose divisors would round to zero; within them, and for any
// input, the flag is never raised (tests/unit/control/test_path_shaping_q16.cpp). Input outside
// the declared range (|v| > input_limit, |p| > position_limit, libfixmath's overflow marker for
// NaN) gives kPathInputRejected, as in double.
//
// Real-time safety: as PathShaper: fixed capacity, allocation-free, exception-free, no clock.
#include <cstdint>

#include "control/path_shaping.hpp"
#include "control/q16.hpp"

namespace cr10::control {

//! The path shaper's arithmetic in Q16.16, lengths in centimetres (see PathArithDouble).
struct PathArithQ16 {
  using Num = q16::Fix;
  using Acc = q16::Acc;
  static constexpr double kLengthPerMetre = 100.0;  //!< length unit: the centimetre
  //! Arc rebased beyond 100 m (1e4 cm) and time beyond 1e4 s, so both stay inside Q16.16.
  static constexpr double kArcRebase = 1.0e4;   //!< [cm]
  static constexpr double kTimeRebase = 1.0e4;  //!< [s]
  static consteval Acc lit(double x) noexcept { return Acc::lit(x); }
  static Num from_double(double x) noexcept { return Num::from_double(x); }
  //! INT32_MIN is libfixmath's overflow marker (the conversion of NaN): not a number.
  static bool finite(Num x) noexcept { return x.raw() != INT32_MIN; }
  static Acc abs(Acc x) noexcept { return q16::abs(x); }
  static Acc sqrt(Acc x) noexcept { return q16::sqrt(x); }
  static Acc cbrt(Acc x) noexcept { return q16::cbrt(x); }
  static Acc hypot(Acc x, Acc y) noexcept { return q16::hypot(x, y); }
  static Acc turn(Acc ux, Acc uy, Acc wx, Acc wy) noexcept {
    return q16::turn_angle(ux, uy, wx, wy);
  }
  static std::int64_t floor_int(Acc x) noexcept { return q16::floor_int(x); }
  static std::int64_t round_int(Acc x) noexcept { return q16::round_int(x); }
  static Acc highest() noexcept { return Acc::from_raw(Acc::kRawMax); }
  //! x * num / den, den > 0: the product first, so that a small ratio keeps its precision.
  static Acc scale(Acc x, Acc num, Acc den) noexcept { return x * num / den; }
  //! num/den for den > 0 where it is below big, else big: the bound "none" of the horizon plan
  //! without a saturating division (num >= 0).
  static Acc ratio_or(Acc num, Acc den, Acc big) noexcept {
    return den > 0 && num < big * den ? num / den : big;
  }
  static void clear_saturation() noexcept { q16::clear_saturation(); }
  static bool saturated() noexcept { return q16::saturated(); }
};

extern template class BasicPathShaper<PathArithQ16>;

//! Result of one Q16.16 path-shaping step: PathOutput's fields in Q16.16 (value * 65536), in
//! centimetres. All zero (flags aside) when the input was rejected or an operation saturated.
struct PathOutputQ16 {
  q16_t vx_cmps;           //!< task velocity [cm/s]
  q16_t vy_cmps;           //!< task velocity [cm/s]
  q16_t ref_x_cm;          //!< reference point [cm]
  q16_t ref_y_cm;          //!< reference point [cm]
  q16_t op_x_cm;           //!< operator's intended point [cm]
  q16_t op_y_cm;           //!< operator's intended point [cm]
  q16_t sigma_cm;          //!< arc position of the reference [cm]
  q16_t s_op_cm;           //!< arc position of the operator [cm]
  q16_t lag_cm;            //!< s_op - sigma [cm]
  q16_t lag_s;             //!< operator-motion time behind [s]
  q16_t curvature_per_cm;  //!< C at the reference [1/cm]
  q16_t speed_cmps;        //!< reference speed [cm/s]
  //! Reference tangential acceleration [cm/s^2]: a diagnostic, saturated to Q16.16 here (the
  //! state is held wider; see PathOutput::accel_mps2).
  q16_t accel_cmps2;
  q16_t gain_k;         //!< K [cm^(2/3)/s]
  std::uint32_t flags;  //!< PathFlag bits, kPathOverflow included
};

//! Checks p.validate() and that every stored value of the Q16.16 instantiation fits and every
//! divisor stays at least a few LSB: jerk_max_mps3 <= 300 (it is stored in cm/s^3),
//! curvature_min_per_m >= 0.1 (C_min^(1/3) and its cube are divisors), dt_min_s >= 2^-12 s,
//! deadband_mps >= 2^-12 cm/s... (docs/numerics.md). @return nullptr if usable, else a static
//! string naming the field.
[[nodiscard]] const char* validate_q16(const PathParams& p) noexcept;

//! The Q16.16 path shaper, one per operator input stream. Same law as PathShaper, in cm.
class PathShaperQ16 {
 public:
  //! @param p parameters in SI units (validate_q16 first; unusable ones give zero output).
  explicit PathShaperQ16(const PathParams& p) noexcept;
  //! Replaces the parameters between ticks, keeping the stroke. @return true if applied.
  bool set_params(const PathParams& p) noexcept;
  //! Drops the buffer and the hold point (deadman release, fault).
  void reset() noexcept { shaper_.reset(); }
  //! The arm's TCP acceleration capability [cm/s^2, Q16]; see PathShaper::set_arm_capability.
  void set_arm_capability(q16_t tangential_cmps2, q16_t normal_cmps2) noexcept;
  //! One tick. @param v_op_x_cmps, v_op_y_cmps the operator's intended velocity [cm/s, Q16];
  //! @param p_cmd_x_cm, p_cmd_y_cm the commanded TCP position [cm, Q16]; @param dt_s [s, Q16].
  [[nodiscard]] PathOutputQ16 step(q16_t v_op_x_cmps, q16_t v_op_y_cmps, q16_t p_cmd_x_cm,
                                   q16_t p_cmd_y_cm, q16_t dt_s) noexcept;
  [[nodiscard]] bool idle() const noexcept { return shaper_.idle(); }
  [[nodiscard]] const PathParams& params() const noexcept { return shaper_.params(); }
  //! Reference speed [cm/s] and K [cm^(2/3)/s], Q16; reference accel [cm/s^2] at 2^-16 in int64.
  [[nodiscard]] q16_t reference_speed_cmps() const noexcept {
    return shaper_.reference_speed_mps().raw();
  }
  [[nodiscard]] std::int64_t reference_accel_cmps2_raw() const noexcept {
    return shaper_.reference_accel_mps2().raw();
  }
  [[nodiscard]] q16_t gain_k() const noexcept { return shaper_.gain_k().raw(); }

 private:
  BasicPathShaper<PathArithQ16> shaper_;
  bool valid_ = false;
};

}  // namespace cr10::control
