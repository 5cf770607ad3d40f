#include "campaign_math.hpp"

#include <algorithm>
#include <cmath>

namespace tube::server {

using ojson = nlohmann::ordered_json;

ojson describe(const std::vector<double>& values) {
  std::vector<double> v;
  for (double x : values)
    if (std::isfinite(x)) v.push_back(x);
  ojson out = {{"count", v.size()}, {"mean", nullptr}, {"std", nullptr}, {"min", nullptr}, {"max", nullptr}};
  if (v.empty()) return out;
  // Two passes (mean, then the squared deviations): no cancellation for values far
  // from zero, and the same order of sums every time (the members' submission order).
  double sum = 0;
  for (double x : v) sum += x;
  const double mean = sum / static_cast<double>(v.size());
  out["mean"] = mean;
  if (v.size() >= 2) {
    double ss = 0;
    for (double x : v) ss += (x - mean) * (x - mean);
    out["std"] = std::sqrt(ss / static_cast<double>(v.size() - 1));
  }
  out["min"] = *std::min_element(v.begin(), v.end());
  out["max"] = *std::max_element(v.begin(), v.end());
  return out;
}

std::vector<std::optional<double>> resample(const std::vector<double>& x, const std::vector<double>& y,
                                            const std::vector<double>& grid) {
  std::vector<double> xs, ys;
  for (std::size_t k = 0; k < std::min(x.size(), y.size()); ++k) {
    if (!std::isfinite(x[k]) || !std::isfinite(y[k])) continue;
    if (!xs.empty() && !(x[k] > xs.back())) continue;
    xs.push_back(x[k]);
    ys.push_back(y[k]);
  }
  std::vector<std::optional<double>> out(grid.size());
  if (xs.empty()) return out;
  std::size_t j = 0;  // xs[j] <= g < xs[j + 1] for increasing g
  for (std::size_t k = 0; k < grid.size(); ++k) {
    const double g = grid[k];
    if (g < xs.front() || g > xs.back()) continue;
    if (k > 0 && g < grid[k - 1]) j = 0;  // a grid that is not increasing: search again
    while (j + 1 < xs.size() && xs[j + 1] <= g) ++j;
    if (j + 1 == xs.size()) {
      out[k] = ys[j];  // g == the last x
    } else {
      const double t = (g - xs[j]) / (xs[j + 1] - xs[j]);
      out[k] = ys[j] + t * (ys[j + 1] - ys[j]);
    }
  }
  return out;
}

}  // namespace tube::server
