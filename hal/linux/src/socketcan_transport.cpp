#include "hal_linux/socketcan_transport.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstddef>
#include <cstring>

namespace cr10::hal {

// CanFrame is put on the wire as struct can_frame: same size, same offsets, same flag values.
static_assert(sizeof(CanFrame) == sizeof(struct can_frame));
static_assert(offsetof(CanFrame, id) == offsetof(struct can_frame, can_id));
static_assert(offsetof(CanFrame, len) == offsetof(struct can_frame, can_dlc));
static_assert(offsetof(CanFrame, data) == offsetof(struct can_frame, data));
static_assert(kCanEffFlag == CAN_EFF_FLAG && kCanRtrFlag == CAN_RTR_FLAG &&
              kCanErrFlag == CAN_ERR_FLAG && kCanSffMask == CAN_SFF_MASK &&
              kCanErrMask == CAN_ERR_MASK);
static_assert(kCanErrTxTimeout == CAN_ERR_TX_TIMEOUT && kCanErrLostArb == CAN_ERR_LOSTARB &&
              kCanErrCrtl == CAN_ERR_CRTL && kCanErrProt == CAN_ERR_PROT &&
              kCanErrTrx == CAN_ERR_TRX && kCanErrAck == CAN_ERR_ACK &&
              kCanErrBusOff == CAN_ERR_BUSOFF && kCanErrBusError == CAN_ERR_BUSERROR &&
              kCanErrRestarted == CAN_ERR_RESTARTED);

namespace {

// EAGAIN and EWOULDBLOCK are the same value on Linux.
static_assert(EAGAIN == EWOULDBLOCK);

bool transient(int e) noexcept {
  return e == EAGAIN || e == EINTR || e == ENOBUFS;
}

CanIoStatus send_frame(int fd, const CanFrame& frame, CanTransportStats& stats) noexcept {
  if (fd < 0) {
    ++stats.io_errors;
    return CanIoStatus::kError;
  }
  const ssize_t n = ::send(fd, &frame, sizeof(frame), MSG_DONTWAIT | MSG_NOSIGNAL);
  if (n == static_cast<ssize_t>(sizeof(frame))) {
    ++stats.tx_frames;
    return CanIoStatus::kOk;
  }
  if (n < 0 && transient(errno)) {
    ++stats.tx_full;
    return CanIoStatus::kWouldBlock;
  }
  ++stats.io_errors;
  return CanIoStatus::kError;
}

CanIoStatus receive_frame(int fd, CanFrame& out, CanTransportStats& stats) noexcept {
  if (fd < 0) {
    ++stats.io_errors;
    return CanIoStatus::kError;
  }
  CanFrame f;
  const ssize_t n = ::recv(fd, &f, sizeof(f), MSG_DONTWAIT);
  if (n < 0) {
    if (errno == EAGAIN || errno == EINTR) {
      return CanIoStatus::kWouldBlock;
    }
    ++stats.io_errors;
    return CanIoStatus::kError;
  }
  if (n == 0) {  // socketpair peer closed
    ++stats.io_errors;
    return CanIoStatus::kError;
  }
  if (n != static_cast<ssize_t>(sizeof(f)) || f.len > 8) {
    ++stats.io_errors;  // CAN FD or a foreign record: not ours
    return CanIoStatus::kWouldBlock;
  }
  if ((f.id & kCanErrFlag) != 0U) {
    ++stats.error_frames;
  } else {
    ++stats.rx_frames;
  }
  out = f;
  return CanIoStatus::kOk;
}

}  // namespace

SocketCanTransport::~SocketCanTransport() {
  close();
}

void SocketCanTransport::close() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

CanOpenError SocketCanTransport::open(const std::string& interface,
                                      const std::vector<CanFilter>& filters, std::string& error) {
  close();
  name_ = interface;
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int e = errno;
    error = "socket(PF_CAN, SOCK_RAW, CAN_RAW): " + std::string(std::strerror(e));
    if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT) {
      error += " (this kernel has no SocketCAN support: load can and can_raw)";
      return CanOpenError::kNoCanSupport;
    }
    return CanOpenError::kOther;
  }
  const unsigned index = ::if_nametoindex(interface.c_str());
  if (index == 0) {
    const int e = errno;
    ::close(fd);
    error = "CAN interface '" + interface + "': " + std::strerror(e);
    return e == ENODEV ? CanOpenError::kNoInterface : CanOpenError::kOther;
  }
  const can_err_mask_t err_mask = CAN_ERR_MASK;
  if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0) {
    error = "setsockopt(CAN_RAW_ERR_FILTER): " + std::string(std::strerror(errno));
    ::close(fd);
    return CanOpenError::kOther;
  }
  if (!filters.empty()) {
    std::vector<can_filter> f(filters.size());
    for (std::size_t i = 0; i < filters.size(); ++i) {
      f[i].can_id = filters[i].id;
      f[i].can_mask = filters[i].mask;
    }
    if (::setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, f.data(),
                     static_cast<socklen_t>(f.size() * sizeof(can_filter))) != 0) {
      error = "setsockopt(CAN_RAW_FILTER): " + std::string(std::strerror(errno));
      ::close(fd);
      return CanOpenError::kOther;
    }
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    error = "bind to '" + interface + "': " + std::strerror(errno);
    ::close(fd);
    return CanOpenError::kOther;
  }
  fd_ = fd;
  return CanOpenError::kNone;
}

CanIoStatus SocketCanTransport::send(const CanFrame& frame) noexcept {
  return send_frame(fd_, frame, stats_);
}

CanIoStatus SocketCanTransport::receive(CanFrame& out) noexcept {
  return receive_frame(fd_, out, stats_);
}

SocketpairTransport::SocketpairTransport(int fd, std::string label) noexcept
    : fd_(fd), label_(std::move(label)) {}

SocketpairTransport::~SocketpairTransport() {
  close();
}

void SocketpairTransport::close() noexcept {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

CanIoStatus SocketpairTransport::send(const CanFrame& frame) noexcept {
  return send_frame(fd_, frame, stats_);
}

CanIoStatus SocketpairTransport::receive(CanFrame& out) noexcept {
  return receive_frame(fd_, out, stats_);
}

std::pair<std::unique_ptr<SocketpairTransport>, std::unique_ptr<SocketpairTransport>>
make_socketpair_transports(std::string& error) {
  int sv[2] = {-1, -1};
  if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK | SOCK_CLOEXEC, 0, sv) != 0) {
    error = "socketpair(AF_UNIX, SOCK_SEQPACKET): " + std::string(std::strerror(errno));
    return {};
  }
  // Room for a few hundred frames each way, like a CAN controller's queue plus socket buffer.
  const int bytes = 64 * 1024;
  (void)::setsockopt(sv[0], SOL_SOCKET, SO_SNDBUF, &bytes, sizeof(bytes));
  (void)::setsockopt(sv[1], SOL_SOCKET, SO_SNDBUF, &bytes, sizeof(bytes));
  return {std::make_unique<SocketpairTransport>(sv[0], "socketpair:master"),
          std::make_unique<SocketpairTransport>(sv[1], "socketpair:drives")};
}

}  // namespace cr10::hal
