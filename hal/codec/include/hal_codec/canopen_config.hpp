#pragma once
// The CANopen bus layout of a six-axis arm built from CiA 402 drives: node ids, COB-IDs, PDO
// mappings, unit scaling and timing. Shared by CanopenLink (master) and Cia402DriveSim (drives),
// loaded from the `link.can` YAML section (config/can_config.hpp).
//
// Real-time safety: validate() allocates (messages); the scaling functions are noexcept and
// allocation-free.
#include <array>
#include <cstdint>
#include <string>

#include "hal/types.hpp"
#include "hal_codec/canopen.hpp"
#include "hal_codec/field_range.hpp"

namespace cr10::hal::canopen {

//! One joint's drive.
struct JointDrive {
  std::uint8_t node_id = 1;        //!< CANopen node id, 1..127, unique on the bus
  double counts_per_rad = 2.0e6;   //!< position scaling [counts/rad], |.| in [1, 1e8]; sign
                                   //!< flips the direction
  std::int64_t offset_counts = 0;  //!< counts at q = 0 rad
  double rated_torque_nm = 100.0;  //!< rated torque of 0x6077 (per mille base) [N·m], > 0
};

//! The bus and how the master uses it.
struct CanopenConfig {
  std::string interface = "can0";  //!< SocketCAN interface name
  std::array<JointDrive, kJointCount> joints{{{1, 2.0e6, 0, 100.0},
                                              {2, 2.0e6, 0, 100.0},
                                              {3, 2.0e6, 0, 60.0},
                                              {4, 2.0e6, 0, 20.0},
                                              {5, 2.0e6, 0, 20.0},
                                              {6, 2.0e6, 0, 20.0}}};
  int rpdo_number = 1;                  //!< RPDO used for the command, 1..4 (0x1400/0x1600 + n-1)
  int tpdo_number = 1;                  //!< TPDO used for the feedback, 1..4 (0x1800/0x1A00 + n-1)
  std::uint32_t rpdo_cob_base = 0x200;  //!< RPDO COB-ID = base + node (default: RPDO1)
  std::uint32_t tpdo_cob_base = 0x180;  //!< TPDO COB-ID = base + node (default: TPDO1)
  std::uint32_t sync_cob_id = 0x080;    //!< SYNC COB-ID
  PdoMapping rpdo = default_rpdo();     //!< must map 0x6040 and 0x607A
  PdoMapping tpdo = default_tpdo();     //!< must map 0x6041 and 0x6064
  bool configure_pdos = true;           //!< write the mappings and COB-IDs by SDO at bring-up
  bool sync_counter = false;            //!< send the 1-byte SYNC counter (0x1019 must match)
  int sync_every_n_ticks = 1;           //!< SYNC + RPDO every N ticks, [1, 10]
  double tick_period_s = 0.008;         //!< the control tick period [s], [0.001, 0.05]
  int heartbeat_period_ms = 20;         //!< drive heartbeat producer time 0x1017 [ms], [5, 1000]
  double heartbeat_timeout_s = 0.1;     //!< heartbeat older than this is a fault [s]
  double pdo_timeout_s = 0.05;          //!< a SYNC unanswered by a TPDO this long is a fault [s]
  double sdo_timeout_s = 0.1;           //!< per SDO reply [s], [0.001, 5]
  double bootup_timeout_s = 2.0;        //!< boot-up after NMT reset communication [s], [0.01, 30]
  double enable_timeout_s = 1.0;        //!< CiA 402 enable sequence [s], [0.01, 30]

  //! The default command mapping {0x6040 controlword, 0x607A target position} (48 bits).
  static PdoMapping default_rpdo() noexcept;
  //! The default feedback mapping {0x6041 statusword, 0x6064 position, 0x6077 torque} (64 bits).
  static PdoMapping default_tpdo() noexcept;
};

//! The ranges of CanopenConfig's numeric fields, declared once: validate() checks them and the
//! configuration loader (section link.can) reads with them. The rules between fields (the
//! heartbeat and PDO timeouts against their periods, unique node ids and COB-IDs) are
//! validate()'s.
namespace canopen_ranges {
inline constexpr FieldRange kNodeId{1.0, 127.0};
inline constexpr FieldRange kCountsPerRad{-1e8, 1e8};  // and |value| >= 1 (a rule)
inline constexpr FieldRange kOffsetCounts{-2147483647.0, 2147483647.0};  // int32
inline constexpr FieldRange kRatedTorque_nm{1e-3, 1e5};
inline constexpr FieldRange kPdoNumber{1.0, 4.0};
inline constexpr FieldRange kSyncEveryNTicks{1.0, 10.0};
inline constexpr FieldRange kTickPeriod_s{0.001, 0.05};
inline constexpr FieldRange kHeartbeatPeriod_ms{5.0, 1000.0};
inline constexpr FieldRange kHeartbeatTimeout_s{0.0075, 5.0};  // and >= 1.5 heartbeat periods
inline constexpr FieldRange kPdoTimeout_s{0.0015, 5.0};        // and >= 1.5 SYNC periods
inline constexpr FieldRange kSdoTimeout_s{0.001, 5.0};
inline constexpr FieldRange kBootupTimeout_s{0.01, 30.0};
inline constexpr FieldRange kEnableTimeout_s{0.01, 30.0};
}  // namespace canopen_ranges

//! Checks ranges, unique node ids, COB-IDs within 11 bits and not colliding with each other or
//! with NMT/SYNC/EMCY/SDO/heartbeat, and that the mappings carry the objects the link needs.
//! False with "key: reason" in `error`.
bool validate(const CanopenConfig& cfg, std::string& error);

//! The SYNC (and RPDO) period: sync_every_n_ticks * tick_period_s [s].
[[nodiscard]] double sync_period_s(const CanopenConfig& cfg) noexcept;

//! Joint angle [rad] -> position counts. False if non-finite or outside the int32 range.
[[nodiscard]] bool rad_to_counts(const JointDrive& d, double q_rad, std::int32_t& counts) noexcept;
//! Position counts -> joint angle [rad].
[[nodiscard]] double counts_to_rad(const JointDrive& d, std::int32_t counts) noexcept;
//! Velocity [rad/s] <-> counts/s (no offset). Saturates at the int32 range; NaN -> 0.
[[nodiscard]] std::int32_t radps_to_counts(const JointDrive& d, double qd_radps) noexcept;
[[nodiscard]] double counts_to_radps(const JointDrive& d, std::int32_t counts_ps) noexcept;
//! Torque [N·m] <-> per mille of rated torque (0x6077). Saturates at the int16 range; NaN -> 0.
[[nodiscard]] std::int16_t nm_to_permille(const JointDrive& d, double tau_nm) noexcept;
[[nodiscard]] double permille_to_nm(const JointDrive& d, std::int16_t permille) noexcept;

}  // namespace cr10::hal::canopen
