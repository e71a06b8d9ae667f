// Joint limiter (speed, acceleration, jerk, position braking), controlled stop, workspace box.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>

#include "control/cr10_model.hpp"
#include "control/limits.hpp"

namespace {

using cr10::control::JointLimiter;
using cr10::control::JointLimits;
using cr10::control::kJoints;
using cr10::control::kLimitAccel;
using cr10::control::kLimitInputRejected;
using cr10::control::kLimitJointSpeed;
using cr10::control::kLimitPosition;
using cr10::control::kLimitWorkspace;
using cr10::control::kWorkspacePullBack_per_s;
using cr10::control::kWorkspacePullBackMax_mps;
using cr10::control::limit_to_workspace;
using cr10::control::tcp_braking;
using cr10::control::TcpBraking;
using cr10::control::Vec3;
using cr10::control::Vec6;
using cr10::control::WorkspaceBox;

constexpr double kDt = 0.008;
constexpr double kSlack = 1e-9;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// Distinct limits per joint so that a mixed-up index shows.
JointLimits test_limits() {
  JointLimits l;
  l.q_min_rad << -3.14, -2.0, -2.861, -1.0, -3.14, -0.5;
  l.q_max_rad << 3.14, 1.5, 2.861, 2.0, 3.14, 0.5;
  l.qd_max_radps << 1.0, 0.8, 1.2, 1.5, 1.5, 2.0;
  l.qdd_max_radps2 << 2.0, 1.5, 2.5, 4.0, 4.0, 6.0;
  l.qddd_max_radps3 << 20.0, 15.0, 25.0, 40.0, 40.0, 60.0;
  return l;
}

// The same rates with position limits far away, for the free-space cases.
JointLimits free_limits() {
  JointLimits l = test_limits();
  l.q_min_rad = Vec6::Constant(-100.0);
  l.q_max_rad = Vec6::Constant(100.0);
  return l;
}

struct Checker {
  const JointLimits& l;
  Vec6 q_prev;
  Vec6 qd_prev;
  int violations = 0;

  void check(const JointLimiter& lim, double dt) {
    for (int i = 0; i < kJoints; ++i) {
      const double q = lim.q_cmd_rad()(i);
      const double qd = lim.qd_cmd_radps()(i);
      const double qdd = (qd - qd_prev(i)) / dt;
      const bool bad = !std::isfinite(q) || q > l.q_max_rad(i) + kSlack ||
                       q < l.q_min_rad(i) - kSlack || std::abs(qd) > l.qd_max_radps(i) + kSlack ||
                       std::abs(qdd) > l.qdd_max_radps2(i) + kSlack ||
                       std::abs(lim.qdd_cmd_radps2()(i)) > l.qdd_max_radps2(i) + kSlack ||
                       std::abs(q - q_prev(i) - qd * dt) > 1e-12;
      if (bad) {
        ++violations;
        if (violations < 5) {
          UNSCOPED_INFO("joint " << i << " q " << q << " qd " << qd << " qdd " << qdd);
        }
      }
    }
    q_prev = lim.q_cmd_rad();
    qd_prev = lim.qd_cmd_radps();
  }
};

}  // namespace

TEST_CASE("random command sequences never exceed position, speed or acceleration limits",
          "[limits][property]") {
  const JointLimits l = test_limits();
  std::mt19937_64 rng(0xC0FFEEULL);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  std::uniform_real_distribution<double> usym(-1.0, 1.0);
  JointLimiter lim(l);
  int violations = 0;
  long ticks = 0;
  // 1e5 sequences (> 1e6 steps) in the optimized build, a tenth where the code runs slowly.
  constexpr int kSequences = CR10_SLOW_BUILD ? 10000 : 100000;
  for (int seq = 0; seq < kSequences; ++seq) {
    // Start near a limit (or anywhere), at rest or at a speed that can still brake.
    Vec6 q0;
    for (int i = 0; i < kJoints; ++i) {
      const double span = l.q_max_rad(i) - l.q_min_rad(i);
      const double r = u01(rng);
      if (r < 0.4) {
        q0(i) = l.q_max_rad(i) - 0.05 * span * u01(rng);
      } else if (r < 0.8) {
        q0(i) = l.q_min_rad(i) + 0.05 * span * u01(rng);
      } else {
        q0(i) = l.q_min_rad(i) + span * u01(rng);
      }
    }
    lim.reset(q0);
    const double dt = u01(rng) < 0.5 ? kDt : 0.001 + 0.03 * u01(rng);
    Checker c{l, q0, Vec6::Zero()};
    const int n = 5 + static_cast<int>(40 * u01(rng));
    for (int k = 0; k < n; ++k) {
      Vec6 qd;
      const double kind = u01(rng);
      for (int i = 0; i < kJoints; ++i) {
        qd(i) = usym(rng) * (kind < 0.3 ? 1e6 : (kind < 0.6 ? 3.0 : 0.5));
      }
      if (u01(rng) < 0.02) {
        qd(static_cast<int>(u01(rng) * 5.99)) = kNan;
      }
      if (u01(rng) < 0.1) {
        (void)lim.step_stop(dt);
      } else {
        (void)lim.step(qd, dt);
      }
      c.check(lim, dt);
      ++ticks;
    }
    violations += c.violations;
  }
  CHECK(violations == 0);
  CHECK(ticks > 10L * kSequences);
}

TEST_CASE("from full speed toward a limit the joint stops before it", "[limits]") {
  const JointLimits l = test_limits();
  for (int i = 0; i < kJoints; ++i) {
    for (const double dir : {1.0, -1.0}) {
      INFO("joint " << i << " direction " << dir);
      JointLimiter lim(l);
      // Start at the opposite limit so that even the short joint 5 gets up to speed.
      Vec6 q0 = 0.5 * (l.q_min_rad + l.q_max_rad);
      q0(i) = dir > 0 ? l.q_min_rad(i) : l.q_max_rad(i);
      lim.reset(q0);
      Vec6 qd = Vec6::Zero();
      qd(i) = dir * 10.0 * l.qd_max_radps(i);
      const double limit = dir > 0 ? l.q_max_rad(i) : l.q_min_rad(i);
      double peak = 0.0;
      bool arrived = false;
      int k = 0;
      for (; k < 5000 && !arrived; ++k) {
        (void)lim.step(qd, kDt);
        peak = std::max(peak, std::abs(lim.qd_cmd_radps()(i)));
        REQUIRE(dir * (lim.q_cmd_rad()(i) - limit) <= kSlack);
        arrived = lim.stopped() && std::abs(lim.q_cmd_rad()(i) - limit) < 1e-9;
      }
      CHECK(arrived);  // it does get there, in bounded time
      CHECK(k * kDt < 10.0);
      CHECK(peak == Approx(l.qd_max_radps(i)));
      // Pushing on at the limit keeps it there without chatter.
      for (int n = 0; n < 100; ++n) {
        (void)lim.step(qd, kDt);
        CHECK(std::abs(lim.qd_cmd_radps()(i)) < 1e-6);
      }
    }
  }
}

TEST_CASE("moving away from a limit is always allowed", "[limits]") {
  const JointLimits l = test_limits();
  JointLimiter lim(l);
  // Every joint sits exactly on its upper limit (joint 0 even slightly beyond, as after a reset
  // from a measured state).
  Vec6 q0 = l.q_max_rad;
  q0(0) += 0.01;
  lim.reset(q0);
  Vec6 toward = l.qd_max_radps;
  std::uint32_t flags = lim.step(toward, kDt);
  CHECK((flags & kLimitPosition) != 0);
  CHECK(lim.qd_cmd_radps().isZero());
  CHECK(lim.q_cmd_rad() == q0);
  const Vec6 away = -0.5 * l.qd_max_radps;
  for (int k = 0; k < 80; ++k) {
    (void)lim.step(away, kDt);
  }
  for (int i = 0; i < kJoints; ++i) {
    CHECK(lim.qd_cmd_radps()(i) == Approx(away(i)));
    CHECK(lim.q_cmd_rad()(i) < q0(i) - 0.1);
  }
}

TEST_CASE("speed scaling keeps the direction of the joint motion", "[limits]") {
  const JointLimits l = free_limits();
  JointLimiter lim(l);
  lim.reset(Vec6::Zero());
  Vec6 want;
  want << 3.0, -1.0, 0.5, 0.0, 2.0, -0.7;
  std::uint32_t flags = 0;
  for (int k = 0; k < 400; ++k) {
    flags |= lim.step(want, kDt);
  }
  CHECK((flags & kLimitJointSpeed) != 0);
  const Vec6 qd = lim.qd_cmd_radps();
  CHECK(qd(0) == Approx(1.0));  // joint 0 is the binding one: 3.0 -> 1.0
  CHECK((qd - want / 3.0).norm() < 1e-9);
}

TEST_CASE("acceleration and jerk are limited in free space and the change keeps its direction",
          "[limits]") {
  const JointLimits l = free_limits();
  JointLimiter lim(l);
  lim.reset(Vec6::Zero());
  Vec6 want;
  want << 0.8, -0.4, 0.2, 0.6, -0.1, 0.3;
  Vec6 a_prev = Vec6::Zero();
  std::uint32_t flags = 0;
  for (int k = 0; k < 300; ++k) {
    flags |= lim.step(want, kDt);
    const Vec6& qd = lim.qd_cmd_radps();
    const Vec6& a = lim.qdd_cmd_radps2();
    for (int i = 0; i < kJoints; ++i) {
      CHECK(std::abs(a(i)) <= l.qdd_max_radps2(i) + kSlack);
      CHECK(std::abs(a(i) - a_prev(i)) <= l.qddd_max_radps3(i) * kDt + kSlack);
    }
    // From rest toward a constant target, all joints move in proportion (straight joint path).
    CHECK((qd - want * (qd.dot(want) / want.squaredNorm())).norm() < 1e-9);
    a_prev = a;
  }
  CHECK((flags & kLimitAccel) != 0);
  CHECK((lim.qd_cmd_radps() - want).norm() < 1e-9);
}

TEST_CASE("controlled stop decelerates along the path within the limits", "[limits]") {
  const JointLimits l = free_limits();
  JointLimiter lim(l);
  lim.reset(Vec6::Zero());
  Vec6 want;
  want << 0.7, -0.5, 0.9, 1.0, -1.2, 0.4;
  for (int k = 0; k < 300; ++k) {
    (void)lim.step(want, kDt);
  }
  const Vec6 dir = lim.qd_cmd_radps().normalized();
  double speed_prev = lim.qd_cmd_radps().norm();
  Vec6 a_prev = lim.qdd_cmd_radps2();
  int k = 0;
  for (; k < 2000 && !lim.stopped(); ++k) {
    (void)lim.step_stop(kDt);
    const Vec6& qd = lim.qd_cmd_radps();
    CHECK(qd.norm() <= speed_prev + 1e-12);         // never speeds up
    CHECK((qd - dir * qd.dot(dir)).norm() < 1e-9);  // stays on the path
    for (int i = 0; i < kJoints; ++i) {
      CHECK(std::abs(lim.qdd_cmd_radps2()(i)) <= l.qdd_max_radps2(i) + kSlack);
      CHECK(std::abs(lim.qdd_cmd_radps2()(i) - a_prev(i)) <= l.qddd_max_radps3(i) * kDt + kSlack);
    }
    speed_prev = qd.norm();
    a_prev = lim.qdd_cmd_radps2();
  }
  CHECK(lim.stopped());
  // Joint 2 binds (0.9 rad/s at 2.5 rad/s^2: 0.36 s at full deceleration), plus the jerk ramp
  // (about 0.1 s) and the ease-out.
  CHECK(k * kDt < 1.2);
  CHECK(k * kDt > 0.3);
}

TEST_CASE("non-finite desired speed gives zero desired speed and a flag", "[limits]") {
  const JointLimits l = test_limits();
  JointLimiter lim(l);
  lim.reset(Vec6::Zero());
  Vec6 want = Vec6::Constant(0.5);
  for (int k = 0; k < 100; ++k) {
    (void)lim.step(want, kDt);
  }
  want(2) = kNan;
  const std::uint32_t flags = lim.step(want, kDt);
  CHECK((flags & kLimitInputRejected) != 0);
  // Decelerating toward zero on every joint.
  for (int i = 0; i < kJoints; ++i) {
    CHECK(lim.qd_cmd_radps()(i) < 0.5);
  }
  CHECK(lim.step(want, kNan) == kLimitInputRejected);
  CHECK(lim.step(Vec6::Zero(), -kDt) == kLimitInputRejected);
  CHECK(lim.step_stop(1.0) == kLimitInputRejected);
  Vec6 q_nan = Vec6::Zero();
  q_nan(0) = kNan;
  lim.reset(q_nan, Vec6::Constant(kNan));
  CHECK(lim.q_cmd_rad().allFinite());
  CHECK(lim.stopped());
}

TEST_CASE("default CR10 limits: reset at the MoveIt home pose and hold still", "[limits]") {
  const auto model = cr10::control::default_cr10_model();
  JointLimiter lim(model.limits);
  Vec6 home;
  home << 0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0;
  lim.reset(home);
  for (int k = 0; k < 10; ++k) {
    CHECK(lim.step(Vec6::Zero(), kDt) == 0U);
  }
  CHECK(lim.q_cmd_rad() == home);
}

TEST_CASE("workspace box: pushing out near a face is removed, moving back in is allowed",
          "[limits][workspace]") {
  WorkspaceBox box;
  box.min_m = Vec3(0.2, -0.6, 0.1);
  box.max_m = Vec3(1.0, 0.6, 1.2);
  box.margin_m = 0.02;
  REQUIRE(box.validate() == nullptr);
  const TcpBraking brake{1.0, 1e6};

  // Well inside: untouched.
  Vec3 v(0.2, -0.1, 0.05);
  CHECK(limit_to_workspace(Vec3(0.6, 0.0, 0.6), v, box, brake, kDt) == 0U);
  CHECK(v == Vec3(0.2, -0.1, 0.05));

  // Beyond the +x stop plane (0.98) by 10 mm: outward x replaced by the pull-back
  // min(2/s * 0.01 m, 0.02 m/s) inward, y kept; a faster motion back in is kept.
  v = Vec3(0.3, 0.1, 0.0);
  CHECK(limit_to_workspace(Vec3(0.99, 0.0, 0.6), v, box, brake, kDt) == kLimitWorkspace);
  CHECK(v.x() == Approx(-std::min(kWorkspacePullBack_per_s * 0.01, kWorkspacePullBackMax_mps)));
  CHECK(v.y() == 0.1);
  v = Vec3(-0.3, 0.0, 0.0);
  CHECK(limit_to_workspace(Vec3(0.99, 0.0, 0.6), v, box, brake, kDt) == 0U);
  CHECK(v.x() == -0.3);
  // Outside the box entirely (e.g. started there): back in at the capped pull-back speed.
  v = Vec3(0.1, -0.1, 0.1);
  (void)limit_to_workspace(Vec3(1.1, -0.7, 0.6), v, box, brake, kDt);
  CHECK(v.x() == Approx(-kWorkspacePullBackMax_mps));
  CHECK(v.y() == Approx(kWorkspacePullBackMax_mps));
  CHECK(v.z() == 0.1);
  // Inside, approaching: the closed form v = sqrt(c^2 + 2 a d) - c, c = a (dt + a / 2j).
  const TcpBraking slow{0.65, 6.5};
  v = Vec3(1.0, 0.0, 0.0);
  const double d = 0.98 - 0.9;
  const double aa = slow.accel_mps2;
  const double jj = slow.jerk_mps3;
  const double c = aa * (kDt + 2.0 * aa / jj);
  const double ramp = aa * aa * aa / (jj * jj);
  CHECK(limit_to_workspace(Vec3(0.9, 0.0, 0.6), v, box, slow, kDt) == kLimitWorkspace);
  CHECK(v.x() == Approx(std::sqrt(c * c + 2.0 * aa * (d - ramp)) - c).epsilon(1e-12));
  // Closer than the ramp distance: nothing toward the face.
  v = Vec3(1.0, 0.0, 0.0);
  CHECK(limit_to_workspace(Vec3(0.98 - 0.5 * ramp, 0.0, 0.6), v, box, slow, kDt) ==
        kLimitWorkspace);
  CHECK(v.x() == 0.0);

  // Invalid input.
  const Vec3 p(0.5, 0.0, 0.6);
  v = Vec3(kNan, 0.0, 0.0);
  CHECK(limit_to_workspace(p, v, box, brake, kDt) == kLimitInputRejected);
  CHECK(v.isZero());
  for (const TcpBraking bad : {TcpBraking{0.0, 1.0}, TcpBraking{1.0, 0.0}, TcpBraking{kNan, 1.0}}) {
    v = Vec3(0.1, 0.0, 0.0);
    CHECK(limit_to_workspace(p, v, box, bad, kDt) == kLimitInputRejected);
    CHECK(v.isZero());
  }
  for (const double dt : {0.0, -kDt, 0.2, kNan}) {
    v = Vec3(0.1, 0.0, 0.0);
    CHECK(limit_to_workspace(p, v, box, brake, dt) == kLimitInputRejected);
  }
  box.margin_m = 0.7;
  CHECK(box.validate() != nullptr);
}

TEST_CASE("workspace box: a follower that brakes at a and builds it up at j never passes the plane",
          "[limits][workspace][property]") {
  // A 1-D stand-in for the joints behind the box: its speed follows the limited command with at
  // most a of deceleration, reached at most at j (the capability tcp_braking reports), one tick
  // late (the command acts on the next integration). Seeded starts, speeds and capabilities.
  WorkspaceBox box;
  box.min_m = Vec3(-1.1, -1.1, -0.5);
  box.max_m = Vec3(1.1, 1.1, 1.5);
  box.margin_m = 0.02;
  const double plane = box.max_m.x() - box.margin_m;
  std::mt19937_64 rng(0xB0C5ULL);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  double worst = -1.0;
  for (int trial = 0; trial < 2000; ++trial) {
    // j >= 10 a: tcp_braking's j over its a is at least the smallest joint jerk-to-acceleration
    // ratio (20 / 2 = 10 /s for the CR10's teleoperation limits).
    const double a = 0.2 + 1.8 * u01(rng);
    const TcpBraking b{a, a * (10.0 + 30.0 * u01(rng))};
    double v = 0.05 + 0.45 * u01(rng);  // cruising toward the face
    // A start from which a stop is possible at all: beyond the braking distance of the law.
    const double reach = v * kDt + v * 2.0 * b.accel_mps2 / b.jerk_mps3 +
                         v * v / (2.0 * b.accel_mps2) +
                         std::pow(b.accel_mps2, 3) / (b.jerk_mps3 * b.jerk_mps3);
    double x = plane - reach - 0.01 - 0.5 * u01(rng);
    double acc = 0.0;
    for (int k = 0; k < 3000; ++k) {
      Vec3 cmd(0.5, 0.0, 0.0);  // the operator pushes on
      (void)limit_to_workspace(Vec3(x, 0.0, 0.6), cmd, box, b, kDt);
      // The follower: acceleration toward the command, within a and its rate within j.
      const double acc_want = std::clamp((cmd.x() - v) / kDt, -b.accel_mps2, b.accel_mps2);
      acc = std::clamp(acc_want, acc - b.jerk_mps3 * kDt, acc + b.jerk_mps3 * kDt);
      if ((cmd.x() - v) * acc < 0.0 && std::abs(cmd.x() - v) < std::abs(acc) * kDt) {
        acc = (cmd.x() - v) / kDt;  // reaches the command within the tick
      }
      v += acc * kDt;
      x += v * kDt;
      worst = std::max(worst, x - plane);
    }
    // It does get to the face: it stops where the law allows nothing more (d <= a³/j²).
    CHECK(x > plane - std::pow(b.accel_mps2, 3) / (b.jerk_mps3 * b.jerk_mps3) - 1e-3);
  }
  INFO("worst excursion past the stop plane " << worst << " m");
  CHECK(worst <= 1e-9);
}

TEST_CASE("tcp_braking: the joint limits over the joint rates per metre, capped", "[limits]") {
  const JointLimits l = test_limits();
  // 0.5 m/s of TCP speed from J2 at 0.5 rad/s and J3 at 1 rad/s: r = (0, 1, 2, 0, 0, 0) rad/m.
  Vec6 qd;
  qd << 0.0, 0.5, 1.0, 0.0, 0.0, 0.0;
  TcpBraking b = tcp_braking(qd, 0.5, l, 10.0);
  CHECK(b.accel_mps2 == Approx(std::min(l.qdd_max_radps2(1) / 1.0, l.qdd_max_radps2(2) / 2.0)));
  CHECK(b.jerk_mps3 == Approx(std::min(l.qddd_max_radps3(1) / 1.0, l.qddd_max_radps3(2) / 2.0)));
  // The cap wins when the joints could brake harder.
  b = tcp_braking(qd, 0.5, l, 0.5);
  CHECK(b.accel_mps2 == 0.5);
  // No motion, or a non-finite rate: the cap and 20x the cap for the jerk.
  for (const double v : {0.0, 1e-4, kNan}) {
    b = tcp_braking(qd, v, l, 0.8);
    CHECK(b.accel_mps2 == 0.8);
    CHECK(b.jerk_mps3 == Approx(16.0));
  }
}

namespace {

// Smooth joint speeds v_i(t) = A_i cos(w_i t) + B_i sin(2 w_i t) / 2 with seeded amplitudes and
// rates. At t = 0 the acceleration is B_i·w_i, so the caller chooses B = 0 to start on a state
// that reset() can represent (q̈ = 0).
struct SmoothJointMotion {
  Vec6 amp_a;
  Vec6 amp_b;
  Vec6 w_radps;

  Vec6 qd(double t) const {
    Vec6 v;
    for (int i = 0; i < kJoints; ++i) {
      v(i) = amp_a(i) * std::cos(w_radps(i) * t) + 0.5 * amp_b(i) * std::sin(2.0 * w_radps(i) * t);
    }
    return v;
  }
};

SmoothJointMotion random_smooth_motion(std::mt19937_64& rng, bool start_accel) {
  // |v| <= 0.45 rad/s, |a| <= (0.35 + 0.2)·2.5 = 1.4 rad/s², |jerk| <= (0.35 + 0.4)·6.25 =
  // 4.7 rad/s³: inside the test limits (>= 0.8, 1.5, 15) and the CR10 teleoperation limits
  // (1, 2, 20).
  std::uniform_real_distribution<double> amp(0.1, 0.35);
  std::uniform_real_distribution<double> amp_b(0.1, 0.2);
  std::uniform_real_distribution<double> w(1.0, 2.5);
  SmoothJointMotion m;
  for (int i = 0; i < kJoints; ++i) {
    m.amp_a(i) = amp(rng);
    m.amp_b(i) = start_accel ? amp_b(rng) : 0.0;
    m.w_radps(i) = w(rng);
  }
  return m;
}

}  // namespace

TEST_CASE("a smooth joint motion inside every limit passes through bit-exactly, no flag",
          "[limits][transparent]") {
  const JointLimits limits[] = {free_limits(), cr10::control::default_cr10_model().limits};
  std::mt19937_64 rng(0x5EEDULL);
  for (const JointLimits& l : limits) {
    for (const double dt : {kDt, 0.001, 0.02}) {
      for (int trial = 0; trial < 5; ++trial) {
        INFO("dt " << dt << " trial " << trial);
        const SmoothJointMotion m = random_smooth_motion(rng, false);
        JointLimiter lim(l);
        Vec6 q0;
        q0 << 0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0;
        lim.reset(q0, m.qd(0.0));
        Vec6 q = q0;
        int flagged = 0;
        int changed = 0;
        const int n = static_cast<int>(10.0 / dt);
        for (int k = 1; k <= n; ++k) {
          const Vec6 want = m.qd(k * dt);
          flagged += lim.step(want, dt) != 0U ? 1 : 0;
          changed += lim.qd_cmd_radps() == want ? 0 : 1;  // bit-exact comparison
          q += want * dt;
        }
        CHECK(flagged == 0);
        CHECK(changed == 0);
        CHECK((lim.q_cmd_rad() - q).norm() == 0.0);
      }
    }
  }
}

TEST_CASE("after a start that needs too much jerk, the limiter catches up and is transparent",
          "[limits][transparent]") {
  const JointLimits l = free_limits();
  std::mt19937_64 rng(77);
  for (int trial = 0; trial < 10; ++trial) {
    // Starting at rest on a motion that is already accelerating: the first ticks are limited.
    const SmoothJointMotion m = random_smooth_motion(rng, true);
    JointLimiter lim(l);
    lim.reset(Vec6::Zero(), m.qd(0.0));
    int last_flagged = -1;
    int inexact_unflagged = 0;
    const int n = 1000;
    for (int k = 1; k <= n; ++k) {
      const Vec6 want = m.qd(k * kDt);
      const std::uint32_t flags = lim.step(want, kDt);
      if (k == 1) {
        CHECK((flags & cr10::control::kLimitJerk) != 0U);
      }
      if (flags != 0U) {
        last_flagged = k;
      } else if (lim.qd_cmd_radps() != want) {
        ++inexact_unflagged;
      }
    }
    CHECK(last_flagged > 0);
    CHECK(last_flagged * kDt < 0.5);  // caught up within half a second, exact from then on
    CHECK(inexact_unflagged == 0);    // a tick without a flag is always the desired speed
  }
}

TEST_CASE("a speed step needing more than the acceleration limit is limited and flagged",
          "[limits]") {
  const JointLimits l = free_limits();
  JointLimiter lim(l);
  Vec6 cruise;
  cruise << 0.2, -0.1, 0.3, 0.0, 0.5, -0.4;
  lim.reset(Vec6::Zero(), cruise);
  REQUIRE(lim.step(cruise, kDt) == 0U);
  // +0.6 rad/s on joint 0 within one tick: 75 rad/s² against 2 rad/s².
  Vec6 want = cruise;
  want(0) += 0.6;
  std::uint32_t all = 0;
  int k = 0;
  Vec6 a_prev = lim.qdd_cmd_radps2();
  for (; k < 200; ++k) {
    const std::uint32_t flags = lim.step(want, kDt);
    all |= flags;
    const Vec6& a = lim.qdd_cmd_radps2();
    for (int i = 0; i < kJoints; ++i) {
      CHECK(std::abs(a(i)) <= l.qdd_max_radps2(i) + kSlack);
      CHECK(std::abs(a(i) - a_prev(i)) <= l.qddd_max_radps3(i) * kDt + kSlack);
    }
    a_prev = a;
    if (k == 0) {
      CHECK(flags != 0U);
      CHECK(lim.qd_cmd_radps()(0) < want(0));
    }
    if (flags == 0U) {
      break;
    }
  }
  CHECK((all & kLimitAccel) != 0U);
  CHECK((all & cr10::control::kLimitJerk) != 0U);
  // 0.6 rad/s at 2 rad/s² takes at least 0.3 s; with the jerk ramps about 0.4 s.
  CHECK(k * kDt > 0.3);
  CHECK(k * kDt < 0.6);
  CHECK(lim.qd_cmd_radps() == want);
  // Only the joint that was asked to change did: the change kept its direction.
  for (int i = 1; i < kJoints; ++i) {
    CHECK(lim.qd_cmd_radps()(i) == cruise(i));
  }
}

TEST_CASE("the final approach to a joint limit is prompt, monotone and jerk-limited", "[limits]") {
  const JointLimits l = test_limits();
  for (int i = 0; i < kJoints; ++i) {
    for (const double dir : {1.0, -1.0}) {
      INFO("joint " << i << " direction " << dir);
      JointLimiter lim(l);
      Vec6 q0 = 0.5 * (l.q_min_rad + l.q_max_rad);
      q0(i) = dir > 0 ? l.q_min_rad(i) : l.q_max_rad(i);
      lim.reset(q0);
      Vec6 qd = Vec6::Zero();
      qd(i) = dir * 10.0 * l.qd_max_radps(i);
      const double limit = dir > 0 ? l.q_max_rad(i) : l.q_min_rad(i);
      int k_near = -1;
      int k_arrived = -1;
      double speed_prev = 0.0;
      double a_prev = 0.0;
      int speed_rises = 0;
      double jerk_max = 0.0;
      for (int k = 0; k < 3000 && k_arrived < 0; ++k) {
        (void)lim.step(qd, kDt);
        const double d = dir * (limit - lim.q_cmd_rad()(i));
        const double speed = dir * lim.qd_cmd_radps()(i);
        const double a = lim.qdd_cmd_radps2()(i);
        if (k_near < 0 && d < 0.01) {
          k_near = k;
        }
        if (k_near >= 0) {
          speed_rises += speed > speed_prev ? 1 : 0;
          jerk_max = std::max(jerk_max, std::abs(a - a_prev) / kDt);
        }
        if (lim.qd_cmd_radps().isZero() && d < 1e-9) {
          k_arrived = k;
        }
        speed_prev = speed;
        a_prev = a;
      }
      REQUIRE(k_near >= 0);
      REQUIRE(k_arrived >= 0);
      // The eased stop from the speed at 10 mrad takes about 0.1-0.2 s; no creeping at the end.
      CHECK((k_arrived - k_near) * kDt < 0.3);
      CHECK(speed_rises == 0);
      CHECK(jerk_max <= l.qddd_max_radps3(i) * (1.0 + 1e-9));
    }
  }
}

TEST_CASE("a controlled stop from any motion reaches exactly zero speed in bounded time",
          "[limits]") {
  const JointLimits l = free_limits();
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    JointLimiter lim(l);
    lim.reset(Vec6::Zero());
    Vec6 want;
    for (int i = 0; i < kJoints; ++i) {
      want(i) = u(rng) * l.qd_max_radps(i);
    }
    // Stop at a random moment of the speed-up, often while still accelerating.
    const int run = 1 + static_cast<int>(100 * (0.5 + 0.5 * u(rng)));
    for (int k = 0; k < run; ++k) {
      (void)lim.step(want, kDt);
    }
    Vec6 qd_prev = lim.qd_cmd_radps();
    int k = 0;
    for (; k < 1000 && !lim.qd_cmd_radps().isZero(); ++k) {
      (void)lim.step_stop(kDt);
      for (int i = 0; i < kJoints; ++i) {
        CHECK(std::abs(lim.qd_cmd_radps()(i)) <= std::abs(qd_prev(i)));
        CHECK(std::abs(lim.qdd_cmd_radps2()(i)) <= l.qdd_max_radps2(i) + kSlack);
      }
      qd_prev = lim.qd_cmd_radps();
    }
    CHECK(lim.qd_cmd_radps().isZero());
    CHECK(lim.stopped());
    CHECK(k * kDt < 1.5);
  }
}
