// cr10-study: the reference paper's evaluation in one command. Runs direct (traditional), paper
// and humanized teleoperation, R repetitions each (the plant's seed differs per repetition, the
// operator input does not), over the motion set, in lockstep on the simulated CR10, two runs in
// parallel; writes the paper's two tables (Markdown and CSV), the per-run metrics and, when
// matplotlib is present, one figure per pattern (tools/plot/plot_study.py).
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "analysis/metrics.hpp"
#include "analysis/motion_set.hpp"
#include "analysis/report.hpp"
#include "analysis/run_log.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"

static_assert(cr10::analysis::kMotionThreshold_mps == cr10::app::kMotionSpeedThreshold_mps);
static_assert(cr10::analysis::kBetaTrim == cr10::app::kBetaTrimFraction);

namespace {

namespace fs = std::filesystem;
using cr10::analysis::MotionSpec;

struct Job {
  const MotionSpec* spec = nullptr;
  cr10::control::ShapingMode mode = cr10::control::ShapingMode::kDirect;
  int rep = 0;
  std::string log_path;
  cr10::analysis::NamedRun run;
  std::string error;
};

// Runs one job; fills job.run or job.error.
void run_job(Job& job, const cr10::config::TeleopConfig& base, const std::string& source_dir,
             std::uint64_t seed) {
  cr10::config::TeleopConfig config = base;
  config.core.shaping.mode = job.mode;
  std::string error;
  cr10::app::LinkSource link;
  if (!cr10::app::make_link("sim", config, seed + static_cast<std::uint64_t>(job.rep), link,
                            error)) {
    job.error = "sim: " + error;
    return;
  }
  cr10::app::JoystickSource joystick;
  const std::string spec = cr10::analysis::resolve_joystick_spec(*job.spec, source_dir);
  if (!cr10::app::make_joystick(spec, config, seed, joystick, error)) {
    job.error = spec + ": " + error;
    return;
  }
  cr10::app::RunOptions options;
  options.session_end_s = joystick.session_end_s;
  options.measure_compute = false;
  options.log_path = job.log_path;
  const cr10::app::RunSummary summary =
      cr10::app::run_session(config, *joystick.joystick, *link.link, options);
  joystick.joystick->shutdown();
  if (!summary.error.empty()) {
    job.error = summary.error;
    return;
  }
  cr10::analysis::RunLog log;
  if (!cr10::analysis::load_run_log(job.log_path, log, error)) {
    job.error = error;
    return;
  }
  cr10::analysis::MetricsOptions mo;
  mo.k_v_mps = config.core.k_v_mps;
  job.run.name = job.log_path;
  job.run.pattern = job.spec->name;
  job.run.mode = cr10::control::to_string(job.mode);
  job.run.rep = job.rep;
  job.run.metrics = cr10::analysis::compute_run_metrics(log, mo);
  if (summary.final_state == cr10::firmware::CoreState::kFault) {
    job.error = "ended in FAULT";
  }
}

bool write_text(const fs::path& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
  out.close();
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App cli{
      "cr10-study: direct vs paper vs humanized teleoperation over the motion set (Ellipse 1-3,\n"
      "Infinity 1-3, Sinusoidal 1-3, Arbitrary 1) on the simulated CR10; writes study.md,\n"
      "study.csv, runs.csv, logs/ and figures/ into --out-dir (docs/evaluation.md)."};
  std::string out_dir = std::string(CR10_BINARY_DIR) + "/study";
  std::string source_dir = CR10_SOURCE_DIR;
  std::string config_path;
  std::string python = "/usr/bin/python3";
  std::string plot_script;
  std::vector<std::string> only;
  int reps = 3;
  int jobs_n = 2;
  bool quick = false;
  bool no_plots = false;
  std::uint64_t seed = 1;
  cli.add_option("--out-dir", out_dir, "output directory")->capture_default_str();
  cli.add_option("--reps", reps, "repetitions per pattern and mode")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cli.add_flag("--quick", quick, "reduced set (Ellipse 1, Infinity 1, Sinusoidal 1), 1 repetition");
  cli.add_option("--patterns", only, "only these pattern ids (ellipse-1, infinity-2, ...)");
  cli.add_option("--jobs,-j", jobs_n, "simulations in parallel")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cli.add_option("--seed", seed, "seed of the operator; the plant of repetition r uses seed + r")
      ->capture_default_str();
  cli.add_option("--config", config_path, "YAML configuration")->check(CLI::ExistingFile);
  cli.add_option("--source-dir", source_dir, "project tree holding data/sessions")
      ->capture_default_str();
  cli.add_flag("--no-plots", no_plots, "do not draw the figures");
  cli.add_option("--python", python, "Python interpreter for the figures")->capture_default_str();
  cli.add_option("--plot-script", plot_script,
                 "figure script (default: <source-dir>/tools/plot/plot_study.py)");
  try {
    cli.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return cli.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "cr10-study: %s (see --help)\n", e.what());
    return 2;
  }
  if (quick) {
    reps = 1;
  }
  if (plot_script.empty()) {
    plot_script = source_dir + "/tools/plot/plot_study.py";
  }

  std::vector<const MotionSpec*> patterns;
  for (const MotionSpec& m : cr10::analysis::paper_motion_set()) {
    bool take = only.empty() ? (!quick || m.quick) : false;
    for (const std::string& id : only) {
      take = take || id == m.id;
    }
    if (take) {
      patterns.push_back(&m);
    }
  }
  if (patterns.empty()) {
    std::fprintf(stderr, "cr10-study: no pattern matches --patterns\n");
    return 2;
  }

  cr10::config::TeleopConfig config;
  try {
    config = config_path.empty() ? cr10::config::default_teleop_config()
                                 : cr10::config::load_teleop_config(config_path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cr10-study: configuration error: %s\n", e.what());
    return 2;
  }
  const fs::path out(out_dir);
  std::error_code ec;
  fs::create_directories(out / "logs", ec);
  if (ec) {
    std::fprintf(stderr, "cr10-study: cannot create '%s': %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }

  const cr10::control::ShapingMode modes[] = {cr10::control::ShapingMode::kDirect,
                                              cr10::control::ShapingMode::kPaper,
                                              cr10::control::ShapingMode::kHumanized};
  std::vector<Job> jobs;
  for (const MotionSpec* p : patterns) {
    for (int r = 0; r < reps; ++r) {
      for (const auto mode : modes) {
        Job j;
        j.spec = p;
        j.mode = mode;
        j.rep = r;
        j.log_path = (out / "logs" /
                      (std::string(p->id) + "-" + cr10::control::to_string(mode) + "-rep" +
                       std::to_string(r) + ".csv"))
                         .string();
        jobs.push_back(std::move(j));
      }
    }
  }

  const auto t0 = std::chrono::steady_clock::now();
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};
  std::mutex print_mutex;
  const auto worker = [&] {
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= jobs.size()) {
        return;
      }
      Job& j = jobs[i];
      run_job(j, config, source_dir, seed);
      const std::size_t d = done.fetch_add(1) + 1;
      const std::lock_guard<std::mutex> lock(print_mutex);
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (j.error.empty()) {
        std::fprintf(stderr, "[%3zu/%zu %5.1f s] %-12s %-9s rep %d: beta %7.4f, T %6.2f s\n", d,
                     jobs.size(), el, j.spec->name, cr10::control::to_string(j.mode), j.rep,
                     j.run.metrics.beta.beta, j.run.metrics.completion_time_s);
      } else {
        std::fprintf(stderr, "[%3zu/%zu %5.1f s] %-12s %-9s rep %d: %s\n", d, jobs.size(), el,
                     j.spec->name, cr10::control::to_string(j.mode), j.rep, j.error.c_str());
      }
    }
  };
  std::vector<std::thread> threads;
  const int n_threads = std::min<int>(jobs_n, static_cast<int>(jobs.size()));
  for (int k = 1; k < n_threads; ++k) {
    threads.emplace_back(worker);
  }
  worker();
  for (std::thread& t : threads) {
    t.join();
  }

  int failures = 0;
  std::vector<cr10::analysis::NamedRun> runs;
  for (const Job& j : jobs) {
    if (!j.error.empty()) {
      ++failures;
      if (j.run.name.empty()) {
        continue;
      }
    }
    runs.push_back(j.run);
  }
  std::vector<std::string> names;
  for (const MotionSpec* p : patterns) {
    names.emplace_back(p->name);
  }
  const std::vector<cr10::analysis::PatternStats> stats = cr10::analysis::summarize(runs, names);

  std::ostringstream md;
  md << "## Study results\n\n"
     << "Simulated CR10 (lockstep, " << config.core.period_s * 1e3 << " ms tick), K_v "
     << config.core.k_v_mps << " m/s, servo lag " << config.sim.servo_lag_s * 1e3 << " ms ± "
     << config.sim.servo_variation * 100.0 << " % per joint, position noise "
     << config.sim.q_noise_rad << " rad; " << reps << " repetition(s) per pattern and mode "
     << "(plant seeds " << seed << ".." << seed + static_cast<std::uint64_t>(reps) - 1
     << ", same operator input); humanized C_ref " << config.core.shaping.curvature_ref
     << " 1/unit, tau_K " << config.core.shaping.tau_k_s << " s.\n\n";
  cr10::analysis::write_study_markdown(md, stats, static_cast<std::size_t>(reps));
  std::ostringstream csv;
  cr10::analysis::write_study_csv(csv, stats);
  std::ostringstream runs_csv;
  cr10::analysis::write_runs_csv(runs_csv, runs);
  if (!write_text(out / "study.csv", csv.str()) || !write_text(out / "runs.csv", runs_csv.str())) {
    std::fprintf(stderr, "cr10-study: cannot write into '%s'\n", out_dir.c_str());
    return 1;
  }

  bool plotted = false;
  if (!no_plots) {
    const std::string probe = "'" + python + "' -c 'import matplotlib' > /dev/null 2>&1";
    if (!fs::exists(plot_script)) {
      std::fprintf(stderr, "cr10-study: no figures: %s not found\n", plot_script.c_str());
    } else if (std::system(probe.c_str()) != 0) {
      std::fprintf(stderr, "cr10-study: no figures: %s has no matplotlib (python3-matplotlib)\n",
                   python.c_str());
    } else {
      std::fprintf(stderr, "cr10-study: drawing the figures\n");
      const std::string cmd = "'" + python + "' '" + plot_script + "' --runs '" +
                              (out / "runs.csv").string() + "' --out-dir '" +
                              (out / "figures").string() + "' --k-v " +
                              std::to_string(config.core.k_v_mps);
      plotted = std::system(cmd.c_str()) == 0;
      if (!plotted) {
        std::fprintf(stderr, "cr10-study: the figure script failed\n");
        ++failures;
      }
    }
  }
  if (plotted) {
    md << "### Figures\n\n";
    for (const MotionSpec* p : patterns) {
      md << "- " << p->name << ": `figures/" << p->id << ".png`\n";
    }
    md << '\n';
  }
  if (!write_text(out / "study.md", md.str())) {
    std::fprintf(stderr, "cr10-study: cannot write study.md\n");
    return 1;
  }
  std::fputs(md.str().c_str(), stdout);
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "cr10-study: %zu runs in %.1f s, %d problem(s); results in %s\n",
               jobs.size(), el, failures, out_dir.c_str());
  return failures > 0 ? 1 : 0;
}
