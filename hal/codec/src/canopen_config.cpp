#include "hal_codec/canopen_config.hpp"

#include <cmath>
#include <limits>
#include <set>

namespace cr10::hal::canopen {
namespace {

std::string hex(std::uint32_t v) {
  static constexpr char kDigits[] = "0123456789ABCDEF";
  std::string s = "0x";
  bool started = false;
  for (int shift = 28; shift >= 0; shift -= 4) {
    const std::uint32_t d = (v >> shift) & 0xFU;
    if (d != 0 || started || shift < 12) {
      s += kDigits[d];
      started = true;
    }
  }
  return s;
}

}  // namespace

PdoMapping CanopenConfig::default_rpdo() noexcept {
  PdoMapping m;
  (void)m.add(kObjControlword, 0, 16);
  (void)m.add(kObjTargetPosition, 0, 32);
  return m;
}

PdoMapping CanopenConfig::default_tpdo() noexcept {
  PdoMapping m;
  (void)m.add(kObjStatusword, 0, 16);
  (void)m.add(kObjPositionActual, 0, 32);
  (void)m.add(kObjTorqueActual, 0, 16);
  return m;
}

double sync_period_s(const CanopenConfig& cfg) noexcept {
  return static_cast<double>(cfg.sync_every_n_ticks) * cfg.tick_period_s;
}

bool validate(const CanopenConfig& cfg, std::string& error) {
  auto bad = [&error](const std::string& key, const std::string& why) {
    error = key + ": " + why;
    return false;
  };
  namespace r = canopen_ranges;
  if (cfg.interface.empty() || cfg.interface.size() >= 16) {
    return bad("interface", "must be 1..15 characters (an interface name)");
  }
  std::set<int> nodes;
  for (std::size_t j = 0; j < cfg.joints.size(); ++j) {
    const JointDrive& d = cfg.joints[j];
    const std::string key = "joints[" + std::to_string(j) + "]";
    if (!in_range(d.node_id, r::kNodeId)) {
      return bad(key + ".node_id", std::to_string(d.node_id) + " not in [1, 127]");
    }
    if (!nodes.insert(d.node_id).second) {
      return bad(key + ".node_id", std::to_string(d.node_id) + " is used by another joint");
    }
    if (!in_range(d.counts_per_rad, r::kCountsPerRad) || std::abs(d.counts_per_rad) < 1.0) {
      return bad(key + ".counts_per_rad", "|value| must be in [1, 1e8]");
    }
    if (!in_range(static_cast<double>(d.offset_counts), r::kOffsetCounts)) {
      return bad(key + ".offset_counts", "outside the int32 range");
    }
    if (!in_range(d.rated_torque_nm, r::kRatedTorque_nm)) {
      return bad(key + ".rated_torque_nm", "not in [0.001, 1e5] N·m");
    }
  }
  if (!in_range(cfg.rpdo_number, r::kPdoNumber)) {
    return bad("rpdo_number", std::to_string(cfg.rpdo_number) + " not in [1, 4]");
  }
  if (!in_range(cfg.tpdo_number, r::kPdoNumber)) {
    return bad("tpdo_number", std::to_string(cfg.tpdo_number) + " not in [1, 4]");
  }
  // Every COB-ID the bus uses, with who uses it, must be unique and fit 11 bits.
  std::set<std::uint32_t> ids{kCobNmt, cfg.sync_cob_id};
  if (cfg.sync_cob_id == 0 || cfg.sync_cob_id > kCanSffMask) {
    return bad("sync_cob_id", hex(cfg.sync_cob_id) + " not in [0x001, 0x7FF]");
  }
  const auto claim = [&](const std::string& key, std::uint32_t id) {
    if (id > kCanSffMask) {
      return bad(key, hex(id) + " exceeds the 11-bit identifier range");
    }
    if (!ids.insert(id).second) {
      return bad(key, hex(id) + " collides with another COB-ID on the bus");
    }
    return true;
  };
  for (const JointDrive& d : cfg.joints) {
    const std::uint32_t n = d.node_id;
    if (!claim("rpdo_cob_base", cfg.rpdo_cob_base + n) ||
        !claim("tpdo_cob_base", cfg.tpdo_cob_base + n) ||
        !claim("joints.node_id (EMCY)", kCobEmcyBase + n) ||
        !claim("joints.node_id (SDO)", kCobSdoTxBase + n) ||
        !claim("joints.node_id (SDO)", kCobSdoRxBase + n) ||
        !claim("joints.node_id (heartbeat)", kCobHeartbeatBase + n)) {
      return false;
    }
  }
  if (const char* why = validate_mapping(cfg.rpdo)) {
    return bad("rpdo", why);
  }
  if (const char* why = validate_mapping(cfg.tpdo)) {
    return bad("tpdo", why);
  }
  if (!cfg.rpdo.maps(kObjControlword) || !cfg.rpdo.maps(kObjTargetPosition)) {
    return bad("rpdo", "must map 0x6040 (controlword) and 0x607A (target position)");
  }
  if (!cfg.tpdo.maps(kObjStatusword) || !cfg.tpdo.maps(kObjPositionActual)) {
    return bad("tpdo", "must map 0x6041 (statusword) and 0x6064 (position actual value)");
  }
  if (!in_range(cfg.sync_every_n_ticks, r::kSyncEveryNTicks)) {
    return bad("sync_every_n_ticks", std::to_string(cfg.sync_every_n_ticks) + " not in [1, 10]");
  }
  if (!in_range(cfg.tick_period_s, r::kTickPeriod_s)) {
    return bad("tick_period_s", std::to_string(cfg.tick_period_s) + " s not in [0.001, 0.05]");
  }
  const double sync_s = sync_period_s(cfg);
  if (sync_s > 0.255 + 1e-12) {
    return bad("sync_every_n_ticks", "the SYNC period exceeds 255 ms (0x60C2 sub1 is a u8 in ms)");
  }
  if (!in_range(cfg.heartbeat_period_ms, r::kHeartbeatPeriod_ms)) {
    return bad("heartbeat_period_ms",
               std::to_string(cfg.heartbeat_period_ms) + " not in [5, 1000]");
  }
  if (!in_range(cfg.heartbeat_timeout_s, r::kHeartbeatTimeout_s) ||
      cfg.heartbeat_timeout_s < 1.5e-3 * cfg.heartbeat_period_ms) {
    return bad("heartbeat_timeout_s",
               "must be in [1.5 * heartbeat_period_ms, 5 s] (a heartbeat can be late)");
  }
  if (!in_range(cfg.pdo_timeout_s, r::kPdoTimeout_s) || cfg.pdo_timeout_s < 1.5 * sync_s) {
    return bad("pdo_timeout_s", "must be in [1.5 SYNC periods, 5 s]");
  }
  if (!in_range(cfg.sdo_timeout_s, r::kSdoTimeout_s)) {
    return bad("sdo_timeout_s", "not in [0.001, 5] s");
  }
  if (!in_range(cfg.bootup_timeout_s, r::kBootupTimeout_s)) {
    return bad("bootup_timeout_s", "not in [0.01, 30] s");
  }
  if (!in_range(cfg.enable_timeout_s, r::kEnableTimeout_s)) {
    return bad("enable_timeout_s", "not in [0.01, 30] s");
  }
  return true;
}

bool rad_to_counts(const JointDrive& d, double q_rad, std::int32_t& counts) noexcept {
  const double c = std::round(q_rad * d.counts_per_rad) + static_cast<double>(d.offset_counts);
  if (!std::isfinite(c) || c < static_cast<double>(std::numeric_limits<std::int32_t>::min()) ||
      c > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
    return false;
  }
  counts = static_cast<std::int32_t>(c);
  return true;
}

double counts_to_rad(const JointDrive& d, std::int32_t counts) noexcept {
  if (d.counts_per_rad == 0.0) {
    return 0.0;
  }
  return static_cast<double>(static_cast<std::int64_t>(counts) - d.offset_counts) /
         d.counts_per_rad;
}

namespace {

template <typename T>
T saturate(double v) noexcept {
  if (!std::isfinite(v)) {
    return v > 0 ? std::numeric_limits<T>::max() : (v < 0 ? std::numeric_limits<T>::min() : T{0});
  }
  const double lo = static_cast<double>(std::numeric_limits<T>::min());
  const double hi = static_cast<double>(std::numeric_limits<T>::max());
  return static_cast<T>(std::round(std::fmin(std::fmax(v, lo), hi)));
}

}  // namespace

std::int32_t radps_to_counts(const JointDrive& d, double qd_radps) noexcept {
  return std::isnan(qd_radps) ? 0 : saturate<std::int32_t>(qd_radps * d.counts_per_rad);
}

double counts_to_radps(const JointDrive& d, std::int32_t counts_ps) noexcept {
  return d.counts_per_rad == 0.0 ? 0.0 : static_cast<double>(counts_ps) / d.counts_per_rad;
}

std::int16_t nm_to_permille(const JointDrive& d, double tau_nm) noexcept {
  if (std::isnan(tau_nm) || !(d.rated_torque_nm > 0.0)) {
    return 0;
  }
  return saturate<std::int16_t>(tau_nm / d.rated_torque_nm * 1000.0);
}

double permille_to_nm(const JointDrive& d, std::int16_t permille) noexcept {
  return static_cast<double>(permille) * 1e-3 * d.rated_torque_nm;
}

}  // namespace cr10::hal::canopen
