#pragma once
// CanopenLink: RobotLink to six CiA 402 drives in cyclic synchronous position mode (mode 8) over
// a CAN bus (SocketCAN, or any CanTransport).
//
// Bring-up on request_activation() (docs/canopen.md): NMT reset communication and boot-up of every
// node; SDO: heartbeat producer 0x1017, modes of operation 0x6060 = 8, interpolation period 0x60C2,
// optionally the RPDO/TPDO COB-IDs, transmission type and mappings; read back 0x6061; NMT start;
// controlword 0x06, 0x07, 0x0F on consecutive SYNC cycles (a fault is reset first with a rising
// edge of bit 7) with the target position copied from the actual position. Then every SYNC
// period: one RPDO per node (controlword, target position in counts), SYNC; the drives answer
// with a TPDO (statusword, actual position, torque). Heartbeats and TPDO ages are monitored;
// a lost heartbeat or TPDO, a bus-off error frame or a transport error latch kLinkLost; a drive
// fault or an EMCY kDriveFault; a drive leaving Operation Enabled or NMT Operational kNotEnabled
// (hal::LinkFault; last_error() names the node and what it saw), until an activation succeeds.
// After a fault the link keeps streaming the core's commands to the drives that still follow
// them, so the controlled stop is executed by the healthy axes.
//
// Threads (Mode::kThreaded, deployment): one I/O thread owns the transport; it wakes on
// received frames and on absolute SYNC deadlines (every sync_every_n_ticks * tick_period_s).
// read() and write() only touch the LinkRuntime's mailboxes and atomics
// (hal_linux/link_runtime.hpp: the fault latch, mailboxes, diagnostics and I/O thread this link
// shares with DobotTcpLink). Mode::kLockstep (host tests): no thread; read() receives and monitors
// at the tick's time, every N-th write() sends the RPDOs and the SYNC, and the bring-up advances
// the world through a pump callback. A run is then a pure function of its inputs.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "hal/can_transport.hpp"
#include "hal/robot_link.hpp"
#include "hal_codec/canopen_config.hpp"

namespace cr10::hal {

//! Counters; monotonic since construction. Read from any thread.
struct CanopenLinkStats {
  std::uint64_t syncs = 0;           //!< SYNC frames sent
  std::uint64_t rpdos = 0;           //!< RPDO frames sent
  std::uint64_t tpdos = 0;           //!< TPDO frames received
  std::uint64_t feedbacks = 0;       //!< complete feedback sets published (all six TPDOs)
  std::uint64_t heartbeats = 0;      //!< heartbeat / boot-up frames received
  std::uint64_t emcys = 0;           //!< EMCY frames received
  std::uint64_t error_frames = 0;    //!< CAN error frames received
  std::uint64_t sdo_requests = 0;    //!< SDO requests sent
  std::uint64_t tx_full = 0;         //!< frames dropped because the transmit queue was full
  std::uint64_t stale_commands = 0;  //!< SYNC cycles that re-sent the previous target
  std::uint64_t link_faults = 0;     //!< faults latched
  std::uint64_t activations = 0;     //!< successful activations
};

class CanopenLink final : public RobotLink {
 public:
  enum class Mode : std::uint8_t { kThreaded, kLockstep };
  //! Lockstep only: lets the bus peers run, advances the test clock one step and returns the
  //! new monotonic time [ns]. Called by request_activation() (and deactivate()) between
  //! bring-up steps.
  using Pump = std::function<std::int64_t()>;

  //! Threaded, over SocketCAN on cfg.interface (opened by init()). No I/O here.
  explicit CanopenLink(canopen::CanopenConfig cfg);
  //! Over `transport` (e.g. a SocketpairTransport end) in `mode`. No I/O here.
  CanopenLink(canopen::CanopenConfig cfg, std::unique_ptr<CanTransport> transport, Mode mode);
  ~CanopenLink() override;
  CanopenLink(const CanopenLink&) = delete;
  CanopenLink& operator=(const CanopenLink&) = delete;

  //! Lockstep: sets the pump the bring-up uses. Main thread, before init().
  void set_pump(Pump pump);

  //! Validates the configuration, opens the SocketCAN interface if no transport was given
  //! (receive filters for the nodes' heartbeat, EMCY, SDO and TPDO COB-IDs; error frames on)
  //! and starts the I/O thread (threaded mode). Main thread. False with a message on failure
  //! ("no kernel CAN support", "interface 'can0' does not exist", "link.can.<key>: ...").
  [[nodiscard]] bool init(std::string& error) override;

  //! Starts the bring-up sequence of the file comment and returns: it resets faulted drives
  //! and clears a latched fault once every drive is in Operation Enabled (kActive); it takes at
  //! most bootup_timeout_s + 48 sdo_timeout_s + bootup_timeout_s + enable_timeout_s, else
  //! kFailed with a message naming the node, the joint and the step (last_error()). Threaded:
  //! the I/O thread runs it; wait-free. Lockstep: it runs inside this call, through the pump.
  void request_activation() noexcept override;
  [[nodiscard]] LinkActivation activation() const noexcept override;

  //! Latest complete feedback (SI units: q from 0x6064 counts, qd from 0x606C if mapped else
  //! from successive positions, tau from 0x6077 per mille of rated torque), mode kEnable while
  //! streaming, and the newest command sent (see write()). kNoData before the first feedback;
  //! kNotReady when not activated; kDisconnected after a heartbeat/TPDO timeout, bus off or
  //! transport failure (kLinkLost); kFault after a drive fault, EMCY, NMT change or bad command.
  //! Tick thread, wait-free, no allocation. Lockstep: receives and monitors at `now_ns` first.
  [[nodiscard]] DeviceStatus read(std::int64_t now_ns, RobotFeedback& out) noexcept override;

  //! Hands the command to the SYNC cycle (threaded: wait-free slot; the I/O thread sends the
  //! newest one at each SYNC, and re-sends the previous target when no newer command arrived).
  //! Lockstep: every N-th call sends the RPDOs and the SYNC at cmd.tick_time_ns.
  //! A command is sent when a SYNC cycle first queues its target in every node's RPDO; read()
  //! reports it with that time (threaded: platform::monotonic_ns() after the RPDOs were queued;
  //! lockstep: cmd.tick_time_ns). A command replaced before the next cycle is never sent.
  //! kNotReady until an activation succeeded; after a fault kFault / kDisconnected (the command is
  //! still forwarded to the drives that follow it).
  [[nodiscard]] DeviceStatus write(const ServoCommand& cmd) noexcept override;

  //! Waits for an activation in progress, then stops streaming: Disable Operation (0x07) to
  //! every node on the next cycle. Idempotent. Main thread.
  void deactivate() noexcept override;

  //! "can:IFACE" (or "can:" + the transport's name).
  [[nodiscard]] const char* name() const noexcept override;

  //! Stops and joins the I/O thread; streaming ends. Idempotent; also done by the destructor,
  //! which closes the transport.
  void shutdown() noexcept override;

  //! The latched fault (kNone when healthy). Any thread.
  [[nodiscard]] LinkFault fault() const noexcept override;
  //! The latched fault's text ("...: TPDO timeout ... (node 3, joint 3)"), then the last
  //! bring-up failure if any; without a fault that failure alone (empty if none). Not the tick.
  [[nodiscard]] std::string last_error() const override;

  [[nodiscard]] CanopenLinkStats stats() const noexcept;   //!< any thread
  [[nodiscard]] std::uint8_t fault_node() const noexcept;  //!< node of the fault, 0 if none
  [[nodiscard]] bool armed() const noexcept;               //!< streaming in Operation Enabled
  [[nodiscard]] const canopen::CanopenConfig& config() const noexcept;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cr10::hal
