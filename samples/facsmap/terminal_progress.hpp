#pragma once
// Progress drawn on stderr: a redrawn line on a terminal, one line per stage when redirected.

#include "facsmap/core/progress.hpp"

#include <chrono>
#include <string>

namespace facsmap::cli {

class TerminalProgress final : public Progress {
  public:
    TerminalProgress();
    void stage(std::string_view name) override;
    void update(double fraction, std::string_view detail = {}) override;
    void done() override;

  private:
    bool tty_;
    std::string stage_;
    std::chrono::steady_clock::time_point start_;
    std::chrono::steady_clock::time_point lastDraw_;
};

} // namespace facsmap::cli
