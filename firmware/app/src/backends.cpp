#include "app/backends.hpp"

#include <charconv>
#include <cmath>
#include <string_view>

#include "config/dobot_config.hpp"
#include "hal_codec/joystick_spec.hpp"
#include "hal_host/cr10_plant.hpp"
#include "hal_host/evemu_joystick.hpp"
#include "hal_host/replay_joystick.hpp"
#include "hal_host/scripted_joystick.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "hal_host/sim_tcp_observer.hpp"
#include "hal_host/tracking_joystick.hpp"
#include "hal_linux/canopen_link.hpp"
#include "hal_linux/dobot_tcp_link.hpp"
#include "hal_linux/evdev_joystick.hpp"

namespace cr10::app {
namespace {

bool parse_number(std::string_view text, double& out) {
  const char* b = text.data();
  const char* e = text.data() + text.size();
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

bool set_pattern_key(std::string_view key, std::string_view value, hal::PatternParams& p,
                     std::string& error) {
  if (key == "profile") {
    if (!hal::parse_speed_profile(value, p.speed_profile)) {
      error = "profile must be constant or harmonic";
      return false;
    }
    return true;
  }
  double v = 0.0;
  if (!parse_number(value, v)) {
    error.assign(key).append("=").append(value).append(": not a number");
    return false;
  }
  struct Key {
    std::string_view name;
    double hal::PatternParams::*field;
  };
  static constexpr Key kKeys[] = {
      {"size_x", &hal::PatternParams::size_x},
      {"size_y", &hal::PatternParams::size_y},
      {"period", &hal::PatternParams::period_s},
      {"duration", &hal::PatternParams::duration_s},
      {"delay", &hal::PatternParams::start_delay_s},
      {"ramp", &hal::PatternParams::ramp_s},
      {"peak", &hal::PatternParams::peak_deflection},
      {"stop_fraction", &hal::PatternParams::stop_fraction},
      {"speed_variation", &hal::PatternParams::speed_variation},
      {"tremor", &hal::PatternParams::tremor_rms},
      {"quantization", &hal::PatternParams::quantization},
      {"deadzone", &hal::PatternParams::deadzone},
      {"disconnect_at", &hal::PatternParams::disconnect_at_s},
      {"release_at", &hal::PatternParams::release_deadman_at_s},
      {"stop_at", &hal::PatternParams::press_stop_at_s},
  };
  for (const Key& k : kKeys) {
    if (k.name == key) {
      p.*(k.field) = v;
      return true;
    }
  }
  if (key == "segments") {
    p.segments_per_lap = static_cast<int>(v);
    return true;
  }
  error.assign("unknown pattern key ").append(key).append(" (see --help)");
  return false;
}

bool parse_pattern(std::string_view spec, hal::PatternParams& p, std::string& error) {
  const std::size_t comma = spec.find(',');
  const std::string_view name = spec.substr(0, comma);
  if (!hal::parse_pattern_name(name, p.pattern)) {
    error.assign("unknown pattern ")
        .append(name)
        .append(" (ellipse, figure-eight, sinusoid, line, stop-and-go)");
    return false;
  }
  std::string_view rest =
      comma == std::string_view::npos ? std::string_view{} : spec.substr(comma + 1);
  while (!rest.empty()) {
    const std::size_t c = rest.find(',');
    const std::string_view item = rest.substr(0, c);
    rest = c == std::string_view::npos ? std::string_view{} : rest.substr(c + 1);
    const std::size_t eq = item.find('=');
    if (eq == std::string_view::npos) {
      error.assign(item).append(": expected key=value");
      return false;
    }
    if (!set_pattern_key(item.substr(0, eq), item.substr(eq + 1), p, error)) {
      return false;
    }
  }
  return true;
}

}  // namespace

const char* pattern_spec_help() noexcept {
  return "pattern keys (pattern:NAME,key=value,...):\n"
         "  size_x, size_y     shape size [path units; only the ratio matters]\n"
         "  period             time of one lap [s]\n"
         "  duration, delay    motion length and start delay [s]\n"
         "  peak               stick deflection at the peak speed (0, 1]\n"
         "  profile            constant | harmonic (speed along the shape)\n"
         "  speed_variation    relative slow speed modulation of the operator [0, 0.9]\n"
         "  tremor             RMS tremor per axis [stick units]\n"
         "  quantization       axis resolution [stick units]; deadzone: radial deadzone\n"
         "  release_at, stop_at, disconnect_at   scripted events [s]\n";
}

bool make_joystick(const std::string& spec, const config::TeleopConfig& config, std::uint64_t seed,
                   JoystickSource& out, std::string& error) {
  return make_joystick(spec, config, seed, LinkSource{}, out, error);
}

bool make_joystick(const std::string& spec, const config::TeleopConfig& config, std::uint64_t seed,
                   const LinkSource& link, JoystickSource& out, std::string& error) {
  const std::string_view s = spec;
  if (s.starts_with("operator:")) {
    if (link.observer == nullptr) {
      error = "operator:SHAPE watches the simulated robot: it needs --link sim";
      return false;
    }
    hal::TrackingParams p;
    p.stick_gain_mps = config.core.k_v_mps;  // the operator knows the stick gain
    if (!hal::parse_tracking_spec(s.substr(9), p, error)) {
      return false;
    }
    auto j = std::make_unique<hal::TrackingJoystick>(p, seed, *link.observer);
    if (!j->init(error)) {
      return false;
    }
    out.session_end_s = j->end_s();
    out.observer = link.observer;
    out.joystick = std::move(j);
    return true;
  }
  if (s.starts_with("pattern:")) {
    hal::PatternParams p;
    if (!parse_pattern(s.substr(8), p, error)) {
      return false;
    }
    auto j = std::make_unique<hal::ScriptedJoystick>(p, seed);
    if (!j->init(error)) {
      return false;
    }
    out.session_end_s = j->end_s();
    out.joystick = std::move(j);
    return true;
  }
  if (s.starts_with("session:")) {
    auto j = std::make_unique<hal::ReplayJoystick>(std::string(s.substr(8)));
    if (!j->init(error)) {
      return false;
    }
    out.session_end_s = static_cast<double>(j->last_row_ns()) * 1e-9;
    out.joystick = std::move(j);
    return true;
  }
  const hal::GamepadMapping& mapping = config.gamepad;
  switch (hal::classify_joystick_spec(s)) {
    case hal::JoystickSpecKind::kEvdev: {
      auto j = hal::make_evdev_joystick(s, mapping, error, config.joystick_grab);
      if (j == nullptr || !j->init(error)) {
        return false;
      }
      out.session_end_s = -1.0;
      out.joystick = std::move(j);
      return true;
    }
    case hal::JoystickSpecKind::kEvemu: {
      auto j = hal::make_evemu_joystick(s, mapping, error);
      if (j == nullptr || !j->init(error)) {
        return false;
      }
      const auto* e = static_cast<const hal::EvemuJoystick*>(j.get());
      out.session_end_s = static_cast<double>(e->duration_ns()) * 1e-9;
      out.joystick = std::move(j);
      return true;
    }
    case hal::JoystickSpecKind::kOther:
      break;
  }
  error =
      "unknown joystick source (pattern:NAME, operator:SHAPE, session:FILE, evdev:PATH, auto, "
      "evemu:FILE)";
  return false;
}

bool make_link(const std::string& spec, const config::TeleopConfig& config, std::uint64_t seed,
               LinkSource& out, std::string& error) {
  if (spec == "sim") {
    hal::Cr10PlantParams p;
    p.servo_lag_s = config.sim.servo_lag_s;
    p.servo_variation = config.sim.servo_variation;
    p.q_noise_rad = config.sim.q_noise_rad;
    p.qd_noise_radps = config.sim.qd_noise_radps;
    p.tau_noise_nm = config.sim.tau_noise_nm;
    p.seed = seed;
    if (const char* e = p.validate(); e != nullptr) {
      error = std::string("sim: ") + e;
      return false;
    }
    hal::JointArray q0{};
    for (int i = 0; i < control::kJoints; ++i) {
      q0[static_cast<std::size_t>(i)] = config.start_q_rad[i];
    }
    auto link = std::make_unique<hal::SimRobotLink>(config.model, p, q0);
    if (!link->init(error)) {
      return false;
    }
    out.observer = std::make_shared<hal::SimTcpObserver>(*link, config.model);
    out.link = std::move(link);
    out.lockstep = true;
    return true;
  }
  if (spec.rfind("tcp:", 0) == 0) {
    // link.dobot as loaded (validated), with the spec's host and dialect.
    hal::DobotLinkConfig cfg = config.dobot;
    cfg.tick_period_s = config.core.period_s;
    const bool automatic_n = config.dobot_servo_automatic;
    if (!hal::parse_link_spec(spec, cfg, error)) {
      return false;
    }
    config::apply_servo_period_rule(cfg, automatic_n);
    if (!hal::validate(cfg, error)) {
      return false;
    }
    auto link = std::make_unique<hal::DobotTcpLink>(cfg);
    if (!link->init(error)) {
      out.connect_failed = true;  // a run-time failure, not a bad argument
      return false;
    }
    out.link = std::move(link);
    out.lockstep = false;
    return true;
  }
  if (spec.rfind("can:", 0) == 0) {
    hal::canopen::CanopenConfig cfg = config.can;  // link.can as loaded (validated)
    if (spec.size() > 4) {
      cfg.interface = spec.substr(4);  // can:IFACE overrides link.can.interface
    }
    auto link = std::make_unique<hal::CanopenLink>(cfg);
    if (!link->init(error)) {
      out.connect_failed = true;  // a run-time failure, not a bad argument
      return false;
    }
    out.link = std::move(link);
    out.lockstep = false;
    return true;
  }
  error = "unknown link (sim, tcp:HOST[:v3|v4], can:IFACE)";
  return false;
}

}  // namespace cr10::app
