// The no-allocation proof: the whole control core on the host HAL (scripted joystick with a
// scripted button tour, SimRobotLink, the record ring drained by try_pop) ticks N times after
// init with
//  - a counting global operator new and interposed malloc / calloc / realloc (alloc_counter),
//    counted on the tick's thread and on every thread of the process (the loop runs on one
//    thread; test_noalloc_links.cpp adds the links' I/O threads and the logger thread), and
//  - Eigen's EIGEN_RUNTIME_NO_MALLOC check with set_is_malloc_allowed(false), active because
//    this test build compiles the tick's translation units without NDEBUG (see CMakeLists.txt).
// N is CR10_NOALLOC_TICKS: 1e6 in optimized builds, fewer under sanitizers and Debug; the
// environment variable of the same name overrides it at run time.
#include <catch2/catch.hpp>

#include <sys/resource.h>

#include <Eigen/Dense>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <string>

#include "alloc_counter.hpp"
#include "config/teleop_config.hpp"
#include "eigen_malloc_check.hpp"
#include "firmware/control_core.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/scripted_joystick.hpp"
#include "hal_host/sim_robot_link.hpp"
#include "platform/clock.hpp"
#include "platform/realtime.hpp"

#ifndef EIGEN_RUNTIME_NO_MALLOC
#error \
    "test_noalloc must be built with EIGEN_RUNTIME_NO_MALLOC (see tests/functional/CMakeLists.txt)"
#endif
#ifdef NDEBUG
#error "test_noalloc must be built without NDEBUG, or Eigen's check is compiled out"
#endif
#ifndef CR10_NOALLOC_TICKS
#define CR10_NOALLOC_TICKS 1000000
#endif

namespace {

using cr10::firmware::ControlCore;
using cr10::firmware::CoreState;
using cr10::firmware::RecordRing;
using cr10::firmware::TickRecord;

constexpr std::int64_t kPeriodNs = 8'000'000;

std::uint64_t tick_count() {
  if (const char* env = std::getenv("CR10_NOALLOC_TICKS"); env != nullptr && *env != '\0') {
    return std::strtoull(env, nullptr, 10);
  }
  return CR10_NOALLOC_TICKS;
}

long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return u.ru_minflt;
}

//! The scripted operator's stick with a button schedule that tours every state of the
//! supervisor once per 12 s cycle: IDLE, ACTIVE, STOPPING, FAULT (stop button), re-arm, a mode
//! change while moving.
class TourJoystick final : public cr10::hal::Joystick {
 public:
  explicit TourJoystick(const cr10::hal::PatternParams& p) : inner_(p, 17) {}
  bool init(std::string& error) override { return inner_.init(error); }
  cr10::hal::DeviceStatus read(std::int64_t now_ns,
                               cr10::hal::JoystickState& out) noexcept override {
    const cr10::hal::DeviceStatus s = inner_.read(now_ns, out);
    if (t0_ns_ < 0) {
      t0_ns_ = now_ns;
    }
    const std::int64_t phase_ms = ((now_ns - t0_ns_) / 1'000'000) % 12'000;
    std::uint32_t b = 0;
    // The cycle starts released (the core's restart interlock needs a release, then a press).
    if ((phase_ms >= 100 && phase_ms < 6000) || (phase_ms >= 7000 && phase_ms < 9100) ||
        (phase_ms >= 10'000 && phase_ms < 11'000)) {
      b |= cr10::hal::kButtonDeadman;
    }
    if (phase_ms >= 9000 && phase_ms < 9100) {
      b |= cr10::hal::kButtonStop;
    }
    if (phase_ms >= 10'500 && phase_ms < 10'600) {
      b |= cr10::hal::kButtonModeCycle;
    }
    out.buttons = b;
    return s;
  }
  void shutdown() noexcept override { inner_.shutdown(); }
  const char* name() const noexcept override { return "tour"; }

 private:
  cr10::hal::ScriptedJoystick inner_;
  std::int64_t t0_ns_ = -1;
};

cr10::hal::JointArray to_array(const cr10::control::Vec6& v) {
  cr10::hal::JointArray a{};
  for (int i = 0; i < 6; ++i) {
    a[static_cast<std::size_t>(i)] = v[i];
  }
  return a;
}

}  // namespace

TEST_CASE("Eigen's runtime no-malloc check is armed in this build", "[core][alloc]") {
  const unsigned long long before = cr10::test::eigen_forbidden_allocations();
  Eigen::internal::set_is_malloc_allowed(false);
  {
    Eigen::MatrixXd m(8, 8);  // a dynamic matrix must trip the check
    m.setZero();
  }
  Eigen::internal::set_is_malloc_allowed(true);
  CHECK(cr10::test::eigen_forbidden_allocations() == before + 1);
}

TEST_CASE("the whole core allocates nothing after init over 1e6 ticks", "[core][alloc]") {
  const std::uint64_t n = tick_count();
  REQUIRE(n > 0U);
  // The memory set-up of the deployed controller (platform::enter_realtime, as cr10-teleop
  // --realtime does): locked and pre-faulted, so that the kernel's reclaim or migration of pages
  // (seen as minor faults under a loaded machine) is not counted against the tick. The scheduling
  // policy is left alone.
  cr10::platform::RealtimeRequest rt;
  rt.priority = 0;
  const cr10::platform::RealtimeReport rt_report = cr10::platform::enter_realtime(rt);
  cr10::config::TeleopConfig config = cr10::config::default_teleop_config();
  // Start in `path` (the buffered path shaper); the tour's mode button then cycles through every
  // mode, one per 12 s cycle, so each runs for about a quarter of the ticks; in both arithmetics
  // (q16: ShaperQ16 and PathShaperQ16).
  const auto arithmetic =
      GENERATE(cr10::firmware::ShapingArithmetic::kFloat, cr10::firmware::ShapingArithmetic::kQ16);
  config.core.shaping_arithmetic = arithmetic;
  config.core.shaping.mode = cr10::control::ShapingMode::kPath;
  cr10::hal::PatternParams p;
  p.pattern = cr10::hal::Pattern::kFigureEight;
  p.duration_s = 80000.0;
  p.tremor_rms = 0.01;
  p.speed_variation = 0.2;
  TourJoystick joy(p);
  std::string e;
  REQUIRE(joy.init(e));
  cr10::hal::Cr10PlantParams pp;
  pp.seed = 5;
  cr10::hal::SimRobotLink link(config.model, pp, to_array(config.start_q_rad));
  REQUIRE(link.init(e));
  REQUIRE(cr10::hal::activate_and_wait(link, e));
  auto ring = std::make_unique<RecordRing>();
  // A manual stage clock: the per-stage timing path (PerfCounter, seqlock) runs too.
  cr10::platform::ManualClock stage_clock;
  ControlCore core(config.model, config.core, joy, link, *ring, &stage_clock);

  std::int64_t now = 1'000'000'000;
  core.tick(now);  // init: the commanded state is taken from the first feedback
  TickRecord r;
  while (ring->try_pop(r)) {
  }

  std::array<std::uint64_t, 4> state_ticks{};
  std::uint64_t rearms = 0;
  std::uint64_t path_active_ticks = 0;  // ACTIVE in mode path with a stroke buffered (lag > 0)
  CoreState prev = core.state();
  const unsigned long long eigen_before = cr10::test::eigen_forbidden_allocations();
  const long faults_before = minor_faults();
  std::size_t allocations = 0;
  std::uint64_t process_allocations = 0;
  {
    const cr10::test::ProcessAllocationScope process_scope;
    cr10::test::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    for (std::uint64_t k = 0; k < n; ++k) {
      now += kPeriodNs;
      core.tick(now);
      while (ring->try_pop(r)) {
      }
      const TickRecord& last = core.last_record();
      path_active_ticks +=
          (last.state == CoreState::kActive &&
           last.mode == static_cast<std::uint8_t>(cr10::control::ShapingMode::kPath) &&
           last.lag_m > 0.0)
              ? 1U
              : 0U;
      const CoreState s = core.state();
      ++state_ticks[static_cast<std::size_t>(s)];
      rearms += (prev == CoreState::kFault && s == CoreState::kIdle) ? 1U : 0U;
      prev = s;
    }
    Eigen::internal::set_is_malloc_allowed(true);
    allocations = scope.allocations();
    process_allocations = process_scope.allocations();
  }
  const long faults_after = minor_faults();
  const unsigned long long eigen_forbidden =
      cr10::test::eigen_forbidden_allocations() - eigen_before;

  WARN("no-allocation proof (" << cr10::firmware::to_string(arithmetic) << "): " << n << " ticks, "
                               << allocations << " heap allocations (" << process_allocations
                               << " on all threads), " << eigen_forbidden
                               << " forbidden Eigen allocations, " << (faults_after - faults_before)
                               << " minor page faults; ticks "
                               << "IDLE " << state_ticks[0] << ", ACTIVE " << state_ticks[1]
                               << ", STOPPING " << state_ticks[2] << ", FAULT " << state_ticks[3]
                               << ", re-arms " << rearms << "; path mode moving "
                               << path_active_ticks);
  CHECK(allocations == 0U);
  CHECK(process_allocations == 0U);
  CHECK(eigen_forbidden == 0U);
  CHECK(core.stats().ticks == n + 1);
  CHECK(core.stats().record_drops == 0U);
#if !defined(__SANITIZE_ADDRESS__)
  // Nothing is touched for the first time after init either (the sanitizers' shadow memory is).
  if (rt_report.memory_locked) {
    CHECK(faults_after - faults_before == 0);
  } else {
    WARN("SKIPPED the page-fault check: mlockall was refused (" << rt_report.messages << ")");
  }
#endif
  // The tour really went through every state and its transitions.
  if (n >= 12'000 / 8 * 2) {
    CHECK(state_ticks[static_cast<std::size_t>(CoreState::kActive)] > n / 4);
    CHECK(state_ticks[static_cast<std::size_t>(CoreState::kIdle)] > 0U);
    CHECK(state_ticks[static_cast<std::size_t>(CoreState::kStopping)] > 0U);
    CHECK(state_ticks[static_cast<std::size_t>(CoreState::kFault)] > 0U);
    CHECK(rearms > 0U);
    CHECK(core.stats().faults_entered >= rearms);
    CHECK(path_active_ticks > 0U);
  }
  if (n >= 12'000 / 8 * 8) {
    CHECK(path_active_ticks > n / 16);
  }
}
