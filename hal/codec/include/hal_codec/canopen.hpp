#pragma once
// CANopen codec (CiA 301 services and CiA 402 drive profile), pure: frames in, values out.
// One codec serves both sides: CanopenLink (the master) and Cia402DriveSim (the drives).
//
// Protocol facts, with their sources (see docs/canopen.md):
//  - pre-defined connection set COB-IDs: CANopenNode `301/CO_driver.h`;
//  - NMT commands, heartbeat states, SYNC counter: CANopenNode `301/CO_NMT_Heartbeat.h`,
//    `301/CO_SYNC.h`;
//  - SDO expedited transfer command specifiers and abort codes: CiA 301 as implemented in
//    CANopenNode `301/CO_SDOserver.h`;
//  - CiA 402 controlword commands, statusword state patterns, modes of operation (8 = CSP):
//    ros_canopen `canopen_402/include/canopen_402/motor.h`, `base.h`, `src/motor.cpp`.
// All multi-byte values are little-endian on the bus.
//
// Real-time safety: every function is noexcept, allocation-free and does no I/O.
#include <array>
#include <cstddef>
#include <cstdint>

#include "hal/can_transport.hpp"

namespace cr10::hal::canopen {

// ---- Pre-defined connection set (CiA 301). ----
inline constexpr std::uint32_t kCobNmt = 0x000;            //!< NMT, master -> all
inline constexpr std::uint32_t kCobSync = 0x080;           //!< SYNC
inline constexpr std::uint32_t kCobEmcyBase = 0x080;       //!< EMCY = base + node
inline constexpr std::uint32_t kCobSdoTxBase = 0x580;      //!< SDO server -> client = base + node
inline constexpr std::uint32_t kCobSdoRxBase = 0x600;      //!< SDO client -> server = base + node
inline constexpr std::uint32_t kCobHeartbeatBase = 0x700;  //!< heartbeat / boot-up = base + node
//! Default TPDO n (1..4) COB-ID base: 0x180, 0x280, 0x380, 0x480 (+ node).
[[nodiscard]] constexpr std::uint32_t tpdo_cob_base(int n) noexcept {
  return 0x080U + 0x100U * static_cast<std::uint32_t>(n);
}
//! Default RPDO n (1..4) COB-ID base: 0x200, 0x300, 0x400, 0x500 (+ node).
[[nodiscard]] constexpr std::uint32_t rpdo_cob_base(int n) noexcept {
  return 0x100U + 0x100U * static_cast<std::uint32_t>(n);
}
inline constexpr int kMaxNodeId = 127;

//! NMT command specifiers.
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};

//! NMT states as the heartbeat reports them.
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
};
[[nodiscard]] const char* to_string(NmtState s) noexcept;

// ---- Object dictionary entries used (CiA 301 communication, CiA 402 device profile). ----
inline constexpr std::uint16_t kObjErrorRegister = 0x1001;
inline constexpr std::uint16_t kObjHeartbeatProducer = 0x1017;  //!< u16 [ms]
inline constexpr std::uint16_t kObjRpdoCommBase = 0x1400;       //!< + n-1: sub1 COB-ID, sub2 type
inline constexpr std::uint16_t kObjRpdoMapBase = 0x1600;        //!< + n-1: sub0 count, sub1..8
inline constexpr std::uint16_t kObjTpdoCommBase = 0x1800;
inline constexpr std::uint16_t kObjTpdoMapBase = 0x1A00;
inline constexpr std::uint16_t kObjControlword = 0x6040;          //!< u16
inline constexpr std::uint16_t kObjStatusword = 0x6041;           //!< u16
inline constexpr std::uint16_t kObjModesOfOperation = 0x6060;     //!< i8
inline constexpr std::uint16_t kObjModesDisplay = 0x6061;         //!< i8
inline constexpr std::uint16_t kObjPositionActual = 0x6064;       //!< i32 [counts]
inline constexpr std::uint16_t kObjVelocityActual = 0x606C;       //!< i32 [counts/s]
inline constexpr std::uint16_t kObjTorqueActual = 0x6077;         //!< i16 [per mille of rated]
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;       //!< i32 [counts]
inline constexpr std::uint16_t kObjInterpolationPeriod = 0x60C2;  //!< sub1 u8 value, sub2 i8 exp
inline constexpr std::int8_t kModeCsp = 8;                        //!< cyclic synchronous position
//! PDO COB-ID bit 31: the PDO does not exist (disabled while its mapping is changed).
inline constexpr std::uint32_t kPdoCobIdInvalid = 0x80000000U;
inline constexpr std::uint8_t kPdoTransmissionSynchronous = 0x01;  //!< every SYNC

// ---- NMT, SYNC, heartbeat, EMCY. ----
//! NMT frame (COB-ID 0): [command, node] (node 0 = all nodes).
[[nodiscard]] CanFrame encode_nmt(NmtCommand command, std::uint8_t node) noexcept;
//! True (and the fields) if `f` is a well-formed NMT frame.
[[nodiscard]] bool decode_nmt(const CanFrame& f, NmtCommand& command, std::uint8_t& node) noexcept;
//! SYNC on `cob_id`; `counter` 0 sends an empty SYNC, 1..240 a one-byte counter.
[[nodiscard]] CanFrame encode_sync(std::uint32_t cob_id, std::uint8_t counter) noexcept;
//! True if `f` is a SYNC on `cob_id` (0 or 1 data bytes).
[[nodiscard]] bool is_sync(const CanFrame& f, std::uint32_t cob_id) noexcept;
//! Heartbeat (0x700 + node) carrying `state`; boot-up is state kBootUp.
[[nodiscard]] CanFrame encode_heartbeat(std::uint8_t node, NmtState state) noexcept;
//! True (and node, state) if `f` is a heartbeat / boot-up message with a known state.
[[nodiscard]] bool decode_heartbeat(const CanFrame& f, std::uint8_t& node,
                                    NmtState& state) noexcept;

//! Emergency message content.
struct Emcy {
  std::uint16_t error_code = 0;     //!< 0x0000 = error reset / no error
  std::uint8_t error_register = 0;  //!< object 0x1001
  std::array<std::uint8_t, 5> vendor{};
};
//! EMCY (0x080 + node), 8 bytes.
[[nodiscard]] CanFrame encode_emcy(std::uint8_t node, const Emcy& e) noexcept;
//! True (and node, content) if `f` is an 8-byte EMCY from node 1..127 (not the SYNC id).
[[nodiscard]] bool decode_emcy(const CanFrame& f, std::uint8_t& node, Emcy& e) noexcept;

// ---- SDO expedited transfer (bring-up configuration). ----
//! Client command specifiers / server replies of an expedited transfer.
enum class SdoKind : std::uint8_t {
  kDownloadRequest,   //!< client -> server: write index:sub = value (1..4 bytes)
  kDownloadResponse,  //!< server -> client: write done
  kUploadRequest,     //!< client -> server: read index:sub
  kUploadResponse,    //!< server -> client: value (1..4 bytes)
  kAbort,             //!< either way: abort_code says why
};

//! One SDO message (expedited only; segmented transfers are not used).
struct SdoMessage {
  SdoKind kind = SdoKind::kDownloadRequest;
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint32_t value = 0;  //!< the data, zero-extended (download request, upload response)
  std::uint8_t size = 4;    //!< data size [bytes], 1..4
  std::uint32_t abort_code = 0;
};

//! SDO abort codes used here (CiA 301).
inline constexpr std::uint32_t kSdoAbortTimeout = 0x05040000;
inline constexpr std::uint32_t kSdoAbortUnknownCommand = 0x05040001;
inline constexpr std::uint32_t kSdoAbortReadOnly = 0x06010002;
inline constexpr std::uint32_t kSdoAbortNoObject = 0x06020000;
inline constexpr std::uint32_t kSdoAbortCannotMap = 0x06040041;
inline constexpr std::uint32_t kSdoAbortMapTooLong = 0x06040042;
inline constexpr std::uint32_t kSdoAbortLengthMismatch = 0x06070010;
inline constexpr std::uint32_t kSdoAbortNoSubindex = 0x06090011;
inline constexpr std::uint32_t kSdoAbortValueRange = 0x06090030;
inline constexpr std::uint32_t kSdoAbortGeneral = 0x08000000;
inline constexpr std::uint32_t kSdoAbortWrongState = 0x08000022;
//! A short description of an abort code ("value range exceeded", ...).
[[nodiscard]] const char* describe_sdo_abort(std::uint32_t code) noexcept;

//! The frame of `m`: requests (and a client abort) go to 0x600 + node, responses (and a server
//! abort) to 0x580 + node; `from_server` selects the direction of an abort. Returns false for a
//! size outside 1..4 on a message that carries data.
[[nodiscard]] bool encode_sdo(std::uint8_t node, const SdoMessage& m, bool from_server,
                              CanFrame& out) noexcept;
//! Decodes an SDO frame sent by a server (`from_server`, 0x580 + node) or a client
//! (0x600 + node). False if `f` is not a well-formed expedited SDO frame of that direction.
[[nodiscard]] bool decode_sdo(const CanFrame& f, bool from_server, std::uint8_t& node,
                              SdoMessage& m) noexcept;

// ---- PDO mapping and packing. ----
//! One mapped object: index, subindex and size [bits] (8, 16 or 32).
struct PdoEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  std::uint8_t bits = 0;
};
inline constexpr std::size_t kMaxPdoEntries = 8;
//! A PDO mapping: up to 8 entries, at most 64 bits in all.
struct PdoMapping {
  std::array<PdoEntry, kMaxPdoEntries> entries{};
  std::size_t count = 0;

  //! Appends an entry; false when full.
  bool add(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) noexcept;
  //! True if it maps `index` (any subindex).
  [[nodiscard]] bool maps(std::uint16_t index) const noexcept;
  //! Total size [bytes].
  [[nodiscard]] std::size_t bytes() const noexcept;
};
//! The 32-bit mapping object value of an entry: index << 16 | sub << 8 | bits.
[[nodiscard]] constexpr std::uint32_t mapping_value(const PdoEntry& e) noexcept {
  return (static_cast<std::uint32_t>(e.index) << 16) | (static_cast<std::uint32_t>(e.sub) << 8) |
         e.bits;
}
//! The entry of a mapping object value.
[[nodiscard]] constexpr PdoEntry mapping_entry(std::uint32_t v) noexcept {
  return PdoEntry{static_cast<std::uint16_t>(v >> 16), static_cast<std::uint8_t>((v >> 8) & 0xFFU),
                  static_cast<std::uint8_t>(v & 0xFFU)};
}
//! nullptr if every entry is 8/16/32 bits, an object of Cia402Objects, and the total is at most
//! 64 bits; else a static reason.
[[nodiscard]] const char* validate_mapping(const PdoMapping& m) noexcept;

//! The CiA 402 process data of one drive axis (both the master's and the drive's copy).
struct Cia402Objects {
  std::uint16_t controlword = 0;     //!< 0x6040
  std::uint16_t statusword = 0;      //!< 0x6041
  std::int8_t mode = 0;              //!< 0x6060
  std::int8_t mode_display = 0;      //!< 0x6061
  std::int32_t position_actual = 0;  //!< 0x6064 [counts]
  std::int32_t velocity_actual = 0;  //!< 0x606C [counts/s]
  std::int16_t torque_actual = 0;    //!< 0x6077 [per mille of rated torque]
  std::int32_t target_position = 0;  //!< 0x607A [counts]
};
//! Size [bits] of a process object (8, 16 or 32), 0 if `index` is not one.
[[nodiscard]] int natural_bits(std::uint16_t index) noexcept;
//! True if `index`:0 is one of the Cia402Objects fields (the objects a PDO may map).
[[nodiscard]] bool is_process_object(std::uint16_t index) noexcept;
//! Reads field `index` as raw bits (sign-extended values truncated to 32 bits). False if unknown.
[[nodiscard]] bool get_object(const Cia402Objects& o, std::uint16_t index,
                              std::uint32_t& raw) noexcept;
//! Writes field `index` from the low bits of `raw`. False if unknown.
[[nodiscard]] bool set_object(Cia402Objects& o, std::uint16_t index, std::uint32_t raw) noexcept;

//! Packs the mapped fields of `o` into a PDO frame on `cob_id`. False on an invalid mapping.
[[nodiscard]] bool pack_pdo(std::uint32_t cob_id, const PdoMapping& m, const Cia402Objects& o,
                            CanFrame& out) noexcept;
//! Unpacks a PDO into the mapped fields of `o`. False (o unchanged) when the length differs
//! from the mapping or the mapping is invalid.
[[nodiscard]] bool unpack_pdo(const CanFrame& f, const PdoMapping& m, Cia402Objects& o) noexcept;

// ---- CiA 402 power state machine. ----
//! Controlword commands (bit0 switch on, bit1 enable voltage, bit2 quick stop (active low),
//! bit3 enable operation, bit7 fault reset on a rising edge).
inline constexpr std::uint16_t kCwDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCwQuickStop = 0x0002;
inline constexpr std::uint16_t kCwShutdown = 0x0006;
inline constexpr std::uint16_t kCwSwitchOn = 0x0007;
inline constexpr std::uint16_t kCwEnableOperation = 0x000F;
inline constexpr std::uint16_t kCwFaultReset = 0x0080;

//! CiA 402 states.
enum class State402 : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
  kUnknown,
};
[[nodiscard]] const char* to_string(State402 s) noexcept;

//! Statusword bits beyond the state pattern.
inline constexpr std::uint16_t kSwVoltageEnabled = 0x0010;
inline constexpr std::uint16_t kSwWarning = 0x0080;
inline constexpr std::uint16_t kSwRemote = 0x0200;
inline constexpr std::uint16_t kSwTargetFollowed = 0x1000;  //!< CSP: drive follows the target

//! The state a statusword shows (masks 0x4F / 0x6F as in ros_canopen State402::read).
[[nodiscard]] State402 decode_statusword(std::uint16_t sw) noexcept;
//! The statusword state pattern of `s` (what a drive reports), ORed with `extra` bits.
[[nodiscard]] std::uint16_t encode_statusword(State402 s, std::uint16_t extra = 0) noexcept;

//! The controlword the master sends to move a drive in `state` toward Operation Enabled.
//! `previous_cw` is what it sent last: a Fault gets kCwDisableVoltage first, then
//! kCwFaultReset, so that bit 7 has a rising edge. Transient states get kCwDisableVoltage.
[[nodiscard]] std::uint16_t controlword_toward_enabled(State402 state,
                                                       std::uint16_t previous_cw) noexcept;

//! The drive side: the state after receiving `cw` in `state` (previous controlword
//! `previous_cw`, for the fault-reset edge). Fault Reaction Active is left by the drive itself,
//! not by a controlword.
[[nodiscard]] State402 apply_controlword(State402 state, std::uint16_t cw,
                                         std::uint16_t previous_cw) noexcept;

// ---- CAN error frames. ----
//! True if `f` is an error frame.
[[nodiscard]] constexpr bool is_error_frame(const CanFrame& f) noexcept {
  return (f.id & kCanErrFlag) != 0U;
}
//! True if `f` is an error frame reporting bus off.
[[nodiscard]] constexpr bool is_bus_off(const CanFrame& f) noexcept {
  return is_error_frame(f) && (f.id & kCanErrBusOff) != 0U;
}
//! An error frame with the given CanErrorClass bits (as a driver would deliver it).
[[nodiscard]] CanFrame make_error_frame(std::uint32_t classes) noexcept;

}  // namespace cr10::hal::canopen
