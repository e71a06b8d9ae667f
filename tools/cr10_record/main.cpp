// cr10-record: records operator commands from any joystick source to a session CSV
// (docs/session-format.md) at a fixed sample rate with monotonic timestamps. Every row is written
// and flushed as it is taken, so Ctrl-C (SIGINT) or SIGTERM leaves a valid file. With
// --from-tracing it instead converts a human tracing (t_ms x y) into a session.
#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "analysis/tracing_session.hpp"
#include "app/backends.hpp"
#include "config/argument_checks.hpp"
#include "config/teleop_config.hpp"
#include "platform/clock.hpp"
#include "platform/periodic_timer.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;

void on_signal(int /*signum*/) {
  g_stop = 1;
}

int convert_tracing(const std::string& tracing, const std::string& output, double rate_hz,
                    double peak) {
  cr10::analysis::PathSeries path;
  std::string error;
  if (!cr10::analysis::load_tracing(tracing, path, error)) {
    std::fprintf(stderr, "cr10-record: %s\n", error.c_str());
    return 1;
  }
  cr10::analysis::TracingSessionOptions o;
  o.dt_s = 1.0 / rate_hz;
  o.peak_deflection = peak;
  const cr10::analysis::VelocitySeries s = cr10::analysis::tracing_to_session(path, o);
  char comment[512];
  std::snprintf(
      comment, sizeof comment,
      "made by cr10-record --from-tracing from %s\n"
      "positions resampled to %.1f ms, Savitzky-Golay derivative (order 4, %.0f ms), "
      "y flipped,\npeak speed scaled to %.2f stick units, %.1f s fade at both ends",
      std::strrchr(tracing.c_str(), '/') ? std::strrchr(tracing.c_str(), '/') + 1 : tracing.c_str(),
      o.dt_s * 1e3, o.sg_window_s * 1e3, o.peak_deflection, o.ramp_s);
  if (output == "-") {
    cr10::analysis::write_session_csv(std::cout, s, comment);
    return 0;
  }
  std::ofstream out(output);
  if (!out) {
    std::fprintf(stderr, "cr10-record: cannot write '%s'\n", output.c_str());
    return 1;
  }
  cr10::analysis::write_session_csv(out, s, comment);
  out.close();
  if (!out) {
    std::fprintf(stderr, "cr10-record: write error on '%s'\n", output.c_str());
    return 1;
  }
  std::fprintf(stderr, "cr10-record: %zu rows (%.2f s) to %s\n", s.t_s.size(),
               s.t_s.empty() ? 0.0 : s.t_s.back(), output.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "cr10-record: records operator commands to a session CSV (t_s,vx,vy,buttons).\n"
      "Samples the joystick source at a fixed rate on absolute deadlines of the monotonic clock;\n"
      "each row is flushed to disk as it is taken, so Ctrl-C ends the recording cleanly with\n"
      "every row saved. Replay a session with cr10-replay or cr10-teleop --joystick session:FILE."};
  std::string joystick_spec = "auto";
  std::string output;
  std::string config_path;
  std::string tracing;
  double duration_s = 0.0;
  double rate_hz = 125.0;
  double peak = 0.8;
  std::uint64_t seed = 1;
  cli.add_option("--joystick", joystick_spec,
                 "pattern:NAME[,key=value...] | session:FILE | evdev:PATH | evdev:name=TEXT | "
                 "auto | evemu:FILE")
      ->capture_default_str();
  cli.add_option("--output,-o", output, "session CSV to write ('-' = stdout)")->required();
  cli.add_option("--duration", duration_s,
                 "recording length [s]; 0: until Ctrl-C (or the end of a finite source)")
      ->check(CLI::Validator(
          [](const std::string& s) { return cr10::config::check_number_text(s, 0.0, 1e6); },
          "in [0, 1e6]"))
      ->capture_default_str();
  cli.add_option("--rate", rate_hz, "sample rate [Hz]")
      ->check(CLI::Range(1.0, 1000.0))
      ->capture_default_str();
  cli.add_option("--config", config_path, "YAML configuration (gamepad mapping)")
      ->check(CLI::ExistingFile);
  cli.add_option("--seed", seed, "seed of a scripted (pattern:) operator")
      ->check(CLI::Validator(cr10::config::check_uint64_text, "in [0, 2^64-1]"))
      ->capture_default_str();
  cli.add_option("--from-tracing", tracing,
                 "convert a human tracing file (t_ms x y per line) into a session instead of "
                 "recording (uses --rate and --peak)")
      ->check(CLI::ExistingFile);
  cli.add_option("--peak", peak, "with --from-tracing: stick deflection at the peak speed")
      ->check(CLI::Range(0.05, 1.0))
      ->capture_default_str();
  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "cr10-record: %s (see --help)\n", e.what());
    return 2;
  }

  if (!tracing.empty()) {
    try {
      return convert_tracing(tracing, output, rate_hz, peak);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cr10-record: %s\n", e.what());
      return 1;
    }
  }

  cr10::config::TeleopConfig config;
  try {
    config = config_path.empty() ? cr10::config::default_teleop_config()
                                 : cr10::config::load_teleop_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cr10-record: configuration error: %s\n", e.what());
    return 2;
  }
  std::string error;
  cr10::app::JoystickSource source;
  if (!cr10::app::make_joystick(joystick_spec, config, seed, source, error)) {
    std::fprintf(stderr, "cr10-record: --joystick %s: %s\n", joystick_spec.c_str(), error.c_str());
    return 1;
  }
  std::FILE* out = output == "-" ? stdout : std::fopen(output.c_str(), "w");
  if (out == nullptr) {
    std::fprintf(stderr, "cr10-record: cannot open '%s': %s\n", output.c_str(),
                 std::strerror(errno));
    source.joystick->shutdown();
    return 1;
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  const double end_s = duration_s > 0.0              ? duration_s
                       : source.session_end_s >= 0.0 ? source.session_end_s + 0.5
                                                     : -1.0;
  std::fprintf(stderr, "cr10-record: %s at %.0f Hz to %s%s\n", source.joystick->name(), rate_hz,
               output.c_str(), end_s < 0.0 ? " (Ctrl-C ends the recording)" : "");
  std::fprintf(out, "# cr10-record %s, %.1f Hz\nt_s,vx,vy,buttons\n", source.joystick->name(),
               rate_hz);
  std::fflush(out);

  cr10::platform::MonotonicClock clock;
  const auto period_ns = static_cast<std::int64_t>(std::llround(1e9 / rate_hz));
  cr10::platform::PeriodicTimer timer(clock, period_ns);
  const std::int64_t t0_ns = clock.now_ns();
  timer.start(t0_ns);
  std::uint64_t rows = 0;
  std::uint64_t write_errors = 0;
  double last_t_s = -1.0;
  int status = 0;
  while (g_stop == 0) {
    const cr10::platform::TickInfo info = timer.wait_next();
    if (g_stop != 0) {
      break;
    }
    const double t_s = static_cast<double>(info.wake_ns - t0_ns) * 1e-9;
    if (end_s >= 0.0 && t_s > end_s) {
      break;
    }
    cr10::hal::JoystickState st;
    const cr10::hal::DeviceStatus ds = source.joystick->read(info.wake_ns, st);
    if (ds == cr10::hal::DeviceStatus::kNoData || ds == cr10::hal::DeviceStatus::kNotReady) {
      continue;
    }
    if (ds != cr10::hal::DeviceStatus::kOk) {
      std::fprintf(stderr, "cr10-record: the joystick is %s; recording ends\n",
                   ds == cr10::hal::DeviceStatus::kDisconnected ? "disconnected" : "faulted");
      status = 1;
      break;
    }
    if (t_s <= last_t_s) {
      continue;  // keep the session strictly increasing
    }
    last_t_s = t_s;
    if (std::fprintf(out, "%.6f,%.6f,%.6f,%u\n", t_s, static_cast<double>(st.vx),
                     static_cast<double>(st.vy), st.buttons) < 0 ||
        std::fflush(out) != 0) {
      ++write_errors;
    }
    ++rows;
  }
  source.joystick->shutdown();
  if (out != stdout && std::fclose(out) != 0) {
    ++write_errors;
  }
  std::fprintf(stderr, "cr10-record: %llu rows, %.2f s, %llu late samples skipped%s\n",
               static_cast<unsigned long long>(rows), last_t_s < 0.0 ? 0.0 : last_t_s,
               static_cast<unsigned long long>(timer.missed_total()),
               g_stop != 0 ? " (stopped by signal)" : "");
  if (write_errors > 0) {
    std::fprintf(stderr, "cr10-record: %llu write errors\n",
                 static_cast<unsigned long long>(write_errors));
    return 1;
  }
  return status;
}
