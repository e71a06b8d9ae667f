#pragma once
// CanTransport: a non-blocking classic-CAN frame channel (SocketCAN, a socketpair, a fake bus).
//
// CanFrame has the memory layout of Linux `struct can_frame` (<linux/can.h>: 32-bit id with the
// EFF/RTR/ERR flag bits, length, three padding bytes, 8 data bytes); the Linux backends assert
// that at compile time and put it on the wire unchanged. This header includes no OS header.
#include <array>
#include <cstdint>

namespace cr10::hal {

//! Identifier flag bits of CanFrame::id (values of <linux/can.h>).
inline constexpr std::uint32_t kCanEffFlag = 0x80000000U;  //!< 29-bit extended identifier
inline constexpr std::uint32_t kCanRtrFlag = 0x40000000U;  //!< remote transmission request
inline constexpr std::uint32_t kCanErrFlag = 0x20000000U;  //!< error frame (from the driver)
inline constexpr std::uint32_t kCanSffMask = 0x000007FFU;  //!< standard 11-bit identifier
inline constexpr std::uint32_t kCanErrMask = 0x1FFFFFFFU;  //!< error class bits of an error frame

//! Error classes carried in the identifier of an error frame (values of <linux/can/error.h>).
enum CanErrorClass : std::uint32_t {
  kCanErrTxTimeout = 0x001U,  //!< transmission timeout
  kCanErrLostArb = 0x002U,    //!< lost arbitration
  kCanErrCrtl = 0x004U,       //!< controller problem (error warning / passive, overflow)
  kCanErrProt = 0x008U,       //!< protocol violation
  kCanErrTrx = 0x010U,        //!< transceiver status
  kCanErrAck = 0x020U,        //!< no acknowledge on transmission
  kCanErrBusOff = 0x040U,     //!< bus off: the controller stopped transmitting
  kCanErrBusError = 0x080U,   //!< bus error
  kCanErrRestarted = 0x100U,  //!< the controller restarted after bus off
};

//! One classic CAN frame (layout of Linux `struct can_frame`).
struct CanFrame {
  std::uint32_t id = 0;  //!< identifier plus kCan*Flag bits
  std::uint8_t len = 0;  //!< data length [bytes], 0..8
  std::uint8_t pad = 0;
  std::uint8_t res0 = 0;
  std::uint8_t res1 = 0;
  std::array<std::uint8_t, 8> data{};  //!< payload; bytes past len are zero
};
static_assert(sizeof(CanFrame) == 16, "CanFrame must match struct can_frame");

//! Outcome of one send or receive.
enum class CanIoStatus : std::uint8_t {
  kOk = 0,      //!< one frame was sent / received
  kWouldBlock,  //!< nothing to receive, or the transmit queue is full (ENOBUFS/EAGAIN): retry
  kError,       //!< the channel failed (interface down, peer closed); see the transport's counters
};

//! Counters of a transport since construction.
struct CanTransportStats {
  std::uint64_t tx_frames = 0;     //!< frames sent
  std::uint64_t rx_frames = 0;     //!< data frames received
  std::uint64_t error_frames = 0;  //!< error frames received
  std::uint64_t tx_full = 0;       //!< sends refused because the queue was full
  std::uint64_t io_errors = 0;     //!< send/receive calls that failed
};

//! Contract of every CAN channel. Non-blocking: no call waits.
//!
//! Threads: one thread sends and receives (the link's I/O thread, or the test's only thread).
//! Real-time safety: send() and receive() are noexcept, allocate nothing, and make at most one
//! non-blocking system call.
class CanTransport {
 public:
  virtual ~CanTransport() = default;

  //! Queues one frame. kOk; kWouldBlock when the queue is full (frame dropped, counted);
  //! kError when the channel is gone.
  [[nodiscard]] virtual CanIoStatus send(const CanFrame& frame) noexcept = 0;

  //! Takes the next received frame into `out`. Error frames are delivered too, with kCanErrFlag
  //! set in out.id and the CanErrorClass bits below it. kOk; kWouldBlock when nothing is
  //! pending; kError when the channel is gone.
  [[nodiscard]] virtual CanIoStatus receive(CanFrame& out) noexcept = 0;

  //! A file descriptor that polls readable (POLLIN) when receive() has a frame; -1 if none.
  [[nodiscard]] virtual int poll_fd() const noexcept = 0;

  //! Counters. Same thread as send()/receive().
  [[nodiscard]] virtual CanTransportStats stats() const noexcept = 0;

  //! A short description ("can0", "socketpair").
  [[nodiscard]] virtual const char* name() const noexcept = 0;
};

}  // namespace cr10::hal
