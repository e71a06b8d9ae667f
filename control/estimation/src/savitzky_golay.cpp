#include "estimation/savitzky_golay.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace cr10::estimation {

namespace {

// Coefficients for evaluating derivative `derivative` of the fitted polynomial at position `at`
// (in samples from the window centre), for a window of 2m+1 samples. Positions are scaled by 1/m
// for conditioning; the caller divides by (m*dt)^derivative.
Eigen::VectorXd coefficients(int m, int order, int at, int derivative) {
  const int n = 2 * m + 1;
  const double scale = m > 0 ? 1.0 / m : 1.0;
  Eigen::MatrixXd a(n, order + 1);
  for (int i = 0; i < n; ++i) {
    const double x = (i - m) * scale;
    double p = 1.0;
    for (int k = 0; k <= order; ++k) {
      a(i, k) = p;
      p *= x;
    }
  }
  // Row k of the pseudo-inverse gives the k-th polynomial coefficient.
  const Eigen::MatrixXd pinv = (a.transpose() * a).ldlt().solve(a.transpose());
  const double x0 = at * scale;
  Eigen::VectorXd c = Eigen::VectorXd::Zero(n);
  for (int k = derivative; k <= order; ++k) {
    // d^derivative/dx^derivative of x^k at x0.
    double factor = 1.0;
    for (int j = 0; j < derivative; ++j) {
      factor *= (k - j);
    }
    c += factor * std::pow(x0, k - derivative) * pinv.row(k).transpose();
  }
  return c;
}

}  // namespace

SavitzkyGolay::SavitzkyGolay(int window, int order) : window_(window), order_(order) {
  if (order < 0 || window <= order || window % 2 == 0) {
    throw std::invalid_argument("Savitzky-Golay: window must be odd and > order >= 0");
  }
}

std::vector<double> SavitzkyGolay::apply(const std::vector<double>& y, double dt_s,
                                         int derivative) const {
  if (derivative < 0 || derivative > 2) {
    throw std::invalid_argument("Savitzky-Golay: derivative must be 0, 1 or 2");
  }
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
    throw std::invalid_argument("Savitzky-Golay: dt must be finite and > 0");
  }
  const int len = static_cast<int>(y.size());
  std::vector<double> out(y.size(), 0.0);
  int window = window_;
  if (window > len) {
    window = len % 2 == 1 ? len : len - 1;
  }
  const int order = std::min(order_, window - 1);
  if (window < 1 || (derivative > 0 && (window < 3 || order < derivative))) {
    if (derivative == 0) {
      return y;
    }
    return out;
  }
  const int m = window / 2;
  const double scale = std::pow(m > 0 ? m * dt_s : dt_s, derivative);
  // One coefficient set per evaluation position: the centre, and each shifted edge position.
  std::vector<Eigen::VectorXd> coeffs;
  coeffs.reserve(static_cast<std::size_t>(window));
  for (int at = -m; at <= m; ++at) {
    coeffs.push_back(coefficients(m, order, at, derivative) / scale);
  }
  for (int i = 0; i < len; ++i) {
    const int start = std::clamp(i - m, 0, len - window);
    const int at = i - start - m;
    const Eigen::VectorXd& c = coeffs[static_cast<std::size_t>(at + m)];
    double acc = 0.0;
    for (int j = 0; j < window; ++j) {
      acc += c(j) * y[static_cast<std::size_t>(start + j)];
    }
    out[static_cast<std::size_t>(i)] = acc;
  }
  return out;
}

std::vector<double> resample_linear(const std::vector<double>& t_s,
                                    const std::vector<double>& values, double dt_s,
                                    std::vector<double>* t_out) {
  if (t_s.size() != values.size() || t_s.size() < 2) {
    throw std::invalid_argument("resample: need at least 2 samples of equal length");
  }
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) {
    throw std::invalid_argument("resample: step must be finite and > 0");
  }
  for (std::size_t i = 1; i < t_s.size(); ++i) {
    if (!(t_s[i] > t_s[i - 1])) {
      throw std::invalid_argument("resample: time must be strictly increasing");
    }
  }
  const double t0 = t_s.front();
  const auto n = static_cast<std::size_t>(std::floor((t_s.back() - t0) / dt_s + 1e-9)) + 1;
  std::vector<double> out(n);
  if (t_out != nullptr) {
    t_out->resize(n);
  }
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = t0 + static_cast<double>(i) * dt_s;
    while (k + 2 < t_s.size() && t_s[k + 1] < t) {
      ++k;
    }
    const double u = std::clamp((t - t_s[k]) / (t_s[k + 1] - t_s[k]), 0.0, 1.0);
    out[i] = values[k] + u * (values[k + 1] - values[k]);
    if (t_out != nullptr) {
      (*t_out)[i] = t;
    }
  }
  return out;
}

double median_spacing(const std::vector<double>& t_s) {
  if (t_s.size() < 2) {
    return 0.0;
  }
  std::vector<double> d(t_s.size() - 1);
  for (std::size_t i = 1; i < t_s.size(); ++i) {
    d[i - 1] = t_s[i] - t_s[i - 1];
  }
  const auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

bool is_uniform(const std::vector<double>& t_s, double rel_tol) {
  const double h = median_spacing(t_s);
  if (!(h > 0.0)) {
    return false;
  }
  for (std::size_t i = 1; i < t_s.size(); ++i) {
    if (std::abs((t_s[i] - t_s[i - 1]) - h) > rel_tol * h) {
      return false;
    }
  }
  return true;
}

}  // namespace cr10::estimation
