#include "estimation/motion_window.hpp"

#include <algorithm>
#include <cmath>

namespace cr10::estimation {

bool is_moving(double x0, double y0, double x1, double y1, double dt_s,
               double threshold_mps) noexcept {
  return dt_s > 0.0 && std::hypot(x1 - x0, y1 - y0) / dt_s > threshold_mps;
}

MotionWindow find_motion_window(const std::vector<double>& t_s, const std::vector<double>& x,
                                const std::vector<double>& y, double threshold_mps) {
  MotionWindow w;
  const std::size_t n = std::min({t_s.size(), x.size(), y.size()});
  for (std::size_t i = 1; i < n; ++i) {
    if (is_moving(x[i - 1], y[i - 1], x[i], y[i], t_s[i] - t_s[i - 1], threshold_mps)) {
      if (!w.found) {
        w.first = i;
        w.found = true;
      }
      w.last = i;
    }
  }
  if (w.found) {
    w.start_s = t_s[w.first];
    w.end_s = t_s[w.last];
  }
  return w;
}

}  // namespace cr10::estimation
