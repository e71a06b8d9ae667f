// cr10-sim: a loopback Dobot CR10 controller (V3 or V4 TCP/IP protocol) with fault injection.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "hal_codec/dobot_frame.hpp"
#include "hal_host/cr10_plant.hpp"
#include "hal_host/dobot_controller_sim.hpp"
#include "hal_host/xoshiro256.hpp"
#include "platform/clock.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int /*sig*/) {
  g_stop.store(true);
}

// A seeded random fault schedule on the simulator's injection hooks: faults arrive as a Poisson
// process of `rate_per_min`, the kind uniformly among kChaosKinds, each with seeded parameters.
// The schedule (times, kinds, parameters) is a function of the seed alone; it runs on the real
// clock. Every injected fault is printed to stderr with its time, one line each.
class ChaosSchedule {
 public:
  static constexpr const char* kKinds[] = {"drop",          "misalign",    "corrupt",
                                           "truncate",      "stall",       "alarm",
                                           "refuse-enable", "garbage-ack", "missing-ack"};
  static constexpr std::size_t kKindCount = sizeof(kKinds) / sizeof(kKinds[0]);

  ChaosSchedule(std::uint64_t seed, double rate_per_min, double start_s)
      : rng_(seed), rate_per_s_(rate_per_min / 60.0), next_s_(start_s) {
    next_s_ += rng_.exponential(rate_per_s_);
  }

  // Injects every fault due at `t_s` [s since start] and ends stalls and refusals that are over.
  void step(cr10::hal::DobotControllerSim& sim, double t_s) {
    if (stall_until_s_ >= 0.0 && t_s >= stall_until_s_) {
      sim.set_feedback_paused(false);
      stall_until_s_ = -1.0;
    }
    if (refuse_until_s_ >= 0.0 && t_s >= refuse_until_s_) {
      sim.set_enable_behaviour(cr10::hal::SimEnableBehaviour::kNormal);
      refuse_until_s_ = -1.0;
    }
    while (t_s >= next_s_) {
      inject(sim, t_s);
      next_s_ += rng_.exponential(rate_per_s_);
    }
  }

  [[nodiscard]] const std::array<std::uint64_t, kKindCount>& counts() const { return counts_; }

 private:
  void inject(cr10::hal::DobotControllerSim& sim, double t_s) {
    const auto k = static_cast<std::size_t>(rng_.uniform_int(0, kKindCount - 1));
    const std::string kind = kKinds[k];
    char detail[96] = "";
    auto uniform = [this](double lo, double hi) { return rng_.uniform(lo, hi); };
    auto integer = [this](std::size_t lo, std::size_t hi) {
      return static_cast<std::size_t>(rng_.uniform_int(lo, hi));
    };
    if (kind == "drop") {
      sim.drop_connections();
    } else if (kind == "misalign") {
      const std::size_t n = integer(1, 2000);
      sim.inject_misalign(n);
      std::snprintf(detail, sizeof(detail), " %zu bytes", n);
    } else if (kind == "corrupt") {
      sim.inject_corrupt_frame();
    } else if (kind == "truncate") {
      const std::size_t keep = integer(1, cr10::hal::dobot::kFrameSize - 1);
      const std::size_t count = integer(1, 3);
      sim.inject_truncated_frames(keep, count);
      std::snprintf(detail, sizeof(detail), " %zu frames to %zu bytes", count, keep);
    } else if (kind == "stall") {
      const double d = uniform(0.02, 0.5);
      sim.set_feedback_paused(true);
      stall_until_s_ = std::max(stall_until_s_, t_s + d);
      std::snprintf(detail, sizeof(detail), " %.3f s", d);
    } else if (kind == "alarm") {
      sim.raise_alarm(22);
    } else if (kind == "refuse-enable") {
      const double d = uniform(0.5, 3.0);
      sim.set_enable_behaviour(cr10::hal::SimEnableBehaviour::kReject);
      refuse_until_s_ = std::max(refuse_until_s_, t_s + d);
      std::snprintf(detail, sizeof(detail), " for %.3f s", d);
    } else if (kind == "garbage-ack") {
      sim.inject_garbage_acks(1);
    } else {
      sim.inject_missing_acks(1);
    }
    ++counts_[k];
    std::fprintf(stderr, "cr10-sim: chaos t=%.3f s %s%s\n", t_s, kind.c_str(), detail);
    std::fflush(stderr);
  }

  cr10::hal::Xoshiro256 rng_;
  double rate_per_s_;  // of the Poisson process
  double next_s_;
  double stall_until_s_ = -1.0;
  double refuse_until_s_ = -1.0;
  std::array<std::uint64_t, kKindCount> counts_{};
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "cr10-sim: a loopback Dobot CR10 controller speaking the TCP/IP remote-control protocol "
      "(dashboard 29999, V3 motion 30003, 8 ms feedback frames on 30004), with fault injection."};
  cr10::hal::DobotSimConfig cfg;
  std::string dialect = "v4";
  std::vector<double> q0_deg{0.0, 0.0, 90.0, 0.0, -90.0, 0.0};
  double servo_lag_s = 0.03;
  double duration_s = 0.0;
  double status_every_s = 0.0;
  bool refuse_enable = false;
  bool ignore_enable = false;
  std::uint64_t chaos_seed = 0;
  double chaos_rate_per_min = 6.0;
  double chaos_start_s = 2.0;
  std::string servoj_log_path;

  app.add_option("--dialect", dialect, "protocol dialect: v3 (CR) or v4 (CR A)")
      ->check(CLI::IsMember({"v3", "v4"}, CLI::ignore_case))
      ->capture_default_str();
  app.add_option("--bind", cfg.bind_address, "IPv4 address to listen on")->capture_default_str();
  app.add_option("--dashboard-port", cfg.dashboard_port, "dashboard port (0 = ephemeral)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--motion-port", cfg.motion_port, "V3 motion port (0 = ephemeral)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--feedback-port", cfg.feedback_port, "feedback port (0 = ephemeral)")
      ->check(CLI::Range(0, 65535))
      ->capture_default_str();
  app.add_option("--period", cfg.feedback_period_s, "feedback frame period [s]")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  app.add_option("--q0", q0_deg, "initial joint positions, six values [deg]")
      ->expected(6)
      ->delimiter(',');
  app.add_option("--servo-lag", servo_lag_s, "servo lag of the simulated arm (Cr10Plant) [s]")
      ->check(CLI::Range(0.001, 1.0))
      ->capture_default_str();
  app.add_option("--enable-delay", cfg.enable_delay_s, "EnableRobot() to ENABLE [s]")
      ->check(CLI::Range(0.0, 30.0))
      ->capture_default_str();
  app.add_flag("--powered-off", cfg.start_powered_off, "start powered off (PowerOn() needed)");
  app.add_option("--seed", cfg.seed, "seed of the plant noise and of injected garbage")
      ->capture_default_str();
  app.add_option("--duration", duration_s, "run this long, then exit [s] (0 = until Ctrl-C)")
      ->check(CLI::Range(0.0, 1e7))
      ->capture_default_str();
  app.add_option("--servoj-log", servoj_log_path,
                 "at exit, write every accepted ServoJ to FILE, one line each in arrival order: "
                 "arrival_ns (CLOCK_MONOTONIC right after recv() returned it) and q1..q6 [deg] "
                 "(the first 100000)");
  app.add_option("--status-every", status_every_s, "print counters this often [s] (0 = never)")
      ->check(CLI::Range(0.0, 3600.0));

  auto* faults = app.add_option_group("fault injection");
  faults->add_option("--drop-after", cfg.drop_after_s, "close every client once after S seconds")
      ->check(CLI::Range(0.0, 1e7));
  faults->add_option("--reply-delay", cfg.reply_delay_s, "delay every reply by S seconds")
      ->check(CLI::Range(0.0, 60.0));
  faults->add_flag("--refuse-enable", refuse_enable, "answer EnableRobot() with -1");
  faults->add_flag("--ignore-enable", ignore_enable,
                   "answer EnableRobot() with 0 but stay DISABLED");
  faults->add_flag("--not-tcp", cfg.not_tcp_mode,
                   "answer every request 'Control Mode Is Not Tcp' (until RequestControl())");
  faults->add_option("--alarm-after", cfg.alarm_after_s, "raise an alarm after S seconds")
      ->check(CLI::Range(0.0, 1e7));
  faults
      ->add_option("--misalign-every", cfg.misalign_every_n_frames,
                   "insert 37 garbage bytes before every Nth frame")
      ->check(CLI::Range(0, 1000000));
  faults
      ->add_option("--corrupt-every", cfg.corrupt_every_n_frames,
                   "corrupt the TestValue of every Nth frame")
      ->check(CLI::Range(0, 1000000));
  faults->add_flag("--start-mid-frame", cfg.start_mid_frame,
                   "a new feedback client first gets the tail of a frame");
  faults
      ->add_option("--truncate-every", cfg.truncate_every_n_frames,
                   "send only the first --truncate-to bytes of every Nth frame")
      ->check(CLI::Range(0, 1000000));
  faults
      ->add_option("--truncate-to", cfg.truncate_keep_bytes,
                   "bytes of a truncated frame that are sent")
      ->check(CLI::Range(1, 1439))
      ->capture_default_str();
  auto* chaos_opt =
      faults->add_option("--chaos", chaos_seed,
                         "seeded random fault schedule: drops, misaligned, corrupt and truncated "
                         "frames, feedback stalls, alarms, enable refusals, garbage and missing "
                         "ServoJ replies; each fault is printed to stderr with its time");
  faults->add_option("--chaos-rate", chaos_rate_per_min, "mean faults per minute of --chaos")
      ->check(CLI::Range(0.01, 600.0))
      ->capture_default_str();
  faults->add_option("--chaos-start", chaos_start_s, "first --chaos fault not before S seconds")
      ->check(CLI::Range(0.0, 1e6))
      ->capture_default_str();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    (void)app.exit(e);
    return 2;
  }
  if (refuse_enable && ignore_enable) {
    std::fprintf(stderr, "cr10-sim: --refuse-enable and --ignore-enable exclude each other\n");
    return 2;
  }
  cfg.dialect = (dialect == "v3" || dialect == "V3") ? cr10::hal::dobot::Dialect::kV3
                                                     : cr10::hal::dobot::Dialect::kV4;
  cfg.enable = refuse_enable   ? cr10::hal::SimEnableBehaviour::kReject
               : ignore_enable ? cr10::hal::SimEnableBehaviour::kIgnore
                               : cr10::hal::SimEnableBehaviour::kNormal;
  for (std::size_t j = 0; j < 6; ++j) {
    cfg.q0_rad[j] = q0_deg[j] * std::numbers::pi / 180.0;
  }

  cfg.plant = cr10::hal::Cr10PlantParams{};  // with the arm's default sensor noise
  cfg.plant.servo_lag_s = servo_lag_s;
  cfg.plant.seed = cfg.seed;
  if (const char* why = cfg.plant.validate()) {
    std::fprintf(stderr, "cr10-sim: plant parameters: %s\n", why);
    return 2;
  }

  cr10::hal::DobotControllerSim sim(cfg);
  std::string error;
  if (!sim.start(error)) {
    std::fprintf(stderr, "cr10-sim: %s\n", error.c_str());
    return 1;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::printf("cr10-sim: %s controller on %s, dashboard %d",
              cr10::hal::dobot::to_string(cfg.dialect), cfg.bind_address.c_str(),
              sim.dashboard_port());
  if (cfg.dialect == cr10::hal::dobot::Dialect::kV3) {
    std::printf(", motion %d", sim.motion_port());
  }
  std::printf(", feedback %d (every %.3f s)\n", sim.feedback_port(), cfg.feedback_period_s);
  std::fflush(stdout);

  std::unique_ptr<ChaosSchedule> chaos;
  if (chaos_opt->count() > 0) {
    chaos = std::make_unique<ChaosSchedule>(chaos_seed, chaos_rate_per_min, chaos_start_s);
    std::fprintf(stderr, "cr10-sim: chaos seed %llu, %.2f faults/min from t=%.1f s\n",
                 static_cast<unsigned long long>(chaos_seed), chaos_rate_per_min, chaos_start_s);
  }
  const std::int64_t t0_ns = cr10::platform::monotonic_ns();
  std::int64_t next_status_ns = t0_ns;
  while (!g_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const std::int64_t now_ns = cr10::platform::monotonic_ns();
    const double elapsed = static_cast<double>(now_ns - t0_ns) * 1e-9;
    if (duration_s > 0.0 && elapsed >= duration_s) {
      break;
    }
    if (chaos) {
      chaos->step(sim, elapsed);
    }
    if (status_every_s > 0.0 && now_ns >= next_status_ns) {
      const cr10::hal::SimStats s = sim.stats();
      std::printf("t=%.1f s mode=%d frames=%llu requests=%llu servoj=%llu rejected=%llu\n", elapsed,
                  sim.robot_mode(), static_cast<unsigned long long>(s.frames_sent),
                  static_cast<unsigned long long>(s.requests),
                  static_cast<unsigned long long>(s.servoj_accepted),
                  static_cast<unsigned long long>(s.servoj_rejected));
      std::fflush(stdout);
      next_status_ns = now_ns + static_cast<std::int64_t>(std::llround(status_every_s * 1e9));
    }
  }
  if (chaos) {
    std::fprintf(stderr, "cr10-sim: chaos injected");
    for (std::size_t k = 0; k < ChaosSchedule::kKindCount; ++k) {
      std::fprintf(stderr, " %s=%llu", ChaosSchedule::kKinds[k],
                   static_cast<unsigned long long>(chaos->counts()[k]));
    }
    std::fprintf(stderr, "\n");
  }
  sim.stop();
  if (!servoj_log_path.empty()) {
    std::FILE* f = std::fopen(servoj_log_path.c_str(), "w");
    if (f == nullptr) {
      std::fprintf(stderr, "cr10-sim: cannot write %s\n", servoj_log_path.c_str());
      return 1;
    }
    std::fprintf(f, "arrival_ns,q1_deg,q2_deg,q3_deg,q4_deg,q5_deg,q6_deg\n");
    for (const cr10::hal::SimServoRecord& r : sim.servo_log()) {
      std::fprintf(f, "%lld", static_cast<long long>(r.receive_time_ns));
      for (const double q : r.q_deg) {
        std::fprintf(f, ",%.6f", q);
      }
      std::fprintf(f, "\n");
    }
    if (std::fclose(f) != 0) {
      std::fprintf(stderr, "cr10-sim: cannot write %s\n", servoj_log_path.c_str());
      return 1;
    }
  }
  return 0;
}
