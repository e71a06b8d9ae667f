#include "hal_codec/dobot_frame.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <type_traits>

namespace cr10::hal::dobot {
namespace {

template <std::size_t N>
struct UintOf;
template <>
struct UintOf<1> {
  using type = std::uint8_t;
};
template <>
struct UintOf<2> {
  using type = std::uint16_t;
};
template <>
struct UintOf<4> {
  using type = std::uint32_t;
};
template <>
struct UintOf<8> {
  using type = std::uint64_t;
};

// Little-endian load/store of one scalar, independent of the host byte order.
template <class T>
T load_le(const std::uint8_t* p) noexcept {
  using U = typename UintOf<sizeof(T)>::type;
  U u = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    u = static_cast<U>(u | static_cast<U>(static_cast<U>(p[i]) << (8U * i)));
  }
  return std::bit_cast<T>(u);
}

template <class T>
void store_le(std::uint8_t* p, T value) noexcept {
  using U = typename UintOf<sizeof(T)>::type;
  const U u = std::bit_cast<U>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    p[i] = static_cast<std::uint8_t>((u >> (8U * i)) & 0xFFU);
  }
}

template <class T>
struct IsStdArray : std::false_type {};
template <class T, std::size_t N>
struct IsStdArray<std::array<T, N>> : std::true_type {};

struct Decoder {
  const std::uint8_t* bytes;
  template <class T>
  void operator()(std::size_t off, T& field) const noexcept {
    if constexpr (IsStdArray<T>::value) {
      using E = typename T::value_type;
      for (std::size_t i = 0; i < field.size(); ++i) {
        field[i] = load_le<E>(bytes + off + i * sizeof(E));
      }
    } else {
      field = load_le<T>(bytes + off);
    }
  }
};

struct Encoder {
  std::uint8_t* bytes;
  template <class T>
  void operator()(std::size_t off, const T& field) const noexcept {
    if constexpr (IsStdArray<T>::value) {
      using E = typename T::value_type;
      for (std::size_t i = 0; i < field.size(); ++i) {
        store_le<E>(bytes + off + i * sizeof(E), field[i]);
      }
    } else {
      store_le<T>(bytes + off, field);
    }
  }
};

// The one list of (offset, field) pairs, shared by the decoder and the encoder.
template <class Frame, class Fn>
void visit_fields(Frame& f, Fn&& fn) noexcept {
  namespace o = offset;
  fn(o::kMessageSize, f.message_size);
  fn(o::kDigitalInputs, f.digital_inputs);
  fn(o::kDigitalOutputs, f.digital_outputs);
  fn(o::kRobotMode, f.robot_mode);
  fn(o::kTimeStamp, f.timestamp_ms);
  fn(o::kRunTime, f.run_time_ms);
  fn(o::kTestValue, f.test_value);
  fn(o::kSpeedScaling, f.speed_scaling);
  fn(o::kVMain, f.v_main);
  fn(o::kVRobot, f.v_robot);
  fn(o::kIRobot, f.i_robot);
  fn(o::kProgramState, f.program_state);
  fn(o::kSafetyIoIn, f.safety_io_in);
  fn(o::kSafetyIoOut, f.safety_io_out);
  fn(o::kQTarget, f.q_target_deg);
  fn(o::kQdTarget, f.qd_target_degps);
  fn(o::kQddTarget, f.qdd_target_degps2);
  fn(o::kITarget, f.i_target);
  fn(o::kMTarget, f.m_target);
  fn(o::kQActual, f.q_actual_deg);
  fn(o::kQdActual, f.qd_actual_degps);
  fn(o::kIActual, f.i_actual);
  fn(o::kActualTcpForce, f.actual_tcp_force);
  fn(o::kToolVectorActual, f.tool_vector_actual);
  fn(o::kTcpSpeedActual, f.tcp_speed_actual);
  fn(o::kTcpForce, f.tcp_force);
  fn(o::kToolVectorTarget, f.tool_vector_target);
  fn(o::kTcpSpeedTarget, f.tcp_speed_target);
  fn(o::kMotorTemperatures, f.motor_temperatures);
  fn(o::kJointModes, f.joint_modes);
  fn(o::kVActual, f.v_actual);
  fn(o::kHandType, f.hand_type);
  fn(o::kUser, f.user);
  fn(o::kTool, f.tool);
  fn(o::kRunQueuedCmd, f.run_queued_cmd);
  fn(o::kPauseCmdFlag, f.pause_cmd_flag);
  fn(o::kVelocityRatio, f.velocity_ratio);
  fn(o::kAccelerationRatio, f.acceleration_ratio);
  fn(o::kXyzVelocityRatio, f.xyz_velocity_ratio);
  fn(o::kRVelocityRatio, f.r_velocity_ratio);
  fn(o::kXyzAccelerationRatio, f.xyz_acceleration_ratio);
  fn(o::kRAccelerationRatio, f.r_acceleration_ratio);
  fn(o::kBrakeStatus, f.brake_status);
  fn(o::kEnableStatus, f.enable_status);
  fn(o::kDragStatus, f.drag_status);
  fn(o::kRunningStatus, f.running_status);
  fn(o::kErrorStatus, f.error_status);
  fn(o::kJogStatus, f.jog_status);
  fn(o::kRobotType, f.robot_type);
  fn(o::kCollisionState, f.collision_state);
  fn(o::kCurrentCommandId, f.current_command_id);
  fn(o::kMActual, f.m_actual);
  fn(o::kLoad, f.load_kg);
  fn(o::kCenterX, f.center_x_mm);
  fn(o::kCenterY, f.center_y_mm);
  fn(o::kCenterZ, f.center_z_mm);
  fn(o::kUserFrame, f.user_frame);
  fn(o::kToolFrame, f.tool_frame);
  fn(o::kSixForceValue, f.six_force_value);
  fn(o::kTargetQuaternion, f.target_quaternion);
  fn(o::kActualQuaternion, f.actual_quaternion);
  fn(o::kAutoManualMode, f.auto_manual_mode);
  fn(o::kSafetyState, f.safety_state);
}

// Byte value a frame must have at `pos` (MessageSize and TestValue), or -1 if unconstrained.
int marker_byte(std::size_t pos) noexcept {
  if (pos < 2) {
    return static_cast<int>((kFrameSize >> (8U * pos)) & 0xFFU);
  }
  if (pos >= offset::kTestValue && pos < offset::kTestValue + 8) {
    return static_cast<int>((kTestValue >> (8U * (pos - offset::kTestValue))) & 0xFFU);
  }
  return -1;
}

// True if bytes [start, start + n) are consistent with the start of a frame.
bool could_start_frame(const std::uint8_t* start, std::size_t n) noexcept {
  const std::size_t check = std::min(n, kFrameMarkerSpan);
  for (std::size_t i = 0; i < check; ++i) {
    const int want = marker_byte(i);
    if (want >= 0 && start[i] != static_cast<std::uint8_t>(want)) {
      return false;
    }
  }
  return true;
}

// True if bytes [start, start + n) may be the start of a frame inside a candidate frame: the
// MessageSize bytes match and at most kInnerTestValueSlack of the TestValue bytes present differ.
// The slack makes a following frame with a damaged TestValue still mark the candidate as cut
// short (the two would otherwise be joined); a chance match of MessageSize plus six TestValue
// bytes in real data is about 2^-64 per position.
constexpr int kInnerTestValueSlack = 2;
bool could_start_inner_frame(const std::uint8_t* start, std::size_t n) noexcept {
  const std::size_t check = std::min(n, kFrameMarkerSpan);
  int mismatches = 0;
  for (std::size_t i = 0; i < check; ++i) {
    const int want = marker_byte(i);
    if (want < 0 || start[i] == static_cast<std::uint8_t>(want)) {
      continue;
    }
    if (i < 2 || ++mismatches > kInnerTestValueSlack) {
      return false;
    }
  }
  return true;
}

}  // namespace

bool has_frame_markers(const std::uint8_t* bytes) noexcept {
  return load_le<std::uint16_t>(bytes + offset::kMessageSize) == kFrameSize &&
         load_le<std::uint64_t>(bytes + offset::kTestValue) == kTestValue;
}

bool decode_frame(const std::uint8_t* bytes, FeedbackFrame& out) noexcept {
  if (bytes == nullptr || !has_frame_markers(bytes)) {
    return false;
  }
  visit_fields(out, Decoder{bytes});
  return true;
}

void encode_frame(const FeedbackFrame& frame, std::uint8_t* bytes) noexcept {
  std::memset(bytes, 0, kFrameSize);
  visit_fields(frame, Encoder{bytes});
}

void FrameResync::drop_front(std::size_t n) noexcept {
  n = std::min(n, len_);
  dropped_ += n;
  if (n < len_) {
    std::memmove(buf_.data(), buf_.data() + n, len_ - n);
  }
  len_ -= n;
}

void FrameResync::realign() noexcept {
  if (aligned_) {
    ++resyncs_;
    aligned_ = false;
  }
  std::size_t i = 1;
  while (i < len_ && !could_start_frame(buf_.data() + i, len_ - i)) {
    ++i;
  }
  drop_front(i);
}

bool FrameResync::feed(const std::uint8_t*& p, const std::uint8_t* end,
                       const std::uint8_t*& frame) noexcept {
  if (emitted_) {
    // The bytes after the frame handed out last (at most kFrameMarkerSpan) start the next one.
    len_ -= kFrameSize;
    std::memmove(buf_.data(), buf_.data() + kFrameSize, len_);
    emitted_ = false;
  }
  for (;;) {
    const std::size_t n = std::min(buf_.size() - len_, static_cast<std::size_t>(end - p));
    std::memcpy(buf_.data() + len_, p, n);
    p += n;
    len_ += n;
    if (!could_start_frame(buf_.data(), len_)) {
      realign();
      continue;
    }
    if (len_ < kFrameSize) {
      if (p == end) {
        return false;
      }
      continue;
    }
    // A frame start inside the candidate means the candidate was cut short on the wire: its
    // head belongs to one frame, the rest to the next. Proven once the inner start's whole
    // marker span is in the buffer; undecided (wait for more bytes) before that.
    std::size_t inner = 1;
    while (inner < kFrameSize && !could_start_inner_frame(buf_.data() + inner, len_ - inner)) {
      ++inner;
    }
    if (inner < kFrameSize) {
      if (len_ - inner >= kFrameMarkerSpan) {
        ++truncated_;
        if (aligned_) {
          ++resyncs_;
        }
        aligned_ = true;  // the inner start is a proven frame start
        drop_front(inner);
        continue;
      }
      if (p == end) {
        return false;
      }
      continue;
    }
    emitted_ = true;
    aligned_ = true;
    ++frames_;
    frame = buf_.data();
    return true;
  }
}

void FrameResync::reset() noexcept {
  len_ = 0;
  emitted_ = false;
  aligned_ = true;
}

}  // namespace cr10::hal::dobot
