#include "config/dobot_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

namespace cr10::config {

void apply_servo_period_rule(hal::DobotLinkConfig& cfg, bool automatic) noexcept {
  if (!automatic) {
    return;
  }
  // The smallest N whose ServoJ t = N * tick the firmware accepts: t >= 0.02 s on V3,
  // t >= 0.004 s on V4 (docs/dobot-link.md; hal::validate checks the same bounds).
  constexpr double kV3MinServoPeriod_s = 0.02;
  constexpr double kV4MinServoPeriod_s = 0.004;
  const double t_min_s =
      cfg.dialect == hal::DobotLinkConfig::kV3 ? kV3MinServoPeriod_s : kV4MinServoPeriod_s;
  if (cfg.tick_period_s > 0.0) {
    cfg.servo_every_n_ticks =
        std::max(1, static_cast<int>(std::ceil(t_min_s / cfg.tick_period_s - 1e-9)));
  } else {
    cfg.servo_every_n_ticks = 1;
  }
}

hal::DobotLinkConfig load_dobot_link_config(const YAML::Node& link_section,
                                            const std::string& source, double tick_period_s) {
  hal::DobotLinkConfig cfg;
  cfg.tick_period_s = tick_period_s;
  bool automatic = true;
  std::optional<YamlReader> section;
  if (link_section && link_section.IsMap() && link_section["dobot"]) {
    section.emplace(link_section["dobot"], "link.dobot", source);
    const YamlReader& d = *section;
    // Ranges are the link's own (hal_codec/dobot_config.hpp, dobot_ranges): one declaration.
    namespace r = hal::dobot_ranges;
    const auto range = [](hal::DobotFieldRange f) { return Range{f.min, f.max}; };
    const auto lo_port = static_cast<std::int64_t>(r::kPort.min);
    const auto hi_port = static_cast<std::int64_t>(r::kPort.max);
    if (!d.is_map()) {
      d.fail("must be a map");
    }
    cfg.host = d.get_string_or("host", cfg.host);
    const std::string dialect = d.get_choice_or("dialect", {"v3", "v4"}, "v4");
    cfg.dialect = dialect == "v3" ? hal::DobotLinkConfig::kV3 : hal::DobotLinkConfig::kV4;
    cfg.dashboard_port =
        static_cast<int>(d.get_int_or("dashboard_port", lo_port, hi_port, cfg.dashboard_port));
    cfg.motion_port =
        static_cast<int>(d.get_int_or("motion_port", lo_port, hi_port, cfg.motion_port));
    cfg.feedback_port =
        static_cast<int>(d.get_int_or("feedback_port", lo_port, hi_port, cfg.feedback_port));
    const auto n = d.get_int_or("servo_every_n_ticks", 0,
                                static_cast<std::int64_t>(r::kServoEveryNTicks.max), 0);
    automatic = n == 0;
    if (!automatic) {
      cfg.servo_every_n_ticks = static_cast<int>(n);
    }
    cfg.servo_gain = d.get_double_or("servo_gain", range(r::kServoGain), cfg.servo_gain);
    cfg.servo_lookahead =
        d.get_double_or("servo_lookahead", range(r::kServoLookahead), cfg.servo_lookahead);
    cfg.connect_timeout_s =
        d.get_double_or("connect_timeout_s", range(r::kConnectTimeout_s), cfg.connect_timeout_s);
    cfg.command_timeout_s =
        d.get_double_or("command_timeout_s", range(r::kCommandTimeout_s), cfg.command_timeout_s);
    cfg.enable_timeout_s =
        d.get_double_or("enable_timeout_s", range(r::kEnableTimeout_s), cfg.enable_timeout_s);
    cfg.reconnect_backoff_min_s = d.get_double_or(
        "reconnect_backoff_min_s", range(r::kReconnectBackoffMin_s), cfg.reconnect_backoff_min_s);
    cfg.reconnect_backoff_max_s = d.get_double_or(
        "reconnect_backoff_max_s", range(r::kReconnectBackoffMax_s), cfg.reconnect_backoff_max_s);
    cfg.enable_load_kg =
        d.get_double_or("enable_load_kg", range(r::kEnableLoad_kg), cfg.enable_load_kg);
    d.finish();
    if (cfg.reconnect_backoff_max_s < cfg.reconnect_backoff_min_s) {
      const bool max_given = d.holds("reconnect_backoff_max_s");
      d.fail(max_given ? "is below reconnect_backoff_min_s " +
                             format_number(cfg.reconnect_backoff_min_s) + " s"
                       : "is above reconnect_backoff_max_s " +
                             format_number(cfg.reconnect_backoff_max_s) + " s",
             max_given ? "reconnect_backoff_max_s" : "reconnect_backoff_min_s");
    }
  }
  apply_servo_period_rule(cfg, automatic);
  std::string error;
  if (!hal::validate(cfg, error)) {
    // Messages start with the field name ("reconnect_backoff_min_s: need 0 < min <= max"):
    // reported at the line of a key they name.
    if (section) {
      section->fail_validation(error);
    }
    throw ConfigError((source.empty() ? std::string() : source + ": ") + "link.dobot." + error);
  }
  return cfg;
}

}  // namespace cr10::config
