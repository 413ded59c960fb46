#pragma once
// Every facsmap subcommand registers itself on the CLI11 app through one of these functions.
// A subcommand's callback throws facsmap::Error on failure; main() turns it into one line and exit 1.

#include <CLI/CLI.hpp>

namespace facsmap::cli {

void addBenchCommand(CLI::App& app);
void addAnimateCommand(CLI::App& app);
void addConformCommand(CLI::App& app);
void addLandmarksCommand(CLI::App& app);
void addDemoCommand(CLI::App& app);
void addInfoCommand(CLI::App& app);
void addTransferCommand(CLI::App& app);
void addExportCommand(CLI::App& app);
void addRenderCommand(CLI::App& app);
void addIctIdentityCommand(CLI::App& app);
void addStimuliCommand(CLI::App& app);
void addBatchCommand(CLI::App& app);

} // namespace facsmap::cli
