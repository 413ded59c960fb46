// facsmap: map FACS Action Units from a captured face onto any other face, animate it with Vulkan compute.
// This is the one place where errors are caught: one line on stderr, non-zero exit, no partial output.

#include "commands.hpp"
#include "stop_signals.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/process_settings.hpp"

#include <filesystem>
#include <iostream>

int main(int argc, char** argv) {
    facsmap::cli::handleStopSignals(); // first: a stop from here on removes the partial outputs
    // The CLI owns its process: both opt-in settings of the library (facsmap/core/process_settings.hpp).
    facsmap::keepFreedMemory();
    (void)facsmap::singleThreadedBlas();
    CLI::App app{"facsmap: map facial expressions (FACS Action Units) from a captured face onto any other face\n"
                 "and animate them in real time with Vulkan compute."};
    app.require_subcommand(1);
    app.failure_message(CLI::FailureMessage::simple);

    facsmap::cli::addBenchCommand(app);
    facsmap::cli::addConformCommand(app);
    facsmap::cli::addLandmarksCommand(app);
    facsmap::cli::addDemoCommand(app);
    facsmap::cli::addAnimateCommand(app);
    facsmap::cli::addInfoCommand(app);
    facsmap::cli::addTransferCommand(app);
    facsmap::cli::addExportCommand(app);
    facsmap::cli::addRenderCommand(app);
    facsmap::cli::addIctIdentityCommand(app);
    facsmap::cli::addStimuliCommand(app);
    facsmap::cli::addBatchCommand(app);

    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        return app.exit(e);
    } catch (const facsmap::Error& e) {
        std::cerr << "facsmap: " << e.what() << '\n';
        return 1;
    } catch (const std::filesystem::filesystem_error& e) {
        // A path the user gave that the system refuses (permissions, a file in the way): theirs to fix, not ours.
        std::cerr << "facsmap: " << e.path1().string() << ": " << e.code().message() << '\n';
        return 1;
    } catch (const std::exception& e) {
        std::cerr << "facsmap: internal error: " << e.what() << '\n';
        return 2;
    }
    return 0;
}
