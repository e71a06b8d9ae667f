#include "hal_linux/canopen_link.hpp"

#include <poll.h>
#include <time.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <thread>
#include <vector>

#include "hal_codec/canopen.hpp"
#include "hal_linux/link_runtime.hpp"
#include "hal_linux/socketcan_transport.hpp"
#include "platform/clock.hpp"

namespace cr10::hal {
namespace {

namespace co = cr10::hal::canopen;

std::int64_t to_ns(double s) noexcept {
  return static_cast<std::int64_t>(std::llround(s * 1e9));
}

// What the engine saw when it latched a fault: the protocol's own words for last_error(), kept
// with the node in the fault's detail (node | event << 8). The cause itself is a hal::LinkFault.
enum class BusEvent : std::uint8_t {
  kHeartbeatLost,  // a node's heartbeat is older than heartbeat_timeout_s
  kPdoTimeout,     // a node's TPDO is older than pdo_timeout_s
  kBusOff,         // an error frame reported bus off
  kTransport,      // the transport failed (interface down, peer closed)
  kDriveFault,     // a drive's statusword shows Fault / Fault Reaction Active
  kEmergency,      // a node sent an EMCY with a non-zero error code
  kDriveDisabled,  // a drive left Operation Enabled without a fault
  kNmtState,       // a node left NMT Operational (heartbeat state) or rebooted
  kBadCommand,     // a joint target that is non-finite or beyond the counts range
};

LinkFault cause_of(BusEvent e) noexcept {
  switch (e) {
    case BusEvent::kHeartbeatLost:
    case BusEvent::kPdoTimeout:
    case BusEvent::kBusOff:
    case BusEvent::kTransport:
      return LinkFault::kLinkLost;
    case BusEvent::kDriveFault:
    case BusEvent::kEmergency:
      return LinkFault::kDriveFault;
    case BusEvent::kDriveDisabled:
    case BusEvent::kNmtState:
      return LinkFault::kNotEnabled;
    case BusEvent::kBadCommand:
      return LinkFault::kBadCommand;
  }
  return LinkFault::kLinkLost;
}

const char* event_text(BusEvent e) noexcept {
  switch (e) {
    case BusEvent::kHeartbeatLost:
      return "heartbeat lost (older than heartbeat_timeout_s)";
    case BusEvent::kPdoTimeout:
      return "TPDO timeout (older than pdo_timeout_s)";
    case BusEvent::kBusOff:
      return "CAN bus off";
    case BusEvent::kTransport:
      return "CAN transport failed";
    case BusEvent::kDriveFault:
      return "statusword shows Fault";
    case BusEvent::kEmergency:
      return "EMCY with a non-zero error code";
    case BusEvent::kDriveDisabled:
      return "drive left Operation Enabled";
    case BusEvent::kNmtState:
      return "node left NMT Operational";
    case BusEvent::kBadCommand:
      return "joint target non-finite or beyond the position counts range";
  }
  return "?";
}

//! What read() sees.
struct Snapshot {
  RobotFeedback fb{};
  bool armed = false;
};

//! One bring-up SDO transfer.
struct SdoStep {
  co::SdoMessage msg{};
  bool check = false;  // upload: the value must equal `expect`
  std::uint32_t expect = 0;
};
constexpr std::size_t kMaxSdoSteps = 48;

enum class Phase : std::uint8_t { kIdle, kBootWait, kSdo, kStartWait, kEnable, kArmed, kFailed };

struct NodeState {
  co::JointDrive drive{};
  std::uint8_t id = 0;
  co::Cia402Objects rx{};  // from the TPDO
  co::Cia402Objects tx{};  // for the RPDO
  co::NmtState nmt = co::NmtState::kBootUp;
  bool nmt_known = false;
  bool booted = false;
  std::int64_t last_hb_ns = 0;
  std::int64_t last_tpdo_ns = 0;
  // When the first SYNC since this node's last TPDO was sent [ns]; -1: none unanswered. The
  // PDO watchdog judges a node by the SYNC it left unanswered, never by the time since its last
  // TPDO: a master that was itself late sending SYNC must not blame the node.
  std::int64_t sync_due_ns = -1;
  std::uint64_t tpdo_count = 0;
  std::uint64_t tpdo_sync = 0;  // SYNC count when the last TPDO arrived
  std::int32_t prev_position = 0;
  std::uint64_t prev_sync = 0;
  bool have_prev = false;
  double qd_radps = 0.0;
  std::uint16_t last_cw = 0;
  std::array<SdoStep, kMaxSdoSteps> sdo{};
  std::size_t sdo_count = 0;
  std::size_t sdo_next = 0;
  bool sdo_waiting = false;
  std::int64_t sdo_sent_ns = 0;
};

}  // namespace

struct CanopenLink::Impl {
  Impl(co::CanopenConfig c, std::unique_ptr<CanTransport> t, Mode m)
      : cfg(std::move(c)),
        transport(std::move(t)),
        mode(m),
        rt([this](LinkFault f, std::uint32_t detail) { return describe_fault(f, detail); }) {
    label = "can:" + cfg.interface;
  }

  co::CanopenConfig cfg;
  std::unique_ptr<CanTransport> transport;
  Mode mode;
  std::string label;
  Pump pump;
  // The shared skeleton: fault latch, diagnostics, armed flag, I/O thread (threaded mode).
  LinkRuntime rt;

  // ---- Engine state: owned by the I/O thread (threaded) or the caller (lockstep). ----
  std::array<NodeState, kJointCount> nodes{};
  Phase phase = Phase::kIdle;
  std::int64_t phase_start_ns = 0;
  std::uint64_t sync_count = 0;
  std::uint8_t sync_counter = 0;
  std::uint64_t feedback_seq = 0;
  std::uint64_t published_sync = 0;
  bool have_target = false;
  std::uint64_t last_cmd_seq = 0;
  std::uint64_t writes = 0;
  bool disable_pending = false;
  std::array<char, 256> fail_text{};
  RobotFeedback fb_work{};

  // ---- Shared. ----
  Mailbox<Snapshot> feedback;      // engine -> read() (tick)
  Mailbox<ServoCommand> commands;  // write() (tick) -> I/O thread (threaded mode)
  // True from arming until deactivate() or the next activation, also after a fault: commands are
  // still forwarded so the healthy drives execute the controlled stop.
  std::atomic<bool> streaming{false};
  // Threaded activation / deactivation handshake (tick or main thread <-> I/O thread); the
  // activation's result is rt.activation().
  std::atomic<std::uint32_t> activate_request{0};
  std::atomic<std::uint32_t> deactivate_request{0};
  std::atomic<std::uint32_t> deactivate_done{0};
  std::uint32_t activate_seen = 0;    // I/O thread
  std::uint32_t deactivate_seen = 0;  // I/O thread

  struct {
    std::atomic<std::uint64_t> syncs{0}, rpdos{0}, tpdos{0}, feedbacks{0}, heartbeats{0}, emcys{0},
        error_frames{0}, sdo_requests{0}, tx_full{0}, stale{0}, activations{0};
  } st;

  [[nodiscard]] std::int64_t sync_period_ns() const noexcept {
    return to_ns(co::sync_period_s(cfg));
  }

  static void bump(std::atomic<std::uint64_t>& c) noexcept {
    c.fetch_add(1, std::memory_order_relaxed);
  }

  // Latches a fault; the first cause wins until a successful activation clears it. Wait-free,
  // no allocation: the engine runs on the tick's thread in lockstep mode.
  void latch(BusEvent e, std::uint8_t node) noexcept {
    (void)rt.latch_now(cause_of(e), node | (static_cast<std::uint32_t>(e) << 8));
  }

  // last_error()'s text of a latched cause (never on the tick).
  [[nodiscard]] std::string describe_fault(LinkFault f, std::uint32_t detail) const {
    const auto node = static_cast<std::uint8_t>(detail & 0xFFU);
    std::string text =
        std::string(describe(f)) + ": " + event_text(static_cast<BusEvent>((detail >> 8) & 0xFFU));
    for (std::size_t j = 0; j < kJointCount && node != 0; ++j) {
      if (cfg.joints[j].node_id == node) {
        text += " (node " + std::to_string(node) + ", joint " + std::to_string(j + 1) + ")";
      }
    }
    return text;
  }

  [[nodiscard]] LinkFault current_fault() const noexcept { return rt.fault(); }

  // Ends the bring-up with a message (fixed buffer, no allocation).
  __attribute__((format(printf, 2, 3))) void fail(const char* fmt, ...) noexcept {
    std::va_list args;
    va_start(args, fmt);
    std::vsnprintf(fail_text.data(), fail_text.size(), fmt, args);
    va_end(args);
    phase = Phase::kFailed;
  }

  // Publishes the bring-up's result: its text first (the failure, or none), then the state.
  // The I/O thread (threaded) or the requester (lockstep); a short lock, no allocation.
  void report_activation(bool ok) noexcept {
    if (ok) {
      rt.set_diag({});
    } else {
      rt.set_diagf("CANopen bring-up on %s: %s", label.c_str(), fail_text.data());
    }
    rt.set_activation(ok ? LinkActivation::kActive : LinkActivation::kFailed);
  }

  // True when the transport queued the frame.
  bool send(const CanFrame& f) noexcept {
    const CanIoStatus s = transport->send(f);
    if (s == CanIoStatus::kWouldBlock) {
      bump(st.tx_full);
    } else if (s == CanIoStatus::kError) {
      latch(BusEvent::kTransport, 0);
      if (phase != Phase::kArmed && phase != Phase::kIdle) {
        fail("CAN transport '%s' failed while sending", transport->name());
      }
    }
    return s == CanIoStatus::kOk;
  }

  NodeState* node_by_id(std::uint8_t id) noexcept {
    for (NodeState& n : nodes) {
      if (n.id == id) {
        return &n;
      }
    }
    return nullptr;
  }

  [[nodiscard]] int joint_of(const NodeState& n) const noexcept {
    return static_cast<int>(&n - nodes.data());
  }

  // ---- Bring-up. ----
  void build_sdo_list(NodeState& n) noexcept {
    n.sdo_count = 0;
    auto down = [&n](std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                     std::uint8_t size) {
      SdoStep& s = n.sdo[n.sdo_count++];
      s = SdoStep{};
      s.msg.kind = co::SdoKind::kDownloadRequest;
      s.msg.index = index;
      s.msg.sub = sub;
      s.msg.value = value;
      s.msg.size = size;
    };
    const auto period_ms = static_cast<std::uint32_t>(std::lround(co::sync_period_s(cfg) * 1000.0));
    down(co::kObjHeartbeatProducer, 0, static_cast<std::uint32_t>(cfg.heartbeat_period_ms), 2);
    down(co::kObjModesOfOperation, 0, static_cast<std::uint8_t>(co::kModeCsp), 1);
    down(co::kObjInterpolationPeriod, 1, period_ms, 1);
    down(co::kObjInterpolationPeriod, 2, 0xFDU, 1);  // exponent -3: milliseconds
    if (cfg.configure_pdos) {
      const auto pdo = [&](std::uint16_t comm, std::uint16_t map, std::uint32_t cob,
                           const co::PdoMapping& m) {
        down(comm, 1, co::kPdoCobIdInvalid | cob, 4);
        down(map, 0, 0, 1);
        for (std::size_t i = 0; i < m.count; ++i) {
          down(map, static_cast<std::uint8_t>(i + 1), co::mapping_value(m.entries[i]), 4);
        }
        down(map, 0, static_cast<std::uint32_t>(m.count), 1);
        down(comm, 2, co::kPdoTransmissionSynchronous, 1);
        down(comm, 1, cob, 4);
      };
      const auto r = static_cast<std::uint16_t>(cfg.rpdo_number - 1);
      const auto t = static_cast<std::uint16_t>(cfg.tpdo_number - 1);
      pdo(static_cast<std::uint16_t>(co::kObjRpdoCommBase + r),
          static_cast<std::uint16_t>(co::kObjRpdoMapBase + r), cfg.rpdo_cob_base + n.id, cfg.rpdo);
      pdo(static_cast<std::uint16_t>(co::kObjTpdoCommBase + t),
          static_cast<std::uint16_t>(co::kObjTpdoMapBase + t), cfg.tpdo_cob_base + n.id, cfg.tpdo);
    }
    SdoStep& up = n.sdo[n.sdo_count++];
    up = SdoStep{};
    up.msg.kind = co::SdoKind::kUploadRequest;
    up.msg.index = co::kObjModesDisplay;
    up.check = true;
    up.expect = static_cast<std::uint8_t>(co::kModeCsp);
    n.sdo_next = 0;
    n.sdo_waiting = false;
  }

  void send_next_sdo(NodeState& n, std::int64_t now) noexcept {
    if (n.sdo_next >= n.sdo_count) {
      n.sdo_waiting = false;
      return;
    }
    CanFrame f;
    if (!co::encode_sdo(n.id, n.sdo[n.sdo_next].msg, false, f)) {
      fail("node %u: cannot encode SDO %04X:%02X", n.id, n.sdo[n.sdo_next].msg.index,
           n.sdo[n.sdo_next].msg.sub);
      return;
    }
    send(f);
    bump(st.sdo_requests);
    n.sdo_waiting = true;
    n.sdo_sent_ns = now;
  }

  void begin_activation(std::int64_t now) noexcept {
    phase = Phase::kIdle;
    receive_all(now);  // drop stale boot-ups and replies so only fresh answers count
    // A latched fault stays until the bring-up succeeds (cleared when the drives are armed).
    rt.disarm();
    streaming.store(false, std::memory_order_release);
    fail_text[0] = '\0';
    for (std::size_t j = 0; j < kJointCount; ++j) {
      NodeState& n = nodes[j];
      n.booted = false;
      n.nmt_known = false;
      n.tpdo_count = 0;
      n.sync_due_ns = -1;
      n.have_prev = false;
      n.last_cw = co::kCwDisableVoltage;
      send(co::encode_nmt(co::NmtCommand::kResetCommunication, n.id));
    }
    have_target = false;
    phase = Phase::kBootWait;
    phase_start_ns = now;
  }

  void send_sync(std::int64_t now) noexcept {
    for (NodeState& n : nodes) {
      if (n.sync_due_ns < 0) {
        n.sync_due_ns = now;
      }
    }
    std::uint8_t counter = 0;
    if (cfg.sync_counter) {
      sync_counter = static_cast<std::uint8_t>(sync_counter >= 240 ? 1 : sync_counter + 1);
      counter = sync_counter;
    }
    send(co::encode_sync(cfg.sync_cob_id, counter));
    ++sync_count;
    bump(st.syncs);
  }

  // True when the node's RPDO was queued to the transport.
  bool send_rpdo(NodeState& n) noexcept {
    CanFrame f;
    if (co::pack_pdo(cfg.rpdo_cob_base + n.id, cfg.rpdo, n.tx, f)) {
      const bool queued = send(f);
      bump(st.rpdos);
      n.last_cw = n.tx.controlword;
      return queued;
    }
    return false;
  }

  // One SYNC period of the bring-up or of streaming. `cmd` is the newest command (or null).
  void cycle(std::int64_t now, const ServoCommand* cmd) noexcept {
    switch (phase) {
      case Phase::kIdle:
      case Phase::kFailed:
        if (disable_pending) {
          for (NodeState& n : nodes) {
            n.tx.controlword = co::kCwSwitchOn;  // Disable Operation
            send_rpdo(n);
          }
          send_sync(now);
          disable_pending = false;
        }
        return;
      case Phase::kBootWait: {
        bool all = true;
        for (NodeState& n : nodes) {
          all = all && n.booted;
        }
        if (all) {
          for (NodeState& n : nodes) {
            build_sdo_list(n);
            send_next_sdo(n, now);
          }
          phase = Phase::kSdo;
          phase_start_ns = now;
        } else if (now - phase_start_ns > to_ns(cfg.bootup_timeout_s)) {
          for (NodeState& n : nodes) {
            if (!n.booted) {
              fail(
                  "node %u (joint %d): no boot-up message within %.3f s after NMT reset "
                  "communication",
                  n.id, joint_of(n) + 1, cfg.bootup_timeout_s);
              break;
            }
          }
        }
        return;
      }
      case Phase::kSdo: {
        bool all = true;
        for (NodeState& n : nodes) {
          if (n.sdo_waiting && now - n.sdo_sent_ns > to_ns(cfg.sdo_timeout_s)) {
            fail("node %u (joint %d): no reply to SDO %04X:%02X within %.3f s", n.id,
                 joint_of(n) + 1, n.sdo[n.sdo_next].msg.index, n.sdo[n.sdo_next].msg.sub,
                 cfg.sdo_timeout_s);
            return;
          }
          all = all && n.sdo_next >= n.sdo_count;
        }
        if (all) {
          for (NodeState& n : nodes) {
            send(co::encode_nmt(co::NmtCommand::kStart, n.id));
          }
          phase = Phase::kStartWait;
          phase_start_ns = now;
        }
        return;
      }
      case Phase::kStartWait: {
        bool all = true;
        for (NodeState& n : nodes) {
          all = all && n.nmt_known && n.nmt == co::NmtState::kOperational;
        }
        if (all) {
          phase = Phase::kEnable;
          phase_start_ns = now;
          break;  // first enable cycle now
        }
        if (now - phase_start_ns > to_ns(cfg.bootup_timeout_s)) {
          for (NodeState& n : nodes) {
            if (!(n.nmt_known && n.nmt == co::NmtState::kOperational)) {
              fail(
                  "node %u (joint %d): not operational %.3f s after NMT start (heartbeat "
                  "state: %s)",
                  n.id, joint_of(n) + 1, cfg.bootup_timeout_s,
                  n.nmt_known ? co::to_string(n.nmt) : "none");
              break;
            }
          }
        }
        return;
      }
      case Phase::kEnable:
      case Phase::kArmed:
        break;
    }

    if (phase == Phase::kEnable) {
      bool all = true;
      for (NodeState& n : nodes) {
        const co::State402 s =
            n.tpdo_count > 0 ? co::decode_statusword(n.rx.statusword) : co::State402::kUnknown;
        // Safety: the target follows the actual position until the drive is enabled, so the
        // first target after enabling causes no jump.
        n.tx.target_position = n.rx.position_actual;
        n.tx.controlword =
            n.tpdo_count > 0 ? co::controlword_toward_enabled(s, n.last_cw) : co::kCwDisableVoltage;
        all = all && s == co::State402::kOperationEnabled && n.tpdo_sync == sync_count &&
              n.tpdo_count > 0;
      }
      if (all) {
        phase = Phase::kArmed;
        have_target = true;
        last_cmd_seq = 0;
        rt.clear_fault();  // the activation succeeded (the I/O thread; lockstep: its requester)
        rt.arm();
        streaming.store(true, std::memory_order_release);
        bump(st.activations);
      } else if (now - phase_start_ns > to_ns(cfg.enable_timeout_s)) {
        for (NodeState& n : nodes) {
          const co::State402 s = co::decode_statusword(n.rx.statusword);
          if (s != co::State402::kOperationEnabled || n.tpdo_count == 0) {
            fail(
                "node %u (joint %d): not Operation Enabled %.3f s after NMT start "
                "(statusword 0x%04X, %s%s)",
                n.id, joint_of(n) + 1, cfg.enable_timeout_s, n.rx.statusword,
                n.tpdo_count > 0 ? co::to_string(s) : "no TPDO received",
                s == co::State402::kFault ? "; fault reset did not clear it" : "");
            return;
          }
        }
      }
    }

    std::uint64_t new_seq = 0;  // the command whose target this cycle sends for the first time
    if (phase == Phase::kArmed) {
      if (disable_pending) {
        for (NodeState& n : nodes) {
          n.tx.controlword =
              co::kCwSwitchOn;  // Disable Operation: Operation Enabled -> Switched On
        }
        rt.disarm();
        streaming.store(false, std::memory_order_release);
        phase = Phase::kIdle;
        disable_pending = false;
      } else {
        bool fresh = cmd != nullptr && cmd->sequence != last_cmd_seq && cmd->sequence != 0;
        if (fresh) {
          std::array<std::int32_t, kJointCount> counts{};
          bool ok = true;
          for (std::size_t j = 0; j < kJointCount; ++j) {
            ok = ok && co::rad_to_counts(nodes[j].drive, cmd->q_rad[j], counts[j]);
          }
          if (ok) {
            for (std::size_t j = 0; j < kJointCount; ++j) {
              nodes[j].tx.target_position = counts[j];
            }
            last_cmd_seq = cmd->sequence;
            new_seq = cmd->sequence;
          } else {
            latch(BusEvent::kBadCommand, 0);
            fresh = false;
          }
        }
        if (!fresh) {
          bump(st.stale);  // CSP needs a target every SYNC: hold the previous one
        }
        for (NodeState& n : nodes) {
          n.tx.controlword = co::kCwEnableOperation;
        }
      }
    }
    bool all_queued = true;
    for (NodeState& n : nodes) {
      all_queued = send_rpdo(n) && all_queued;
    }
    if (new_seq != 0 && all_queued) {
      // The send stamp: the RPDOs are queued (threaded: the real time now; lockstep: the tick's).
      rt.publish_sent(new_seq, mode == Mode::kThreaded ? platform::monotonic_ns() : now);
    }
    send_sync(now);
  }

  // Watchdogs while streaming; the first cause wins. No allocation.
  void monitor(std::int64_t now) noexcept {
    if (phase != Phase::kArmed || current_fault() != LinkFault::kNone) {
      return;
    }
    for (NodeState& n : nodes) {
      if (n.sync_due_ns >= 0 && now - n.sync_due_ns > to_ns(cfg.pdo_timeout_s)) {
        latch(BusEvent::kPdoTimeout, n.id);
        return;
      }
      if (now - n.last_hb_ns > to_ns(cfg.heartbeat_timeout_s)) {
        latch(BusEvent::kHeartbeatLost, n.id);
        return;
      }
    }
  }

  void publish(std::int64_t now) noexcept {
    RobotFeedback& fb = fb_work;
    for (std::size_t j = 0; j < kJointCount; ++j) {
      const NodeState& n = nodes[j];
      fb.q_rad[j] = co::counts_to_rad(n.drive, n.rx.position_actual);
      fb.qd_radps[j] = n.qd_radps;
      fb.tau_nm[j] = co::permille_to_nm(n.drive, n.rx.torque_actual);
    }
    fb.receive_time_ns = now;
    fb.sequence = ++feedback_seq;
    const bool is_armed = rt.armed();
    fb.mode = is_armed ? RobotMode::kEnable : RobotMode::kDisabled;
    fb.fault_flags = 0;
    for (const NodeState& n : nodes) {
      const co::State402 s = co::decode_statusword(n.rx.statusword);
      if (s == co::State402::kFault || s == co::State402::kFaultReactionActive) {
        fb.fault_flags |= kFeedbackFaultDrive;
        fb.mode = RobotMode::kError;
      }
    }
    Snapshot snap;
    snap.fb = fb;
    snap.armed = is_armed;
    feedback.publish(snap);
    published_sync = sync_count;
    bump(st.feedbacks);
  }

  void on_tpdo(NodeState& n, const CanFrame& f, std::int64_t now) noexcept {
    if (!co::unpack_pdo(f, cfg.tpdo, n.rx)) {
      return;
    }
    bump(st.tpdos);
    n.last_tpdo_ns = now;
    n.sync_due_ns = -1;
    ++n.tpdo_count;
    n.tpdo_sync = sync_count;
    if (cfg.tpdo.maps(co::kObjVelocityActual)) {
      n.qd_radps = co::counts_to_radps(n.drive, n.rx.velocity_actual);
    } else if (n.have_prev && sync_count > n.prev_sync) {
      const double dt_s = static_cast<double>(sync_count - n.prev_sync) * co::sync_period_s(cfg);
      n.qd_radps = dt_s > 0.0 ? (co::counts_to_rad(n.drive, n.rx.position_actual) -
                                 co::counts_to_rad(n.drive, n.prev_position)) /
                                    dt_s
                              : 0.0;
    }
    n.prev_position = n.rx.position_actual;
    n.prev_sync = sync_count;
    n.have_prev = true;
    if (phase == Phase::kArmed && current_fault() == LinkFault::kNone) {
      const co::State402 s = co::decode_statusword(n.rx.statusword);
      if (s == co::State402::kFault || s == co::State402::kFaultReactionActive) {
        latch(BusEvent::kDriveFault, n.id);
      } else if (s != co::State402::kOperationEnabled) {
        latch(BusEvent::kDriveDisabled, n.id);
      }
    }
    bool complete = published_sync != sync_count;
    for (const NodeState& m : nodes) {
      complete = complete && m.tpdo_sync == sync_count && m.tpdo_count > 0;
    }
    if (complete) {
      publish(now);
    }
  }

  void on_sdo(NodeState& n, const co::SdoMessage& m, std::int64_t now) noexcept {
    if (phase != Phase::kSdo || !n.sdo_waiting || n.sdo_next >= n.sdo_count) {
      return;
    }
    const SdoStep& step = n.sdo[n.sdo_next];
    if (m.index != step.msg.index || m.sub != step.msg.sub) {
      return;  // a late reply to something else
    }
    if (m.kind == co::SdoKind::kAbort) {
      fail("node %u (joint %d): SDO %s %04X:%02X aborted: 0x%08X (%s)", n.id, joint_of(n) + 1,
           step.msg.kind == co::SdoKind::kUploadRequest ? "upload" : "download", m.index, m.sub,
           m.abort_code, co::describe_sdo_abort(m.abort_code));
      return;
    }
    const bool expected = step.msg.kind == co::SdoKind::kUploadRequest
                              ? m.kind == co::SdoKind::kUploadResponse
                              : m.kind == co::SdoKind::kDownloadResponse;
    if (!expected) {
      fail("node %u (joint %d): unexpected SDO reply to %04X:%02X", n.id, joint_of(n) + 1, m.index,
           m.sub);
      return;
    }
    if (step.check && m.value != step.expect) {
      fail(
          "node %u (joint %d): %04X:%02X reads %u, expected %u (the drive did not accept "
          "cyclic synchronous position mode)",
          n.id, joint_of(n) + 1, m.index, m.sub, m.value, step.expect);
      return;
    }
    ++n.sdo_next;
    send_next_sdo(n, now);
  }

  void on_frame(const CanFrame& f, std::int64_t now) noexcept {
    if (co::is_error_frame(f)) {
      bump(st.error_frames);
      if (co::is_bus_off(f)) {
        latch(BusEvent::kBusOff, 0);
        if (phase != Phase::kArmed && phase != Phase::kIdle && phase != Phase::kFailed) {
          fail("CAN bus off (error frame 0x%08X) during bring-up", f.id);
        }
      }
      return;
    }
    std::uint8_t id = 0;
    co::NmtState state{};
    if (co::decode_heartbeat(f, id, state)) {
      NodeState* n = node_by_id(id);
      if (n == nullptr) {
        return;
      }
      bump(st.heartbeats);
      n->last_hb_ns = now;
      n->nmt = state;
      n->nmt_known = true;
      if (state == co::NmtState::kBootUp) {
        n->booted = true;
      }
      if (phase == Phase::kArmed && state != co::NmtState::kOperational) {
        latch(BusEvent::kNmtState, id);
      }
      return;
    }
    co::Emcy e;
    if (co::decode_emcy(f, id, e)) {
      NodeState* n = node_by_id(id);
      if (n != nullptr) {
        bump(st.emcys);
        if (e.error_code != 0 && phase == Phase::kArmed) {
          latch(BusEvent::kEmergency, id);
        }
      }
      return;
    }
    co::SdoMessage m;
    if (co::decode_sdo(f, true, id, m)) {
      if (NodeState* n = node_by_id(id)) {
        on_sdo(*n, m, now);
      }
      return;
    }
    const std::uint32_t tid = f.id & kCanSffMask;
    if (tid > cfg.tpdo_cob_base && tid - cfg.tpdo_cob_base <= 127U) {
      if (NodeState* n = node_by_id(static_cast<std::uint8_t>(tid - cfg.tpdo_cob_base))) {
        on_tpdo(*n, f, now);
      }
    }
  }

  // Drains every pending frame; a transport failure latches kTransport.
  void receive_all(std::int64_t now) noexcept {
    CanFrame f;
    for (int i = 0; i < 1024; ++i) {
      const CanIoStatus s = transport->receive(f);
      if (s == CanIoStatus::kWouldBlock) {
        return;
      }
      if (s == CanIoStatus::kError) {
        latch(BusEvent::kTransport, 0);
        if (phase != Phase::kArmed && phase != Phase::kIdle && phase != Phase::kFailed) {
          fail("CAN transport '%s' failed while receiving", transport->name());
        }
        return;
      }
      on_frame(f, now);
    }
  }

  // ---- Threaded mode: the I/O thread. ----
  void run() noexcept {
    const std::int64_t period = sync_period_ns();
    std::int64_t next = platform::monotonic_ns() + period;
    std::uint32_t reported = 0;
    std::int64_t activation_start = 0;
    while (rt.running()) {
      std::int64_t now = platform::monotonic_ns();
      const std::int64_t wait_ns = std::max<std::int64_t>(0, std::min(next - now, period));
      pollfd p{transport->poll_fd(), POLLIN, 0};
      const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000),
                        static_cast<long>(wait_ns % 1'000'000'000)};
      (void)::ppoll(&p, p.fd >= 0 ? 1 : 0, &ts, nullptr);
      now = platform::monotonic_ns();
      receive_all(now);
      const std::uint32_t req = activate_request.load(std::memory_order_acquire);
      if (req != activate_seen) {
        activate_seen = req;
        begin_activation(now);
        activation_start = now;
      }
      const std::uint32_t dreq = deactivate_request.load(std::memory_order_acquire);
      if (dreq != deactivate_seen) {
        deactivate_seen = dreq;
        disable_pending = true;
      }
      monitor(now);
      if (now >= next) {
        ServoCommand cmd{};
        const bool have = commands.published() > 0;
        (void)commands.read(cmd);  // the newest (or the previous: then re-sent as stale)
        const bool was_disabling = disable_pending;
        cycle(now, have ? &cmd : nullptr);
        if (was_disabling && !disable_pending) {
          deactivate_done.store(deactivate_seen, std::memory_order_release);
        }
        next += period;
        if (now >= next) {  // overrun: skip the missed periods, never burst
          next += ((now - next) / period + 1) * period;
        }
      }
      if (activate_seen != reported && phase != Phase::kArmed && phase != Phase::kFailed &&
          now - activation_start > to_ns(activation_budget_s())) {
        fail("bring-up did not finish within %.3f s", activation_budget_s());
      }
      if (activate_seen != reported && (phase == Phase::kArmed || phase == Phase::kFailed)) {
        report_activation(phase == Phase::kArmed);
        reported = activate_seen;
      }
    }
  }

  [[nodiscard]] double activation_budget_s() const noexcept {
    return 2.0 * cfg.bootup_timeout_s + static_cast<double>(kMaxSdoSteps) * cfg.sdo_timeout_s +
           cfg.enable_timeout_s + 10.0 * co::sync_period_s(cfg);
  }
};

CanopenLink::CanopenLink(co::CanopenConfig cfg)
    : impl_(std::make_unique<Impl>(std::move(cfg), nullptr, Mode::kThreaded)) {}

CanopenLink::CanopenLink(co::CanopenConfig cfg, std::unique_ptr<CanTransport> transport, Mode mode)
    : impl_(std::make_unique<Impl>(std::move(cfg), std::move(transport), mode)) {
  if (impl_->transport != nullptr) {
    impl_->label = std::string("can:") + impl_->transport->name();
  }
}

CanopenLink::~CanopenLink() {
  shutdown();
}

void CanopenLink::set_pump(Pump pump) {
  impl_->pump = std::move(pump);
}

const co::CanopenConfig& CanopenLink::config() const noexcept {
  return impl_->cfg;
}

const char* CanopenLink::name() const noexcept {
  return impl_->label.c_str();
}

LinkFault CanopenLink::fault() const noexcept {
  return impl_->rt.fault();
}

std::uint8_t CanopenLink::fault_node() const noexcept {
  return impl_->rt.fault() == LinkFault::kNone
             ? 0
             : static_cast<std::uint8_t>(impl_->rt.fault_detail() & 0xFFU);
}

bool CanopenLink::armed() const noexcept {
  return impl_->rt.armed();
}

std::string CanopenLink::last_error() const {
  return impl_->rt.last_error();
}

CanopenLinkStats CanopenLink::stats() const noexcept {
  const auto& s = impl_->st;
  CanopenLinkStats r;
  r.syncs = s.syncs.load(std::memory_order_relaxed);
  r.rpdos = s.rpdos.load(std::memory_order_relaxed);
  r.tpdos = s.tpdos.load(std::memory_order_relaxed);
  r.feedbacks = s.feedbacks.load(std::memory_order_relaxed);
  r.heartbeats = s.heartbeats.load(std::memory_order_relaxed);
  r.emcys = s.emcys.load(std::memory_order_relaxed);
  r.error_frames = s.error_frames.load(std::memory_order_relaxed);
  r.sdo_requests = s.sdo_requests.load(std::memory_order_relaxed);
  r.tx_full = s.tx_full.load(std::memory_order_relaxed);
  r.stale_commands = s.stale.load(std::memory_order_relaxed);
  r.link_faults = impl_->rt.faults_latched();
  r.activations = s.activations.load(std::memory_order_relaxed);
  return r;
}

bool CanopenLink::init(std::string& error) {
  Impl& m = *impl_;
  if (!m.rt.check_first_init(error)) {
    return false;
  }
  if (!co::validate(m.cfg, error)) {
    error = "link.can." + error;
    return false;
  }
  for (std::size_t j = 0; j < kJointCount; ++j) {
    m.nodes[j].drive = m.cfg.joints[j];
    m.nodes[j].id = m.cfg.joints[j].node_id;
  }
  if (m.transport == nullptr) {
    std::vector<CanFilter> filters;
    for (const co::JointDrive& d : m.cfg.joints) {
      for (const std::uint32_t base :
           {co::kCobEmcyBase, co::kCobSdoTxBase, co::kCobHeartbeatBase, m.cfg.tpdo_cob_base}) {
        filters.push_back(CanFilter{base + d.node_id, kCanSffMask | kCanEffFlag | kCanRtrFlag});
      }
    }
    auto t = std::make_unique<SocketCanTransport>();
    const CanOpenError e = t->open(m.cfg.interface, filters, error);
    if (e != CanOpenError::kNone) {
      m.rt.latch(LinkFault::kConnectFailed, error);
      return false;
    }
    m.transport = std::move(t);
  }
  if (m.mode == Mode::kLockstep && !m.pump) {
    error = "lockstep CanopenLink needs a pump (set_pump) before init()";
    return false;
  }
  m.rt.clear_fault();  // an earlier init()'s kConnectFailed
  m.rt.set_transport_up(true);
  if (m.mode == Mode::kThreaded) {
    m.rt.start_io([&m] { m.run(); });
  }
  m.rt.set_started(true);
  return true;
}

void CanopenLink::shutdown() noexcept {
  Impl& m = *impl_;
  m.rt.stop_io();
  m.streaming.store(false, std::memory_order_release);
  m.rt.set_started(false);
}

// Threaded: the I/O thread runs the bring-up and publishes its result (report_activation()).
// Lockstep (a simulation and test mode): the bring-up runs here, through the pump.
void CanopenLink::request_activation() noexcept {
  Impl& m = *impl_;
  if (!m.rt.started()) {
    std::snprintf(m.fail_text.data(), m.fail_text.size(), "activation before a successful init()");
    m.report_activation(false);
    return;
  }
  if (m.rt.activation() == LinkActivation::kActivating) {
    return;  // one runs: the same request
  }
  m.rt.set_activation(LinkActivation::kActivating);
  if (m.mode == Mode::kThreaded) {
    m.activate_request.fetch_add(1, std::memory_order_acq_rel);
    return;
  }
  std::int64_t now = m.pump();
  const std::int64_t deadline = now + to_ns(m.activation_budget_s());
  m.begin_activation(now);
  while (m.phase != Phase::kArmed && m.phase != Phase::kFailed && now < deadline) {
    now = m.pump();
    m.receive_all(now);
    m.cycle(now, nullptr);
  }
  if (m.phase != Phase::kArmed && m.phase != Phase::kFailed) {
    m.fail("bring-up did not finish within %.3f s", m.activation_budget_s());
  }
  m.report_activation(m.phase == Phase::kArmed);
}

LinkActivation CanopenLink::activation() const noexcept {
  return impl_->rt.activation();
}

void CanopenLink::deactivate() noexcept {
  Impl& m = *impl_;
  // An activation in progress ends first (the I/O thread's bring-up has its own budget).
  while (m.mode == Mode::kThreaded && m.rt.running() &&
         m.rt.activation() == LinkActivation::kActivating) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  if (m.rt.activation() != LinkActivation::kInactive) {
    m.rt.set_activation(LinkActivation::kInactive);
  }
  if (!m.rt.started() || !m.streaming.load(std::memory_order_acquire)) {
    m.rt.disarm();
    return;
  }
  if (m.mode == Mode::kLockstep) {
    m.disable_pending = true;
    const std::int64_t now = m.pump ? m.pump() : 0;
    m.receive_all(now);
    m.cycle(now, nullptr);
    return;
  }
  const std::uint32_t req = m.deactivate_request.fetch_add(1, std::memory_order_acq_rel) + 1;
  const std::int64_t deadline = platform::monotonic_ns() + 5 * m.sync_period_ns() + 50'000'000;
  while (m.deactivate_done.load(std::memory_order_acquire) != req &&
         platform::monotonic_ns() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  m.rt.disarm();
  m.streaming.store(false, std::memory_order_release);
}

DeviceStatus CanopenLink::read(std::int64_t now_ns, RobotFeedback& out) noexcept {
  Impl& m = *impl_;
  if (m.mode == Mode::kLockstep && m.rt.started()) {
    m.receive_all(now_ns);
    m.monitor(now_ns);
  }
  Snapshot s;
  (void)m.feedback.read(s);  // a write that raced every attempt: the previous feedback
  out = s.fb;
  const DeviceStatus status = m.rt.feedback_status(out, m.rt.armed(), false);
  if (status == DeviceStatus::kNotReady) {
    out.fault_flags |= kFeedbackFaultNotEnabled;
    out.mode = RobotMode::kDisabled;
  }
  return status;
}

DeviceStatus CanopenLink::write(const ServoCommand& cmd) noexcept {
  Impl& m = *impl_;
  if (!m.streaming.load(std::memory_order_acquire)) {
    const DeviceStatus f = m.rt.fault_status();
    return f == DeviceStatus::kOk ? DeviceStatus::kNotReady : f;
  }
  for (const double q : cmd.q_rad) {
    if (!std::isfinite(q)) {
      m.latch(BusEvent::kBadCommand, 0);
      return DeviceStatus::kFault;
    }
  }
  if (m.mode == Mode::kLockstep) {
    if (m.writes++ % static_cast<std::uint64_t>(m.cfg.sync_every_n_ticks) == 0) {
      m.cycle(cmd.tick_time_ns, &cmd);
    }
  } else {
    m.commands.publish(cmd);
  }
  // After a fault the command still went to the drives that follow it (the controlled stop).
  return m.rt.fault_status();
}

}  // namespace cr10::hal
