#include "hal_codec/dobot_config.hpp"

#include <cmath>
#include <string>

#include "hal_codec/dobot_reply.hpp"

namespace cr10::hal {

double servo_period_s(const DobotLinkConfig& cfg) noexcept {
  return static_cast<double>(cfg.servo_every_n_ticks) * cfg.tick_period_s;
}

bool validate(const DobotLinkConfig& cfg, std::string& error) {
  auto bad = [&error](const char* key, const std::string& why) {
    error = std::string(key) + ": " + why;
    return false;
  };
  auto in = [](double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; };
  auto port_ok = [](int p) { return p > 0 && p < 65536; };
  if (cfg.host.empty()) {
    return bad("host", "empty");
  }
  if (!port_ok(cfg.dashboard_port)) {
    return bad("dashboard_port", std::to_string(cfg.dashboard_port) + " not in [1, 65535]");
  }
  if (cfg.dialect == dobot::Dialect::kV3 && !port_ok(cfg.motion_port)) {
    return bad("motion_port", std::to_string(cfg.motion_port) + " not in [1, 65535]");
  }
  if (!port_ok(cfg.feedback_port)) {
    return bad("feedback_port", std::to_string(cfg.feedback_port) + " not in [1, 65535]");
  }
  if (cfg.servo_every_n_ticks < 1 || cfg.servo_every_n_ticks > 100) {
    return bad("servo_every_n_ticks", std::to_string(cfg.servo_every_n_ticks) + " not in [1, 100]");
  }
  if (!in(cfg.tick_period_s, 0.001, 0.05)) {
    return bad("tick_period_s", std::to_string(cfg.tick_period_s) + " s not in [0.001, 0.05]");
  }
  // ServoJ `t` range: V3 [0.02, 3600] s; V4 [0.004, 3600] s from V4.6.0 (interface guides).
  const double t = servo_period_s(cfg);
  const double t_min = cfg.dialect == dobot::Dialect::kV3 ? 0.02 : 0.004;
  if (t < t_min - 1e-12) {
    return bad("servo_every_n_ticks",
               "ServoJ t = " + std::to_string(t) + " s is below the " +
                   dobot::to_string(cfg.dialect) + " minimum " + std::to_string(t_min) +
                   " s; send every " +
                   std::to_string(static_cast<int>(std::ceil(t_min / cfg.tick_period_s - 1e-9))) +
                   " ticks or more");
  }
  if (!in(cfg.servo_gain, 200.0, 1000.0)) {
    return bad("servo_gain", std::to_string(cfg.servo_gain) + " not in [200, 1000]");
  }
  if (!in(cfg.servo_lookahead, 20.0, 100.0)) {
    return bad("servo_lookahead", std::to_string(cfg.servo_lookahead) + " not in [20, 100]");
  }
  if (!in(cfg.connect_timeout_s, 1e-3, 60.0)) {
    return bad("connect_timeout_s", "not in (0, 60] s");
  }
  if (!in(cfg.command_timeout_s, 1e-3, 60.0)) {
    return bad("command_timeout_s", "not in (0, 60] s");
  }
  if (!in(cfg.servo_ack_timeout_s, 0.01, 5.0)) {
    return bad("servo_ack_timeout_s",
               std::to_string(cfg.servo_ack_timeout_s) + " s not in [0.01, 5]");
  }
  if (!in(cfg.enable_timeout_s, 1e-3, 120.0)) {
    return bad("enable_timeout_s", "not in (0, 120] s");
  }
  if (!in(cfg.reconnect_backoff_min_s, 1e-3, 60.0) ||
      !in(cfg.reconnect_backoff_max_s, cfg.reconnect_backoff_min_s, 600.0)) {
    return bad("reconnect_backoff_min_s", "need 0 < min <= max <= 600 s");
  }
  if (!in(cfg.io_poll_interval_s, 1e-4, 0.01)) {
    return bad("io_poll_interval_s", "not in [0.0001, 0.01] s");
  }
  if (!std::isfinite(cfg.enable_load_kg) || cfg.enable_load_kg > 100.0) {
    return bad("enable_load_kg", "not finite or above 100 kg");
  }
  return true;
}

bool parse_link_spec(std::string_view spec, DobotLinkConfig& cfg, std::string& error) {
  constexpr std::string_view kPrefix = "tcp:";
  if (spec.substr(0, kPrefix.size()) != kPrefix) {
    error = "link spec '" + std::string(spec) + "': expected tcp:HOST[:v3|v4]";
    return false;
  }
  std::string_view rest = spec.substr(kPrefix.size());
  DobotLinkConfig::Dialect dialect = cfg.dialect;
  const std::size_t colon = rest.rfind(':');
  if (colon != std::string_view::npos) {
    const std::string_view tail = rest.substr(colon + 1);
    if (dobot::iequals(tail, "v3")) {
      dialect = dobot::Dialect::kV3;
    } else if (dobot::iequals(tail, "v4")) {
      dialect = dobot::Dialect::kV4;
    } else {
      error = "link spec '" + std::string(spec) + "': dialect '" + std::string(tail) +
              "' is not v3 or v4";
      return false;
    }
    rest = rest.substr(0, colon);
  }
  if (rest.empty() || rest.find(':') != std::string_view::npos) {
    error = "link spec '" + std::string(spec) + "': missing or malformed host";
    return false;
  }
  cfg.host = std::string(rest);
  cfg.dialect = dialect;
  return true;
}

}  // namespace cr10::hal
