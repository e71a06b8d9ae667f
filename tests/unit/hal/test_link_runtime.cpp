// LinkRuntime, the skeleton DobotTcpLink and CanopenLink share: the fault latch (first cause
// wins; cause and text visible together under concurrent readers), the newest-value mailboxes
// (newest wins, never torn), the status mapping, diagnostics, the init-twice check and the I/O
// thread's lifecycle.
#include <array>
#include <atomic>
#include <catch2/catch.hpp>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "alloc_counter.hpp"
#include "hal_linux/link_runtime.hpp"

using cr10::hal::DeviceStatus;
using cr10::hal::LinkFault;
using cr10::hal::LinkRuntime;
using cr10::hal::Mailbox;
using cr10::hal::RobotFeedback;

namespace {

// Every text a test latches starts with "[<cause name>]": a reader can tell whose text it got.
std::string tag(LinkFault f) {
  return std::string("[") + cr10::hal::to_string(f) + "]";
}

LinkRuntime::Describe tagged_describe() {
  return [](LinkFault f, std::uint32_t detail) {
    return tag(f) + " described, detail " + std::to_string(detail);
  };
}

bool starts_with(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

}  // namespace

TEST_CASE("the first latched cause wins until cleared, with its own text", "[link_runtime]") {
  LinkRuntime rt(tagged_describe());
  CHECK(rt.fault() == LinkFault::kNone);
  CHECK(rt.last_error().empty());
  rt.arm();
  CHECK(rt.latch(LinkFault::kLinkLost, "[link-lost] socket closed"));
  CHECK_FALSE(rt.armed());  // a latch disarms
  CHECK_FALSE(rt.latch(LinkFault::kCommandRejected, "[command-rejected] later"));
  CHECK_FALSE(rt.latch_now(LinkFault::kRobotAlarm, 3));
  CHECK_FALSE(rt.latchf(LinkFault::kStreamCorrupt, "[%s] formatted", "stream-corrupt"));
  CHECK(rt.fault() == LinkFault::kLinkLost);
  CHECK(rt.last_error() == "[link-lost] socket closed");
  CHECK(rt.faults_latched() == 1U);

  rt.clear_fault();
  CHECK(rt.fault() == LinkFault::kNone);
  CHECK(rt.last_error().empty());
  // A cause without a message is described from the cause and its detail.
  CHECK(rt.latch_now(LinkFault::kRobotAlarm, 42));
  CHECK_FALSE(rt.latch(LinkFault::kLinkLost, "[link-lost] too late"));
  CHECK(rt.fault() == LinkFault::kRobotAlarm);
  CHECK(rt.fault_detail() == 42U);
  CHECK(rt.last_error() == "[robot-alarm] described, detail 42");

  rt.clear_fault();
  CHECK(rt.latchf(LinkFault::kStreamCorrupt, "[%s] no reply within %g s", "stream-corrupt", 0.1));
  CHECK(rt.last_error() == "[stream-corrupt] no reply within 0.1 s");
  CHECK(rt.faults_latched() == 3U);
}

TEST_CASE("without a describer a cause latched without text shows its sentence", "[link_runtime]") {
  LinkRuntime rt;
  CHECK(rt.latch_now(LinkFault::kBadCommand));
  CHECK(rt.last_error() == cr10::hal::describe(LinkFault::kBadCommand));
}

TEST_CASE("the diagnostics text follows the cause's text, or stands alone", "[link_runtime]") {
  LinkRuntime rt;
  rt.set_diag("reconnect failed: refused");
  CHECK(rt.last_error() == "reconnect failed: refused");
  CHECK(rt.latch(LinkFault::kLinkLost, "socket closed"));
  std::string text;
  CHECK(rt.read_error(text) == LinkFault::kLinkLost);
  CHECK(text == "socket closed; reconnect failed: refused");
  rt.set_diagf("attempt %d", 2);
  CHECK(rt.last_error() == "socket closed; attempt 2");
  rt.set_diag({});
  CHECK(rt.last_error() == "socket closed");
}

TEST_CASE("texts longer than the capacity are cut, never allocated", "[link_runtime]") {
  LinkRuntime rt;
  const std::string long_text(3 * LinkRuntime::kTextCapacity, 'x');
  std::size_t allocations = 0;
  {
    const cr10::test::AllocationScope scope;
    (void)rt.latch(LinkFault::kLinkLost, long_text);
    rt.set_diag(long_text);
    rt.clear_fault();
    (void)rt.latchf(LinkFault::kStreamCorrupt, "%s", long_text.c_str());
    rt.clear_fault();
    (void)rt.latch_now(LinkFault::kRobotAlarm, 1);
    (void)rt.fault();
    RobotFeedback fb;
    fb.sequence = 1;
    (void)rt.feedback_status(fb, true, false);
    (void)rt.command_status();
    allocations = scope.allocations();
  }
  CHECK(allocations == 0U);
  rt.clear_fault();
  (void)rt.latch(LinkFault::kLinkLost, long_text);
  rt.set_diag({});
  CHECK(rt.last_error().size() == LinkRuntime::kTextCapacity - 1);
}

TEST_CASE("status mapping: a latched cause first, then no data, not ready, ok", "[link_runtime]") {
  LinkRuntime rt;
  rt.set_transport_up(true);
  RobotFeedback fb;
  CHECK(rt.feedback_status(fb, true, false) == DeviceStatus::kNoData);
  fb.sequence = 1;
  CHECK(rt.feedback_status(fb, false, false) == DeviceStatus::kNotReady);
  CHECK(rt.feedback_status(fb, false, true) == DeviceStatus::kFault);  // alarm, not enabled
  CHECK(rt.feedback_status(fb, true, false) == DeviceStatus::kOk);
  CHECK(fb.link_fault == LinkFault::kNone);
  CHECK(rt.command_status() == DeviceStatus::kNotReady);  // not armed
  rt.arm();
  CHECK(rt.command_status() == DeviceStatus::kOk);

  struct Row {
    LinkFault cause;
    bool transport_up;
    DeviceStatus status;
  };
  const std::array<Row, 7> table{{
      {LinkFault::kConnectFailed, true, DeviceStatus::kDisconnected},
      {LinkFault::kLinkLost, true, DeviceStatus::kDisconnected},
      {LinkFault::kStreamCorrupt, true, DeviceStatus::kFault},
      {LinkFault::kStreamCorrupt, false, DeviceStatus::kDisconnected},  // and reconnecting
      {LinkFault::kRobotAlarm, true, DeviceStatus::kFault},
      {LinkFault::kDriveFault, true, DeviceStatus::kFault},
      {LinkFault::kBadCommand, true, DeviceStatus::kFault},
  }};
  for (const Row& r : table) {
    INFO(cr10::hal::to_string(r.cause) << (r.transport_up ? "" : ", transport down"));
    rt.clear_fault();
    rt.set_transport_up(r.transport_up);
    REQUIRE(rt.latch_now(r.cause));
    RobotFeedback out;
    out.sequence = 5;
    CHECK(rt.feedback_status(out, true, false) == r.status);
    CHECK(out.link_fault == r.cause);
    CHECK(rt.command_status() == r.status);
    CHECK(rt.fault_status() == r.status);
  }
}

TEST_CASE("a reader never sees a cause with an empty or another cause's text",
          "[link_runtime][threads]") {
  // Three writers race to latch their own cause (with a text, formatted, and without one); the
  // main thread clears between rounds; a reader hammers fault() then last_error(), and
  // read_error(). `clears` is odd while a clear runs, so the reader knows when fault() and
  // last_error() may legitimately belong to different latches.
  LinkRuntime rt(tagged_describe());
  std::atomic<std::uint64_t> clears{0};
  std::atomic<bool> stop{false};
  std::atomic<std::uint64_t> wins{0};
  std::vector<std::thread> writers;
  writers.emplace_back([&] {
    while (!stop.load()) {
      wins += rt.latch(LinkFault::kLinkLost, "[link-lost] feedback connection closed") ? 1 : 0;
    }
  });
  writers.emplace_back([&] {
    int k = 0;
    while (!stop.load()) {
      wins +=
          rt.latchf(LinkFault::kStreamCorrupt, "[stream-corrupt] garbage reply %d", ++k) ? 1 : 0;
    }
  });
  writers.emplace_back([&] {
    std::uint32_t k = 0;
    while (!stop.load()) {
      wins += rt.latch_now(LinkFault::kRobotAlarm, ++k) ? 1 : 0;
    }
  });
  std::atomic<std::uint64_t> checked{0};
  std::atomic<std::uint64_t> bad{0};
  std::string example;
  std::thread reader([&] {
    std::string text;
    while (!stop.load()) {
      const std::uint64_t c1 = clears.load();
      const LinkFault f = rt.fault();
      const std::string t = rt.last_error();
      const std::uint64_t c2 = clears.load();
      if (f != LinkFault::kNone && c1 == c2 && (c1 & 1U) == 0U) {
        ++checked;
        if (!starts_with(t, tag(f))) {
          ++bad;
          example = std::string(cr10::hal::to_string(f)) + " -> '" + t + "'";
        }
      }
      const LinkFault g = rt.read_error(text);  // one lock: always consistent
      if (g != LinkFault::kNone) {
        ++checked;
        if (!starts_with(text, tag(g))) {
          ++bad;
          example = std::string(cr10::hal::to_string(g)) + " -> '" + text + "'";
        }
      }
    }
  });
  constexpr int kRounds = CR10_SLOW_BUILD ? 2000 : 20000;
  int rounds = 0;
  for (; rounds < kRounds; ++rounds) {
    while (rt.fault() == LinkFault::kNone) {
      std::this_thread::yield();
    }
    clears.fetch_add(1);
    rt.clear_fault();
    clears.fetch_add(1);
  }
  stop.store(true);
  for (std::thread& t : writers) {
    t.join();
  }
  reader.join();
  INFO("example: " << example);
  CHECK(bad.load() == 0U);
  CHECK(checked.load() > 0U);
  // Exactly one winner per latch: every round's cause, plus the one latched after the last clear.
  CHECK(wins.load() == static_cast<std::uint64_t>(rounds) + (rt.fault() != LinkFault::kNone));
  CHECK(rt.faults_latched() == wins.load());
}

TEST_CASE("the mailbox gives the newest value, older unread ones are replaced", "[link_runtime]") {
  Mailbox<RobotFeedback> box;
  RobotFeedback out;
  CHECK(box.published() == 0U);
  CHECK(box.read(out));
  CHECK(out.sequence == 0U);
  for (std::uint64_t k = 1; k <= 3; ++k) {
    RobotFeedback fb;
    fb.sequence = k;
    fb.q_rad[0] = static_cast<double>(k);
    box.publish(fb);
  }
  CHECK(box.published() == 3U);
  CHECK(box.read(out));
  CHECK(out.sequence == 3U);
  CHECK(out.q_rad[0] == 3.0);
  RobotFeedback peeked;
  CHECK(box.peek(peeked));
  CHECK(peeked.sequence == 3U);
  std::size_t allocations = 0;
  {
    const cr10::test::AllocationScope scope;
    for (int i = 0; i < 1000; ++i) {
      box.publish(out);
      (void)box.read(out);
    }
    allocations = scope.allocations();
  }
  CHECK(allocations == 0U);
}

TEST_CASE("mailbox reads are never torn and never go back while a writer publishes",
          "[link_runtime][threads]") {
  struct Payload {
    std::array<std::uint64_t, 24> words{};  // 192 bytes: many words to tear
  };
  Mailbox<Payload> box;
  constexpr std::uint64_t kValues = CR10_SLOW_BUILD ? 50'000 : 500'000;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    Payload p;
    for (std::uint64_t k = 1; k <= kValues; ++k) {
      p.words.fill(k);
      box.publish(p);
    }
    done.store(true);
  });
  std::atomic<std::uint64_t> torn{0};
  std::thread peeker([&] {  // a second reader (the activation thread's peek)
    Payload p;
    while (!done.load()) {
      if (box.peek(p)) {
        for (const std::uint64_t w : p.words) {
          torn += w != p.words[0] ? 1 : 0;
        }
      }
    }
  });
  std::uint64_t last = 0;
  std::uint64_t backwards = 0;
  std::uint64_t reads = 0;
  std::uint64_t fallbacks = 0;
  Payload p;
  while (!done.load()) {
    fallbacks += box.read(p) ? 0 : 1;
    ++reads;
    for (const std::uint64_t w : p.words) {
      torn += w != p.words[0] ? 1 : 0;
    }
    backwards += p.words[0] < last ? 1 : 0;
    last = p.words[0];
  }
  writer.join();
  peeker.join();
  (void)box.read(p);
  WARN(reads << " reads, " << fallbacks << " fell back to the previous value");
  CHECK(torn.load() == 0U);
  CHECK(backwards == 0U);
  CHECK(p.words[0] == kValues);  // the newest value wins
}

TEST_CASE("init twice is refused, the I/O thread starts, stops and joins idempotently",
          "[link_runtime]") {
  LinkRuntime rt;
  std::string error;
  CHECK(rt.check_first_init(error));
  rt.set_started(true);
  CHECK_FALSE(rt.check_first_init(error));
  CHECK(error == "init() called twice");
  std::atomic<std::uint64_t> loops{0};
  rt.arm();
  rt.start_io([&] {
    while (rt.running()) {
      ++loops;
      std::this_thread::yield();
    }
  });
  while (loops.load() < 100) {
    std::this_thread::yield();
  }
  CHECK(rt.running());
  rt.stop_io();
  CHECK_FALSE(rt.running());
  CHECK_FALSE(rt.armed());  // stopping disarms
  const std::uint64_t after = loops.load();
  rt.stop_io();  // idempotent
  CHECK(loops.load() == after);
  rt.set_started(false);
  CHECK(rt.check_first_init(error));
}
