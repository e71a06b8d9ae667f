#pragma once
// TrackingJoystick: a closed-loop simulated operator. It watches the robot's TCP (through a
// TcpObserver, with a perception delay), compares it with a target shape shown to it, and moves
// a simulated stick to trace the shape at its own pace (a speed persona), through a
// neuromuscular filter, with remnant noise and tremor. docs/operator-model.md gives the model,
// every parameter's source and the measured behaviour.
//
// Joystick spec (app::make_joystick): operator:SHAPE[,key=value...], SHAPE one of ellipse,
// figure-eight (infinity), sinusoid, tracing:FILE (a data/human-tracing file used as the shape)
// or noise (the noise-only control: no target); keys: tracking_spec_help().
#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hal/joystick.hpp"
#include "hal_host/target_path.hpp"
#include "hal_host/tcp_observer.hpp"
#include "hal_host/xoshiro256.hpp"

namespace cr10::hal {

//! The shape shown to the operator.
enum class TargetShape : std::uint8_t {
  kEllipse,      //!< (a cos u, b sin u), counter-clockwise from (a, 0); laps repeat it
  kFigureEight,  //!< (a sin u, b sin 2u); laps repeat it
  kSinusoid,     //!< (a u / 2 pi, b sin u): one wave of length a per lap, along +x
  kTracing,      //!< a recorded human tracing ("t_ms x y" pixels), scaled to 2 a wide, one pass
  kNoise,        //!< no target: the operator's noise alone (the control of the noise trap)
};

//! How the operator's own speed along the target depends on where it is.
enum class SpeedPersona : std::uint8_t {
  kConstant,  //!< constant speed along the target (beta 0)
  kMinJerk,   //!< minimum jerk along the (closed or periodic) target for the lap time
  kPowerLaw,  //!< v = K C^beta along the target (the persona's own exponent)
};

//! Parameters of a tracking operator; defaults and their sources: docs/operator-model.md and
//! reference operator-and-retiming.md section 2. Lengths [m], times [s], stick units [-1, 1].
struct TrackingParams {
  TargetShape shape = TargetShape::kEllipse;
  std::string tracing_file;  //!< kTracing: the tracing file
  double size_x_m = 0.13;    //!< semi-axis / amplitude a along x [m] (0.13: the 26 cm ellipse)
  double size_y_m = 0.065;   //!< semi-axis / amplitude b along y [m]
  int laps = 3;              //!< laps of a closed shape (waves of a sinusoid); tracing: 1
  double tracing_smooth_m = 0.002;  //!< kTracing: Gaussian smoothing along the arc [m]
  // Speed persona.
  SpeedPersona persona = SpeedPersona::kConstant;
  double persona_beta = -1.0 / 3.0;  //!< kPowerLaw exponent, [-0.6, 0]
  double mean_speed_mps = 0.12;      //!< the persona's lap-average speed [m/s] (0.6 stick)
  double curvature_floor_1pm = 2.0;  //!< kPowerLaw: C below this counts as this [1/m]
  double speed_cap_ratio = 2.5;      //!< persona speed <= ratio * mean speed
  // Session.
  double start_delay_s = 0.5;  //!< deadman held, stick centred, before the motion [s]
  double ramp_s = 0.5;         //!< speed ramp at the start (time) and end (distance) [s]
  double end_margin_s = 1.5;   //!< session time beyond the nominal laps [s]
  double duration_s = 12.0;    //!< kNoise: length of the noise motion [s]
  // Perception and control (crossover and preview models).
  double perception_delay_s = 0.2;   //!< visual delay of the TCP position [s] (tau_e, tau_v)
  double preview_s = 0.6;            //!< look-ahead time along the target [s] (tau_f)
  double preview_lowpass_s = 0.2;    //!< far-point low-pass of the feed-forward [s] (T_lf)
  double feedback_gain_per_s = 2.5;  //!< error gain K_e [1/s] = crossover frequency [rad/s]
  double wait_s = 0.5;          //!< the intention waits when it leads the TCP by more than this [s]
  double stick_gain_mps = 0.2;  //!< the operator's model of the stick gain K_v [m/s]
  double intermittent_s = 0.0;  //!< > 0: command held this long between corrections [s]
  // Neuromuscular system and noise.
  double nms_omega_radps = 10.5;        //!< H_nms natural frequency [rad/s]
  double nms_zeta = 0.35;               //!< H_nms damping ratio [-]
  double remnant_rms = 0.005;           //!< RMS of the remnant per axis [stick units]
  double remnant_tau_s = 0.23;          //!< remnant coloring filter 1/(tau s + 1) [s]
  double tremor_rms = 0.01;             //!< RMS tremor per axis [stick units]
  double tremor_low_hz = 8.0;           //!< tremor band [Hz]
  double tremor_high_hz = 12.0;         //!< tremor band [Hz]
  double noise_rms = 0.4;               //!< kNoise: RMS of the colored noise per axis [stick units]
  double noise_home_gain_per_s = 0.5;   //!< kNoise: weak pull back to the start [1/s]
  double quantization = 1.0 / 32767.0;  //!< axis resolution [stick units]; 0 = continuous
};

//! Checks ranges and finiteness; fills `error` with the field name and value on failure.
[[nodiscard]] bool validate(const TrackingParams& params, std::string& error);
//! Parses the text after "operator:" (SHAPE[,key=value...]) into `out` (starting from its
//! values). False with a message naming the item on error. Allocates.
[[nodiscard]] bool parse_tracking_spec(std::string_view spec, TrackingParams& out,
                                       std::string& error);
//! The keys accepted after operator:SHAPE, one per line, for --help texts.
[[nodiscard]] const char* tracking_spec_help() noexcept;
//! "constant", "min-jerk" or "power:<beta>".
[[nodiscard]] std::string persona_name(const TrackingParams& params);

//! A Joystick whose samples close the loop on the simulated robot.
//!
//! Per read(): the observed TCP enters a fixed-capacity history; the TCP as it was
//! perception_delay_s ago is projected on the target (search window around the previous
//! projection, so laps and crossings are followed in order); the feed-forward is the persona's
//! speed along the target's tangent preview_s ahead, low-passed over preview_lowpass_s; the
//! feedback is feedback_gain_per_s times the perceived distance to the target; their sum over
//! stick_gain_mps is the intended stick command (optionally held intermittent_s), which passes
//! H_nms; remnant (colored Gaussian) and tremor (8 sinusoids per axis in the band) are added;
//! each axis is saturated to [-1, 1] and quantized. The deadman is held from the first read to
//! end_s(), then released; the stick is centred before start_delay_s and after the last lap.
//! Deterministic: a pure function of (params, seed, the observed TCP per read); randomness from
//! Xoshiro256. Real-time safety: read() neither allocates nor throws nor reads a clock; the
//! constructor and init() allocate (target, persona table, tracing file).
class TrackingJoystick final : public Joystick {
 public:
  //! Stores the parameters, draws the tremor from `seed`. `observer` must outlive this object.
  TrackingJoystick(const TrackingParams& params, std::uint64_t seed, const TcpObserver& observer);

  //! Validates, builds the target (loads the tracing) anchored at the TCP observed now, and the
  //! persona's speed table. False with a message on failure.
  [[nodiscard]] bool init(std::string& error) override;
  //! The sample for now_ns [ns]; the first call fixes t = 0. kNoData before init(),
  //! kDisconnected after shutdown().
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, JoystickState& out) noexcept override;
  void shutdown() noexcept override { shut_down_ = true; }
  //! "operator:<shape>".
  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }

  //! End of the session (deadman released) [s] since the first read.
  [[nodiscard]] double end_s() const noexcept { return end_s_; }
  //! The displayed target in base_link [m] (valid after init(); empty for kNoise).
  [[nodiscard]] const TargetPath& target() const noexcept { return target_; }
  //! The persona's planned speed at arc length s_m [m] along the target [m/s].
  [[nodiscard]] double persona_speed(double s_m) const noexcept;
  //! The persona's planned time for one lap [s] (after init()).
  [[nodiscard]] double lap_time_s() const noexcept { return lap_time_s_; }
  //! The perceived progress along the target after the last read [m].
  [[nodiscard]] double perceived_progress_m() const noexcept { return s_hat_m_; }
  [[nodiscard]] const TrackingParams& params() const noexcept { return params_; }

 private:
  static constexpr std::size_t kHistory = 1024;  // perception history (>= 0.5 s at 1 ms ticks)
  static constexpr int kTremorTerms = 8;

  struct Sample {
    double t_s = 0.0;
    double x_m = 0.0;
    double y_m = 0.0;
    double s_plan_m = 0.0;
  };
  struct Wave {
    double amplitude = 0.0;
    double omega_radps = 0.0;
    double phase_rad = 0.0;
  };

  bool build_target(std::string& error);
  bool build_persona(std::string& error);
  bool build_min_jerk(std::string& error);
  double plan_time_at(double s_m) const noexcept;
  double plan_progress_at(double t_s) const noexcept;
  void perceived(double t_s, double& x_m, double& y_m, double& s_plan_m) const noexcept;
  void advance_plan(double t_s, double dt_s) noexcept;
  [[nodiscard]] double plan_envelope(double t_s, double s_m) const noexcept;
  void intended_command(double t_s, double dt_s, double px, double py, double s_seen, double& ux,
                        double& uy) noexcept;

  TrackingParams params_;
  std::uint64_t seed_;
  const TcpObserver& observer_;
  std::string name_;
  TargetPath target_;
  std::vector<double> speed_table_;  // persona speed per lap node [m/s]
  std::vector<double> time_table_;   // persona plan: time at each lap node [s]
  Wave tremor_x_[kTremorTerms];
  Wave tremor_y_[kTremorTerms];
  double end_s_ = 0.0;
  double lap_time_s_ = 0.0;
  double motion_end_s_ = 0.0;
  double start_x_m_ = 0.0;
  double start_y_m_ = 0.0;

  // Per-run state (reset by init()).
  Xoshiro256 rng_;
  std::array<Sample, kHistory> history_{};
  std::size_t history_head_ = 0;  // index of the next write
  std::size_t history_size_ = 0;
  double s_hat_m_ = 0.0;
  double s_max_m_ = 0.0;   // furthest perceived progress [m]
  double done_s_ = 1e300;  // when the operator lets go of the stick [s]
  double s_plan_m_ = 0.0;  // the intention: where along the target the operator means to be [m]
  double head_x_ = 0.0;    // low-passed feed-forward heading
  double head_y_ = 0.0;
  double ff_speed_ = 0.0;  // low-passed feed-forward speed [m/s]
  double held_ux_ = 0.0;
  double held_uy_ = 0.0;
  double next_hold_s_ = 0.0;
  double last_correction_s_ = 0.0;
  double nms_x_ = 0.0;
  double nms_y_ = 0.0;
  double nms_vx_ = 0.0;
  double nms_vy_ = 0.0;
  double remnant_x_ = 0.0;
  double remnant_y_ = 0.0;
  double last_t_s_ = 0.0;
  bool initialized_ = false;
  bool shut_down_ = false;
  bool started_ = false;
  std::int64_t t0_ns_ = 0;
  std::uint64_t sequence_ = 0;
};

}  // namespace cr10::hal
