// The telemetry path allocates nothing after open(): the producer's offer() (called by the
// logger thread's observer in a run) and the sender thread's JSON formatting and sendto, counted
// on every thread of the process (ProcessAllocationScope, whose positive controls are in
// test_noalloc_links.cpp). The tick itself does not touch telemetry: test_noalloc covers it.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <thread>

#include "alloc_counter.hpp"
#include "app/telemetry.hpp"
#include "config/teleop_config.hpp"

namespace {

constexpr std::uint16_t kPort = 39650;  // the receiver below, loopback

//! A bound UDP socket on loopback that takes the datagrams (the kernel queues and drops them).
struct Receiver {
  int fd = -1;
  Receiver() {
    fd = ::socket(AF_INET, SOCK_DGRAM, 0);
    REQUIRE(fd >= 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(kPort);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    REQUIRE(::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) == 0);
  }
  ~Receiver() { ::close(fd); }
  //! Takes datagrams until `target` have arrived in all; false after 10 s (a hang, not a speed
  //! limit: the sender gets all the time it needs). No allocation.
  bool receive_until(std::uint64_t target) {
    const auto guard = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    char buf[4096];
    while (received < target) {
      if (::recv(fd, buf, sizeof buf, MSG_DONTWAIT) > 0) {
        ++received;
      } else if (std::chrono::steady_clock::now() > guard) {
        return false;
      } else {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    return true;
  }
  std::uint64_t received = 0;
};

}  // namespace

TEST_CASE("telemetry: offer() and the sender thread allocate nothing after open over 1e5 records",
          "[telemetry][alloc]") {
  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  Receiver rx;
  cr10::app::TelemetryOptions opt;
  std::string error;
  REQUIRE(cr10::app::parse_telemetry_spec("udp:127.0.0.1:" + std::to_string(kPort), false,
                                          opt.target,
                                          error) == cr10::app::TelemetrySpecStatus::kOk);
  cr10::app::TelemetrySender sender(config.model, opt);
  REQUIRE(sender.open(error));

  cr10::firmware::TickRecord r{};
  for (std::size_t i = 0; i < r.q_rad.size(); ++i) {
    r.q_rad[i] = config.start_q_rad[static_cast<int>(i)];
    r.q_cmd_rad[i] = r.q_rad[i];
  }
  auto next = [&r](std::uint64_t k) {
    r.tick = k;
    r.t_ns = static_cast<std::int64_t>(k) * 8'000'000;
    r.q_rad[0] += 1e-4;  // the arm moves: finite, changing values in every field the JSON derives
    r.q_cmd_rad[0] = r.q_rad[0];
    r.joy_vx = static_cast<float>(std::sin(1e-3 * static_cast<double>(k)));
  };
  std::uint64_t k = 0;
  for (; k < 40; ++k) {  // warm-up outside the count
    next(k);
    sender.offer(r);
  }
  REQUIRE(rx.receive_until(k));

  std::uint64_t allocations = 0;
  bool all_arrived = true;
  {
    cr10::test::ProcessAllocationScope scope;
    // Bursts far below the ring's capacity and the receiver's socket buffer (about 90 of these
    // datagrams), each received before the next is offered: nothing overflows however slow the
    // sender (a sanitizer build), so every record goes the whole way.
    for (int burst = 0; burst < 2500 && all_arrived; ++burst) {
      for (int i = 0; i < 40; ++i, ++k) {
        next(k);
        sender.offer(r);
      }
      all_arrived = rx.receive_until(k);
    }
    allocations = scope.allocations();
  }
  REQUIRE(all_arrived);
  sender.stop();
  const cr10::app::TelemetryStats st = sender.stats();
  INFO("offered " << st.offered << ", sent " << st.sent << ", ring drops " << st.ring_drops
                  << ", send errors " << st.send_errors);
  CHECK(st.offered == k);
  CHECK(st.sent == k);  // every record formatted and sent: the whole path ran
  CHECK(st.ring_drops == 0U);
  CHECK(allocations == 0U);
}
