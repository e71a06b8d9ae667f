#include "control/dynamics.hpp"

#include "chain_detail.hpp"

namespace cr10::control {
namespace {

// Joint transforms parent -> child for the current q: rotation r[k] (child axes in the parent)
// and the child origin p[k] in the parent frame.
struct LocalTransforms {
  std::array<Mat3, kJoints> r;
};

void compute_local(const Cr10Model& model, const Vec6& q, LocalTransforms& t) noexcept {
  std::array<Mat3, kJoints> scratch;
  const auto& origin_r = detail::origin_rotations(model, scratch);
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    t.r[k] = detail::times_rz(origin_r[k], std::cos(q[i]), std::sin(q[i]));
  }
}

// Recursive Newton–Euler in link frames. Gravity enters as an upward acceleration of the base
// of magnitude `gravity_mps2` (base_link +z).
Vec6 rnea(const Cr10Model& model, const LocalTransforms& t, const Vec6& qd, const Vec6& qdd,
          double gravity_mps2) noexcept {
  const Vec3 z = Vec3::UnitZ();
  std::array<Vec3, kJoints> force;   // net force on link i at its COM, link frame
  std::array<Vec3, kJoints> torque;  // net moment on link i about its COM, link frame

  Vec3 w = Vec3::Zero();
  Vec3 wd = Vec3::Zero();
  Vec3 vd(0.0, 0.0, gravity_mps2);
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Mat3& r = t.r[k];
    const Vec3& p = model.joints[k].xyz_m;
    const LinkInertial& link = model.links[k];
    const Vec3 vd_parent_at_origin = vd + wd.cross(p) + w.cross(w.cross(p));
    const Vec3 w_in_child = r.transpose() * w;
    const Vec3 w_new = w_in_child + qd[i] * z;
    wd = r.transpose() * wd + w_in_child.cross(qd[i] * z) + qdd[i] * z;
    w = w_new;
    vd = r.transpose() * vd_parent_at_origin;
    const Vec3 vd_com = vd + wd.cross(link.com_m) + w.cross(w.cross(link.com_m));
    force[k] = link.mass_kg * vd_com;
    torque[k] = link.inertia_kgm2 * wd + w.cross(link.inertia_kgm2 * w);
  }

  Vec6 tau;
  Vec3 f = Vec3::Zero();  // force exerted on link i by link i-1, link i frame
  Vec3 n = Vec3::Zero();  // moment exerted on link i by link i-1 about its origin, link i frame
  for (int i = kJoints - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    Vec3 f_child = Vec3::Zero();
    Vec3 n_child = Vec3::Zero();
    Vec3 p_child = Vec3::Zero();
    if (i + 1 < kJoints) {
      f_child = t.r[k + 1] * f;
      n_child = t.r[k + 1] * n;
      p_child = model.joints[k + 1].xyz_m;
    }
    const Vec3& c = model.links[k].com_m;
    f = f_child + force[k];
    n = torque[k] + n_child + c.cross(force[k]) + p_child.cross(f_child);
    tau[i] = n.z();
  }
  return tau;
}

}  // namespace

Vec6 inverse_dynamics(const Cr10Model& model, const Vec6& q, const Vec6& qd,
                      const Vec6& qdd) noexcept {
  LocalTransforms t;
  compute_local(model, q, t);
  return rnea(model, t, qd, qdd, model.gravity_mps2);
}

Vec6 gravity_torques(const Cr10Model& model, const Vec6& q) noexcept {
  LocalTransforms t;
  compute_local(model, q, t);
  return rnea(model, t, Vec6::Zero(), Vec6::Zero(), model.gravity_mps2);
}

Mat6 mass_matrix(const Cr10Model& model, const Vec6& q) noexcept {
  LocalTransforms t;
  compute_local(model, q, t);
  Mat6 m;
  for (int j = 0; j < kJoints; ++j) {
    m.col(j) = rnea(model, t, Vec6::Zero(), Vec6::Unit(j), 0.0);
  }
  // Symmetrize: the columns agree with the rows up to rounding.
  return 0.5 * (m + m.transpose());
}

double kinetic_energy(const Cr10Model& model, const Vec6& q, const Vec6& qd) noexcept {
  LocalTransforms t;
  compute_local(model, q, t);
  Vec3 w = Vec3::Zero();
  Vec3 v = Vec3::Zero();  // velocity of the link origin, link frame
  double energy_j = 0.0;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Mat3& r = t.r[k];
    const Vec3& p = model.joints[k].xyz_m;
    const LinkInertial& link = model.links[k];
    v = r.transpose() * (v + w.cross(p));
    w = r.transpose() * w + qd[i] * Vec3::UnitZ();
    const Vec3 v_com = v + w.cross(link.com_m);
    energy_j += 0.5 * link.mass_kg * v_com.squaredNorm() + 0.5 * w.dot(link.inertia_kgm2 * w);
  }
  return energy_j;
}

double potential_energy(const Cr10Model& model, const Vec6& q) noexcept {
  LocalTransforms t;
  compute_local(model, q, t);
  Mat3 r = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  double energy_j = 0.0;
  for (std::size_t k = 0; k < t.r.size(); ++k) {
    p += r * model.joints[k].xyz_m;
    r = r * t.r[k];
    const LinkInertial& link = model.links[k];
    energy_j += link.mass_kg * model.gravity_mps2 * (p + r * link.com_m).z();
  }
  return energy_j;
}

}  // namespace cr10::control
