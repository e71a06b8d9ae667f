#pragma once
// Cia402DriveSim: six simulated CiA 402 servo drives (one CANopen node per CR10 joint) on a
// CanTransport, backed by one Cr10Plant. Uses the same codec as CanopenLink.
//
// Each node: NMT slave (boot-up on reset, heartbeat producer 0x1017), SDO server for the
// objects the bring-up writes (0x1017, 0x6060, 0x60C2, 0x1400..0x1403, 0x1600..0x1603,
// 0x1800..0x1803, 0x1A00..0x1A03; uploads of those and of 0x6041, 0x6061, 0x6064), RPDO
// received and applied on SYNC, CiA 402 power state machine, TPDO sent after every SYNC while
// Operational. The factory PDO mapping is RPDO {0x6040, 0x6060}, TPDO {0x6041, 0x6061} (the
// ros2_canopen cia402 test layout) unless told to start with the configured one, so a master
// that does not write the mapping gets the wrong layout.
// The plant follows the target positions of the drives in Operation Enabled; a drive in any
// other state holds its joint where it is.
//
// Fault injection: a drive stops answering (no heartbeat, TPDO or SDO reply), a drive faults
// (EMCY, statusword Fault, holds), a bus-off error frame.
// Deterministic and single-threaded: service(now) does all the work; allocation-free and
// noexcept after construction.
#include <array>
#include <cstdint>

#include "control/cr10_model.hpp"
#include "hal/can_transport.hpp"
#include "hal_codec/canopen_config.hpp"
#include "hal_host/cr10_plant.hpp"

namespace cr10::hal {

class Cia402DriveSim {
 public:
  //! @param bus node ids, COB-IDs, scaling (the same configuration the master uses);
  //! @param transport the drives' end of the bus (kept by reference, must outlive this);
  //! @param q0_rad start pose; @param factory_mapping true: start with the factory PDO layout
  //! (see the file comment), false: with bus.rpdo / bus.tpdo already in place.
  //! Throws std::invalid_argument on invalid plant parameters.
  Cia402DriveSim(const control::Cr10Model& model, const Cr10PlantParams& params,
                 const canopen::CanopenConfig& bus, CanTransport& transport,
                 const JointArray& q0_rad, bool factory_mapping = true);

  //! Handles every frame pending on the transport at time now_ns [ns] (monotonic, never going
  //! back): NMT, SDO, RPDO, SYNC (applies the controlwords and targets, advances the plant to
  //! now_ns, sends the TPDOs), and sends the heartbeats that are due.
  void service(std::int64_t now_ns) noexcept;

  //! Joint `joint` (0..5): its drive stops answering (true) or answers again (false).
  void inject_silence(std::size_t joint, bool silent) noexcept;
  //! Joint `joint`: the drive faults with EMCY `error_code` (e.g. 0x2310 over-current) on the
  //! next service(); a fault reset (rising edge of controlword bit 7) clears it.
  void inject_drive_fault(std::size_t joint, std::uint16_t error_code) noexcept;
  //! Sends an error frame reporting bus off on the next service() (as the master's controller
  //! would deliver it).
  void inject_bus_off() noexcept;
  //! Clears silences (faults stay until reset by the master).
  void clear_injections() noexcept;

  //! The simulated arm.
  [[nodiscard]] const Cr10Plant& plant() const noexcept { return plant_; }
  //! CiA 402 state of a joint's drive.
  [[nodiscard]] canopen::State402 state(std::size_t joint) const noexcept;
  //! NMT state of a joint's node.
  [[nodiscard]] canopen::NmtState nmt_state(std::size_t joint) const noexcept;
  //! SYNC frames handled.
  [[nodiscard]] std::uint64_t syncs() const noexcept { return syncs_; }
  //! Fault resets performed (Fault -> Switch On Disabled).
  [[nodiscard]] std::uint64_t fault_resets() const noexcept { return fault_resets_; }

 private:
  struct Drive {
    canopen::JointDrive cfg{};
    std::uint8_t id = 0;
    canopen::NmtState nmt = canopen::NmtState::kPreOperational;
    canopen::State402 state = canopen::State402::kSwitchOnDisabled;
    canopen::Cia402Objects obj{};
    std::uint16_t applied_cw = 0;
    std::uint16_t pending_cw = 0;
    std::uint16_t heartbeat_ms = 0;
    std::int64_t last_hb_ns = 0;
    std::uint8_t interp_value = 0;
    std::int8_t interp_exp = 0;
    canopen::PdoMapping rpdo{};
    canopen::PdoMapping tpdo{};
    std::uint32_t rpdo_cob = 0;  // bit 31: invalid
    std::uint32_t tpdo_cob = 0;
    std::uint8_t rpdo_type = 0xFF;
    std::uint8_t tpdo_type = 0xFF;
    double target_rad = 0.0;
    bool silent = false;
    bool fault_pending = false;
    std::uint16_t fault_code = 0;
    bool send_bootup = false;
  };

  void reset_communication(Drive& d) noexcept;
  void on_nmt(canopen::NmtCommand c, std::uint8_t node, std::int64_t now_ns) noexcept;
  void on_sdo(Drive& d, const canopen::SdoMessage& m) noexcept;
  bool sdo_write(Drive& d, const canopen::SdoMessage& m, std::uint32_t& abort) noexcept;
  bool sdo_read(const Drive& d, const canopen::SdoMessage& m, std::uint32_t& value,
                std::uint8_t& size, std::uint32_t& abort) const noexcept;
  void on_sync(std::int64_t now_ns) noexcept;
  void send(const CanFrame& f) noexcept;
  void send_heartbeat(Drive& d, std::int64_t now_ns) noexcept;
  Drive* by_id(std::uint8_t id) noexcept;

  Cr10Plant plant_;
  canopen::CanopenConfig bus_;
  CanTransport& transport_;
  std::array<Drive, kJointCount> drives_{};
  std::int64_t last_sync_ns_ = -1;
  std::uint64_t syncs_ = 0;
  std::uint64_t fault_resets_ = 0;
  bool bus_off_pending_ = false;
  bool factory_mapping_ = true;
};

}  // namespace cr10::hal
