// cr10-teleop: the controller program. Composition root: parses the command line and the
// configuration, builds the joystick and robot-link backends, and runs the control core.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <sstream>
#include <string>

#include <CLI/CLI.hpp>

#include "app/backends.hpp"
#include "app/preflight.hpp"
#include "app/runner.hpp"
#include "config/argument_checks.hpp"
#include "config/parameters.hpp"
#include "config/teleop_config.hpp"

namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free, "the signal handler needs a lock-free flag");

// SIGINT/SIGTERM: a stop request. The run loop hands it to the core, which stops the arm under
// control before the run ends; a repeated signal is acknowledged and changes nothing.
// Async-signal-safe: a lock-free atomic and write(2) only.
void on_signal(int /*signum*/) {
  static constexpr char kFirst[] =
      "\ncr10-teleop: stop requested: controlled stop of the arm, then exit\n";
  static constexpr char kAgain[] =
      "\ncr10-teleop: stop already in progress: the arm is stopping under control\n";
  const bool again = g_stop.exchange(true);
  const char* msg = again ? kAgain : kFirst;
  const std::size_t n = again ? sizeof(kAgain) - 1 : sizeof(kFirst) - 1;
  const ssize_t w = ::write(STDERR_FILENO, msg, n);
  (void)w;
}

void install_signal_handlers() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  // A closed pipe or terminal is a write error of the log (counted, reported), not a death.
  struct sigaction ign {};
  ign.sa_handler = SIG_IGN;
  sigemptyset(&ign.sa_mask);
  sigaction(SIGPIPE, &ign, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "cr10-teleop: humanized joystick teleoperation of the Dobot CR10.\n"
      "Runs the fixed-tick control core on a joystick source and a robot link, then prints a\n"
      "summary (ticks, overruns, compute time, completion time, beta of the executed path)."};
  std::string config_path;
  std::string mode;
  std::string joystick_spec = "pattern:ellipse";
  std::string link_spec = "sim";
  double duration_s = 0.0;
  std::string log_path;
  std::uint64_t seed = 1;
  bool realtime = false;
  bool allow_no_rt = false;
  bool deterministic = false;
  int rt_priority = 80;
  int rt_cpu = -1;
  cli.add_option("--config", config_path, "YAML configuration (default: built-in defaults)")
      ->check(CLI::ExistingFile);
  cli.add_option("--mode", mode,
                 "shaping mode: direct | paper | humanized | path (default: config)")
      ->check(CLI::IsMember({"direct", "paper", "humanized", "path"}));
  cli.add_option("--joystick", joystick_spec,
                 "pattern:NAME[,key=value...] | session:FILE | evdev:PATH | evdev:name=TEXT | "
                 "auto | evemu:FILE")
      ->capture_default_str();
  cli.add_option("--link", link_spec, "sim | tcp:HOST[:v3|v4] | can:IFACE")->capture_default_str();
  // CLI11's Range lets NaN through and its unsigned conversion wraps "-1": checked as text.
  const CLI::Validator duration_check(
      [](const std::string& s) { return cr10::config::check_number_text(s, 0.0, 1e6); },
      "in [0, 1e6]");
  const CLI::Validator seed_check(cr10::config::check_uint64_text, "in [0, 2^64-1]");
  cli.add_option("--duration", duration_s,
                 "run length [s]; 0: until the input ends and the arm rests (live input: until "
                 "Ctrl-C)")
      ->check(duration_check);
  cli.add_option("--log", log_path, "CSV run log, one row per tick ('-' = stdout)");
  cli.add_option("--seed", seed, "seed of the simulated operator and robot")
      ->check(seed_check)
      ->capture_default_str();
  cli.add_flag("--realtime", realtime,
               "wall-clock ticks with the real-time set-up (default with --link sim: lockstep, "
               "as fast as possible, deterministic)");
  cli.add_option("--rt-priority", rt_priority, "SCHED_FIFO priority of the tick with --realtime")
      ->check(CLI::Range(1, 99))
      ->capture_default_str();
  cli.add_option("--rt-cpu", rt_cpu, "CPU to pin the tick to with --realtime (-1: any)")
      ->check(CLI::Range(-1, 1023))
      ->capture_default_str();
  cli.add_flag("--allow-no-rt", allow_no_rt,
               "run a real robot even if the real-time set-up fails (not for production)");
  cli.add_flag("--deterministic", deterministic,
               "do not time the stages (compute_ns = 0): logs are byte-identical per seed");
  std::string telemetry_spec;
  double telemetry_rate_hz = 0.0;
  bool telemetry_allow_remote = false;
  bool quiet = false;
  cli.add_option("--telemetry", telemetry_spec,
                 "live telemetry for PlotJuggler's UDP server (JSON, one datagram per record): "
                 "udp:PORT (host 127.0.0.1) | udp:HOST:PORT (loopback unless "
                 "--telemetry-allow-remote)");
  const CLI::Validator rate_check(
      [](const std::string& s) { return cr10::config::check_number_text(s, 0.0, 1e4); },
      "in [0, 1e4]");
  cli.add_option("--telemetry-rate", telemetry_rate_hz,
                 "telemetry datagrams per second [Hz] (0: every tick)")
      ->check(rate_check)
      ->capture_default_str();
  cli.add_flag("--telemetry-allow-remote", telemetry_allow_remote,
               "allow --telemetry to a host that is not loopback (plain, unauthenticated UDP)");
  cli.add_flag("--quiet", quiet, "no status line on the terminal during --realtime runs");
  bool check = false;
  cli.add_flag("--check", check,
               "preflight: check real-time privileges, kernel, joystick, robot link and "
               "configuration for the other options given, print a table and the parameters "
               "the configuration sets away from their defaults, and exit (0 = ready)");
  bool print_parameters = false;
  cli.add_flag("--print-parameters", print_parameters,
               "print every configuration parameter (type, default, range, unit, meaning) as the "
               "Markdown of docs/configuration.md and exit");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = cli.exit(e);
    return code == 0 ? 0 : 2;  // --help: 0; bad arguments: 2
  }

  if (print_parameters) {
    std::ostringstream out;
    cr10::config::write_parameter_docs(out);
    std::fputs(out.str().c_str(), stdout);
    return 0;
  }

  if (check) {
    cr10::app::PreflightOptions pre;
    pre.config_path = config_path;
    pre.joystick_spec = joystick_spec;
    pre.link_spec = link_spec;
    pre.realtime_request.priority = rt_priority;
    pre.realtime_request.cpu = rt_cpu;
    const cr10::app::PreflightReport report = cr10::app::run_preflight(pre);
    std::fprintf(stdout, "cr10-teleop preflight: joystick %s, link %s\n", joystick_spec.c_str(),
                 link_spec.c_str());
    report.print(stdout);
    if (!config_path.empty()) {
      // The values this file sets away from the documented defaults (docs/configuration.md);
      // an invalid file is already reported by the table above.
      try {
        std::ostringstream changed;
        cr10::config::write_changed_parameters(changed,
                                               cr10::config::load_teleop_config(config_path));
        const std::string text = changed.str();
        std::fprintf(stdout, "parameters away from their defaults: %s\n%s",
                     text.empty() ? "none" : "", text.c_str());
      } catch (const std::exception&) {
      }
    }
    return report.ok() ? 0 : 1;
  }

  cr10::app::TelemetryOptions telemetry;
  if (!telemetry_spec.empty()) {
    std::string e;
    if (cr10::app::parse_telemetry_spec(telemetry_spec, telemetry_allow_remote, telemetry.target,
                                        e) != cr10::app::TelemetrySpecStatus::kOk) {
      std::fprintf(stderr, "cr10-teleop: --telemetry %s: %s\n", telemetry_spec.c_str(), e.c_str());
      return 2;
    }
    telemetry.rate_hz = telemetry_rate_hz;
  }

  cr10::config::TeleopConfig config;
  try {
    config = config_path.empty() ? cr10::config::default_teleop_config()
                                 : cr10::config::load_teleop_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cr10-teleop: configuration error: %s\n", e.what());
    return 2;
  }
  if (!mode.empty()) {
    (void)cr10::control::parse_shaping_mode(mode, config.core.shaping.mode);
    // The mode from the command line meets the rest of the configuration here (CoreConfig's
    // rules between the tables; the file's own values were checked at load).
    if (const char* why = config.core.validate(); why != nullptr) {
      std::fprintf(stderr, "cr10-teleop: --mode %s: %s\n", mode.c_str(), why);
      return 2;
    }
  }

  std::string error;
  cr10::app::LinkSource link;
  if (!cr10::app::make_link(link_spec, config, seed, link, error)) {
    std::fprintf(stderr, "cr10-teleop: --link %s: %s\n", link_spec.c_str(), error.c_str());
    // README: 1 = run-time failure (the robot did not answer), 2 = bad arguments or configuration
    return link.connect_failed ? 1 : 2;
  }
  if (!link.lockstep && !realtime) {
    std::fprintf(stderr, "cr10-teleop: a hardware link runs in real time: --realtime implied\n");
    realtime = true;
  }
  cr10::app::JoystickSource joystick;
  if (!cr10::app::make_joystick(joystick_spec, config, seed, link, joystick, error)) {
    std::fprintf(stderr, "cr10-teleop: --joystick %s: %s\n", joystick_spec.c_str(), error.c_str());
    return 2;  // a bad spec, an unreadable session or evemu file, no such device
  }

  install_signal_handlers();

  cr10::app::RunOptions options;
  options.duration_s = duration_s;
  options.session_end_s = joystick.session_end_s;
  options.realtime = realtime;
  options.enter_realtime = realtime;
  options.realtime_request.priority = rt_priority;
  options.realtime_request.cpu = rt_cpu;
  options.measure_compute = !deterministic;
  options.log_path = log_path;
  options.stop_flag = &g_stop;
  options.notices = stderr;
  options.telemetry = telemetry;
  // The status line redraws in place: only on a terminal, and only when time is wall time.
  if (realtime && !quiet && ::isatty(STDERR_FILENO) == 1) {
    options.status_line = stderr;
  }
  if (realtime && !link.lockstep && !allow_no_rt) {
    const cr10::platform::RealtimeReport rep =
        cr10::platform::enter_realtime(options.realtime_request);
    if (!rep.all_ok()) {
      std::fprintf(
          stderr, "cr10-teleop: the real-time set-up failed (use --allow-no-rt to run anyway):\n%s",
          rep.messages.c_str());
      return 1;
    }
    options.enter_realtime = false;  // done
  }
  if (joystick.session_end_s < 0.0 && duration_s <= 0.0) {
    std::fprintf(stderr, "cr10-teleop: live input: Ctrl-C stops the arm and ends the run\n");
  }

  // With the run log on stdout, everything else goes to stderr.
  std::FILE* info = log_path == "-" ? stderr : stdout;
  std::fprintf(info, "cr10-teleop: mode %s, joystick %s, link %s, period %.1f ms%s\n",
               cr10::control::to_string(config.core.shaping.mode), joystick.joystick->name(),
               link.link->name(), config.core.period_s * 1e3,
               realtime ? ", real time" : ", lockstep");
  const cr10::app::RunSummary summary =
      cr10::app::run_session(config, *joystick.joystick, *link.link, options);
  // run_session deactivated the link (the robot stopped and disabled); shutdown() joins its I/O
  // threads and closes the transport before the summary is printed.
  joystick.joystick->shutdown();
  link.link->shutdown();
  if (!summary.error.empty()) {
    std::fprintf(stderr, "cr10-teleop: %s\n", summary.error.c_str());
    return 1;
  }
  cr10::app::print_summary(summary, info);
  if (!summary.stop_error.empty()) {
    std::fprintf(stderr, "cr10-teleop: %s\n", summary.stop_error.c_str());
    return 1;
  }
  if (!summary.log_error.empty()) {
    std::fprintf(stderr, "cr10-teleop: run log: %s\n", summary.log_error.c_str());
    return 1;
  }
  return summary.final_state == cr10::firmware::CoreState::kFault ? 3 : 0;
}
