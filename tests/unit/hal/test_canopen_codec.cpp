// CANopen codec: frame bytes of every service, PDO packing per mapping, CiA 402 state machine.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "alloc_counter.hpp"
#include "hal_codec/canopen.hpp"
#include "hal_codec/canopen_config.hpp"

namespace co = cr10::hal::canopen;
using cr10::hal::CanFrame;

namespace {

std::vector<int> bytes(const CanFrame& f) {
  return std::vector<int>(f.data.begin(), f.data.begin() + f.len);
}

CanFrame make(std::uint32_t id, std::vector<std::uint8_t> data) {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) {
    f.data[i] = data[i];
  }
  return f;
}

}  // namespace

TEST_CASE("NMT frames are [command, node] on COB-ID 0", "[canopen][codec]") {
  const CanFrame f = co::encode_nmt(co::NmtCommand::kResetCommunication, 5);
  CHECK(f.id == 0x000U);
  CHECK(bytes(f) == std::vector<int>{0x82, 0x05});
  CHECK(bytes(co::encode_nmt(co::NmtCommand::kStart, 0)) == std::vector<int>{0x01, 0x00});
  co::NmtCommand c{};
  std::uint8_t node = 0;
  REQUIRE(co::decode_nmt(make(0x000, {0x80, 0x7F}), c, node));
  CHECK(c == co::NmtCommand::kEnterPreOperational);
  CHECK(node == 127);
  CHECK_FALSE(co::decode_nmt(make(0x000, {0x03, 0x01}), c, node));  // no such command
  CHECK_FALSE(co::decode_nmt(make(0x000, {0x01}), c, node));        // short
  CHECK_FALSE(co::decode_nmt(make(0x001, {0x01, 0x01}), c, node));  // wrong id
}

TEST_CASE("SYNC is empty or carries a one-byte counter", "[canopen][codec]") {
  CHECK(co::encode_sync(0x80, 0).len == 0);
  const CanFrame f = co::encode_sync(0x80, 17);
  CHECK(f.id == 0x80U);
  CHECK(bytes(f) == std::vector<int>{17});
  CHECK(co::is_sync(f, 0x80));
  CHECK_FALSE(co::is_sync(make(0x80, {1, 2}), 0x80));
  CHECK_FALSE(co::is_sync(f, 0x81));
}

TEST_CASE("heartbeat carries the NMT state on 0x700 + node", "[canopen][codec]") {
  const CanFrame f = co::encode_heartbeat(3, co::NmtState::kOperational);
  CHECK(f.id == 0x703U);
  CHECK(bytes(f) == std::vector<int>{0x05});
  std::uint8_t node = 0;
  co::NmtState s{};
  REQUIRE(co::decode_heartbeat(make(0x77F, {0x7F}), node, s));
  CHECK(node == 127);
  CHECK(s == co::NmtState::kPreOperational);
  REQUIRE(co::decode_heartbeat(make(0x701, {0x00}), node, s));
  CHECK(s == co::NmtState::kBootUp);
  CHECK_FALSE(co::decode_heartbeat(make(0x701, {0x06}), node, s));  // unknown state
  CHECK_FALSE(co::decode_heartbeat(make(0x700, {0x05}), node, s));  // node 0
}

TEST_CASE("EMCY is error code (LE), error register, 5 vendor bytes on 0x80 + node",
          "[canopen][codec]") {
  co::Emcy e;
  e.error_code = 0x2310;
  e.error_register = 0x03;
  e.vendor = {1, 2, 3, 4, 5};
  const CanFrame f = co::encode_emcy(6, e);
  CHECK(f.id == 0x86U);
  CHECK(bytes(f) == std::vector<int>{0x10, 0x23, 0x03, 1, 2, 3, 4, 5});
  std::uint8_t node = 0;
  co::Emcy d;
  REQUIRE(co::decode_emcy(f, node, d));
  CHECK(node == 6);
  CHECK(d.error_code == 0x2310);
  CHECK(d.vendor[4] == 5);
  CHECK_FALSE(co::decode_emcy(make(0x80, {0, 0, 0, 0, 0, 0, 0, 0}), node, d));  // SYNC id
}

TEST_CASE("SDO expedited download and upload have the CiA 301 command bytes",
          "[canopen][codec][sdo]") {
  struct Row {
    co::SdoKind kind;
    std::uint8_t size;
    bool server;
    int cmd;
  };
  const Row rows[] = {
      {co::SdoKind::kDownloadRequest, 4, false, 0x23},
      {co::SdoKind::kDownloadRequest, 2, false, 0x2B},
      {co::SdoKind::kDownloadRequest, 1, false, 0x2F},
      {co::SdoKind::kDownloadResponse, 4, true, 0x60},
      {co::SdoKind::kUploadRequest, 4, false, 0x40},
      {co::SdoKind::kUploadResponse, 1, true, 0x4F},
      {co::SdoKind::kUploadResponse, 4, true, 0x43},
  };
  for (const Row& r : rows) {
    co::SdoMessage m;
    m.kind = r.kind;
    m.index = 0x6060;
    m.sub = 0;
    m.size = r.size;
    m.value = 0xFFFFFF08U;  // only the low `size` bytes travel
    CanFrame f;
    REQUIRE(co::encode_sdo(2, m, r.server, f));
    CHECK(f.id == (r.server ? 0x582U : 0x602U));
    CHECK(f.len == 8);
    CHECK(f.data[0] == r.cmd);
    CHECK(f.data[1] == 0x60);
    CHECK(f.data[2] == 0x60);
    std::uint8_t node = 0;
    co::SdoMessage d;
    REQUIRE(co::decode_sdo(f, r.server, node, d));
    CHECK(node == 2);
    CHECK(d.kind == r.kind);
    if (r.kind == co::SdoKind::kDownloadRequest || r.kind == co::SdoKind::kUploadResponse) {
      CHECK(d.size == r.size);
      CHECK(d.value == (r.size == 4 ? 0xFFFFFF08U : (0xFFFFFF08U & ((1U << (8 * r.size)) - 1))));
    }
    CHECK_FALSE(co::decode_sdo(f, !r.server, node, d));  // wrong direction
  }
  // 0x6060 = 8 exactly as a drive expects it: 2F 60 60 00 08 00 00 00.
  co::SdoMessage m;
  m.index = 0x6060;
  m.value = 8;
  m.size = 1;
  CanFrame f;
  REQUIRE(co::encode_sdo(1, m, false, f));
  CHECK(bytes(f) == std::vector<int>{0x2F, 0x60, 0x60, 0x00, 0x08, 0x00, 0x00, 0x00});
  m.size = 5;
  CHECK_FALSE(co::encode_sdo(1, m, false, f));
}

TEST_CASE("SDO abort carries the abort code little-endian", "[canopen][codec][sdo]") {
  co::SdoMessage m;
  m.kind = co::SdoKind::kAbort;
  m.index = 0x1A00;
  m.sub = 1;
  m.abort_code = co::kSdoAbortCannotMap;
  CanFrame f;
  REQUIRE(co::encode_sdo(9, m, true, f));
  CHECK(f.id == 0x589U);
  CHECK(bytes(f) == std::vector<int>{0x80, 0x00, 0x1A, 0x01, 0x41, 0x00, 0x04, 0x06});
  std::uint8_t node = 0;
  co::SdoMessage d;
  REQUIRE(co::decode_sdo(f, true, node, d));
  CHECK(d.kind == co::SdoKind::kAbort);
  CHECK(d.abort_code == 0x06040041U);
  CHECK(std::string(co::describe_sdo_abort(d.abort_code)).find("mapped") != std::string::npos);
  CHECK_FALSE(co::decode_sdo(make(0x589, {0x21, 0, 0x10, 0, 0, 0, 0, 0}), true, node, d));
}

TEST_CASE("PDO packing follows the mapping byte for byte, little-endian", "[canopen][codec][pdo]") {
  co::Cia402Objects o;
  o.controlword = 0x000F;
  o.target_position = -2;  // FE FF FF FF
  CanFrame f;
  REQUIRE(co::pack_pdo(0x201, co::CanopenConfig::default_rpdo(), o, f));
  CHECK(f.id == 0x201U);
  CHECK(bytes(f) == std::vector<int>{0x0F, 0x00, 0xFE, 0xFF, 0xFF, 0xFF});

  o.statusword = 0x1237;
  o.position_actual = 0x01020304;
  o.torque_actual = -1000;  // 0xFC18
  REQUIRE(co::pack_pdo(0x181, co::CanopenConfig::default_tpdo(), o, f));
  CHECK(bytes(f) == std::vector<int>{0x37, 0x12, 0x04, 0x03, 0x02, 0x01, 0x18, 0xFC});

  co::Cia402Objects back;
  REQUIRE(co::unpack_pdo(f, co::CanopenConfig::default_tpdo(), back));
  CHECK(back.statusword == 0x1237);
  CHECK(back.position_actual == 0x01020304);
  CHECK(back.torque_actual == -1000);
  f.len = 7;
  CHECK_FALSE(co::unpack_pdo(f, co::CanopenConfig::default_tpdo(), back));
}

TEST_CASE("PDO round trip holds for random values and random valid mappings",
          "[canopen][codec][pdo]") {
  std::mt19937_64 rng(20240611);
  const std::uint16_t objs[] = {0x6040, 0x6041, 0x6060, 0x6061, 0x6064, 0x606C, 0x6077, 0x607A};
  const std::uint8_t bits[] = {16, 16, 8, 8, 32, 32, 16, 32};
  for (int trial = 0; trial < 500; ++trial) {
    co::PdoMapping m;
    std::size_t total = 0;
    for (int k = 0; k < 8; ++k) {
      const auto i = static_cast<std::size_t>(rng() % 8);
      bool dup = m.maps(objs[i]);
      if (!dup && total + bits[i] <= 64) {
        (void)m.add(objs[i], 0, bits[i]);
        total += bits[i];
      }
    }
    REQUIRE(co::validate_mapping(m) == nullptr);
    co::Cia402Objects o;
    o.controlword = static_cast<std::uint16_t>(rng());
    o.statusword = static_cast<std::uint16_t>(rng());
    o.mode = static_cast<std::int8_t>(rng());
    o.mode_display = static_cast<std::int8_t>(rng());
    o.position_actual = static_cast<std::int32_t>(rng());
    o.velocity_actual = static_cast<std::int32_t>(rng());
    o.torque_actual = static_cast<std::int16_t>(rng());
    o.target_position = static_cast<std::int32_t>(rng());
    CanFrame f;
    REQUIRE(co::pack_pdo(0x281, m, o, f));
    CHECK(f.len == total / 8);
    co::Cia402Objects r;
    REQUIRE(co::unpack_pdo(f, m, r));
    for (std::size_t e = 0; e < m.count; ++e) {
      std::uint32_t a = 0;
      std::uint32_t b = 0;
      REQUIRE(co::get_object(o, m.entries[e].index, a));
      REQUIRE(co::get_object(r, m.entries[e].index, b));
      CHECK(a == b);
    }
  }
}

TEST_CASE("invalid PDO mappings are rejected with a reason", "[canopen][codec][pdo]") {
  co::PdoMapping m;
  CHECK(co::validate_mapping(m) != nullptr);  // empty
  (void)m.add(0x6064, 0, 16);                 // wrong size
  CHECK(co::validate_mapping(m) != nullptr);
  co::PdoMapping big;
  (void)big.add(0x6064, 0, 32);
  (void)big.add(0x607A, 0, 32);
  (void)big.add(0x6040, 0, 16);
  CHECK(std::string(co::validate_mapping(big)).find("64 bits") != std::string::npos);
  co::PdoMapping unknown;
  (void)unknown.add(0x1234, 0, 32);
  CHECK(co::validate_mapping(unknown) != nullptr);
  CHECK(co::mapping_value({0x607A, 0, 32}) == 0x607A0020U);
  CHECK(co::mapping_entry(0x60410010U).index == 0x6041);
}

TEST_CASE("statusword patterns decode to the CiA 402 states, extra bits ignored",
          "[canopen][codec][cia402]") {
  struct Row {
    std::uint16_t sw;
    co::State402 s;
  };
  const Row rows[] = {
      {0x0000, co::State402::kNotReadyToSwitchOn},
      {0x0040, co::State402::kSwitchOnDisabled},
      {0x0250, co::State402::kSwitchOnDisabled},
      {0x0021, co::State402::kReadyToSwitchOn},
      {0x0231, co::State402::kReadyToSwitchOn},
      {0x0023, co::State402::kSwitchedOn},
      {0x0027, co::State402::kOperationEnabled},
      {0x1237, co::State402::kOperationEnabled},
      {0x0007, co::State402::kQuickStopActive},
      {0x000F, co::State402::kFaultReactionActive},
      {0x0008, co::State402::kFault},
      {0x0218, co::State402::kFault},
  };
  for (const Row& r : rows) {
    INFO("statusword " << r.sw);
    CHECK(co::decode_statusword(r.sw) == r.s);
  }
  for (int s = 0; s < 8; ++s) {
    const auto st = static_cast<co::State402>(s);
    CHECK(co::decode_statusword(co::encode_statusword(st, co::kSwRemote | co::kSwWarning)) == st);
  }
}

TEST_CASE("the controlword sequence reaches Operation Enabled from every state in a few steps",
          "[canopen][codec][cia402]") {
  for (int s0 = 0; s0 < 8; ++s0) {
    co::State402 s = static_cast<co::State402>(s0);
    if (s == co::State402::kFaultReactionActive) {
      s = co::State402::kFault;  // the drive leaves it by itself
    }
    std::uint16_t prev = 0;
    int steps = 0;
    std::vector<std::uint16_t> sent;
    while (s != co::State402::kOperationEnabled && steps < 8) {
      const std::uint16_t cw = co::controlword_toward_enabled(s, prev);
      s = co::apply_controlword(s, cw, prev);
      sent.push_back(cw);
      prev = cw;
      ++steps;
    }
    INFO("start state " << co::to_string(static_cast<co::State402>(s0)));
    CHECK(s == co::State402::kOperationEnabled);
    CHECK(steps <= 5);
  }
  // From Switch On Disabled: exactly 0x06, 0x07, 0x0F.
  std::uint16_t prev = 0;
  co::State402 s = co::State402::kSwitchOnDisabled;
  std::vector<std::uint16_t> seq;
  for (int i = 0; i < 3; ++i) {
    const std::uint16_t cw = co::controlword_toward_enabled(s, prev);
    seq.push_back(cw);
    s = co::apply_controlword(s, cw, prev);
    prev = cw;
  }
  CHECK(seq == std::vector<std::uint16_t>{0x06, 0x07, 0x0F});
  CHECK(s == co::State402::kOperationEnabled);
}

TEST_CASE("fault reset needs a rising edge of bit 7", "[canopen][codec][cia402]") {
  CHECK(co::apply_controlword(co::State402::kFault, 0x80, 0x80) == co::State402::kFault);
  CHECK(co::apply_controlword(co::State402::kFault, 0x80, 0x00) == co::State402::kSwitchOnDisabled);
  CHECK(co::controlword_toward_enabled(co::State402::kFault, 0x80) == 0x00);
  CHECK(co::controlword_toward_enabled(co::State402::kFault, 0x0F) == 0x80);
  // Quick stop and disable voltage leave Operation Enabled.
  CHECK(co::apply_controlword(co::State402::kOperationEnabled, 0x02, 0x0F) ==
        co::State402::kQuickStopActive);
  CHECK(co::apply_controlword(co::State402::kOperationEnabled, 0x00, 0x0F) ==
        co::State402::kSwitchOnDisabled);
  CHECK(co::apply_controlword(co::State402::kOperationEnabled, 0x07, 0x0F) ==
        co::State402::kSwitchedOn);
}

TEST_CASE("error frames: bus off is recognised from the error class bits", "[canopen][codec]") {
  const CanFrame f = co::make_error_frame(cr10::hal::kCanErrBusOff | cr10::hal::kCanErrCrtl);
  CHECK(co::is_error_frame(f));
  CHECK(co::is_bus_off(f));
  CHECK(f.id == (0x20000000U | 0x44U));
  CHECK_FALSE(co::is_bus_off(co::make_error_frame(cr10::hal::kCanErrCrtl)));
  CHECK_FALSE(co::is_error_frame(co::encode_sync(0x80, 0)));
  // An error frame is never mistaken for a protocol message.
  std::uint8_t node = 0;
  co::NmtState st{};
  CHECK_FALSE(co::decode_heartbeat(co::make_error_frame(0x701), node, st));
}

TEST_CASE("scaling: radians to counts and back, range and NaN guarded", "[canopen][codec]") {
  co::JointDrive d;
  d.counts_per_rad = 1.0e6;
  d.offset_counts = 1000;
  std::int32_t c = 0;
  REQUIRE(co::rad_to_counts(d, 0.5, c));
  CHECK(c == 501000);
  CHECK(co::counts_to_rad(d, c) == Approx(0.5).margin(1e-12));
  CHECK_FALSE(co::rad_to_counts(d, 1e4, c));  // beyond int32
  CHECK_FALSE(co::rad_to_counts(d, std::nan(""), c));
  d.counts_per_rad = -1.0e6;  // reversed direction
  REQUIRE(co::rad_to_counts(d, 0.5, c));
  CHECK(c == -499000);
  d.rated_torque_nm = 50.0;
  CHECK(co::nm_to_permille(d, 25.0) == 500);
  CHECK(co::nm_to_permille(d, 1e9) == 32767);
  CHECK(co::nm_to_permille(d, std::nan("")) == 0);
  CHECK(co::permille_to_nm(d, -200) == Approx(-10.0));
}

TEST_CASE("bus configuration: defaults valid, collisions and bad mappings named by key",
          "[canopen][config]") {
  co::CanopenConfig c;
  std::string e;
  REQUIRE(co::validate(c, e));
  co::CanopenConfig dup = c;
  dup.joints[3].node_id = 2;
  CHECK_FALSE(co::validate(dup, e));
  CHECK(e.find("joints[3].node_id") != std::string::npos);
  co::CanopenConfig clash = c;
  clash.tpdo_cob_base = 0x580;  // TPDO 0x581 = SDO response of node 1
  CHECK_FALSE(co::validate(clash, e));
  CHECK(e.find("collides") != std::string::npos);
  co::CanopenConfig nomap = c;
  nomap.tpdo = co::PdoMapping{};
  (void)nomap.tpdo.add(0x6041, 0, 16);
  CHECK_FALSE(co::validate(nomap, e));
  CHECK(e.find("tpdo") == 0);
  co::CanopenConfig slow = c;
  slow.pdo_timeout_s = 0.005;
  CHECK_FALSE(co::validate(slow, e));
  CHECK(e.find("pdo_timeout_s") == 0);
}

TEST_CASE("codec calls allocate nothing", "[canopen][codec][alloc]") {
  const co::PdoMapping m = co::CanopenConfig::default_tpdo();
  co::Cia402Objects o;
  cr10::test::AllocationScope scope;
  for (int i = 0; i < 1000; ++i) {
    CanFrame f;
    o.position_actual = i;
    (void)co::pack_pdo(0x181, m, o, f);
    (void)co::unpack_pdo(f, m, o);
    co::SdoMessage s;
    (void)co::encode_sdo(1, s, false, f);
    (void)co::decode_statusword(o.statusword);
  }
  CHECK(scope.allocations() == 0U);
}
