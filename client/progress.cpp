#include "progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace tube::client {

std::string progress_bar(double fraction, int width) {
  if (!(fraction >= 0)) fraction = 0;  // NaN too
  fraction = std::min(fraction, 1.0);
  width = std::max(width, 1);
  const int filled = static_cast<int>(std::floor(fraction * width + 1e-9));
  char pct[16];
  std::snprintf(pct, sizeof pct, "%5.1f%%", fraction * 100);
  // Appended piece by piece: GCC 12 warns (-Wrestrict, falsely) on the chain of operator+.
  std::string out = "[";
  out.append(static_cast<size_t>(filled), '#');
  out.append(static_cast<size_t>(width - filled), '-');
  out += "] ";
  out += pct;
  return out;
}

void ProgressReporter::update(double fraction, const std::string& state) {
  const std::string line = label_ + " " + progress_bar(fraction) + " " + state;
  if (terminal_) {
    out_ << '\r' << line;
    if (line.size() < drawn_) out_ << std::string(drawn_ - line.size(), ' ');
    out_.flush();
    drawn_ = line.size();
    open_ = true;
    return;
  }
  const int decile = std::isfinite(fraction) ? static_cast<int>(std::clamp(fraction, 0.0, 1.0) * 10 + 1e-9) : 0;
  if (state == state_ && decile <= decile_) return;
  state_ = state;
  decile_ = std::max(decile, decile_);
  out_ << line << '\n';
  out_.flush();
}

void ProgressReporter::finish() {
  if (open_) out_ << '\n';
  out_.flush();
  open_ = false;
  drawn_ = 0;
}

}  // namespace tube::client
