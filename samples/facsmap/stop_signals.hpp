#pragma once
// SIGINT, SIGTERM and SIGHUP end a facsmap command cleanly: the partial outputs of the run (staging directories,
// temporary files, output locks: facsmap/core/partial_outputs.hpp) are removed, whatever was in place before stays as
// it was, and the process exits 128 + the signal (130 for Ctrl-C, 143 for a scheduler's SIGTERM).

namespace facsmap::cli {

/// Installs the handler of the three signals (those not ignored by the parent) and starts the thread that does the
/// clean-up when one arrives. Call first thing in main.
void handleStopSignals();

} // namespace facsmap::cli
