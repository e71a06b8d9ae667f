#pragma once
// Live telemetry: each tick's record as one flat JSON object per UDP datagram, in the shape
// PlotJuggler's UDP server reads with its JSON parser ("timestamp" first, in seconds; then the
// record's fields with units in their names; see docs/log-format.md for their meaning).
//
// Not real-time code. The producer is the CSV logger's record observer (the logger thread in
// real-time runs, the run loop between ticks in lockstep); offer() only copies the record into a
// bounded SPSC ring and never blocks. The sender thread drains that ring, computes the TCP
// position, formats into a preallocated buffer and sends; it allocates nothing after open().
// A full ring drops the record (counted), so the tick and the log never wait for the network.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "control/cr10_model.hpp"
#include "firmware/tick_record.hpp"
#include "platform/spsc_ring.hpp"

namespace cr10::app {

//! Where the telemetry goes: an IPv4 UDP destination.
struct TelemetryTarget {
  std::string host;        //!< as given ("127.0.0.1", "localhost", "192.0.2.1")
  std::uint16_t port = 0;  //!< UDP port; 0: telemetry off
  std::uint32_t ipv4 = 0;  //!< host resolved (IPv4), host byte order
  bool loopback = false;   //!< the address is in 127.0.0.0/8
};

//! How parse_telemetry_spec ended.
enum class TelemetrySpecStatus {
  kOk,
  kBadSpec,        //!< not `udp:PORT` / `udp:HOST:PORT`, bad port, unknown host
  kRemoteRefused,  //!< a non-loopback host without allow_remote
};

//! Parses `udp:PORT` (host 127.0.0.1) or `udp:HOST:PORT`. A host outside 127.0.0.0/8 is
//! refused unless allow_remote: the datagrams are plain, unauthenticated text about the arm.
//! Resolves HOST (may block on DNS: call at start-up). On failure `error` says why.
[[nodiscard]] TelemetrySpecStatus parse_telemetry_spec(const std::string& spec, bool allow_remote,
                                                       TelemetryTarget& out, std::string& error);

struct TelemetryOptions {
  TelemetryTarget target;  //!< port 0: off
  double rate_hz = 0.0;    //!< datagrams per second of record time; 0: every record
  [[nodiscard]] bool enabled() const noexcept { return target.port != 0; }
};

//! What happened to the records offered. offered = sent + ring_drops + send_errors exactly
//! (after stop()); a sent datagram may still be lost by the network or the receiver.
struct TelemetryStats {
  bool enabled = false;
  std::string target;             //!< "udp:HOST:PORT"
  std::uint64_t offered = 0;      //!< records selected by the rate (all records at rate 0)
  std::uint64_t sent = 0;         //!< datagrams the kernel accepted
  std::uint64_t ring_drops = 0;   //!< the sender's ring was full (it fell behind)
  std::uint64_t send_errors = 0;  //!< sendto failed (no route, buffer full, ...) or too long
};

//! Records the sender's ring holds: 8 s at the 8 ms tick, plenty for the logger's 20 ms bursts.
inline constexpr std::size_t kTelemetryRingCapacity = 1024;
//! Largest datagram [bytes]. PlotJuggler's UDP server has read into a 2048-byte buffer: every
//! object fits, whatever the values (tests/functional/test_telemetry.cpp checks the worst case).
inline constexpr std::size_t kTelemetryDatagramBytes = 2048;

//! Values derived from a record by the sender (forward kinematics, differences).
struct TelemetryDerived {
  double tcp_x_m = 0.0, tcp_y_m = 0.0, tcp_z_m = 0.0;  //!< from the measured joints
  double tcp_cmd_x_m = 0.0, tcp_cmd_y_m = 0.0;         //!< from the commanded joints
  double tcp_speed_mps = 0.0;  //!< measured TCP speed in the plane since the previous datagram
};

//! Formats one record as a flat JSON object (no newline) into buf[0, capacity). Non-finite
//! numbers are written as null. Returns the length, or 0 if it did not fit. No allocation.
[[nodiscard]] std::size_t format_telemetry_json(const firmware::TickRecord& r,
                                                const TelemetryDerived& d, char* buf,
                                                std::size_t capacity) noexcept;

//! The sender: a bounded ring fed by one producer thread and a thread that sends.
class TelemetrySender {
 public:
  TelemetrySender(const control::Cr10Model& model, const TelemetryOptions& options);
  ~TelemetrySender();
  TelemetrySender(const TelemetrySender&) = delete;
  TelemetrySender& operator=(const TelemetrySender&) = delete;

  //! Opens the UDP socket and starts the sender thread. False + message on error.
  [[nodiscard]] bool open(std::string& error);
  //! Offers one record (decimated to rate_hz by its time). One producer thread only; wait-free,
  //! no allocation, no syscall.
  void offer(const firmware::TickRecord& r) noexcept;
  //! Sends what is queued, stops the thread and closes the socket. Call after the last offer().
  void stop();
  //! The counts; exact after stop().
  [[nodiscard]] TelemetryStats stats() const;

 private:
  using Ring = platform::SpscRing<firmware::TickRecord, kTelemetryRingCapacity>;

  void run() noexcept;
  void send_one(const firmware::TickRecord& r) noexcept;

  const control::Cr10Model& model_;
  TelemetryOptions options_;
  std::unique_ptr<Ring> ring_;  // about 0.5 MB: off the stack
  int fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  // Producer side.
  std::int64_t interval_ns_ = 0;
  std::int64_t next_ns_ = 0;
  bool first_ = true;
  std::atomic<std::uint64_t> offered_{0};
  std::atomic<std::uint64_t> ring_drops_{0};
  // Sender side.
  std::atomic<std::uint64_t> sent_{0};
  std::atomic<std::uint64_t> send_errors_{0};
  bool have_prev_ = false;
  double prev_t_s_ = 0.0, prev_x_m_ = 0.0, prev_y_m_ = 0.0;
  char buf_[kTelemetryDatagramBytes];
};

}  // namespace cr10::app
