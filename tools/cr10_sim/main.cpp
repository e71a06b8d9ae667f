// cr10-sim: a loopback Dobot CR10 controller (V3 or V4 TCP/IP protocol) with fault injection.
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "control/cr10_model.hpp"
#include "hal_host/cr10_plant.hpp"
#include "hal_host/dobot_controller_sim.hpp"

namespace {

std::atomic<bool> g_stop{false};

void on_signal(int /*sig*/) {
  g_stop.store(true);
}

// Cr10Plant (servo lag, limits, RNEA torques, sensor noise) behind the simulator's plant interface.
class Cr10PlantAdapter final : public cr10::hal::SimPlant {
 public:
  Cr10PlantAdapter(const cr10::control::Cr10Model& model, const cr10::hal::Cr10PlantParams& p)
      : plant_(model, p) {}
  void reset(const cr10::hal::JointArray& q0) override { plant_.reset(q0); }
  void set_target(const cr10::hal::JointArray& q) override { plant_.set_target(q); }
  void step(double dt_s) override { plant_.step(dt_s); }
  [[nodiscard]] cr10::hal::JointArray q_rad() const override { return plant_.measured(0).q_rad; }
  [[nodiscard]] cr10::hal::JointArray qd_radps() const override {
    return plant_.measured(0).qd_radps;
  }
  [[nodiscard]] cr10::hal::JointArray tau_nm() const override { return plant_.measured(0).tau_nm; }

 private:
  cr10::hal::Cr10Plant plant_;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "cr10-sim: a loopback Dobot CR10 controller speaking the TCP/IP remote-control protocol "
      "(dashboard 29999, V3 motion 30003, 8 ms feedback frames on 30004), with fault injection."};
  cr10::hal::DobotSimConfig cfg;
  std::string dialect = "v4";
  std::string plant = "cr10";
  std::vector<double> q0_deg{0.0, 0.0, 90.0, 0.0, -90.0, 0.0};
  double servo_lag_s = 0.03;
  double duration_s = 0.0;
  double status_every_s = 0.0;
  bool refuse_enable = false;
  bool ignore_enable = false;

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
  app.add_option("--plant", plant, "simulated arm: cr10 (Cr10Plant) or first-order")
      ->check(CLI::IsMember({"cr10", "first-order"}))
      ->capture_default_str();
  app.add_option("--servo-lag", servo_lag_s, "servo lag of the cr10 plant [s]")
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

  std::unique_ptr<cr10::hal::SimPlant> sim_plant;
  if (plant == "cr10") {
    cr10::hal::Cr10PlantParams params;
    params.servo_lag_s = servo_lag_s;
    params.seed = cfg.seed;
    if (const char* why = params.validate()) {
      std::fprintf(stderr, "cr10-sim: plant parameters: %s\n", why);
      return 2;
    }
    cr10::control::Cr10Model model = cr10::control::default_cr10_model();
    model.prepare();
    sim_plant = std::make_unique<Cr10PlantAdapter>(model, params);
  }

  cr10::hal::DobotControllerSim sim(cfg, std::move(sim_plant));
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

  const auto t0 = std::chrono::steady_clock::now();
  auto next_status = t0;
  while (!g_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - t0).count();
    if (duration_s > 0.0 && elapsed >= duration_s) {
      break;
    }
    if (status_every_s > 0.0 && now >= next_status) {
      const cr10::hal::SimStats s = sim.stats();
      std::printf("t=%.1f s mode=%d frames=%llu requests=%llu servoj=%llu rejected=%llu\n", elapsed,
                  sim.robot_mode(), static_cast<unsigned long long>(s.frames_sent),
                  static_cast<unsigned long long>(s.requests),
                  static_cast<unsigned long long>(s.servoj_accepted),
                  static_cast<unsigned long long>(s.servoj_rejected));
      std::fflush(stdout);
      next_status = now + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                              std::chrono::duration<double>(status_every_s));
    }
  }
  sim.stop();
  return 0;
}
