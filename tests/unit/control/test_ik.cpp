// Damped least squares IK, adaptive damping near singularities, and the planar task twist.
#include <catch2/catch.hpp>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>

#include "alloc_counter.hpp"
#include "control/ik.hpp"
#include "control/kinematics.hpp"
#include "control/limits.hpp"

namespace {

using cr10::control::default_cr10_model;
using cr10::control::dls_adaptive;
using cr10::control::dls_lambda;
using cr10::control::dls_solve;
using cr10::control::dls_solve_svd;
using cr10::control::DlsParams;
using cr10::control::DlsResult;
using cr10::control::DlsSolver;
using cr10::control::JointLimiter;
using cr10::control::kJoints;
using cr10::control::Mat6;
using cr10::control::planar_task_twist;
using cr10::control::PlanarTaskParams;
using cr10::control::Pose;
using cr10::control::Vec3;
using cr10::control::Vec6;

constexpr double kDt = 0.008;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

Vec6 random_vec(std::mt19937_64& rng, double lo, double hi) {
  std::uniform_real_distribution<double> d(lo, hi);
  Vec6 v;
  for (int i = 0; i < kJoints; ++i) {
    v(i) = d(rng);
  }
  return v;
}

Mat6 random_mat(std::mt19937_64& rng) {
  Mat6 m;
  for (int c = 0; c < kJoints; ++c) {
    m.col(c) = random_vec(rng, -1.0, 1.0);
  }
  return m;
}

double sigma_min(const Mat6& j) {
  const Eigen::JacobiSVD<Mat6> svd(j);
  return svd.singularValues()(5);
}

Vec6 closed_form(const Mat6& j, const Vec6& twist, double lambda) {
  const Mat6 a = j * j.transpose() + lambda * lambda * Mat6::Identity();
  return j.transpose() * (a.inverse() * twist);
}

// A configuration on the shoulder singularity: the wrist point (Link5 origin) in the plane that
// contains the joint-1 axis and is parallel to the joint-2 axis (the CR10 analogue of "wrist
// centre on the joint-1 axis", the 0.191 m lateral offset being along joint 2). Found by
// bisection on q3.
Vec6 shoulder_singular_q() {
  const auto model = default_cr10_model();
  Vec6 q;
  q << 0.3, -0.6, 1.0, -0.4, 0.9, 0.2;
  auto radial = [&](double q3) {
    Vec6 qq = q;
    qq(2) = q3;
    std::array<Pose, kJoints> f;
    cr10::control::link_frames(model, qq, f);
    const Vec3 axis2 = f[1].linear().col(2);
    const Vec3 radial_dir = axis2.cross(Vec3::UnitZ()).normalized();
    return f[4].translation().dot(radial_dir);
  };
  double lo = 0.9;
  double hi = 1.5;
  REQUIRE(radial(lo) * radial(hi) < 0.0);
  for (int k = 0; k < 200; ++k) {
    const double mid = 0.5 * (lo + hi);
    if (radial(lo) * radial(mid) <= 0.0) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  q(2) = 0.5 * (lo + hi);
  return q;
}

Vec6 wrist_singular_q() {
  Vec6 q;
  q << 0.2, -0.4, -1.2, 0.3, 0.0, 0.5;
  return q;
}

Vec6 elbow_singular_q() {
  Vec6 q;
  q << -0.3, -0.5, 0.0, 0.6, 1.1, -0.2;
  return q;
}

}  // namespace

TEST_CASE("DLS equals its closed formula and the SVD variant", "[ik]") {
  std::mt19937_64 rng(20240611);
  const auto model = default_cr10_model();
  for (int trial = 0; trial < 500; ++trial) {
    const Mat6 j = trial % 2 == 0 ? cr10::control::tcp_jacobian(model, random_vec(rng, -3.0, 3.0))
                                  : random_mat(rng);
    const Vec6 twist = random_vec(rng, -0.5, 0.5);
    std::uniform_real_distribution<double> ld(1e-3, 0.2);
    const double lambda = ld(rng);
    const Vec6 expected = closed_form(j, twist, lambda);
    const double tol = 1e-9 * (1.0 + expected.norm());
    CHECK((dls_solve(j, twist, lambda) - expected).norm() < tol);
    CHECK((dls_solve_svd(j, twist, lambda) - expected).norm() < tol);
  }
}

TEST_CASE("DLS with a well-conditioned Jacobian and no damping inverts it", "[ik]") {
  std::mt19937_64 rng(7);
  const auto model = default_cr10_model();
  Vec6 q;
  q << 0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0;  // MoveIt "home" of the Dobot package
  const Mat6 j = cr10::control::tcp_jacobian(model, q);
  const Vec6 qd = random_vec(rng, -0.5, 0.5);
  CHECK((dls_solve(j, j * qd, 0.0) - qd).norm() < 1e-9);
  const DlsResult r = dls_adaptive(j, j * qd, DlsParams{});
  REQUIRE(r.ok);
  CHECK(r.lambda == Approx(DlsParams{}.lambda_min));
  CHECK((r.qd - qd).norm() < 1e-3 * qd.norm());
}

TEST_CASE("DLS rejects non-finite input with a zero solution", "[ik]") {
  Mat6 j = Mat6::Identity();
  Vec6 twist = Vec6::Ones();
  CHECK(dls_solve(j, twist, kNan).isZero());
  twist(3) = kNan;
  CHECK(dls_solve(j, twist, 0.1).isZero());
  const DlsResult r = dls_adaptive(j, twist, DlsParams{});
  CHECK_FALSE(r.ok);
  CHECK(r.qd.isZero());
  j(2, 2) = std::numeric_limits<double>::infinity();
  CHECK_FALSE(dls_adaptive(j, Vec6::Ones(), DlsParams{}).ok);
  DlsParams bad;
  bad.lambda_max = -1.0;
  CHECK(bad.validate() != nullptr);
  CHECK_FALSE(dls_adaptive(Mat6::Identity(), Vec6::Ones(), bad).ok);
  CHECK(DlsParams{}.validate() == nullptr);
}

TEST_CASE("sigma_min estimate is an upper bound that is tight near singularities", "[ik]") {
  std::mt19937_64 rng(99);
  const auto model = default_cr10_model();
  const DlsParams p;
  int near = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    Vec6 q = random_vec(rng, -3.0, 3.0);
    if (trial % 3 == 0) {
      q(4) = random_vec(rng, -0.05, 0.05)(0);  // near the wrist singularity
    }
    const Mat6 j = cr10::control::tcp_jacobian(model, q);
    const double s = sigma_min(j);
    const DlsResult r = dls_adaptive(j, Vec6::Ones(), p);
    REQUIRE(r.ok);
    CHECK(r.sigma_min_estimate >= s - 1e-9);
    if (s < p.sigma_threshold) {
      ++near;
      CHECK(r.sigma_min_estimate <= s * 1.05 + 1e-6);
    }
    CHECK(r.manipulability == Approx(std::abs(j.determinant())).margin(1e-15));
  }
  CHECK(near > 100);
}

TEST_CASE("lambda rises smoothly and stays bounded as sigma_min goes to zero", "[ik]") {
  DlsParams p;
  p.lambda_min = 0.002;
  const int n = 20000;
  double prev = dls_lambda(2.0 * p.sigma_threshold, p);
  CHECK(prev == p.lambda_min);
  double max_step = 0.0;
  for (int k = n - 1; k >= 0; --k) {
    const double s = 2.0 * p.sigma_threshold * k / n;
    const double l = dls_lambda(s, p);
    CHECK(l >= p.lambda_min);
    CHECK(l <= p.lambda_max);
    CHECK(l >= prev - 1e-15);  // non-decreasing as sigma falls
    max_step = std::max(max_step, l - prev);
    prev = l;
  }
  CHECK(prev == Approx(p.lambda_max));
  // Lipschitz: |dλ/dσ| <= 2 λ_max/σ_th for this schedule; a jump would violate it.
  CHECK(max_step <= 2.0 * p.lambda_max / p.sigma_threshold * (2.0 * p.sigma_threshold / n));

  // Along a real joint path into the wrist singularity, λ changes continuously.
  const auto model = default_cr10_model();
  Vec6 q = wrist_singular_q();
  double last = -1.0;
  for (int k = 400; k >= -400; --k) {
    q(4) = 0.2 * k / 400.0;
    const DlsResult r = dls_adaptive(cr10::control::tcp_jacobian(model, q), Vec6::Ones(), p);
    REQUIRE(r.ok);
    if (last >= 0.0) {
      CHECK(std::abs(r.lambda - last) < 0.01 * p.lambda_max);
    }
    last = r.lambda;
  }
}

TEST_CASE("the three singular configurations are singular", "[ik]") {
  const auto model = default_cr10_model();
  CHECK(sigma_min(cr10::control::tcp_jacobian(model, wrist_singular_q())) < 1e-9);
  CHECK(sigma_min(cr10::control::tcp_jacobian(model, elbow_singular_q())) < 1e-9);
  // The bisection condition locates the shoulder singularity to within about 1e-7 rad.
  CHECK(sigma_min(cr10::control::tcp_jacobian(model, shoulder_singular_q())) < 1e-6);
}

TEST_CASE("joint speeds stay bounded through singularities and the arm can always leave", "[ik]") {
  const auto model = default_cr10_model();
  const DlsParams p;
  struct Case {
    const char* name;
    Vec6 q_sing;
    int joint;  // the joint whose motion crosses the singular surface
  };
  const Case cases[] = {{"wrist q5 = 0", wrist_singular_q(), 4},
                        {"elbow stretched q3 = 0", elbow_singular_q(), 2},
                        {"shoulder", shoulder_singular_q(), 2}};
  for (const Case& c : cases) {
    INFO(c.name);
    // Through: a constant Cartesian twist that, from 0.15 rad before the singular surface,
    // points across it.
    Vec6 q0 = c.q_sing;
    q0(c.joint) += 0.15;
    Vec6 e = Vec6::Zero();
    e(c.joint) = -0.3;
    const Vec6 twist = cr10::control::tcp_jacobian(model, q0) * e;
    JointLimiter lim(model.limits);
    lim.reset(q0);
    double min_sigma = 1e9;
    for (int k = 0; k < 250; ++k) {
      const Mat6 j = cr10::control::tcp_jacobian(model, lim.q_cmd_rad());
      const DlsResult r = dls_adaptive(j, twist, p);
      REQUIRE(r.ok);
      // Raw DLS gain is at most 1/(2λ) per unit twist.
      CHECK(r.qd.norm() <= twist.norm() / (2.0 * r.lambda) * (1.0 + 1e-9));
      (void)lim.step(r.qd, kDt);
      for (int i = 0; i < kJoints; ++i) {
        CHECK(std::abs(lim.qd_cmd_radps()(i)) <= model.limits.qd_max_radps(i) + 1e-9);
      }
      min_sigma = std::min(min_sigma, sigma_min(j));
    }
    CHECK(min_sigma < 0.02);  // the run did come close to the singularity

    // Leave: at the singular configuration itself, a twist that bends away produces motion in
    // the commanded direction, and the arm gets out of the singularity.
    Vec6 away = Vec6::Zero();
    away(c.joint) = 0.3;
    const Vec6 leave = cr10::control::tcp_jacobian(model, c.q_sing) * away;
    lim.reset(c.q_sing);
    for (int k = 0; k < 60; ++k) {
      const Mat6 j = cr10::control::tcp_jacobian(model, lim.q_cmd_rad());
      const DlsResult r = dls_adaptive(j, leave, p);
      REQUIRE(r.ok);
      (void)lim.step(r.qd, kDt);
      if (k == 0) {
        CHECK((j * r.qd).dot(leave) > 0.0);
      }
    }
    const Mat6 j_end = cr10::control::tcp_jacobian(model, lim.q_cmd_rad());
    CHECK(sigma_min(j_end) > 1e-3);
    CHECK((lim.q_cmd_rad() - c.q_sing).norm() > 0.05);
  }
}

TEST_CASE("planar task twist: with hold = commanded it is (vx, vy, 0, 0, 0, 0)", "[ik]") {
  std::mt19937_64 rng(3);
  const auto model = default_cr10_model();
  for (int trial = 0; trial < 100; ++trial) {
    const Pose pose = cr10::control::tcp_pose(model, random_vec(rng, -2.0, 2.0));
    const Vec6 v = random_vec(rng, -0.3, 0.3);
    const Vec6 t = planar_task_twist(pose, pose, v(0), v(1), PlanarTaskParams{});
    CHECK(t(0) == v(0));
    CHECK(t(1) == v(1));
    CHECK(t.tail<4>().norm() < 1e-9);
  }
}

TEST_CASE("planar task twist: z and orientation offsets are corrected back, capped", "[ik]") {
  PlanarTaskParams p;
  p.k_pos_per_s = 4.0;
  p.k_rot_per_s = 3.0;
  p.max_correction_mps = 0.03;
  p.max_correction_radps = 0.2;
  Pose hold = Pose::Identity();
  hold.translation() = Vec3(0.5, -0.2, 0.6);

  Pose cmd = hold;
  cmd.translation().z() += 0.002;  // 2 mm above: small correction, below the cap
  Vec6 t = planar_task_twist(cmd, hold, 0.1, 0.0, p);
  CHECK(t(2) == Approx(-4.0 * 0.002));
  CHECK(t(0) == 0.1);
  cmd.translation().z() = hold.translation().z() - 0.5;  // far below: capped, pointing up
  t = planar_task_twist(cmd, hold, 0.0, 0.0, p);
  CHECK(t(2) == Approx(p.max_correction_mps));

  // Orientation: the commanded tool is rotated by +0.01 rad about x; the correction is about -x.
  cmd = hold;
  cmd.linear() = Eigen::AngleAxisd(0.01, Vec3::UnitX()).toRotationMatrix() * hold.linear();
  t = planar_task_twist(cmd, hold, 0.0, 0.0, p);
  CHECK(t(3) == Approx(-0.03));
  CHECK(std::abs(t(4)) < 1e-12);
  cmd.linear() = Eigen::AngleAxisd(1.5, Vec3(1, 1, 0).normalized()).toRotationMatrix();
  t = planar_task_twist(cmd, hold, 0.0, 0.0, p);
  CHECK(t.tail<3>().norm() == Approx(p.max_correction_radps));
  CHECK(t.tail<3>().dot(Vec3(1, 1, 0)) < 0.0);

  // Closed loop on the pose alone: integrating the twist removes the error.
  cmd = hold;
  cmd.translation().z() += 0.05;
  cmd.linear() = Eigen::AngleAxisd(0.3, Vec3(0.2, -1, 0.4).normalized()).toRotationMatrix();
  for (int k = 0; k < 2000; ++k) {
    t = planar_task_twist(cmd, hold, 0.0, 0.0, p);
    cmd.translation() += t.head<3>() * kDt;
    const Vec3 w = t.tail<3>() * kDt;
    if (w.norm() > 0.0) {
      cmd.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * cmd.linear();
    }
  }
  CHECK(std::abs(cmd.translation().z() - hold.translation().z()) < 1e-6);
  CHECK(Eigen::AngleAxisd(cmd.linear() * hold.linear().transpose()).angle() < 1e-6);

  CHECK(planar_task_twist(cmd, hold, kNan, 0.0, p).isZero());
  p.k_pos_per_s = -1.0;
  CHECK(p.validate() != nullptr);
}

TEST_CASE("FK, Jacobian, DLS, planar task and limits allocate nothing per tick", "[ik][alloc]") {
  const auto model = default_cr10_model();
  JointLimiter lim(model.limits);
  Vec6 q0;
  q0 << 0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0;
  lim.reset(q0);
  Pose hold = cr10::control::tcp_pose(model, q0);
  cr10::control::WorkspaceBox box;
  std::uint32_t flags = 0;
  double sink = 0.0;
  DlsSolver solver;
  cr10::test::AllocationScope scope;
  for (int k = 0; k < 2000; ++k) {
    Pose pose;
    Mat6 j;
    cr10::control::tcp_pose_and_jacobian(model, lim.q_cmd_rad(), pose, j);
    Vec3 v(0.1 * std::cos(k * 0.01), 0.1 * std::sin(k * 0.01), 0.0);
    flags |= cr10::control::limit_to_workspace(
        pose.translation(), v, box,
        cr10::control::tcp_braking(lim.qd_cmd_radps(), (j.topRows<3>() * lim.qd_cmd_radps()).norm(),
                                   model.limits, 1.0),
        kDt);
    const Vec6 twist = planar_task_twist(pose, hold, v(0), v(1), PlanarTaskParams{});
    const DlsResult r =
        k % 2 == 0 ? solver.solve(j, twist, DlsParams{}) : dls_adaptive(j, twist, DlsParams{});
    flags |= k < 1500 ? lim.step(r.qd, kDt) : lim.step_stop(kDt);
    sink += r.lambda + cr10::control::forward_kinematics(model, lim.q_cmd_rad()).translation()(0);
  }
  CHECK(scope.allocations() == 0);
  CHECK(std::isfinite(sink));
  (void)flags;
}

TEST_CASE("warm-started DLS solver tracks sigma_min along paths into singularities", "[ik]") {
  const auto model = default_cr10_model();
  const DlsParams p;
  struct Case {
    const char* name;
    Vec6 q_sing;
    int joint;
  };
  const Case cases[] = {{"wrist q5 = 0", wrist_singular_q(), 4},
                        {"elbow stretched q3 = 0", elbow_singular_q(), 2},
                        {"shoulder", shoulder_singular_q(), 2}};
  std::mt19937_64 rng(31337);
  const Vec6 twist = random_vec(rng, -0.2, 0.2);
  for (const Case& c : cases) {
    INFO(c.name);
    DlsSolver solver;
    int near = 0;
    double max_lambda_step = 0.0;
    double last_lambda = -1.0;
    // 0.3 rad across the singular surface in 8 mrad steps (1 rad/s at 8 ms), with the other
    // joints drifting too, so that the least responsive direction turns.
    const Vec6 drift = random_vec(rng, -0.004, 0.004);
    Vec6 q = c.q_sing;
    q(c.joint) += 0.15;
    for (int k = 0; k < 38; ++k) {
      q(c.joint) -= 0.008;
      q += drift;
      const Mat6 j = cr10::control::tcp_jacobian(model, q);
      const double s = sigma_min(j);
      const DlsResult r = solver.solve(j, twist, p);
      REQUIRE(r.ok);
      CHECK(r.sigma_min_estimate >= s - 1e-9);
      if (s < p.sigma_threshold && k > 0) {
        ++near;
        CHECK(r.sigma_min_estimate <= s * 1.05 + 1e-6);
      }
      CHECK(r.lambda >= p.lambda_min);
      CHECK(r.lambda <= p.lambda_max);
      const Vec6 expected = closed_form(j, twist, std::max(r.lambda, 1e-6));
      CHECK((r.qd - expected).norm() <= 1e-8 * (1.0 + expected.norm()));
      const DlsResult cold = dls_adaptive(j, twist, p);
      CHECK(std::abs(r.lambda - cold.lambda) <= 0.05 * p.lambda_max);
      if (last_lambda >= 0.0) {
        max_lambda_step = std::max(max_lambda_step, std::abs(r.lambda - last_lambda));
      }
      last_lambda = r.lambda;
    }
    CHECK(near > 3);
    CHECK(max_lambda_step < 0.5 * p.lambda_max);
  }
}

TEST_CASE("warm-started DLS solver stays an upper bound on random joint paths", "[ik]") {
  const auto model = default_cr10_model();
  const DlsParams p;
  std::mt19937_64 rng(4711);
  int near = 0;
  int loose = 0;
  for (int path = 0; path < 40; ++path) {
    DlsSolver solver;
    Vec6 q = random_vec(rng, -3.0, 3.0);
    if (path % 2 == 0) {
      q(4) = 0.1;  // heads through the wrist singularity
    }
    const Vec6 qd = random_vec(rng, -0.5, 0.5);
    for (int k = 0; k < 100; ++k) {
      q += qd * kDt;
      if (path % 2 == 0) {
        q(4) -= 0.002;
      }
      const Mat6 j = cr10::control::tcp_jacobian(model, q);
      const double s = sigma_min(j);
      const DlsResult r = solver.solve(j, Vec6::Ones(), p);
      REQUIRE(r.ok);
      CHECK(r.sigma_min_estimate >= s - 1e-9);
      if (s < p.sigma_threshold) {
        ++near;
        loose += r.sigma_min_estimate > s * 1.05 + 1e-6 ? 1 : 0;
      }
    }
  }
  CHECK(near > 200);
  CHECK(loose <= near / 100);  // at most 1 % of the near-singular ticks over 5 %
  DlsSolver solver;
  CHECK_FALSE(solver.solve(Mat6::Identity(), Vec6::Constant(kNan), p).ok);
  solver.reset();
  CHECK(solver.solve(Mat6::Identity(), Vec6::Ones(), p).ok);
}

TEST_CASE("IK and limiter cost per tick", "[.bench]") {
  const auto model = default_cr10_model();
  Vec6 q;
  q << 0.0, 0.3296, -1.3436, -0.3643, 1.6134, 0.0;
  const Mat6 j = cr10::control::tcp_jacobian(model, q);
  const Mat6 j_sing = cr10::control::tcp_jacobian(model, wrist_singular_q());
  Vec6 twist;
  twist << 0.1, -0.05, 0.0, 0.0, 0.0, 0.0;
  JointLimiter lim(model.limits);
  lim.reset(q);
  DlsSolver solver;
  BENCHMARK("dls_solve (LDLT, fixed lambda)") {
    return dls_solve(j, twist, 0.01);
  };
  BENCHMARK("dls_adaptive (cold sigma_min estimate + LDL^T)") {
    return dls_adaptive(j, twist, DlsParams{});
  };
  BENCHMARK("DlsSolver::solve (warm sigma_min estimate + LDL^T)") {
    return solver.solve(j, twist, DlsParams{});
  };
  BENCHMARK("DlsSolver::solve at a singularity (second factorization)") {
    return solver.solve(j_sing, twist, DlsParams{});
  };
  BENCHMARK("dls_solve_svd (JacobiSVD)") {
    return dls_solve_svd(j, twist, 0.01);
  };
  BENCHMARK("JointLimiter::step") {
    return lim.step(0.3 * Vec6::Ones(), kDt);
  };
}

namespace {

// Median over batches of the time per call [ns].
template <class F>
double median_ns(F&& f) {
  constexpr int kBatches = 51;
  constexpr int kCalls = 200;
  std::array<double, kBatches> t{};
  double sink = 0.0;
  for (double& x : t) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < kCalls; ++k) {
      sink += f(k);
    }
    const auto t1 = std::chrono::steady_clock::now();
    x = std::chrono::duration<double, std::nano>(t1 - t0).count() / kCalls;
  }
  CHECK(std::isfinite(sink));
  std::nth_element(t.begin(), t.begin() + kBatches / 2, t.end());
  return t[kBatches / 2];
}

}  // namespace

// A benchmark, not a bar: the ratio is printed (docs/performance.md has the 5x goal and the
// figures), because a timed pass/fail on a shared or loaded machine says nothing about the code.
TEST_CASE("adaptive DLS against the SVD variant: time per solve and ratio", "[.bench]") {
  const auto model = default_cr10_model();
  std::mt19937_64 rng(5);
  std::array<Mat6, 16> jac;
  for (Mat6& m : jac) {
    m = cr10::control::tcp_jacobian(model, random_vec(rng, -3.0, 3.0));
  }
  const Vec6 twist = random_vec(rng, -0.2, 0.2);
  const DlsParams p;
  DlsSolver solver;
  auto idx = [](int k) { return static_cast<std::size_t>(k) % 16U; };
  const double t_svd = median_ns([&](int k) { return dls_solve_svd(jac[idx(k)], twist, 0.01)(0); });
  const double t_cold = median_ns([&](int k) { return dls_adaptive(jac[idx(k)], twist, p).qd(0); });
  // The tick sees one slowly moving Jacobian, so the warm solver is timed on one.
  const double t_warm = median_ns([&](int) { return solver.solve(jac[0], twist, p).qd(0); });
  WARN("median ns per solve: svd " << t_svd << ", dls_adaptive " << t_cold << ", DlsSolver::solve "
                                   << t_warm << "; SVD / cold dls_adaptive " << t_svd / t_cold
                                   << "x, SVD / warm DlsSolver " << t_svd / t_warm
                                   << "x (goal: 5x)");
  // What is checked is correctness: every timed call gave a finite solution (median_ns), and
  // the solvers timed agree with each other where they must (same lambda, same answer).
  for (const Mat6& m : jac) {
    const Vec6 a = dls_solve_svd(m, twist, 0.01);
    const Vec6 b = dls_solve(m, twist, 0.01);
    CHECK((a - b).norm() <= 1e-9 * (1.0 + a.norm()));
  }
  CHECK(t_svd > 0.0);
  CHECK(t_cold > 0.0);
  CHECK(t_warm > 0.0);
}
