#pragma once
// CanTransport backends on Linux sockets: SocketCanTransport (PF_CAN raw socket on a SocketCAN
// interface) and SocketpairTransport (AF_UNIX SOCK_SEQPACKET pair carrying struct can_frame
// records, for tests on machines without kernel CAN).
//
// Both are non-blocking; send()/receive() make one system call each, never allocate or throw.
// open()/make_socketpair_transports() run at configuration time (they allocate messages).
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "hal/can_transport.hpp"

namespace cr10::hal {

//! Why a SocketCAN interface could not be opened.
enum class CanOpenError : std::uint8_t {
  kNone = 0,
  kNoCanSupport,  //!< socket(PF_CAN) failed with EAFNOSUPPORT / EPROTONOSUPPORT: no kernel CAN
  kNoInterface,   //!< the interface does not exist (ENODEV)
  kOther,         //!< bind, setsockopt or another call failed (see the message)
};

//! One receive filter (CAN_RAW_FILTER): a frame passes when (id & mask) == (filter id & mask).
struct CanFilter {
  std::uint32_t id = 0;
  std::uint32_t mask = 0;
};

//! A raw CAN socket bound to one interface, non-blocking, with error frames enabled
//! (CAN_RAW_ERR_FILTER: all error classes) and optional receive filters.
class SocketCanTransport final : public CanTransport {
 public:
  SocketCanTransport() = default;
  ~SocketCanTransport() override;
  SocketCanTransport(const SocketCanTransport&) = delete;
  SocketCanTransport& operator=(const SocketCanTransport&) = delete;

  //! Opens `interface` ("can0", "vcan0"). `filters` empty: receive everything. Returns kNone, or
  //! the error kind with a message in `error`. Configuration time.
  CanOpenError open(const std::string& interface, const std::vector<CanFilter>& filters,
                    std::string& error);
  //! Closes the socket. Idempotent.
  void close() noexcept;

  [[nodiscard]] CanIoStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] CanIoStatus receive(CanFrame& out) noexcept override;
  [[nodiscard]] int poll_fd() const noexcept override { return fd_; }
  [[nodiscard]] CanTransportStats stats() const noexcept override { return stats_; }
  [[nodiscard]] const char* name() const noexcept override { return name_.c_str(); }

 private:
  int fd_ = -1;
  std::string name_ = "can";
  CanTransportStats stats_{};
};

//! One end of a socketpair(AF_UNIX, SOCK_SEQPACKET) carrying one struct can_frame per message.
//! Frames with kCanErrFlag travel like any other, so a peer can inject error frames.
class SocketpairTransport final : public CanTransport {
 public:
  //! Takes ownership of `fd` (non-blocking SOCK_SEQPACKET). `label` names it.
  SocketpairTransport(int fd, std::string label) noexcept;
  ~SocketpairTransport() override;
  SocketpairTransport(const SocketpairTransport&) = delete;
  SocketpairTransport& operator=(const SocketpairTransport&) = delete;

  [[nodiscard]] CanIoStatus send(const CanFrame& frame) noexcept override;
  [[nodiscard]] CanIoStatus receive(CanFrame& out) noexcept override;
  [[nodiscard]] int poll_fd() const noexcept override { return fd_; }
  [[nodiscard]] CanTransportStats stats() const noexcept override { return stats_; }
  [[nodiscard]] const char* name() const noexcept override { return label_.c_str(); }

  //! Closes this end (the peer then sees kError). Idempotent.
  void close() noexcept;

 private:
  int fd_ = -1;
  std::string label_;
  CanTransportStats stats_{};
};

//! Two connected ends ("master" side first, "drives" side second). Null pointers and a message
//! in `error` if socketpair() fails.
std::pair<std::unique_ptr<SocketpairTransport>, std::unique_ptr<SocketpairTransport>>
make_socketpair_transports(std::string& error);

}  // namespace cr10::hal
