// Functional tests of shaping mode `path` (DESIGN.md 3b): the whole core on the host HAL with the
// simulated CR10 in lockstep (manual clock). Path fidelity and beta from the run log by the
// project's metrics (tools/analysis), the lag bound from the log's path columns, the stops on a
// hand-driven joystick. [.figures] prints the lag-against-beta table of docs/evaluation.md.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "analysis/metrics.hpp"
#include "analysis/motion_set.hpp"
#include "analysis/run_log.hpp"
#include "analysis/tracing_session.hpp"
#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "control/kinematics.hpp"
#include "control/path_shaping.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "manual_joystick.hpp"

namespace {

using cr10::control::ShapingMode;
using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;
namespace hal = cr10::hal;
namespace ctl = cr10::control;

constexpr std::int64_t kPeriodNs = 8'000'000;
constexpr double kPeriodS = 0.008;

using cr10::test::ManualJoystick;

hal::JointArray to_array(const ctl::Vec6& v) {
  hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

ctl::Vec6 to_vec(const hal::JointArray& a) {
  ctl::Vec6 v;
  for (int i = 0; i < 6; ++i) {
    v[i] = a[static_cast<std::size_t>(i)];
  }
  return v;
}

//! The core in `path` mode on a hand-driven joystick and the simulated CR10, ticked by hand.
struct Rig {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  ManualJoystick joy;
  std::unique_ptr<hal::SimRobotLink> link;
  std::unique_ptr<RecordRing> ring = std::make_unique<RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;

  Rig() {
    config.core.startup_release_required = false;
    config.core.shaping.mode = ShapingMode::kPath;
    hal::Cr10PlantParams p;
    p.seed = 7;
    link = std::make_unique<hal::SimRobotLink>(config.model, p, to_array(config.start_q_rad));
    std::string e;
    REQUIRE(link->init(e));
    REQUIRE(cr10::hal::activate_and_wait(*link, e));
    core = std::make_unique<ControlCore>(config.model, config.core, joy, *link, *ring, nullptr);
  }
  const TickRecord& tick() {
    now_ns += kPeriodNs;
    core->tick(now_ns, 0);
    TickRecord r;
    while (ring->try_pop(r)) {
    }
    return core->last_record();
  }
  //! Commanded TCP position in the plane [m].
  [[nodiscard]] std::pair<double, double> tcp_cmd() const {
    const ctl::Pose pose = ctl::tcp_pose(config.model, to_vec(core->last_record().q_cmd_rad));
    return {pose.translation().x(), pose.translation().y()};
  }
};

double qd_norm(const TickRecord& r) {
  double s = 0.0;
  for (double v : r.qd_cmd_radps) {
    s += v * v;
  }
  return std::sqrt(s);
}

//! The log columns this file checks that analysis::RunLog does not load.
struct PathColumns {
  std::vector<std::string> state;
  std::vector<double> lag_m;
  std::vector<double> lag_s;
  std::vector<std::uint32_t> path_flags;
};

PathColumns load_path_columns(const std::string& path) {
  PathColumns c;
  std::ifstream f(path);
  std::string line;
  REQUIRE(std::getline(f, line));
  std::map<std::string, std::size_t> col;
  {
    std::stringstream ss(line);
    std::string name;
    for (std::size_t i = 0; std::getline(ss, name, ','); ++i) {
      col[name] = i;
    }
  }
  for (const char* n : {"state", "lag_m", "lag_s", "path_flags"}) {
    REQUIRE(col.count(n) == 1);
  }
  while (std::getline(f, line)) {
    std::vector<std::string> v;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) {
      v.push_back(cell);
    }
    REQUIRE(v.size() > col["path_flags"]);
    c.state.push_back(v[col["state"]]);
    c.lag_m.push_back(std::stod(v[col["lag_m"]]));
    c.lag_s.push_back(std::stod(v[col["lag_s"]]));
    c.path_flags.push_back(static_cast<std::uint32_t>(std::stoul(v[col["path_flags"]])));
  }
  return c;
}

struct PathRun {
  cr10::app::RunSummary summary;
  cr10::analysis::RunMetrics metrics;
  std::string log;
};

//! One scripted session through the same path as cr10-teleop (app::run_session, --link sim),
//! metrics as cr10-analyze computes them. lag_m > 0 overrides the lag bounds.
PathRun run_session(const std::string& spec, ShapingMode mode, std::uint64_t seed,
                    const std::string& log, double lag_m = 0.0, double lag_s = 0.0) {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  config.core.shaping.mode = mode;
  if (lag_m > 0.0) {
    config.core.path.lag_max_m = lag_m;
    config.core.path.lag_max_s = lag_s;
  }
  std::string error;
  cr10::app::LinkSource ls;
  REQUIRE(cr10::app::make_link("sim", config, seed, ls, error));
  cr10::app::JoystickSource js;
  REQUIRE(cr10::app::make_joystick(spec, config, seed, ls, js, error));
  cr10::app::RunOptions opt;
  opt.session_end_s = js.session_end_s;
  opt.measure_compute = false;
  opt.log_path = log;
  PathRun r;
  r.log = log;
  r.summary = cr10::app::run_session(config, *js.joystick, *ls.link, opt);
  js.joystick->shutdown();
  REQUIRE(r.summary.error.empty());
  cr10::analysis::RunLog rl;
  REQUIRE(cr10::analysis::load_run_log(log, rl, error));
  cr10::analysis::MetricsOptions mo;
  mo.k_v_mps = config.core.k_v_mps;
  r.metrics = cr10::analysis::compute_run_metrics(rl, mo);
  return r;
}

// The scripted study patterns (hal/host/src/scripted_joystick.cpp), steady and noisy operators.
const std::vector<std::string> kPatterns = {
    "pattern:ellipse,duration=12",
    "pattern:figure-eight,period=6,duration=12",
    "pattern:sinusoid,period=2,duration=6",
    "pattern:ellipse,size_y=0.35,period=3,duration=12,peak=0.6,tremor=0.01,speed_variation=0.1",
    "pattern:figure-eight,size_y=0.4,period=8,duration=16,peak=0.9,tremor=0.02,"
    "speed_variation=0.2",
    "pattern:sinusoid,size_y=0.3,period=2,duration=6,peak=0.9,tremor=0.02,speed_variation=0.2",
    "pattern:line,duration=4",
    "pattern:stop-and-go,duration=8",
};

}  // namespace

TEST_CASE("path mode keeps the operator's path and its lag bound on every tick of every run",
          "[path_mode]") {
  const ctl::PathParams defaults = cr10::config::default_teleop_config().core.path;
  for (const std::string& spec : kPatterns) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const PathRun d = run_session(spec, ShapingMode::kDirect, seed, "path_mode_direct.csv");
      const PathRun p = run_session(spec, ShapingMode::kPath, seed, "path_mode_path.csv");
      INFO(spec << " seed " << seed << ": fidelity mean " << p.metrics.fidelity.mean_m * 1e3
                << " mm (direct " << d.metrics.fidelity.mean_m * 1e3 << "), max "
                << p.metrics.fidelity.max_m * 1e3 << " mm (direct "
                << d.metrics.fidelity.max_m * 1e3 << ")");
      REQUIRE(p.metrics.fidelity.ok);
      REQUIRE(d.metrics.fidelity.ok);
      CHECK(p.summary.final_state != CoreState::kFault);
      CHECK(p.metrics.fidelity.mean_m <= std::max(0.002, d.metrics.fidelity.mean_m + 0.001));
      CHECK(p.metrics.fidelity.max_m <= std::max(0.006, d.metrics.fidelity.max_m + 0.003));

      const PathColumns c = load_path_columns(p.log);
      double worst_m = 0.0;
      double worst_s = 0.0;
      std::size_t active = 0;
      for (std::size_t i = 0; i < c.lag_m.size(); ++i) {
        if (c.state[i] == "ACTIVE") {
          ++active;
        }
        worst_m = std::max(worst_m, c.lag_m[i]);
        // lag_s counts operator-motion time, which stops with the stick; the bound applies to it.
        worst_s = std::max(worst_s, c.lag_s[i]);
        CHECK(c.lag_m[i] >= 0.0);
      }
      INFO("max lag " << worst_m * 1e3 << " mm, " << worst_s << " s");
      CHECK(active > 100);
      CHECK(worst_m > 0.0);  // the columns are written, not zero
      CHECK(worst_m <= defaults.lag_max_m + 1e-9);
      CHECK(worst_s <= defaults.lag_max_s + kPeriodS);  // the log's time resolves one tick
    }
  }
  std::remove("path_mode_direct.csv");
  std::remove("path_mode_path.csv");
}

TEST_CASE("path mode keeps the path on the study's ten patterns, within its lag and time bounds",
          "[path_mode]") {
  // The motion set of cr10-study (analysis::paper_motion_set, scripted operators), 3 seeds each,
  // against direct mode, per pattern as the study's tables give it (means over the seeds): path
  // fidelity mean within max(2 mm, direct's + 1 mm) and max within max(6 mm, direct's + 3 mm),
  // the completion time within lag_max_s + 0.1 s of direct's; the lag bound on every tick of
  // every run. Beta is printed beside humanized's.
  const ctl::PathParams pp = cr10::config::default_teleop_config().core.path;
  std::printf("%-13s %9s %9s %9s %9s %9s %8s\n", "pattern", "beta dir", "beta hum", "beta path",
              "fid mean", "worst max", "dT [s]");
  for (const cr10::analysis::MotionSpec& m : cr10::analysis::paper_motion_set()) {
    const std::string spec = cr10::analysis::resolve_joystick_spec(m, CR10_SOURCE_DIR);
    double t_direct = 0.0;
    double t_path = 0.0;
    double beta[3] = {0.0, 0.0, 0.0};
    double fid_mean = 0.0;
    double fid_max = 0.0;       // the worst run
    double fid_max_mean = 0.0;  // mean over the runs of each run's max
    double direct_mean = 0.0;
    double direct_max = 0.0;
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const PathRun d = run_session(spec, ShapingMode::kDirect, seed, "path_study_direct.csv");
      const PathRun h = run_session(spec, ShapingMode::kHumanized, seed, "path_study_hum.csv");
      const PathRun p = run_session(spec, ShapingMode::kPath, seed, "path_study_path.csv");
      INFO(m.name << " seed " << seed << ": fidelity mean " << p.metrics.fidelity.mean_m * 1e3
                  << " mm (direct " << d.metrics.fidelity.mean_m * 1e3 << "), max "
                  << p.metrics.fidelity.max_m * 1e3 << " mm (direct "
                  << d.metrics.fidelity.max_m * 1e3 << ")");
      REQUIRE(p.metrics.fidelity.ok);
      REQUIRE(d.metrics.fidelity.ok);
      direct_mean += d.metrics.fidelity.mean_m / 3.0;
      direct_max += d.metrics.fidelity.max_m / 3.0;
      fid_max_mean += p.metrics.fidelity.max_m / 3.0;
      const PathColumns c = load_path_columns(p.log);
      REQUIRE(!c.lag_m.empty());
      for (std::size_t i = 0; i < c.lag_m.size(); ++i) {
        CHECK(c.lag_m[i] >= 0.0);
        CHECK(c.lag_m[i] <= pp.lag_max_m + 1e-9);
        CHECK(c.lag_s[i] <= pp.lag_max_s + kPeriodS);  // the log's time resolves one tick
      }
      t_direct += d.metrics.completion_time_s / 3.0;
      t_path += p.metrics.completion_time_s / 3.0;
      beta[0] += d.metrics.beta.beta / 3.0;
      beta[1] += h.metrics.beta.beta / 3.0;
      beta[2] += p.metrics.beta.beta / 3.0;
      fid_mean += p.metrics.fidelity.mean_m / 3.0;
      fid_max = std::max(fid_max, p.metrics.fidelity.max_m);
    }
    std::printf("%-13s %9.3f %9.3f %9.3f %9.2f %9.2f %8.3f\n", m.name, beta[0], beta[1], beta[2],
                fid_mean * 1e3, fid_max * 1e3, t_path - t_direct);
    INFO(m.name << ": completion time path " << t_path << " s, direct " << t_direct
                << " s; fidelity mean " << fid_mean * 1e3 << " mm (direct " << direct_mean * 1e3
                << "), max " << fid_max_mean * 1e3 << " mm (direct " << direct_max * 1e3 << ")");
    CHECK(fid_mean <= std::max(0.002, direct_mean + 0.001));
    CHECK(fid_max_mean <= std::max(0.006, direct_max + 0.003));
    CHECK(std::abs(t_path - t_direct) <= pp.lag_max_s + 0.1);
  }
  std::fflush(stdout);
  std::remove("path_study_direct.csv");
  std::remove("path_study_hum.csv");
  std::remove("path_study_path.csv");
}

TEST_CASE("centred stick with the deadman held: the arm finishes the buffered lag and stops",
          "[path_mode]") {
  Rig rig;
  rig.joy.buttons = hal::kButtonDeadman;
  for (int i = 0; i < 50; ++i) {
    rig.tick();
  }
  REQUIRE(rig.core->state() == CoreState::kActive);
  const auto p0 = rig.tcp_cmd();
  // A quarter circle at 0.16 m/s: the reference falls behind on the curve.
  constexpr double kW = 2.0;
  for (int k = 0; k < 250; ++k) {
    const double t = kPeriodS * k;
    rig.joy.vx = static_cast<float>(0.8 * std::cos(kW * t));
    rig.joy.vy = static_cast<float>(0.8 * std::sin(kW * t));
    rig.tick();
  }
  const TickRecord at_release = rig.tick();
  const double lag_at_release = at_release.lag_m;
  const double ox = at_release.intended_x_m;
  const double oy = at_release.intended_y_m;
  REQUIRE(lag_at_release > 0.005);
  rig.joy.vx = 0.0F;
  rig.joy.vy = 0.0F;
  // Braking distance of the arm from the speed it had: v^2/(2a) at the shaper's planned
  // deceleration, plus the reaction of the speed tracker and the jerk ramp.
  const ctl::PathParams& pp = rig.config.core.path;
  const double a_b = pp.brake_fraction * pp.accel_max_mps2;
  const double v0 = std::hypot(at_release.cmd_vx_mps, at_release.cmd_vy_mps);
  const double brake_m = v0 * v0 / (2.0 * a_b) + v0 * (pp.tau_v_s + a_b / pp.jerk_max_mps3);
  auto [x_prev, y_prev] = rig.tcp_cmd();
  double travelled = 0.0;
  double a_prev = 0.0;
  double v_prev = v0;
  double max_da = 0.0;
  double max_a = 0.0;
  int still_ticks = 0;
  for (int k = 0; k < 500 && still_ticks < 50; ++k) {
    const TickRecord& r = rig.tick();
    CHECK(r.state == CoreState::kActive);  // the deadman is held: no stop by the state machine
    const auto [x, y] = rig.tcp_cmd();
    const double step = std::hypot(x - x_prev, y - y_prev);
    travelled += step;
    const double v = step / kPeriodS;
    const double a = (v - v_prev) / kPeriodS;
    if (k > 0) {
      max_da = std::max(max_da, std::abs(a - a_prev));
    }
    max_a = std::max(max_a, std::abs(a));
    a_prev = a;
    v_prev = v;
    x_prev = x;
    y_prev = y;
    still_ticks = qd_norm(r) < 1e-6 ? still_ticks + 1 : 0;
    if (std::getenv("PM_DEBUG") != nullptr) {
      std::printf("%d v %.4f a %.3f lag %.4f flags %x lim %x\n", k, v, a, r.lag_m, r.path_flags,
                  r.limit_flags);
    }
  }
  INFO("lag " << lag_at_release * 1e3 << " mm, braking " << brake_m * 1e3 << " mm, travelled "
              << travelled * 1e3 << " mm, max |da| per tick " << max_da);
  CHECK(still_ticks >= 50);
  CHECK(travelled <= lag_at_release + brake_m + 0.001);
  CHECK(travelled >= 0.5 * lag_at_release);  // it finished the buffer, not an immediate stop
  // Smooth: the TCP acceleration changes per tick by no more than the shaper's jerk bound
  // (measured: 94 m/s^3 at the end of braking, where the joint limiter's soft jerk gives way;
  // bound 2x), the deceleration stays within accel_max.
  CHECK(max_da <= 2.0 * pp.jerk_max_mps3 * kPeriodS);
  CHECK(max_a <= pp.accel_max_mps2);
  // It holds where the operator's path ended.
  const auto [xe, ye] = rig.tcp_cmd();
  CHECK(std::hypot(xe - ox, ye - oy) < 0.002);
  (void)p0;
}

TEST_CASE("deadman release in path mode stops at once from the commanded state", "[path_mode]") {
  Rig rig;
  rig.joy.buttons = hal::kButtonDeadman;
  for (int i = 0; i < 50; ++i) {
    rig.tick();
  }
  constexpr double kW = 2.0;
  for (int k = 0; k < 250; ++k) {
    const double t = kPeriodS * k;
    rig.joy.vx = static_cast<float>(0.8 * std::cos(kW * t));
    rig.joy.vy = static_cast<float>(0.8 * std::sin(kW * t));
    rig.tick();
  }
  const TickRecord before = rig.tick();
  REQUIRE(before.lag_m > 0.005);
  const double speed = qd_norm(before);
  rig.joy.buttons = 0;  // stick still deflected
  const TickRecord& first = rig.tick();
  CHECK(first.state == CoreState::kStopping);
  CHECK(qd_norm(first) <= speed + 1e-9);  // never speeds up: the buffered lag is not finished
  int ticks = 1;
  double prev = qd_norm(first);
  while (rig.core->state() != CoreState::kIdle && ticks < 500) {
    const TickRecord& r = rig.tick();
    CHECK(qd_norm(r) <= prev + 1e-9);
    prev = qd_norm(r);
    ++ticks;
  }
  CHECK(rig.core->state() == CoreState::kIdle);
  // The stop takes the joint deceleration time, not the lag: at 2 rad/s^2 from under 1 rad/s.
  CHECK(ticks * kPeriodS < 0.8);
  // The buffer is dropped: pressing again with a centred stick moves nothing.
  rig.joy.vx = 0.0F;
  rig.joy.vy = 0.0F;
  for (int i = 0; i < 50; ++i) {
    rig.tick();
  }
  rig.joy.buttons = hal::kButtonDeadman;
  const auto p_rest = rig.tcp_cmd();
  for (int i = 0; i < 100; ++i) {
    rig.tick();
  }
  CHECK(rig.core->state() == CoreState::kActive);
  const auto p_after = rig.tcp_cmd();
  CHECK(std::hypot(p_after.first - p_rest.first, p_after.second - p_rest.second) < 1e-4);
}

TEST_CASE("a straight constant-speed stroke is passed unchanged in path mode", "[path_mode]") {
  // The same stick in direct and in path mode: after the start (the reference's catch-up, at
  // most lag_max_s) the commanded TCP speed and heading are direct's.
  auto stroke = [](ShapingMode mode) {
    Rig rig;
    rig.config.core.shaping.mode = mode;
    rig.core = std::make_unique<ControlCore>(rig.config.model, rig.config.core, rig.joy, *rig.link,
                                             *rig.ring, nullptr);
    rig.joy.buttons = hal::kButtonDeadman;
    for (int i = 0; i < 50; ++i) {
      rig.tick();
    }
    std::vector<std::pair<double, double>> v;
    rig.joy.vx = 0.48F;  // 0.6 stick units along (0.8, 0.6): 0.12 m/s
    rig.joy.vy = 0.36F;
    for (int k = 0; k < 375; ++k) {
      const TickRecord& r = rig.tick();
      v.emplace_back(r.cmd_vx_mps, r.cmd_vy_mps);
    }
    return v;
  };
  const auto d = stroke(ShapingMode::kDirect);
  const auto p = stroke(ShapingMode::kPath);
  const ctl::PathParams pp = cr10::config::default_teleop_config().core.path;
  const auto start = static_cast<std::size_t>((pp.lag_max_s + 0.5) / kPeriodS);
  REQUIRE(start + 50 < p.size());
  // The geometry is the operator's: the heading equals direct's. The speed may fall short of
  // the operator's by the rate at which the stop reserve behind the operator grows as the arm
  // extends (it brakes with what the joints can deliver): within 2 %.
  double worst_heading = 0.0;
  double worst_speed = 0.0;
  for (std::size_t k = start; k < p.size(); ++k) {
    const double hp = std::atan2(p[k].second, p[k].first);
    const double hd = std::atan2(d[k].second, d[k].first);
    worst_heading = std::max(worst_heading, std::abs(hp - hd));
    const double sd = std::hypot(d[k].first, d[k].second);
    worst_speed = std::max(worst_speed, std::abs(std::hypot(p[k].first, p[k].second) - sd) / sd);
  }
  INFO("after " << static_cast<double>(start) * kPeriodS << " s: worst heading difference "
                << worst_heading << " rad, worst relative speed difference " << worst_speed);
  CHECK(std::hypot(d.back().first, d.back().second) == Approx(0.12).margin(1e-6));
  CHECK(worst_heading < 1e-3);
  CHECK(worst_speed < 0.02);
}

TEST_CASE("an input that already follows the law keeps its own beta in path mode", "[path_mode]") {
  // Harmonic ellipses (beta -1/3 by construction) and human tracings of an ellipse
  // (data/human-tracing, converted as cr10-record does): path mode stays within 0.03 of the
  // beta that direct mode executes for the same input.
  std::vector<std::string> specs = {
      "pattern:ellipse,profile=harmonic,duration=12",
      "pattern:ellipse,size_y=0.35,profile=harmonic,period=3,duration=12,peak=0.6",
  };
  for (const char* name : {"tracing-ellipse", "tracing-ellipse-long"}) {
    cr10::analysis::PathSeries tracing;
    std::string e;
    REQUIRE(cr10::analysis::load_tracing(
        std::string(CR10_SOURCE_DIR) + "/data/human-tracing/" + name + ".txt", tracing, e));
    const std::string file = std::string("pm_") + name + ".csv";
    std::ofstream out(file);
    cr10::analysis::write_session_csv(out, cr10::analysis::tracing_to_session(tracing));
    out.close();
    specs.push_back("session:" + file);
  }
  for (const std::string& spec : specs) {
    const PathRun d = run_session(spec, ShapingMode::kDirect, 1, "pm_idem_d.csv");
    const PathRun p = run_session(spec, ShapingMode::kPath, 1, "pm_idem_p.csv");
    INFO(spec << ": direct beta " << d.metrics.beta.beta << ", path beta " << p.metrics.beta.beta);
    REQUIRE(d.metrics.beta.ok);
    REQUIRE(p.metrics.beta.ok);
    // Measured: the 26 x 13 cm harmonic ellipse -0.328 -> -0.348, the others within 0.015.
    CHECK(std::abs(p.metrics.beta.beta - d.metrics.beta.beta) <= 0.03);
  }
  for (const char* f : {"pm_idem_d.csv", "pm_idem_p.csv", "pm_tracing-ellipse.csv",
                        "pm_tracing-ellipse-long.csv"}) {
    std::remove(f);
  }
}

TEST_CASE("figures: path mode lag against beta, fidelity and completion time", "[.figures]") {
  const std::vector<std::pair<const char*, std::string>> patterns = {
      {"ellipse", "pattern:ellipse,duration=16"},
      {"figure-eight", "pattern:figure-eight,duration=16"},
      {"sinusoid", "pattern:sinusoid,duration=16"},
      {"sine-study", "pattern:sinusoid,period=2,duration=6"},
      {"eight-study", "pattern:figure-eight,period=6,duration=12"},
  };
  // Lag bounds in metres; lag_max_s scaled alike (the time the study's 0.16 m/s takes).
  const std::vector<double> lags = {0.03, 0.05, 0.06, 0.075, 0.1};
  std::printf("%-13s %-10s %8s %8s %8s %8s %8s %8s\n", "pattern", "mode", "lag_mm", "lag_s", "beta",
              "fid_mean", "fid_max", "dT_s");
  for (const auto& [name, spec] : patterns) {
    double t_direct = 0.0;
    for (const char* mode : {"direct", "humanized"}) {
      ShapingMode m = ShapingMode::kDirect;
      REQUIRE(ctl::parse_shaping_mode(mode, m));
      double beta = 0.0;
      double fm = 0.0;
      double fx = 0.0;
      double t = 0.0;
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        const PathRun r = run_session(spec, m, seed, "pm_fig.csv");
        beta += r.metrics.beta.beta / 3.0;
        fm += r.metrics.fidelity.mean_m / 3.0;
        fx = std::max(fx, r.metrics.fidelity.max_m);
        t += r.metrics.completion_time_s / 3.0;
      }
      if (m == ShapingMode::kDirect) {
        t_direct = t;
      }
      std::printf("%-13s %-10s %8s %8s %8.3f %8.2f %8.2f %8.3f\n", name, mode, "-", "-", beta,
                  fm * 1e3, fx * 1e3, t - t_direct);
    }
    for (double lag : lags) {
      const double lag_s = lag / 0.16;
      double beta = 0.0;
      double fm = 0.0;
      double fx = 0.0;
      double t = 0.0;
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        const PathRun r = run_session(spec, ShapingMode::kPath, seed, "pm_fig.csv", lag, lag_s);
        beta += r.metrics.beta.beta / 3.0;
        fm += r.metrics.fidelity.mean_m / 3.0;
        fx = std::max(fx, r.metrics.fidelity.max_m);
        t += r.metrics.completion_time_s / 3.0;
      }
      std::printf("%-13s %-10s %8.0f %8.3f %8.3f %8.2f %8.2f %8.3f\n", name, "path", lag * 1e3,
                  lag_s, beta, fm * 1e3, fx * 1e3, t - t_direct);
    }
    std::fflush(stdout);
  }
  std::remove("pm_fig.csv");
}
