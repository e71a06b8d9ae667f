#include "config/dobot_config.hpp"

#include <cmath>

namespace cr10::config {

void apply_servo_period_rule(hal::DobotLinkConfig& cfg, bool automatic) noexcept {
  if (!automatic) {
    return;
  }
  // Dobot V3 firmware rejects ServoJ t below 0.02 s (docs/dobot-link.md); V4 takes the tick.
  constexpr double kV3MinServoPeriod_s = 0.02;
  if (cfg.dialect == hal::DobotLinkConfig::kV3 && cfg.tick_period_s > 0.0) {
    cfg.servo_every_n_ticks =
        static_cast<int>(std::ceil(kV3MinServoPeriod_s / cfg.tick_period_s - 1e-9));
  } else {
    cfg.servo_every_n_ticks = 1;
  }
}

hal::DobotLinkConfig load_dobot_link_config(const YAML::Node& link_section,
                                            const std::string& source, double tick_period_s) {
  hal::DobotLinkConfig cfg;
  cfg.tick_period_s = tick_period_s;
  bool automatic = true;
  if (link_section && link_section.IsMap() && link_section["dobot"]) {
    const YamlReader d(link_section["dobot"], "link.dobot", source);
    if (!d.is_map()) {
      d.fail("must be a map");
    }
    cfg.host = d.get_string_or("host", cfg.host);
    const std::string dialect = d.get_choice_or("dialect", {"v3", "v4"}, "v4");
    cfg.dialect = dialect == "v3" ? hal::DobotLinkConfig::kV3 : hal::DobotLinkConfig::kV4;
    cfg.dashboard_port =
        static_cast<int>(d.get_int_or("dashboard_port", 1, 65535, cfg.dashboard_port));
    cfg.motion_port = static_cast<int>(d.get_int_or("motion_port", 1, 65535, cfg.motion_port));
    cfg.feedback_port =
        static_cast<int>(d.get_int_or("feedback_port", 1, 65535, cfg.feedback_port));
    const auto n = d.get_int_or("servo_every_n_ticks", 0, 100, 0);
    automatic = n == 0;
    if (!automatic) {
      cfg.servo_every_n_ticks = static_cast<int>(n);
    }
    cfg.servo_gain = d.get_double_or("servo_gain", {200.0, 1000.0}, cfg.servo_gain);
    cfg.servo_lookahead = d.get_double_or("servo_lookahead", {20.0, 100.0}, cfg.servo_lookahead);
    cfg.connect_timeout_s =
        d.get_double_or("connect_timeout_s", {0.01, 60.0}, cfg.connect_timeout_s);
    cfg.command_timeout_s =
        d.get_double_or("command_timeout_s", {0.01, 60.0}, cfg.command_timeout_s);
    cfg.enable_timeout_s = d.get_double_or("enable_timeout_s", {0.01, 120.0}, cfg.enable_timeout_s);
    cfg.feedback_stale_s = d.get_double_or("feedback_stale_s", {0.016, 5.0}, cfg.feedback_stale_s);
    cfg.reconnect_backoff_min_s =
        d.get_double_or("reconnect_backoff_min_s", {0.001, 60.0}, cfg.reconnect_backoff_min_s);
    cfg.reconnect_backoff_max_s =
        d.get_double_or("reconnect_backoff_max_s", {0.001, 600.0}, cfg.reconnect_backoff_max_s);
    cfg.enable_load_kg = d.get_double_or("enable_load_kg", {-1.0, 20.0}, cfg.enable_load_kg);
    d.finish();
  }
  apply_servo_period_rule(cfg, automatic);
  std::string error;
  if (!hal::validate(cfg, error)) {
    throw ConfigError(source + ": link.dobot." + error);
  }
  return cfg;
}

}  // namespace cr10::config
