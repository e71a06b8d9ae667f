#include "app/preflight.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <net/if.h>
#include <netdb.h>
#include <poll.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>
#include <thread>

#include "app/backends.hpp"
#include "config/dobot_config.hpp"
#include "config/teleop_config.hpp"
#include "hal_codec/dobot_config.hpp"
#include "hal_codec/gamepad_decoder.hpp"
#include "hal_codec/joystick_spec.hpp"
#include "hal_linux/input_devices.hpp"

namespace cr10::app {
namespace {

CheckRow row(std::string name, CheckNeed need, bool ok, std::string detail) {
  CheckRow r;
  r.name = std::move(name);
  r.need = need;
  r.ok = ok;
  r.detail = std::move(detail);
  return r;
}

std::string limit_text(std::int64_t v, bool bytes) {
  if (v < 0) {
    return "unlimited";
  }
  if (bytes) {
    return std::to_string(v / 1024) + " KiB";
  }
  return std::to_string(v);
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

std::string code_text(int code, bool is_axis) {
  if (code < 0) {
    return "none";
  }
  const char* n = hal::gamepad_code_name(code, is_axis);
  return n != nullptr ? std::string(n) : std::to_string(code);
}

std::string mapping_text(const hal::GamepadMapping& m) {
  std::ostringstream s;
  s << "vx=" << code_text(m.axis_vx, true) << (m.invert_vx ? "(inverted)" : "")
    << " vy=" << code_text(m.axis_vy, true) << (m.invert_vy ? "(inverted)" : "")
    << " deadman=" << code_text(m.button_deadman, false);
  if (m.trigger_deadman >= 0) {
    s << "|" << code_text(m.trigger_deadman, true) << ">" << m.trigger_threshold;
  }
  s << " stop=" << code_text(m.button_stop, false)
    << " mode=" << code_text(m.button_mode_cycle, false) << " deadzone=" << m.deadzone
    << (m.deadzone_shape == hal::DeadzoneShape::kRadial ? " radial" : " per-axis");
  return s.str();
}

bool has_button(const hal::InputDeviceDescription& d, int code) {
  return std::any_of(d.buttons.begin(), d.buttons.end(),
                     [code](const hal::InputButtonDescription& b) { return b.code == code; });
}

//! The gamepad row for an evdev spec: the device the backend would pick, and the mapping fit.
CheckRow check_gamepad(const std::string& spec, const hal::GamepadMapping& mapping,
                       const std::string& input_dir) {
  std::string_view s = spec;
  if (s.starts_with("evdev:")) {
    s.remove_prefix(6);
  }
  hal::InputDeviceDescription dev;
  bool found = false;
  std::string searched;
  if (s.starts_with("/")) {
    dev = hal::describe_input_device(std::string(s));
    found = true;
  } else {
    std::string error;
    const std::vector<hal::InputDeviceDescription> all = hal::list_input_devices(input_dir, error);
    if (!error.empty()) {
      return row("joystick", CheckNeed::kRequired, false, input_dir + ": " + error);
    }
    const bool by_name = s.starts_with("name=");
    const std::string want = by_name ? lower(s.substr(5)) : std::string();
    std::size_t unreadable = 0;
    for (const hal::InputDeviceDescription& d : all) {
      if (!d.opened) {
        ++unreadable;
        if (dev.path.empty()) {
          dev = d;  // keep the first open failure for the message
        }
        continue;
      }
      if (d.suitable && (!by_name || lower(d.name).find(want) != std::string::npos)) {
        dev = d;
        found = true;
        break;
      }
    }
    searched = std::to_string(all.size()) + " input device(s) in " + input_dir;
    if (!found) {
      std::string detail = "no suitable gamepad";
      if (by_name) {
        detail += " named '" + std::string(s.substr(5)) + "'";
      }
      detail += " among " + searched;
      if (unreadable > 0) {
        detail += "; " + std::to_string(unreadable) + " could not be opened (" + dev.error + ")";
      }
      detail += "\nplug the pad in, check `cr10-joy --list`";
      return row("joystick", CheckNeed::kRequired, false, detail);
    }
  }
  if (!dev.opened) {
    return row("joystick", CheckNeed::kRequired, false, dev.path + ": " + dev.error);
  }
  std::ostringstream d;
  char ids[32];
  std::snprintf(ids, sizeof ids, "%04x:%04x", static_cast<unsigned>(dev.vendor) & 0xFFFFU,
                static_cast<unsigned>(dev.product) & 0xFFFFU);
  d << dev.path << " '" << dev.name << "' (" << ids << ")\nmapping: " << mapping_text(mapping);
  if (!dev.suitable) {
    d << "\nnot a gamepad: " << dev.reason;
    return row("joystick", CheckNeed::kRequired, false, d.str());
  }
  hal::GamepadDecoder decoder;
  const char* fit = nullptr;
  if (!decoder.configure(mapping, dev.axis_table, &fit)) {
    d << "\nthe mapping does not fit this pad: " << (fit != nullptr ? fit : "?")
      << " (joystick.gamepad in the configuration)";
    return row("joystick", CheckNeed::kRequired, false, d.str());
  }
  const bool deadman_ok =
      (mapping.button_deadman >= 0 && has_button(dev, mapping.button_deadman)) ||
      (mapping.trigger_deadman >= 0 &&
       dev.axis_table[static_cast<std::size_t>(mapping.trigger_deadman)].maximum >
           dev.axis_table[static_cast<std::size_t>(mapping.trigger_deadman)].minimum);
  if (!deadman_ok) {
    d << "\nthe deadman input " << code_text(mapping.button_deadman, false)
      << " is not on this pad (joystick.gamepad.button_deadman / trigger_deadman)";
    return row("joystick", CheckNeed::kRequired, false, d.str());
  }
  if (mapping.button_stop >= 0 && !has_button(dev, mapping.button_stop)) {
    d << "\nwarning: the stop button " << code_text(mapping.button_stop, false)
      << " is not on this pad";
  }
  return row("joystick", CheckNeed::kRequired, true, d.str());
}

CheckRow check_joystick(const PreflightOptions& o, const config::TeleopConfig& config) {
  if (hal::classify_joystick_spec(o.joystick_spec) == hal::JoystickSpecKind::kEvdev) {
    return check_gamepad(o.joystick_spec, config.gamepad, o.input_dir);
  }
  JoystickSource js;
  std::string error;
  if (!make_joystick(o.joystick_spec, config, 1, js, error)) {
    return row("joystick", CheckNeed::kRequired, false, o.joystick_spec + ": " + error);
  }
  std::string detail = std::string(js.joystick->name()) + " opens";
  if (js.session_end_s >= 0.0) {
    char buf[64];
    std::snprintf(buf, sizeof buf, " (%.1f s of input, not a live operator)", js.session_end_s);
    detail += buf;
  }
  js.joystick->shutdown();
  return row("joystick", CheckNeed::kRequired, true, detail);
}

CheckRow check_realtime(const PreflightOptions& o, bool hardware) {
  const CheckNeed need = hardware ? CheckNeed::kRequired : CheckNeed::kAdvisory;
  if (!o.try_realtime) {
    return row("realtime", need, false, "not tried");
  }
  // enter_realtime() changes the calling thread: run it on a throw-away thread, then undo the
  // process-wide memory lock.
  platform::RealtimeReport rep;
  std::thread probe([&rep, &o] { rep = platform::enter_realtime(o.realtime_request); });
  probe.join();
  if (rep.memory_locked) {
    ::munlockall();
  }
  std::string detail = rep.summary();
  if (!rep.messages.empty()) {
    std::string m = rep.messages;
    while (!m.empty() && m.back() == '\n') {
      m.pop_back();
    }
    detail += "\n" + m;
  }
  if (!rep.all_ok()) {
    detail +=
        "\nfix: run as the cr10-teleop service (LimitRTPRIO=95, LimitMEMLOCK=infinity) or give "
        "the user rtprio/memlock in /etc/security/limits.d";
  }
  return row("realtime", need, rep.all_ok(), detail);
}

CheckRow check_rt_limits(const platform::RealtimeCapabilities& caps, int priority) {
  std::ostringstream d;
  d << "RLIMIT_RTPRIO " << limit_text(caps.rtprio_soft, false) << "/"
    << limit_text(caps.rtprio_hard, false) << ", RLIMIT_MEMLOCK "
    << limit_text(caps.memlock_soft, true) << "/" << limit_text(caps.memlock_hard, true)
    << ", CAP_SYS_NICE " << (caps.cap_sys_nice ? "yes" : "no") << ", CAP_IPC_LOCK "
    << (caps.cap_ipc_lock ? "yes" : "no") << ", SCHED_FIFO max "
    << (caps.sched_fifo_possible ? std::to_string(caps.sched_fifo_max) : std::string("none"))
    << ", " << caps.online_cpus << " CPU(s)";
  const bool ok = caps.sched_fifo_possible && caps.sched_fifo_max >= priority &&
                  (caps.memlock_soft < 0 || caps.cap_ipc_lock);
  return row("rt-limits", CheckNeed::kAdvisory, ok, d.str());
}

CheckRow check_kernel(const platform::RealtimeCapabilities& caps) {
  const bool rt = platform::is_preempt_rt_kernel();
  std::string detail = caps.preemption;
  if (!rt) {
    detail +=
        "\na PREEMPT_RT kernel (Debian linux-image-rt-arm64 / -amd64) bounds wake-up "
        "latency; run cr10-jitter under load before trusting this one";
  }
  return row("kernel", CheckNeed::kAdvisory, rt, detail);
}

CheckRow check_isolation(int cpu) {
  std::string isolated;
  std::ifstream f("/sys/devices/system/cpu/isolated");
  std::getline(f, isolated);
  std::string nohz;
  std::ifstream g("/sys/devices/system/cpu/nohz_full");
  std::getline(g, nohz);
  std::string detail = "isolated: " + (isolated.empty() ? std::string("none") : isolated) +
                       ", nohz_full: " + (nohz.empty() || nohz == "(null)" ? "none" : nohz);
  bool ok = !isolated.empty();
  if (cpu >= 0) {
    detail += ", tick CPU " + std::to_string(cpu);
  } else {
    detail += ", tick CPU not pinned (--rt-cpu)";
    ok = false;
  }
  return row("cpu-isolation", CheckNeed::kAdvisory, ok, detail);
}

const char* probe_text(PortProbe p) {
  switch (p) {
    case PortProbe::kOpen:
      return "open";
    case PortProbe::kRefused:
      return "refused";
    case PortProbe::kTimeout:
      return "timeout";
    case PortProbe::kError:
      return "error";
  }
  return "?";
}

void check_link(const PreflightOptions& o, const config::TeleopConfig* config,
                std::vector<CheckRow>& rows) {
  const std::string& spec = o.link_spec;
  if (spec == "sim") {
    rows.push_back(row("link", CheckNeed::kRequired, true,
                       "sim: the simulated CR10 in-process (always reachable)"));
    return;
  }
  if (spec.starts_with("can:")) {
    const std::string iface = spec.substr(4);
    const unsigned idx = iface.empty() ? 0U : ::if_nametoindex(iface.c_str());
    rows.push_back(
        row("link", CheckNeed::kRequired, idx != 0U,
            idx != 0U
                ? "CAN interface " + iface + " present (index " + std::to_string(idx) + ")"
                : "no network interface '" + iface + "' (ip link add / the CAN adapter's driver)"));
    return;
  }
  if (!spec.starts_with("tcp:")) {
    rows.push_back(row("link", CheckNeed::kRequired, false,
                       "unknown link '" + spec + "' (sim, tcp:HOST[:v3|v4], can:IFACE)"));
    return;
  }
  // The ports and dialect cr10-teleop would use: link.dobot as loaded, or the defaults.
  hal::DobotLinkConfig cfg = config != nullptr ? config->dobot : hal::DobotLinkConfig{};
  std::string error;
  if (!hal::parse_link_spec(spec, cfg, error)) {
    rows.push_back(row("link", CheckNeed::kRequired, false, spec + ": " + error));
    return;
  }
  const bool explicit_dialect = spec.ends_with(":v3") || spec.ends_with(":v4");
  std::string m_dash;
  std::string m_fb;
  std::string m_motion;
  const PortProbe dash = probe_tcp_port(cfg.host, cfg.dashboard_port, o.connect_timeout_s, m_dash);
  const PortProbe fb = dash == PortProbe::kOpen
                           ? probe_tcp_port(cfg.host, cfg.feedback_port, o.connect_timeout_s, m_fb)
                           : PortProbe::kError;
  std::ostringstream d;
  d << cfg.host << ": dashboard " << cfg.dashboard_port << " " << probe_text(dash);
  if (dash == PortProbe::kOpen) {
    d << ", feedback " << cfg.feedback_port << " " << probe_text(fb);
  }
  const bool ok = dash == PortProbe::kOpen && fb == PortProbe::kOpen;
  if (dash != PortProbe::kOpen) {
    d << "\n"
      << m_dash
      << "\nthe controller's defaults: LAN1 192.168.5.1, LAN2 192.168.100.1 (docs/deployment.md)";
    if (dash == PortProbe::kRefused) {
      d << "; 29999 takes one client at a time: is DobotStudio or another controller connected?";
    }
  } else if (fb != PortProbe::kOpen) {
    d << "\n" << m_fb << " (the 8 ms feedback port needs controller firmware >= V3.5.2)";
  }
  rows.push_back(row("link", CheckNeed::kRequired, ok, d.str()));
  if (!ok) {
    return;
  }
  // V4 has no listener on 30003; V3 (>= 3.5.2) takes motion there (dobot-protocol reference).
  const PortProbe motion = probe_tcp_port(cfg.host, cfg.motion_port, o.connect_timeout_s, m_motion);
  const auto guessed =
      motion == PortProbe::kOpen ? hal::DobotLinkConfig::kV3 : hal::DobotLinkConfig::kV4;
  const char* guessed_name = guessed == hal::DobotLinkConfig::kV3 ? "V3" : "V4";
  const char* configured_name = cfg.dialect == hal::DobotLinkConfig::kV3 ? "V3" : "V4";
  std::ostringstream dd;
  dd << "motion port " << cfg.motion_port << " " << probe_text(motion) << ": looks like "
     << guessed_name;
  bool dialect_ok = true;
  if (explicit_dialect) {
    dd << ", configured " << configured_name;
    dialect_ok = guessed == cfg.dialect;
    if (!dialect_ok) {
      dd << " (mismatch: check the controller firmware version)";
    }
  } else {
    dd << "; the link defaults to " << configured_name << " (append :v3 or :v4 to --link)";
    dialect_ok = guessed == cfg.dialect;
  }
  rows.push_back(row("dialect", CheckNeed::kAdvisory, dialect_ok, dd.str()));
}

}  // namespace

bool PreflightReport::ok() const noexcept {
  return std::all_of(rows.begin(), rows.end(),
                     [](const CheckRow& r) { return r.ok || r.need == CheckNeed::kAdvisory; });
}

const CheckRow* PreflightReport::find(const std::string& name) const noexcept {
  for (const CheckRow& r : rows) {
    if (r.name == name) {
      return &r;
    }
  }
  return nullptr;
}

void PreflightReport::print(std::FILE* out) const {
  std::fprintf(out, "%-14s %-9s %-6s %s\n", "CHECK", "NEED", "RESULT", "DETAIL");
  for (const CheckRow& r : rows) {
    const char* result = r.ok ? "ok" : (r.need == CheckNeed::kRequired ? "FAIL" : "warn");
    const char* need = r.need == CheckNeed::kRequired ? "required" : "advisory";
    std::string_view rest = r.detail;
    std::size_t nl = rest.find('\n');
    std::fprintf(out, "%-14s %-9s %-6s %.*s\n", r.name.c_str(), need, result,
                 static_cast<int>(rest.substr(0, nl).size()), rest.data());
    while (nl != std::string_view::npos) {
      rest = rest.substr(nl + 1);
      nl = rest.find('\n');
      const std::string_view line = rest.substr(0, nl);
      std::fprintf(out, "%-14s %-9s %-6s %.*s\n", "", "", "", static_cast<int>(line.size()),
                   line.data());
    }
  }
  std::size_t failed = 0;
  std::size_t warned = 0;
  for (const CheckRow& r : rows) {
    if (!r.ok) {
      ++(r.need == CheckNeed::kRequired ? failed : warned);
    }
  }
  if (failed == 0) {
    std::fprintf(out, "preflight: ready (%zu warning(s))\n", warned);
  } else {
    std::fprintf(out, "preflight: NOT READY: %zu required check(s) failed, %zu warning(s)\n",
                 failed, warned);
  }
}

PreflightReport run_preflight(const PreflightOptions& options) {
  PreflightReport report;
  const bool hardware = options.link_spec != "sim";

  config::TeleopConfig config;
  bool config_ok = true;
  try {
    config = options.config_path.empty() ? config::default_teleop_config()
                                         : config::load_teleop_config(options.config_path);
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s valid: mode %s, period %.1f ms, K_v %.3f m/s",
                  options.config_path.empty() ? "built-in defaults" : options.config_path.c_str(),
                  control::to_string(config.core.shaping.mode), config.core.period_s * 1e3,
                  config.core.k_v_mps);
    report.rows.push_back(row("config", CheckNeed::kRequired, true, buf));
  } catch (const std::exception& e) {
    config_ok = false;
    report.rows.push_back(row("config", CheckNeed::kRequired, false, e.what()));
  }

  report.rows.push_back(check_realtime(options, hardware));
  const platform::RealtimeCapabilities caps = platform::probe_realtime();
  report.rows.push_back(check_rt_limits(caps, options.realtime_request.priority));
  report.rows.push_back(check_kernel(caps));
  report.rows.push_back(check_isolation(options.realtime_request.cpu));

  if (config_ok) {
    report.rows.push_back(check_joystick(options, config));
  } else {
    report.rows.push_back(
        row("joystick", CheckNeed::kRequired, false, "not checked: the configuration is invalid"));
  }
  check_link(options, config_ok ? &config : nullptr, report.rows);
  return report;
}

PortProbe probe_tcp_port(const std::string& host, int port, double timeout_s,
                         std::string& message) {
  if (port < 1 || port > 65535 || !std::isfinite(timeout_s) || timeout_s <= 0.0) {
    message = "invalid port or timeout";
    return PortProbe::kError;
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string service = std::to_string(port);
  const int gai = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &res);
  if (gai != 0) {
    message = host + ": " + ::gai_strerror(gai);
    return PortProbe::kError;
  }
  PortProbe result = PortProbe::kError;
  message = host + ":" + service + ": no address";
  const auto timeout_ms = static_cast<int>(std::clamp(timeout_s, 0.001, 30.0) * 1e3);
  for (addrinfo* ai = res; ai != nullptr; ai = ai->ai_next) {
    const int fd =
        ::socket(ai->ai_family, ai->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, ai->ai_protocol);
    if (fd < 0) {
      message = std::string("socket: ") + std::strerror(errno);
      continue;
    }
    int err = 0;
    if (::connect(fd, ai->ai_addr, ai->ai_addrlen) != 0) {
      err = errno;
      if (err == EINPROGRESS) {
        pollfd p{fd, POLLOUT, 0};
        const int n = ::poll(&p, 1, timeout_ms);
        if (n == 0) {
          err = ETIMEDOUT;
        } else if (n < 0) {
          err = errno;
        } else {
          socklen_t len = sizeof err;
          if (::getsockopt(fd, SOL_SOCKET, SO_ERROR, &err, &len) != 0) {
            err = errno;
          }
        }
      }
    }
    ::close(fd);
    if (err == 0) {
      message = host + ":" + service + ": connected";
      result = PortProbe::kOpen;
      break;
    }
    message = host + ":" + service + ": " + std::strerror(err);
    if (err == ECONNREFUSED) {
      result = PortProbe::kRefused;
    } else if (err == ETIMEDOUT) {
      message = host + ":" + service + ": no answer within " + std::to_string(timeout_ms) + " ms";
      result = PortProbe::kTimeout;
    } else {
      result = PortProbe::kError;  // EHOSTUNREACH, ENETUNREACH, ...
    }
  }
  ::freeaddrinfo(res);
  return result;
}

}  // namespace cr10::app
