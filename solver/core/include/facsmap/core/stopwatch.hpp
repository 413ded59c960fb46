#pragma once
/// @file
/// The one wall-clock timer of the libraries (stage timings of reports and progress): steady, so a clock change
/// never makes a stage negative.

#include <chrono>

namespace facsmap {

class Stopwatch {
  public:
    Stopwatch() : start_(Clock::now()) {}
    /// Seconds since construction or the last restart().
    double seconds() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
    void restart() { start_ = Clock::now(); }

  private:
    using Clock = std::chrono::steady_clock;
    Clock::time_point start_;
};

} // namespace facsmap
