// cr10-replay: replays a recorded session (or any joystick source) through the control core under
// one shaping mode, N repetitions, each on a plant with its own seed (sensor noise and servo lag
// variation differ per repetition; the operator input is the same). One run log per repetition
// and one summary line each (docs/evaluation.md for the metrics).
//
// SIGINT and SIGTERM end a repetition's run with a controlled stop (its log holds the rows up to
// the stop), or stop the reading or computing of its metrics within about a second, and exit 130.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <string>

#include <CLI/CLI.hpp>

#include "analysis/metrics.hpp"
#include "analysis/report.hpp"
#include "analysis/run_log.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/argument_checks.hpp"
#include "config/teleop_config.hpp"

namespace {

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, as a shell reports an interrupted command

// Set by SIGINT/SIGTERM; a lock-free atomic store is async-signal-safe.
std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_signal(int /*signum*/) {
  g_stop.store(true);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "cr10-replay: replays a session through the controller, N repetitions with seeded plant\n"
      "variation, one run log per repetition in --out-dir and a summary line each."};
  std::string session;
  std::string joystick_spec;
  std::string mode;
  std::string link_spec = "sim";
  std::string out_dir = ".";
  std::string config_path;
  std::string name;
  int reps = 1;
  std::uint64_t seed = 1;
  cli.add_option("session", session, "session CSV (t_s,vx,vy,buttons) to replay");
  cli.add_option("--joystick", joystick_spec,
                 "any joystick source instead of a session file (pattern:..., evemu:FILE)");
  cli.add_option("--mode", mode, "direct | paper | humanized | path (default: the configuration's)")
      ->check(CLI::IsMember({"direct", "paper", "humanized", "path"}));
  cli.add_option("--reps,-n", reps, "repetitions")
      ->check(CLI::Range(1, 1000))
      ->capture_default_str();
  cli.add_option("--seed", seed, "seed of the first repetition (repetition r uses seed + r)")
      ->check(CLI::Validator(cr10::config::check_uint64_text, "in [0, 2^64-1]"))
      ->capture_default_str();
  cli.add_option("--link", link_spec, "sim | tcp:HOST[:v3|v4] | can:IFACE")->capture_default_str();
  cli.add_option("--out-dir", out_dir, "directory of the run logs")->capture_default_str();
  cli.add_option("--name", name, "log file prefix (default: the session file name)");
  cli.add_option("--config", config_path, "YAML configuration")->check(CLI::ExistingFile);
  cli.footer(
      "Exit codes: 0 done, 1 run-time failure (link, log), 2 bad arguments or configuration,\n"
      "3 a repetition ended in FAULT, 130 interrupted by SIGINT or SIGTERM (the run of the\n"
      "current repetition ends with a controlled stop and is not analyzed; reading and\n"
      "computing the metrics stop within about a second; stderr says what was interrupted).");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "cr10-replay: %s (see --help)\n", e.what());
    return 2;
  }

  if (session.empty() == joystick_spec.empty()) {
    std::fprintf(stderr, "cr10-replay: give either a session file or --joystick\n");
    return 2;
  }
  if (!session.empty()) {
    if (!std::filesystem::is_regular_file(session)) {
      std::fprintf(stderr, "cr10-replay: session '%s' is not a file\n", session.c_str());
      return 2;
    }
    joystick_spec = "session:" + session;
  }
  if (name.empty()) {
    name = session.empty() ? std::string("replay") : std::filesystem::path(session).stem().string();
  }

  cr10::config::TeleopConfig config;
  try {
    config = config_path.empty() ? cr10::config::default_teleop_config()
                                 : cr10::config::load_teleop_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cr10-replay: configuration error: %s\n", e.what());
    return 2;
  }
  if (!mode.empty()) {
    (void)cr10::control::parse_shaping_mode(mode, config.core.shaping.mode);
  }
  const std::string mode_name = cr10::control::to_string(config.core.shaping.mode);
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) {
    std::fprintf(stderr, "cr10-replay: cannot create '%s': %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);

  cr10::analysis::MetricsOptions mo;
  mo.k_v_mps = config.core.k_v_mps;
  mo.cancel = cr10::analysis::cancel_on(g_stop);
  const auto interrupted = [](const char* what, int r, const std::string& log_path) {
    std::fprintf(stderr, "cr10-replay: interrupted %s repetition %d%s%s\n", what, r,
                 log_path.empty() ? "" : ", log ", log_path.c_str());
    return kExitInterrupted;
  };
  int failures = 0;
  for (int r = 0; r < reps; ++r) {
    if (g_stop.load()) {
      return interrupted("before", r, "");
    }
    const std::uint64_t rep_seed = seed + static_cast<std::uint64_t>(r);
    std::string error;
    cr10::app::LinkSource link;
    if (!cr10::app::make_link(link_spec, config, rep_seed, link, error)) {
      std::fprintf(stderr, "cr10-replay: --link %s: %s\n", link_spec.c_str(), error.c_str());
      return 1;
    }
    // The operator is the same in every repetition: only the plant's seed changes.
    cr10::app::JoystickSource joystick;
    if (!cr10::app::make_joystick(joystick_spec, config, seed, link, joystick, error)) {
      std::fprintf(stderr, "cr10-replay: %s: %s\n", joystick_spec.c_str(), error.c_str());
      return 1;
    }
    if (g_stop.load()) {
      joystick.joystick->shutdown();
      return interrupted("while loading the input of", r, "");
    }
    const std::string log_path = (std::filesystem::path(out_dir) /
                                  (name + "-" + mode_name + "-rep" + std::to_string(r) + ".csv"))
                                     .string();
    cr10::app::RunOptions options;
    options.session_end_s = joystick.session_end_s;
    options.realtime = !link.lockstep;
    options.enter_realtime = !link.lockstep;
    options.measure_compute = link.lockstep ? false : true;
    options.log_path = log_path;
    options.stop_flag = &g_stop;
    const cr10::app::RunSummary summary =
        cr10::app::run_session(config, *joystick.joystick, *link.link, options);
    joystick.joystick->shutdown();
    if (!summary.error.empty()) {
      std::fprintf(stderr, "cr10-replay: repetition %d: %s\n", r, summary.error.c_str());
      return 1;
    }
    if (g_stop.load()) {
      // The run ended with a controlled stop (the log holds the rows up to it): metrics of a
      // cut session would look like those of a whole one, so there are none.
      return interrupted("while running (arm stopped, not analyzed)", r, log_path);
    }
    cr10::analysis::NamedRun run;
    run.name = log_path;
    run.rep = r;
    cr10::analysis::RunLog log;
    const cr10::analysis::LogReadResult read =
        cr10::analysis::read_run_log_file(log_path, log, error, mo.cancel);
    if (read == cr10::analysis::LogReadResult::kCancelled) {
      return interrupted("while reading the log of", r, log_path);
    }
    if (read != cr10::analysis::LogReadResult::kOk) {
      std::fprintf(stderr, "cr10-replay: %s\n", error.c_str());
      return 1;
    }
    run.mode = log.mode;
    run.metrics = cr10::analysis::compute_run_metrics(log, mo);
    if (run.metrics.cancelled) {
      return interrupted("while computing the metrics of", r, log_path);
    }
    std::fprintf(stdout, "rep %d seed %llu: %s%s\n", r, static_cast<unsigned long long>(rep_seed),
                 cr10::analysis::summary_line(run).c_str(),
                 summary.final_state == cr10::firmware::CoreState::kFault ? " [FAULT]" : "");
    std::fflush(stdout);
    if (summary.final_state == cr10::firmware::CoreState::kFault) {
      ++failures;
    }
  }
  return failures > 0 ? 3 : 0;
}
