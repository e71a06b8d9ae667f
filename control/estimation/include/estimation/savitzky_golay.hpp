#pragma once
// Savitzky-Golay smoothing and differentiation of uniformly sampled signals, and resampling of
// non-uniform samples to a uniform time base. Offline code (allocates; not for the tick).
#include <cstddef>
#include <vector>

namespace cr10::estimation {

//! Local polynomial least-squares filter: each output sample is the value (derivative 0) or the
//! first or second derivative, at that sample, of the polynomial of degree `order` fitted to the
//! `window` samples around it. Near the ends the window is shifted inward (asymmetric fit), so the
//! output has the input's length and no padding is invented.
class SavitzkyGolay {
 public:
  //! @param window odd number of samples, > order; @param order polynomial degree >= 0.
  //! @throws std::invalid_argument if window is even, window <= order or order < 0.
  SavitzkyGolay(int window, int order);

  //! Applies the filter. @param y samples, spacing dt_s [s] > 0; @param derivative 0, 1 or 2.
  //! @return the smoothed signal or its derivative [unit/s^derivative], same length as y. If y is
  //! shorter than the window, the window is reduced to the largest odd size that fits (and the
  //! order to window - 1 if needed); fewer than 3 samples give zeros for derivatives.
  //! @throws std::invalid_argument on a bad derivative or dt_s.
  [[nodiscard]] std::vector<double> apply(const std::vector<double>& y, double dt_s,
                                          int derivative) const;

  [[nodiscard]] int window() const noexcept { return window_; }
  [[nodiscard]] int order() const noexcept { return order_; }

 private:
  int window_;
  int order_;
};

//! Uniformly sampled copy of (t_s, values) by linear interpolation, from t_s.front() in steps of
//! dt_s up to t_s.back(). @param t_s strictly increasing times [s]; @param dt_s output step [s] >
//! 0.
//! @param t_out receives the output times. @throws std::invalid_argument if t_s is not strictly
//! increasing, sizes differ, or fewer than 2 samples.
[[nodiscard]] std::vector<double> resample_linear(const std::vector<double>& t_s,
                                                  const std::vector<double>& values, double dt_s,
                                                  std::vector<double>* t_out = nullptr);

//! Median of the sample spacings of t_s [s]; 0 for fewer than 2 samples.
[[nodiscard]] double median_spacing(const std::vector<double>& t_s);

//! True if every spacing of t_s is within rel_tol of the median spacing (and t_s increases).
[[nodiscard]] bool is_uniform(const std::vector<double>& t_s, double rel_tol = 1e-6);

}  // namespace cr10::estimation
