// cr10-teleop: the controller program. Composition root: parses the command line and the
// configuration, builds the joystick and robot-link backends, and runs the control core.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "app/backends.hpp"
#include "app/preflight.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int /*signum*/) {
  g_stop.store(true);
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
  cli.add_option("--mode", mode, "shaping mode: direct | paper | humanized (default: config)")
      ->check(CLI::IsMember({"direct", "paper", "humanized"}));
  cli.add_option("--joystick", joystick_spec,
                 "pattern:NAME[,key=value...] | session:FILE | evdev:PATH | evdev:name=TEXT | "
                 "auto | evemu:FILE")
      ->capture_default_str();
  cli.add_option("--link", link_spec, "sim | tcp:HOST[:v3|v4] | can:IFACE")->capture_default_str();
  cli.add_option("--duration", duration_s,
                 "run length [s]; 0: until the input ends and the arm rests (live input: until "
                 "Ctrl-C)")
      ->check(CLI::Range(0.0, 1e6));
  cli.add_option("--log", log_path, "CSV run log, one row per tick ('-' = stdout)");
  cli.add_option("--seed", seed, "seed of the simulated operator and robot")->capture_default_str();
  cli.add_flag("--realtime", realtime,
               "wall-clock ticks with the real-time set-up (default with --link sim: lockstep, "
               "as fast as possible, deterministic)");
  cli.add_option("--rt-priority", rt_priority, "SCHED_FIFO priority of the tick with --realtime")
      ->check(CLI::Range(1, 99))
      ->capture_default_str();
  cli.add_option("--rt-cpu", rt_cpu, "CPU to pin the tick to with --realtime (-1: any)")
      ->capture_default_str();
  cli.add_flag("--allow-no-rt", allow_no_rt,
               "run a real robot even if the real-time set-up fails (not for production)");
  cli.add_flag("--deterministic", deterministic,
               "do not time the stages (compute_ns = 0): logs are byte-identical per seed");
  bool check = false;
  cli.add_flag("--check", check,
               "preflight: check real-time privileges, kernel, joystick, robot link and "
               "configuration for the other options given, print a table and exit (0 = ready)");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = cli.exit(e);
    return code == 0 ? 0 : 2;  // --help: 0; bad arguments: 2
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
    return report.ok() ? 0 : 1;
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
  }

  std::string error;
  cr10::app::LinkSource link;
  if (!cr10::app::make_link(link_spec, config, seed, link, error)) {
    std::fprintf(stderr, "cr10-teleop: --link %s: %s\n", link_spec.c_str(), error.c_str());
    return 1;
  }
  if (!link.lockstep && !realtime) {
    std::fprintf(stderr, "cr10-teleop: a hardware link runs in real time: --realtime implied\n");
    realtime = true;
  }
  cr10::app::JoystickSource joystick;
  if (!cr10::app::make_joystick(joystick_spec, config, seed, joystick, error)) {
    std::fprintf(stderr, "cr10-teleop: --joystick %s: %s\n", joystick_spec.c_str(), error.c_str());
    return 1;
  }

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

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

  std::fprintf(stdout, "cr10-teleop: mode %s, joystick %s, link %s, period %.1f ms%s\n",
               cr10::control::to_string(config.core.shaping.mode), joystick.joystick->name(),
               link.link->name(), config.core.period_s * 1e3,
               realtime ? ", real time" : ", lockstep");
  const cr10::app::RunSummary summary =
      cr10::app::run_session(config, *joystick.joystick, *link.link, options);
  joystick.joystick->shutdown();
  if (!summary.error.empty()) {
    std::fprintf(stderr, "cr10-teleop: %s\n", summary.error.c_str());
    return 1;
  }
  cr10::app::print_summary(summary, stdout);
  return summary.final_state == cr10::firmware::CoreState::kFault ? 3 : 0;
}
