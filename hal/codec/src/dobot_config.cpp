#include "hal_codec/dobot_config.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "hal_codec/dobot_reply.hpp"

namespace cr10::hal {

double servo_period_s(const DobotLinkConfig& cfg) noexcept {
  return static_cast<double>(cfg.servo_every_n_ticks) * cfg.tick_period_s;
}

bool validate(const DobotLinkConfig& cfg, std::string& error) {
  namespace r = dobot_ranges;
  auto bad = [&error](const char* key, const std::string& why) {
    error = std::string(key) + ": " + why;
    return false;
  };
  auto num = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return std::string(buf);
  };
  auto in = [](double v, FieldRange range) { return in_range(v, range); };
  auto out_of = [&num](double v, FieldRange range, const char* unit) {
    return num(v) + unit + " not in [" + num(range.min) + ", " + num(range.max) + "]" + unit;
  };
  if (cfg.host.empty()) {
    return bad("host", "empty");
  }
  if (!in(cfg.dashboard_port, r::kPort)) {
    return bad("dashboard_port", out_of(cfg.dashboard_port, r::kPort, ""));
  }
  if (cfg.dialect == dobot::Dialect::kV3 && !in(cfg.motion_port, r::kPort)) {
    return bad("motion_port", out_of(cfg.motion_port, r::kPort, ""));
  }
  if (!in(cfg.feedback_port, r::kPort)) {
    return bad("feedback_port", out_of(cfg.feedback_port, r::kPort, ""));
  }
  if (!in(cfg.servo_every_n_ticks, r::kServoEveryNTicks)) {
    return bad("servo_every_n_ticks", out_of(cfg.servo_every_n_ticks, r::kServoEveryNTicks, ""));
  }
  if (!in(cfg.tick_period_s, r::kTickPeriod_s)) {
    return bad("tick_period_s", out_of(cfg.tick_period_s, r::kTickPeriod_s, " s"));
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
  if (!in(cfg.servo_gain, r::kServoGain)) {
    return bad("servo_gain", out_of(cfg.servo_gain, r::kServoGain, ""));
  }
  if (!in(cfg.servo_lookahead, r::kServoLookahead)) {
    return bad("servo_lookahead", out_of(cfg.servo_lookahead, r::kServoLookahead, ""));
  }
  if (!in(cfg.connect_timeout_s, r::kConnectTimeout_s)) {
    return bad("connect_timeout_s", out_of(cfg.connect_timeout_s, r::kConnectTimeout_s, " s"));
  }
  if (!in(cfg.command_timeout_s, r::kCommandTimeout_s)) {
    return bad("command_timeout_s", out_of(cfg.command_timeout_s, r::kCommandTimeout_s, " s"));
  }
  if (!in(cfg.servo_ack_timeout_s, r::kServoAckTimeout_s)) {
    return bad("servo_ack_timeout_s", out_of(cfg.servo_ack_timeout_s, r::kServoAckTimeout_s, " s"));
  }
  if (!in(cfg.enable_timeout_s, r::kEnableTimeout_s)) {
    return bad("enable_timeout_s", out_of(cfg.enable_timeout_s, r::kEnableTimeout_s, " s"));
  }
  if (!in(cfg.reconnect_backoff_min_s, r::kReconnectBackoffMin_s)) {
    return bad("reconnect_backoff_min_s",
               out_of(cfg.reconnect_backoff_min_s, r::kReconnectBackoffMin_s, " s"));
  }
  if (!in(cfg.reconnect_backoff_max_s, r::kReconnectBackoffMax_s)) {
    return bad("reconnect_backoff_max_s",
               out_of(cfg.reconnect_backoff_max_s, r::kReconnectBackoffMax_s, " s"));
  }
  if (cfg.reconnect_backoff_max_s < cfg.reconnect_backoff_min_s) {
    return bad("reconnect_backoff_min_s", "need min <= reconnect_backoff_max_s");
  }
  if (!in(cfg.io_poll_interval_s, r::kIoPollInterval_s)) {
    return bad("io_poll_interval_s", out_of(cfg.io_poll_interval_s, r::kIoPollInterval_s, " s"));
  }
  if (!in(cfg.enable_load_kg, r::kEnableLoad_kg)) {
    return bad("enable_load_kg", out_of(cfg.enable_load_kg, r::kEnableLoad_kg, " kg"));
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
