// libFuzzer harness: the CANopen codec (NMT, SYNC, heartbeat, EMCY, SDO, PDO, CiA 402 words,
// unit scaling) on arbitrary frames, with both directions of every service.
// Invariants: a decoder accepts only frames of its COB-ID range, length and flags, and reports
// node ids in 1..127 (NMT: 0..127); what a decoder accepts re-encodes to a frame that decodes to
// the same fields (NMT, heartbeat and EMCY to the same bytes); an encoder never writes past len
// and its frames always decode; PDO unpack -> pack gives back the frame's bytes for a valid
// mapping without repeats, and an invalid mapping or a length mismatch leaves the objects alone;
// statusword and controlword logic never leaves the State402 enum; counts <-> radians round-trip
// exactly for scalings in the documented range.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.hpp"
#include "hal_codec/canopen.hpp"
#include "hal_codec/canopen_config.hpp"

using namespace cr10::hal;
using namespace cr10::hal::canopen;

namespace {

using cr10::fuzz::Bytes;

bool same_frame(const CanFrame& a, const CanFrame& b) {
  return a.id == b.id && a.len == b.len && a.data == b.data;
}

// Bytes past len are zero (the CanFrame contract), so an encoder never leaks old data.
bool clean_tail(const CanFrame& f) {
  for (std::size_t i = f.len; i < f.data.size(); ++i) {
    if (f.data[i] != 0) {
      return false;
    }
  }
  return f.len <= 8;
}

bool plain(const CanFrame& f) {
  return (f.id & (kCanEffFlag | kCanRtrFlag | kCanErrFlag)) == 0U && f.len <= 8;
}

bool valid_state402(State402 s) {
  return static_cast<std::uint8_t>(s) <= static_cast<std::uint8_t>(State402::kUnknown);
}

bool same_sdo(const SdoMessage& a, const SdoMessage& b) {
  return a.kind == b.kind && a.index == b.index && a.sub == b.sub && a.value == b.value &&
         a.size == b.size && a.abort_code == b.abort_code;
}

void services(const CanFrame& f) {
  NmtCommand cmd{};
  std::uint8_t node = 0xFF;
  if (decode_nmt(f, cmd, node)) {
    CR10_FUZZ_CHECK(plain(f) && f.id == kCobNmt && f.len == 2 && node <= kMaxNodeId);
    const CanFrame g = encode_nmt(cmd, node);
    CR10_FUZZ_CHECK(same_frame(f, g) && clean_tail(g));
  }
  if (is_sync(f, kCobSync)) {
    CR10_FUZZ_CHECK(plain(f) && f.id == kCobSync && f.len <= 1);
  }
  NmtState state{};
  if (decode_heartbeat(f, node, state)) {
    CR10_FUZZ_CHECK(plain(f) && f.len == 1 && node >= 1 && node <= kMaxNodeId);
    CR10_FUZZ_CHECK(f.id == kCobHeartbeatBase + node);
    CR10_FUZZ_CHECK(std::strcmp(to_string(state), "?") != 0);
    const CanFrame g = encode_heartbeat(node, state);
    CR10_FUZZ_CHECK(clean_tail(g));
    // Bit 7 (the node-guarding toggle) is dropped by the decoder.
    CR10_FUZZ_CHECK(g.id == f.id && g.len == 1 && g.data[0] == (f.data[0] & 0x7FU));
  }
  Emcy e;
  if (decode_emcy(f, node, e)) {
    CR10_FUZZ_CHECK(plain(f) && f.len == 8 && node >= 1 && node <= kMaxNodeId);
    CR10_FUZZ_CHECK(f.id == kCobEmcyBase + node && f.id != kCobSync);
    const CanFrame g = encode_emcy(node, e);
    CR10_FUZZ_CHECK(same_frame(f, g));
  }
  for (const bool from_server : {false, true}) {
    SdoMessage m;
    if (!decode_sdo(f, from_server, node, m)) {
      continue;
    }
    CR10_FUZZ_CHECK(plain(f) && f.len == 8 && node >= 1 && node <= kMaxNodeId);
    CR10_FUZZ_CHECK(f.id == (from_server ? kCobSdoTxBase : kCobSdoRxBase) + node);
    const bool data = m.kind == SdoKind::kDownloadRequest || m.kind == SdoKind::kUploadResponse;
    if (data) {
      CR10_FUZZ_CHECK(m.size >= 1 && m.size <= 4);
      CR10_FUZZ_CHECK(m.size == 4 || (m.value >> (8U * m.size)) == 0U);
    }
    CanFrame g;
    CR10_FUZZ_CHECK(encode_sdo(node, m, from_server, g));
    CR10_FUZZ_CHECK(clean_tail(g) && g.id == f.id && g.len == 8);
    std::uint8_t node2 = 0;
    SdoMessage back;
    CR10_FUZZ_CHECK(decode_sdo(g, from_server, node2, back));
    CR10_FUZZ_CHECK(node2 == node && same_sdo(m, back));
    CR10_FUZZ_CHECK(describe_sdo_abort(m.abort_code) != nullptr);
  }
  CR10_FUZZ_CHECK(is_bus_off(f) == (is_error_frame(f) && (f.id & kCanErrBusOff) != 0U));
}

// An SDO built from input fields: encodes unless a data size is out of range, and decodes back.
void sdo_encode(Bytes& in) {
  SdoMessage m;
  m.kind = static_cast<SdoKind>(in.take<std::uint8_t>() % 5);
  m.index = in.take<std::uint16_t>();
  m.sub = in.take<std::uint8_t>();
  m.value = in.take<std::uint32_t>();
  m.size = in.take<std::uint8_t>() % 6;
  m.abort_code = in.take<std::uint32_t>();
  const auto node = static_cast<std::uint8_t>(1 + in.take<std::uint8_t>() % kMaxNodeId);
  const bool from_server = (in.take<std::uint8_t>() & 1U) != 0;
  CanFrame f;
  const bool data = m.kind == SdoKind::kDownloadRequest || m.kind == SdoKind::kUploadResponse;
  const bool ok = encode_sdo(node, m, from_server, f);
  CR10_FUZZ_CHECK(ok == (!data || (m.size >= 1 && m.size <= 4)));
  if (!ok) {
    return;
  }
  CR10_FUZZ_CHECK(clean_tail(f) && f.len == 8);
  // Requests travel to the server, responses from it; an abort goes the way it is told.
  const bool to_client = m.kind == SdoKind::kDownloadResponse ||
                         m.kind == SdoKind::kUploadResponse ||
                         (m.kind == SdoKind::kAbort && from_server);
  std::uint8_t node2 = 0;
  SdoMessage back;
  CR10_FUZZ_CHECK(decode_sdo(f, to_client, node2, back));
  CR10_FUZZ_CHECK(node2 == node && back.kind == m.kind && back.index == m.index &&
                  back.sub == m.sub);
  if (data) {
    const std::uint32_t mask = m.size == 4 ? 0xFFFFFFFFU : ((1U << (8U * m.size)) - 1U);
    CR10_FUZZ_CHECK(back.size == m.size && back.value == (m.value & mask));
  }
  if (m.kind == SdoKind::kAbort) {
    CR10_FUZZ_CHECK(back.abort_code == m.abort_code);
  }
}

Cia402Objects objects_from(Bytes& in) {
  Cia402Objects o;
  o.controlword = in.take<std::uint16_t>();
  o.statusword = in.take<std::uint16_t>();
  o.mode = in.take<std::int8_t>();
  o.mode_display = in.take<std::int8_t>();
  o.position_actual = in.take<std::int32_t>();
  o.velocity_actual = in.take<std::int32_t>();
  o.torque_actual = in.take<std::int16_t>();
  o.target_position = in.take<std::int32_t>();
  return o;
}

bool same_objects(const Cia402Objects& a, const Cia402Objects& b) {
  return std::memcmp(&a, &b, sizeof(a)) == 0;
}

void pdo(Bytes& in, const CanFrame& f) {
  static constexpr std::uint16_t kObjects[] = {
      kObjControlword,    kObjStatusword,     kObjModesOfOperation, kObjModesDisplay,
      kObjPositionActual, kObjVelocityActual, kObjTorqueActual,     kObjTargetPosition};
  PdoMapping m;
  const std::size_t n = in.take<std::uint8_t>() % (kMaxPdoEntries + 2);
  bool repeats = false;
  for (std::size_t i = 0; i < n; ++i) {
    const auto pick = in.take<std::uint8_t>();
    // Mostly real objects at their natural size, sometimes anything, so both paths are hit.
    PdoEntry e;
    if ((pick & 0xC0U) != 0xC0U) {
      e.index = kObjects[pick % 8];
      e.bits = static_cast<std::uint8_t>(natural_bits(e.index));
    } else {
      e.index = in.take<std::uint16_t>();
      e.sub = in.take<std::uint8_t>();
      e.bits = in.take<std::uint8_t>();
    }
    repeats = repeats || m.maps(e.index);
    const bool added = m.add(e.index, e.sub, e.bits);
    CR10_FUZZ_CHECK(added == (i < kMaxPdoEntries));
    if (added) {
      CR10_FUZZ_CHECK(mapping_entry(mapping_value(e)).index == e.index &&
                      mapping_entry(mapping_value(e)).sub == e.sub &&
                      mapping_entry(mapping_value(e)).bits == e.bits);
    }
  }
  const bool valid = validate_mapping(m) == nullptr;
  if (valid) {
    CR10_FUZZ_CHECK(m.count >= 1 && m.count <= kMaxPdoEntries && m.bytes() <= 8);
    for (std::size_t i = 0; i < m.count; ++i) {
      CR10_FUZZ_CHECK(is_process_object(m.entries[i].index) && m.entries[i].sub == 0 &&
                      m.entries[i].bits == natural_bits(m.entries[i].index));
    }
  }
  const Cia402Objects start = objects_from(in);

  // Unpack an arbitrary frame.
  Cia402Objects o = start;
  const bool unpacked = unpack_pdo(f, m, o);
  CR10_FUZZ_CHECK(!unpacked || (valid && f.len == m.bytes()));
  if (!unpacked) {
    CR10_FUZZ_CHECK(same_objects(o, start));
  } else {
    CanFrame g;
    CR10_FUZZ_CHECK(pack_pdo(f.id, m, o, g));
    CR10_FUZZ_CHECK(clean_tail(g) && g.len == f.len && g.id == (f.id & kCanSffMask));
    if (!repeats) {
      CR10_FUZZ_CHECK(std::memcmp(g.data.data(), f.data.data(), f.len) == 0);
    }
    Cia402Objects again = start;
    CR10_FUZZ_CHECK(unpack_pdo(g, m, again));
    CR10_FUZZ_CHECK(same_objects(again, o));
  }

  // Pack the objects and unpack them into a blank set: every mapped object arrives intact.
  CanFrame g;
  const bool packed = pack_pdo(tpdo_cob_base(1) + 1, m, start, g);
  CR10_FUZZ_CHECK(packed == valid);
  if (packed) {
    CR10_FUZZ_CHECK(clean_tail(g) && g.len == m.bytes());
    Cia402Objects blank;
    CR10_FUZZ_CHECK(unpack_pdo(g, m, blank));
    for (std::size_t i = 0; i < m.count; ++i) {
      std::uint32_t a = 0;
      std::uint32_t b = 0;
      CR10_FUZZ_CHECK(get_object(start, m.entries[i].index, a));
      CR10_FUZZ_CHECK(get_object(blank, m.entries[i].index, b));
      CR10_FUZZ_CHECK(a == b);
    }
  }
}

void state_machine(Bytes& in) {
  const auto sw = in.take<std::uint16_t>();
  const State402 s = decode_statusword(sw);
  CR10_FUZZ_CHECK(valid_state402(s) && to_string(s) != nullptr);
  if (s != State402::kUnknown) {
    const auto extra = static_cast<std::uint16_t>(in.take<std::uint16_t>() & ~0x6FU);
    CR10_FUZZ_CHECK(decode_statusword(encode_statusword(s)) == s);
    CR10_FUZZ_CHECK(decode_statusword(encode_statusword(s, extra)) == s);
  }
  const auto cw = in.take<std::uint16_t>();
  const auto prev = in.take<std::uint16_t>();
  const State402 next = apply_controlword(s, cw, prev);
  CR10_FUZZ_CHECK(valid_state402(next) && to_string(next) != nullptr);
  (void)controlword_toward_enabled(s, prev);
  // The master's sequence reaches Operation Enabled from every state the drive can be in
  // within a few steps (the drive answering as apply_controlword says).
  if (s != State402::kUnknown && s != State402::kFaultReactionActive) {
    State402 cur = s;
    std::uint16_t last = prev;
    for (int step = 0; step < 8 && cur != State402::kOperationEnabled; ++step) {
      const std::uint16_t c = controlword_toward_enabled(cur, last);
      cur = apply_controlword(cur, c, last);
      last = c;
    }
    CR10_FUZZ_CHECK(cur == State402::kOperationEnabled);
  }
}

void scaling(Bytes& in) {
  JointDrive d;
  const double mag = 1.0 + static_cast<double>(in.take<std::uint32_t>() % 100'000'000U);
  d.counts_per_rad = (in.take<std::uint8_t>() & 1U) != 0 ? -mag : mag;
  d.offset_counts = in.take<std::int32_t>();
  d.rated_torque_nm = 0.001 + static_cast<double>(in.take<std::uint16_t>());
  const auto counts = in.take<std::int32_t>();
  const double q = counts_to_rad(d, counts);
  CR10_FUZZ_CHECK(std::isfinite(q));
  std::int32_t back = 0;
  CR10_FUZZ_CHECK(rad_to_counts(d, q, back) && back == counts);
  const auto v = in.take<std::int32_t>();
  const double qd = counts_to_radps(d, v);
  CR10_FUZZ_CHECK(std::isfinite(qd) && radps_to_counts(d, qd) == v);
  const auto pm = in.take<std::int16_t>();
  const double tau = permille_to_nm(d, pm);
  CR10_FUZZ_CHECK(std::isfinite(tau) && nm_to_permille(d, tau) == pm);
  double any = 0.0;
  const auto raw = in.take<std::uint64_t>();
  std::memcpy(&any, &raw, sizeof(any));
  std::int32_t c = 0;
  if (rad_to_counts(d, any, c)) {
    CR10_FUZZ_CHECK(std::isfinite(any));
  }
  (void)radps_to_counts(d, any);
  (void)nm_to_permille(d, any);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  Bytes in(data, size);
  while (in.left() > 0) {
    // A frame: mostly 11-bit ids and lengths 0..8; now and then flags and lengths past 8.
    CanFrame f;
    const auto ctl = in.take<std::uint8_t>();
    f.id = in.take<std::uint16_t>() & kCanSffMask;
    if ((ctl & 0xE0U) == 0xE0U) {
      f.id |= static_cast<std::uint32_t>(ctl & 0x07U) << 29;
    }
    f.len = static_cast<std::uint8_t>((ctl & 0x10U) != 0 ? (ctl & 0x0FU) : (ctl & 0x0FU) % 9);
    for (std::size_t i = 0; i < std::min<std::size_t>(f.len, 8); ++i) {
      f.data[i] = in.take<std::uint8_t>();
    }
    services(f);
    switch (in.take<std::uint8_t>() % 4) {
      case 0:
        sdo_encode(in);
        break;
      case 1:
        pdo(in, f);
        break;
      case 2:
        state_machine(in);
        break;
      default:
        scaling(in);
        break;
    }
  }
  return 0;
}
