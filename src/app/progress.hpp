// A progress bar for long renders, on a terminal only: nothing when stderr is not a terminal or
// with --quiet, and nothing until the render has run for a while (short renders stay silent). A
// thread of its own reads the render's progress every 100 ms and draws it.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <iomanip>
#include <iostream>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>

#include <unistd.h>

#include "dsr/render.hpp"

namespace dsr::app {

class ProgressBar {
public:
  // DSR_PROGRESS_DELAY_MS overrides the delay (the tests set 0).
  ProgressBar(const RenderProgress &progress, bool quiet) : progress_(progress) {
    if (quiet || !isatty(STDERR_FILENO)) return;
    if (const char *env = std::getenv("DSR_PROGRESS_DELAY_MS")) delay_ms_ = std::atof(env);
    drawer_ = std::thread([this] { run(); });
  }
  ~ProgressBar() {
    if (!drawer_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    drawer_.join();
    if (drawn_ || elapsed() * 1000.0 >= delay_ms_) {
      draw(); // the final state
      std::cerr << "\n";
    }
  }

private:
  void run() {
    std::unique_lock<std::mutex> lock(mutex_);
    while (!wake_.wait_for(lock, std::chrono::milliseconds(100), [this] { return stop_; }))
      if (elapsed() * 1000.0 >= delay_ms_) draw();
  }

  double elapsed() const { return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count(); }

  void draw() {
    constexpr int kWidth = 24;
    const int samples = progress_.samples, done = progress_.samples_done;
    const uint64_t tiles = progress_.tiles, tiles_done = progress_.tiles_done;
    if (samples <= 0) return;
    // Finished passes, plus the share of tiles shaded in the pass under way.
    const double passes = std::min(double(samples), done + (tiles ? double(tiles_done) / double(tiles) : 0.0));
    const double fraction = passes / double(samples);
    const int filled = int(kWidth * fraction);
    std::ostringstream line;
    line << std::fixed << std::setprecision(1) << "\r\033[K[" << std::string(size_t(filled), '#')
         << std::string(size_t(kWidth - filled), '.') << "] samples " << done << "/" << samples;
    if (done < samples && tiles) line << ", tiles " << tiles_done << "/" << tiles;
    line << ", elapsed " << elapsed() << " s";
    if (fraction > 0.0 && fraction < 1.0) line << ", about " << elapsed() * (1.0 - fraction) / fraction << " s left";
    std::cerr << line.str() << std::flush;
    drawn_ = true;
  }

  const RenderProgress &progress_;
  double delay_ms_ = 2000.0; // a render shorter than this shows no bar
  const std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
  std::mutex mutex_;
  std::condition_variable wake_;
  bool stop_ = false, drawn_ = false;
  std::thread drawer_;
};

} // namespace dsr::app
