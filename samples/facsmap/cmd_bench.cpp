// facsmap bench [NAME...] [--json] [--quick] [--data DIR]

#include "bench_registry.hpp"
#include "commands.hpp"

#include "facsmap/fixtures/data_dir.hpp"
#include "facsmap/core/error.hpp"

#include <map>
#include <memory>

namespace facsmap::cli {
namespace {

using BenchFn = void (*)(BenchEnv&);

// The order here is the order `facsmap bench` (no name) runs them in.
const std::vector<std::pair<std::string, BenchFn>>& benches() {
    static const std::vector<std::pair<std::string, BenchFn>> table = {
        {"io", benchIo},           {"transfer", benchTransfer},
        {"conform", benchConform}, {"landmarks", benchLandmarks},
        {"blend", benchBlend},     {"playback", benchPlayback},
        {"crowd", benchCrowd},     {"render", benchRender},
        {"stimuli", benchStimuli},
    };
    return table;
}

struct BenchOptions {
    std::vector<std::string> names;
    bool json = false;
    bool quick = false;
    std::string dataDir;
};

void runBench(const BenchOptions& options) {
    std::vector<std::pair<std::string, BenchFn>> selected;
    for (const std::string& name : options.names) {
        auto it = std::find_if(benches().begin(), benches().end(), [&](const auto& b) { return b.first == name; });
        if (it == benches().end()) {
            std::string known;
            for (const auto& b : benches()) {
                known += (known.empty() ? "" : ", ") + b.first;
            }
            throw InvalidInput("unknown bench '" + name + "' (known: " + known + ")");
        }
        selected.push_back(*it);
    }
    if (selected.empty()) {
        selected = benches();
    }
    FigureReport report(options.json);
    BenchEnv env{report, std::nullopt, options.quick};
    if (!options.dataDir.empty()) {
        if (!std::filesystem::is_directory(options.dataDir)) {
            throw InvalidInput("--data " + options.dataDir + ": not a directory");
        }
        env.dataDir = options.dataDir;
    } else {
        // Beside the working directory, or beside the source tree the binary was built from.
        const std::filesystem::path roots[] = {FACSMAP_SOURCE_DIR};
        env.dataDir = findSharedData(roots);
    }
    for (const auto& [name, fn] : selected) {
        fn(env);
    }
    report.printTable();
}

} // namespace

void addBenchCommand(CLI::App& app) {
    auto options = std::make_shared<BenchOptions>();
    CLI::App* sub = app.add_subcommand("bench", "Run the benchmarks of the README's performance table");
    sub->add_option("names", options->names, "Benches to run (default: all)");
    sub->add_flag("--json", options->json, "One JSON object per line per figure");
    sub->add_flag("--quick", options->quick, "Fewer repetitions and smaller cases (smoke test)");
    sub->add_option("--data", options->dataDir, "Real face data directory (default: $FACSMAP_DATA or ../shared/data)");
    sub->callback([options] { runBench(*options); });
}

} // namespace facsmap::cli
