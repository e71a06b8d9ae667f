// Compute cost of the tick, per stage and whole, on the machine at hand. Hidden; one command
// prints everything (docs/performance.md):
//   test_bench "[.bench]"
// Nothing here is pass/fail on the numbers: a shared VM is too noisy for a CI bar. The figures
// are quoted against baselines measured in the same run.
#include <catch2/catch.hpp>

#include <sys/utsname.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "config/teleop_config.hpp"
#include "control/ik.hpp"
#include "control/kinematics.hpp"
#include "control/limits.hpp"
#include "control/shaping.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/scripted_joystick.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "platform/clock.hpp"

namespace {

using cr10::control::Mat6;
using cr10::control::Vec6;
using cr10::firmware::ControlCore;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;

constexpr std::int64_t kPeriodNs = 8'000'000;
constexpr double kDt = 0.008;

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      return colon == std::string::npos ? line : line.substr(colon + 2);
    }
  }
  return "unknown CPU";
}

void print_machine() {
  static bool printed = false;
  if (printed) {
    return;
  }
  printed = true;
  utsname u{};
  uname(&u);
  std::printf("machine: %s, %ld CPUs online; kernel %s %s\n", cpu_model().c_str(),
              sysconf(_SC_NPROCESSORS_ONLN), u.release, u.version);
  std::printf("compiler: g++ %s, %s; Eigen %d.%d.%d\n", __VERSION__,
#ifdef NDEBUG
              "NDEBUG",
#else
              "assertions on (not a Release build: figures are not representative)",
#endif
              EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION);
  std::fflush(stdout);
}

cr10::hal::JointArray to_array(const Vec6& v) {
  cr10::hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

//! A robot link that costs nothing: feedback is the last command (perfect tracking), received
//! at the tick time. Isolates the controller's own compute from the simulated plant, as on the
//! robot where read() copies a snapshot published by the I/O thread.
class EchoLink final : public cr10::hal::RobotLink {
 public:
  explicit EchoLink(const cr10::hal::JointArray& q0) { fb_.q_rad = q0; }
  bool init(std::string& /*error*/) override { return true; }
  // Always active: an activation request succeeds at once.
  void request_activation() noexcept override {}
  cr10::hal::LinkActivation activation() const noexcept override {
    return cr10::hal::LinkActivation::kActive;
  }
  void deactivate() noexcept override {}
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::RobotFeedback& out) noexcept override {
    fb_.receive_time_ns = now_ns;
    fb_.sequence += 1;
    fb_.mode = cr10::hal::RobotMode::kEnable;
    out = fb_;
    out.activation = cr10::hal::LinkActivation::kActive;
    return cr10::hal::DeviceStatus::kOk;
  }
  cr10::hal::DeviceStatus write(const cr10::hal::ServoCommand& cmd) noexcept override {
    fb_.q_rad = cmd.q_rad;
    fb_.sent_sequence = cmd.sequence;  // sent at once, at the tick's time
    fb_.sent_time_ns = cmd.tick_time_ns;
    ++fb_.sent_count;
    return cr10::hal::DeviceStatus::kOk;
  }
  void shutdown() noexcept override {}
  cr10::hal::LinkFault fault() const noexcept override { return cr10::hal::LinkFault::kNone; }
  std::string last_error() const override { return {}; }
  const char* name() const noexcept override { return "echo"; }

 private:
  cr10::hal::RobotFeedback fb_{};
};

//! A joystick that costs nothing per read: samples of a scripted operator computed at
//! construction and replayed in a loop, received at the tick time. Like EchoLink it stands for a
//! read() that copies the snapshot a reader thread published; synthesizing the figure-eight
//! (about 5000 instructions a sample, trigonometry and tables) is test input, not tick work.
class TableJoystick final : public cr10::hal::Joystick {
 public:
  explicit TableJoystick(const cr10::hal::PatternParams& p) {
    cr10::hal::ScriptedJoystick source(p, 7);
    std::string e;
    (void)source.init(e);
    samples_.resize(kSamples);
    std::int64_t t = 0;
    for (auto& s : samples_) {
      (void)source.read(t, s);
      t += kPeriodNs;
    }
    // Released at first, then pressed: the core's restart interlock arms.
    for (std::size_t i = 0; i < 3; ++i) {
      samples_[i].buttons &= ~static_cast<std::uint32_t>(cr10::hal::kButtonDeadman);
    }
  }
  bool init(std::string& /*error*/) override { return true; }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::JoystickState& out) noexcept override {
    out = samples_[next_];
    next_ = next_ + 1 < kSamples ? next_ + 1 : kSamples / 2;  // loop within the motion
    out.receive_time_ns = now_ns;
    return cr10::hal::DeviceStatus::kOk;
  }
  void shutdown() noexcept override {}
  const char* name() const noexcept override { return "table"; }

 private:
  static constexpr std::size_t kSamples = 20'000;  // 160 s at 8 ms
  std::vector<cr10::hal::JoystickState> samples_;
  std::size_t next_ = 0;
};

//! The live scripted operator, with the deadman reported released for the first reads so that
//! the core's restart interlock (release, then press) arms.
class StartReleased final : public cr10::hal::Joystick {
 public:
  explicit StartReleased(const cr10::hal::PatternParams& p) : inner_(p, 7) {}
  bool init(std::string& error) override { return inner_.init(error); }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::JoystickState& out) noexcept override {
    const cr10::hal::DeviceStatus s = inner_.read(now_ns, out);
    if (reads_ < 3) {
      ++reads_;
      out.buttons &= ~static_cast<std::uint32_t>(cr10::hal::kButtonDeadman);
    }
    return s;
  }
  void shutdown() noexcept override { inner_.shutdown(); }
  const char* name() const noexcept override { return "scripted"; }

 private:
  cr10::hal::ScriptedJoystick inner_;
  int reads_ = 0;
};

//! The whole core on a scripted operator (figure-eight, tremor) in lockstep, no stage clock.
//! `with_plant`: the simulated CR10 and the live scripted joystick, instead of the zero-cost
//! echo link and sample table.
struct CoreBench {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  std::unique_ptr<cr10::hal::Joystick> joy;
  std::unique_ptr<cr10::hal::RobotLink> link;
  std::unique_ptr<RecordRing> ring = std::make_unique<RecordRing>();
  std::unique_ptr<ControlCore> core;
  std::int64_t now_ns = 1'000'000'000;
  TickRecord record;

  cr10::platform::MonotonicClock stage_clock;

  explicit CoreBench(bool with_plant, bool stage_timing = false) {
    cr10::hal::PatternParams p;
    p.pattern = cr10::hal::Pattern::kFigureEight;
    p.duration_s = 80000.0;
    p.tremor_rms = 0.01;
    p.speed_variation = 0.2;
    std::string e;
    if (with_plant) {
      joy = std::make_unique<StartReleased>(p);
    } else {
      joy = std::make_unique<TableJoystick>(p);
    }
    (void)joy->init(e);
    if (with_plant) {
      cr10::hal::Cr10PlantParams pp;
      link =
          std::make_unique<cr10::hal::SimRobotLink>(config.model, pp, to_array(config.start_q_rad));
    } else {
      link = std::make_unique<EchoLink>(to_array(config.start_q_rad));
    }
    (void)link->init(e);
    (void)cr10::hal::activate_and_wait(*link, e);
    core = std::make_unique<ControlCore>(config.model, config.core, *joy, *link, *ring,
                                         stage_timing ? &stage_clock : nullptr);
    for (int k = 0; k < 200; ++k) {  // past the start delay: moving
      tick();
    }
  }
  void tick() noexcept {
    now_ns += kPeriodNs;
    core->tick(now_ns);
    while (ring->try_pop(record)) {
    }
  }
};

// Out-of-line work items for the distribution loop (not inlined: each is one call, like the tick).
[[gnu::noinline]] std::int64_t empty_call(std::int64_t x) noexcept {
  asm volatile("" : : "r"(x) : "memory");
  return x;
}
[[gnu::noinline]] double matmul6(const Mat6& a, const Mat6& b, Mat6& c) noexcept {
  c.noalias() = a * b;
  return c(0, 0);
}

struct Dist {
  double p50_ns, p99_ns, p999_ns, max_ns, mean_ns;
};
Dist distribution(std::vector<std::int64_t>& v) {
  std::sort(v.begin(), v.end());
  auto at = [&](double q) {
    const auto n = v.size();
    auto k = static_cast<std::size_t>(std::ceil(q * static_cast<double>(n)));
    k = std::clamp<std::size_t>(k, 1, n);
    return static_cast<double>(v[k - 1]);
  };
  double sum = 0.0;
  for (const auto x : v) {
    sum += static_cast<double>(x);
  }
  return {at(0.5), at(0.99), at(0.999), static_cast<double>(v.back()),
          sum / static_cast<double>(v.size())};
}

}  // namespace

TEST_CASE("cost of each stage of the tick and of the whole tick", "[.bench]") {
  print_machine();
  const cr10::control::Cr10Model model = cr10::config::default_teleop_config().model;
  Vec6 q;
  q << 0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0;
  const Mat6 j = cr10::control::tcp_jacobian(model, q);
  Vec6 twist;
  twist << 0.1, -0.05, 0.0, 0.0, 0.0, 0.0;
  cr10::control::Shaper<double> shaper(cr10::control::default_shaping_params<double>());
  cr10::control::JointLimiter lim(model.limits);
  lim.reset(q);
  const cr10::control::Pose hold = cr10::control::tcp_pose(model, q);
  Mat6 a = Mat6::Random();
  Mat6 b = Mat6::Random();
  Mat6 c;
  double phase = 0.0;

  BENCHMARK("baseline: empty call") {
    return empty_call(7);
  };
  BENCHMARK("baseline: 6x6 matrix multiply") {
    return matmul6(a, b, c);
  };
  BENCHMARK("shape: Shaper::step (humanized)") {
    phase += 0.01;
    return shaper.step(0.6 * std::cos(phase), 0.3 * std::sin(2.0 * phase), kDt).vx;
  };
  BENCHMARK("FK: forward_kinematics") {
    return cr10::control::forward_kinematics(model, q);
  };
  BENCHMARK("Jacobian: jacobian") {
    return cr10::control::jacobian(model, q);
  };
  BENCHMARK("task: tcp_pose_and_jacobian + planar_task_twist") {
    cr10::control::Pose pose;
    Mat6 jac;
    cr10::control::tcp_pose_and_jacobian(model, q, pose, jac);
    return cr10::control::planar_task_twist(pose, hold, 0.1, 0.05,
                                            cr10::control::PlanarTaskParams{});
  };
  BENCHMARK("DLS: dls_solve (LDLT, fixed lambda)") {
    return cr10::control::dls_solve(j, twist, 0.01);
  };
  BENCHMARK("DLS: dls_adaptive (sigma_min estimate + LDLT)") {
    return cr10::control::dls_adaptive(j, twist, cr10::control::DlsParams{});
  };
  cr10::control::DlsSolver solver;
  BENCHMARK("DLS: DlsSolver::solve (warm-started sigma_min)") {
    return solver.solve(j, twist, cr10::control::DlsParams{});
  };
  BENCHMARK("DLS: dls_solve_svd (JacobiSVD, for comparison)") {
    return cr10::control::dls_solve_svd(j, twist, 0.01);
  };
  BENCHMARK("limits: JointLimiter::step") {
    return lim.step(0.3 * Vec6::Ones(), kDt);
  };
  CoreBench echo(false);
  BENCHMARK("whole tick: ControlCore::tick (sample table, echo link)") {
    echo.tick();
    return echo.record.q_cmd_rad[0];
  };
  CoreBench staged(false, true);
  BENCHMARK("whole tick with the stage clock on (9 clock reads, 9 PerfCounter::add)") {
    staged.tick();
    return staged.record.q_cmd_rad[0];
  };
  CoreBench plant(true);
  BENCHMARK("whole tick + ScriptedJoystick + SimRobotLink (plant, RNEA)") {
    plant.tick();
    return plant.record.q_cmd_rad[0];
  };
}

TEST_CASE("per-tick distribution of the whole tick against same-run baselines", "[.bench]") {
  print_machine();
  constexpr int kTicks = 100'000;
  CoreBench bench(false);
  cr10::platform::MonotonicClock clock;
  Mat6 a = Mat6::Random();
  Mat6 b = Mat6::Random();
  Mat6 c;
  std::vector<std::int64_t> tick_ns(kTicks);
  std::vector<std::int64_t> mm_ns(kTicks);
  std::vector<std::int64_t> empty_ns(kTicks);
  double sink = 0.0;
  // Interleaved per iteration, so that a preemption of the VM hits all three series alike.
  for (int k = 0; k < kTicks; ++k) {
    const auto i = static_cast<std::size_t>(k);
    std::int64_t t0 = clock.now_ns();
    bench.tick();
    std::int64_t t1 = clock.now_ns();
    tick_ns[i] = t1 - t0;
    t0 = clock.now_ns();
    sink += matmul6(a, b, c);
    t1 = clock.now_ns();
    mm_ns[i] = t1 - t0;
    t0 = clock.now_ns();
    sink += static_cast<double>(empty_call(k));
    t1 = clock.now_ns();
    empty_ns[i] = t1 - t0;
  }
  const Dist t = distribution(tick_ns);
  const Dist m = distribution(mm_ns);
  const Dist e = distribution(empty_ns);
  std::printf(
      "\nper-call distribution over %d calls, each between two clock_gettime reads [ns]\n"
      "(tick: figure-eight with tremor, ACTIVE, sample table + echo link)\n",
      kTicks);
  std::printf("  %-34s %9s %9s %9s %9s %9s\n", "", "median", "p99", "p99.9", "max", "mean");
  auto row = [](const char* name, const Dist& d) {
    std::printf("  %-34s %9.0f %9.0f %9.0f %9.0f %9.1f\n", name, d.p50_ns, d.p99_ns, d.p999_ns,
                d.max_ns, d.mean_ns);
  };
  row("ControlCore::tick", t);
  row("6x6 matrix multiply (baseline)", m);
  row("empty call (clock read overhead)", e);
  std::printf("  tick net of the clock overhead: median %.0f ns, p99.9 %.0f ns\n",
              t.p50_ns - e.p50_ns, t.p999_ns - e.p50_ns);
  std::printf("  tick / 6x6 multiply: median %.1fx, p99.9 %.1fx\n",
              t.p50_ns / std::max(m.p50_ns, 1.0), t.p999_ns / std::max(m.p999_ns, 1.0));
  std::printf("  bars: tick median <= 1000 ns: %s; tick p99.9 <= 3000 ns: %s\n",
              t.p50_ns <= 1000.0 ? "yes" : "no", t.p999_ns <= 3000.0 ? "yes" : "no");
  std::fflush(stdout);
  CHECK(std::isfinite(sink));
  CHECK(bench.core->state() == cr10::firmware::CoreState::kActive);
}
