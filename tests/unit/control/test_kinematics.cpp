// Forward kinematics and Jacobians of the CR10 model.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "alloc_counter.hpp"
#include "control/kinematics.hpp"

namespace {

using cr10::control::Cr10Model;
using cr10::control::default_cr10_model;
using cr10::control::kJoints;
using cr10::control::Mat3;
using cr10::control::Mat6;
using cr10::control::Pose;
using cr10::control::Vec3;
using cr10::control::Vec6;

constexpr double kPi = 3.14159265358979323846;

Vec6 random_q(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> dist(-kPi, kPi);
  Vec6 q;
  for (int i = 0; i < kJoints; ++i) {
    q[i] = dist(rng);
  }
  return q;
}

// Angular velocity from a rotation derivative: skew(w) = dR/dq · R^T.
Vec3 angular_rate(const Mat3& dr, const Mat3& r) {
  const Mat3 w = dr * r.transpose();
  return Vec3(0.5 * (w(2, 1) - w(1, 2)), 0.5 * (w(0, 2) - w(2, 0)), 0.5 * (w(1, 0) - w(0, 1)));
}

template <typename PoseFn>
Mat6 finite_difference_jacobian(PoseFn pose_of, const Vec6& q) {
  constexpr double kStep = 1e-6;
  Mat6 j;
  const Pose centre = pose_of(q);
  for (int i = 0; i < kJoints; ++i) {
    Vec6 qp = q;
    Vec6 qm = q;
    qp[i] += kStep;
    qm[i] -= kStep;
    const Pose tp = pose_of(qp);
    const Pose tm = pose_of(qm);
    j.block<3, 1>(0, i) = (tp.translation() - tm.translation()) / (2.0 * kStep);
    const Mat3 dr = (tp.linear() - tm.linear()) / (2.0 * kStep);
    j.block<3, 1>(3, i) = angular_rate(dr, centre.linear());
  }
  return j;
}

// Modified (Craig) DH: Rx(alpha) · Tx(a) · Rz(theta) · Tz(d).
Pose mdh(double alpha, double a, double theta, double d) {
  Pose t = Pose::Identity();
  t.rotate(Eigen::AngleAxisd(alpha, Vec3::UnitX()));
  t.translate(Vec3(a, 0, 0));
  t.rotate(Eigen::AngleAxisd(theta, Vec3::UnitZ()));
  t.translate(Vec3(0, 0, d));
  return t;
}

// Independent model: the RoboDK modified-DH table of the CR10 (SaltworkerMLU/
// robotkinematicscatalogue @ ea88ef9, Dobot_CR10.py) with d6 = 108.4 mm as in the URDF, followed by
// the constant Rz(pi) between DH frame 6 and the URDF Link6 frame.
Pose dh_forward_kinematics(const Vec6& q) {
  const double h = kPi / 2.0;
  Pose t = mdh(0, 0, q[0], 0.1765);
  t = t * mdh(h, 0, q[1] + h, 0);
  t = t * mdh(0, 0.607, q[2], 0);
  t = t * mdh(0, 0.568, q[3] - h, 0.191);
  t = t * mdh(-h, 0, q[4], 0.125);
  t = t * mdh(h, 0, q[5], 0.1084);
  t.rotate(Eigen::AngleAxisd(kPi, Vec3::UnitZ()));
  return t;
}

}  // namespace

TEST_CASE("geometric Jacobian equals finite differences of forward kinematics", "[kinematics]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(20240611);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec6 q = random_q(rng);
    const Mat6 j = cr10::control::jacobian(model, q);
    const Mat6 fd = finite_difference_jacobian(
        [&](const Vec6& x) { return cr10::control::forward_kinematics(model, x); }, q);
    INFO("q = " << q.transpose());
    CHECK((j - fd).cwiseAbs().maxCoeff() <= 1e-6);
  }
}

TEST_CASE("TCP Jacobian equals finite differences of the TCP pose with a tool offset",
          "[kinematics]") {
  Cr10Model model = default_cr10_model();
  model.tool_offset = Pose::Identity();
  model.tool_offset.translate(Vec3(0.03, -0.02, 0.15));
  model.tool_offset.rotate(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()));
  std::mt19937_64 rng(77);
  for (int trial = 0; trial < 100; ++trial) {
    const Vec6 q = random_q(rng);
    const Mat6 j = cr10::control::tcp_jacobian(model, q);
    const Mat6 fd = finite_difference_jacobian(
        [&](const Vec6& x) { return cr10::control::tcp_pose(model, x); }, q);
    INFO("q = " << q.transpose());
    CHECK((j - fd).cwiseAbs().maxCoeff() <= 1e-6);

    Pose pose;
    Mat6 j2;
    cr10::control::tcp_pose_and_jacobian(model, q, pose, j2);
    CHECK((j2 - j).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK((pose.matrix() - cr10::control::tcp_pose(model, q).matrix()).cwiseAbs().maxCoeff() <=
          1e-15);
  }
}

TEST_CASE("forward kinematics equals the modified-DH model with d6 = 108.4 mm", "[kinematics]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(4242);
  for (int trial = 0; trial < 200; ++trial) {
    const Vec6 q = random_q(rng);
    const Pose urdf = cr10::control::forward_kinematics(model, q);
    const Pose dh = dh_forward_kinematics(q);
    INFO("q = " << q.transpose());
    // The URDF writes 1.5708 for pi/2 (3.67e-6 rad error), so the two agree to a few micrometres.
    CHECK((urdf.translation() - dh.translation()).norm() <= 2e-5);
    CHECK((urdf.linear() - dh.linear()).cwiseAbs().maxCoeff() <= 2e-5);
  }
}

TEST_CASE("link frames match the derived reference positions", "[kinematics]") {
  struct Row {
    double q2_rad;
    int frame;  // 2 = Link3 (joint3 origin), ..., 5 = Link6
    Vec3 expected_m;
  };
  const double h = kPi / 2.0;
  const Row rows[] = {
      {0.0, 2, Vec3(0, 0, 0.7835)},         {0.0, 3, Vec3(0, -0.191, 1.3515)},
      {0.0, 4, Vec3(0, -0.191, 1.4765)},    {0.0, 5, Vec3(0, -0.2994, 1.4765)},
      {-h, 4, Vec3(1.300, -0.191, 0.1765)}, {-h, 5, Vec3(1.300, -0.2994, 0.1765)},
  };
  const Cr10Model model = default_cr10_model();
  for (const Row& row : rows) {
    Vec6 q = Vec6::Zero();
    q[1] = row.q2_rad;
    std::array<Pose, kJoints> frames;
    cr10::control::link_frames(model, q, frames);
    INFO("q2 = " << row.q2_rad << ", frame Link" << row.frame + 1);
    CHECK((frames[static_cast<std::size_t>(row.frame)].translation() - row.expected_m).norm() <=
          1e-4);
  }
  Vec6 q = Vec6::Zero();
  q[1] = -h;
  CHECK((cr10::control::forward_kinematics(model, q).translation() - Vec3(1.300, -0.2994, 0.1765))
            .norm() <= 1e-4);
}

TEST_CASE("an edited model without prepare() gives the same kinematics as a prepared one",
          "[kinematics]") {
  Cr10Model edited = default_cr10_model();
  edited.joints[2].xyz_m.x() = -0.65;
  edited.joints[4].rpy_rad.y() = 0.1;
  REQUIRE_FALSE(edited.prepared());
  Cr10Model prepared = edited;
  prepared.prepare();
  REQUIRE(prepared.prepared());
  std::mt19937_64 rng(9);
  for (int trial = 0; trial < 20; ++trial) {
    const Vec6 q = random_q(rng);
    CHECK((cr10::control::forward_kinematics(edited, q).matrix() -
           cr10::control::forward_kinematics(prepared, q).matrix())
              .cwiseAbs()
              .maxCoeff() == 0.0);
    CHECK((cr10::control::jacobian(edited, q) - cr10::control::jacobian(prepared, q))
              .cwiseAbs()
              .maxCoeff() == 0.0);
  }
  // The edit moved the arm: the stale cache of the copy was not used.
  const Vec6 q = Vec6::Zero();
  CHECK((cr10::control::forward_kinematics(edited, q).translation() -
         cr10::control::forward_kinematics(default_cr10_model(), q).translation())
            .norm() > 1e-3);
}

TEST_CASE("forward kinematics and Jacobians do not allocate", "[kinematics][alloc]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(5);
  std::array<Vec6, 64> qs;
  for (auto& q : qs) {
    q = random_q(rng);
  }
  double sink = 0.0;
  cr10::test::AllocationScope scope;
  for (int rep = 0; rep < 20; ++rep) {
    for (const Vec6& q : qs) {
      Pose pose;
      Mat6 j;
      cr10::control::tcp_pose_and_jacobian(model, q, pose, j);
      sink += cr10::control::forward_kinematics(model, q).translation().x();
      sink += cr10::control::tcp_pose(model, q).translation().y();
      sink += cr10::control::jacobian(model, q)(0, 0) + cr10::control::tcp_jacobian(model, q)(1, 1);
      sink += j(2, 2) + pose.translation().z();
    }
  }
  CHECK(scope.allocations() == 0);
  CHECK(std::isfinite(sink));
}

TEST_CASE("kinematics benchmark", "[.bench]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(1);
  const Vec6 q = random_q(rng);
  BENCHMARK("forward_kinematics") {
    return cr10::control::forward_kinematics(model, q);
  };
  BENCHMARK("jacobian") {
    return cr10::control::jacobian(model, q);
  };
  BENCHMARK("tcp_pose_and_jacobian") {
    Pose pose;
    Mat6 j;
    cr10::control::tcp_pose_and_jacobian(model, q, pose, j);
    return j(0, 0) + pose.translation().x();
  };
  BENCHMARK("forward_kinematics + jacobian") {
    return cr10::control::forward_kinematics(model, q).translation().x() +
           cr10::control::jacobian(model, q)(0, 0);
  };
}
