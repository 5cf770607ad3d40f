#pragma once
// The progress display of `demctl submit --wait`, on stderr.

#include <ostream>
#include <string>

namespace tube::client {

// "[########------------]  40.0%" for a fraction in [0, 1] (clamped; NaN counts as 0),
// with `width` cells inside the brackets.
std::string progress_bar(double fraction, int width = 30);

// On a terminal the bar is redrawn in place ("\r"); elsewhere (a log file, CI) one line is
// written per state change and per 10 % of progress, so logs stay short.
class ProgressReporter {
 public:
  ProgressReporter(std::ostream& out, bool terminal, std::string label)
      : out_(out), terminal_(terminal), label_(std::move(label)) {}

  void update(double fraction, const std::string& state);
  // Ends the display (the final newline on a terminal).
  void finish();

 private:
  std::ostream& out_;
  bool terminal_;
  std::string label_;
  std::string state_;
  int decile_ = -1;  // the last 10 % step written (non-terminal)
  size_t drawn_ = 0; // the length of the line on screen (terminal)
  bool open_ = false;
};

}  // namespace tube::client
