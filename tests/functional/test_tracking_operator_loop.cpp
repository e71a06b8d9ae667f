// Functional tests: the closed-loop simulated operator (operator:SHAPE) driving the whole core
// on the simulated CR10 in lockstep; figures in docs/operator-model.md.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/run_log.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "hal_host/tracking_joystick.hpp"
#include "test_files.hpp"

namespace {

// Savitzky-Golay frame of the stick's beta: 41 samples at 8 ms (0.33 s) remove the 8-12 Hz
// tremor band, as motor studies low-pass hand paths before fitting the power law.
constexpr int kStickSgWindow = 41;

struct LoopRun {
  cr10::analysis::RunLog log;
  cr10::analysis::RunMetrics metrics;
  double target_error_mean_m = 0.0;
  double target_error_max_m = 0.0;
  double progress_m = 0.0;  // how far along the target the executed path got
  double total_m = 0.0;     // target length
  double end_gap_m = 0.0;   // last TCP position to the target's end point
  double max_at_s = 0.0;
  cr10::estimation::BetaResult persona_beta;  // stick input over the steady laps
  bool fault = false;
  cr10::app::RunSummary summary;
};

LoopRun run_loop(const std::string& spec, cr10::control::ShapingMode mode, std::uint64_t seed,
                 const std::string& log_path) {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  config.core.shaping.mode = mode;
  std::string error;
  cr10::app::LinkSource ls;
  const bool linked = cr10::app::make_link("sim", config, seed, ls, error);
  INFO(error);
  REQUIRE(linked);
  cr10::app::JoystickSource js;
  const bool made = cr10::app::make_joystick(spec, config, seed, ls, js, error);
  INFO(error);
  REQUIRE(made);
  cr10::app::RunOptions opt;
  opt.session_end_s = js.session_end_s;
  opt.measure_compute = false;
  opt.log_path = log_path;
  LoopRun r;
  r.summary = cr10::app::run_session(config, *js.joystick, *ls.link, opt);
  REQUIRE(r.summary.error.empty());
  REQUIRE(cr10::analysis::load_run_log(log_path, r.log, error));
  cr10::analysis::MetricsOptions mo;
  mo.k_v_mps = config.core.k_v_mps;
  r.metrics = cr10::analysis::compute_run_metrics(r.log, mo);
  const auto& op = dynamic_cast<const cr10::hal::TrackingJoystick&>(*js.joystick);
  r.fault = r.summary.final_state == cr10::firmware::CoreState::kFault;
  {
    // The persona's own beta: the logged stick input over the laps, ramps left out.
    const double t0 = r.log.t_s.front() + op.params().start_delay_s + op.params().ramp_s + 0.5;
    const double t1 = r.log.t_s.front() + op.params().start_delay_s + op.params().ramp_s +
                      op.lap_time_s() * op.target().laps() - op.params().ramp_s;
    std::vector<double> t;
    std::vector<double> vx;
    std::vector<double> vy;
    for (std::size_t i = 0; i < r.log.size(); ++i) {
      if (r.log.t_s[i] >= t0 && r.log.t_s[i] <= t1) {
        t.push_back(r.log.t_s[i]);
        vx.push_back(config.core.k_v_mps * r.log.joy_vx[i]);
        vy.push_back(config.core.k_v_mps * r.log.joy_vy[i]);
      }
    }
    cr10::estimation::BetaOptions bo;
    bo.speed_threshold = cr10::estimation::kMotionThreshold_mps;
    bo.sg_window = kStickSgWindow;
    if (const char* w = std::getenv("PROBE_SG"))
      bo.sg_window = std::atoi(w);
    if (t.size() > 32) {
      r.persona_beta = cr10::estimation::estimate_beta_from_velocity(t, vx, vy, bo);
    }
  }
  const cr10::hal::TargetPath& target = op.target();
  if (target.valid() && r.metrics.motion.found) {
    double sum = 0.0;
    std::size_t n = 0;
    double s = 0.0;
    for (std::size_t i = r.metrics.motion.first; i <= r.metrics.motion.last; ++i) {
      const double d = target.distance_to(r.log.tcp_x_m[i], r.log.tcp_y_m[i]);
      sum += d;
      ++n;
      if (d > r.target_error_max_m) {
        r.target_error_max_m = d;
        r.max_at_s = r.log.t_s[i];
      }
      double dd = 0.0;
      s = target.project(r.log.tcp_x_m[i], r.log.tcp_y_m[i], s - 0.01, s + 0.05, dd);
    }
    r.target_error_mean_m = sum / static_cast<double>(n);
    r.progress_m = s;
    r.total_m = target.total_length_m();
    double ex = 0.0;
    double ey = 0.0;
    target.point(r.total_m, ex, ey);
    r.end_gap_m = std::hypot(r.log.tcp_x_m.back() - ex, r.log.tcp_y_m.back() - ey);
  }
  return r;
}

using cr10::control::ShapingMode;

std::string slurp(const std::string& path) {
  return cr10::test::slurp(path);
}

}  // namespace

TEST_CASE(
    "in direct mode the tracking operator traces every lap of the 26 x 13 cm ellipse "
    "within 3-15 mm of the target",
    "[operator][loop]") {
  for (const std::uint64_t seed : {1U, 2U, 3U}) {
    const LoopRun r = run_loop("operator:ellipse", ShapingMode::kDirect, seed, "op_ellipse.csv");
    INFO("seed " << seed << ": mean " << r.target_error_mean_m * 1e3 << " mm, max "
                 << r.target_error_max_m * 1e3 << " mm, progress " << r.progress_m << " of "
                 << r.total_m << " m");
    WARN("direct, operator:ellipse, seed " << seed << ": target error mean "
                                           << r.target_error_mean_m * 1e3 << " mm, max "
                                           << r.target_error_max_m * 1e3 << " mm");
    CHECK_FALSE(r.fault);
    CHECK(r.target_error_mean_m >= 0.003);
    CHECK(r.target_error_mean_m <= 0.015);
    CHECK(r.progress_m >= r.total_m - 0.003);  // all three laps, in order
    CHECK(r.end_gap_m < 0.01);                 // back at the start point
  }
}

TEST_CASE("the power:-0.33 persona's own beta is recovered from its logged stick input",
          "[operator][loop][beta]") {
  for (const std::uint64_t seed : {1U, 2U, 3U}) {
    const LoopRun p =
        run_loop("operator:ellipse,persona=power:-0.33", ShapingMode::kDirect, seed, "op_p.csv");
    const LoopRun c = run_loop("operator:ellipse", ShapingMode::kDirect, seed, "op_c.csv");
    WARN("seed " << seed << ": stick beta power:-0.33 " << p.persona_beta.beta << ", constant "
                 << c.persona_beta.beta << "; executed " << p.metrics.beta.beta << " / "
                 << c.metrics.beta.beta);
    REQUIRE(p.persona_beta.ok);
    REQUIRE(c.persona_beta.ok);
    CHECK(p.persona_beta.beta == Approx(-0.33).margin(0.05));
    CHECK(c.persona_beta.beta == Approx(0.0).margin(0.05));  // the estimator is not the source
  }
}

TEST_CASE("noise-only control runs: the operator's noise alone, no shape, and its beta",
          "[operator][loop][noise]") {
  // Maoz et al. (NIPS 2005): noise alone obeys the power law. These are the controls that any
  // beta of a noisy operator is read against (docs/operator-model.md).
  for (const std::uint64_t seed : {1U, 2U, 3U}) {
    for (const ShapingMode mode : {ShapingMode::kDirect, ShapingMode::kHumanized}) {
      const LoopRun r = run_loop("operator:noise", mode, seed, "op_noise.csv");
      WARN("noise-only, " << cr10::control::to_string(mode) << ", seed " << seed << ": stick beta "
                          << r.metrics.beta_input.beta << ", executed beta " << r.metrics.beta.beta
                          << ", moving " << r.metrics.completion_time_s << " s");
      CHECK_FALSE(r.fault);
      REQUIRE(r.metrics.motion.found);
      CHECK(r.metrics.completion_time_s > 8.0);  // the noise moves the arm all along
      CHECK(r.metrics.beta.ok);
      CHECK(r.metrics.beta_input.ok);
      CHECK(std::isfinite(r.metrics.beta.beta));
    }
  }
}

TEST_CASE("closed-loop runs are byte-identical per seed and differ between seeds",
          "[operator][loop][determinism]") {
  const std::string spec = "operator:figure-eight,persona=min-jerk,laps=1,intermittent=0.28";
  (void)run_loop(spec, ShapingMode::kHumanized, 4, "op_det_a.csv");
  (void)run_loop(spec, ShapingMode::kHumanized, 4, "op_det_b.csv");
  (void)run_loop(spec, ShapingMode::kHumanized, 5, "op_det_c.csv");
  const std::string a = slurp("op_det_a.csv");
  REQUIRE(a.size() > 1000);
  CHECK(a == slurp("op_det_b.csv"));
  CHECK(a != slurp("op_det_c.csv"));
}

TEST_CASE("operator:SHAPE needs a link it can watch", "[operator]") {
  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  cr10::app::JoystickSource js;
  std::string error;
  CHECK_FALSE(cr10::app::make_joystick("operator:ellipse", config, 1, js, error));
  CHECK(error.find("--link sim") != std::string::npos);
  cr10::app::LinkSource ls;
  REQUIRE(cr10::app::make_link("sim", config, 1, ls, error));
  CHECK_FALSE(cr10::app::make_joystick("operator:ellipse,bogus=1", config, 1, ls, js, error));
  CHECK(error.find("bogus") != std::string::npos);
  REQUIRE(cr10::app::make_joystick("operator:ellipse", config, 1, ls, js, error));
  CHECK(js.session_end_s > 15.0);
  CHECK(std::string(js.joystick->name()) == "operator:ellipse");
}

// A table of runs for tuning and docs: PROBE_SPECS="spec;spec", PROBE_SEED, PROBE_HUM, PROBE_SG.
TEST_CASE("probe: prints target error and betas of the given specs", "[.probe]") {
  std::vector<std::string> specs;
  const char* env = std::getenv("PROBE_SPECS");
  std::string list = env ? env : "operator:ellipse";
  for (std::size_t a = 0; a <= list.size();) {
    std::size_t b = list.find(';', a);
    if (b == std::string::npos)
      b = list.size();
    specs.push_back(list.substr(a, b - a));
    a = b + 1;
  }
  const bool hum = std::getenv("PROBE_HUM") != nullptr;
  for (const std::string& spec : specs) {
    for (auto mode :
         {cr10::control::ShapingMode::kDirect, cr10::control::ShapingMode::kHumanized}) {
      if (!hum && mode != cr10::control::ShapingMode::kDirect)
        continue;
      const char* seed_env = std::getenv("PROBE_SEED");
      const LoopRun r =
          run_loop(spec, mode, seed_env ? std::strtoull(seed_env, nullptr, 10) : 1, "probe.csv");
      std::printf(
          "%-45s %-9s err mean %.1f max %.1f mm, progress %.3f/%.3f gap %.1f mm at %.2f, beta in "
          "%.3f steady %.3f exec %.3f T %.2f\n",
          spec.c_str(), cr10::control::to_string(mode), r.target_error_mean_m * 1e3,
          r.target_error_max_m * 1e3, r.progress_m, r.total_m, r.end_gap_m * 1e3, r.max_at_s,
          r.metrics.beta_input.beta, r.persona_beta.beta, r.metrics.beta.beta,
          r.metrics.completion_time_s);
    }
  }
}
