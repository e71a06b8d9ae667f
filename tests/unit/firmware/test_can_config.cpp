// The `link.can` configuration section: defaults, every key, and errors with the key path.
#include <catch2/catch.hpp>

#include <optional>
#include <string>

#include "config/can_config.hpp"
#include "config/teleop_config.hpp"

namespace co = cr10::hal::canopen;
using cr10::config::ConfigError;
using cr10::config::YamlReader;

namespace {

co::CanopenConfig load(const std::string& yaml, double period_s = 0.008) {
  const YamlReader root = YamlReader::from_string(yaml, "test.yaml");
  const std::optional<YamlReader> link = root.optional_map("link");
  const std::optional<YamlReader> can = link ? link->optional_map("can") : std::nullopt;
  return can ? cr10::config::load_can_config(*can, period_s)
             : cr10::config::default_can_config(period_s);
}

std::string error_of(const std::string& yaml) {
  try {
    (void)load(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("no link.can section gives the defaults with the tick period", "[config][can]") {
  const co::CanopenConfig c = load("tick: {period_s: 0.004}\n", 0.004);
  CHECK(c.interface == "can0");
  CHECK(c.tick_period_s == 0.004);
  CHECK(c.joints[5].node_id == 6);
  CHECK(c.rpdo.count == 2);
  CHECK(c.tpdo.count == 3);
  std::string e;
  CHECK(co::validate(c, e));
  CHECK(load("link:\n  tcp: {}\n").interface == "can0");
}

TEST_CASE("every link.can key is read, identifiers in hex or decimal", "[config][can]") {
  const co::CanopenConfig c = load(R"(
link:
  can:
    interface: vcan3
    sync_every_n_ticks: 2
    sync_cob_id: 0x081
    sync_counter: true
    rpdo_number: 2
    tpdo_number: 3
    rpdo_cob_base: 0x300
    tpdo_cob_base: 896
    configure_pdos: false
    rpdo: [0x6040, 0x607A, 0x6060]
    tpdo: [0x6041, 0x6064, 0x6061]
    heartbeat_period_ms: 50
    heartbeat_timeout_s: 0.2
    pdo_timeout_s: 0.1
    sdo_timeout_s: 0.05
    bootup_timeout_s: 3
    enable_timeout_s: 0.5
    joints:
      - {node_id: 11, counts_per_rad: -1.0e6, offset_counts: 5, rated_torque_nm: 80}
      - {node_id: 12}
      - {node_id: 13}
      - {node_id: 14}
      - {node_id: 15}
      - {node_id: 16, rated_torque_nm: 12.5}
)");
  CHECK(c.interface == "vcan3");
  CHECK(c.sync_every_n_ticks == 2);
  CHECK(c.sync_cob_id == 0x81U);
  CHECK(c.sync_counter);
  CHECK(c.rpdo_number == 2);
  CHECK(c.tpdo_number == 3);
  CHECK(c.rpdo_cob_base == 0x300U);
  CHECK(c.tpdo_cob_base == 0x380U);
  CHECK_FALSE(c.configure_pdos);
  REQUIRE(c.rpdo.count == 3);
  CHECK(c.rpdo.entries[2].index == 0x6060);
  CHECK(c.rpdo.entries[2].bits == 8);
  CHECK(c.tpdo.entries[1].bits == 32);
  CHECK(c.tpdo.entries[2].bits == 8);
  CHECK(c.heartbeat_period_ms == 50);
  CHECK(c.heartbeat_timeout_s == 0.2);
  CHECK(c.pdo_timeout_s == 0.1);
  CHECK(c.sdo_timeout_s == 0.05);
  CHECK(c.bootup_timeout_s == 3.0);
  CHECK(c.enable_timeout_s == 0.5);
  CHECK(c.joints[0].node_id == 11);
  CHECK(c.joints[0].counts_per_rad == -1.0e6);
  CHECK(c.joints[0].offset_counts == 5);
  CHECK(c.joints[0].rated_torque_nm == 80.0);
  CHECK(c.joints[5].rated_torque_nm == 12.5);
}

TEST_CASE("link.can errors name the key path", "[config][can]") {
  struct Row {
    const char* yaml;
    const char* expect;
  };
  const Row rows[] = {
      {"link: {can: {interfase: can0}}", "link.can"},
      {"link: {can: {interfase: can0}}", "interfase"},
      {"link: {can: {sync_every_n_ticks: 11}}", "link.can.sync_every_n_ticks"},
      {"link: {can: {sync_cob_id: 0x800}}", "link.can.sync_cob_id"},
      {"link: {can: {tpdo_cob_base: zz}}", "link.can.tpdo_cob_base"},
      {"link: {can: {rpdo: [0x6040, 0x1234]}}", "link.can.rpdo[1]"},
      {"link: {can: {tpdo: [0x6041]}}", "link.can.tpdo"},
      {"link: {can: {joints: [{node_id: 1}]}}", "link.can.joints"},
      {"link: {can: {joints: [{node_id: 1}, {node_id: 1}, {node_id: 3}, {node_id: 4}, "
       "{node_id: 5}, {node_id: 6}]}}",
       "link.can.joints[1].node_id"},
      {"link: {can: {joints: [{node_id: 1, gear: 3}, {node_id: 2}, {node_id: 3}, {node_id: 4}, "
       "{node_id: 5}, {node_id: 6}]}}",
       "gear"},
      {"link: {can: {pdo_timeout_s: 0.002}}", "link.can.pdo_timeout_s"},
      {"link: {can: {tpdo_cob_base: 0x580}}", "collides"},
  };
  for (const Row& r : rows) {
    INFO(r.yaml);
    const std::string e = error_of(r.yaml);
    INFO(e);
    CHECK(e.find(r.expect) != std::string::npos);
  }
}

TEST_CASE("the teleop configuration holds link.can as loaded", "[config][can]") {
  const cr10::config::TeleopConfig t = cr10::config::load_teleop_config_text(
      "link:\n  can:\n    interface: vcan0\n", "inline.yaml", ".");
  CHECK(t.can.interface == "vcan0");
  CHECK(t.can.tick_period_s == t.core.period_s);
  const cr10::config::TeleopConfig d = cr10::config::default_teleop_config();
  CHECK(d.can.interface == "can0");
  CHECK(d.can.tick_period_s == d.core.period_s);
}
