#pragma once
// The Dobot TCP/IP link section of the configuration (`link.dobot`), read into
// hal::DobotLinkConfig. Every key is optional; the defaults are DobotLinkConfig's, and the keys,
// ranges and defaults are the table `link.dobot` (config/parameters.hpp, docs/configuration.md).
//
//   link:
//     dobot:
//       host: 192.168.5.1        # overridden by --link tcp:HOST
//       dialect: v4              # v3 | v4 (overridden by --link tcp:HOST:v3)
//       dashboard_port: 29999
//       motion_port: 30003       # V3 only
//       feedback_port: 30004
//       servo_every_n_ticks: 0   # 0: automatic (fewest ticks for t >= 4 ms on V4, 20 ms on V3)
//       servo_gain: 500          # ServoJ gain [200, 1000]
//       servo_lookahead: 50      # ServoJ lookahead_time / aheadtime [20, 100]
//       connect_timeout_s: 2.0
//       command_timeout_s: 1.0
//       enable_timeout_s: 5.0
//       reconnect_backoff_min_s: 0.1
//       reconnect_backoff_max_s: 2.0
//       enable_load_kg: -1       # >= 0: EnableRobot(load)
//
// load_teleop_config() reads this section at load whichever link the run uses (into
// TeleopConfig::dobot), so its errors (file:line: link.dobot.KEY: reason) come before anything
// runs.
//
// Configuration time only: allocates and throws ConfigError with the key path.
#include "config/yaml_reader.hpp"
#include "hal_codec/dobot_config.hpp"

namespace cr10::config {

//! Reads the map `link.dobot` for a tick of `tick_period_s` [s] and validates it.
//! servo_every_n_ticks = 0 (or absent) picks the smallest N the dialect accepts: `automatic`
//! says so (a --link spec that changes the dialect applies the rule again).
[[nodiscard]] hal::DobotLinkConfig load_dobot_link_config(const YamlReader& section,
                                                          double tick_period_s, bool& automatic);
//! The link's defaults for a tick of `tick_period_s` [s] (no `link.dobot` in the file).
[[nodiscard]] hal::DobotLinkConfig default_dobot_link_config(double tick_period_s);

//! Applies the automatic servo_every_n_ticks rule after the dialect is known (the --link spec
//! may change it): V3 needs ServoJ t >= 0.02 s.
void apply_servo_period_rule(hal::DobotLinkConfig& cfg, bool automatic) noexcept;

}  // namespace cr10::config
