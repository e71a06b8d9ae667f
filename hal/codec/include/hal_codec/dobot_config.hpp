#pragma once
// The configuration of a Dobot TCP/IP link (DobotTcpLink), its checks and its `--link` spec:
// next to the codec, so that the configuration loader and the tools read it without linking the
// Linux backend. Ranges from the Dobot TCP/IP Remote Control Interface Guides (V3 2024-01-05,
// V4.5.1 2024-08-15) where they are the controller's.
#include <string>
#include <string_view>

#include "hal_codec/dobot_command.hpp"
#include "hal_codec/field_range.hpp"

namespace cr10::hal {

//! Configuration of a DobotTcpLink. Validated by validate() (called by init()).
struct DobotLinkConfig {
  using Dialect = dobot::Dialect;
  static constexpr Dialect kV3 = Dialect::kV3;
  static constexpr Dialect kV4 = Dialect::kV4;

  std::string host = "192.168.5.1";  //!< controller address (LAN1 default)
  int dashboard_port = 29999;        //!< dashboard (V4: dashboard and motion)
  int motion_port = 30003;           //!< motion commands, V3 only
  int feedback_port = 30004;         //!< 8 ms feedback frames
  Dialect dialect = Dialect::kV4;
  int servo_every_n_ticks = 1;     //!< send a ServoJ every N ticks, [1, 100]
  double tick_period_s = 0.008;    //!< the control tick period [s], [0.001, 0.05]
  double servo_gain = 500.0;       //!< ServoJ `gain`, [200, 1000]
  double servo_lookahead = 50.0;   //!< ServoJ `lookahead_time` (V3) / `aheadtime` (V4), [20, 100]
  double connect_timeout_s = 2.0;  //!< per-socket connect timeout [s], (0, 60]
  //! Per dashboard request reply timeout [s], (0, 60]; also how long an activation waits for a
  //! feedback frame before it reconnects a silent connection. Feedback age is the core's
  //! feedback_timeout_s alone.
  double command_timeout_s = 1.0;
  //! V4: every ServoJ must be acknowledged on 29999 within this [s], [0.01, 5]; else a fault.
  double servo_ack_timeout_s = 0.25;
  double enable_timeout_s = 5.0;         //!< wait for RobotMode ENABLE after EnableRobot() [s]
  double reconnect_backoff_min_s = 0.1;  //!< first reconnect delay [s]
  double reconnect_backoff_max_s = 2.0;  //!< reconnect delay cap (doubles up to it) [s]
  double io_poll_interval_s = 0.001;     //!< I/O thread poll timeout [s], [0.0001, 0.01]
  double enable_load_kg = -1.0;          //!< EnableRobot(load) if >= 0, else EnableRobot() [kg]
};

//! The ranges of DobotLinkConfig's numeric fields, declared once: validate() checks them and the
//! configuration loader (section link.dobot) reads with them.
namespace dobot_ranges {
inline constexpr FieldRange kPort{1.0, 65535.0};
inline constexpr FieldRange kServoEveryNTicks{1.0, 100.0};
inline constexpr FieldRange kTickPeriod_s{0.001, 0.05};
inline constexpr FieldRange kServoGain{200.0, 1000.0};     // ServoJ gain (interface guides)
inline constexpr FieldRange kServoLookahead{20.0, 100.0};  // lookahead_time / aheadtime
inline constexpr FieldRange kConnectTimeout_s{0.01, 60.0};
inline constexpr FieldRange kCommandTimeout_s{0.01, 60.0};
inline constexpr FieldRange kServoAckTimeout_s{0.01, 5.0};
inline constexpr FieldRange kEnableTimeout_s{0.01, 120.0};
inline constexpr FieldRange kReconnectBackoffMin_s{0.001, 60.0};
inline constexpr FieldRange kReconnectBackoffMax_s{0.001, 600.0};
inline constexpr FieldRange kIoPollInterval_s{1e-4, 0.01};
//! EnableRobot(load): the CR10 carries 10 kg; below 0 means EnableRobot() without a load.
inline constexpr FieldRange kEnableLoad_kg{-1.0, 20.0};
}  // namespace dobot_ranges

//! Checks every field's range (dobot_ranges) and the rules between fields (backoff min <= max,
//! the dialect's minimum ServoJ t). Returns false with "key: reason" in `error`.
bool validate(const DobotLinkConfig& cfg, std::string& error);

//! The ServoJ `t` the link sends: servo_every_n_ticks * tick_period_s [s].
[[nodiscard]] double servo_period_s(const DobotLinkConfig& cfg) noexcept;

//! Parses "tcp:HOST", "tcp:HOST:v3" or "tcp:HOST:v4" into cfg.host and cfg.dialect (other fields
//! unchanged). Returns false with a message in `error` on a malformed spec.
bool parse_link_spec(std::string_view spec, DobotLinkConfig& cfg, std::string& error);

}  // namespace cr10::hal
