// Inverse dynamics and energies of the CR10 model.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

#include "alloc_counter.hpp"
#include "control/dynamics.hpp"
#include "control/kinematics.hpp"

namespace {

using cr10::control::Cr10Model;
using cr10::control::default_cr10_model;
using cr10::control::kJoints;
using cr10::control::Mat3;
using cr10::control::Mat6;
using cr10::control::Vec3;
using cr10::control::Vec6;

constexpr double kPi = 3.14159265358979323846;

Vec6 random_vec(std::mt19937_64& rng, double bound) {
  std::uniform_real_distribution<double> dist(-bound, bound);
  Vec6 v;
  for (int i = 0; i < kJoints; ++i) {
    v[i] = dist(rng);
  }
  return v;
}

// Smooth joint trajectory q(t) = q0 + a·sin(w·t + phi) with its derivatives.
struct Trajectory {
  Vec6 q0, a, w, phi;
  [[nodiscard]] Vec6 q(double t) const {
    return q0 + a.cwiseProduct((w * t + phi).array().sin().matrix());
  }
  [[nodiscard]] Vec6 qd(double t) const {
    return a.cwiseProduct(w).cwiseProduct((w * t + phi).array().cos().matrix());
  }
  [[nodiscard]] Vec6 qdd(double t) const {
    return -a.cwiseProduct(w).cwiseProduct(w).cwiseProduct((w * t + phi).array().sin().matrix());
  }
};

double total_energy(const Cr10Model& m, const Vec6& q, const Vec6& qd) {
  return cr10::control::kinetic_energy(m, q, qd) + cr10::control::potential_energy(m, q);
}

}  // namespace

TEST_CASE("inverse dynamics power equals the rate of change of total energy", "[dynamics]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(31337);
  for (int trial = 0; trial < 20; ++trial) {
    Trajectory traj;
    traj.q0 = random_vec(rng, kPi);
    traj.a = random_vec(rng, 1.0);
    traj.w = random_vec(rng, 3.0);
    traj.phi = random_vec(rng, kPi);
    for (double t = 0.0; t < 2.0; t += 0.25) {
      const Vec6 q = traj.q(t);
      const Vec6 qd = traj.qd(t);
      const Vec6 tau = cr10::control::inverse_dynamics(model, q, qd, traj.qdd(t));
      const double power_w = tau.dot(qd);
      constexpr double kH = 1e-5;
      const double de_dt = (total_energy(model, traj.q(t + kH), traj.qd(t + kH)) -
                            total_energy(model, traj.q(t - kH), traj.qd(t - kH))) /
                           (2.0 * kH);
      INFO("trial " << trial << ", t = " << t << ", power " << power_w << " W");
      CHECK(std::abs(power_w - de_dt) <= 1e-5 * (1.0 + std::abs(power_w)));
    }
  }
}

TEST_CASE("static torques equal the gradient of the potential energy", "[dynamics]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(8);
  for (int trial = 0; trial < 100; ++trial) {
    const Vec6 q = random_vec(rng, kPi);
    const Vec6 tau = cr10::control::gravity_torques(model, q);
    Vec6 grad;
    constexpr double kH = 1e-6;
    for (int i = 0; i < kJoints; ++i) {
      Vec6 qp = q;
      Vec6 qm = q;
      qp[i] += kH;
      qm[i] -= kH;
      grad[i] = (cr10::control::potential_energy(model, qp) -
                 cr10::control::potential_energy(model, qm)) /
                (2.0 * kH);
    }
    INFO("q = " << q.transpose() << "\ntau = " << tau.transpose()
                << "\ngrad = " << grad.transpose());
    CHECK((tau - grad).cwiseAbs().maxCoeff() <= 1e-6);
    // Joint 1 turns about the vertical: gravity never loads it.
    CHECK(std::abs(tau[0]) <= 1e-9);
    CHECK((cr10::control::inverse_dynamics(model, q, Vec6::Zero(), Vec6::Zero()) - tau)
              .cwiseAbs()
              .maxCoeff() == 0.0);
  }
}

TEST_CASE("a point mass at the flange of the horizontal arm loads joints 2 and 3 by m·g·lever",
          "[dynamics]") {
  Cr10Model model = default_cr10_model();
  for (auto& link : model.links) {
    link.mass_kg = 0.0;
    link.inertia_kgm2.setZero();
  }
  const double mass_kg = 3.0;
  model.links[5].mass_kg = mass_kg;
  model.links[5].com_m.setZero();
  Vec6 q = Vec6::Zero();
  q[1] = -kPi / 2.0;  // arm horizontal along +x
  const Vec6 tau = cr10::control::gravity_torques(model, q);
  const double g = model.gravity_mps2;
  // Levers from the URDF: joint2 at 0 m, joint3 at 0.607 m, Link6 origin at 1.300 m along x.
  CHECK(std::abs(tau[0]) <= 1e-9);
  CHECK(std::abs(std::abs(tau[1]) - mass_kg * g * 1.300) <= 1e-3);
  CHECK(std::abs(std::abs(tau[2]) - mass_kg * g * (1.300 - 0.607)) <= 1e-3);
  CHECK(std::abs(std::abs(tau[3]) - mass_kg * g * 0.125) <= 1e-3);
  CHECK(std::abs(tau[5]) <= 1e-9);
}

TEST_CASE("the mass matrix is symmetric positive definite and reproduces kinetic energy",
          "[dynamics]") {
  const Cr10Model model = default_cr10_model();
  Cr10Model no_gravity = model;
  no_gravity.gravity_mps2 = 0.0;
  std::mt19937_64 rng(99);
  for (int trial = 0; trial < 100; ++trial) {
    const Vec6 q = random_vec(rng, kPi);
    const Vec6 qd = random_vec(rng, 2.0);
    const Vec6 qdd = random_vec(rng, 5.0);
    const Mat6 m = cr10::control::mass_matrix(model, q);
    CHECK((m - m.transpose()).cwiseAbs().maxCoeff() <= 1e-12);
    const Eigen::SelfAdjointEigenSolver<Mat6> eig(m, Eigen::EigenvaluesOnly);
    CHECK(eig.eigenvalues().minCoeff() > 0.0);
    const double ke = cr10::control::kinetic_energy(model, q, qd);
    CHECK(std::abs(ke - 0.5 * qd.dot(m * qd)) <= 1e-10 * (1.0 + ke));
    const Vec6 tau_inertial = cr10::control::inverse_dynamics(no_gravity, q, Vec6::Zero(), qdd);
    CHECK((tau_inertial - m * qdd).cwiseAbs().maxCoeff() <= 1e-10);
  }
}

TEST_CASE("dynamics functions do not allocate", "[dynamics][alloc]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(3);
  std::array<Vec6, 32> qs;
  for (auto& q : qs) {
    q = random_vec(rng, kPi);
  }
  const Vec6 qd = random_vec(rng, 1.0);
  const Vec6 qdd = random_vec(rng, 2.0);
  double sink = 0.0;
  cr10::test::AllocationScope scope;
  for (int rep = 0; rep < 10; ++rep) {
    for (const Vec6& q : qs) {
      sink += cr10::control::inverse_dynamics(model, q, qd, qdd).sum();
      sink += cr10::control::gravity_torques(model, q).sum();
      sink += cr10::control::mass_matrix(model, q).trace();
      sink += cr10::control::kinetic_energy(model, q, qd);
      sink += cr10::control::potential_energy(model, q);
    }
  }
  CHECK(scope.allocations() == 0);
  CHECK(std::isfinite(sink));
}

TEST_CASE("dynamics benchmark", "[.bench]") {
  const Cr10Model model = default_cr10_model();
  std::mt19937_64 rng(2);
  const Vec6 q = random_vec(rng, kPi);
  const Vec6 qd = random_vec(rng, 1.0);
  const Vec6 qdd = random_vec(rng, 2.0);
  BENCHMARK("inverse_dynamics") {
    return cr10::control::inverse_dynamics(model, q, qd, qdd);
  };
  BENCHMARK("mass_matrix") {
    return cr10::control::mass_matrix(model, q);
  };
}
