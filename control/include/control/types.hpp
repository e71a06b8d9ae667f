#pragma once
// Fixed-size linear-algebra types shared by the control library. No dynamic sizes anywhere.
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace cr10::control {

inline constexpr int kJoints = 6;

using Vec3 = Eigen::Matrix<double, 3, 1>;
using Vec6 = Eigen::Matrix<double, 6, 1>;  //!< joint vector [rad, rad/s, ...] or twist [m/s; rad/s]
using Mat3 = Eigen::Matrix<double, 3, 3>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Pose = Eigen::Isometry3d;              //!< rigid transform, translation in m

}  // namespace cr10::control
