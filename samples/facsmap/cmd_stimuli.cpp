// facsmap stimuli --count N --seed S --out DIR [--first K] [--aus AU1,AU2,... | --rig RIG] [--au-count N,P]
//                 [--duration D] [--gap G] [--amplitude MIN,MAX] [--acceleration MIN,MAX] [--deceleration MIN,MAX]
//                 [--sustain MIN,MAX]
// Random AU animations as recipe files (facsmap/animation/stimuli.hpp: trial k of seed S is the same everywhere),
// the way reverse-correlation studies make them: DIR/stimulus_<k>.json for k = K .. K+N-1, DIR/trials.csv (one row
// per AU of each trial: what the analysis reads) and DIR/stimuli.json (the seed and every parameter, to make them
// again). Written into a staging folder and moved in when all are complete.

#include "commands.hpp"
#include "stimuli_files.hpp"
#include "output_directory.hpp"
#include "terminal_progress.hpp"

#include "facsmap/animation/stimuli.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/rig/facs_table.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

struct StimuliArgs {
    std::uint64_t count = 0;
    std::uint64_t seed = 0;
    std::uint64_t first = 0;
    std::string out;
    std::string aus;
    std::string rig;
    std::string auCount;
    std::string amplitude, acceleration, deceleration, sustain;
    double duration = StimulusSpec{}.duration;
    double gap = StimulusSpec{}.gap;
};

std::vector<std::string> splitCommas(const std::string& text) {
    std::vector<std::string> parts;
    std::stringstream stream(text);
    std::string part;
    while (std::getline(stream, part, ',')) {
        parts.push_back(part);
    }
    return parts;
}

std::pair<double, double> parsePair(const std::string& text, const std::string& option) {
    const std::vector<std::string> parts = splitCommas(text);
    try {
        std::size_t used0 = 0;
        std::size_t used1 = 0;
        if (parts.size() == 2) {
            const double a = std::stod(parts[0], &used0);
            const double b = std::stod(parts[1], &used1);
            if (used0 == parts[0].size() && used1 == parts[1].size()) {
                return {a, b};
            }
        }
    } catch (const std::exception&) {
    }
    throw InvalidInput(option + " " + text + ": expected two numbers A,B");
}

void parseRange(const std::string& text, const std::string& option, ParameterRange& range) {
    if (!text.empty()) {
        const auto [a, b] = parsePair(text, option);
        range = ParameterRange{a, b};
    }
}

StimulusSpec specFrom(const StimuliArgs& args) {
    StimulusSpec spec;
    if (!args.aus.empty()) {
        spec.aus = splitCommas(args.aus);
    } else if (!args.rig.empty()) {
        spec.aus = actionUnitNames(readRig(args.rig));
    } else {
        spec.aus = ictFacsAuNames();
    }
    if (!args.auCount.empty()) {
        const auto [n, p] = parsePair(args.auCount, "--au-count");
        if (!(n >= 0.0 && n <= 64.0 && n == static_cast<double>(static_cast<std::uint32_t>(n)))) {
            throw InvalidInput("--au-count " + args.auCount + ": N must be a whole number in 0..64");
        }
        spec.countTrials = static_cast<std::uint32_t>(n);
        spec.countProbability = p;
    }
    spec.duration = args.duration;
    spec.gap = args.gap;
    parseRange(args.amplitude, "--amplitude", spec.amplitude);
    parseRange(args.acceleration, "--acceleration", spec.acceleration);
    parseRange(args.deceleration, "--deceleration", spec.deceleration);
    parseRange(args.sustain, "--sustain", spec.sustain);
    validateStimulusSpec(spec);
    return spec;
}

std::string specJson(const StimulusSpec& spec, const StimuliArgs& args) {
    auto range = [](const ParameterRange& r) { return nlohmann::ordered_json::array({r.min, r.max}); };
    const nlohmann::ordered_json root{{"seed", args.seed},
                                      {"first", args.first},
                                      {"count", args.count},
                                      {"aus", spec.aus},
                                      {"au_count", {{"n", spec.countTrials}, {"p", spec.countProbability}}},
                                      {"duration", spec.duration},
                                      {"gap", spec.gap},
                                      {"amplitude", range(spec.amplitude)},
                                      {"acceleration", range(spec.acceleration)},
                                      {"deceleration", range(spec.deceleration)},
                                      {"sustain", range(spec.sustain)}};
    return root.dump(1) + "\n";
}

void writeText(const fs::path& file, const std::string& text) {
    std::ofstream out(file, std::ios::binary);
    out << text;
    out.close();
    if (!out) {
        throw IoError(file, "write failed");
    }
}

} // namespace

void writeStimulusFiles(const StimulusSpec& spec, std::uint64_t seed, std::uint64_t first, std::uint64_t count,
                        const fs::path& folder, Progress* progress) {
    const std::uint64_t last = first + count - 1;
    const int width = std::max(6, static_cast<int>(std::to_string(last).size()));
    std::string csv = stimulusCsvHeader();
    for (std::uint64_t k = first; k <= last; ++k) {
        char name[48];
        std::snprintf(name, sizeof name, "stimulus_%0*llu", width, static_cast<unsigned long long>(k));
        const Recipe recipe = stimulusTrial(spec, seed, k, name);
        writeText(folder / (std::string(name) + ".json"), recipeToJson(recipe));
        csv += stimulusCsvRows(k, recipe);
        if (progress != nullptr && ((k - first) % 1024 == 0 || k == last)) {
            progress->update(static_cast<double>(k - first + 1) / static_cast<double>(count), name);
        }
    }
    writeText(folder / "trials.csv", csv);
}

namespace {

void runStimuli(const StimuliArgs& args) {
    if (args.count == 0 || args.count > 100'000'000) {
        throw InvalidInput("--count " + std::to_string(args.count) + ": expected 1..100000000");
    }
    if (args.first > UINT64_MAX - args.count) {
        throw InvalidInput("--first: the trial numbers would overflow");
    }
    checkOutputDirectory(args.out);
    const Stopwatch clock;
    // Every file goes into the staging folder with plain writes; the folder's move into --out is what makes them
    // appear all at once (one atomic rename per file there would cost more than generating the trial). Locked
    // before the rig is read, so a second writer of the same --out is refused at once.
    StagedOutput staged(args.out);
    const StimulusSpec spec = specFrom(args);
    TerminalProgress progress;
    progress.stage("stimuli " + std::to_string(args.first) + ".." + std::to_string(args.first + args.count - 1) +
                   " of seed " + std::to_string(args.seed));
    writeStimulusFiles(spec, args.seed, args.first, args.count, staged.path(), &progress);
    writeText(staged.path() / "stimuli.json", specJson(spec, args));
    staged.commit({"stimuli.json"});
    progress.done();
    const double seconds = clock.seconds();
    std::printf("wrote %llu stimuli (%zu AUs in the pool) to %s in %.2f s (%.0f per second)\n",
                static_cast<unsigned long long>(args.count), spec.aus.size(), args.out.c_str(), seconds,
                static_cast<double>(args.count) / std::max(seconds, 1e-9));
}

} // namespace

void addStimuliCommand(CLI::App& app) {
    auto args = std::make_shared<StimuliArgs>();
    CLI::App* cmd = app.add_subcommand(
        "stimuli", "random AU animations as recipe files plus a CSV of every trial's parameters (reverse correlation)");
    cmd->add_option("--count", args->count, "number of trials")->required();
    cmd->add_option("--seed", args->seed, "seed: trial k of seed S is the same on every machine")->required();
    cmd->add_option("--first", args->first, "number of the first trial (to make trials K.. in another run)")
        ->capture_default_str();
    cmd->add_option("--out", args->out, "output directory")->required();
    auto* aus = cmd->add_option("--aus", args->aus, "the AU pool, e.g. AU1,AU2,AU12 (default: the ICT rig's 21 AUs)");
    cmd->add_option("--rig", args->rig, "take the AU pool from this rig")->excludes(aus);
    cmd->add_option("--au-count", args->auCount, "AUs per trial = 1 + Binomial(N, P), as N,P (default 5,0.4)");
    cmd->add_option("--duration", args->duration, "seconds of each trial")->capture_default_str();
    cmd->add_option("--gap", args->gap, "seconds at least between onset, peak and offset")->capture_default_str();
    cmd->add_option("--amplitude", args->amplitude, "peak amplitude range MIN,MAX (default 0.25,1)");
    cmd->add_option("--acceleration", args->acceleration, "acceleration range MIN,MAX, log-uniform (default 0.5,2)");
    cmd->add_option("--deceleration", args->deceleration, "deceleration range MIN,MAX, log-uniform (default 0.5,2)");
    cmd->add_option("--sustain", args->sustain, "fraction of peak..offset held, MIN,MAX (default 0,0.5)");
    cmd->callback([args] { runStimuli(*args); });
}

} // namespace facsmap::cli
