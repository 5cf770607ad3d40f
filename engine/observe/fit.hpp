// Least-squares line fits for run summaries (observers compute).
#pragma once

#include <array>
#include <limits>
#include <vector>

namespace tube {

// Slope of the least-squares line y = a + b x through the points (x, y) for
// which keep(x, y) holds; NaN with fewer than 3 such points.
template <class Keep>
double least_squares_slope(const std::vector<std::array<double, 2>>& points, Keep keep) {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& [x, y] : points) {
    if (!keep(x, y)) continue;
    n += 1;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  if (n < 3) return std::numeric_limits<double>::quiet_NaN();
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

}  // namespace tube
