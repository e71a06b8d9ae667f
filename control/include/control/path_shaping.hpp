#pragma once
// Path-preserving shaping (mode `path`, DESIGN.md section 3b): the operator's intended path is
// buffered, and a reference point moves along it by arc length at v = K*C^(-1/3), C the curvature
// of the buffered path at the reference. The geometry is the operator's; only the timing changes.
//
// Units: SI in the motion plane (m, s, m/s). The caller passes the operator's intended velocity
// K_v*V_i [m/s] and the commanded TCP position [m]; the result is a task velocity [m/s].
//
// Real-time safety: PathShaper holds a fixed-capacity buffer (std::array, sized at compile time);
// step() is allocation-free, exception-free, lock-free, reads no clock (dt is an argument),
// rejects NaN/Inf at the boundary and keeps every state variable in the range stated beside it.
#include <array>
#include <cstddef>
#include <cstdint>

namespace cr10::control {

//! Arc-length spacing of the buffered path samples [m]. The path is resampled at this spacing,
//! so the buffer size depends on path length, not on the tick or the operator's speed.
inline constexpr double kPathSampleSpacingM = 0.0005;
//! Largest lag_max_m that validate() accepts [m].
inline constexpr double kPathLagLimitM = 0.2;
//! Largest window_m that validate() accepts [m].
inline constexpr double kPathWindowLimitM = 0.05;
//! Largest operator travel in one tick that validate() accepts, input_limit_mps*dt_max_s [m].
inline constexpr double kPathStepLimitM = 0.1;
//! Largest smoothing half-width of the buffered path [samples] (PathParams::smoothing_s is
//! clamped to it): 32 mm at the sample spacing.
inline constexpr std::size_t kPathSmoothMaxSamples = 64;
//! Buffer capacity [samples]: the largest lag, the largest window behind the reference (half
//! for the curvature at the reference, half for the samples whose estimate is still open), one
//! tick of the largest operator travel, at the sample spacing, plus 8 spare samples.
inline constexpr std::size_t kPathBufferCapacity =
    static_cast<std::size_t>((kPathLagLimitM + kPathWindowLimitM + kPathStepLimitM) /
                             kPathSampleSpacingM) +
    2 * kPathSmoothMaxSamples + 8;

//! Lowest share of a parameter's bound that an arm capability can set (set_arm_capability) [-]:
//! keeps every braking curve's divisor away from zero.
inline constexpr double kPathCapabilityFloor = 0.05;

//! Speed plan along the buffered path.
enum class PathPlan : std::uint8_t {
  //! v = K*C(sigma)^(-1/3) with K from the operator's mean speed; the lag guards act only when
  //! the lag reaches its bounds (the DESIGN 3b prototype).
  kBareLaw,
  //! Receding horizon over the buffered lag: K is held at its nominal value unless the law, run
  //! with that K over the known path ahead (up to the operator point, operator speed held), would
  //! cross a lag bound or the stopping reserve there; then K moves just enough, early.
  kHorizon,
};

//! Name of a plan: "bare", "horizon". Never null.
[[nodiscard]] const char* to_string(PathPlan plan) noexcept;

//! Bits of PathOutput::flags: which bound or guard acted on this tick.
enum PathFlag : std::uint32_t {
  kPathLagMetres = 1u << 0,          //!< lag_max_m guard raised the speed (the law yielded)
  kPathLagSeconds = 1u << 1,         //!< lag_max_s guard raised the speed (the law yielded)
  kPathNotAhead = 1u << 2,           //!< stop-before-the-operator guard capped the speed
  kPathSpeedLimited = 1u << 3,       //!< speed_max or the normal-acceleration look-ahead capped v
  kPathAccelLimited = 1u << 4,       //!< tangential acceleration limited at accel_max_mps2
  kPathJerkLimited = 1u << 5,        //!< tangential jerk limited at jerk_max_mps3
  kPathInputRejected = 1u << 6,      //!< NaN/Inf/out-of-range input: zero output, buffer dropped
  kPathBufferFull = 1u << 7,         //!< buffer full: reference pushed forward (never expected)
  kPathFinishing = 1u << 8,          //!< stick centred: the reference finishes the buffered path
  kPathIdle = 1u << 9,               //!< no stroke buffered; output holds the last end point
  kPathDtClamped = 1u << 10,         //!< dt outside [dt_min_s, dt_max_s], clamped
  kPathCurvatureClamped = 1u << 11,  //!< C at the reference clamped to [curvature_min, _max]
  kPathPlanYielded = 1u << 12,       //!< horizon plan moved K off its nominal value
  kPathPositionClamped = 1u << 13,   //!< a hard lag clamp moved sigma (accel/jerk not honoured)
  kPathStrokeStart = 1u << 14,       //!< a new stroke began on this tick (buffer at p_cmd)
  kPathFeedbackLimited = 1u << 15,   //!< position feedback capped at feedback_max_mps
  //! Q16.16 only: an internal operation saturated; zero output, buffer dropped (never inside the
  //! declared input range of parameters that validate_q16 accepts).
  kPathOverflow = 1u << 16,
};

//! Parameters of the path shaper. Defaults are the product defaults; validate() checks the ranges
//! of the configuration's `path` table (docs/configuration.md), closed intervals.
//!
//! Lag defaults: 75 mm and 0.47 s (75 mm at the study's 0.16 m/s), chosen from the two studies'
//! lag sweeps in docs/evaluation.md ("Mode path: lag against beta"), with the path smoothed and
//! the reference planning within the arm's capability: the scripted operators' mean beta gains
//! little beyond (-0.239 at 75 mm, -0.253 at 100, -0.258 from 125 on; Ellipse 1 -0.316 from 75
//! on), while the closed-loop operator, who watches the arm, pays for every millimetre (runs
//! short of their target: 11 of 90 at 75 mm, 32 at 100); the path is kept on all ten patterns
//! and the completion time within lag_max_s + 0.1 s of direct's.
struct PathParams {
  //! Speed plan along the path. kBareLaw: measured closer to -1/3 than kHorizon at 50 mm/0.3 s
  //! on the ellipse, eight and sine (they tie from 75 mm), and simpler.
  PathPlan plan = PathPlan::kBareLaw;
  //! Reference never more than this arc length behind the operator point [m], [1e-4, 0.2].
  double lag_max_m = 0.075;
  //! ... nor more than this operator-motion time behind [s], [1e-3, 2]: the reference is at most
  //! where the operator was lag_max_s of stick motion ago. A centred stick stops that clock, so
  //! finishing the buffer after a stop is bounded by lag_max_m and the braking, not by this.
  double lag_max_s = 0.47;
  //! Arc-length window of the curvature estimate [m], [4 * sample spacing, 0.05]: the turning angle
  //! between the chords over window/2 behind and ahead of a sample, divided by window/2 (exact on
  //! a circle). Smaller than the tightest study radius (7 mm, sine peaks) times 1.5.
  double window_m = 0.01;
  //! Tremor smoothing of the buffered path [s], [0, 0.2]; 0: off. The reference follows the
  //! operator's path smoothed along the arc by a zero-phase triangular kernel that spans
  //! smoothing_s of the operator's own motion time on either side (a fractional number of
  //! samples, so it changes continuously along the path; at most kPathSmoothMaxSamples and half
  //! the lag bound less window_m/2), narrowed at sharp turns and cusps. Its response to a wiggle
  //! of frequency f in the operator's time is about sinc^2(pi*f*smoothing_s): at 0.08 s the
  //! 8-12 Hz physiological tremor falls to 20 % (8 Hz) ... 0.2 % (12 Hz), the study's shapes
  //! (curvature cycles of 0.2-1 Hz) pass within 2 %. The cost is the open end of the path: the
  //! last smoothing_s of the operator's travel (plus window_m/2) is not final while the stick
  //! moves, and the reference stays behind it. 0.08 s: docs/evaluation.md ("Mode path").
  double smoothing_s = 0.08;
  double speed_max_mps = 0.3;   //!< tangential speed cap of the reference [m/s], [1e-3, 2]
  double accel_max_mps2 = 3.0;  //!< tangential acceleration bound [m/s^2], [1e-3, 50]
  double jerk_max_mps3 = 60.0;  //!< tangential jerk bound [m/s^3], [1e-3, 5000]
  //! Normal (centripetal) acceleration bound, v^2*C, with look-ahead braking [m/s^2], [1e-3, 100].
  //! Only cusps and corners reach it; the study shapes need at most 1.5 m/s^2 under the law.
  double accel_normal_max_mps2 = 5.0;
  //! Fraction of accel_max_mps2 the guards plan to brake with [-], [0.2, 0.9]: the rest is
  //! headroom for the speed tracker.
  double brake_fraction = 0.6;
  //! Time constant of the speed tracker (feed-forward plus first order, then accel and jerk
  //! limits) [s], [0.004, 0.2].
  double tau_v_s = 0.02;
  double k_pos_per_s = 10.0;       //!< position feedback gain to the reference [1/s], [0, 50]
  double feedback_max_mps = 0.05;  //!< cap of the feedback term [m/s], [1e-4, 1]
  //! Forgetting time constant of K, in operator-motion time [s], [0.1, 20]. K = sum(C^(1/3)*ds)
  //! / sum(dt) over the operator's recent path, so the law takes the operator's time over it.
  //! Also the time constant of the speed level s_bar that weighs the prior.
  double tau_k_s = 2.0;
  //! Prior of K at a stroke start, as the curvature C_ref with K = s_bar*C_ref^(1/3) [1/m],
  //! [1e-6, 1e6] and [curvature_min, curvature_max]. 8.39 1/m: the arc mean of C^(1/3), cubed, of
  //! the study's Ellipse 1 (0.13 x 0.065 m).
  double curvature_ref_per_m = 8.39;
  //! Path the prior is worth at a stroke start [m], [1e-4, 10], forgotten with tau_k_s.
  double ref_prior_m = 0.1;
  //! Clamp of C [1/m], min in [1e-6, 1e5], max in [1e-5, 1e6], min < max. min bounds the law's
  //! speed on straight parts.
  double curvature_min_per_m = 1.0;
  double curvature_max_per_m = 1000.0;
  //! |v_op| below this is a centred stick [m/s], [1e-6, 0.1]: 0.02 stick units at K_v = 0.2 m/s.
  double deadband_mps = 0.004;
  //! |v_op| per axis beyond this is rejected [m/s], [1e-3, 2], > deadband_mps.
  double input_limit_mps = 1.0;
  //! |p_cmd| per axis beyond this is rejected [m], [1e-3, 100].
  double position_limit_m = 5.0;
  //! Nominal tick [s], [dt_min_s, dt_max_s]; validate() checks k_pos*dt and the buffer with it.
  double period_s = 0.008;
  //! dt guard [s], dt_min_s in [1e-6, 0.05], dt_max_s in [1e-3, 0.1], dt_min_s < dt_max_s; dt
  //! outside is clamped (kPathDtClamped).
  double dt_min_s = 0.0005;
  double dt_max_s = 0.05;

  //! Checks every field, and that the buffer (kPathBufferCapacity) holds lag_max_m plus a window
  //! plus one tick of travel at input_limit_mps*dt_max_s plus the widest smoothing span.
  //! @return nullptr if valid, else a static string naming the field.
  [[nodiscard]] const char* validate() const noexcept;
};

//! The path shaper's arithmetic in double, SI units: the product's shaper (PathShaper). The
//! Q16.16 one is PathArithQ16 (control/path_shaping_q16.hpp). An arithmetic names the stored
//! type Num, the intermediate type Acc, its length unit, the rebase points of arc and time, and
//! the functions the law needs.
struct PathArithDouble {
  using Num = double;
  using Acc = double;
  static constexpr double kLengthPerMetre = 1.0;  //!< length unit: the metre
  static constexpr double kArcRebase = 1000.0;    //!< [length unit]
  static constexpr double kTimeRebase = 1.0e5;    //!< [s]
  static constexpr double lit(double x) noexcept { return x; }
  static Num from_double(double x) noexcept { return x; }
  static bool finite(Num x) noexcept;
  static Acc abs(Acc x) noexcept;
  static Acc sqrt(Acc x) noexcept;
  static Acc cbrt(Acc x) noexcept;
  static Acc hypot(Acc x, Acc y) noexcept;
  //! Turning angle in [0, pi] from chord u to chord w: atan2(|u x w|, u . w).
  static Acc turn(Acc ux, Acc uy, Acc wx, Acc wy) noexcept;
  static std::int64_t floor_int(Acc x) noexcept;  //!< floor
  static std::int64_t round_int(Acc x) noexcept;  //!< halves away from zero
  static Acc highest() noexcept;                  //!< +infinity
  //! x * num / den, den > 0: x * (num / den) here (the law as tuned).
  static Acc scale(Acc x, Acc num, Acc den) noexcept { return x * (num / den); }
  //! num/den for den > 0, else big (the horizon plan's "no bound").
  static Acc ratio_or(Acc num, Acc den, Acc big) noexcept { return den > 0.0 ? num / den : big; }
  static void clear_saturation() noexcept {}
  static bool saturated() noexcept { return false; }
};

//! Result of one path-shaping step, in the arithmetic's number type and length unit (double:
//! metres; the Q16 shaper converts to its own output, PathOutputQ16). All zero (flags aside)
//! when the input was rejected.
template <class A>
struct BasicPathOutput {
  using Num = typename A::Num;

  Num vx_mps;   //!< task velocity: secant feed-forward + k_pos*(p_ref - p_cmd) [m/s]
  Num vy_mps;   //!< |v| <= speed_max_mps + feedback_max_mps
  Num ref_x_m;  //!< reference point on the buffered path after this tick [m]
  Num ref_y_m;
  Num op_x_m;  //!< operator's intended point, end of the buffer [m]
  Num op_y_m;
  Num sigma_m;          //!< arc position of the reference along the stroke [m], [0, 1000]
  Num s_op_m;           //!< arc position of the operator along the stroke [m], >= sigma_m
  Num lag_m;            //!< s_op - sigma [m], [0, lag_max_m]
  Num lag_s;            //!< operator-motion time since the operator was at sigma [s]
  Num curvature_per_m;  //!< C of the buffered path at the reference, clamped [1/m]; 0 idle
  Num speed_mps;        //!< reference speed along the path [m/s], [0, speed_max_mps]
  //! Reference tangential acceleration [m/s^2], |.| <= accel_max except on a hard clamp of
  //! sigma and the tick after (then up to speed_max/dt): an intermediate, A::Acc.
  typename A::Acc accel_mps2;
  Num gain_k;           //!< K in use, v = K*C^(-1/3) [m^(2/3)/s]; 0 idle
  std::uint32_t flags;  //!< PathFlag bits
};

using PathOutput = BasicPathOutput<PathArithDouble>;

//! Path-preserving shaper, one per operator input stream. Fixed capacity, no allocation after
//! construction, noexcept, no clock.
//!
//! Per tick: a stroke starts when |v_op| leaves the deadband while idle; the buffer then starts at
//! p_cmd. While moving, p_op += v_op*dt and the polyline is resampled every kPathSampleSpacingM of
//! arc, each sample stamped with the operator-motion time. The reference's path is that polyline
//! smoothed along the arc (smoothing_s: a zero-phase triangular kernel that removes the
//! operator's 8-12 Hz tremor, narrowed at sharp turns and cusps and towards both ends of the
//! stroke, which stay exact). C at each sample is the chord turning angle of the smoothed path
//! over +-window/2 (fewer samples near the ends). The reference speed target is
//! K*C(sigma)^(-1/3), K = sum(C^(1/3) ds)/sum(dt) over the operator's recent path (so the law's
//! time over a path is the operator's: completion time kept, and an operator who follows the law
//! already is reproduced), adjusted by the plan; then the guards, each a
//! braking curve v = sqrt(c^2 + 2*a_b*d) - c (a_b = brake_fraction*accel_max, c = a_b*(tau_v +
//! a_b/jerk)): not ahead of the operator if it stopped now, not behind the lag_max_m wall, not
//! behind the lag_max_s wall (known lag_max_s ahead from the buffer), speed_max, and
//! sqrt(a_n/C) braked back along the path. The tracker follows the target at tau_v, with the
//! target's rate along the path as feed-forward (no lag), within the accel and jerk bounds; hard
//! clamps keep sigma inside [walls, s_op] whatever happens (flag). With the stick centred the
//! operator point and its clock stop; the reference brakes into the end of the buffer, and the
//! shaper goes idle, holding the end point by the feedback term.
//!
//! One law in two arithmetics: BasicPathShaper<PathArithDouble> is PathShaper (double, metres);
//! BasicPathShaper<PathArithQ16> is the Q16.16 instantiation behind PathShaperQ16
//! (control/path_shaping_q16.hpp, centimetres). Stored values are A::Num, intermediates A::Acc.
template <class A>
class BasicPathShaper {
 public:
  using Num = typename A::Num;
  using Acc = typename A::Acc;
  using Output = BasicPathOutput<A>;

  //! @param p valid parameters (check with validate() first; invalid ones give zero output).
  explicit BasicPathShaper(const PathParams& p) noexcept;

  //! Replaces the parameters, keeping the stroke; call between ticks. Invalid p are ignored.
  //! @return true if p was valid and applied.
  bool set_params(const PathParams& p) noexcept;

  //! Drops the buffer and the hold point (deadman release, fault): the next step outputs zero
  //! until a stroke starts.
  void reset() noexcept;

  //! The TCP acceleration the arm can deliver now [m/s^2] along the path (tangential) and across
  //! it (normal), for the next step(): the reference's tangential acceleration and its braking
  //! curves then use min(accel_max_mps2, tangential), the normal-acceleration look-ahead
  //! min(accel_normal_max_mps2, normal), so the joint limits need not act and bend the path
  //! (with the CR10's 2 rad/s^2 the joints give about 0.6-1.4 m/s^2 at the TCP, against
  //! accel_max_mps2's 3). Non-finite or <= 0: unknown, the parameter alone. Kept within
  //! [kPathCapabilityFloor * parameter, parameter]. Until called: the parameters. The jerk stays
  //! jerk_max_mps3: planning with the joints' jerk at the TCP was measured to cost beta (Ellipse 1
  //! -0.29 -> -0.24) without keeping the path better. In the arithmetic's length unit.
  void set_arm_capability(Num tangential_mps2, Num normal_mps2) noexcept;

  //! One tick. @param v_op_x_mps, v_op_y_mps the operator's intended velocity K_v*V_i [m/s];
  //! @param p_cmd_x_m, p_cmd_y_m the commanded TCP position now [m]; @param dt_s time since the
  //! previous tick [s], clamped to [dt_min_s, dt_max_s]. @return the task velocity and the state;
  //! finite and bounded for any input. Lengths in the arithmetic's unit.
  [[nodiscard]] Output step(Num v_op_x_mps, Num v_op_y_mps, Num p_cmd_x_m, Num p_cmd_y_m,
                            Num dt_s) noexcept;

  //! True when no stroke is buffered (reference caught up and the stick centred, or after reset).
  [[nodiscard]] bool idle() const noexcept { return idle_; }

  //! Current parameters.
  [[nodiscard]] const PathParams& params() const noexcept { return params_; }

  //! Tangential and normal acceleration bounds in use (the parameters, or the arm's capability
  //! where lower) [m/s^2].
  [[nodiscard]] Num accel_bound_mps2() const noexcept { return accel_eff_mps2_; }
  [[nodiscard]] Num accel_normal_bound_mps2() const noexcept { return accel_normal_eff_mps2_; }

  //! Read-only state for range checks (docs/numerics.md): reference speed along the path
  //! [m/s], its tangential acceleration [m/s^2], and K of the last moving tick [m^(2/3)/s].
  [[nodiscard]] Num reference_speed_mps() const noexcept { return v_mps_; }
  [[nodiscard]] Acc reference_accel_mps2() const noexcept { return a_mps2_; }
  [[nodiscard]] Num gain_k() const noexcept { return gain_k_; }

 private:
  struct Sample {
    Num x_m;  //!< position [m], |.| <= position_limit_m + lag
    Num y_m;
    Num s_m;   //!< arc position [m], [0, kArcRebase + lag]
    Num t_s;   //!< operator-motion time at this point [s], [0, kTimeRebase]
    Num c13;   //!< C^(1/3) of the clamped curvature [m^(-1/3)], or -1 if unknown
    Num xs_m;  //!< smoothed position [m] (the reference's path), |.| as x_m
    Num ys_m;
    bool final;         //!< c13 computed with the full window
    bool smooth_final;  //!< xs, ys final: no later sample changes them
  };
  //! The parameters in the arithmetic (cache_params), lengths in its unit.
  struct Cached {
    Num h;                                           //!< sample spacing
    Num lag_max, lag_max_s, lag_plan_m, lag_plan_s;  //!< bounds; *_plan: kPlanMargin of them
    Num speed_max, accel_max, jerk_max, accel_n_max, brake_fraction, tau_v, k_pos, feedback_max;
    Num accel_floor, accel_n_floor;  //!< kPathCapabilityFloor times the accel bounds
    Num tau_k, prior, c_min, c_max, deadband, input_limit, position_limit, dt_min, dt_max;
    Num k_max;  //!< speed_max * c13_hi: the clamp of K
    Num k_big;  //!< a K past every speed cap (horizon plan bounds)
    Num finish_distance, finish_speed;
    Num smooth_s;  //!< smoothing_s
  };

  Output step_impl(Num v_op_x, Num v_op_y, Num p_cmd_x, Num p_cmd_y, Num dt_in) noexcept;
  void cache_params() noexcept;
  void cache_braking() noexcept;
  void start_stroke(Num x_m, Num y_m) noexcept;
  void push_operator(Num x_m, Num y_m, Acc ds_m, Acc t0_s, Acc t1_s) noexcept;
  void push_sample(Num x_m, Num y_m, Num s_m, Num t_s) noexcept;
  void update_curvatures() noexcept;
  void smooth_open() noexcept;
  //! Index of the oldest sample whose flag (smooth_final or final) is not set, count_ if none.
  [[nodiscard]] std::size_t oldest_open(bool Sample::*final_flag) const noexcept;
  void rebase() noexcept;
  [[nodiscard]] const Sample& at(std::size_t i) const noexcept;  // i: 0 = oldest
  [[nodiscard]] Sample& at(std::size_t i) noexcept;
  [[nodiscard]] Acc sample_c13(std::size_t i, Acc neutral) const noexcept;
  [[nodiscard]] Acc c13_at(Acc s_m, Acc neutral) const noexcept;
  void point_at(Acc s_m, Acc& x_m, Acc& y_m) const noexcept;
  [[nodiscard]] Acc op_time_at(Acc s_m) const noexcept;
  [[nodiscard]] bool time_wall(Acc age_s, Acc& s_wall_m, Acc& v_wall_mps) const noexcept;
  [[nodiscard]] Acc braking_speed(Acc d_m) const noexcept;
  [[nodiscard]] Acc braking_slope(Acc d_m) const noexcept;

  PathParams params_;
  bool params_valid_ = false;
  Cached c_{};
  std::array<Sample, kPathBufferCapacity> buf_{};
  std::size_t first_ = 0;                 //!< ring index of the oldest sample, [0, capacity)
  std::size_t count_ = 0;                 //!< samples held, [0, capacity]
  std::size_t half_window_samples_ = 10;  //!< window_m/2 in samples, [2, 50]
  //! Largest smoothing half-width: half the lag bound less half the curvature window, at most
  //! kPathSmoothMaxSamples [samples].
  std::size_t smooth_cap_samples_ = 0;
  Num a_brake_mps2_{};  //!< a_b = brake_fraction*accel bound [m/s^2]
  Num brake_c_mps_{};   //!< c of the braking curve [m/s], [0, 1e3]
  //! Bounds of this tick: min(parameter, arm capability), >= kPathCapabilityFloor * parameter.
  Num accel_eff_mps2_{};         //!< tangential acceleration [m/s^2]
  Num accel_normal_eff_mps2_{};  //!< normal acceleration [m/s^2]

  bool idle_ = true;
  bool has_hold_ = false;   //!< hold point valid (false after reset)
  bool finishing_ = false;  //!< stick centred during a stroke
  Num hold_x_m_{};          //!< end point of the last stroke [m]
  Num hold_y_m_{};
  Num op_x_m_{};  //!< operator point (head) [m]
  Num op_y_m_{};
  Num s_op_m_{};    //!< operator arc [m], [0, kArcRebase + step]
  Num t_op_s_{};    //!< operator-motion time [s], [0, kTimeRebase + dt]
  Num v_op_mps_{};  //!< |v_op| of the last tick [m/s], [0, input_limit*sqrt 2]
  Num sigma_m_{};   //!< reference arc [m], [s_op - lag_max_m, s_op]
  Num v_mps_{};     //!< reference speed [m/s], [0, speed_max]
  //! Reference accel [m/s^2], [-accel_max, accel_max], but up to speed_max/dt on a hard clamp of
  //! sigma and the tick after (kPathPositionClamped): held in Acc, as that exceeds Q16.16 in cm.
  Acc a_mps2_{};
  Num gain_k_{};           //!< K of the last moving tick [m^(2/3)/s] (diagnostic)
  Num speed_level_mps_{};  //!< s_bar [m/s], [0, input_limit*sqrt 2]
  Num k_num_{};            //!< forgotten sum of C^(1/3)*ds [m^(2/3)], [0, c13_hi*speed*tau_k]
  Num k_den_s_{};          //!< forgotten sum of operator dt [s], [0, tau_k_s + 2*dt_max]
  Num k_num1_{};           //!< first section of k_num_ [m^(2/3)], same range
  Num k_den1_s_{};         //!< first section of k_den_s_ [s], same range
  Num k_prior_m_{};        //!< remaining weight of the prior [m], [0, ref_prior_m]
  Num c13_ref_{};          //!< curvature_ref^(1/3) [m^(-1/3)]
  Num c13_lo_{};           //!< curvature_min^(1/3)
  Num c13_hi_{};           //!< curvature_max^(1/3)
};

extern template class BasicPathShaper<PathArithDouble>;

//! The product's path shaper: double, SI units.
using PathShaper = BasicPathShaper<PathArithDouble>;

}  // namespace cr10::control
