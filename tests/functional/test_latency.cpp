// End-to-end latency of the record: joystick sample receipt -> command sent by the link. The
// send happens after write() returns, so the record of tick k reports the newest command the
// link sent since tick k-1's read. SimRobotLink in lockstep applies a command when write() is
// called, at the tick's (simulated) time: the record of tick k reports the command of tick k-1,
// with sent_time = tick k-1's time and latency = that time - its sample's receive time.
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
#include "hal/link_activation.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "test_files.hpp"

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
  REQUIRE(cr10::hal::activate_and_wait(link, e));
  auto ring = std::make_unique<RecordRing>();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);

  const std::int64_t t0 = 5'000'000'000;
  std::int64_t now = t0;
  std::int64_t min_latency = INT64_MAX;
  std::int64_t max_latency = 0;
  int sent = 0;
  TickRecord r;
  TickRecord prev;
  std::int64_t prev_receive_ns = -1;
  for (int k = 0; k < 2000; ++k) {
    core.tick(now);
    REQUIRE(ring->try_pop(r));
    CHECK(r.input_time_ns == joy.last_receive_ns - t0);
    if (r.sent_time_ns >= 0) {
      ++sent;
      REQUIRE(k > 0);
      CHECK(r.sent_sequence == prev.cmd_sequence);  // the previous tick's command
      CHECK(r.sent_time_ns == prev.t_ns);
      CHECK(r.latency_ns == now - kPeriodNs - prev_receive_ns);
      CHECK(r.latency_ns == r.sent_time_ns - prev.input_time_ns);
      min_latency = std::min(min_latency, r.latency_ns);
      max_latency = std::max(max_latency, r.latency_ns);
    } else {
      CHECK(r.latency_ns == -1);
      CHECK(r.sent_sequence == 0);
    }
    CHECK(r.cmd_sequence == static_cast<std::uint64_t>(k + 1));
    prev = r;
    prev_receive_ns = joy.last_receive_ns;
    now += kPeriodNs;
  }
  CHECK(core.state() == CoreState::kActive);
  CHECK(sent >= 1990);
  CHECK(core.stats().commands_out == core.stats().commands_sent - 1);  // the last is in flight
  CHECK(core.stats().commands_dropped == 0);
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
  REQUIRE(cr10::hal::activate_and_wait(link, e));
  auto ring = std::make_unique<RecordRing>();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);
  std::int64_t now = 1'000'000'000;
  TickRecord r;
  for (int k = 0; k < 50; ++k) {
    core.tick(now);
    REQUIRE(ring->try_pop(r));
    CHECK(r.latency_ns == (k == 0 ? -1 : 3'000'000));  // tick 0: nothing written before it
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
  r.cmd_sequence = 155;
  r.sent_sequence = 154;
  r.sent_time_ns = 1'234'000'007;
  r.latency_ns = 4'500'007;
  r.compute_ns = 812;
  const std::vector<std::string> header = cr10::test::split_csv(cr10::firmware::csv_header());
  const std::vector<std::string> row =
      cr10::test::split_csv(cr10::firmware::format_csv_row(r, config.model));
  REQUIRE(row.size() == header.size());
  CHECK(std::stod(row[column(header, "input_t_s")]) == Approx(1.2295).margin(1e-9));
  CHECK(row[column(header, "cmd_seq")] == "155");
  CHECK(row[column(header, "sent_seq")] == "154");
  CHECK(row[column(header, "sent_t_s")] == "1.234000007");  // to the nanosecond
  CHECK(row[column(header, "latency_ns")] == "4500007");
  CHECK(row[column(header, "compute_ns")] == "812");

  r.sent_sequence = 0;  // nothing sent since the previous tick
  r.sent_time_ns = -1;
  r.latency_ns = -1;
  const std::vector<std::string> none =
      cr10::test::split_csv(cr10::firmware::format_csv_row(r, config.model));
  CHECK(none[column(header, "sent_seq")] == "0");
  CHECK(none[column(header, "sent_t_s")] == "-1");
  CHECK(none[column(header, "latency_ns")] == "-1");
}

namespace {

//! A link whose sender goes out every other tick, between two reads: it takes the newest
//! command written (an older one is superseded, never sent) and stamps it `send_delay_ns` after
//! its tick. Lockstep, for the core's pairing of send reports with commands.
class EveryOtherTickLink final : public cr10::hal::RobotLink {
 public:
  explicit EveryOtherTickLink(const cr10::hal::JointArray& q0) { fb_.q_rad = q0; }
  bool init(std::string& /*error*/) override { return true; }
  // Always active: an activation request succeeds at once.
  void request_activation() noexcept override {}
  cr10::hal::LinkActivation activation() const noexcept override {
    return cr10::hal::LinkActivation::kActive;
  }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::RobotFeedback& out) noexcept override {
    if (reads_++ % 2 == 1 && pending_.sequence != 0) {
      fb_.sent_sequence = pending_.sequence;
      fb_.sent_time_ns = pending_.tick_time_ns + kSendDelayNs;
      ++fb_.sent_count;
      sent.push_back(pending_.sequence);
      fb_.q_rad = pending_.q_rad;
      pending_ = {};
    }
    fb_.receive_time_ns = now_ns;
    ++fb_.sequence;
    fb_.mode = cr10::hal::RobotMode::kEnable;
    out = fb_;
    out.activation = cr10::hal::LinkActivation::kActive;
    return cr10::hal::DeviceStatus::kOk;
  }
  cr10::hal::DeviceStatus write(const cr10::hal::ServoCommand& cmd) noexcept override {
    pending_ = cmd;  // newest wins
    return cr10::hal::DeviceStatus::kOk;
  }
  void deactivate() noexcept override {}
  void shutdown() noexcept override {}
  cr10::hal::LinkFault fault() const noexcept override { return cr10::hal::LinkFault::kNone; }
  std::string last_error() const override { return {}; }
  const char* name() const noexcept override { return "every-other-tick"; }

  static constexpr std::int64_t kSendDelayNs = 6'000'000;
  std::vector<std::uint64_t> sent;  //!< sequences sent, in order

 private:
  cr10::hal::RobotFeedback fb_{};
  cr10::hal::ServoCommand pending_{};
  std::uint64_t reads_ = 0;
};

}  // namespace

TEST_CASE("a link that sends every other command: the superseded log -1 and count as dropped",
          "[core][latency]") {
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  AgedJoystick joy(1'000'000, 0, 1);  // every sample 1 ms old at its tick
  EveryOtherTickLink link(to_array(config.start_q_rad));
  auto ring = std::make_unique<RecordRing>();
  ControlCore core(config.model, config.core, joy, link, *ring, nullptr);
  const std::int64_t t0 = 2'000'000'000;
  std::vector<TickRecord> rows;
  for (int k = 0; k < 400; ++k) {
    core.tick(t0 + k * kPeriodNs);
    TickRecord r;
    REQUIRE(ring->try_pop(r));
    rows.push_back(r);
  }
  std::size_t reported = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const TickRecord& r = rows[k];
    if (r.sent_sequence == 0) {
      CHECK(r.latency_ns == -1);
      CHECK(r.sent_time_ns == -1);
      continue;
    }
    ++reported;
    // The command was written by the previous tick (the sender took the newest).
    REQUIRE(k > 0);
    CHECK(rows[k - 1].cmd_sequence == r.sent_sequence);
    CHECK(r.sent_time_ns == rows[k - 1].t_ns + EveryOtherTickLink::kSendDelayNs);
    CHECK(r.latency_ns == EveryOtherTickLink::kSendDelayNs + 1'000'000);
  }
  CHECK(reported == link.sent.size());
  CHECK(reported >= 199);
  const cr10::firmware::CoreStats& st = core.stats();
  CHECK(st.commands_out == link.sent.size());
  // Every command older than the newest sent one that did not go out was superseded.
  CHECK(st.commands_out + st.commands_dropped == link.sent.back());
  CHECK(st.commands_dropped >= 199);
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
  CHECK(s.commands_dropped == 0);  // lockstep: every command is applied at its tick
  CHECK(s.commands_out + 1 >= s.commands_sent);
  CHECK(text.find("commands         ") != std::string::npos);
}
