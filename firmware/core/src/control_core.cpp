// The tick. Read this file top to bottom: ControlCore::tick() runs the stages of DESIGN.md
// section 2 in order; everything it calls is fixed-size, allocation-free and exception-free.
#include "firmware/control_core.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "control/kinematics.hpp"

namespace cr10::firmware {
namespace {

[[nodiscard]] bool finite_in(double v, double lo, double hi) noexcept {
  return std::isfinite(v) && v >= lo && v <= hi;
}

[[nodiscard]] control::Vec6 to_vec(const hal::JointArray& a) noexcept {
  control::Vec6 v;
  for (int i = 0; i < control::kJoints; ++i) {
    v[i] = a[static_cast<std::size_t>(i)];
  }
  return v;
}

void to_array(const control::Vec6& v, hal::JointArray& a) noexcept {
  for (int i = 0; i < control::kJoints; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
}

//! The mode after m on a mode-button press.
[[nodiscard]] control::ShapingMode next_mode(control::ShapingMode m) noexcept {
  switch (m) {
    case control::ShapingMode::kDirect:
      return control::ShapingMode::kPaper;
    case control::ShapingMode::kPaper:
      return control::ShapingMode::kHumanized;
    case control::ShapingMode::kHumanized:
      return control::ShapingMode::kPath;
    case control::ShapingMode::kPath:
      return control::ShapingMode::kDirect;
  }
  return control::ShapingMode::kDirect;
}

//! A sample in Q16.16 at the shaper's boundary: round(v * 2^16). NaN, Inf and |v| >= 32767 give
//! INT32_MIN, libfixmath's overflow marker, which ShaperQ16 rejects (kShapeInputRejected).
[[nodiscard]] control::q16_t to_q16(double v) noexcept {
  if (!(std::abs(v) < 32767.0)) {
    return std::numeric_limits<control::q16_t>::min();
  }
  return static_cast<control::q16_t>(std::lround(v * 65536.0));
}

//! A Q16.16 path-shaper output (centimetres) as PathOutput (metres): the log and the rest of the
//! tick see one type whatever the arithmetic.
[[nodiscard]] control::PathOutput from_q16_cm(const control::PathOutputQ16& q) noexcept {
  const auto m = [](control::q16_t cm) { return control::q16::to_double(cm) / 100.0; };
  control::PathOutput o{};
  o.vx_mps = m(q.vx_cmps);
  o.vy_mps = m(q.vy_cmps);
  o.ref_x_m = m(q.ref_x_cm);
  o.ref_y_m = m(q.ref_y_cm);
  o.op_x_m = m(q.op_x_cm);
  o.op_y_m = m(q.op_y_cm);
  o.sigma_m = m(q.sigma_cm);
  o.s_op_m = m(q.s_op_cm);
  o.lag_m = m(q.lag_cm);
  o.lag_s = control::q16::to_double(q.lag_s);
  o.curvature_per_m = control::q16::to_double(q.curvature_per_cm) * 100.0;
  o.speed_mps = m(q.speed_cmps);
  o.accel_mps2 = m(q.accel_cmps2);
  constexpr double kCmPerM23 = 21.544346900318837;  // 100^(2/3): K in cm^(2/3)/s -> m^(2/3)/s
  o.gain_k = control::q16::to_double(q.gain_k) / kCmPerM23;
  o.flags = q.flags;
  return o;
}

//! True when the robot itself is at fault: its frame reports an alarm or a drive fault, or the
//! link latched a robot-side cause (alarm, not enabled, rejected command, drive fault).
[[nodiscard]] bool robot_fault(const hal::RobotFeedback& fb) noexcept {
  return (fb.fault_flags & (hal::kFeedbackFaultAlarm | hal::kFeedbackFaultDrive)) != 0U ||
         hal::robot_side(fb.link_fault);
}

struct FaultInfo {
  std::uint32_t bit;
  const char* name;
  const char* text;
};
constexpr FaultInfo kFaultInfo[kFaultBitCount] = {
    {kFaultInputStale, "input-stale", "joystick input stale (no sample within input_timeout_s)"},
    {kFaultJoystickLost, "joystick-lost", "joystick disconnected or reporting a fault"},
    {kFaultFeedbackStale, "feedback-stale",
     "robot feedback stale (no frame within feedback_timeout_s)"},
    {kFaultLink, "link", "robot link lost, or a command could not be handed to it"},
    {kFaultRobot, "robot-alarm",
     "the robot reports an alarm, a drive fault or a rejected command, or left the enabled state"},
    {kFaultNumeric, "numeric", "NaN/Inf or out-of-range value inside the pipeline"},
    {kFaultStopButton, "stop-button", "the operator pressed the stop button"},
    {kFaultTracking, "tracking",
     "measured joints too far from the commanded ones (tracking_error_max_rad)"},
    {kFaultFeedbackRange, "feedback-range", "measured joints beyond the position limits"},
    {kFaultFeedbackInvalid, "feedback-invalid", "robot feedback not finite (NaN/Inf)"},
    {kFaultCommandStep, "command-step",
     "a command stepped further than the joint speed limits allow"},
};

//! The path shaper's parameters as the core runs them: its tick, and no faster than the TCP cap.
[[nodiscard]] control::PathParams core_path_params(const CoreConfig& c,
                                                   const control::Cr10Model& model) noexcept {
  control::PathParams p = c.path;
  p.period_s = c.period_s;
  p.speed_max_mps = std::min(p.speed_max_mps, std::min(c.speed_max_mps, model.tcp_speed_max_mps));
  return p;
}

}  // namespace

const char* fault_name(std::uint32_t bit) noexcept {
  for (const FaultInfo& f : kFaultInfo) {
    if (f.bit == bit) {
      return f.name;
    }
  }
  return "?";
}

const char* fault_text(std::uint32_t bit) noexcept {
  for (const FaultInfo& f : kFaultInfo) {
    if (f.bit == bit) {
      return f.text;
    }
  }
  return "unknown fault";
}

const char* to_string(ShapingArithmetic arithmetic) noexcept {
  return arithmetic == ShapingArithmetic::kQ16 ? "q16" : "float";
}

const char* CoreConfig::validate() const noexcept {
  if (!finite_in(period_s, 0.001, 0.05)) {
    return "tick.period_s must be in [0.001, 0.05]";
  }
  if (!finite_in(input_timeout_s, 0.001, 2.0)) {
    return "tick.input_timeout_s must be in [0.001, 2] s";
  }
  if (!(input_timeout_s >= period_s)) {
    return "tick.input_timeout_s must be >= tick.period_s";
  }
  if (!finite_in(feedback_timeout_s, 0.001, 2.0)) {
    return "tick.feedback_timeout_s must be in [0.001, 2] s";
  }
  if (!(feedback_timeout_s >= period_s)) {
    return "tick.feedback_timeout_s must be >= tick.period_s";
  }
  if (!finite_in(k_v_mps, 1e-6, 2.0)) {
    return "task.k_v_mps must be in [1e-6, 2]";
  }
  if (!finite_in(speed_max_mps, 1e-6, 2.0)) {
    return "task.speed_max_mps must be in [1e-6, 2]";
  }
  if (!finite_in(tcp_accel_max_mps2, 0.01, 20.0)) {
    return "task.tcp_accel_max_mps2 must be in [0.01, 20]";
  }
  if (!finite_in(tracking_error_max_rad, 1e-4, 3.0)) {
    return "safety.tracking_error_max_rad must be in [1e-4, 3]";
  }
  if (!finite_in(feedback_range_margin_rad, 0.0, 0.5)) {
    return "safety.feedback_range_margin_rad must be in [0, 0.5]";
  }
  if (const char* e = shaping.validate(); e != nullptr) {
    return e;
  }
  control::PathParams p = path;
  p.period_s = period_s;
  if (const char* e = p.validate(); e != nullptr) {
    return e;
  }
  if (shaping_arithmetic == ShapingArithmetic::kQ16) {
    if (const char* e = control::validate_q16(shaping); e != nullptr) {
      return e;
    }
    if (const char* e = control::validate_q16(p); e != nullptr) {
      return e;
    }
  }
  if (const char* e = dls.validate(); e != nullptr) {
    return e;
  }
  if (const char* e = task.validate(); e != nullptr) {
    return e;
  }
  if (const char* e = workspace.validate(); e != nullptr) {
    return e;
  }
  return nullptr;
}

const char* to_string(Stage s) noexcept {
  switch (s) {
    case Stage::kSample:
      return "sample";
    case Stage::kSupervise:
      return "supervise";
    case Stage::kShape:
      return "shape";
    case Stage::kTask:
      return "task";
    case Stage::kIk:
      return "ik";
    case Stage::kLimits:
      return "limits";
    case Stage::kWrite:
      return "write";
    case Stage::kRecord:
      return "record";
  }
  return "?";
}

ControlCore::ControlCore(const control::Cr10Model& model, const CoreConfig& config,
                         hal::Joystick& joystick, hal::RobotLink& link, RecordRing& records,
                         const platform::Clock* stage_clock) noexcept
    : model_(model),
      config_(config),
      config_valid_(config.validate() == nullptr),
      joystick_(joystick),
      link_(link),
      records_(records),
      stage_clock_(stage_clock),
      shaper_(config.shaping),
      shaper_q16_(config.shaping),
      path_shaper_(core_path_params(config, model)),
      path_shaper_q16_(core_path_params(config, model)),
      limiter_(model.limits),
      released_since_start_(!config.startup_release_required) {}

void ControlCore::stamp(Stage s, std::int64_t& t_prev) noexcept {
  if (stage_clock_ == nullptr) {
    return;
  }
  const std::int64_t t = stage_clock_->now_ns();
  stats_.stage_ns[static_cast<std::size_t>(s)].add(t - t_prev);
  t_prev = t;
}

void ControlCore::enter_fault(std::uint32_t cause) noexcept {
  faults_ |= cause;
  if (state_ != CoreState::kFault) {
    state_ = CoreState::kFault;
    released_since_fault_ = false;
    ++stats_.faults_entered;
  }
}

void ControlCore::reseed_from(const control::Vec6& q_meas_rad) noexcept {
  const control::Vec6 q =
      q_meas_rad.cwiseMax(model_.limits.q_min_rad).cwiseMin(model_.limits.q_max_rad);
  limiter_.reset(q);
  dls_.reset();
  q_step_origin_ = q;
}

bool ControlCore::at_rest() const noexcept {
  if (!initialized_) {
    return true;  // nothing was ever commanded
  }
  return (state_ == CoreState::kIdle || state_ == CoreState::kFault) && limiter_.stopped();
}

void ControlCore::tick(std::int64_t now_ns, std::uint32_t missed) noexcept {
  std::int64_t t_stage = stage_clock_ != nullptr ? stage_clock_->now_ns() : 0;
  const std::int64_t t_begin = t_stage;
  const auto period_ns = static_cast<std::int64_t>(config_.period_s * 1e9);
  if (stats_.ticks == 0) {
    t0_ns_ = now_ns;
    last_tick_ns_ = now_ns - period_ns;
  }
  // dt guard: the real elapsed time, bounded to [0.5, 4] periods (a skipped period lengthens the
  // step; a clock that goes backwards or jumps far cannot produce a huge step).
  const double dt_s = std::clamp(static_cast<double>(now_ns - last_tick_ns_) * 1e-9,
                                 0.5 * config_.period_s, 4.0 * config_.period_s);
  last_tick_ns_ = now_ns;
  stats_.missed_periods += missed;

  // ---- 1. Sample: latest joystick state and robot feedback (non-blocking snapshots). ----
  const hal::DeviceStatus joy_status = joystick_.read(now_ns, joy_);
  const hal::DeviceStatus fb_status = link_.read(now_ns, feedback_);
  // The newest of this core's commands the link sent since the last read (the send happens
  // after write() returns), paired by sequence with the input time it was written with.
  std::uint64_t sent_seq = 0;
  std::int64_t sent_ns = -1;
  std::int64_t latency_ns = -1;
  if (feedback_.sent_count != sent_count_seen_) {
    const std::uint64_t sent_now = feedback_.sent_count - sent_count_seen_;
    sent_count_seen_ = feedback_.sent_count;
    const std::uint64_t s = feedback_.sent_sequence;
    if (s > sent_sequence_seen_ && s <= command_sequence_) {
      const std::uint64_t span = s - sent_sequence_seen_;  // commands since the last one sent
      const std::uint64_t out = std::min(sent_now, span);
      stats_.commands_out += out;
      stats_.commands_dropped += span - out;
      sent_sequence_seen_ = s;
      sent_seq = s;
      sent_ns = feedback_.sent_time_ns;
      const CommandMemo& memo = commands_[s % kCommandMemory];
      if (memo.sequence == s && memo.input_time_ns >= 0 && sent_ns >= 0) {
        latency_ns = sent_ns - memo.input_time_ns;
      }
    }
  }
  stamp(Stage::kSample, t_stage);

  // ---- 2. Supervise: watchdogs, deadman, device and numeric faults, state machine. ----
  // SAFETY-CRITICAL: every cause found here leads to FAULT and a controlled stop below.
  std::uint32_t cause = config_valid_ ? 0U : static_cast<std::uint32_t>(kFaultNumeric);
  std::uint32_t events = stop_requested_ ? static_cast<std::uint32_t>(kEventStopRequested) : 0U;
  // The activation this core asked for (a re-arm on a link that is down): it runs on the link's
  // side and its result arrives through read(); the core never waits for it. Until then the
  // core stays in FAULT (the link refuses commands while it is not active).
  if (activation_pending_) {
    if (feedback_.activation == hal::LinkActivation::kActive) {
      activation_pending_ = false;
      hold_reseed_ = true;  // the arm may have moved while the link was down
      events |= kEventActivationSucceeded;
    } else if (feedback_.activation != hal::LinkActivation::kActivating) {
      activation_pending_ = false;  // the operator asks again: release and press
      events |= kEventActivationFailed;
    }
  }
  bool joy_ok = false;
  switch (joy_status) {
    case hal::DeviceStatus::kOk:
      if (!joy_.connected) {
        cause |= kFaultJoystickLost;
      } else if (now_ns - joy_.receive_time_ns >
                 static_cast<std::int64_t>(config_.input_timeout_s * 1e9)) {
        cause |= kFaultInputStale;
      } else if (!finite_in(joy_.vx, -1.5, 1.5) || !finite_in(joy_.vy, -1.5, 1.5)) {
        cause |= kFaultNumeric;
      } else {
        joy_ok = true;
      }
      break;
    case hal::DeviceStatus::kNoData:
      break;  // start-up: no command yet, nothing can be armed
    case hal::DeviceStatus::kNotReady:
    case hal::DeviceStatus::kDisconnected:
    case hal::DeviceStatus::kFault:
      cause |= kFaultJoystickLost;
      break;
  }

  bool fb_ok = false;
  const control::Vec6 q_meas = to_vec(feedback_.q_rad);
  const control::Vec6 qd_meas = to_vec(feedback_.qd_radps);
  switch (fb_status) {
    case hal::DeviceStatus::kOk: {
      const bool finite =
          q_meas.allFinite() && qd_meas.allFinite() && to_vec(feedback_.tau_nm).allFinite();
      bool in_range = true;
      for (int i = 0; i < control::kJoints; ++i) {
        in_range =
            in_range &&
            finite_in(q_meas[i], model_.limits.q_min_rad[i] - config_.feedback_range_margin_rad,
                      model_.limits.q_max_rad[i] + config_.feedback_range_margin_rad);
      }
      // The one feedback watchdog: a link returns its newest frame with the frame's receive time
      // and never judges its age (hal/include/hal/robot_link.hpp).
      if (now_ns - feedback_.receive_time_ns >
          static_cast<std::int64_t>(config_.feedback_timeout_s * 1e9)) {
        cause |= kFaultFeedbackStale;
      } else if (!finite) {
        cause |= kFaultFeedbackInvalid;
      } else if (!in_range) {
        cause |= kFaultFeedbackRange;
      } else if (robot_fault(feedback_)) {
        cause |= kFaultRobot;
      } else {
        fb_ok = true;
      }
      break;
    }
    case hal::DeviceStatus::kNoData:
      if (initialized_) {
        cause |= kFaultFeedbackStale;
      }
      break;
    case hal::DeviceStatus::kNotReady:
      if (state_ == CoreState::kActive || state_ == CoreState::kStopping) {
        cause |= kFaultRobot;
      }
      break;
    case hal::DeviceStatus::kDisconnected:
      cause |= kFaultLink;
      break;
    case hal::DeviceStatus::kFault:
      // The robot's own fault (alarm, drive fault, rejected command) is told apart from a link
      // that failed: the feedback of a faulted link says which.
      cause |= robot_fault(feedback_) ? kFaultRobot : kFaultLink;
      break;
  }
  if (!fb_ok) {
    hold_reseed_ = true;
  }

  if (!initialized_ && fb_ok) {
    // The commanded state starts where the robot is (clamped into the position limits, which
    // the measurement may exceed by feedback_range_margin_rad); nothing is sent before this.
    const control::Vec6 q0 =
        q_meas.cwiseMax(model_.limits.q_min_rad).cwiseMin(model_.limits.q_max_rad);
    reseed_from(q0);
    hold_pose_ = control::tcp_pose(model_, q0);
    initialized_ = true;
    hold_reseed_ = false;
  }
  // SAFETY-CRITICAL: hold where the arm is measured to be. After a tick without valid feedback
  // (link loss, robot alarm, a re-activated link) the arm may have been moved meanwhile (jogged,
  // hand-guided, a restarted controller): once the commanded motion is at rest, the hold is
  // taken from the measurement, never from the stale command.
  if (initialized_ && fb_ok && hold_reseed_ && limiter_.stopped() &&
      (state_ == CoreState::kIdle || state_ == CoreState::kFault)) {
    reseed_from(q_meas);
    events |= kEventHoldReseeded;
    hold_reseed_ = false;
  }
  // The arm is still and on its hold: the condition of every (re)activation.
  const bool still =
      fb_ok && qd_meas.cwiseAbs().maxCoeff() < kStillSpeed_radps &&
      (q_meas - limiter_.q_cmd_rad()).cwiseAbs().maxCoeff() < kRearmHoldTolerance_rad;
  if (initialized_ && fb_ok &&
      (q_meas - limiter_.q_cmd_rad()).cwiseAbs().maxCoeff() > config_.tracking_error_max_rad) {
    cause |= kFaultTracking;
  }

  const std::uint32_t buttons = joy_ok ? joy_.buttons : 0U;
  const std::uint32_t pressed = buttons & ~buttons_prev_;
  buttons_prev_ = buttons;
  const bool deadman = (buttons & hal::kButtonDeadman) != 0U;
  const bool deadman_pressed = deadman && !deadman_prev_;
  deadman_prev_ = deadman;
  if ((pressed & hal::kButtonStop) != 0U) {
    cause |= kFaultStopButton;
  }
  if ((pressed & hal::kButtonModeCycle) != 0U && state_ != CoreState::kFault) {
    control::ShapingParams<double> p = config_.shaping;
    p.mode = next_mode(p.mode);
    if (shaper_.set_params(p) &&
        (config_.shaping_arithmetic == ShapingArithmetic::kFloat || shaper_q16_.set_params(p))) {
      config_.shaping = p;
      shaper_.reset();
      shaper_q16_.reset();
      path_shaper_.reset();  // a new mode starts its stroke where the arm is
      path_shaper_q16_.reset();
      path_dir_valid_ = false;
    }
  }

  // SAFETY-CRITICAL: restart interlock. A deadman already held when the core starts (a restarted
  // service, a pad that powered up pressed) arms nothing; only a release seen on a working
  // device followed by a press does.
  released_since_start_ = released_since_start_ || (joy_ok && !deadman);

  if (cause != 0U) {
    enter_fault(cause);
  }
  switch (state_) {
    case CoreState::kFault:
      // A release counts only when seen on a working device: a joystick that drops out and
      // comes back with the deadman held has not been released.
      released_since_fault_ = released_since_fault_ || (joy_ok && !deadman);
      // Re-arm: the operator released the deadman and pressed it again, the arm is stopped, and
      // the stop button is no longer held (its cause is an edge, but a held stop is not cleared).
      if (released_since_fault_ && deadman_pressed && limiter_.stopped() && !stop_requested_ &&
          (buttons & hal::kButtonStop) == 0U) {
        if (cause == 0U && fb_ok && !still) {
          events |= kEventRearmRefused;  // the arm moves or is off its hold: press again
        } else if (cause == 0U && fb_ok) {
          faults_ = 0;
          state_ = CoreState::kIdle;
          reseed_from(q_meas);
          events |= kEventHoldReseeded;
        } else if ((cause & (kFaultLink | kFaultRobot | kFaultFeedbackStale)) != 0U ||
                   fb_status == hal::DeviceStatus::kNotReady) {
          // A lost link, feedback that stopped (the links do not judge its age: an activation
          // reconnects one whose connection went silent), an alarm or a robot that left the
          // enabled state: only an activation (reconnect, ClearError(), EnableRobot()) can clear
          // it. The operator's release and press is the deliberate request (one attempt per
          // press, never a retry loop on a dead link); the link refuses while the cause
          // persists. The request returns at once: the tick keeps its period.
          if (!activation_pending_) {
            link_.request_activation();
            activation_pending_ = true;
            events |= kEventActivationRequested;
          }
        }
      }
      break;
    case CoreState::kIdle:
      if (deadman && joy_ok && fb_ok && initialized_ && released_since_start_ && !stop_requested_) {
        if (!still) {
          events |= kEventRearmRefused;  // waits (deadman held) until the arm is still
        } else {
          // Every activation starts from the measured joints.
          reseed_from(q_meas);
          state_ = CoreState::kActive;
          hold_pose_ = control::tcp_pose(model_, limiter_.q_cmd_rad());
          shaper_.reset();
          shaper_q16_.reset();
          path_shaper_.reset();
          path_shaper_q16_.reset();
          path_dir_valid_ = false;
        }
      }
      break;
    case CoreState::kActive:
      if (!deadman || stop_requested_) {
        state_ = CoreState::kStopping;
      }
      break;
    case CoreState::kStopping:
      if (limiter_.stopped()) {
        state_ = CoreState::kIdle;
      }
      break;
  }
  stamp(Stage::kSupervise, t_stage);

  // ---- 3. Shape: operator velocity -> shaped task velocity [m/s]. ----
  // direct/paper/humanized reshape the speed over time (control::Shaper); path keeps the
  // operator's path and retimes the motion along it (control::PathShaper, DESIGN.md 3b).
  control::ShapingOutput<double> shaped{0.0, 0.0, 0.0, 0.0, 0U};
  control::PathOutput path{};
  double vx_mps = 0.0;
  double vy_mps = 0.0;
  control::Pose pose_cmd = control::Pose::Identity();
  control::Mat6 jac = control::Mat6::Zero();
  const bool moving = state_ == CoreState::kActive;
  const double v_cap = std::min(config_.speed_max_mps, model_.tcp_speed_max_mps);
  if (moving) {
    control::tcp_pose_and_jacobian(model_, limiter_.q_cmd_rad(), pose_cmd, jac);
    if (config_.shaping.mode == control::ShapingMode::kPath) {
      // The intended path is what the arm can follow: K_v*V capped at the TCP speed cap.
      double ox = config_.k_v_mps * static_cast<double>(joy_.vx);
      double oy = config_.k_v_mps * static_cast<double>(joy_.vy);
      const double vo = std::hypot(ox, oy);
      if (vo > v_cap) {
        ox *= v_cap / vo;
        oy *= v_cap / vo;
      }
      // The reference plans within what the joints can deliver along and across its direction
      // of motion here (the joint rates per metre of TCP travel, by DLS on this pose's Jacobian),
      // so the joint limits need not act and bend the path. No direction yet: the parameters.
      double cap_t = 0.0;
      double cap_n = 0.0;
      if (path_dir_valid_) {
        const auto capability = [&](double ux, double uy) {
          control::Vec6 unit = control::Vec6::Zero();
          unit(0) = ux;
          unit(1) = uy;
          const control::Vec6 per_metre = control::dls_solve(jac, unit, config_.dls.lambda_min);
          return control::tcp_braking(per_metre, 1.0, model_.limits, 1e3).accel_mps2;
        };
        cap_t = capability(path_dir_x_, path_dir_y_);
        cap_n = capability(-path_dir_y_, path_dir_x_);
      }
      const double px = pose_cmd.translation().x();
      const double py = pose_cmd.translation().y();
      if (config_.shaping_arithmetic == ShapingArithmetic::kQ16) {
        // Q16.16 in centimetres at the boundary, the result back to double metres.
        constexpr double kCm = 100.0;
        path_shaper_q16_.set_arm_capability(to_q16(cap_t * kCm), to_q16(cap_n * kCm));
        const control::PathOutputQ16 q = path_shaper_q16_.step(
            to_q16(ox * kCm), to_q16(oy * kCm), to_q16(px * kCm), to_q16(py * kCm), to_q16(dt_s));
        path = from_q16_cm(q);
      } else {
        path_shaper_.set_arm_capability(cap_t, cap_n);
        path = path_shaper_.step(ox, oy, px, py, dt_s);
      }
      if ((path.flags & (control::kPathInputRejected | control::kPathOverflow)) != 0U) {
        enter_fault(kFaultNumeric);
      }
      vx_mps = path.vx_mps;
      vy_mps = path.vy_mps;
      const double v_path = std::hypot(vx_mps, vy_mps);
      path_dir_valid_ = v_path > 1e-3;  // [m/s]: below it the direction is noise
      if (path_dir_valid_) {
        path_dir_x_ = vx_mps / v_path;
        path_dir_y_ = vy_mps / v_path;
      }
      shaped.curvature = path.curvature_per_m * config_.k_v_mps;  // 1/m -> 1/unit (record)
      const double vo_now = std::hypot(ox, oy);
      shaped.gain = vo_now > 1e-9 ? std::hypot(vx_mps, vy_mps) / vo_now : 0.0;
    } else if (config_.shaping_arithmetic == ShapingArithmetic::kQ16) {
      // Q16.16 at the boundary: stick and dt in, the shaped command back to double. A rejected
      // input or a saturated operation gives a zero command and the numeric fault.
      const control::ShapingOutputQ16 q = shaper_q16_.step(
          to_q16(static_cast<double>(joy_.vx)), to_q16(static_cast<double>(joy_.vy)), to_q16(dt_s));
      shaped = {control::q16::to_double(q.vx), control::q16::to_double(q.vy),
                control::q16::to_double(q.curvature), control::q16::to_double(q.gain), q.flags};
      if ((q.flags & (control::kShapeInputRejected | control::kShapeOverflow)) != 0U) {
        enter_fault(kFaultNumeric);
      }
      vx_mps = config_.k_v_mps * shaped.vx;
      vy_mps = config_.k_v_mps * shaped.vy;
    } else {
      shaped = shaper_.step(static_cast<double>(joy_.vx), static_cast<double>(joy_.vy), dt_s);
      if ((shaped.flags & control::kShapeInputRejected) != 0U) {
        enter_fault(kFaultNumeric);
      }
      vx_mps = config_.k_v_mps * shaped.vx;
      vy_mps = config_.k_v_mps * shaped.vy;
    }
    const double v = std::hypot(vx_mps, vy_mps);
    if (v > v_cap) {  // cap the speed, keep the direction
      vx_mps *= v_cap / v;
      vy_mps *= v_cap / v;
    }
  }
  stamp(Stage::kShape, t_stage);

  // ---- 4. Task: planar twist with z/orientation hold, inside the workspace box. ----
  control::Vec6 twist = control::Vec6::Zero();
  std::uint32_t limit_flags = 0;
  if (state_ == CoreState::kActive) {
    // pose_cmd and jac were computed in stage 3 (ACTIVE is decided before it).
    control::Vec3 v_task(vx_mps, vy_mps, 0.0);
    // The box brakes with what the joints can deliver along the current motion (near full reach
    // far less than tcp_accel_max_mps2), and pulls an overshoot back in.
    const control::Vec6& qd_now = limiter_.qd_cmd_radps();
    const double v_now_mps = (jac.topRows<3>() * qd_now).norm();
    const control::TcpBraking braking =
        control::tcp_braking(qd_now, v_now_mps, model_.limits, config_.tcp_accel_max_mps2);
    limit_flags |= control::limit_to_workspace(pose_cmd.translation(), v_task, config_.workspace,
                                               braking, dt_s);
    // SAFETY: the TCP speed cap holds after the box too (its pull-back replaces the component
    // toward a face, which could add up to kWorkspacePullBackMax_mps on top of the cap).
    const double v_box = std::hypot(v_task.x(), v_task.y());
    if (v_box > v_cap) {
      v_task.x() *= v_cap / v_box;
      v_task.y() *= v_cap / v_box;
    }
    vx_mps = v_task.x();
    vy_mps = v_task.y();
    twist = control::planar_task_twist(pose_cmd, hold_pose_, vx_mps, vy_mps, config_.task);
  }
  stamp(Stage::kTask, t_stage);

  // ---- 5. IK: damped least squares on the commanded state. ----
  control::DlsResult ik{};
  ik.qd = control::Vec6::Zero();
  if (state_ == CoreState::kActive) {
    ik = dls_.solve(jac, twist, config_.dls);
    if (!ik.ok || !ik.qd.allFinite()) {
      enter_fault(kFaultNumeric);
    }
  }
  stamp(Stage::kIk, t_stage);

  // ---- 6. Limits: joint speed, acceleration, jerk, position; integrate q_cmd. ----
  // SAFETY-CRITICAL: in every state but ACTIVE the commanded motion decelerates to rest within
  // the acceleration limits, from the commanded (not the measured) state.
  if (state_ == CoreState::kActive) {
    limit_flags |= limiter_.step(ik.qd, dt_s);
  } else {
    limit_flags |= limiter_.step_stop(dt_s);
  }
  if (!limiter_.q_cmd_rad().allFinite()) {
    enter_fault(kFaultNumeric);
  }
  stamp(Stage::kLimits, t_stage);

  // ---- 7. Write: the current tick's validated command, never a stale one. ----
  // SAFETY-CRITICAL: nothing unvalidated reaches the robot. A command the arm cannot reach from
  // where it is measured is refused and replaced by the hold at the measured joints; a step
  // beyond the joint speed limits is refused likewise; stopped in FAULT without valid feedback,
  // nothing is sent.
  std::uint64_t cmd_seq = 0;
  if (initialized_ && fb_ok &&
      (limiter_.q_cmd_rad() - q_meas).cwiseAbs().maxCoeff() > config_.tracking_error_max_rad) {
    enter_fault(kFaultTracking);
    reseed_from(q_meas);
    events |= kEventHoldReseeded;
  }
  if (initialized_) {
    const control::Vec6 step = (limiter_.q_cmd_rad() - q_step_origin_).cwiseAbs();
    const control::Vec6 step_max = model_.limits.qd_max_radps.cwiseAbs() * (dt_s * (1.0 + 1e-9)) +
                                   control::Vec6::Constant(1e-12);
    if (!(step.array() <= step_max.array()).all()) {
      enter_fault(kFaultCommandStep);
      if (fb_ok) {
        reseed_from(q_meas);
        events |= kEventHoldReseeded;
      } else {
        limiter_.reset(q_step_origin_);  // keep the last command; nothing new is sent below
      }
    }
  }
  const bool withhold = state_ == CoreState::kFault && limiter_.stopped() && !fb_ok;
  if (withhold) {
    events |= kEventCommandWithheld;
  }
  if (initialized_ && !withhold && limiter_.q_cmd_rad().allFinite()) {
    hal::ServoCommand cmd;
    to_array(limiter_.q_cmd_rad(), cmd.q_rad);
    cmd.tick_time_ns = now_ns;
    cmd.input_time_ns = joy_.receive_time_ns;
    cmd.sequence = ++command_sequence_;
    cmd_seq = cmd.sequence;
    commands_[cmd.sequence % kCommandMemory] = {cmd.sequence, joy_ok ? joy_.receive_time_ns : -1};
    const hal::DeviceStatus ws = link_.write(cmd);
    if (ws == hal::DeviceStatus::kOk) {
      ++stats_.commands_sent;
    } else {
      if (ws != hal::DeviceStatus::kNotReady || state_ == CoreState::kActive) {
        enter_fault(ws == hal::DeviceStatus::kFault && robot_fault(feedback_) ? kFaultRobot
                                                                              : kFaultLink);
      }
    }
  }
  q_step_origin_ = limiter_.q_cmd_rad();
  stamp(Stage::kWrite, t_stage);

  // ---- 8. Record: one fixed-size record into the ring; drops are counted. ----
  record_.t_ns = now_ns - t0_ns_;
  record_.tick = stats_.ticks;
  record_.state = state_;
  record_.mode = static_cast<std::uint8_t>(config_.shaping.mode);
  record_.faults = faults_;
  record_.joy_vx = joy_ok ? joy_.vx : 0.0F;
  record_.joy_vy = joy_ok ? joy_.vy : 0.0F;
  record_.buttons = buttons;
  record_.curvature = shaped.curvature / config_.k_v_mps;  // 1/unit -> 1/m
  record_.gain = shaped.gain;
  record_.cmd_vx_mps = vx_mps;
  record_.cmd_vy_mps = vy_mps;
  record_.shape_flags = shaped.flags;
  record_.limit_flags = limit_flags;
  record_.lambda = ik.lambda;
  to_array(limiter_.q_cmd_rad(), record_.q_cmd_rad);
  to_array(limiter_.qd_cmd_radps(), record_.qd_cmd_radps);
  record_.q_rad = feedback_.q_rad;
  record_.tau_nm = feedback_.tau_nm;
  record_.input_time_ns = joy_.receive_time_ns - t0_ns_;
  record_.cmd_sequence = cmd_seq;
  record_.sent_sequence = sent_seq;
  record_.sent_time_ns = sent_ns >= 0 ? sent_ns - t0_ns_ : -1;
  record_.latency_ns = latency_ns;
  record_.missed = missed;
  record_.events = events;
  record_.lag_m = path.lag_m;
  record_.lag_s = path.lag_s;
  record_.ref_s_m = path.sigma_m;
  record_.ref_x_m = path.ref_x_m;
  record_.ref_y_m = path.ref_y_m;
  record_.intended_x_m = path.op_x_m;
  record_.intended_y_m = path.op_y_m;
  record_.path_curvature_per_m = path.curvature_per_m;
  record_.path_flags = path.flags;
  stamp(Stage::kRecord, t_stage);
  record_.compute_ns = stage_clock_ != nullptr ? t_stage - t_begin : 0;
  if (stage_clock_ != nullptr) {
    stats_.tick_ns.add(record_.compute_ns);
  }
  if (!records_.try_push(record_)) {
    ++stats_.record_drops;
  }
  ++stats_.ticks;
}

}  // namespace cr10::firmware
