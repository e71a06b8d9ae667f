#pragma once
// SimRobotLink: the simulated CR10 (Cr10Plant) in-process, in lockstep with the tick.
//
// read(now) advances the plant from the previous read to `now` and returns its measurement;
// write() sets the plant's servo target. With a manual clock a whole run is a pure function of
// its inputs and the plant seed. Fault injection hooks let tests exercise the core's fail-safe.
// Real-time safety: construction may throw (bad plant parameters); everything else but
// last_error() is allocation-free and noexcept. Single-threaded: call everything from one thread
// (no I/O thread; fault() is the current injected condition, not a latch).
#include <cstdint>
#include <limits>
#include <string>

#include "hal/robot_link.hpp"
#include "hal_host/cr10_plant.hpp"

namespace cr10::hal {

class SimRobotLink final : public RobotLink {
 public:
  //! Builds the plant (see Cr10Plant) and puts it at rest at q0_rad [rad].
  //! Throws std::invalid_argument if the plant parameters are invalid.
  SimRobotLink(const control::Cr10Model& model, const Cr10PlantParams& params,
               const JointArray& q0_rad = JointArray{});

  //! Always succeeds (nothing to connect).
  [[nodiscard]] bool init(std::string& error) override;
  //! Activates at once (lockstep): enables streaming and clears a rejected-command flag
  //! (kActive); kFailed while an injected alarm or disconnect is in effect (last_error() says
  //! which).
  void request_activation() noexcept override;
  [[nodiscard]] LinkActivation activation() const noexcept override { return activation_; }
  //! Lockstep: advances the plant to now_ns [ns] (the first call only sets the time; time never
  //! goes back) and copies its measurement. kOk when enabled; kNotReady (mode kDisabled, flag
  //! kFeedbackFaultNotEnabled) before an activation or after deactivate(); kDisconnected from an
  //! injected disconnect on (out is not updated); kFault from an injected alarm on (mode kError,
  //! flag kFeedbackFaultAlarm, link_fault kRobotAlarm); kFault with link_fault
  //! kCommandRejected after a rejected command, until the next accepted one. From an injected
  //! stale time on, returns kOk with the last feedback unchanged (same sequence and receive
  //! time): its age is the core's to judge. out.sent_* report the newest accepted command and
  //! the simulated time write() applied it (the plant has no transport: that time is max(the
  //! last read's now_ns, cmd.tick_time_ns), simulated time, not a measured send).
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, RobotFeedback& out) noexcept override;
  //! Sets the plant target at once (the next read() reports it as sent). kOk; kNotReady when
  //! not enabled;
  //! kDisconnected / kFault as read(). A command with a non-finite joint, or one outside the
  //! model's position limits, is rejected: kFault, the target is kept, and fault() is
  //! kCommandRejected until the next accepted command.
  [[nodiscard]] DeviceStatus write(const ServoCommand& cmd) noexcept override;
  //! Stops streaming (kInactive); the plant is told to hold where it is.
  void deactivate() noexcept override;
  //! Stops streaming as deactivate(); there is no thread to join. Idempotent.
  void shutdown() noexcept override { deactivate(); }
  //! The injected condition in effect: kLinkLost (disconnect), kRobotAlarm (alarm),
  //! kCommandRejected (the last command was rejected), else kNone.
  [[nodiscard]] LinkFault fault() const noexcept override;
  //! A sentence for fault() (empty without one).
  [[nodiscard]] std::string last_error() const override;
  [[nodiscard]] const char* name() const noexcept override { return "sim"; }

  //! From the first read/write at or after t_ns [ns], the link reports kDisconnected.
  void inject_disconnect_at(std::int64_t t_ns) noexcept { disconnect_ns_ = t_ns; }
  //! From the first read at or after t_ns [ns], the feedback stops updating.
  void inject_stale_feedback_from(std::int64_t t_ns) noexcept { stale_ns_ = t_ns; }
  //! From t_ns [ns] on, the robot is in alarm: it holds where it is and reports kFault.
  void inject_alarm_at(std::int64_t t_ns) noexcept { alarm_ns_ = t_ns; }
  //! Removes all injected faults (the robot stays where it is).
  void clear_injections() noexcept;
  //! Puts the arm at rest at q_rad [rad] at once, as a person jogging or hand-guiding it (or a
  //! controller restarted elsewhere) would: for tests of a core that did not command it.
  void move_arm_to(const JointArray& q_rad) noexcept { plant_.reset(q_rad); }

  //! The simulated arm (true state, for tests and tools).
  [[nodiscard]] const Cr10Plant& plant() const noexcept { return plant_; }
  //! Number of accepted and rejected write() calls.
  [[nodiscard]] std::uint64_t commands_accepted() const noexcept { return accepted_; }
  [[nodiscard]] std::uint64_t commands_rejected() const noexcept { return rejected_; }

 private:
  static constexpr std::int64_t kNever = std::numeric_limits<std::int64_t>::max();

  void advance(std::int64_t now_ns) noexcept;
  void report_sent(RobotFeedback& out) const noexcept;

  Cr10Plant plant_;
  control::JointLimits limits_;
  RobotFeedback last_{};
  std::int64_t last_ns_ = 0;
  bool have_time_ = false;
  bool enabled_ = false;
  LinkActivation activation_ = LinkActivation::kInactive;
  bool rejected_flag_ = false;
  bool alarm_active_ = false;
  std::uint64_t sequence_ = 0;
  std::uint64_t accepted_ = 0;
  std::uint64_t rejected_ = 0;
  std::uint64_t sent_sequence_ = 0;  // the newest accepted command
  std::int64_t sent_time_ns_ = -1;   // when it was applied (simulated time)
  std::int64_t disconnect_ns_ = kNever;
  std::int64_t stale_ns_ = kNever;
  std::int64_t alarm_ns_ = kNever;
};

}  // namespace cr10::hal
