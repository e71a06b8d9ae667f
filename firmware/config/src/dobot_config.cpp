#include "config/dobot_config.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>

#include "config/parameters.hpp"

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

hal::DobotLinkConfig default_dobot_link_config(double tick_period_s) {
  hal::DobotLinkConfig cfg;
  cfg.tick_period_s = tick_period_s;
  apply_servo_period_rule(cfg, true);
  return cfg;
}

hal::DobotLinkConfig load_dobot_link_config(const YamlReader& d, double tick_period_s,
                                            bool& automatic) {
  hal::DobotLinkConfig cfg;
  cfg.tick_period_s = tick_period_s;
  if (!d.is_map()) {
    d.fail("must be a map");
  }
  // The numbers and the dialect from the table (config/parameters.hpp, link.dobot), with the
  // link's own ranges (hal_codec dobot_ranges); the host and the automatic N here.
  read_parameters(d, dobot_section(), cfg);
  cfg.host = d.get_string_or("host", cfg.host);
  const auto n =
      d.get_int_or("servo_every_n_ticks", 0,
                   static_cast<std::int64_t>(hal::dobot_ranges::kServoEveryNTicks.max), 0);
  automatic = n == 0;
  if (!automatic) {
    cfg.servo_every_n_ticks = static_cast<int>(n);
  }
  d.finish();
  if (cfg.reconnect_backoff_max_s < cfg.reconnect_backoff_min_s) {
    const bool max_given = d.holds("reconnect_backoff_max_s");
    d.fail(max_given ? "is below reconnect_backoff_min_s " +
                           format_number(cfg.reconnect_backoff_min_s) + " s"
                     : "is above reconnect_backoff_max_s " +
                           format_number(cfg.reconnect_backoff_max_s) + " s",
           max_given ? "reconnect_backoff_max_s" : "reconnect_backoff_min_s");
  }
  apply_servo_period_rule(cfg, automatic);
  std::string error;
  if (!hal::validate(cfg, error)) {
    // Messages start with the field name ("servo_every_n_ticks: ..."): reported at the line of
    // a key they name.
    d.fail_validation(error);
  }
  return cfg;
}

}  // namespace cr10::config
