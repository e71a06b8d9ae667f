#pragma once
// One fixed-size record per tick: everything the run log holds. Pushed by the tick into an SPSC
// ring, written as CSV by the logger (see csv_logger.hpp and docs/log-format.md).
#include <array>
#include <cstdint>

#include "hal/types.hpp"

namespace cr10::firmware {

//! Supervisor state (DESIGN.md section 2, stage 2).
enum class CoreState : std::uint8_t {
  kIdle = 0,      //!< holding the commanded position; deadman held -> ACTIVE
  kActive = 1,    //!< operator commands move the arm
  kStopping = 2,  //!< deadman released: controlled stop, then IDLE
  kFault = 3,     //!< a fault: controlled stop, then hold; needs re-arm (deadman released, pressed)
};

[[nodiscard]] constexpr const char* to_string(CoreState s) noexcept {
  switch (s) {
    case CoreState::kIdle:
      return "IDLE";
    case CoreState::kActive:
      return "ACTIVE";
    case CoreState::kStopping:
      return "STOPPING";
    case CoreState::kFault:
      return "FAULT";
  }
  return "?";
}

//! Fault causes, bits of TickRecord::faults (latched until re-arm).
enum FaultBit : std::uint32_t {
  kFaultInputStale = 1U << 0,       //!< joystick sample older than input_timeout_s
  kFaultJoystickLost = 1U << 1,     //!< joystick disconnected or reports a fault
  kFaultFeedbackStale = 1U << 2,    //!< robot feedback older than feedback_timeout_s
  kFaultLink = 1U << 3,             //!< robot link disconnected, faulted, or a write failed
  kFaultRobot = 1U << 4,            //!< the robot reports an alarm or left the enabled state
  kFaultNumeric = 1U << 5,          //!< NaN/Inf or out-of-range value inside the pipeline
  kFaultStopButton = 1U << 6,       //!< the operator pressed the stop button
  kFaultTracking = 1U << 7,         //!< measured joints too far from the commanded ones
  kFaultFeedbackRange = 1U << 8,    //!< measured joints beyond the position limits
  kFaultFeedbackInvalid = 1U << 9,  //!< measured joints or torques not finite (NaN/Inf)
  kFaultCommandStep = 1U << 10,     //!< a command stepped further than the speed limit allows
};
//! Number of FaultBit causes (bits 0 .. kFaultBitCount-1).
inline constexpr unsigned kFaultBitCount = 11;

//! Short name of one cause ("robot-alarm"), for logs (no comma, no space); "?" if not a cause.
[[nodiscard]] const char* fault_name(std::uint32_t bit) noexcept;
//! One-line description of one cause, for operators; "unknown fault" if not a cause.
[[nodiscard]] const char* fault_text(std::uint32_t bit) noexcept;
//! The first cause of a mask in the order above (the lowest bit), 0 if none.
[[nodiscard]] constexpr std::uint32_t first_fault(std::uint32_t mask) noexcept {
  return mask & (~mask + 1U);
}

//! Bits of TickRecord::events: what the supervisor did or refused on this tick.
enum EventBit : std::uint32_t {
  kEventStopRequested = 1U << 0,    //!< a stop request (signal, --duration, end of input) holds
  kEventHoldReseeded = 1U << 1,     //!< the hold was taken from the measured joints
  kEventRearmRefused = 1U << 2,     //!< re-arm refused: the arm moves or is off its hold
  kEventCommandWithheld = 1U << 3,  //!< no command sent: stopped in FAULT without valid feedback
  kEventActivationRequested = 1U << 4,  //!< the core asked the link for an activation (re-arm)
  kEventActivationSucceeded = 1U << 5,  //!< the link reports the activation asked for active
  kEventActivationFailed = 1U << 6,     //!< the link reports the activation asked for failed
};

//! Everything one tick produced. Units as named; times are monotonic ns.
struct TickRecord {
  std::int64_t t_ns = 0;               //!< tick time, relative to the first tick
  std::uint64_t tick = 0;              //!< tick index
  CoreState state = CoreState::kIdle;  //!< state after the tick
  std::uint8_t mode = 0;               //!< control::ShapingMode after the tick
  std::uint32_t faults = 0;            //!< FaultBit mask (latched)
  float joy_vx = 0.0F;                 //!< operator command [-1, 1]
  float joy_vy = 0.0F;
  std::uint32_t buttons = 0;  //!< hal::ButtonBit mask
  double curvature = 0.0;     //!< curvature estimate used by the shaper [1/m]
  double gain = 0.0;          //!< shaping gain |V_h|/|V_i| [-]
  double cmd_vx_mps = 0.0;    //!< task velocity after shaping, caps and workspace [m/s]
  double cmd_vy_mps = 0.0;
  std::uint32_t shape_flags = 0;   //!< control::ShapingFlag mask
  std::uint32_t limit_flags = 0;   //!< control::LimitFlag mask
  double lambda = 0.0;             //!< DLS damping used [-]
  hal::JointArray q_cmd_rad{};     //!< commanded joints (sent)
  hal::JointArray qd_cmd_radps{};  //!< commanded joint speeds
  hal::JointArray q_rad{};         //!< measured joints
  hal::JointArray tau_nm{};        //!< measured joint torques
  std::int64_t input_time_ns = 0;  //!< receive time of the joystick sample (relative)
  std::uint64_t cmd_sequence = 0;  //!< sequence of the command this tick wrote; 0: none
  //! The newest command the link reported sent since the previous tick's read (sent after
  //! that tick's write returned): its sequence (0: none), its send time (relative; -1: none),
  //! and its send time - the receive time of the joystick sample it came from (-1: none sent,
  //! no valid sample, or older than kCommandMemory commands).
  std::uint64_t sent_sequence = 0;
  std::int64_t sent_time_ns = -1;
  std::int64_t latency_ns = -1;
  std::int64_t compute_ns = 0;  //!< tick compute time, measured by the stage clock
  std::uint32_t missed = 0;     //!< periods skipped before this tick (overrun)
  std::uint32_t events = 0;     //!< EventBit mask of this tick
  // Mode `path` (control::PathShaper; all 0 in the other modes and outside ACTIVE).
  double lag_m = 0.0;    //!< reference behind the operator along the path [m]
  double lag_s = 0.0;    //!< ... in operator-motion time [s]
  double ref_s_m = 0.0;  //!< arc position of the reference along the stroke [m]
  double ref_x_m = 0.0;  //!< reference point [m], base frame
  double ref_y_m = 0.0;
  double intended_x_m = 0.0;  //!< the operator's intended point (end of the buffer) [m]
  double intended_y_m = 0.0;
  double path_curvature_per_m = 0.0;  //!< curvature of the buffered path at the reference [1/m]
  std::uint32_t path_flags = 0;       //!< control::PathFlag mask
};

}  // namespace cr10::firmware
