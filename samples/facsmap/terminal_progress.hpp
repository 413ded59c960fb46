#pragma once
// Progress drawn on stderr: a redrawn line on a terminal, one line per stage when redirected.

#include "facsmap/core/progress.hpp"
#include "facsmap/core/stopwatch.hpp"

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
    Stopwatch sinceStage_;
    double lastDrawSeconds_ = -1.0; ///< sinceStage_ at the last redraw; < 0: none yet in this stage
};

} // namespace facsmap::cli
