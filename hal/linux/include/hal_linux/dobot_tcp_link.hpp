#pragma once
// DobotTcpLink: RobotLink over the Dobot TCP/IP remote-control protocol (dialects V3 and V4).
//
// Ports (Dobot TCP/IP Remote Control Interface Guide V3 2024-01-05, V4.5.1 2024-08-15):
// 29999 dashboard (V4: also motion), 30003 motion (V3 only), 30004 feedback, one 1440-byte
// frame every 8 ms. ServoJ is streamed in degrees with `t` equal to its send period.
//
// Threads: one I/O thread (poll loop on non-blocking sockets with TCP_NODELAY) receives feedback,
// frames replies, sends ServoJ and reconnects with backoff. read() and write() only touch the
// LinkRuntime's mailboxes and atomics (hal_linux/link_runtime.hpp: the fault latch, mailboxes,
// diagnostics and I/O thread this link shares with CanopenLink). A link fault latches: read() and
// write() report kDisconnected/kFault until activate() succeeds again. The link never judges the
// feedback's age (the core does); a closed or failed socket latches kLinkLost at once, and
// activate() reconnects a connection that delivers no feedback frame.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "hal/robot_link.hpp"
#include "hal_codec/dobot_command.hpp"
#include "hal_codec/dobot_config.hpp"
#include "hal_codec/dobot_frame.hpp"

namespace cr10::hal {

//! Counters of a link; monotonic since construction. Read from any thread.
struct DobotLinkStats {
  std::uint64_t frames = 0;               //!< feedback frames decoded
  std::uint64_t resyncs = 0;              //!< feedback stream alignment losses
  std::uint64_t truncated_frames = 0;     //!< frames cut short by the next one (dropped)
  std::uint64_t dropped_bytes = 0;        //!< feedback bytes dropped while resynchronising
  std::uint64_t servo_sent = 0;           //!< ServoJ commands sent
  std::uint64_t servo_stale_dropped = 0;  //!< commands not sent because older than one send period
  std::uint64_t servo_rejected = 0;       //!< ServoJ replies with a non-zero ErrorID
  std::uint64_t servo_acked = 0;          //!< V4 ServoJ acknowledgements matched to a send
  std::uint64_t garbage_replies = 0;      //!< replies that are no reply (unparseable text)
  std::uint64_t replies = 0;              //!< replies framed (all ports)
  std::uint64_t unmatched_replies = 0;    //!< replies nobody waited for (late, after a timeout)
  std::uint64_t reply_overflows = 0;      //!< overlong replies dropped
  std::uint64_t connects = 0;             //!< successful connections (init and reconnects)
  std::uint64_t connect_failures = 0;     //!< failed connection attempts
  std::uint64_t link_faults = 0;          //!< faults latched
};

//! RobotLink to a CR10 controller (or DobotControllerSim) over TCP/IP.
class DobotTcpLink final : public RobotLink {
 public:
  //! Stores the configuration; no I/O.
  explicit DobotTcpLink(DobotLinkConfig cfg);
  ~DobotTcpLink() override;
  DobotTcpLink(const DobotTcpLink&) = delete;
  DobotTcpLink& operator=(const DobotTcpLink&) = delete;

  //! Validates the configuration, connects all sockets (each within connect_timeout_s) and
  //! starts the I/O thread. Main thread. Returns false with a message on failure.
  [[nodiscard]] bool init(std::string& error) override;

  //! Starts the activation on the link's activation thread and returns at once: it waits for
  //! the connection (reconnecting if needed, also when the open connection delivers no feedback
  //! frame within command_timeout_s), sends ClearError() and EnableRobot(), waits until
  //! RobotMode() is ENABLE (5) or RUNNING (7) within enable_timeout_s and a fresh feedback frame
  //! arrived, then clears a latched fault and arms ServoJ streaming (kActive). On failure
  //! kFailed, and last_error() has the message ("... Control Mode Is Not Tcp ...", error code
  //! and meaning, timeout). Tick or main thread; wait-free.
  void request_activation() noexcept override;
  [[nodiscard]] LinkActivation activation() const noexcept override;

  //! Latest feedback (SI units; q from QActual, qd from QDActual, tau from MActual) with its
  //! receive time (CLOCK_MONOTONIC [ns]; its age is the core's to judge), and the newest ServoJ
  //! sent with its send time (see write()). Tick thread.
  //! kNoData before the first frame, kNotReady when the robot is not enabled, kDisconnected /
  //! kFault after a latched fault (a robot alarm or a mode that leaves ENABLE/RUNNING while armed
  //! latches kRobotAlarm / kNotEnabled here). Wait-free, no allocation.
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, RobotFeedback& out) noexcept override;

  //! Publishes the tick's command to the I/O thread (wait-free slot). cmd.tick_time_ns must be
  //! CLOCK_MONOTONIC [ns]: the I/O thread sends it only if newer than the last one sent, at
  //! least (N - 1/2) ticks after it, and not older than one send period; a command replaced in
  //! the slot before the I/O thread took it is never sent. The I/O thread stamps
  //! platform::monotonic_ns() once send() accepted the ServoJ's last byte; read() reports it
  //! (RobotFeedback::sent_sequence, sent_time_ns). kNotReady until an activation succeeded,
  //! kFault/kDisconnected after a fault.
  [[nodiscard]] DeviceStatus write(const ServoCommand& cmd) noexcept override;

  //! Waits for an activation in progress, stops streaming and sends DisableRobot() (best
  //! effort). Idempotent. Main thread.
  void deactivate() noexcept override;

  //! "tcp:HOST (V3)" or "tcp:HOST (V4)".
  [[nodiscard]] const char* name() const noexcept override;

  //! Stops the activation thread (after an activation in progress) and the I/O thread and
  //! closes the sockets. Idempotent; also done by the destructor.
  void shutdown() noexcept override;

  //! The latched fault (kNone when healthy). Any thread.
  [[nodiscard]] LinkFault fault() const noexcept override;

  //! The latched fault's text (the cause's own message, or its description when it was latched
  //! by read()/write(), which cannot allocate), with the connection error if there is one;
  //! without a fault, the last connection error (empty if none). Any thread except the tick.
  [[nodiscard]] std::string last_error() const override;

  //! Sends one dashboard request `command` (e.g. "RobotMode()") and waits for its reply (framed,
  //! without ';') up to command_timeout_s. Main thread or the activation thread, blocking. Returns
  //! false with a message on timeout or when not connected.
  bool request(std::string_view command, std::string& reply, std::string& error);

  //! Counters. Any thread.
  [[nodiscard]] DobotLinkStats stats() const noexcept;

  //! Copies the newest decoded feedback frame (protocol units). False before the first frame.
  bool latest_frame(dobot::FeedbackFrame& out) const noexcept;

  //! True while all sockets are connected. Any thread.
  [[nodiscard]] bool connected() const noexcept;

  [[nodiscard]] const DobotLinkConfig& config() const noexcept;

 private:
  bool activate_blocking(std::string& error);  // the activation thread's body
  bool activate_once(std::string& error);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cr10::hal
