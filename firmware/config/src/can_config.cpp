#include "config/can_config.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdlib>

#include "config/parameters.hpp"

namespace cr10::config {
namespace {

namespace co = cr10::hal::canopen;

// An unsigned integer written in decimal or hex ("0x200"), within [0, max].
std::uint32_t read_id(const YamlReader& s, std::string_view key, std::uint32_t max,
                      std::uint32_t fallback) {
  if (!s.has(key)) {
    return fallback;
  }
  const std::string text = s.get_string(key);
  errno = 0;
  char* end = nullptr;
  const unsigned long long v = std::strtoull(text.c_str(), &end, 0);
  if (text.empty() || end == nullptr || *end != '\0' || errno != 0 || text[0] == '-' || v > max) {
    s.fail("'" + text + "' is not an integer in [0, " + std::to_string(max) + "] (decimal or 0x..)",
           key);
  }
  return static_cast<std::uint32_t>(v);
}

co::PdoMapping read_mapping(const YamlReader& s, std::string_view key, const co::PdoMapping& def) {
  if (!s.has(key)) {
    return def;
  }
  const YamlReader seq = s.sequence(key);
  if (seq.size() == 0 || seq.size() > co::kMaxPdoEntries) {
    seq.fail("needs 1 to 8 object indices");
  }
  co::PdoMapping m;
  for (std::size_t i = 0; i < seq.size(); ++i) {
    const YamlReader item = seq.at(i);
    if (!item.is_scalar()) {
      item.fail("expected an object index such as 0x6064");
    }
    const std::string text = item.node().as<std::string>();
    char* end = nullptr;
    const unsigned long v = std::strtoul(text.c_str(), &end, 0);
    const int bits = v <= 0xFFFF ? co::natural_bits(static_cast<std::uint16_t>(v)) : 0;
    if (end == nullptr || *end != '\0' || bits == 0) {
      item.fail("'" + text +
                "' is not a mappable object (0x6040, 0x6041, 0x6060, 0x6061, 0x6064, 0x606C, "
                "0x6077, 0x607A)");
    }
    (void)m.add(static_cast<std::uint16_t>(v), 0, static_cast<std::uint8_t>(bits));
  }
  if (const char* why = co::validate_mapping(m)) {
    seq.fail(why);
  }
  return m;
}

// The TPDO timeout when the file gives none: CanopenConfig's 50 ms, or two SYNC periods when a
// slow tick makes that longer, since validate() asks for at least 1.5 SYNC periods and a default
// must not be refused (at link start, for a key the file never wrote) for any valid tick.
double default_pdo_timeout_s(double tick_period_s, int sync_every_n_ticks) {
  return std::max(co::CanopenConfig{}.pdo_timeout_s, 2.0 * tick_period_s * sync_every_n_ticks);
}

}  // namespace

co::CanopenConfig default_can_config(double tick_period_s) {
  co::CanopenConfig c;
  c.tick_period_s = tick_period_s;
  c.pdo_timeout_s = default_pdo_timeout_s(tick_period_s, c.sync_every_n_ticks);
  return c;
}

co::CanopenConfig load_can_config(const YamlReader& s, double tick_period_s) {
  namespace r = co::canopen_ranges;
  co::CanopenConfig c;
  c.tick_period_s = tick_period_s;
  // The numbers and flags from the table (config/parameters.hpp, link.can), with the link's own
  // ranges (hal_codec canopen_ranges); names, identifiers, mappings and joints here.
  read_parameters(s, can_section(), c);
  if (!s.holds("pdo_timeout_s")) {
    c.pdo_timeout_s = default_pdo_timeout_s(tick_period_s, c.sync_every_n_ticks);
  }
  c.interface = s.get_string_or("interface", c.interface);
  c.sync_cob_id = read_id(s, "sync_cob_id", 0x7FF, c.sync_cob_id);
  c.rpdo_cob_base = read_id(s, "rpdo_cob_base", 0x7FF, co::rpdo_cob_base(c.rpdo_number));
  c.tpdo_cob_base = read_id(s, "tpdo_cob_base", 0x7FF, co::tpdo_cob_base(c.tpdo_number));
  c.rpdo = read_mapping(s, "rpdo", c.rpdo);
  c.tpdo = read_mapping(s, "tpdo", c.tpdo);
  if (s.has("joints")) {
    const YamlReader joints = s.sequence("joints", hal::kJointCount);
    for (std::size_t j = 0; j < hal::kJointCount; ++j) {
      const YamlReader js = joints.at(j);
      co::JointDrive& d = c.joints[j];
      d.node_id =
          static_cast<std::uint8_t>(js.get_int("node_id", static_cast<std::int64_t>(r::kNodeId.min),
                                               static_cast<std::int64_t>(r::kNodeId.max)));
      d.counts_per_rad = js.get_double_or("counts_per_rad", r::kCountsPerRad, d.counts_per_rad);
      d.offset_counts =
          js.get_int_or("offset_counts", static_cast<std::int64_t>(r::kOffsetCounts.min),
                        static_cast<std::int64_t>(r::kOffsetCounts.max), d.offset_counts);
      d.rated_torque_nm =
          js.get_double_or("rated_torque_nm", r::kRatedTorque_nm, d.rated_torque_nm);
      js.finish();
    }
  }
  s.finish();
  std::string error;
  if (!co::validate(c, error)) {
    // Messages start with the field name: "joints[3].node_id: 2 is used by another joint".
    const std::size_t colon = error.find(": ");
    if (colon == std::string::npos) {
      s.fail(error);
    }
    s.fail(error.substr(colon + 2), error.substr(0, colon));
  }
  return c;
}

}  // namespace cr10::config
