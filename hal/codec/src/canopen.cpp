#include "hal_codec/canopen.hpp"

namespace cr10::hal::canopen {
namespace {

void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}

void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) {
    p[i] = static_cast<std::uint8_t>((v >> (8 * i)) & 0xFFU);
  }
}

std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}

std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) {
    v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  }
  return v;
}

CanFrame frame(std::uint32_t id, std::uint8_t len) noexcept {
  CanFrame f;
  f.id = id;
  f.len = len;
  return f;
}

// A plain data frame with an 11-bit identifier (no EFF/RTR/ERR flags).
bool standard_data(const CanFrame& f) noexcept {
  return (f.id & (kCanEffFlag | kCanRtrFlag | kCanErrFlag)) == 0U && f.len <= 8;
}

std::uint8_t node_of(std::uint32_t id, std::uint32_t base) noexcept {
  return static_cast<std::uint8_t>(id - base);
}

bool valid_node(std::uint32_t n) noexcept {
  return n >= 1 && n <= static_cast<std::uint32_t>(kMaxNodeId);
}

}  // namespace

const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::kBootUp:
      return "boot-up";
    case NmtState::kStopped:
      return "stopped";
    case NmtState::kOperational:
      return "operational";
    case NmtState::kPreOperational:
      return "pre-operational";
  }
  return "?";
}

CanFrame encode_nmt(NmtCommand command, std::uint8_t node) noexcept {
  CanFrame f = frame(kCobNmt, 2);
  f.data[0] = static_cast<std::uint8_t>(command);
  f.data[1] = node;
  return f;
}

bool decode_nmt(const CanFrame& f, NmtCommand& command, std::uint8_t& node) noexcept {
  if (!standard_data(f) || f.id != kCobNmt || f.len != 2) {
    return false;
  }
  switch (f.data[0]) {
    case 0x01:
    case 0x02:
    case 0x80:
    case 0x81:
    case 0x82:
      command = static_cast<NmtCommand>(f.data[0]);
      node = f.data[1];
      return node <= kMaxNodeId;
    default:
      return false;
  }
}

CanFrame encode_sync(std::uint32_t cob_id, std::uint8_t counter) noexcept {
  CanFrame f = frame(cob_id & kCanSffMask, counter == 0 ? 0 : 1);
  f.data[0] = counter;
  return f;
}

bool is_sync(const CanFrame& f, std::uint32_t cob_id) noexcept {
  return standard_data(f) && f.id == cob_id && f.len <= 1;
}

CanFrame encode_heartbeat(std::uint8_t node, NmtState state) noexcept {
  CanFrame f = frame(kCobHeartbeatBase + node, 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

bool decode_heartbeat(const CanFrame& f, std::uint8_t& node, NmtState& state) noexcept {
  if (!standard_data(f) || f.len != 1 || f.id <= kCobHeartbeatBase ||
      !valid_node(f.id - kCobHeartbeatBase)) {
    return false;
  }
  const std::uint8_t s = f.data[0] & 0x7FU;  // bit 7 is the toggle bit of node guarding
  if (s != 0x00 && s != 0x04 && s != 0x05 && s != 0x7F) {
    return false;
  }
  node = node_of(f.id, kCobHeartbeatBase);
  state = static_cast<NmtState>(s);
  return true;
}

CanFrame encode_emcy(std::uint8_t node, const Emcy& e) noexcept {
  CanFrame f = frame(kCobEmcyBase + node, 8);
  put_u16(&f.data[0], e.error_code);
  f.data[2] = e.error_register;
  for (std::size_t i = 0; i < e.vendor.size(); ++i) {
    f.data[3 + i] = e.vendor[i];
  }
  return f;
}

bool decode_emcy(const CanFrame& f, std::uint8_t& node, Emcy& e) noexcept {
  if (!standard_data(f) || f.len != 8 || f.id <= kCobEmcyBase || !valid_node(f.id - kCobEmcyBase)) {
    return false;
  }
  node = node_of(f.id, kCobEmcyBase);
  e.error_code = get_u16(&f.data[0]);
  e.error_register = f.data[2];
  for (std::size_t i = 0; i < e.vendor.size(); ++i) {
    e.vendor[i] = f.data[3 + i];
  }
  return true;
}

const char* describe_sdo_abort(std::uint32_t code) noexcept {
  switch (code) {
    case kSdoAbortTimeout:
      return "SDO protocol timed out";
    case kSdoAbortUnknownCommand:
      return "command specifier not valid or unknown";
    case kSdoAbortReadOnly:
      return "attempt to write a read-only object";
    case kSdoAbortNoObject:
      return "object does not exist in the object dictionary";
    case kSdoAbortCannotMap:
      return "object cannot be mapped to the PDO";
    case kSdoAbortMapTooLong:
      return "number and length of mapped objects exceed the PDO length";
    case kSdoAbortLengthMismatch:
      return "data type does not match, length of service parameter does not match";
    case kSdoAbortNoSubindex:
      return "sub-index does not exist";
    case kSdoAbortValueRange:
      return "invalid value for parameter";
    case kSdoAbortGeneral:
      return "general error";
    case kSdoAbortWrongState:
      return "data cannot be transferred because of the present device state";
    default:
      return "abort";
  }
}

// Expedited transfer command bytes (CiA 301): ccs/scs in bits 7..5, n (unused bytes) in bits
// 3..2, e (expedited) bit 1, s (size indicated) bit 0.
bool encode_sdo(std::uint8_t node, const SdoMessage& m, bool from_server, CanFrame& out) noexcept {
  const bool carries_data =
      m.kind == SdoKind::kDownloadRequest || m.kind == SdoKind::kUploadResponse;
  if (carries_data && (m.size < 1 || m.size > 4)) {
    return false;
  }
  bool server = false;
  std::uint8_t cmd = 0;
  switch (m.kind) {
    case SdoKind::kDownloadRequest:
      cmd = static_cast<std::uint8_t>(0x23U | ((4U - m.size) << 2));
      break;
    case SdoKind::kDownloadResponse:
      cmd = 0x60;
      server = true;
      break;
    case SdoKind::kUploadRequest:
      cmd = 0x40;
      break;
    case SdoKind::kUploadResponse:
      cmd = static_cast<std::uint8_t>(0x43U | ((4U - m.size) << 2));
      server = true;
      break;
    case SdoKind::kAbort:
      cmd = 0x80;
      server = from_server;
      break;
  }
  out = frame((server ? kCobSdoTxBase : kCobSdoRxBase) + node, 8);
  out.data[0] = cmd;
  put_u16(&out.data[1], m.index);
  out.data[3] = m.sub;
  if (carries_data) {
    const std::uint32_t mask = m.size == 4 ? 0xFFFFFFFFU : ((1U << (8U * m.size)) - 1U);
    put_u32(&out.data[4], m.value & mask);
  } else if (m.kind == SdoKind::kAbort) {
    put_u32(&out.data[4], m.abort_code);
  }
  return true;
}

bool decode_sdo(const CanFrame& f, bool from_server, std::uint8_t& node, SdoMessage& m) noexcept {
  const std::uint32_t base = from_server ? kCobSdoTxBase : kCobSdoRxBase;
  if (!standard_data(f) || f.len != 8 || f.id <= base || !valid_node(f.id - base)) {
    return false;
  }
  const std::uint8_t cmd = f.data[0];
  SdoMessage r;
  r.index = get_u16(&f.data[1]);
  r.sub = f.data[3];
  const std::uint32_t payload = get_u32(&f.data[4]);
  const auto expedited_size = [cmd]() {
    return static_cast<std::uint8_t>(4U - ((cmd >> 2) & 0x3U));
  };
  if ((cmd & 0xE0U) == 0x80U) {
    r.kind = SdoKind::kAbort;
    r.abort_code = payload;
  } else if (from_server && cmd == 0x60) {
    r.kind = SdoKind::kDownloadResponse;
  } else if (from_server && (cmd & 0xF3U) == 0x43U) {
    r.kind = SdoKind::kUploadResponse;
    r.size = expedited_size();
  } else if (!from_server && (cmd & 0xF3U) == 0x23U) {
    r.kind = SdoKind::kDownloadRequest;
    r.size = expedited_size();
  } else if (!from_server && cmd == 0x40) {
    r.kind = SdoKind::kUploadRequest;
  } else {
    return false;  // segmented / block transfers are not used by this codec
  }
  if (r.kind == SdoKind::kDownloadRequest || r.kind == SdoKind::kUploadResponse) {
    r.value = r.size == 4 ? payload : (payload & ((1U << (8U * r.size)) - 1U));
  }
  node = node_of(f.id, base);
  m = r;
  return true;
}

bool PdoMapping::add(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) noexcept {
  if (count >= entries.size()) {
    return false;
  }
  entries[count++] = PdoEntry{index, sub, bits};
  return true;
}

bool PdoMapping::maps(std::uint16_t index) const noexcept {
  for (std::size_t i = 0; i < count && i < entries.size(); ++i) {
    if (entries[i].index == index) {
      return true;
    }
  }
  return false;
}

std::size_t PdoMapping::bytes() const noexcept {
  std::size_t bits = 0;
  for (std::size_t i = 0; i < count && i < entries.size(); ++i) {
    bits += entries[i].bits;
  }
  return bits / 8;
}

namespace {

// Natural size [bits] of each process object.
int object_bits(std::uint16_t index) noexcept {
  switch (index) {
    case kObjControlword:
    case kObjStatusword:
    case kObjTorqueActual:
      return 16;
    case kObjModesOfOperation:
    case kObjModesDisplay:
      return 8;
    case kObjPositionActual:
    case kObjVelocityActual:
    case kObjTargetPosition:
      return 32;
    default:
      return 0;
  }
}

std::uint32_t sign_extend(std::uint32_t raw, int bits) noexcept {
  if (bits >= 32) {
    return raw;
  }
  const std::uint32_t sign = 1U << (bits - 1);
  const std::uint32_t mask = (1U << bits) - 1U;
  raw &= mask;
  return (raw & sign) != 0U ? (raw | ~mask) : raw;
}

}  // namespace

const char* validate_mapping(const PdoMapping& m) noexcept {
  if (m.count == 0) {
    return "the mapping is empty";
  }
  if (m.count > kMaxPdoEntries) {
    return "more than 8 mapped objects";
  }
  std::size_t bits = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    const PdoEntry& e = m.entries[i];
    const int natural = object_bits(e.index);
    if (natural == 0 || e.sub != 0) {
      return "an entry is not a supported CiA 402 process object (0x6040, 0x6041, 0x6060, 0x6061, "
             "0x6064, 0x606C, 0x6077, 0x607A; subindex 0)";
    }
    if (e.bits != natural) {
      return "an entry's size does not match its object (0x6060/0x6061: 8, 0x6040/0x6041/0x6077: "
             "16, others: 32 bits)";
    }
    bits += e.bits;
  }
  if (bits > 64) {
    return "the mapped objects exceed 64 bits";
  }
  return nullptr;
}

int natural_bits(std::uint16_t index) noexcept {
  return object_bits(index);
}

bool is_process_object(std::uint16_t index) noexcept {
  return object_bits(index) != 0;
}

bool get_object(const Cia402Objects& o, std::uint16_t index, std::uint32_t& raw) noexcept {
  switch (index) {
    case kObjControlword:
      raw = o.controlword;
      return true;
    case kObjStatusword:
      raw = o.statusword;
      return true;
    case kObjModesOfOperation:
      raw = static_cast<std::uint32_t>(o.mode);
      return true;
    case kObjModesDisplay:
      raw = static_cast<std::uint32_t>(o.mode_display);
      return true;
    case kObjPositionActual:
      raw = static_cast<std::uint32_t>(o.position_actual);
      return true;
    case kObjVelocityActual:
      raw = static_cast<std::uint32_t>(o.velocity_actual);
      return true;
    case kObjTorqueActual:
      raw = static_cast<std::uint32_t>(o.torque_actual);
      return true;
    case kObjTargetPosition:
      raw = static_cast<std::uint32_t>(o.target_position);
      return true;
    default:
      return false;
  }
}

bool set_object(Cia402Objects& o, std::uint16_t index, std::uint32_t raw) noexcept {
  const int bits = object_bits(index);
  if (bits == 0) {
    return false;
  }
  const std::uint32_t v = sign_extend(raw, bits);
  switch (index) {
    case kObjControlword:
      o.controlword = static_cast<std::uint16_t>(v);
      break;
    case kObjStatusword:
      o.statusword = static_cast<std::uint16_t>(v);
      break;
    case kObjModesOfOperation:
      o.mode = static_cast<std::int8_t>(v);
      break;
    case kObjModesDisplay:
      o.mode_display = static_cast<std::int8_t>(v);
      break;
    case kObjPositionActual:
      o.position_actual = static_cast<std::int32_t>(v);
      break;
    case kObjVelocityActual:
      o.velocity_actual = static_cast<std::int32_t>(v);
      break;
    case kObjTorqueActual:
      o.torque_actual = static_cast<std::int16_t>(v);
      break;
    case kObjTargetPosition:
      o.target_position = static_cast<std::int32_t>(v);
      break;
    default:
      return false;
  }
  return true;
}

bool pack_pdo(std::uint32_t cob_id, const PdoMapping& m, const Cia402Objects& o,
              CanFrame& out) noexcept {
  if (validate_mapping(m) != nullptr) {
    return false;
  }
  out = frame(cob_id & kCanSffMask, static_cast<std::uint8_t>(m.bytes()));
  std::size_t pos = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    std::uint32_t raw = 0;
    (void)get_object(o, m.entries[i].index, raw);
    const std::size_t n = m.entries[i].bits / 8U;
    for (std::size_t b = 0; b < n; ++b) {
      out.data[pos + b] = static_cast<std::uint8_t>((raw >> (8U * b)) & 0xFFU);
    }
    pos += n;
  }
  return true;
}

bool unpack_pdo(const CanFrame& f, const PdoMapping& m, Cia402Objects& o) noexcept {
  if (!standard_data(f) || validate_mapping(m) != nullptr || f.len != m.bytes()) {
    return false;
  }
  Cia402Objects r = o;
  std::size_t pos = 0;
  for (std::size_t i = 0; i < m.count; ++i) {
    const std::size_t n = m.entries[i].bits / 8U;
    std::uint32_t raw = 0;
    for (std::size_t b = 0; b < n; ++b) {
      raw |= static_cast<std::uint32_t>(f.data[pos + b]) << (8U * b);
    }
    (void)set_object(r, m.entries[i].index, raw);
    pos += n;
  }
  o = r;
  return true;
}

const char* to_string(State402 s) noexcept {
  switch (s) {
    case State402::kNotReadyToSwitchOn:
      return "not-ready-to-switch-on";
    case State402::kSwitchOnDisabled:
      return "switch-on-disabled";
    case State402::kReadyToSwitchOn:
      return "ready-to-switch-on";
    case State402::kSwitchedOn:
      return "switched-on";
    case State402::kOperationEnabled:
      return "operation-enabled";
    case State402::kQuickStopActive:
      return "quick-stop-active";
    case State402::kFaultReactionActive:
      return "fault-reaction-active";
    case State402::kFault:
      return "fault";
    case State402::kUnknown:
      return "unknown";
  }
  return "?";
}

State402 decode_statusword(std::uint16_t sw) noexcept {
  switch (sw & 0x4FU) {
    case 0x00:
      return State402::kNotReadyToSwitchOn;
    case 0x40:
      return State402::kSwitchOnDisabled;
    case 0x0F:
      return State402::kFaultReactionActive;
    case 0x08:
      return State402::kFault;
    default:
      break;
  }
  switch (sw & 0x6FU) {
    case 0x21:
      return State402::kReadyToSwitchOn;
    case 0x23:
      return State402::kSwitchedOn;
    case 0x27:
      return State402::kOperationEnabled;
    case 0x07:
      return State402::kQuickStopActive;
    default:
      return State402::kUnknown;
  }
}

std::uint16_t encode_statusword(State402 s, std::uint16_t extra) noexcept {
  std::uint16_t v = 0;
  switch (s) {
    case State402::kNotReadyToSwitchOn:
      v = 0x0000;
      break;
    case State402::kSwitchOnDisabled:
      v = 0x0040;
      break;
    case State402::kReadyToSwitchOn:
      v = 0x0021;
      break;
    case State402::kSwitchedOn:
      v = 0x0023;
      break;
    case State402::kOperationEnabled:
      v = 0x0027;
      break;
    case State402::kQuickStopActive:
      v = 0x0007;
      break;
    case State402::kFaultReactionActive:
      v = 0x000F;
      break;
    case State402::kFault:
      v = 0x0008;
      break;
    case State402::kUnknown:
      v = 0x0000;
      break;
  }
  return static_cast<std::uint16_t>(v | extra);
}

std::uint16_t controlword_toward_enabled(State402 state, std::uint16_t previous_cw) noexcept {
  switch (state) {
    case State402::kFault:
      // Fault reset acts on the rising edge of bit 7: send it low first.
      return (previous_cw & kCwFaultReset) != 0U ? kCwDisableVoltage : kCwFaultReset;
    case State402::kSwitchOnDisabled:
      return kCwShutdown;
    case State402::kReadyToSwitchOn:
      return kCwSwitchOn;
    case State402::kSwitchedOn:
    case State402::kOperationEnabled:
      return kCwEnableOperation;
    case State402::kQuickStopActive:
    case State402::kNotReadyToSwitchOn:
    case State402::kFaultReactionActive:
    case State402::kUnknown:
      return kCwDisableVoltage;
  }
  return kCwDisableVoltage;
}

State402 apply_controlword(State402 state, std::uint16_t cw, std::uint16_t previous_cw) noexcept {
  // Command decoding (CiA 402): bits 0..3 and 7 select the command.
  const bool fault_reset_edge = (cw & 0x80U) != 0U && (previous_cw & 0x80U) == 0U;
  const bool disable_voltage = (cw & 0x02U) == 0U;                 // xxxx xx0x
  const bool quick_stop = !disable_voltage && (cw & 0x04U) == 0U;  // xxxx x01x
  const bool shutdown = (cw & 0x87U) == 0x06U;                     // 0xxx x110
  const bool switch_on = (cw & 0x8FU) == 0x07U;                    // 0xxx 0111
  const bool enable_op = (cw & 0x8FU) == 0x0FU;                    // 0xxx 1111
  const bool disable_op = switch_on;                               // 0xxx 0111 (from enabled)
  switch (state) {
    case State402::kNotReadyToSwitchOn:
      return State402::kSwitchOnDisabled;  // transition 1, automatic after self test
    case State402::kSwitchOnDisabled:
      return shutdown ? State402::kReadyToSwitchOn : state;  // 2
    case State402::kReadyToSwitchOn:
      if (disable_voltage || quick_stop) {
        return State402::kSwitchOnDisabled;  // 7
      }
      if (switch_on) {
        return State402::kSwitchedOn;  // 3
      }
      if (enable_op) {
        return State402::kOperationEnabled;  // 3 + 4 in one step, as drives commonly allow
      }
      return state;
    case State402::kSwitchedOn:
      if (disable_voltage || quick_stop) {
        return State402::kSwitchOnDisabled;  // 10
      }
      if (shutdown) {
        return State402::kReadyToSwitchOn;  // 6
      }
      return enable_op ? State402::kOperationEnabled : state;  // 4
    case State402::kOperationEnabled:
      if (disable_voltage) {
        return State402::kSwitchOnDisabled;  // 9
      }
      if (quick_stop) {
        return State402::kQuickStopActive;  // 11
      }
      if (shutdown) {
        return State402::kReadyToSwitchOn;  // 8
      }
      return disable_op ? State402::kSwitchedOn : state;  // 5
    case State402::kQuickStopActive:
      if (disable_voltage) {
        return State402::kSwitchOnDisabled;  // 12
      }
      return enable_op ? State402::kOperationEnabled : state;  // 16
    case State402::kFaultReactionActive:
      return state;  // 14 happens in the drive when the reaction is done
    case State402::kFault:
      return fault_reset_edge ? State402::kSwitchOnDisabled : state;  // 15
    case State402::kUnknown:
      return state;
  }
  return state;
}

CanFrame make_error_frame(std::uint32_t classes) noexcept {
  // The kernel delivers error frames with len 8 (CAN_ERR_DLC).
  return frame(kCanErrFlag | (classes & kCanErrMask), 8);
}

}  // namespace cr10::hal::canopen
