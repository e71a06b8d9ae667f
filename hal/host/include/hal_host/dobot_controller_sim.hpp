#pragma once
// DobotControllerSim: a loopback CR10 controller speaking the Dobot TCP/IP protocol (V3 or V4),
// so the real DobotTcpLink can be tested end to end over real sockets.
//
// Behaviour follows the Dobot TCP/IP Remote Control Interface Guides (V3 2024-01-05, V4.5.1
// 2024-08-15, V4.6.5 2025-10-15) where they are explicit: dashboard on 29999 (one client), V3
// motion on 30003, 1440-byte feedback frames every 8 ms on 30004 (many clients), replies
// `ErrorID,{values},Name(args);`, RobotMode 4 -> 5 on EnableRobot, 7 while servoing, 9 on an
// alarm, back after ClearError, `Control Mode Is Not Tcp` when configured so. Where the guides
// are silent the choices are documented in docs/dobot-link.md.
//
// Not real-time: the simulator runs its own thread on the real clock and may allocate. All public
// methods are thread-safe.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "hal/types.hpp"
#include "hal_codec/dobot_command.hpp"
#include "hal_host/cr10_plant.hpp"

namespace cr10::hal {

//! How the simulator answers EnableRobot().
enum class SimEnableBehaviour : std::uint8_t {
  kNormal,  //!< reply 0, RobotMode 5 after enable_delay_s
  kReject,  //!< reply -1 (received but failed to execute)
  kIgnore,  //!< reply 0, but RobotMode stays DISABLED (4)
};

//! Configuration of the simulator, including the fault injection options.
struct DobotSimConfig {
  std::string bind_address = "127.0.0.1";
  int dashboard_port = 29999;  //!< 0 = ephemeral (see DobotControllerSim::dashboard_port())
  int motion_port = 30003;     //!< V3 only; 0 = ephemeral
  int feedback_port = 30004;   //!< 0 = ephemeral
  dobot::Dialect dialect = dobot::Dialect::kV4;
  double feedback_period_s = 0.008;  //!< frame period [s]
  JointArray q0_rad{};               //!< initial joint positions [rad]
  //! ServoJ joint range accepted [deg]: ±180 observed on a CR5 V3.5.2.8 (TCP-IP-Protocol-4AXis#5),
  //! J3 limited to the CR10's ±2.861 rad.
  std::array<double, 6> servo_limit_deg{179.909, 179.909, 163.923, 179.909, 179.909, 180.0};
  double servo_t_min_s = -1.0;   //!< ServoJ t minimum [s]; < 0: V3 0.02, V4 0.004 (V4.6.0+)
  double enable_delay_s = 0.05;  //!< EnableRobot() to RobotMode 5 [s]
  double idle_after_s = 0.2;     //!< RUNNING (7) back to ENABLE (5) this long after the last ServoJ
  bool start_powered_off = false;  //!< start in POWEROFF (3); PowerOn() takes power_on_time_s
  double power_on_time_s = 0.5;    //!< (the real controller takes about 10 s)
  std::uint8_t robot_type = 10;    //!< feedback RobotType: 10 = CR10, 120 = CR10A/CR10V2
  //! The arm behind the protocol: Cr10Plant on the default CR10 model (servo lag, drive limits,
  //! Newton-Euler torques, sensor noise seeded by plant.seed). Noise-free here, so that a frame
  //! carries the plant's exact state; cr10-sim adds Cr10Plant's default noise.
  Cr10PlantParams plant = [] {
    Cr10PlantParams p;
    p.q_noise_rad = 0.0;
    p.qd_noise_radps = 0.0;
    return p;
  }();

  // Fault injection.
  double drop_after_s = 0.0;   //!< close every client once, this long after start (0: never)
  double reply_delay_s = 0.0;  //!< delay of every reply [s]
  SimEnableBehaviour enable = SimEnableBehaviour::kNormal;
  bool not_tcp_mode = false;   //!< answer every request `Control Mode Is Not Tcp`
  double alarm_after_s = 0.0;  //!< raise an alarm (RobotMode 9) this long after start (0: never)
  int misalign_every_n_frames = 0;  //!< insert garbage bytes before every Nth frame (0: never)
  int corrupt_every_n_frames = 0;   //!< corrupt the TestValue of every Nth frame (0: never)
  int truncate_every_n_frames = 0;  //!< send only truncate_keep_bytes of every Nth frame (0: never)
  std::size_t truncate_keep_bytes = 1000;  //!< bytes of a truncated frame sent, [1, 1439]
  bool start_mid_frame = false;            //!< a new feedback client first gets the tail of a frame
  std::uint64_t seed = 1;                  //!< garbage bytes (Xoshiro256)
};

//! One ServoJ the simulator accepted, in protocol units.
struct SimServoRecord {
  std::array<double, 6> q_deg{};     //!< joint targets [deg]
  double t_s = 0.1;                  //!< `t` (default 0.1 if not given) [s]
  double lookahead = 50.0;           //!< lookahead_time / aheadtime (default 50)
  double gain = 500.0;               //!< gain (default 500)
  bool t_given = false;              //!< `t` was in the request
  std::int64_t receive_time_ns = 0;  //!< CLOCK_MONOTONIC [ns] right after recv() returned it
  std::string text;                  //!< the request as received
};

//! Counters of the simulator.
struct SimStats {
  std::uint64_t frames_sent = 0;
  std::uint64_t requests = 0;
  std::uint64_t servoj_accepted = 0;
  std::uint64_t servoj_rejected = 0;
  std::uint64_t dashboard_refused = 0;  //!< second dashboard clients closed at once
  std::uint64_t drops = 0;              //!< times all clients were dropped
  std::uint64_t accepted_connections = 0;
  std::uint64_t frames_truncated = 0;  //!< frames sent cut short
  std::uint64_t acks_garbled = 0;      //!< ServoJ replies replaced by garbage
  std::uint64_t acks_dropped = 0;      //!< V4 ServoJ replies not sent
};

//! Loopback CR10 controller. start() binds and starts the server thread; stop() or the destructor
//! ends it.
class DobotControllerSim {
 public:
  //! Builds the plant from cfg.plant. Throws std::invalid_argument if cfg.plant.validate() fails.
  explicit DobotControllerSim(DobotSimConfig cfg);
  ~DobotControllerSim();
  DobotControllerSim(const DobotControllerSim&) = delete;
  DobotControllerSim& operator=(const DobotControllerSim&) = delete;

  //! Binds the listeners and starts the server thread. False with a message on failure.
  bool start(std::string& error);
  //! Closes everything and joins the thread. Idempotent.
  void stop();

  //! Bound ports (the real ones when configured as 0); -1 before start() / for V4 motion.
  [[nodiscard]] int dashboard_port() const;
  [[nodiscard]] int motion_port() const;
  [[nodiscard]] int feedback_port() const;

  // Fault injection at run time.
  void drop_connections();                  //!< close every client now
  void inject_misalign(std::size_t bytes);  //!< garbage bytes before the next frame
  void inject_corrupt_frame();              //!< the next frame gets a wrong TestValue
  //! The next `count` frames are cut to their first keep_bytes bytes ([1, 1439]); the frame after
  //! a cut one follows at once, as when a sender loses the rest of a frame.
  void inject_truncated_frames(std::size_t keep_bytes, std::size_t count = 1);
  //! The replies to the next `count` accepted ServoJ are garbage bytes ending in ';' (V3: sent on
  //! the motion port, where a success is otherwise silent).
  void inject_garbage_acks(std::size_t count = 1);
  //! The next `count` accepted ServoJ get no reply (V4; V3 sends none anyway).
  void inject_missing_acks(std::size_t count = 1);
  void raise_alarm(int alarm_id = 22);  //!< RobotMode 9 until ClearError()
  //! RobotMode 4 (DISABLED), as when the robot's own stop or the teach pendant disables it; the
  //! next EnableRobot() takes enable_delay_s again.
  void disable_robot();
  void set_enable_behaviour(SimEnableBehaviour b);
  void set_not_tcp_mode(bool on);
  void set_reply_delay(double seconds);
  void set_feedback_paused(bool paused);  //!< stop sending frames (staleness tests)

  // Observation.
  [[nodiscard]] int robot_mode() const;  //!< raw RobotMode value of the dialect
  //! Accepted ServoJ, oldest first (the first 100000).
  [[nodiscard]] std::vector<SimServoRecord> servo_log() const;
  [[nodiscard]] std::vector<std::string> request_log() const;  //!< every request received
  [[nodiscard]] SimStats stats() const;
  [[nodiscard]] JointArray q_rad() const;  //!< measured joint positions (as in the frames) [rad]
  [[nodiscard]] const DobotSimConfig& config() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cr10::hal
