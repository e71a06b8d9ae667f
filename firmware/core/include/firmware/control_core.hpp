#pragma once
// ControlCore: the fixed tick of the controller (DESIGN.md section 2), its supervisor and
// fail-safe. The whole tick is ControlCore::tick() in control_core.cpp, stages in order.
//
// Real-time safety: after construction nothing here allocates, throws, locks or reads a clock.
// Time comes in as the tick's argument; an optional stage clock is read only to measure compute
// time (pass a ManualClock, or nullptr, for byte-identical logs).
#include <array>
#include <cstdint>

#include "control/cr10_model.hpp"
#include "control/ik.hpp"
#include "control/limits.hpp"
#include "control/path_shaping.hpp"
#include "control/path_shaping_q16.hpp"
#include "control/shaping.hpp"
#include "control/shaping_q16.hpp"
#include "firmware/tick_record.hpp"
#include "hal/joystick.hpp"
#include "hal/robot_link.hpp"
#include "platform/clock.hpp"
#include "platform/perf_counter.hpp"
#include "platform/spsc_ring.hpp"

namespace cr10::firmware {

//! Capacity of the record ring between the tick and the logger [records]; 4096 ticks = 32 s at
//! the default 8 ms period, far more than a logger on a loaded board ever falls behind.
inline constexpr std::size_t kRecordRingCapacity = 4096;
using RecordRing = platform::SpscRing<TickRecord, kRecordRingCapacity>;

//! Commands the core remembers for the send report [commands]: the input receive time of each
//! of the last 64 commands written, by sequence. A link reports a command sent before the next
//! one or two are written (it never sends a stale one), so 64 (0.5 s at 8 ms) is ample; a
//! command reported sent later than that logs latency -1.
inline constexpr std::size_t kCommandMemory = 64;

//! Largest measured joint speed at which the arm counts as still, for re-arming [rad/s]. Above
//! it (the arm is being moved by hand, or still coasting) a re-arm is refused. The simulated and
//! the CR10's speed sensors are well below it at rest (sim noise 1e-4 rad/s).
inline constexpr double kStillSpeed_radps = 0.02;
//! Largest distance of the measured joints from the hold at which a re-arm is accepted [rad].
inline constexpr double kRearmHoldTolerance_rad = 0.02;

//! Arithmetic of stage 3's shaper (config key `shaping.arithmetic`). kFloat:
//! control::Shaper<double> and, in mode path, control::PathShaper; the default. kQ16:
//! control::ShaperQ16 and control::PathShaperQ16, the same laws in Q16.16 fixed point
//! (docs/numerics.md); the samples are converted at the boundary (path: to centimetres) and the
//! outputs back to double.
enum class ShapingArithmetic : std::uint8_t { kFloat, kQ16 };

//! Name of an arithmetic: "float" or "q16". Never null.
[[nodiscard]] const char* to_string(ShapingArithmetic arithmetic) noexcept;

//! Parameters of the core; validated once, applied between ticks. Declared, with the ranges
//! validate() checks, in the configuration's tables (firmware/config parameters.cpp,
//! docs/configuration.md); a test keeps the two in agreement.
struct CoreConfig {
  double period_s = 0.008;  //!< tick period [s], [0.001, 0.05]
  //! Max joystick sample age before a fault [s], [0.001, 2] and >= period_s.
  double input_timeout_s = 0.1;
  //! Max robot feedback age before a fault [s], [0.001, 2] and >= period_s.
  double feedback_timeout_s = 0.05;
  double k_v_mps = 0.2;                 //!< task speed per joystick unit [m/s], [1e-6, 2]
  double speed_max_mps = 0.25;          //!< TCP speed cap [m/s], [1e-6, 2]; also <= model cap
  double tcp_accel_max_mps2 = 1.0;      //!< TCP braking at the workspace box [m/s²], [0.01, 20]
  double tracking_error_max_rad = 0.2;  //!< |q_meas - q_cmd| beyond this is a fault [rad]
  double feedback_range_margin_rad = 0.02;  //!< measured q may exceed limits by this [rad]
  //! Restart interlock: the first activation needs a deadman release seen on a live joystick,
  //! so a controller (re)started while the deadman is held does not move until the operator
  //! releases and presses it again. Off only for scripted or recorded operators.
  bool startup_release_required = true;
  control::ShapingParams<double> shaping{};
  //! Arithmetic of the shaper; kQ16 needs shaping and path parameters that fit Q16.16
  //! (control::validate_q16, both: the mode button reaches every mode).
  ShapingArithmetic shaping_arithmetic = ShapingArithmetic::kFloat;
  //! Mode `path`: the path-preserving law. Its period_s is taken from period_s above and its
  //! speed_max_mps is capped at the TCP speed cap by the core.
  control::PathParams path{};
  control::DlsParams dls{};
  control::PlanarTaskParams task{};
  control::WorkspaceBox workspace{};

  //! @return nullptr if every field is in range, else a static message naming the field.
  [[nodiscard]] const char* validate() const noexcept;
};

//! Names of the timed stages, in tick order.
enum class Stage : std::uint8_t {
  kSample,
  kSupervise,
  kShape,
  kTask,
  kIk,
  kLimits,
  kWrite,
  kRecord
};
inline constexpr std::size_t kStageCount = 8;
[[nodiscard]] const char* to_string(Stage s) noexcept;

//! Counters the tick updates; read them between ticks or after the run.
struct CoreStats {
  std::array<platform::PerfCounter, kStageCount> stage_ns;  //!< per-stage compute time [ns]
  platform::PerfCounter tick_ns;                            //!< whole-tick compute time [ns]
  std::uint64_t ticks = 0;                                  //!< ticks run
  std::uint64_t missed_periods = 0;                         //!< periods skipped (overruns)
  std::uint64_t record_drops = 0;                           //!< records lost to a full ring
  std::uint64_t commands_sent = 0;                          //!< link writes accepted
  //! Commands the link reported sent (RobotFeedback::sent_count, of this core's commands).
  std::uint64_t commands_out = 0;
  //! Commands written (accepted or not) that never went out: superseded in the link before its
  //! sender took them, refused by write(), or dropped as stale. Counted when a newer command is
  //! reported sent, so the last few of a run are in neither count.
  std::uint64_t commands_dropped = 0;
  std::uint64_t faults_entered = 0;  //!< transitions into FAULT
};

class ControlCore {
 public:
  //! @param model prepared CR10 model (kept by reference: must outlive the core).
  //! @param config valid configuration (validate() first; an invalid one faults every tick).
  //! @param joystick, link the devices, already init()ed; @param records ring for the logger;
  //! @param stage_clock clock read only to time the stages; nullptr: no timing (compute_ns = 0).
  ControlCore(const control::Cr10Model& model, const CoreConfig& config, hal::Joystick& joystick,
              hal::RobotLink& link, RecordRing& records,
              const platform::Clock* stage_clock) noexcept;

  //! Runs one tick at monotonic time now_ns [ns]. `missed` is the number of periods the timer
  //! skipped before this tick (counted, never replayed). Real-time safe.
  void tick(std::int64_t now_ns, std::uint32_t missed = 0) noexcept;

  //! Supervisor state after the last tick.
  [[nodiscard]] CoreState state() const noexcept { return state_; }
  //! Latched fault causes (FaultBit mask); cleared by re-arm.
  [[nodiscard]] std::uint32_t faults() const noexcept { return faults_; }
  //! Shaping mode in use.
  [[nodiscard]] control::ShapingMode mode() const noexcept { return config_.shaping.mode; }
  //! True from the tick that asked the link for an activation (the operator's re-arm while
  //! the link is down: RobotLink::request_activation(), which does not block) until the tick
  //! whose read() reported its result (kEventActivationSucceeded / kEventActivationFailed).
  //! Meanwhile the core stays in FAULT and sends nothing but a hold.
  [[nodiscard]] bool activation_pending() const noexcept { return activation_pending_; }
  //! A stop request (SIGINT/SIGTERM, the end of the run's duration or of its input): from the
  //! next tick on the core acts as on a deadman release (controlled stop from the commanded
  //! state, within the deceleration limits, then IDLE) and arms nothing again. Latched;
  //! idempotent; real-time safe. Call between ticks from the tick's thread.
  void request_stop() noexcept { stop_requested_ = true; }
  [[nodiscard]] bool stop_requested() const noexcept { return stop_requested_; }
  //! True when nothing moves: no command was ever sent, or the commanded motion is at rest in
  //! IDLE or FAULT. A run may end only here.
  [[nodiscard]] bool at_rest() const noexcept;
  //! Counters.
  [[nodiscard]] const CoreStats& stats() const noexcept { return stats_; }
  //! The last record pushed (also when the ring was full).
  [[nodiscard]] const TickRecord& last_record() const noexcept { return record_; }
  //! Commanded joint positions [rad] (valid once the first feedback arrived).
  [[nodiscard]] const control::Vec6& q_cmd_rad() const noexcept { return limiter_.q_cmd_rad(); }
  //! True once the core has taken its initial position from feedback.
  [[nodiscard]] bool initialized() const noexcept { return initialized_; }
  //! Read-only views of the stages' state, for the range property test (docs/numerics.md).
  [[nodiscard]] const control::Shaper<double>& shaper() const noexcept { return shaper_; }
  //! The Q16.16 shaper, run instead of shaper() when shaping_arithmetic is kQ16.
  [[nodiscard]] const control::ShaperQ16& shaper_q16() const noexcept { return shaper_q16_; }
  [[nodiscard]] const control::PathShaper& path_shaper() const noexcept { return path_shaper_; }
  //! The Q16.16 path shaper, run instead of path_shaper() when shaping_arithmetic is kQ16.
  [[nodiscard]] const control::PathShaperQ16& path_shaper_q16() const noexcept {
    return path_shaper_q16_;
  }
  [[nodiscard]] const control::JointLimiter& limiter() const noexcept { return limiter_; }

 private:
  void enter_fault(std::uint32_t cause) noexcept;
  //! Takes the hold from the measured joints (clamped into the position limits).
  void reseed_from(const control::Vec6& q_meas_rad) noexcept;
  void stamp(Stage s, std::int64_t& t_prev) noexcept;

  const control::Cr10Model& model_;
  CoreConfig config_;
  bool config_valid_;
  hal::Joystick& joystick_;
  hal::RobotLink& link_;
  RecordRing& records_;
  const platform::Clock* stage_clock_;

  control::Shaper<double> shaper_;
  control::ShaperQ16 shaper_q16_;
  control::PathShaper path_shaper_;
  control::PathShaperQ16 path_shaper_q16_;
  //! Unit direction of the path mode's last task velocity (valid: faster than 1 mm/s), for the
  //! arm's capability along and across the path.
  bool path_dir_valid_ = false;
  double path_dir_x_ = 1.0;
  double path_dir_y_ = 0.0;
  control::JointLimiter limiter_;
  control::DlsSolver dls_;  //!< warm-started smallest-singular-value estimate
  control::Pose hold_pose_ = control::Pose::Identity();

  CoreState state_ = CoreState::kIdle;
  std::uint32_t faults_ = 0;
  bool initialized_ = false;
  bool deadman_prev_ = false;
  bool released_since_fault_ = false;
  bool released_since_start_ = false;
  std::uint32_t buttons_prev_ = 0;
  bool activation_pending_ = false;
  bool stop_requested_ = false;
  //! Set after any tick without valid feedback (and on link re-activation): the arm may have
  //! moved, so the next still tick takes the hold from the measurement.
  bool hold_reseed_ = false;
  control::Vec6 q_step_origin_ = control::Vec6::Zero();  //!< last sent command, or the reseed
  std::int64_t t0_ns_ = 0;
  std::int64_t last_tick_ns_ = 0;
  std::uint64_t command_sequence_ = 0;
  //! The last kCommandMemory commands written: sequence and input receive time (-1: the tick
  //! had no valid joystick sample), at index sequence % kCommandMemory.
  struct CommandMemo {
    std::uint64_t sequence = 0;
    std::int64_t input_time_ns = -1;
  };
  std::array<CommandMemo, kCommandMemory> commands_{};
  std::uint64_t sent_sequence_seen_ = 0;  //!< newest of this core's commands reported sent
  std::uint64_t sent_count_seen_ = 0;     //!< the link's sent_count at the previous read
  hal::JoystickState joy_{};
  hal::RobotFeedback feedback_{};
  TickRecord record_{};
  CoreStats stats_;
};

}  // namespace cr10::firmware
