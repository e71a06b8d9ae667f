// The simulated CR10 (Cr10Plant) and its lockstep RobotLink (SimRobotLink).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

#include "alloc_counter.hpp"
#include "control/cr10_model.hpp"
#include "control/dynamics.hpp"
#include "hal/link_activation.hpp"
#include "hal_host/cr10_plant.hpp"
#include "hal_host/sim_robot_link.hpp"

namespace {

using cr10::control::Vec6;
using cr10::hal::Cr10Plant;
using cr10::hal::Cr10PlantParams;
using cr10::hal::DeviceStatus;
using cr10::hal::JointArray;
using cr10::hal::kJointCount;
using cr10::hal::RobotFeedback;
using cr10::hal::RobotMode;
using cr10::hal::ServoCommand;
using cr10::hal::SimRobotLink;

constexpr std::int64_t kTickNs = 8'000'000;
constexpr double kTick = 0.008;

JointArray home() {
  return {0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0};
}

Vec6 vec(const JointArray& a) {
  Vec6 v;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    v(static_cast<int>(i)) = a[i];
  }
  return v;
}

Cr10PlantParams quiet() {
  Cr10PlantParams p;
  p.q_noise_rad = 0.0;
  p.qd_noise_radps = 0.0;
  p.tau_noise_nm = 0.0;
  return p;
}

bool same_bytes(const RobotFeedback& a, const RobotFeedback& b) {
  return std::memcmp(a.q_rad.data(), b.q_rad.data(), sizeof(a.q_rad)) == 0 &&
         std::memcmp(a.qd_radps.data(), b.qd_radps.data(), sizeof(a.qd_radps)) == 0 &&
         std::memcmp(a.tau_nm.data(), b.tau_nm.data(), sizeof(a.tau_nm)) == 0 &&
         a.sequence == b.sequence && a.receive_time_ns == b.receive_time_ns;
}

ServoCommand command(const JointArray& q, std::int64_t t_ns, std::uint64_t seq) {
  ServoCommand c;
  c.q_rad = q;
  c.tick_time_ns = t_ns;
  c.input_time_ns = t_ns;
  c.sequence = seq;
  return c;
}

}  // namespace

TEST_CASE("plant: a small step target converges with the configured lag", "[plant]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10PlantParams p = quiet();
  p.servo_lag_s = 0.04;
  Cr10Plant plant(model, p);
  plant.reset(home());
  // Small enough for the linear range: w²·step = 5 rad/s² is below the drive's 10 rad/s².
  constexpr double kStep = 0.002;
  JointArray target = home();
  for (auto& q : target) {
    q += kStep;
  }
  plant.set_target(target);
  // Critically damped, natural frequency w = 2/lag: x(t)/x_step = 1 - (1 + w t) e^(-w t).
  const double w = 2.0 / p.servo_lag_s;
  double max_err = 0.0;
  for (int k = 1; k <= 400; ++k) {
    plant.step(0.001);
    const double t = 0.001 * k;
    const double expected = 1.0 - (1.0 + w * t) * std::exp(-w * t);
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const double frac = (plant.q_rad()[i] - home()[i]) / kStep;
      max_err = std::max(max_err, std::abs(frac - expected));
    }
  }
  CHECK(max_err < 0.02);
  for (std::size_t i = 0; i < kJointCount; ++i) {
    CHECK(std::abs(plant.q_rad()[i] - target[i]) < 1e-6);
  }
  CHECK(plant.time_s() == Approx(0.4));
}

TEST_CASE("plant: a streamed ramp is followed with the lag plus one servo period", "[plant]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10PlantParams p = quiet();
  p.servo_lag_s = 0.03;
  p.servo_variation = 0.2;
  p.seed = 5;
  Cr10Plant plant(model, p);
  plant.reset(home());
  constexpr double kV = 0.2;
  for (int k = 1; k <= 200; ++k) {
    // As in lockstep: at time (k-1)·T the tick hands over its commanded position.
    JointArray t = home();
    for (auto& q : t) {
      q += kV * kTick * (k - 1);
    }
    plant.set_target(t);
    plant.step(kTick);
  }
  // Now the reference lags the last target by one period T; the loop lags it by its lag.
  const double t_now = 200 * kTick;
  for (std::size_t i = 0; i < kJointCount; ++i) {
    const double lag = plant.lag_s()(static_cast<int>(i));
    CHECK(lag >= 0.8 * p.servo_lag_s);
    CHECK(lag <= 1.2 * p.servo_lag_s);
    const double expected = home()[i] + kV * (t_now - kTick - lag);
    CHECK(plant.q_rad()[i] == Approx(expected).margin(1e-5));
    CHECK(plant.qd_radps()[i] == Approx(kV).margin(1e-6));
  }
  // The variation did give the joints different lags.
  CHECK(plant.lag_s().maxCoeff() - plant.lag_s().minCoeff() > 1e-3);
}

TEST_CASE("plant: never exceeds its speed and acceleration limits", "[plant]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10PlantParams p = quiet();
  p.qd_max_radps << 1.0, 1.2, 1.4, 2.0, 2.0, 3.0;
  p.qdd_max_radps2 << 3.0, 4.0, 5.0, 8.0, 8.0, 10.0;
  Cr10Plant plant(model, p);
  plant.reset(home());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> jump(-2.0, 2.0);
  double peak_v = 0.0;
  for (int k = 0; k < 3000; ++k) {
    if (k % 150 == 0) {
      JointArray t = home();
      for (auto& q : t) {
        q += jump(rng);
      }
      plant.set_target(t);
    }
    plant.step(0.004);
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const int j = static_cast<int>(i);
      CHECK(std::abs(plant.qd_radps()[i]) <= p.qd_max_radps(j) + 1e-12);
      CHECK(std::abs(plant.qdd_radps2()[i]) <= p.qdd_max_radps2(j) + 1e-9);
      peak_v = std::max(peak_v, std::abs(plant.qd_radps()[i]) / p.qd_max_radps(j));
    }
  }
  CHECK(peak_v == Approx(1.0));  // the limits were reached, not just respected
}

TEST_CASE("plant: torques equal inverse dynamics, gravity at rest", "[plant]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10Plant plant(model, quiet());
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> d(-2.5, 2.5);
  for (int trial = 0; trial < 20; ++trial) {
    JointArray q0{};
    for (auto& q : q0) {
      q = d(rng);
    }
    plant.reset(q0);
    plant.set_target(q0);
    plant.step(0.05);
    const Vec6 g = cr10::control::gravity_torques(model, vec(q0));
    CHECK((vec(plant.tau_nm()) - g).norm() < 1e-9 * (1.0 + g.norm()));
    CHECK((vec(plant.measured(0).tau_nm) - g).norm() < 1e-9 * (1.0 + g.norm()));
  }
  // In motion: torque = inverse_dynamics(q, qd, qdd) of the plant's own state.
  plant.reset(home());
  JointArray t = home();
  t[1] += 0.3;
  t[2] -= 0.4;
  plant.set_target(t);
  plant.step(0.02);
  const Vec6 expected = cr10::control::inverse_dynamics(
      model, vec(plant.q_rad()), vec(plant.qd_radps()), vec(plant.qdd_radps2()));
  CHECK((vec(plant.tau_nm()) - expected).norm() < 1e-9 * (1.0 + expected.norm()));
  CHECK((expected - cr10::control::gravity_torques(model, vec(plant.q_rad()))).norm() > 0.1);
}

TEST_CASE("plant: the same seed gives identical outputs, another seed other noise", "[plant]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10PlantParams p;
  p.q_noise_rad = 1e-4;
  p.qd_noise_radps = 1e-3;
  p.tau_noise_nm = 0.05;
  p.servo_variation = 0.1;
  p.seed = 42;
  Cr10Plant a(model, p);
  Cr10Plant b(model, p);
  p.seed = 43;
  Cr10Plant c(model, p);
  for (Cr10Plant* pl : {&a, &b, &c}) {
    pl->reset(home());
  }
  double sum = 0.0;
  double sum2 = 0.0;
  int n = 0;
  int differs = 0;
  for (int k = 1; k <= 3000; ++k) {
    JointArray t = home();
    t[0] += 0.3 * std::sin(0.01 * k);
    for (Cr10Plant* pl : {&a, &b, &c}) {
      pl->set_target(t);
      pl->step(kTick);
    }
    const RobotFeedback fa = a.measured(k * kTickNs);
    const RobotFeedback fb = b.measured(k * kTickNs);
    const RobotFeedback fc = c.measured(k * kTickNs);
    REQUIRE(same_bytes(fa, fb));
    differs += same_bytes(fa, fc) ? 0 : 1;
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const double e = fa.q_rad[i] - a.q_rad()[i];
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  CHECK(differs == 3000);
  const double mean = sum / n;
  const double sd = std::sqrt(sum2 / n - mean * mean);
  CHECK(std::abs(mean) < 5e-6);
  CHECK(sd == Approx(1e-4).epsilon(0.05));
  // Reset restarts the sequence: the same run again gives the same bytes.
  a.reset(home());
  b.reset(home());
  b.step(kTick);
  a.step(kTick);
  CHECK(same_bytes(a.measured(1), b.measured(1)));
}

TEST_CASE("plant: invalid parameters are refused at construction", "[plant]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10PlantParams p;
  CHECK(p.validate() == nullptr);
  p.servo_lag_s = 0.0;
  CHECK(p.validate() != nullptr);
  CHECK_THROWS_AS(Cr10Plant(model, p), std::invalid_argument);
  p = Cr10PlantParams{};
  p.internal_step_s = 0.02;
  CHECK(p.validate() != nullptr);
  p = Cr10PlantParams{};
  p.qdd_max_radps2(3) = -1.0;
  CHECK(p.validate() != nullptr);
  p = Cr10PlantParams{};
  p.q_noise_rad = std::numeric_limits<double>::quiet_NaN();
  CHECK(p.validate() != nullptr);
}

TEST_CASE("sim link: lockstep read advances the plant, write sets its target", "[sim_link]") {
  const auto model = cr10::control::default_cr10_model();
  SimRobotLink link(model, quiet(), home());
  std::string err;
  REQUIRE(link.init(err));
  CHECK(std::string(link.name()) == "sim");

  const std::int64_t t0 = 5'000'000'000;
  RobotFeedback fb;
  CHECK(link.read(t0, fb) == DeviceStatus::kNotReady);  // not enabled yet
  CHECK(fb.mode == RobotMode::kDisabled);
  CHECK((fb.fault_flags & cr10::hal::kFeedbackFaultNotEnabled) != 0);
  CHECK(link.plant().time_s() == 0.0);  // the first read only sets the time
  CHECK(link.write(command(home(), t0, 1)) == DeviceStatus::kNotReady);

  REQUIRE(cr10::hal::activate_and_wait(link, err));
  JointArray target = home();
  target[0] += 0.05;
  std::uint64_t last_seq = fb.sequence;
  for (int k = 1; k <= 100; ++k) {
    const std::int64_t now = t0 + k * kTickNs;
    REQUIRE(link.read(now, fb) == DeviceStatus::kOk);
    CHECK(fb.sequence == last_seq + 1);
    CHECK(fb.receive_time_ns == now);
    CHECK(fb.mode == RobotMode::kRunning);
    CHECK(fb.fault_flags == 0U);
    // The previous command was applied at the previous tick's (simulated) time.
    CHECK(fb.sent_sequence == static_cast<std::uint64_t>(k - 1));
    CHECK(fb.sent_time_ns == (k == 1 ? -1 : now - kTickNs));
    CHECK(fb.sent_count == static_cast<std::uint64_t>(k - 1));
    last_seq = fb.sequence;
    REQUIRE(link.write(command(target, now, static_cast<std::uint64_t>(k))) == DeviceStatus::kOk);
  }
  CHECK(link.plant().time_s() == Approx(100 * kTick));
  CHECK(fb.q_rad[0] == Approx(target[0]).margin(1e-4));
  CHECK(link.commands_accepted() == 100U);
  // Time never goes back: an older read does not step the plant.
  const double t_before = link.plant().time_s();
  CHECK(link.read(t0, fb) == DeviceStatus::kOk);
  CHECK(link.plant().time_s() == t_before);
}

TEST_CASE("sim link: non-finite and out-of-range commands are rejected", "[sim_link]") {
  const auto model = cr10::control::default_cr10_model();
  SimRobotLink link(model, quiet(), home());
  std::string err;
  REQUIRE(cr10::hal::activate_and_wait(link, err));
  RobotFeedback fb;
  (void)link.read(0, fb);
  JointArray bad = home();
  bad[3] = std::numeric_limits<double>::quiet_NaN();
  CHECK(link.write(command(bad, 0, 1)) == DeviceStatus::kFault);
  bad = home();
  bad[2] = model.limits.q_max_rad(2) + 0.01;
  CHECK(link.write(command(bad, 0, 2)) == DeviceStatus::kFault);
  CHECK(link.commands_rejected() == 2U);
  CHECK(link.fault() == cr10::hal::LinkFault::kCommandRejected);
  CHECK(link.read(kTickNs, fb) == DeviceStatus::kFault);
  CHECK(fb.link_fault == cr10::hal::LinkFault::kCommandRejected);
  CHECK(fb.fault_flags == 0U);  // the robot's own frame reports nothing
  for (std::size_t i = 0; i < kJointCount; ++i) {
    CHECK(link.plant().target_rad()[i] == home()[i]);  // the bad targets never reached it
  }
  CHECK(link.write(command(home(), kTickNs, 3)) == DeviceStatus::kOk);
  CHECK(link.read(2 * kTickNs, fb) == DeviceStatus::kOk);
  CHECK(fb.fault_flags == 0U);
  CHECK(fb.link_fault == cr10::hal::LinkFault::kNone);
  CHECK(link.fault() == cr10::hal::LinkFault::kNone);
}

TEST_CASE("sim link: injected disconnect, stale feedback and alarm", "[sim_link]") {
  const auto model = cr10::control::default_cr10_model();
  std::string err;
  RobotFeedback fb;
  JointArray moving = home();
  moving[1] += 0.5;

  SECTION("disconnect") {
    SimRobotLink link(model, quiet(), home());
    REQUIRE(cr10::hal::activate_and_wait(link, err));
    link.inject_disconnect_at(10 * kTickNs);
    for (int k = 0; k < 10; ++k) {
      CHECK(link.read(k * kTickNs, fb) == DeviceStatus::kOk);
      CHECK(link.write(command(moving, k * kTickNs, 1)) == DeviceStatus::kOk);
    }
    const std::uint64_t seq = fb.sequence;
    CHECK(link.read(10 * kTickNs, fb) == DeviceStatus::kDisconnected);
    CHECK(fb.sequence == seq);  // not updated
    CHECK(link.write(command(moving, 10 * kTickNs, 2)) == DeviceStatus::kDisconnected);
    CHECK_FALSE(cr10::hal::activate_and_wait(link, err));
    CHECK_FALSE(err.empty());
  }
  SECTION("stale feedback") {
    SimRobotLink link(model, quiet(), home());
    REQUIRE(cr10::hal::activate_and_wait(link, err));
    link.inject_stale_feedback_from(5 * kTickNs);
    for (int k = 0; k < 5; ++k) {
      REQUIRE(link.read(k * kTickNs, fb) == DeviceStatus::kOk);
      REQUIRE(link.write(command(moving, k * kTickNs, 1)) == DeviceStatus::kOk);
    }
    const RobotFeedback frozen = fb;
    for (int k = 5; k < 20; ++k) {
      CHECK(link.read(k * kTickNs, fb) == DeviceStatus::kOk);
      CHECK(same_bytes(fb, frozen));
    }
    // The arm itself kept moving behind the frozen feedback.
    CHECK(std::abs(link.plant().q_rad()[1] - frozen.q_rad[1]) > 1e-3);
  }
  SECTION("alarm") {
    SimRobotLink link(model, quiet(), home());
    REQUIRE(cr10::hal::activate_and_wait(link, err));
    link.inject_alarm_at(30 * kTickNs);
    for (int k = 0; k < 30; ++k) {
      REQUIRE(link.read(k * kTickNs, fb) == DeviceStatus::kOk);
      REQUIRE(link.write(command(moving, k * kTickNs, 1)) == DeviceStatus::kOk);
    }
    CHECK(std::abs(link.plant().qd_radps()[1]) > 0.1);
    for (int k = 30; k < 200; ++k) {
      CHECK(link.read(k * kTickNs, fb) == DeviceStatus::kFault);
      CHECK(link.write(command(moving, k * kTickNs, 2)) == DeviceStatus::kFault);
    }
    CHECK(fb.mode == RobotMode::kError);
    CHECK((fb.fault_flags & cr10::hal::kFeedbackFaultAlarm) != 0);
    CHECK(std::abs(link.plant().qd_radps()[1]) < 1e-6);  // the arm halted
    CHECK(link.plant().q_rad()[1] < moving[1] - 0.1);    // short of the target
    CHECK_FALSE(cr10::hal::activate_and_wait(link, err));
    link.clear_injections();
    CHECK(cr10::hal::activate_and_wait(link, err));
    CHECK(link.read(200 * kTickNs, fb) == DeviceStatus::kOk);
  }
}

TEST_CASE("plant and sim link allocate nothing per tick", "[plant][sim_link][alloc]") {
  const auto model = cr10::control::default_cr10_model();
  Cr10PlantParams p;
  p.tau_noise_nm = 0.01;
  SimRobotLink link(model, p, home());
  std::string err;
  REQUIRE(cr10::hal::activate_and_wait(link, err));
  RobotFeedback fb;
  int ok = 0;
  cr10::test::AllocationScope scope;
  for (int k = 0; k < 2000; ++k) {
    JointArray t = home();
    t[0] += 0.2 * std::sin(0.005 * k);
    ok += link.read(k * kTickNs, fb) == DeviceStatus::kOk ? 1 : 0;
    ok += link.write(command(t, k * kTickNs, static_cast<std::uint64_t>(k))) == DeviceStatus::kOk
              ? 1
              : 0;
  }
  CHECK(scope.allocations() == 0U);
  CHECK(ok == 4000);
}
