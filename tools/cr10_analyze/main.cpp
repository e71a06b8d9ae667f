// cr10-analyze: the metrics of one or many run logs (docs/evaluation.md): completion time, beta
// of the executed TCP path (log-log OLS with R² and N, nonlinear fit as sensitivity), torque-rate
// sums as the paper prints them plus the sum of per-joint RMS, path fidelity, limit activity and
// end-to-end latency. Output: an aligned text table, --csv or --json.
//
// SIGINT and SIGTERM stop the reading or the computing within about a second (the analysis asks
// a flag set by the handler) and exit 130 without writing a table.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "analysis/metrics.hpp"
#include "analysis/report.hpp"
#include "analysis/run_log.hpp"

namespace {

constexpr int kExitInterrupted = 130;  // 128 + SIGINT, as a shell reports an interrupted command

// Set by SIGINT/SIGTERM; a lock-free atomic store is async-signal-safe.
std::atomic<bool> g_interrupted{false};
static_assert(std::atomic<bool>::is_always_lock_free);

void on_signal(int /*signum*/) {
  g_interrupted.store(true);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "cr10-analyze: metrics of cr10-teleop / cr10-replay run logs (docs/evaluation.md),\n"
      "one row per log."};
  std::vector<std::string> logs;
  bool csv = false;
  bool json = false;
  cr10::analysis::MetricsOptions mo;
  cli.add_option("logs", logs, "run log CSV files")->required()->check(CLI::ExistingFile);
  cli.add_flag("--csv", csv, "CSV output");
  cli.add_flag("--json", json, "JSON output");
  cli.add_option("--k-v", mo.k_v_mps,
                 "TCP speed per stick unit of the runs [m/s] (intended path for the fidelity)")
      ->check(CLI::Range(1e-6, 2.0))
      ->capture_default_str();
  cli.add_option("--threshold", mo.speed_threshold_mps, "motion speed threshold [m/s]")
      ->check(CLI::Range(1e-6, 1.0))
      ->capture_default_str();
  cli.add_option("--torque-sg-window", mo.torque_sg_window,
                 "Savitzky-Golay window [samples] for dtau/dt (0: central differences)")
      ->check(CLI::Range(0, 101))
      ->capture_default_str();
  cli.footer(
      "Exit codes: 0 done, 1 a log could not be read, 2 bad arguments, 130 interrupted by\n"
      "SIGINT or SIGTERM while reading or computing (stderr names the log and the phase; no\n"
      "table is written).");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "cr10-analyze: %s (see --help)\n", e.what());
    return 2;
  }
  if (csv && json) {
    std::fprintf(stderr, "cr10-analyze: --csv and --json exclude each other\n");
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const cr10::analysis::CancelCheck cancel = cr10::analysis::cancel_on(g_interrupted);
  mo.cancel = cancel;
  const auto interrupted = [&](const char* phase, const std::string& path, std::size_t done) {
    std::fprintf(stderr, "cr10-analyze: interrupted while %s %s (%zu of %zu logs done); no table\n",
                 phase, path.c_str(), done, logs.size());
    return kExitInterrupted;
  };
  std::vector<cr10::analysis::NamedRun> runs;
  for (const std::string& path : logs) {
    cr10::analysis::RunLog log;
    std::string error;
    const cr10::analysis::LogReadResult read =
        cr10::analysis::read_run_log_file(path, log, error, cancel);
    if (read == cr10::analysis::LogReadResult::kCancelled) {
      return interrupted("reading", path, runs.size());
    }
    if (read != cr10::analysis::LogReadResult::kOk) {
      std::fprintf(stderr, "cr10-analyze: %s\n", error.c_str());
      return 1;
    }
    for (const std::string& w : log.warnings) {
      std::fprintf(stderr, "cr10-analyze: warning: %s: %s\n", path.c_str(), w.c_str());
    }
    cr10::analysis::NamedRun run;
    run.name = path;
    run.mode = log.mode;
    run.metrics = cr10::analysis::compute_run_metrics(log, mo);
    if (run.metrics.cancelled) {
      return interrupted("computing the metrics of", path, runs.size());
    }
    runs.push_back(std::move(run));
  }
  if (csv) {
    cr10::analysis::write_runs_csv(std::cout, runs);
  } else if (json) {
    cr10::analysis::write_runs_json(std::cout, runs);
  } else {
    cr10::analysis::write_runs_text(std::cout, runs);
  }
  return 0;
}
