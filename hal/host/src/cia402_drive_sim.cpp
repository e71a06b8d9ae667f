#include "hal_host/cia402_drive_sim.hpp"

#include <algorithm>

namespace cr10::hal {
namespace {

namespace co = cr10::hal::canopen;

co::PdoMapping factory_rpdo() noexcept {
  co::PdoMapping m;
  (void)m.add(co::kObjControlword, 0, 16);
  (void)m.add(co::kObjModesOfOperation, 0, 8);
  return m;
}

co::PdoMapping factory_tpdo() noexcept {
  co::PdoMapping m;
  (void)m.add(co::kObjStatusword, 0, 16);
  (void)m.add(co::kObjModesDisplay, 0, 8);
  return m;
}

bool mode_supported(std::int8_t m) noexcept {
  return m == 1 || m == 3 || m == 6 || m == 7 || m == 8 || m == 9 || m == 10;
}

}  // namespace

Cia402DriveSim::Cia402DriveSim(const control::Cr10Model& model, const Cr10PlantParams& params,
                               const co::CanopenConfig& bus, CanTransport& transport,
                               const JointArray& q0_rad, bool factory_mapping)
    : plant_(model, params), bus_(bus), transport_(transport), factory_mapping_(factory_mapping) {
  plant_.reset(q0_rad);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    Drive& d = drives_[j];
    d.cfg = bus.joints[j];
    d.id = bus.joints[j].node_id;
    d.target_rad = q0_rad[j];
    std::int32_t c = 0;
    if (co::rad_to_counts(d.cfg, q0_rad[j], c)) {
      d.obj.position_actual = c;
    }
    reset_communication(d);
    d.nmt = co::NmtState::kPreOperational;
    d.send_bootup = true;  // power-on boot-up message on the first service()
  }
}

void Cia402DriveSim::reset_communication(Drive& d) noexcept {
  // Communication objects (0x1000..0x1FFF) return to their defaults; the drive's application
  // state, a fault included, is kept.
  d.heartbeat_ms = 0;
  if (factory_mapping_) {
    d.rpdo = factory_rpdo();
    d.tpdo = factory_tpdo();
    d.rpdo_type = 0xFF;
    d.tpdo_type = 0xFF;
    d.rpdo_cob = co::rpdo_cob_base(bus_.rpdo_number) + d.id;
    d.tpdo_cob = co::tpdo_cob_base(bus_.tpdo_number) + d.id;
  } else {
    d.rpdo = bus_.rpdo;
    d.tpdo = bus_.tpdo;
    d.rpdo_type = co::kPdoTransmissionSynchronous;
    d.tpdo_type = co::kPdoTransmissionSynchronous;
    d.rpdo_cob = bus_.rpdo_cob_base + d.id;
    d.tpdo_cob = bus_.tpdo_cob_base + d.id;
  }
}

co::State402 Cia402DriveSim::state(std::size_t joint) const noexcept {
  return joint < kJointCount ? drives_[joint].state : co::State402::kUnknown;
}

co::NmtState Cia402DriveSim::nmt_state(std::size_t joint) const noexcept {
  return joint < kJointCount ? drives_[joint].nmt : co::NmtState::kStopped;
}

void Cia402DriveSim::inject_silence(std::size_t joint, bool silent) noexcept {
  if (joint < kJointCount) {
    drives_[joint].silent = silent;
  }
}

void Cia402DriveSim::inject_drive_fault(std::size_t joint, std::uint16_t error_code) noexcept {
  if (joint < kJointCount) {
    drives_[joint].fault_pending = true;
    drives_[joint].fault_code = error_code;
  }
}

void Cia402DriveSim::inject_bus_off() noexcept {
  bus_off_pending_ = true;
}

void Cia402DriveSim::clear_injections() noexcept {
  for (Drive& d : drives_) {
    d.silent = false;
  }
}

Cia402DriveSim::Drive* Cia402DriveSim::by_id(std::uint8_t id) noexcept {
  for (Drive& d : drives_) {
    if (d.id == id) {
      return &d;
    }
  }
  return nullptr;
}

void Cia402DriveSim::send(const CanFrame& f) noexcept {
  (void)transport_.send(f);  // a full queue loses the frame, as on a real bus
}

void Cia402DriveSim::send_heartbeat(Drive& d, std::int64_t now_ns) noexcept {
  send(co::encode_heartbeat(d.id, d.nmt));
  d.last_hb_ns = now_ns;
}

void Cia402DriveSim::on_nmt(co::NmtCommand c, std::uint8_t node, std::int64_t now_ns) noexcept {
  for (Drive& d : drives_) {
    if ((node != 0 && node != d.id) || d.silent) {
      continue;
    }
    switch (c) {
      case co::NmtCommand::kResetNode:
        d.state = co::State402::kSwitchOnDisabled;
        d.obj.mode = 0;
        [[fallthrough]];
      case co::NmtCommand::kResetCommunication:
        reset_communication(d);
        d.nmt = co::NmtState::kBootUp;
        send(co::encode_heartbeat(d.id, co::NmtState::kBootUp));
        d.send_bootup = false;
        d.nmt = co::NmtState::kPreOperational;
        d.last_hb_ns = now_ns;
        break;
      case co::NmtCommand::kStart:
        d.nmt = co::NmtState::kOperational;
        send_heartbeat(d, now_ns);
        break;
      case co::NmtCommand::kStop:
        d.nmt = co::NmtState::kStopped;
        send_heartbeat(d, now_ns);
        break;
      case co::NmtCommand::kEnterPreOperational:
        d.nmt = co::NmtState::kPreOperational;
        send_heartbeat(d, now_ns);
        break;
    }
  }
}

bool Cia402DriveSim::sdo_write(Drive& d, const co::SdoMessage& m, std::uint32_t& abort) noexcept {
  const auto need = [&](std::uint8_t size) {
    if (m.size != size) {
      abort = co::kSdoAbortLengthMismatch;
      return false;
    }
    return true;
  };
  const auto rpdo_comm = static_cast<std::uint16_t>(co::kObjRpdoCommBase + bus_.rpdo_number - 1);
  const auto rpdo_map = static_cast<std::uint16_t>(co::kObjRpdoMapBase + bus_.rpdo_number - 1);
  const auto tpdo_comm = static_cast<std::uint16_t>(co::kObjTpdoCommBase + bus_.tpdo_number - 1);
  const auto tpdo_map = static_cast<std::uint16_t>(co::kObjTpdoMapBase + bus_.tpdo_number - 1);
  switch (m.index) {
    case co::kObjHeartbeatProducer:
      if (m.sub != 0) {
        abort = co::kSdoAbortNoSubindex;
        return false;
      }
      if (!need(2)) {
        return false;
      }
      d.heartbeat_ms = static_cast<std::uint16_t>(m.value);
      return true;
    case co::kObjModesOfOperation: {
      if (!need(1)) {
        return false;
      }
      const auto mode = static_cast<std::int8_t>(static_cast<std::uint8_t>(m.value));
      if (!mode_supported(mode)) {
        abort = co::kSdoAbortValueRange;
        return false;
      }
      d.obj.mode = mode;
      return true;
    }
    case co::kObjInterpolationPeriod:
      if (!need(1)) {
        return false;
      }
      if (m.sub == 1) {
        d.interp_value = static_cast<std::uint8_t>(m.value);
      } else if (m.sub == 2) {
        d.interp_exp = static_cast<std::int8_t>(static_cast<std::uint8_t>(m.value));
      } else {
        abort = co::kSdoAbortNoSubindex;
        return false;
      }
      return true;
    default:
      break;
  }
  const bool is_rcomm = m.index == rpdo_comm;
  const bool is_tcomm = m.index == tpdo_comm;
  if (is_rcomm || is_tcomm) {
    std::uint32_t& cob = is_rcomm ? d.rpdo_cob : d.tpdo_cob;
    if (m.sub == 1) {
      if (!need(4)) {
        return false;
      }
      if ((m.value & ~co::kPdoCobIdInvalid & ~kCanSffMask) != 0U) {
        abort = co::kSdoAbortValueRange;
        return false;
      }
      cob = m.value;
      return true;
    }
    if (m.sub == 2) {
      if (!need(1)) {
        return false;
      }
      (is_rcomm ? d.rpdo_type : d.tpdo_type) = static_cast<std::uint8_t>(m.value);
      return true;
    }
    abort = co::kSdoAbortNoSubindex;
    return false;
  }
  const bool is_rmap = m.index == rpdo_map;
  const bool is_tmap = m.index == tpdo_map;
  if (is_rmap || is_tmap) {
    co::PdoMapping& map = is_rmap ? d.rpdo : d.tpdo;
    const std::uint32_t cob = is_rmap ? d.rpdo_cob : d.tpdo_cob;
    if ((cob & co::kPdoCobIdInvalid) == 0U) {
      abort = co::kSdoAbortWrongState;  // CiA 301: the mapping changes only while invalid
      return false;
    }
    if (m.sub == 0) {
      if (!need(1)) {
        return false;
      }
      if (m.value > co::kMaxPdoEntries) {
        abort = co::kSdoAbortMapTooLong;
        return false;
      }
      co::PdoMapping next = map;
      next.count = m.value;
      if (next.count > 0 && co::validate_mapping(next) != nullptr) {
        abort = co::kSdoAbortMapTooLong;
        return false;
      }
      map = next;
      return true;
    }
    if (m.sub > co::kMaxPdoEntries) {
      abort = co::kSdoAbortNoSubindex;
      return false;
    }
    if (!need(4)) {
      return false;
    }
    if (map.count != 0) {
      abort = co::kSdoAbortWrongState;
      return false;
    }
    const co::PdoEntry e = co::mapping_entry(m.value);
    co::PdoMapping one;
    (void)one.add(e.index, e.sub, e.bits);
    if (co::validate_mapping(one) != nullptr) {
      abort = co::kSdoAbortCannotMap;
      return false;
    }
    map.entries[m.sub - 1U] = e;
    return true;
  }
  abort = co::kSdoAbortNoObject;
  return false;
}

bool Cia402DriveSim::sdo_read(const Drive& d, const co::SdoMessage& m, std::uint32_t& value,
                              std::uint8_t& size, std::uint32_t& abort) const noexcept {
  if (m.sub != 0 && m.index != co::kObjInterpolationPeriod) {
    abort = co::kSdoAbortNoSubindex;
    return false;
  }
  switch (m.index) {
    case co::kObjHeartbeatProducer:
      value = d.heartbeat_ms;
      size = 2;
      return true;
    case co::kObjStatusword:
      value = d.obj.statusword;
      size = 2;
      return true;
    case co::kObjModesOfOperation:
    case co::kObjModesDisplay:
      value = static_cast<std::uint8_t>(d.obj.mode);
      size = 1;
      return true;
    case co::kObjPositionActual:
      value = static_cast<std::uint32_t>(d.obj.position_actual);
      size = 4;
      return true;
    case co::kObjInterpolationPeriod:
      if (m.sub == 1 || m.sub == 2) {
        value = m.sub == 1 ? d.interp_value : static_cast<std::uint8_t>(d.interp_exp);
        size = 1;
        return true;
      }
      abort = co::kSdoAbortNoSubindex;
      return false;
    default:
      abort = co::kSdoAbortNoObject;
      return false;
  }
}

void Cia402DriveSim::on_sdo(Drive& d, const co::SdoMessage& m) noexcept {
  co::SdoMessage r;
  r.index = m.index;
  r.sub = m.sub;
  std::uint32_t abort = 0;
  bool ok = false;
  if (d.nmt == co::NmtState::kStopped) {
    abort = co::kSdoAbortWrongState;
  } else if (m.kind == co::SdoKind::kDownloadRequest) {
    ok = sdo_write(d, m, abort);
    r.kind = co::SdoKind::kDownloadResponse;
  } else if (m.kind == co::SdoKind::kUploadRequest) {
    ok = sdo_read(d, m, r.value, r.size, abort);
    r.kind = co::SdoKind::kUploadResponse;
  } else if (m.kind == co::SdoKind::kAbort) {
    return;
  } else {
    abort = co::kSdoAbortUnknownCommand;
  }
  if (!ok) {
    r.kind = co::SdoKind::kAbort;
    r.abort_code = abort;
  }
  CanFrame f;
  if (co::encode_sdo(d.id, r, true, f)) {
    send(f);
  }
}

void Cia402DriveSim::on_sync(std::int64_t now_ns) noexcept {
  ++syncs_;
  const double dt_s =
      last_sync_ns_ < 0 ? 0.0
                        : std::clamp(static_cast<double>(now_ns - last_sync_ns_) * 1e-9, 0.0, 0.1);
  last_sync_ns_ = now_ns;
  const JointArray q_now = plant_.q_rad();
  JointArray target{};
  for (std::size_t j = 0; j < kJointCount; ++j) {
    Drive& d = drives_[j];
    const bool live = !d.silent && d.nmt == co::NmtState::kOperational;
    if (live) {
      const co::State402 before = d.state;
      d.state = co::apply_controlword(d.state, d.pending_cw, d.applied_cw);
      if (before == co::State402::kFault && d.state != co::State402::kFault) {
        ++fault_resets_;
      }
    }
    if (live) {
      d.applied_cw = d.pending_cw;
    }
    const bool follows =
        live && d.state == co::State402::kOperationEnabled && d.obj.mode == co::kModeCsp;
    // A drive that does not follow its target holds its joint where it is.
    d.target_rad = follows ? co::counts_to_rad(d.cfg, d.obj.target_position) : q_now[j];
    target[j] = d.target_rad;
  }
  plant_.set_target(target);
  if (dt_s > 0.0) {
    plant_.step(dt_s);
  }
  const RobotFeedback meas = plant_.measured(now_ns);
  for (std::size_t j = 0; j < kJointCount; ++j) {
    Drive& d = drives_[j];
    std::int32_t c = d.obj.position_actual;
    (void)co::rad_to_counts(d.cfg, meas.q_rad[j], c);
    d.obj.position_actual = c;
    d.obj.velocity_actual = co::radps_to_counts(d.cfg, meas.qd_radps[j]);
    d.obj.torque_actual = co::nm_to_permille(d.cfg, meas.tau_nm[j]);
    d.obj.mode_display = d.obj.mode;
    const bool enabled = d.state == co::State402::kOperationEnabled;
    d.obj.statusword = co::encode_statusword(
        d.state, static_cast<std::uint16_t>(co::kSwRemote | (enabled ? co::kSwVoltageEnabled : 0U) |
                                            (enabled ? co::kSwTargetFollowed : 0U)));
    if (d.silent || d.nmt != co::NmtState::kOperational ||
        (d.tpdo_cob & co::kPdoCobIdInvalid) != 0U || d.tpdo.count == 0) {
      continue;
    }
    CanFrame f;
    if (co::pack_pdo(d.tpdo_cob, d.tpdo, d.obj, f)) {
      send(f);
    }
  }
}

void Cia402DriveSim::service(std::int64_t now_ns) noexcept {
  if (bus_off_pending_) {
    send(co::make_error_frame(kCanErrBusOff));
    bus_off_pending_ = false;
  }
  for (Drive& d : drives_) {
    if (d.send_bootup && !d.silent) {
      send(co::encode_heartbeat(d.id, co::NmtState::kBootUp));
      d.send_bootup = false;
      d.last_hb_ns = now_ns;
    }
    if (d.fault_pending) {
      d.fault_pending = false;
      d.state = co::State402::kFault;
      if (!d.silent) {
        co::Emcy e;
        e.error_code = d.fault_code;
        e.error_register = 0x01;  // generic error
        send(co::encode_emcy(d.id, e));
      }
    }
  }
  CanFrame f;
  for (int i = 0; i < 4096; ++i) {
    if (transport_.receive(f) != CanIoStatus::kOk) {
      break;
    }
    if (co::is_error_frame(f)) {
      continue;
    }
    co::NmtCommand cmd{};
    std::uint8_t node = 0;
    if (co::decode_nmt(f, cmd, node)) {
      on_nmt(cmd, node, now_ns);
      continue;
    }
    if (co::is_sync(f, bus_.sync_cob_id)) {
      on_sync(now_ns);
      continue;
    }
    co::SdoMessage m;
    if (co::decode_sdo(f, false, node, m)) {
      Drive* d = by_id(node);
      if (d != nullptr && !d->silent) {
        on_sdo(*d, m);
      }
      continue;
    }
    for (Drive& d : drives_) {
      if (d.silent || d.nmt != co::NmtState::kOperational ||
          (d.rpdo_cob & co::kPdoCobIdInvalid) != 0U || f.id != (d.rpdo_cob & kCanSffMask)) {
        continue;
      }
      co::Cia402Objects next = d.obj;
      if (co::unpack_pdo(f, d.rpdo, next)) {
        d.pending_cw = next.controlword;  // applied on the next SYNC
        d.obj.target_position = next.target_position;
        d.obj.controlword = next.controlword;
        if (d.rpdo.maps(co::kObjModesOfOperation) && mode_supported(next.mode)) {
          d.obj.mode = next.mode;
        }
      }
      break;
    }
  }
  for (Drive& d : drives_) {
    if (!d.silent && d.heartbeat_ms > 0 &&
        now_ns - d.last_hb_ns >= static_cast<std::int64_t>(d.heartbeat_ms) * 1'000'000) {
      send_heartbeat(d, now_ns);
    }
  }
}

}  // namespace cr10::hal
