#pragma once
// ScriptedJoystick: an operator tracing an analytic shape with a simulated gamepad.
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "hal/joystick.hpp"

namespace cr10::hal {

//! The shape the simulated operator traces (the path of the integrated stick command).
enum class Pattern : std::uint8_t {
  kEllipse,      //!< (a cos s, b sin s): closed, one lap per period
  kFigureEight,  //!< (a sin s, b sin 2s): closed lemniscate, one lap per period
  kSinusoid,     //!< (a s / 2pi, b sin s): advances a along x per period
  kLine,         //!< (a, b) * sin s: a straight stroke back and forth, smooth reversals
  kStopAndGo,    //!< the ellipse in segments, each a minimum-jerk move followed by a rest
};

//! How the operator's progress along the shape varies with time.
enum class SpeedProfile : std::uint8_t {
  kConstant,  //!< constant tangential speed (arc length uniform in time), like a joystick user
  kHarmonic,  //!< uniform phase s: for the ellipse the human-like beta = -1/3 profile
};

//! Parameters of a scripted session. Times in s from the first read(); the shape sizes are in
//! arbitrary path units (only their ratio matters: the stick command is scaled to
//! peak_deflection).
struct PatternParams {
  Pattern pattern = Pattern::kEllipse;
  SpeedProfile speed_profile = SpeedProfile::kConstant;
  double size_x = 1.0;           //!< semi-axis / amplitude a along x [path units], > 0
  double size_y = 0.5;           //!< semi-axis / amplitude b along y [path units], >= 0
  double period_s = 4.0;         //!< time of one lap (one wave, one stroke, one segment) [s]
  double duration_s = 16.0;      //!< length of the motion after start_delay_s [s]
  double start_delay_s = 0.5;    //!< deadman held, stick centred, before the motion [s]
  double ramp_s = 0.3;           //!< smooth speed ramp at start and end of the motion [s]
  double peak_deflection = 0.8;  //!< stick magnitude at the nominal peak speed, (0, 1]
  double stop_fraction = 0.3;    //!< kStopAndGo: share of each segment spent at rest, [0, 0.9]
  int segments_per_lap = 2;      //!< kStopAndGo: moves per lap of the ellipse, >= 1
  // Operator model (all zero: an ideal operator).
  double speed_variation = 0.0;     //!< relative amplitude of the slow rate modulation, [0, 0.9]
  double speed_variation_hz = 0.3;  //!< centre frequency of that modulation [Hz], > 0
  double tremor_rms = 0.0;          //!< RMS tremor per axis [stick units], [0, 0.2]
  double tremor_low_hz = 8.0;       //!< tremor band lower edge [Hz]
  double tremor_high_hz = 12.0;     //!< tremor band upper edge [Hz]
  double quantization = 1.0 / 32767.0;  //!< axis resolution [stick units]; 0 = continuous
  double deadzone = 0.0;                //!< radial deadzone, output rescaled outside it, [0, 0.5]
  // Scripted events for tests; negative = never. Times in s from the first read().
  double disconnect_at_s = -1.0;       //!< from then on: kDisconnected, connected = false
  double release_deadman_at_s = -1.0;  //!< from then on the deadman is released
  double press_stop_at_s = -1.0;       //!< the stop button is held for 0.1 s from then
};

//! Checks ranges and finiteness; fills `error` with the field name and value on failure.
[[nodiscard]] bool validate(const PatternParams& params, std::string& error);

//! Parses "ellipse", "figure-eight" (or "infinity"), "sinusoid", "line", "stop-and-go".
[[nodiscard]] bool parse_pattern_name(std::string_view name, Pattern& out);
//! The canonical name of a pattern.
[[nodiscard]] const char* to_string(Pattern pattern) noexcept;
//! Parses "constant" or "harmonic".
[[nodiscard]] bool parse_speed_profile(std::string_view name, SpeedProfile& out);
//! The canonical name of a speed profile.
[[nodiscard]] const char* to_string(SpeedProfile profile) noexcept;

//! The noise-free reference at one instant: where the operator aims to be and how the stick
//! would move without tremor, deadzone, saturation or quantization.
struct PatternPoint {
  double x = 0.0;       //!< path position [path units]
  double y = 0.0;       //!< path position [path units]
  double vx = 0.0;      //!< stick command before the operator-noise model [stick units]
  double vy = 0.0;      //!< stick command before the operator-noise model [stick units]
  bool moving = false;  //!< inside the motion window (after start_delay_s, before its end)
};

//! A Joystick whose samples are a pure function of (params, seed, time since the first read).
//!
//! The stick command is k * dp/dt, the derivative of the path position scaled by k
//! (stick_per_path_rate()) so that the nominal peak speed maps to peak_deflection; then tremor
//! is added, the radial deadzone applied, each axis saturated to [-1, 1] and quantized. The
//! deadman is held from the first read until the end of the motion, then released.
//! Deterministic: every random quantity comes from a splitmix64 / xoshiro256** stream of the
//! seed (Box-Muller for Gaussians), drawn once in the constructor; runs are byte-identical.
//! Threads: read() from the tick thread only. Real-time safety: read() and sample_at() neither
//! allocate nor throw nor lock; the constructor and init() may allocate.
class ScriptedJoystick final : public Joystick {
 public:
  //! Stores the parameters and draws the operator model from `seed`. Never throws on bad
  //! parameters: init() reports them.
  ScriptedJoystick(const PatternParams& params, std::uint64_t seed);

  //! Validates the parameters. Returns false with a message naming the bad field.
  [[nodiscard]] bool init(std::string& error) override;

  //! The sample for now_ns [ns]; the first call fixes t = 0. receive_time_ns = now_ns,
  //! sequence +1 per call. kNoData before a successful init(), kDisconnected after the
  //! scripted disconnect or shutdown().
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, JoystickState& out) noexcept override;

  //! Marks the device gone; later reads report kDisconnected. Idempotent.
  void shutdown() noexcept override;

  //! "pattern:<name>".
  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }

  //! The state at t_s [s] since the first read (receive_time_ns and sequence left 0).
  //! Pure: the same t_s always gives the same state. Returns the status read() would.
  [[nodiscard]] DeviceStatus sample_at(double t_s, JoystickState& out) const noexcept;

  //! The noise-free reference at t_s [s] since the first read.
  [[nodiscard]] PatternPoint reference_at(double t_s) const noexcept;

  //! The scale k from path velocity [path units/s] to stick units.
  [[nodiscard]] double stick_per_path_rate() const noexcept { return scale_; }

  //! End of the motion: start_delay_s + duration_s [s].
  [[nodiscard]] double end_s() const noexcept { return params_.start_delay_s + params_.duration_s; }

  //! The parameters as given.
  [[nodiscard]] const PatternParams& params() const noexcept { return params_; }

 private:
  static constexpr int kRateTerms = 3;
  static constexpr int kTremorTerms = 8;

  struct Wave {
    double amplitude = 0.0;
    double omega_radps = 0.0;
    double phase_rad = 0.0;
  };

  double rate_at(double t_motion_s) const noexcept;
  double progress_at(double t_motion_s) const noexcept;
  void shape_at(double u, double& x, double& y, double& dx_du, double& dy_du) const noexcept;
  void path_at(double s, double& x, double& y, double& dx, double& dy) const noexcept;
  double phase_of_arc(double arc_fraction, double& ds_dfrac) const noexcept;
  void build_tables();

  PatternParams params_;
  bool params_valid_ = false;
  std::string params_error_;
  std::string name_;
  double scale_ = 0.0;
  double lap_length_ = 0.0;             // arc length of one lap [path units]
  std::vector<double> arc_table_;       // cumulative arc length over one lap, normalized to 1
  std::vector<double> progress_table_;  // progress [s of nominal time] at k * progress_step_s_
  double progress_step_s_ = 0.0;
  Wave rate_waves_[kRateTerms];
  Wave tremor_x_[kTremorTerms];
  Wave tremor_y_[kTremorTerms];

  bool initialized_ = false;
  bool shut_down_ = false;
  bool started_ = false;
  std::int64_t t0_ns_ = 0;
  std::uint64_t sequence_ = 0;
};

}  // namespace cr10::hal
