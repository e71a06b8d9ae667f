#include "control/kinematics.hpp"

#include "chain_detail.hpp"

namespace cr10::control {
namespace {

// World (base_link) rotation and origin of every link frame Link1..Link6. Joint i rotates about
// the z axis of Link i, which passes through the Link i origin.
struct Chain {
  std::array<Mat3, kJoints> r;
  std::array<Vec3, kJoints> p;
};

void compute_chain(const Cr10Model& model, const Vec6& q_rad, Chain& chain) noexcept {
  std::array<Mat3, kJoints> scratch;
  const auto& origin_r = detail::origin_rotations(model, scratch);
  Mat3 r = Mat3::Identity();
  Vec3 p = Vec3::Zero();
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    p += r * model.joints[k].xyz_m;
    r = detail::times_rz(r * origin_r[k], std::cos(q_rad[i]), std::sin(q_rad[i]));
    chain.r[k] = r;
    chain.p[k] = p;
  }
}

Pose make_pose(const Mat3& r, const Vec3& p) noexcept {
  Pose t = Pose::Identity();
  t.linear() = r;
  t.translation() = p;
  return t;
}

// Geometric Jacobian of the point `point` (base frame) for the computed chain.
Mat6 point_jacobian(const Chain& chain, const Vec3& point) noexcept {
  Mat6 j;
  for (int i = 0; i < kJoints; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3 z = chain.r[k].col(2);
    j.block<3, 1>(0, i) = z.cross(point - chain.p[k]);
    j.block<3, 1>(3, i) = z;
  }
  return j;
}

}  // namespace

Pose forward_kinematics(const Cr10Model& model, const Vec6& q_rad) noexcept {
  Chain chain;
  compute_chain(model, q_rad, chain);
  return make_pose(chain.r[kJoints - 1], chain.p[kJoints - 1]);
}

Pose tcp_pose(const Cr10Model& model, const Vec6& q_rad) noexcept {
  return forward_kinematics(model, q_rad) * model.tool_offset;
}

Mat6 jacobian(const Cr10Model& model, const Vec6& q_rad) noexcept {
  Chain chain;
  compute_chain(model, q_rad, chain);
  return point_jacobian(chain, chain.p[kJoints - 1]);
}

Mat6 tcp_jacobian(const Cr10Model& model, const Vec6& q_rad) noexcept {
  Pose pose;
  Mat6 j;
  tcp_pose_and_jacobian(model, q_rad, pose, j);
  return j;
}

void tcp_pose_and_jacobian(const Cr10Model& model, const Vec6& q_rad, Pose& pose_out,
                           Mat6& jacobian_out) noexcept {
  Chain chain;
  compute_chain(model, q_rad, chain);
  pose_out = make_pose(chain.r[kJoints - 1], chain.p[kJoints - 1]) * model.tool_offset;
  jacobian_out = point_jacobian(chain, pose_out.translation());
}

void link_frames(const Cr10Model& model, const Vec6& q_rad,
                 std::array<Pose, kJoints>& frames_out) noexcept {
  Chain chain;
  compute_chain(model, q_rad, chain);
  for (std::size_t k = 0; k < frames_out.size(); ++k) {
    frames_out[k] = make_pose(chain.r[k], chain.p[k]);
  }
}

}  // namespace cr10::control
