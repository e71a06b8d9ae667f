// cr10-analyze: the metrics of one or many run logs (docs/evaluation.md): completion time, beta
// of the executed TCP path (log-log OLS with R² and N, nonlinear fit as sensitivity), torque-rate
// sums as the paper prints them plus the sum of per-joint RMS, path fidelity, limit activity and
// end-to-end latency. Output: an aligned text table, --csv or --json.
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "analysis/metrics.hpp"
#include "analysis/report.hpp"
#include "analysis/run_log.hpp"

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
  std::vector<cr10::analysis::NamedRun> runs;
  for (const std::string& path : logs) {
    cr10::analysis::RunLog log;
    std::string error;
    if (!cr10::analysis::load_run_log(path, log, error)) {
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
