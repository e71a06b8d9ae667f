#pragma once
// The CANopen robot-link section of the configuration (`link.can`), read into
// hal::canopen::CanopenConfig (docs/canopen.md). Every key is optional; defaults as in
// CanopenConfig; keys, ranges and defaults are the table `link.can` (config/parameters.hpp,
// docs/configuration.md). Integers that are identifiers may be written in hex ("0x200").
//
//   link:
//     can:
//       interface: can0           # SocketCAN interface (--link can:IFACE overrides it)
//       sync_every_n_ticks: 1     # SYNC + RPDO every N ticks [1, 10]
//       sync_cob_id: 0x080
//       sync_counter: false       # 1-byte SYNC counter (0x1019 of the drives must match)
//       rpdo_number: 1            # RPDO n carrying the command (0x1400/0x1600 + n-1) [1, 4]
//       tpdo_number: 1            # TPDO n carrying the feedback (0x1800/0x1A00 + n-1) [1, 4]
//       rpdo_cob_base: 0x200      # RPDO COB-ID = base + node id
//       tpdo_cob_base: 0x180      # TPDO COB-ID = base + node id
//       configure_pdos: true      # write COB-IDs, transmission type and mappings by SDO
//       rpdo: [0x6040, 0x607A]    # mapped objects, in order (sizes are the objects' own)
//       tpdo: [0x6041, 0x6064, 0x6077]
//       heartbeat_period_ms: 20   # written to 0x1017 [5, 1000]
//       heartbeat_timeout_s: 0.1
//       pdo_timeout_s: 0.05       # default: 0.05, or 2 SYNC periods if longer
//       sdo_timeout_s: 0.1
//       bootup_timeout_s: 2.0
//       enable_timeout_s: 1.0
//       joints:                   # exactly 6, base to wrist
//         - {node_id: 1, counts_per_rad: 2.0e6, offset_counts: 0, rated_torque_nm: 100}
//         ...
//
// Configuration time only: allocates and throws ConfigError with the key path.
#include <string>

#include "config/yaml_reader.hpp"
#include "hal_codec/canopen_config.hpp"

namespace cr10::config {

//! Reads the `can` map `section` (path "link.can"). `tick_period_s` [s] is the control tick
//! period (tick.period_s). Unknown keys, wrong types, out-of-range values and an invalid bus
//! (colliding COB-IDs, duplicate node ids, mappings without the needed objects) throw
//! ConfigError naming the key.
[[nodiscard]] hal::canopen::CanopenConfig load_can_config(const YamlReader& section,
                                                          double tick_period_s);

//! The link's defaults for a tick of `tick_period_s` [s] (no `link.can` in the file): the PDO
//! timeout is 0.05 s, or two SYNC periods when that is longer.
[[nodiscard]] hal::canopen::CanopenConfig default_can_config(double tick_period_s);

}  // namespace cr10::config
