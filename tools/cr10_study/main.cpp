// cr10-study: the reference paper's evaluation in one command. Runs every shaping mode
// (control::kShapingModes) over the motion set, in lockstep on the simulated CR10, two runs in
// parallel, with one of two operators: `tracking` (default; the closed-loop operator of
// docs/operator-model.md watching the arm and tracing the displayed shape, a grid of speed
// personas, operator and plant seeded seed + r, plus noise-only control runs) or `scripted` (the
// open-loop pattern operators, same input in every repetition, plant seed seed + r). Writes the
// tables (Markdown and CSV), the per-run metrics and, when matplotlib is present, one figure per
// pattern (tools/plot/plot_study.py). docs/evaluation.md.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "analysis/metrics.hpp"
#include "analysis/motion_set.hpp"
#include "analysis/report.hpp"
#include "analysis/run_log.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/argument_checks.hpp"
#include "config/teleop_config.hpp"
#include "hal_host/target_path.hpp"
#include "hal_host/tracking_joystick.hpp"

namespace {

namespace fs = std::filesystem;
using cr10::analysis::MotionSpec;

// Savitzky-Golay frame of the stick's own beta: 41 samples at 8 ms (0.33 s) remove the 8-12 Hz
// tremor (as tests/functional/test_tracking_operator_loop.cpp).
constexpr int kStickSgWindow = 41;
constexpr const char* kNoisePattern = "Noise only";

struct Job {
  std::string pattern;  // motion-set name, or kNoisePattern
  std::string id;       // file-name friendly
  std::string spec;     // joystick spec, paths resolved, persona included
  std::string persona;  // "" for scripted runs
  cr10::control::ShapingMode mode = cr10::control::ShapingMode::kDirect;
  int rep = 0;
  bool tracking = false;
  std::string log_path;
  std::string target_path;  // where to write the displayed target ("" = do not)
  cr10::analysis::NamedRun run;
  std::string error;
};

// The persona's own beta: the logged stick over the steady laps (start and end ramps out).
cr10::estimation::BetaResult stick_beta(const cr10::analysis::RunLog& log,
                                        const cr10::hal::TrackingJoystick& op, double k_v_mps) {
  const cr10::hal::TrackingParams& p = op.params();
  const double t0 = log.t_s.front() + p.start_delay_s + p.ramp_s + 0.5;
  const double t1 = log.t_s.front() + p.start_delay_s + p.ramp_s +
                    op.lap_time_s() * op.target().laps() - p.ramp_s;
  std::vector<double> t;
  std::vector<double> vx;
  std::vector<double> vy;
  for (std::size_t i = 0; i < log.size(); ++i) {
    if (log.t_s[i] >= t0 && log.t_s[i] <= t1) {
      t.push_back(log.t_s[i]);
      vx.push_back(k_v_mps * log.joy_vx[i]);
      vy.push_back(k_v_mps * log.joy_vy[i]);
    }
  }
  cr10::estimation::BetaOptions bo;
  bo.speed_threshold = cr10::estimation::kMotionThreshold_mps;
  bo.sg_window = kStickSgWindow;
  return t.size() > 32 ? cr10::estimation::estimate_beta_from_velocity(t, vx, vy, bo)
                       : cr10::estimation::BetaResult{};
}

// Target error, in-order progress and the persona's beta of a tracking run; writes the target.
void tracking_metrics(Job& job, const cr10::analysis::RunLog& log,
                      const cr10::hal::TrackingJoystick& op, double k_v_mps) {
  const cr10::hal::TargetPath& target = op.target();
  job.run.stick_beta = stick_beta(log, op, k_v_mps);
  const cr10::estimation::MotionWindow& w = job.run.metrics.motion;
  if (!target.valid() || !w.found) {
    return;
  }
  // Every lap of a closed shape is the same curve: one lap is enough for the distance.
  const double span = target.closed() ? target.lap_length_m() : target.total_length_m();
  job.run.target = cr10::analysis::target_error(log.tcp_x_m, log.tcp_y_m, w.first, w.last,
                                                [&target, span](double x, double y) {
                                                  double d = 0.0;
                                                  (void)target.project(x, y, 0.0, span, d);
                                                  return d;
                                                });
  double s = 0.0;
  for (std::size_t i = w.first; i <= w.last; ++i) {
    double d = 0.0;
    s = target.project(log.tcp_x_m[i], log.tcp_y_m[i], s - 0.01, s + 0.05, d);
  }
  job.run.target_progress = s / target.total_length_m();
  if (!job.target_path.empty()) {
    std::ofstream out(job.target_path);
    out << "x_m,y_m\n";
    const double step = 0.001;
    for (double u = 0.0; u <= target.total_length_m() + 0.5 * step; u += step) {
      double x = 0.0;
      double y = 0.0;
      target.point(u, x, y);
      out << x << ',' << y << '\n';
    }
  }
}

// Runs one job; fills job.run or job.error.
void run_job(Job& job, const cr10::config::TeleopConfig& base, std::uint64_t seed) {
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
  const std::string& spec = job.spec;
  // Scripted: the same operator input in every repetition (paired); tracking: its own seed.
  const std::uint64_t op_seed = job.tracking ? seed + static_cast<std::uint64_t>(job.rep) : seed;
  if (!cr10::app::make_joystick(spec, config, op_seed, link, joystick, error)) {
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
  job.run.pattern = job.pattern;
  job.run.persona = job.persona;
  job.run.mode = cr10::control::to_string(job.mode);
  job.run.rep = job.rep;
  job.run.metrics = cr10::analysis::compute_run_metrics(log, mo);
  if (job.tracking) {
    const auto* op = dynamic_cast<const cr10::hal::TrackingJoystick*>(joystick.joystick.get());
    if (op != nullptr) {
      tracking_metrics(job, log, *op, config.core.k_v_mps);
    }
  }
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
      "cr10-study: every shaping mode (direct, paper, humanized, path) over the motion set\n"
      "(Ellipse 1-3, Infinity 1-3, Sinusoidal 1-3, Arbitrary 1) on the simulated CR10, driven by\n"
      "the closed-loop tracking operator (a persona grid, plus noise-only controls) or the\n"
      "scripted one; writes study.md, study.csv, runs.csv, logs/, targets/ and figures/ into\n"
      "--out-dir (docs/evaluation.md)."};
  std::string out_dir = std::string(CR10_BINARY_DIR) + "/study";
  std::string source_dir = CR10_SOURCE_DIR;
  std::string config_path;
  std::string python = "/usr/bin/python3";
  std::string plot_script;
  std::vector<std::string> only;
  std::string operator_kind = "tracking";
  std::vector<std::string> personas = {"constant", "power:-0.33", "power:-0.6"};
  bool no_noise = false;
  int reps = 3;
  int jobs_n = 2;
  bool quick = false;
  bool no_plots = false;
  std::uint64_t seed = 1;
  cli.add_option("--out-dir", out_dir, "output directory")->capture_default_str();
  cli.add_option("--operator", operator_kind,
                 "tracking: closed-loop operator (operator:SHAPE); scripted: open-loop pattern:")
      ->check(CLI::IsMember({"tracking", "scripted"}))
      ->capture_default_str();
  cli.add_option("--personas", personas,
                 "tracking: speed personas (constant, min-jerk, power:BETA with BETA in [-0.6, 0])")
      ->capture_default_str();
  cli.add_flag("--no-noise", no_noise, "tracking: leave out the noise-only control runs");
  cli.add_option("--reps", reps, "repetitions (seeds) per pattern, persona and mode")
      ->check(CLI::Range(1, 100))
      ->capture_default_str();
  cli.add_flag("--quick", quick,
               "reduced set (Ellipse 1, Infinity 1, Sinusoidal 1), 1 repetition; tracking: the "
               "power:-0.33 persona only");
  cli.add_option("--patterns", only, "only these pattern ids (ellipse-1, infinity-2, ...)");
  cli.add_option("--jobs,-j", jobs_n, "simulations in parallel")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  cli.add_option("--seed", seed,
                 "repetition r seeds the plant (and the tracking operator) with seed + r; the "
                 "scripted operator always with seed")
      ->check(CLI::Validator(cr10::config::check_uint64_text, "in [0, 2^64-1]"))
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
  const bool tracking = operator_kind == "tracking";
  if (quick) {
    reps = 1;
    if (tracking) {
      personas = {"power:-0.33"};
    }
  }
  if (tracking) {
    for (const std::string& persona : personas) {
      cr10::hal::TrackingParams probe;
      std::string error;
      if (!cr10::hal::parse_tracking_spec("ellipse,persona=" + persona, probe, error) ||
          !cr10::hal::validate(probe, error)) {
        std::fprintf(stderr, "cr10-study: --personas %s: %s\n", persona.c_str(), error.c_str());
        return 2;
      }
    }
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
  if (!ec) {
    fs::create_directories(out / "targets", ec);
  }
  if (ec) {
    std::fprintf(stderr, "cr10-study: cannot create '%s': %s\n", out_dir.c_str(),
                 ec.message().c_str());
    return 1;
  }

  const auto slug = [](std::string text) {
    for (char& c : text) {
      c = (c == ':' || c == ' ') ? '-' : c;
    }
    return text;
  };
  std::vector<Job> jobs;
  const auto add_jobs = [&](const std::string& pattern, const std::string& id,
                            const std::string& spec, const std::string& persona, bool with_target) {
    for (int r = 0; r < reps; ++r) {
      for (const auto mode : cr10::control::kShapingModes) {
        Job j;
        j.pattern = pattern;
        j.id = id;
        j.spec = spec;
        j.persona = persona;
        j.mode = mode;
        j.rep = r;
        j.tracking = tracking;
        const std::string stem = id + (persona.empty() ? "" : "-" + slug(persona));
        j.log_path =
            (out / "logs" /
             (stem + "-" + cr10::control::to_string(mode) + "-rep" + std::to_string(r) + ".csv"))
                .string();
        if (with_target && r == 0 && mode == cr10::control::kShapingModes.front()) {
          j.target_path = (out / "targets" / (id + ".csv")).string();
        }
        jobs.push_back(std::move(j));
      }
    }
  };
  std::vector<std::string> scripted_only;
  for (const MotionSpec* p : patterns) {
    if (!tracking) {
      add_jobs(p->name, p->id, cr10::analysis::resolve_joystick_spec(*p, source_dir), "", false);
      continue;
    }
    if (std::string_view(p->tracking).empty()) {
      scripted_only.emplace_back(p->name);
      continue;
    }
    for (std::size_t k = 0; k < personas.size(); ++k) {
      const std::string spec =
          cr10::analysis::resolve_spec_path(p->tracking, source_dir) + ",persona=" + personas[k];
      add_jobs(p->name, p->id, spec, personas[k], k == 0);
    }
  }
  if (tracking && !no_noise) {
    add_jobs(kNoisePattern, "noise", "operator:noise", "noise", false);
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
      run_job(j, config, seed);
      const std::size_t d = done.fetch_add(1) + 1;
      const std::lock_guard<std::mutex> lock(print_mutex);
      const double el =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (j.error.empty()) {
        std::fprintf(stderr,
                     "[%3zu/%zu %5.1f s] %-12s %-11s %-9s rep %d: beta %7.4f, T %6.2f s, target "
                     "%5.1f mm\n",
                     d, jobs.size(), el, j.pattern.c_str(), j.persona.c_str(),
                     cr10::control::to_string(j.mode), j.rep, j.run.metrics.beta.beta,
                     j.run.metrics.completion_time_s,
                     j.run.target.ok ? j.run.target.mean_m * 1e3 : 0.0);
      } else {
        std::fprintf(stderr, "[%3zu/%zu %5.1f s] %-12s %-11s %-9s rep %d: %s\n", d, jobs.size(), el,
                     j.pattern.c_str(), j.persona.c_str(), cr10::control::to_string(j.mode), j.rep,
                     j.error.c_str());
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
  const std::vector<cr10::analysis::PatternStats> stats =
      tracking ? cr10::analysis::summarize(runs, names, personas)
               : cr10::analysis::summarize(runs, names);
  const std::vector<cr10::analysis::PatternStats> noise =
      tracking ? cr10::analysis::summarize(runs, {kNoisePattern}, {"noise"})
               : std::vector<cr10::analysis::PatternStats>{};

  std::ostringstream md;
  md << "## Study results (" << operator_kind << " operator)\n\n"
     << "Simulated CR10 (lockstep, " << config.core.period_s * 1e3 << " ms tick), K_v "
     << config.core.k_v_mps << " m/s, servo lag " << config.sim.servo_lag_s * 1e3 << " ms ± "
     << config.sim.servo_variation * 100.0 << " % per joint, position noise "
     << config.sim.q_noise_rad << " rad; " << reps << " repetition(s) per pattern"
     << (tracking ? ", persona" : "") << " and mode (plant seeds " << seed << ".."
     << seed + static_cast<std::uint64_t>(reps) - 1
     << (tracking ? ", the operator seeded alike" : ", same operator input")
     << "); humanized C_ref " << config.core.shaping.curvature_ref << " 1/unit, tau_K "
     << config.core.shaping.tau_k_s << " s.\n\n";
  if (tracking) {
    md << "Operator: `operator:SHAPE` (docs/operator-model.md defaults), shapes and laps of "
          "`analysis/motion_set.cpp`; personas";
    for (const std::string& p : personas) {
      md << " `" << p << '`';
    }
    md << ".";
    if (!scripted_only.empty()) {
      md << " Scripted only (no operator shape):";
      for (const std::string& p : scripted_only) {
        md << ' ' << p;
      }
      md << '.';
    }
    md << "\n\n";
    cr10::analysis::write_tracking_markdown(md, stats, noise, static_cast<std::size_t>(reps));
  } else {
    cr10::analysis::write_study_markdown(md, stats, static_cast<std::size_t>(reps));
  }
  std::vector<cr10::analysis::PatternStats> all_stats = stats;
  all_stats.insert(all_stats.end(), noise.begin(), noise.end());
  std::ostringstream csv;
  cr10::analysis::write_study_csv(csv, all_stats);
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
      const std::string cmd =
          "'" + python + "' '" + plot_script + "' --runs '" + (out / "runs.csv").string() +
          "' --out-dir '" + (out / "figures").string() + "' --targets '" +
          (out / "targets").string() + "' --k-v " + std::to_string(config.core.k_v_mps);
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
