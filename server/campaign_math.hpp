// The statistics of a campaign (server/campaigns.hpp), pure functions: the moments of
// a sample and a member's curve resampled on a common grid
// (tests/server/server_campaign_math_test.cpp).
#pragma once

#include <optional>
#include <vector>

#include <nlohmann/json.hpp>

namespace tube::server {

// count, mean, sample standard deviation (n - 1; null when count < 2), min, max of the
// finite values, as a JSON object; count 0 gives nulls.
nlohmann::ordered_json describe(const std::vector<double>& values);

// One member's curve (x, y) resampled on `grid`: linear interpolation between the two
// rows around each grid point, null outside [first x, last x] (no extrapolation). Rows
// with a missing x or y are skipped, and so are rows whose x does not exceed the last
// kept row's (a curve is read as a function of x increasing).
std::vector<std::optional<double>> resample(const std::vector<double>& x, const std::vector<double>& y,
                                            const std::vector<double>& grid);

}  // namespace tube::server
