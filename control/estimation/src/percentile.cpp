#include "estimation/percentile.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace cr10::estimation {

double nearest_rank(std::vector<double> v, double q) {
  if (v.empty()) {
    return 0.0;
  }
  const double rank =
      std::isnan(q) ? static_cast<double>(v.size()) : std::ceil(q * static_cast<double>(v.size()));
  const std::size_t k =
      rank < 1.0 ? 0 : static_cast<std::size_t>(std::min(rank, static_cast<double>(v.size()))) - 1;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
  return v[k];
}

}  // namespace cr10::estimation
