#pragma once
// Percentile of a sample by the nearest-rank rule: the smallest value with at least a share q of
// the samples at or below it. The one percentile of the run summary and the analysis tools.
#include <vector>

namespace cr10::estimation {

//! Nearest-rank percentile of v for q in [0, 1] (q <= 0: the minimum, q >= 1 or NaN: the
//! maximum); 0 for an empty v. Takes v by value: it partially sorts its copy.
[[nodiscard]] double nearest_rank(std::vector<double> v, double q);

}  // namespace cr10::estimation
