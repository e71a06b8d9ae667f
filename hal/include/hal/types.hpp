#pragma once
// Plain data exchanged between devices and the control core. No OS headers, no allocation.
//
// Units: SI (s, rad, rad/s, N·m); times are CLOCK_MONOTONIC nanoseconds; joystick axes are
// normalized and unitless in [-1, 1]. Degrees and millimetres never appear here.
#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/status.hpp"

namespace cr10::hal {

inline constexpr std::size_t kJointCount = 6;
using JointArray = std::array<double, kJointCount>;

//! Logical buttons of the operator's joystick, as bits of JoystickState::buttons.
enum ButtonBit : std::uint32_t {
  kButtonDeadman = 1U << 0,    //!< held: motion allowed; released: controlled stop
  kButtonModeCycle = 1U << 1,  //!< rising edge: direct -> paper -> humanized -> direct
  kButtonStop = 1U << 2,       //!< rising edge: controlled stop, then FAULT (needs re-arm)
};

//! The operator's command as the tick sees it. Axes are already mapped, inverted and deadzoned.
struct JoystickState {
  float vx = 0.0F;                   //!< commanded velocity along base x, [-1, 1]
  float vy = 0.0F;                   //!< commanded velocity along base y, [-1, 1]
  std::uint32_t buttons = 0;         //!< ButtonBit mask
  std::int64_t receive_time_ns = 0;  //!< monotonic time the sample was received (or produced)
  std::uint64_t sequence = 0;        //!< increments on every new sample; 0 = none yet
  bool connected = false;            //!< false: the device is gone; the core stops and faults
};

//! Robot mode, as the CR10 reports it (RobotMode() reply and feedback frame offset 24).
enum class RobotMode : std::int32_t {
  kUnknown = -1,
  kInit = 1,
  kBrakeOpen = 2,
  kPowerOff = 3,
  kDisabled = 4,
  kEnable = 5,
  kBackdrive = 6,
  kRunning = 7,
  kRecording = 8,
  kError = 9,
  kPause = 10,
  kJog = 11,
};

//! What the robot itself reports in one feedback frame, as bits of RobotFeedback::fault_flags.
//! Per frame, not latched. Why the link latched a fault is RobotFeedback::link_fault
//! (hal::LinkFault), never a bit here.
enum FeedbackFaultBit : std::uint32_t {
  kFeedbackFaultAlarm = 1U << 0,       //!< the controller reports an alarm / error state
  kFeedbackFaultNotEnabled = 1U << 1,  //!< the robot is not enabled
  kFeedbackFaultDrive = 1U << 4,       //!< a joint drive's status shows a fault (CANopen)
};

//! Latest measured robot state.
struct RobotFeedback {
  JointArray q_rad{};                //!< measured joint positions
  JointArray qd_radps{};             //!< measured joint velocities
  JointArray tau_nm{};               //!< measured (or simulated) joint torques
  std::int64_t receive_time_ns = 0;  //!< monotonic time the frame was received; its age is
                                     //!< judged by the core alone (feedback_timeout_s)
  std::uint64_t sequence = 0;        //!< increments per received frame; 0 = none yet
  RobotMode mode = RobotMode::kUnknown;
  std::uint32_t fault_flags = 0;                          //!< FeedbackFaultBit mask (this frame)
  LinkFault link_fault = LinkFault::kNone;                //!< the link's latched cause at this read
  LinkActivation activation = LinkActivation::kInactive;  //!< the link's activation at this read
  // The newest command that went out (RobotLink::read(): "sent" as each backend defines it).
  std::uint64_t sent_sequence = 0;  //!< its ServoCommand::sequence; 0 = none sent yet
  std::int64_t sent_time_ns = -1;   //!< monotonic time it went out [ns]; -1 = none
  std::uint64_t sent_count = 0;     //!< commands sent by the link since construction
};

//! One joint servo target, always the current tick's validated command.
struct ServoCommand {
  JointArray q_rad{};              //!< joint position target
  std::int64_t tick_time_ns = 0;   //!< monotonic time of the tick that produced it
  std::int64_t input_time_ns = 0;  //!< receive time of the joystick sample it came from
  std::uint64_t sequence = 0;      //!< increments per command; RobotFeedback::sent_sequence
};

}  // namespace cr10::hal
