#include "control/ik.hpp"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace cr10::control {

namespace {

// Inverse iterations per start vector for the sigma_min estimate. Near a singularity the
// smallest eigenvalue of J J^T is well separated and a few iterations converge; far from one the
// estimate only has to stay above sigma_threshold, which the Rayleigh quotient (an upper bound of
// the smallest eigenvalue) guarantees.
constexpr int kInverseIterations = 5;

// Shift added to J J^T for the estimate so that an exactly singular J still factors.
constexpr double kEstimateShift = 1e-12;

bool finite(const Mat6& m) noexcept {
  return m.allFinite();
}
bool finite(const Vec6& v) noexcept {
  return v.allFinite();
}

// Smallest Rayleigh quotient of the shifted matrix after inverse iteration from two fixed,
// unrelated start vectors (both cannot be orthogonal to the least responsive direction except
// on a set of measure zero).
double smallest_eigen_estimate(const Eigen::LDLT<Mat6>& ldlt, const Mat6& a) noexcept {
  Vec6 starts[2];
  starts[0] << 1.0, -0.71, 0.53, 0.89, -0.37, 0.61;
  starts[1] << -0.29, 0.83, 0.97, -0.41, 0.67, 0.13;
  double best = a.trace();
  for (Vec6& x : starts) {
    x.normalize();
    for (int k = 0; k < kInverseIterations; ++k) {
      x = ldlt.solve(x);
      const double n = x.norm();
      if (!(n > 0.0) || !std::isfinite(n)) {
        return 0.0;
      }
      x /= n;
    }
    best = std::min(best, x.dot(a * x));
  }
  return best;
}

}  // namespace

const char* DlsParams::validate() const noexcept {
  if (!std::isfinite(lambda_min) || !std::isfinite(lambda_max) || !std::isfinite(sigma_threshold)) {
    return "DLS parameters must be finite";
  }
  if (lambda_min < 0.0) {
    return "lambda_min must be >= 0";
  }
  if (!(lambda_max > 0.0) || lambda_max < lambda_min) {
    return "lambda_max must be > 0 and >= lambda_min";
  }
  if (!(sigma_threshold > 0.0)) {
    return "sigma_threshold must be > 0";
  }
  return nullptr;
}

const char* PlanarTaskParams::validate() const noexcept {
  const double v[] = {k_pos_per_s, k_rot_per_s, max_correction_mps, max_correction_radps};
  for (const double x : v) {
    if (!std::isfinite(x) || x < 0.0) {
      return "planar task gains and caps must be finite and >= 0";
    }
  }
  return nullptr;
}

Vec6 dls_solve(const Mat6& J, const Vec6& twist, double lambda) noexcept {
  if (!finite(J) || !finite(twist) || !std::isfinite(lambda)) {
    return Vec6::Zero();
  }
  Mat6 a = J * J.transpose();
  a.diagonal().array() += lambda * lambda;
  const Eigen::LDLT<Mat6> ldlt(a);
  if (ldlt.info() != Eigen::Success) {
    return Vec6::Zero();
  }
  const Vec6 qd = J.transpose() * ldlt.solve(twist);
  return finite(qd) ? qd : Vec6::Zero();
}

double dls_lambda(double sigma_min, const DlsParams& p) noexcept {
  if (!std::isfinite(sigma_min) || !(p.sigma_threshold > 0.0)) {
    return p.lambda_min;
  }
  const double s = std::max(sigma_min, 0.0);
  if (s >= p.sigma_threshold) {
    return p.lambda_min;
  }
  const double r = s / p.sigma_threshold;
  const double w = (1.0 - r * r) * (1.0 - r * r);
  const double l2 =
      p.lambda_min * p.lambda_min + (p.lambda_max * p.lambda_max - p.lambda_min * p.lambda_min) * w;
  return std::clamp(std::sqrt(l2), p.lambda_min, p.lambda_max);
}

DlsResult dls_adaptive(const Mat6& J, const Vec6& twist, const DlsParams& params) noexcept {
  DlsResult r;
  if (params.validate() != nullptr || !finite(J) || !finite(twist)) {
    return r;
  }
  const Mat6 jjt = J * J.transpose();
  const double shift = params.lambda_min * params.lambda_min + kEstimateShift;
  Mat6 a = jjt;
  a.diagonal().array() += shift;
  Eigen::LDLT<Mat6> ldlt(a);
  if (ldlt.info() != Eigen::Success) {
    return r;
  }
  const double mu = smallest_eigen_estimate(ldlt, a);
  r.sigma_min_estimate = std::sqrt(std::max(mu - shift, 0.0));
  r.manipulability = std::abs(J.determinant());
  r.lambda = dls_lambda(r.sigma_min_estimate, params);

  const double l2 = r.lambda * r.lambda;
  if (l2 != shift) {
    a = jjt;
    a.diagonal().array() += l2;
    ldlt.compute(a);
    if (ldlt.info() != Eigen::Success) {
      return r;
    }
  }
  const Vec6 qd = J.transpose() * ldlt.solve(twist);
  if (!finite(qd)) {
    return r;
  }
  r.qd = qd;
  r.ok = true;
  return r;
}

Vec6 dls_solve_svd(const Mat6& J, const Vec6& twist, double lambda) noexcept {
  if (!finite(J) || !finite(twist) || !std::isfinite(lambda)) {
    return Vec6::Zero();
  }
  const Eigen::JacobiSVD<Mat6> svd(J, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec6 s = svd.singularValues();
  Vec6 g;
  for (int i = 0; i < 6; ++i) {
    const double den = s(i) * s(i) + lambda * lambda;
    g(i) = den > 0.0 ? s(i) / den : 0.0;
  }
  const Vec6 ut = svd.matrixU().transpose() * twist;
  return svd.matrixV() * g.cwiseProduct(ut);
}

Vec6 planar_task_twist(const Pose& commanded, const Pose& hold, double vx_mps, double vy_mps,
                       const PlanarTaskParams& params) noexcept {
  Vec6 twist = Vec6::Zero();
  if (!commanded.matrix().allFinite() || !hold.matrix().allFinite() || !std::isfinite(vx_mps) ||
      !std::isfinite(vy_mps) || params.validate() != nullptr) {
    return twist;
  }
  const double vz = params.k_pos_per_s * (hold.translation().z() - commanded.translation().z());
  twist(0) = vx_mps;
  twist(1) = vy_mps;
  twist(2) = std::clamp(vz, -params.max_correction_mps, params.max_correction_mps);

  // Orientation error as a base-frame rotation vector: R_err = R_hold R_cmd^T, so that
  // dR/dt = [w]x R_cmd with w along log(R_err) turns the commanded pose toward the hold pose.
  const Mat3 r_err = hold.linear() * commanded.linear().transpose();
  const Eigen::AngleAxisd aa(r_err);
  Vec3 w = (params.k_rot_per_s * aa.angle()) * aa.axis();
  const double wn = w.norm();
  if (wn > params.max_correction_radps && wn > 0.0) {
    w *= params.max_correction_radps / wn;
  }
  if (w.allFinite()) {
    twist.tail<3>() = w;
  }
  return twist;
}

}  // namespace cr10::control
