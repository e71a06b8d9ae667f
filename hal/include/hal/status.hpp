#pragma once
// Status codes of the per-tick device calls, and the one fault vocabulary of every robot link.
#include <cstdint>

namespace cr10::hal {

//! What one read() or write() call says about its data. Per call, not latched.
enum class DeviceStatus : std::uint8_t {
  kOk = 0,        //!< data is valid; its age is the caller's to judge (receive_time_ns)
  kNoData,        //!< nothing received yet (start-up); not a fault by itself
  kNotReady,      //!< connected but not enabled / not in a state that accepts commands
  kDisconnected,  //!< the device or link is gone; the core stops and faults
  kFault,         //!< the device reports a fault or a protocol error; the core stops and faults
};

[[nodiscard]] constexpr const char* to_string(DeviceStatus s) noexcept {
  switch (s) {
    case DeviceStatus::kOk:
      return "ok";
    case DeviceStatus::kNoData:
      return "no-data";
    case DeviceStatus::kNotReady:
      return "not-ready";
    case DeviceStatus::kDisconnected:
      return "disconnected";
    case DeviceStatus::kFault:
      return "fault";
  }
  return "?";
}

//! Why a robot link latched a fault (RobotLink::fault()). One set for every backend; the
//! backend's own words (node, port, error code) are in RobotLink::last_error(). A latched cause
//! stays until a successful activation; the first cause wins.
enum class LinkFault : std::uint8_t {
  kNone = 0,
  kConnectFailed,    //!< init() could not connect (socket, CAN interface)
  kLinkLost,         //!< the transport failed: a socket closed, CAN bus off or interface down,
                     //!< a node's heartbeat or PDO missing
  kStreamCorrupt,    //!< the protocol stream cannot be trusted: a reply that is no reply, a
                     //!< command left without its acknowledgement
  kRobotAlarm,       //!< the robot reports an alarm, an error or a collision
  kNotEnabled,       //!< the robot (a drive, a node) left the enabled state while streaming
  kCommandRejected,  //!< the robot refused a command (ServoJ error, not in TCP mode)
  kDriveFault,       //!< a joint drive reports a fault (statusword Fault, EMCY)
  kBadCommand,       //!< write() got a target that cannot be sent (non-finite, beyond range)
};

//! Short name ("link-lost", ...), for logs and test output.
[[nodiscard]] constexpr const char* to_string(LinkFault f) noexcept {
  switch (f) {
    case LinkFault::kNone:
      return "none";
    case LinkFault::kConnectFailed:
      return "connect-failed";
    case LinkFault::kLinkLost:
      return "link-lost";
    case LinkFault::kStreamCorrupt:
      return "stream-corrupt";
    case LinkFault::kRobotAlarm:
      return "robot-alarm";
    case LinkFault::kNotEnabled:
      return "not-enabled";
    case LinkFault::kCommandRejected:
      return "command-rejected";
    case LinkFault::kDriveFault:
      return "drive-fault";
    case LinkFault::kBadCommand:
      return "bad-command";
  }
  return "?";
}

//! One sentence for the operator; the text of a cause latched without a message of its own.
[[nodiscard]] constexpr const char* describe(LinkFault f) noexcept {
  switch (f) {
    case LinkFault::kNone:
      return "";
    case LinkFault::kConnectFailed:
      return "cannot connect to the robot";
    case LinkFault::kLinkLost:
      return "the connection to the robot was lost";
    case LinkFault::kStreamCorrupt:
      return "the protocol stream cannot be trusted (a reply that is no reply, or a missing "
             "acknowledgement)";
    case LinkFault::kRobotAlarm:
      return "the robot reports an alarm, error or collision";
    case LinkFault::kNotEnabled:
      return "the robot left the enabled state while streaming";
    case LinkFault::kCommandRejected:
      return "the robot rejected a command";
    case LinkFault::kDriveFault:
      return "a joint drive reports a fault";
    case LinkFault::kBadCommand:
      return "a joint target that cannot be sent (non-finite or out of range) was written";
  }
  return "?";
}

//! True for the causes that are transport facts (read()/write() report kDisconnected).
[[nodiscard]] constexpr bool link_down(LinkFault f) noexcept {
  return f == LinkFault::kConnectFailed || f == LinkFault::kLinkLost;
}

//! True for the causes the robot itself reports (the core's robot-alarm, not its link fault).
[[nodiscard]] constexpr bool robot_side(LinkFault f) noexcept {
  return f == LinkFault::kRobotAlarm || f == LinkFault::kNotEnabled ||
         f == LinkFault::kCommandRejected || f == LinkFault::kDriveFault;
}

//! The per-call status a latched cause gives: kOk for kNone, kDisconnected for a transport fact,
//! else kFault.
[[nodiscard]] constexpr DeviceStatus status_of(LinkFault f) noexcept {
  if (f == LinkFault::kNone) {
    return DeviceStatus::kOk;
  }
  return link_down(f) ? DeviceStatus::kDisconnected : DeviceStatus::kFault;
}

//! Where a robot link's activation stands (RobotLink::activation(), and RobotFeedback::activation
//! as seen by a read()). An activation is requested with RobotLink::request_activation(), which
//! returns at once; its progress and result arrive through read().
enum class LinkActivation : std::uint8_t {
  kInactive = 0,  //!< never activated, or deactivated: the link accepts no command
  kActivating,    //!< an activation runs (connect, clear errors, enable, drive bring-up)
  kActive,        //!< the last activation succeeded: the latched fault was cleared then (a cause
                  //!< latched since shows in fault(); a new activation clears it)
  kFailed,        //!< the last activation failed; RobotLink::last_error() says why
};

[[nodiscard]] constexpr const char* to_string(LinkActivation a) noexcept {
  switch (a) {
    case LinkActivation::kInactive:
      return "inactive";
    case LinkActivation::kActivating:
      return "activating";
    case LinkActivation::kActive:
      return "active";
    case LinkActivation::kFailed:
      return "failed";
  }
  return "?";
}

}  // namespace cr10::hal
