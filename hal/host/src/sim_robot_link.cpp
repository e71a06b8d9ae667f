#include "hal_host/sim_robot_link.hpp"

#include <cmath>

namespace cr10::hal {

namespace {

// Position tolerance of the command range check [rad]: rounding at the limit is not a fault.
constexpr double kLimitTolerance_rad = 1e-9;

}  // namespace

SimRobotLink::SimRobotLink(const control::Cr10Model& model, const Cr10PlantParams& params,
                           const JointArray& q0_rad)
    : plant_(model, params), limits_(model.limits) {
  plant_.reset(q0_rad);
}

bool SimRobotLink::init(std::string& error) {
  error.clear();
  return true;
}

void SimRobotLink::request_activation() noexcept {
  if ((have_time_ && last_ns_ >= disconnect_ns_) || alarm_active_ ||
      (have_time_ && last_ns_ >= alarm_ns_)) {
    activation_ = LinkActivation::kFailed;  // last_error() names the injected condition
    return;
  }
  enabled_ = true;
  rejected_flag_ = false;
  plant_.set_target(plant_.q_rad());
  activation_ = LinkActivation::kActive;
}

void SimRobotLink::deactivate() noexcept {
  activation_ = LinkActivation::kInactive;
  enabled_ = false;
  plant_.set_target(plant_.q_rad());
}

LinkFault SimRobotLink::fault() const noexcept {
  if (have_time_ && last_ns_ >= disconnect_ns_) {
    return LinkFault::kLinkLost;
  }
  if (alarm_active_) {
    return LinkFault::kRobotAlarm;
  }
  return rejected_flag_ ? LinkFault::kCommandRejected : LinkFault::kNone;
}

std::string SimRobotLink::last_error() const {
  switch (fault()) {
    case LinkFault::kLinkLost:
      return "simulated robot disconnected";
    case LinkFault::kRobotAlarm:
      return "simulated robot in alarm";
    case LinkFault::kCommandRejected:
      return "simulated robot rejected a non-finite or out-of-range joint target";
    default:
      return {};
  }
}

void SimRobotLink::clear_injections() noexcept {
  disconnect_ns_ = kNever;
  stale_ns_ = kNever;
  alarm_ns_ = kNever;
  alarm_active_ = false;
}

void SimRobotLink::report_sent(RobotFeedback& out) const noexcept {
  out.sent_sequence = sent_sequence_;
  out.sent_time_ns = sent_time_ns_;
  out.sent_count = accepted_;
}

void SimRobotLink::advance(std::int64_t now_ns) noexcept {
  if (!have_time_) {
    last_ns_ = now_ns;
    have_time_ = true;
  } else if (now_ns > last_ns_) {
    plant_.step(static_cast<double>(now_ns - last_ns_) * 1e-9);
    last_ns_ = now_ns;
  }
  if (!alarm_active_ && last_ns_ >= alarm_ns_) {
    // The controller halts the arm on an alarm: the servos hold the current position.
    alarm_active_ = true;
    plant_.set_target(plant_.q_rad());
  }
}

DeviceStatus SimRobotLink::read(std::int64_t now_ns, RobotFeedback& out) noexcept {
  advance(now_ns);
  out.activation = activation_;
  if (last_ns_ >= disconnect_ns_) {
    return DeviceStatus::kDisconnected;
  }
  if (last_ns_ >= stale_ns_) {
    if (sequence_ == 0) {
      return DeviceStatus::kNoData;
    }
    out = last_;
    out.activation = activation_;
    report_sent(out);
    return DeviceStatus::kOk;
  }
  RobotFeedback fb = plant_.measured(now_ns);
  fb.sequence = ++sequence_;
  fb.activation = activation_;
  DeviceStatus status = DeviceStatus::kOk;
  if (alarm_active_) {
    fb.mode = RobotMode::kError;
    fb.fault_flags |= kFeedbackFaultAlarm;
    fb.link_fault = LinkFault::kRobotAlarm;
    status = DeviceStatus::kFault;
  } else if (rejected_flag_) {
    fb.link_fault = LinkFault::kCommandRejected;
    status = DeviceStatus::kFault;
  } else if (!enabled_) {
    fb.mode = RobotMode::kDisabled;
    fb.fault_flags |= kFeedbackFaultNotEnabled;
    status = DeviceStatus::kNotReady;
  }
  report_sent(fb);
  last_ = fb;
  out = fb;
  return status;
}

DeviceStatus SimRobotLink::write(const ServoCommand& cmd) noexcept {
  const std::int64_t t = have_time_ && last_ns_ > cmd.tick_time_ns ? last_ns_ : cmd.tick_time_ns;
  if (t >= disconnect_ns_) {
    return DeviceStatus::kDisconnected;
  }
  if (alarm_active_ || t >= alarm_ns_) {
    return DeviceStatus::kFault;
  }
  if (!enabled_) {
    return DeviceStatus::kNotReady;
  }
  // Safety-critical: a non-finite or out-of-range target never reaches the servos.
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const double q = cmd.q_rad[i];
    const int j = static_cast<int>(i);
    if (!std::isfinite(q) || q < limits_.q_min_rad(j) - kLimitTolerance_rad ||
        q > limits_.q_max_rad(j) + kLimitTolerance_rad) {
      rejected_flag_ = true;
      ++rejected_;
      return DeviceStatus::kFault;
    }
  }
  plant_.set_target(cmd.q_rad);
  rejected_flag_ = false;
  ++accepted_;
  // Applied now, in simulated time: the send stamp read() reports.
  sent_sequence_ = cmd.sequence;
  sent_time_ns_ = t;
  return DeviceStatus::kOk;
}

}  // namespace cr10::hal
