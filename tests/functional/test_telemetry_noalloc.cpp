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
  for (; k < 200; ++k) {  // warm-up outside the count
    next(k);
    sender.offer(r);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(50));

  std::uint64_t allocations = 0;
  {
    cr10::test::ProcessAllocationScope scope;
    // Bursts below the ring's capacity, with room for the sender to drain them: most records
    // are sent (a slow machine drops some, counted; the count relation is checked below).
    for (int burst = 0; burst < 400; ++burst) {
      for (int i = 0; i < 250; ++i, ++k) {
        next(k);
        sender.offer(r);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    allocations = scope.allocations();
  }
  sender.stop();
  const cr10::app::TelemetryStats st = sender.stats();
  INFO("offered " << st.offered << ", sent " << st.sent << ", ring drops " << st.ring_drops
                  << ", send errors " << st.send_errors);
  CHECK(st.offered == k);
  CHECK(st.sent + st.ring_drops + st.send_errors == st.offered);
  CHECK(st.sent >= 50000U);  // the sending path itself ran, not only the drops
  CHECK(allocations == 0U);
}
