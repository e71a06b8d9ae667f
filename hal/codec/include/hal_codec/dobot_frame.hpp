#pragma once
// The Dobot real-time feedback frame: 1440 bytes, little endian, pushed every 8 ms on port 30004
// (200 ms on 30005, configurable on 30006), in both the V3 and V4 dialects.
//
// Layout from the Dobot TCP/IP Remote Control Interface Guide V4.5.1 (2024-08-15) and V4.6.5
// (2025-10-15) feedback tables, the V3 guide (2024-01-05), TCP-IP-Python-V4 `dobot_api.py`
// (numpy dtype) and TCP-IP-CR-CPP-V3 `FeedbackData.h`; they agree on every offset used here.
// Frame boundaries: MessageSize (uint16 at 0) == 1440 and TestValue (uint64 at 48) ==
// 0x0123456789ABCDEF. Joint values are degrees, Cartesian positions mm, orientations degrees.
//
// Real-time safety: noexcept, no allocation, no I/O; decoding uses memcpy, never a cast of the
// buffer.
#include <array>
#include <cstddef>
#include <cstdint>

namespace cr10::hal::dobot {

inline constexpr std::size_t kFrameSize = 1440;
inline constexpr std::uint64_t kTestValue = 0x0123456789ABCDEFULL;

//! Byte offsets of the documented fields (V4 names; V3 differences in comments).
namespace offset {
inline constexpr std::size_t kMessageSize = 0;          // uint16
inline constexpr std::size_t kDigitalInputs = 8;        // uint64
inline constexpr std::size_t kDigitalOutputs = 16;      // uint64
inline constexpr std::size_t kRobotMode = 24;           // uint64, see RobotMode tables
inline constexpr std::size_t kTimeStamp = 32;           // uint64, Unix time [ms]
inline constexpr std::size_t kRunTime = 40;             // uint64 [ms] since power-on (V3: reserved)
inline constexpr std::size_t kTestValue = 48;           // uint64, 0x0123456789ABCDEF
inline constexpr std::size_t kSpeedScaling = 64;        // double
inline constexpr std::size_t kVMain = 80;               // double (V3 only; V4 reserved)
inline constexpr std::size_t kVRobot = 88;              // double
inline constexpr std::size_t kIRobot = 96;              // double
inline constexpr std::size_t kProgramState = 104;       // double (V3: reserved)
inline constexpr std::size_t kSafetyIoIn = 112;         // 2 x uint8 (V4.6)
inline constexpr std::size_t kSafetyIoOut = 114;        // 2 x uint8 (V4.6)
inline constexpr std::size_t kQTarget = 192;            // double[6] [deg]
inline constexpr std::size_t kQdTarget = 240;           // double[6] [deg/s]
inline constexpr std::size_t kQddTarget = 288;          // double[6] [deg/s^2]
inline constexpr std::size_t kITarget = 336;            // double[6]
inline constexpr std::size_t kMTarget = 384;            // double[6]
inline constexpr std::size_t kQActual = 432;            // double[6] [deg]
inline constexpr std::size_t kQdActual = 480;           // double[6] [deg/s]
inline constexpr std::size_t kIActual = 528;            // double[6]
inline constexpr std::size_t kActualTcpForce = 576;     // double[6]
inline constexpr std::size_t kToolVectorActual = 624;   // double[6] x,y,z [mm], rx,ry,rz [deg]
inline constexpr std::size_t kTcpSpeedActual = 672;     // double[6]
inline constexpr std::size_t kTcpForce = 720;           // double[6]
inline constexpr std::size_t kToolVectorTarget = 768;   // double[6]
inline constexpr std::size_t kTcpSpeedTarget = 816;     // double[6]
inline constexpr std::size_t kMotorTemperatures = 864;  // double[6]
inline constexpr std::size_t kJointModes = 912;         // double[6], 8 position, 10 torque
inline constexpr std::size_t kVActual = 960;            // double[6]
inline constexpr std::size_t kHandType = 1008;          // uint8[4]
inline constexpr std::size_t kUser = 1012;              // uint8
inline constexpr std::size_t kTool = 1013;              // uint8
inline constexpr std::size_t kRunQueuedCmd = 1014;      // uint8
inline constexpr std::size_t kPauseCmdFlag = 1015;      // uint8
inline constexpr std::size_t kVelocityRatio = 1016;     // uint8
inline constexpr std::size_t kAccelerationRatio = 1017;
inline constexpr std::size_t kXyzVelocityRatio = 1019;
inline constexpr std::size_t kRVelocityRatio = 1020;
inline constexpr std::size_t kXyzAccelerationRatio = 1021;
inline constexpr std::size_t kRAccelerationRatio = 1022;
inline constexpr std::size_t kBrakeStatus = 1025;       // uint8, bit5 = J1 ... bit0 = J6
inline constexpr std::size_t kEnableStatus = 1026;      // uint8
inline constexpr std::size_t kDragStatus = 1027;        // uint8
inline constexpr std::size_t kRunningStatus = 1028;     // uint8
inline constexpr std::size_t kErrorStatus = 1029;       // uint8
inline constexpr std::size_t kJogStatus = 1030;         // uint8
inline constexpr std::size_t kRobotType = 1031;         // uint8, 10 = CR10, 120 = CR10A/CR10V2
inline constexpr std::size_t kCollisionState = 1038;    // uint8 (V3: reserved)
inline constexpr std::size_t kCurrentCommandId = 1112;  // uint64 (V3: reserved)
inline constexpr std::size_t kMActual = 1120;           // double[6], actual joint torques
inline constexpr std::size_t kLoad = 1168;              // double [kg]
inline constexpr std::size_t kCenterX = 1176;           // double [mm]
inline constexpr std::size_t kCenterY = 1184;
inline constexpr std::size_t kCenterZ = 1192;
inline constexpr std::size_t kUserFrame = 1200;         // double[6]
inline constexpr std::size_t kToolFrame = 1248;         // double[6]
inline constexpr std::size_t kSixForceValue = 1304;     // double[6]
inline constexpr std::size_t kTargetQuaternion = 1352;  // double[4] qw,qx,qy,qz
inline constexpr std::size_t kActualQuaternion = 1384;  // double[4]
inline constexpr std::size_t kAutoManualMode = 1416;    // uint16 (V3: reserved)
inline constexpr std::size_t kSafetyState = 1420;       // uint8 (V4.6), active-low bits
}  // namespace offset

// Compile-time checks of the layout against the documented key offsets and the frame size.
static_assert(offset::kQTarget + 48 == offset::kQdTarget);
static_assert(offset::kQActual == 432 && offset::kQActual + 48 == offset::kQdActual);
static_assert(offset::kToolVectorActual == 624);
static_assert(offset::kVActual + 48 == offset::kHandType);
static_assert(offset::kCurrentCommandId == 1112 && offset::kMActual == 1120);
static_assert(offset::kMActual + 48 == offset::kLoad);
static_assert(offset::kToolFrame + 48 == 1296);
static_assert(offset::kActualQuaternion + 32 == offset::kAutoManualMode);
static_assert(offset::kSafetyState + 20 == kFrameSize);
static_assert(kFrameSize == 1440);

using Vec6 = std::array<double, 6>;

//! A decoded frame in protocol units (degrees, mm). Reserved bytes are not represented.
struct FeedbackFrame {
  std::uint16_t message_size = kFrameSize;
  std::uint64_t digital_inputs = 0;
  std::uint64_t digital_outputs = 0;
  std::uint64_t robot_mode = 0;    //!< raw RobotMode value (dialect-dependent meaning of 8, 11)
  std::uint64_t timestamp_ms = 0;  //!< Unix time [ms]
  std::uint64_t run_time_ms = 0;
  std::uint64_t test_value = kTestValue;
  double speed_scaling = 0.0;
  double v_main = 0.0;
  double v_robot = 0.0;
  double i_robot = 0.0;
  double program_state = 0.0;
  std::array<std::uint8_t, 2> safety_io_in{};
  std::array<std::uint8_t, 2> safety_io_out{};
  Vec6 q_target_deg{};
  Vec6 qd_target_degps{};
  Vec6 qdd_target_degps2{};
  Vec6 i_target{};
  Vec6 m_target{};
  Vec6 q_actual_deg{};
  Vec6 qd_actual_degps{};
  Vec6 i_actual{};
  Vec6 actual_tcp_force{};
  Vec6 tool_vector_actual{};  //!< x,y,z [mm], rx,ry,rz [deg]
  Vec6 tcp_speed_actual{};
  Vec6 tcp_force{};
  Vec6 tool_vector_target{};
  Vec6 tcp_speed_target{};
  Vec6 motor_temperatures{};
  Vec6 joint_modes{};
  Vec6 v_actual{};
  std::array<std::uint8_t, 4> hand_type{};
  std::uint8_t user = 0;
  std::uint8_t tool = 0;
  std::uint8_t run_queued_cmd = 0;
  std::uint8_t pause_cmd_flag = 0;
  std::uint8_t velocity_ratio = 0;
  std::uint8_t acceleration_ratio = 0;
  std::uint8_t xyz_velocity_ratio = 0;
  std::uint8_t r_velocity_ratio = 0;
  std::uint8_t xyz_acceleration_ratio = 0;
  std::uint8_t r_acceleration_ratio = 0;
  std::uint8_t brake_status = 0;
  std::uint8_t enable_status = 0;
  std::uint8_t drag_status = 0;
  std::uint8_t running_status = 0;
  std::uint8_t error_status = 0;
  std::uint8_t jog_status = 0;
  std::uint8_t robot_type = 0;
  std::uint8_t collision_state = 0;
  std::uint64_t current_command_id = 0;
  Vec6 m_actual{};  //!< actual joint torques
  double load_kg = 0.0;
  double center_x_mm = 0.0;
  double center_y_mm = 0.0;
  double center_z_mm = 0.0;
  Vec6 user_frame{};
  Vec6 tool_frame{};
  Vec6 six_force_value{};
  std::array<double, 4> target_quaternion{};
  std::array<double, 4> actual_quaternion{};
  std::uint16_t auto_manual_mode = 0;
  std::uint8_t safety_state = 0;
};

//! True if `bytes` (at least kFrameSize of them) starts with the two boundary markers.
[[nodiscard]] bool has_frame_markers(const std::uint8_t* bytes) noexcept;

//! Decodes one frame from `bytes` (kFrameSize bytes). Returns false, leaving `out` untouched, if
//! the markers are wrong.
bool decode_frame(const std::uint8_t* bytes, FeedbackFrame& out) noexcept;

//! Encodes `frame` into `bytes` (kFrameSize bytes). Reserved bytes are zero. MessageSize and
//! TestValue are written from the struct (so tests can produce corrupt frames).
void encode_frame(const FeedbackFrame& frame, std::uint8_t* bytes) noexcept;

//! Bytes from a frame's start that prove it is one: MessageSize (0..1) through TestValue (48..55).
inline constexpr std::size_t kFrameMarkerSpan = offset::kTestValue + 8;

//! Finds frames in an arbitrarily chunked byte stream by MessageSize == 1440 and TestValue, with a
//! fixed buffer. Bytes that cannot start a frame are dropped and counted; each loss of alignment
//! counts one resync.
//!
//! A frame is never built from two frames: a frame cut short on the wire (a truncated frame
//! followed by the next one) carries the next frame's markers inside its 1440 bytes. Such a
//! candidate is dropped up to the inner start (counted in truncated()) and the stream resumes
//! there. When a possible inner start lies in the last kFrameMarkerSpan bytes, the frame is held
//! until enough of the following bytes arrived to decide (at most kFrameMarkerSpan more bytes;
//! on a live stream, the next frame), so a frame whose tail merely looks like a frame start is
//! handed out late, never wrongly.
class FrameResync {
 public:
  //! Consumes bytes from [p, end), advancing p, until a complete frame is found (returns true,
  //! `frame` points at kFrameSize bytes valid until the next feed/reset) or p == end (false).
  bool feed(const std::uint8_t*& p, const std::uint8_t* end, const std::uint8_t*& frame) noexcept;

  //! Drops the partial frame (after a reconnect).
  void reset() noexcept;

  [[nodiscard]] std::uint64_t frames() const noexcept { return frames_; }    //!< frames found
  [[nodiscard]] std::uint64_t resyncs() const noexcept { return resyncs_; }  //!< alignment losses
  [[nodiscard]] std::uint64_t dropped_bytes() const noexcept { return dropped_; }
  //! Frame starts dropped because the next frame began inside them (truncated frames).
  [[nodiscard]] std::uint64_t truncated() const noexcept { return truncated_; }

 private:
  void realign() noexcept;
  void drop_front(std::size_t n) noexcept;
  // One frame plus the marker span of the frame after it.
  std::array<std::uint8_t, kFrameSize + kFrameMarkerSpan> buf_{};
  std::size_t len_ = 0;
  bool emitted_ = false;
  bool aligned_ = true;
  std::uint64_t frames_ = 0;
  std::uint64_t resyncs_ = 0;
  std::uint64_t dropped_ = 0;
  std::uint64_t truncated_ = 0;
};

}  // namespace cr10::hal::dobot
