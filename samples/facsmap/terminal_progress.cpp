#include "terminal_progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace facsmap::cli {

TerminalProgress::TerminalProgress() : tty_(isatty(STDERR_FILENO) != 0) {}

void TerminalProgress::stage(std::string_view name) {
    stage_ = name;
    sinceStage_.restart();
    lastDrawSeconds_ = -1.0;
    if (tty_) {
        std::fprintf(stderr, "\r\033[K%s ...", stage_.c_str());
    }
}

void TerminalProgress::update(double fraction, std::string_view detail) {
    if (!tty_) {
        return; // a log file gets the stage lines only, not hundreds of redraws
    }
    const double now = sinceStage_.seconds();
    if (lastDrawSeconds_ >= 0.0 && now - lastDrawSeconds_ < 0.1 && fraction < 1.0) {
        return; // at most ten redraws a second
    }
    lastDrawSeconds_ = now;
    std::fprintf(stderr, "\r\033[K%s %3.0f%% %.*s", stage_.c_str(), 100.0 * fraction, static_cast<int>(detail.size()),
                 detail.data());
}

void TerminalProgress::done() {
    const double seconds = sinceStage_.seconds();
    if (tty_) {
        std::fprintf(stderr, "\r\033[K%s done (%.2f s)\n", stage_.c_str(), seconds);
    } else {
        std::fprintf(stderr, "%s done (%.2f s)\n", stage_.c_str(), seconds);
    }
}

} // namespace facsmap::cli
