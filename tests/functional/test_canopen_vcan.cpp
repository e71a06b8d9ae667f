// SocketCAN integration: CanopenLink (threaded, its own PF_CAN socket with receive filters) and
// the simulated drives on a second socket of a vcan interface. The [vcan] case needs kernel CAN
// and an interface (default vcan0, or $CR10_VCAN_IFACE):
//   sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && sudo ip link set up vcan0
// Where that is missing it reports SKIPPED; its own CTest entry (test_canopen_vcan:vcan) then
// shows as skipped.
#include <catch2/catch.hpp>

#include <time.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>

#include "config/teleop_config.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/cia402_drive_sim.hpp"
#include "hal_linux/canopen_link.hpp"
#include "hal_linux/socketcan_transport.hpp"

namespace {

namespace co = cr10::hal::canopen;

std::int64_t mono_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string vcan_name() {
  const char* env = std::getenv("CR10_VCAN_IFACE");
  return env != nullptr && *env != '\0' ? std::string(env) : std::string("vcan0");
}

}  // namespace

TEST_CASE("opening a CAN interface that does not exist fails with a typed error",
          "[canopen][socketcan]") {
  cr10::hal::SocketCanTransport t;
  std::string error;
  const cr10::hal::CanOpenError e = t.open("cr10nope0", {}, error);
  // Without kernel CAN: no CAN support (EAFNOSUPPORT); with it: no such interface (ENODEV).
  CHECK(
      (e == cr10::hal::CanOpenError::kNoCanSupport || e == cr10::hal::CanOpenError::kNoInterface));
  CHECK_FALSE(error.empty());
  CHECK(t.poll_fd() < 0);
  cr10::hal::CanFrame f;
  CHECK(t.send(f) == cr10::hal::CanIoStatus::kError);
  co::CanopenConfig cfg;
  cfg.interface = "cr10nope0";
  cr10::hal::CanopenLink link(cfg);
  std::string init_error;
  CHECK_FALSE(link.init(init_error));
  CHECK(init_error == error);
}

TEST_CASE("vcan: CanopenLink brings six simulated drives up and streams over SocketCAN",
          "[.][vcan]") {
  const std::string iface = vcan_name();
  auto drives_end = std::make_unique<cr10::hal::SocketCanTransport>();
  std::string error;
  const cr10::hal::CanOpenError e = drives_end->open(iface, {}, error);
  if (e == cr10::hal::CanOpenError::kNoCanSupport) {
    WARN("SKIPPED: no kernel CAN support here (" << error << ")");
    SUCCEED();
    return;
  }
  if (e == cr10::hal::CanOpenError::kNoInterface) {
    WARN("SKIPPED: CAN interface " << iface << " missing (" << error
                                   << "); create it with: ip link add dev " << iface
                                   << " type vcan && ip link set up " << iface);
    SUCCEED();
    return;
  }
  REQUIRE(e == cr10::hal::CanOpenError::kNone);

  const cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  co::CanopenConfig bus;
  bus.interface = iface;
  cr10::hal::JointArray q0{};
  for (std::size_t j = 0; j < 6; ++j) {
    q0[j] = config.start_q_rad[static_cast<int>(j)];
  }
  cr10::hal::Cia402DriveSim drives(config.model, cr10::hal::Cr10PlantParams{}, bus, *drives_end,
                                   q0);
  std::atomic<bool> run{true};
  std::thread bus_thread([&] {
    while (run.load()) {
      drives.service(mono_ns());
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  cr10::hal::CanopenLink link(bus);
  REQUIRE(link.init(error));
  const bool ok = cr10::hal::activate_and_wait(link, error);
  INFO(error);
  CHECK(ok);
  if (ok) {
    cr10::hal::ServoCommand cmd;
    cmd.q_rad = q0;
    cr10::hal::RobotFeedback fb;
    cr10::hal::DeviceStatus last = cr10::hal::DeviceStatus::kNoData;
    for (int k = 0; k < 60; ++k) {
      const std::int64_t now = mono_ns();
      cmd.q_rad[5] = q0[5] + 0.05 * std::min(1.0, k / 40.0);
      cmd.tick_time_ns = now;
      cmd.sequence = static_cast<std::uint64_t>(k + 1);
      CHECK(link.write(cmd) == cr10::hal::DeviceStatus::kOk);
      last = link.read(now, fb);
      std::this_thread::sleep_for(std::chrono::milliseconds(8));
    }
    CHECK(last == cr10::hal::DeviceStatus::kOk);
    CHECK(std::abs(fb.q_rad[5] - (q0[5] + 0.05)) < 0.01);
    CHECK(link.stats().error_frames == 0U);
    link.deactivate();
  }
  link.shutdown();
  run.store(false);
  bus_thread.join();
}
