#pragma once
// The shaper of shaping.hpp in Q16.16 fixed point (libfixmath's fix16_t), for an MCU without an
// FPU: the same law and guards as Shaper<double> in the modes direct, paper and humanized (path
// passes V through, as Shaper does). Saturating arithmetic only; never a wrap-around.
//
// Scaling (docs/numerics.md, control/signal_ranges.hpp): every state fits Q16.16 (|x| < 32768)
// over the whole declared input range (|v| <= input_limit per axis, dt in [dt_min_s, dt_max_s]);
// products that do not fit (|V|^2, the cross product, the adaptive C_ref sums) are held in int64
// at 2^-32. validate_q16() refuses parameters whose derived bounds would not fit. An input outside
// the declared range (|v| > input_limit, the libfixmath overflow marker fix16_overflow) gives a
// zero command and kShapeInputRejected; a dt outside is clamped (kShapeDtClamped). Should an
// internal operation ever saturate, kShapeOverflow is raised and the output is zero.
//
// Real-time safety: step() is allocation-free, exception-free, lock-free, no floating point, and
// reads no clock. Parameters are converted from ShapingParams<double> at configuration.
#include <cstdint>

#include "control/q16.hpp"
#include "control/shaping.hpp"

namespace cr10::control {

//! Set in ShapingOutputQ16::flags when an internal operation saturated (never inside the
//! declared input range; the output is then zero and the state reset).
inline constexpr std::uint32_t kShapeOverflow = 1u << 8;

//! Result of one Q16.16 shaping step; fields as ShapingOutput, in Q16.16.
struct ShapingOutputQ16 {
  q16_t vx;             //!< shaped command [units/s]
  q16_t vy;             //!< shaped command [units/s]
  q16_t curvature;      //!< curvature used, clamped [1/unit]; 0 if none
  q16_t gain;           //!< |V_out|/|V| [-]; 0 when the output is zero
  std::uint32_t flags;  //!< ShapingFlag bits, plus kShapeOverflow
};

//! Checks p.validate() and that the derived bounds fit Q16.16 with the int64 intermediates
//! (finite differences 2*input_limit/dt_min_s, filter seeds, C_max*|V|max, the paper ratio).
//! @return nullptr if usable, else a static string naming the field.
[[nodiscard]] const char* validate_q16(const ShapingParams<double>& p) noexcept;

//! Q16.16 shaper, one per operator input stream. Same law as Shaper<T> (see shaping.hpp).
class ShaperQ16 {
 public:
  //! @param p parameters (validate_q16 first; unusable ones give zero output).
  explicit ShaperQ16(const ShapingParams<double>& p) noexcept;
  //! Replaces the parameters between ticks, keeping the state. @return true if applied.
  bool set_params(const ShapingParams<double>& p) noexcept;
  //! Forgets the history.
  void reset() noexcept;
  //! One sample. @param vx, vy operator velocity [units/s, Q16]; @param dt time since the
  //! previous sample [s, Q16]. @return the shaped command, |V_out| <= speed_max.
  [[nodiscard]] ShapingOutputQ16 step(q16_t vx, q16_t vy, q16_t dt) noexcept;
  //! C_ref in use [1/unit, Q16].
  [[nodiscard]] q16_t curvature_ref() const noexcept;
  [[nodiscard]] const ShapingParams<double>& params() const noexcept { return params_; }

 private:
  void cache_params() noexcept;
  void reset_state() noexcept;

  ShapingParams<double> params_;
  bool valid_ = false;
  // Parameters in Q16 (cached by cache_params).
  q16_t alpha_ = 0, tau_a_ = 0, deadband_ = 0, c_min_ = 0, c_max_ = 0, c_ref_ = 0;
  q16_t tau_ref_ = 0, g_min_ = 0, g_max_ = 0, g_rate_ = 0, g_accel_ = 0, v_max_ = 0, tau_k_ = 0;
  q16_t dt_min_ = 0, dt_max_ = 0, v_limit_ = 0;
  q16_t rsqrt_cfg_ = 0, rsqrt_lo_ = 0, rsqrt_hi_ = 0;  //!< C_ref, C_max, C_min ^(-1/2)
  q16_t sqrt_ref_ = 0;                                 //!< C_ref^(1/2)
  std::int64_t db2_q32_ = 0;                           //!< deadband^2 at 2^-32
  std::int64_t prior_q32_ = 0;                         //!< ref_prior_path_units at 2^-32
  // State (ranges: control/signal_ranges.hpp).
  bool has_prev_ = false;
  bool seeded_ = false;
  q16_t prev_vx_ = 0, prev_vy_ = 0;
  q16_t acc_x_ = 0, acc_y_ = 0;
  q16_t f1_x_ = 0, f1_y_ = 0, f2_x_ = 0, f2_y_ = 0;
  std::int64_t ref_num_ = 0, ref_den_ = 0, ref_prior_ = 0;  //!< 2^-32
  std::int64_t ref_eff_num_ = 0, ref_eff_den_ = 0;          //!< 2^-32
  q16_t gain_rate_ = 0;
  q16_t speed_level_ = 0;
  q16_t gain_ = q16::kOne;
};

}  // namespace cr10::control
