// facsmap bench stimuli: random AU trials per second (issue 20's goal: 10,000 recipes per second), in memory (draw +
// recipe JSON + CSV row) and as `facsmap stimuli` writes them (files in a fresh folder, then one rename).

#include "bench_registry.hpp"
#include "output_directory.hpp"
#include "stimuli_files.hpp"

#include "facsmap/rig/facs_table.hpp"

#include <unistd.h>

#include <filesystem>

namespace facsmap::cli {

void benchStimuli(BenchEnv& env) {
    namespace fs = std::filesystem;
    StimulusSpec spec;
    spec.aus = ictFacsAuNames();
    MeasureOptions options;
    options.repetitions = env.quick ? 2 : 5;
    options.minTimeSeconds = env.quick ? 0.05 : 0.3;
    std::uint64_t trial = 0;
    const Timing draw = measure(
        "stimuli/generate",
        [&](benchmark::State& state) {
            for (auto _ : state) {
                const Recipe recipe = stimulusTrial(spec, 1, trial, "stimulus_000000");
                std::string text = recipeToJson(recipe) + stimulusCsvRows(trial, recipe);
                benchmark::DoNotOptimize(text.data());
                ++trial;
            }
        },
        options);
    env.report.add({"stimuli", "generate", "recipes_per_s", 1.0 / draw.median, "1/s", "cpu"});

    const std::uint64_t count = env.quick ? 2000 : 10000;
    const fs::path scratch = fs::temp_directory_path() / ("facsmap-bench-stimuli-" + std::to_string(::getpid()));
    MeasureOptions files = options;
    files.fixedIterations = 1;
    std::uint64_t run = 0;
    const Timing written = measure(
        "stimuli/files-" + std::to_string(count),
        [&](benchmark::State& state) {
            for (auto _ : state) {
                const fs::path out = scratch / std::to_string(run++);
                fs::create_directories(scratch);
                StagedOutput staged(out);
                writeStimulusFiles(spec, 1, 0, count, staged.path());
                staged.commit();
            }
        },
        files);
    fs::remove_all(scratch);
    env.report.add({"stimuli", "files-" + std::to_string(count), "recipes_per_s",
                    static_cast<double>(count) / written.median, "1/s", "cpu"});
}

} // namespace facsmap::cli
