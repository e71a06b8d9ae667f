// End-to-end latency of the record: joystick sample receipt -> command handed to the link.
// With SimRobotLink in lockstep the command leaves at the tick time, so for every tick that sent
// a command: latency = tick time - sample receive time, sent_time = tick time.
#include <catch2/catch.hpp>

#include <algorithm>
#include <climits>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "app/backends.hpp"
#include "app/runner.hpp"
#include "config/teleop_config.hpp"
#include "firmware/control_core.hpp"
#include "firmware/csv_logger.hpp"
#include "hal_host/sim_robot_link.hpp"

namespace {

using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;

constexpr std::int64_t kPeriodNs = 8'000'000;

//! A joystick whose latest sample arrived some time before the tick asked for it, as with a
//! reader thread: age per read is `fixed_age_ns`, or uniform in [0, max_age_ns) when seeded.
class AgedJoystick final : public cr10::hal::Joystick {
 public:
  AgedJoystick(std::int64_t fixed_age_ns, std::int64_t max_age_ns, std::uint64_t seed)
      : fixed_(fixed_age_ns), max_(max_age_ns), rng_(seed) {}
  bool init(std::string& /*error*/) override { return true; }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::JoystickState& out) noexcept override {
    std::int64_t age = fixed_;
    if (max_ > 0) {
      age = std::uniform_int_distribution<std::int64_t>(0, max_ - 1)(rng_);
    }
    out.vx = 0.6F;
    out.vy = 0.2F;
    // Released for the first read (the core's restart interlock), then held until release_at_ns.
    out.buttons = seq_ > 0 && now_ns < release_at_ns ? cr10::hal::kButtonDeadman : 0U;
    out.connected = true;
    out.receive_time_ns = now_ns - age;
    out.sequence = ++seq_;
    last_receive_ns = out.receive_time_ns;
    return cr10::hal::DeviceStatus::kOk;
  }
  void shutdown() noexcept override {}
  const char* name() const noexcept override { return "aged"; }

  std::int64_t last_receive_ns = 0;        //!< receive time handed out by the last read()
  std::int64_t release_at_ns = INT64_MAX;  //!< the deadman is released from then on

 private:
  std::int64_t fixed_;
  std::int64_t max_;
  std::mt19937_64 rng_;
  std::uint64_t seq_ = 0;
};

cr10::hal::JointArray to_array(const cr10::control::Vec6& v) {
  cr10::hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

// Splits one CSV line into its fields.
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, ',')) {
    out.push_back(f);
  }
  return out;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == name) {
      return i;
    }
  }
  FAIL("column " << name << " missing from the CSV header");
  return 0;
}

}  // namespace

TEST_CASE("record latency equals tick time minus the joystick sample's receive time",
          "[core][latency]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  AgedJoystick joy(0, 20'000'000, 99);  // samples up to 20 ms old (timeout is 100 ms)
  cr10::hal::Cr10PlantParams pp;
  cr10::hal::SimRobotLink link(config.model, pp, to_array(config.start_q_rad));
  std::string e;
  REQUIRE(link.init(e));
  REQUIRE(link.activate(e));
  auto ring = std::make_unique<RecordRing>();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);

  const std::int64_t t0 = 5'000'000'000;
  std::int64_t now = t0;
  std::int64_t min_latency = INT64_MAX;
  std::int64_t max_latency = 0;
  int sent = 0;
  TickRecord r;
  for (int k = 0; k < 2000; ++k) {
    core.tick(now);
    REQUIRE(ring->try_pop(r));
    if (r.sent_time_ns >= 0) {
      ++sent;
      CHECK(r.latency_ns == now - joy.last_receive_ns);
      CHECK(r.sent_time_ns == now - t0);
      CHECK(r.sent_time_ns == r.t_ns);
      CHECK(r.input_time_ns == joy.last_receive_ns - t0);
      CHECK(r.latency_ns == r.sent_time_ns - r.input_time_ns);
      min_latency = std::min(min_latency, r.latency_ns);
      max_latency = std::max(max_latency, r.latency_ns);
    } else {
      CHECK(r.latency_ns == -1);
    }
    now += kPeriodNs;
  }
  CHECK(core.state() == CoreState::kActive);
  CHECK(sent >= 1990);
  // The seeded ages really spread over [0, 20 ms).
  CHECK(min_latency < 1'000'000);
  CHECK(max_latency > 19'000'000);
  CHECK(max_latency < 20'000'000);
}

TEST_CASE("nothing sent means no latency: -1 in the record", "[core][latency]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  AgedJoystick joy(3'000'000, 0, 1);
  cr10::hal::Cr10PlantParams pp;
  cr10::hal::SimRobotLink link(config.model, pp, to_array(config.start_q_rad));
  std::string e;
  REQUIRE(link.init(e));
  REQUIRE(link.activate(e));
  auto ring = std::make_unique<RecordRing>();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);
  std::int64_t now = 1'000'000'000;
  TickRecord r;
  for (int k = 0; k < 50; ++k) {
    core.tick(now);
    REQUIRE(ring->try_pop(r));
    CHECK(r.latency_ns == 3'000'000);
    now += kPeriodNs;
  }
  link.inject_disconnect_at(now);
  core.tick(now);
  REQUIRE(ring->try_pop(r));
  CHECK(r.sent_time_ns == -1);
  CHECK(r.latency_ns == -1);
  CHECK(core.state() == CoreState::kFault);
}

TEST_CASE("the CSV columns input_t_s, sent_t_s and latency_ns carry the record's values",
          "[core][latency]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  TickRecord r;
  r.t_ns = 1'234'000'000;
  r.input_time_ns = 1'229'500'000;
  r.sent_time_ns = 1'234'000'000;
  r.latency_ns = 4'500'000;
  r.compute_ns = 812;
  const std::vector<std::string> header = split(cr10::firmware::csv_header());
  const std::vector<std::string> row = split(cr10::firmware::format_csv_row(r, config.model));
  REQUIRE(row.size() == header.size());
  CHECK(std::stod(row[column(header, "input_t_s")]) == Approx(1.2295).margin(1e-9));
  CHECK(std::stod(row[column(header, "sent_t_s")]) == Approx(1.234).margin(1e-9));
  CHECK(row[column(header, "latency_ns")] == "4500000");
  CHECK(row[column(header, "compute_ns")] == "812");
}

TEST_CASE("the run summary reports the latency of the records", "[core][latency]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  AgedJoystick joy(2'500'000, 0, 1);    // every sample 2.5 ms old at the tick
  joy.release_at_ns = 2'500'000'000LL;  // the run loop's clock starts at 1 s
  cr10::app::LinkSource ls;
  std::string error;
  REQUIRE(cr10::app::make_link("sim", config, 3, ls, error));
  cr10::app::RunOptions opt;
  opt.duration_s = 2.0;
  opt.session_end_s = 2.0;  // a finite operator: no restart interlock
  opt.measure_compute = false;
  const cr10::app::RunSummary s = cr10::app::run_session(config, joy, *ls.link, opt);
  REQUIRE(s.error.empty());
  REQUIRE(s.commands_sent > 100U);
  CHECK(s.latency_median_ns == Approx(2.5e6));
  CHECK(s.latency_max_ns == Approx(2.5e6));

  std::FILE* f = std::tmpfile();
  REQUIRE(f != nullptr);
  cr10::app::print_summary(s, f);
  std::rewind(f);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof(buf), f) != nullptr) {
    text += buf;
  }
  std::fclose(f);
  CHECK(text.find("latency          median 2.500 ms, max 2.500 ms") != std::string::npos);
}
