#include "control/ik.hpp"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>

namespace cr10::control {

namespace {

// Inverse iterations for the sigma_min estimate. Cold (no previous direction): per start
// vector, from two fixed start vectors. Warm: from the previous tick's direction, which moves
// little between ticks. Near a singularity the smallest eigenvalue of J J^T is well separated
// and inverse iteration converges in one or two steps; far from one the estimate only has to
// stay above sigma_threshold, which the Rayleigh quotient (an upper bound of the smallest
// eigenvalue) guarantees whatever the number of iterations.
constexpr int kColdIterations = 5;
constexpr int kWarmIterations = 2;

// Share of a fixed vector mixed into the warm start, so that the iteration cannot stay stuck
// orthogonal to a new least responsive direction.
constexpr double kWarmMix = 1e-3;

// Smallest shift added to J J^T so that an exactly singular J still factors (lambda_min = 0).
constexpr double kMinShift = 1e-12;

bool finite(const Mat6& m) noexcept {
  return m.allFinite();
}
bool finite(const Vec6& v) noexcept {
  return v.allFinite();
}

// Start vectors of the cold estimate: fixed and unrelated (both cannot be orthogonal to the
// least responsive direction except on a set of measure zero). Inverse iteration does not need
// them normalized.
Vec6 start_vector(int k) noexcept {
  Vec6 v;
  if (k == 0) {
    v << 1.0, -0.71, 0.53, 0.89, -0.37, 0.61;
  } else {
    v << -0.29, 0.83, 0.97, -0.41, 0.67, 0.13;
  }
  return v;
}

// A = L D L^T of a symmetric positive definite 6x6 matrix (unit lower L, no pivoting, no square
// roots), written out for the fixed size: Eigen's pivoting LDLT costs several times more here.
class Ldlt6 {
 public:
  // Returns false when A is not numerically positive definite (or not finite).
  bool factor(const Mat6& a) noexcept {
    for (int j = 0; j < kJoints; ++j) {
      double d = a(j, j);
      for (int k = 0; k < j; ++k) {
        d -= l_(j, k) * ld_(j, k);
      }
      if (!(d > 0.0) || !std::isfinite(d)) {
        return false;
      }
      inv_d_(j) = 1.0 / d;
      for (int i = j + 1; i < kJoints; ++i) {
        double t = a(i, j);
        for (int k = 0; k < j; ++k) {
          t -= l_(i, k) * ld_(j, k);
        }
        ld_(i, j) = t;  // L(i,j)·D(j)
        l_(i, j) = t * inv_d_(j);
      }
    }
    return true;
  }

  // x = A^-1 b.
  [[nodiscard]] Vec6 solve(const Vec6& b) const noexcept {
    Vec6 y;
    for (int i = 0; i < kJoints; ++i) {
      double t = b(i);
      for (int k = 0; k < i; ++k) {
        t -= l_(i, k) * y(k);
      }
      y(i) = t;
    }
    Vec6 x;
    for (int i = kJoints - 1; i >= 0; --i) {
      double t = y(i) * inv_d_(i);
      for (int k = i + 1; k < kJoints; ++k) {
        t -= l_(k, i) * x(k);
      }
      x(i) = t;
    }
    return x;
  }

 private:
  using RowMat6 = Eigen::Matrix<double, 6, 6, Eigen::RowMajor>;  // rows are read contiguously
  RowMat6 l_ = RowMat6::Zero();                                  // strictly lower part of L
  RowMat6 ld_ = RowMat6::Zero();                                 // strictly lower part of L·D
  Vec6 inv_d_ = Vec6::Ones();
};

// Index tables of the Laplace expansion of a 6x6 determinant along the row pairs (0,1),
// (2,3), (4,5). Column pairs (a < b) are numbered 0..14; for each pair p of rows (0,1), the
// complementary 4x4 minor of rows 2-5 on the other four columns c0 < c1 < c2 < c3 is
// sum_t sign_t · m23[u_t] · m45[w_t] over the six splittings of {c0..c3} into two pairs.
struct LaplaceTables {
  std::array<int, 15> a{};
  std::array<int, 15> b{};
  std::array<double, 15> sign{};                  // (-1)^(0 + 1 + a + b)
  std::array<std::array<int, 6>, 15> u{};         // pair of the rows (2,3) minor
  std::array<std::array<int, 6>, 15> w{};         // complementary pair of the rows (4,5) minor
  std::array<std::array<double, 6>, 15> sign4{};  // sign of that splitting in the 4x4
};

constexpr LaplaceTables make_laplace_tables() {
  LaplaceTables t;
  std::array<std::array<int, 6>, 6> index{};
  int n = 0;
  for (int a = 0; a < 6; ++a) {
    for (int b = a + 1; b < 6; ++b) {
      t.a[static_cast<std::size_t>(n)] = a;
      t.b[static_cast<std::size_t>(n)] = b;
      index[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] = n;
      ++n;
    }
  }
  // Splittings of local columns {0,1,2,3} into (x, y | complement), with their signs
  // (-1)^(0 + 1 + x + y).
  constexpr int kSplit[6][4] = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 3, 1, 2},
                                {1, 2, 0, 3}, {1, 3, 0, 2}, {2, 3, 0, 1}};
  for (std::size_t p = 0; p < 15; ++p) {
    std::array<int, 4> c{};
    std::size_t k = 0;
    for (int col = 0; col < 6; ++col) {
      if (col != t.a[p] && col != t.b[p]) {
        c[k++] = col;
      }
    }
    t.sign[p] = (1 + t.a[p] + t.b[p]) % 2 == 0 ? 1.0 : -1.0;
    for (std::size_t s = 0; s < 6; ++s) {
      const auto at = [&](int local) {
        return static_cast<std::size_t>(c[static_cast<std::size_t>(local)]);
      };
      t.u[p][s] = index[at(kSplit[s][0])][at(kSplit[s][1])];
      t.w[p][s] = index[at(kSplit[s][2])][at(kSplit[s][3])];
      t.sign4[p][s] = (1 + kSplit[s][0] + kSplit[s][1]) % 2 == 0 ? 1.0 : -1.0;
    }
  }
  return t;
}

constexpr LaplaceTables kLaplace = make_laplace_tables();

// |det J| by that expansion: 45 2x2 minors, 90 products, no division and no branch, so short
// dependency chains (faster than a pivoted LU at 6x6); accurate to rounding for |J| = O(1).
double abs_determinant(const Mat6& m) noexcept {
  std::array<double, 15> m01{};
  std::array<double, 15> m23{};
  std::array<double, 15> m45{};
  for (std::size_t p = 0; p < 15; ++p) {
    const int a = kLaplace.a[p];
    const int b = kLaplace.b[p];
    m01[p] = m(0, a) * m(1, b) - m(0, b) * m(1, a);
    m23[p] = m(2, a) * m(3, b) - m(2, b) * m(3, a);
    m45[p] = m(4, a) * m(5, b) - m(4, b) * m(5, a);
  }
  double det = 0.0;
  for (std::size_t p = 0; p < 15; ++p) {
    double m4 = 0.0;
    for (std::size_t s = 0; s < 6; ++s) {
      m4 += kLaplace.sign4[p][s] * m23[static_cast<std::size_t>(kLaplace.u[p][s])] *
            m45[static_cast<std::size_t>(kLaplace.w[p][s])];
    }
    det += kLaplace.sign[p] * m01[p] * m4;
  }
  return std::abs(det);
}

// Inverse iteration on A from x (updated in place, returned as a unit vector): returns the
// smallest Rayleigh quotient seen, an upper bound of the smallest eigenvalue of A. With
// y = A^-1 x the quotient of y is y.x / y.y whatever the norm of x, so no product with A is
// needed.
double inverse_iteration(const Ldlt6& chol, Vec6& x, int iterations, double bound) noexcept {
  double best = bound;
  for (int k = 0; k < iterations; ++k) {
    const Vec6 y = chol.solve(x);
    const double n2 = y.squaredNorm();
    if (!(n2 > 0.0) || !std::isfinite(n2)) {
      return best;
    }
    best = std::min(best, x.dot(y) / n2);
    x = y / std::sqrt(n2);
  }
  return best;
}

}  // namespace

// Ranges: the `ik` and `task` tables of the configuration (docs/configuration.md).
const char* DlsParams::validate() const noexcept {
  const auto in = [](double v, double lo, double hi) {
    return std::isfinite(v) && v >= lo && v <= hi;
  };
  if (!in(lambda_min, 0.0, 1.0)) {
    return "lambda_min must be in [0, 1]";
  }
  if (!in(lambda_max, 1e-6, 1.0)) {
    return "lambda_max must be in [1e-06, 1]";
  }
  if (lambda_max < lambda_min) {
    return "lambda_max must be >= lambda_min";
  }
  if (!in(sigma_threshold, 1e-6, 1.0)) {
    return "sigma_threshold must be in [1e-06, 1]";
  }
  return nullptr;
}

const char* PlanarTaskParams::validate() const noexcept {
  const auto in = [](double v, double hi) { return std::isfinite(v) && v >= 0.0 && v <= hi; };
  if (!in(k_pos_per_s, 100.0)) {
    return "hold_k_pos_per_s (k_pos_per_s) must be in [0, 100] 1/s";
  }
  if (!in(k_rot_per_s, 100.0)) {
    return "hold_k_rot_per_s (k_rot_per_s) must be in [0, 100] 1/s";
  }
  if (!in(max_correction_mps, 1.0)) {
    return "hold_max_correction_mps (max_correction_mps) must be in [0, 1] m/s";
  }
  if (!in(max_correction_radps, 3.0)) {
    return "hold_max_correction_radps (max_correction_radps) must be in [0, 3] rad/s";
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

DlsResult DlsSolver::solve(const Mat6& J, const Vec6& twist, const DlsParams& params) noexcept {
  DlsResult r;
  if (params.validate() != nullptr || !finite(J) || !finite(twist)) {
    return r;
  }
  const Mat6 jjt = J * J.transpose();
  // One factorization serves the estimate and, far from singularities, the solve.
  const double shift = std::max(params.lambda_min * params.lambda_min, kMinShift);
  Mat6 a = jjt;
  a.diagonal().array() += shift;
  Ldlt6 chol;
  double mu = 0.0;  // estimate of the smallest eigenvalue of J J^T + shift I
  if (chol.factor(a)) {
    const double bound = a.trace();
    if (warm_) {
      Vec6 x = direction_ + kWarmMix * start_vector(0);
      mu = inverse_iteration(chol, x, kWarmIterations, bound);
      direction_ = x;
    } else {
      mu = bound;
      for (int k = 0; k < 2; ++k) {
        Vec6 x = start_vector(k);
        const double m = inverse_iteration(chol, x, kColdIterations, bound);
        if (m < mu || k == 0) {
          mu = m;
          direction_ = x;
        }
      }
    }
    warm_ = direction_.allFinite() && direction_.squaredNorm() > 0.5;
  }
  // A failed factorization means J J^T is numerically singular: full damping.
  r.sigma_min_estimate = std::sqrt(std::max(mu - shift, 0.0));
  r.manipulability = abs_determinant(J);
  r.lambda = dls_lambda(r.sigma_min_estimate, params);

  const double l2 = r.lambda * r.lambda;
  if (l2 > shift || mu == 0.0) {
    a = jjt;
    a.diagonal().array() += std::max(l2, shift);
    if (!chol.factor(a)) {
      return r;
    }
  }
  const Vec6 qd = J.transpose() * chol.solve(twist);
  if (!finite(qd)) {
    return r;
  }
  r.qd = qd;
  r.ok = true;
  return r;
}

void DlsSolver::reset() noexcept {
  warm_ = false;
  direction_.setZero();
}

DlsResult dls_adaptive(const Mat6& J, const Vec6& twist, const DlsParams& params) noexcept {
  DlsSolver cold;
  return cold.solve(J, twist, params);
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
