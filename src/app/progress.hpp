// A progress bar for long renders, on a terminal only: nothing when stderr is not a terminal or
// with --quiet, and nothing until the work has run for a while (short renders stay silent).
#pragma once

#include <chrono>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>

#include <unistd.h>

namespace dsr::app {

class ProgressBar {
public:
  // DSR_PROGRESS_DELAY_MS overrides the delay (the tests set 0).
  explicit ProgressBar(bool quiet)
      : enabled_(!quiet && isatty(STDERR_FILENO)), start_(std::chrono::steady_clock::now()) {
    if (const char *env = std::getenv("DSR_PROGRESS_DELAY_MS")) delay_ms_ = std::atof(env);
  }
  ~ProgressBar() {
    if (drawn_) std::cerr << "\n";
  }

  void update(int done, int total) {
    if (!enabled_ || total <= 0) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (elapsed * 1000.0 < delay_ms_) return;
    constexpr int kWidth = 24;
    const int filled = int(double(kWidth) * double(done) / double(total));
    std::ostringstream line;
    line << std::fixed << std::setprecision(1) << "\r\033[K[" << std::string(size_t(filled), '#')
         << std::string(size_t(kWidth - filled), '.') << "] samples " << done << "/" << total << ", elapsed " << elapsed
         << " s";
    if (done > 0 && done < total) line << ", about " << elapsed / double(done) * double(total - done) << " s left";
    std::cerr << line.str() << std::flush;
    drawn_ = true;
  }

private:
  bool enabled_;
  bool drawn_ = false;
  double delay_ms_ = 2000.0; // a render shorter than this shows no bar
  std::chrono::steady_clock::time_point start_;
};

} // namespace dsr::app
