#pragma once
// Internals shared by kinematics.cpp and dynamics.cpp (not installed, not part of the API).
#include <array>
#include <cmath>

#include "control/cr10_model.hpp"

namespace cr10::control::detail {

//! Constant joint-origin rotations: the model's cache when it is current, else computed into
//! `scratch`. No allocation.
inline const std::array<Mat3, kJoints>& origin_rotations(
    const Cr10Model& model, std::array<Mat3, kJoints>& scratch) noexcept {
  if (model.prepared()) {
    return model.cache.rotation;
  }
  for (std::size_t k = 0; k < scratch.size(); ++k) {
    scratch[k] = rpy_to_rotation(model.joints[k].rpy_rad);
  }
  return scratch;
}

//! a · Rz(angle): rotates columns 0 and 1 of `a` about its column 2.
inline Mat3 times_rz(const Mat3& a, double c, double s) noexcept {
  Mat3 r;
  r.col(0) = c * a.col(0) + s * a.col(1);
  r.col(1) = c * a.col(1) - s * a.col(0);
  r.col(2) = a.col(2);
  return r;
}

}  // namespace cr10::control::detail
