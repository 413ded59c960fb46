#include "facsmap/batch/slurm_script.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <cctype>
#include <string_view>
#include <vector>

namespace facsmap {
namespace {

namespace fs = std::filesystem;

// Single-quoted for bash: every ' becomes '\''.
std::string quoted(const std::string& text) {
    std::string result = "'";
    for (char c : text) {
        result += c == '\'' ? std::string("'\\''") : std::string(1, c);
    }
    return result + "'";
}

void checkAbsolute(const fs::path& path, const char* what) {
    if (!path.is_absolute()) {
        throw InvalidInput(std::string("sbatch script: the ") + what + " path " + path.string() +
                           " must be absolute (the job runs in another folder)");
    }
}

std::string header(const SlurmOptions& options, const std::string& name, const fs::path& log) {
    std::string text = "#!/bin/bash\n";
    text += "#SBATCH --job-name=" + name + "\n";
    text += "#SBATCH --cpus-per-task=" + std::to_string(options.cpusPerTask) + "\n";
    text += "#SBATCH --time=" + options.time + "\n";
    text += "#SBATCH --mem=" + options.memory + "\n";
    text += "#SBATCH --output=" + log.string() + "\n";
    if (!options.partition.empty()) {
        text += "#SBATCH --partition=" + options.partition + "\n";
    }
    return text;
}

bool digits(std::string_view text) {
    return !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// sbatch's time forms: minutes, M:S, H:M:S, D-H, D-H:M, D-H:M:S. (std::regex would do, but GCC 12 warns inside it.)
bool slurmTime(std::string_view text) {
    const auto dash = text.find('-');
    if (dash != std::string_view::npos && !digits(text.substr(0, dash))) {
        return false;
    }
    std::string_view rest = dash == std::string_view::npos ? text : text.substr(dash + 1);
    std::vector<std::string_view> groups;
    for (std::size_t colon; (colon = rest.find(':')) != std::string_view::npos; rest = rest.substr(colon + 1)) {
        groups.push_back(rest.substr(0, colon));
    }
    groups.push_back(rest);
    return groups.size() <= 3 && std::all_of(groups.begin(), groups.end(), digits);
}

bool slurmSize(std::string_view text) {
    if (!text.empty() && std::string_view("KMGT").find(text.back()) != std::string_view::npos) {
        text.remove_suffix(1);
    }
    return digits(text);
}

bool plainName(std::string_view text) {
    return std::all_of(text.begin(), text.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_' || c == '.' || c == '-';
    });
}

} // namespace

void validateSlurmOptions(const SlurmOptions& options) {
    if (options.shards < 1 || options.shards > 100000) {
        throw InvalidInput("--shards " + std::to_string(options.shards) + ": expected 1..100000");
    }
    if (options.cpusPerTask < 1 || options.cpusPerTask > 1024) {
        throw InvalidInput("--cpus-per-task " + std::to_string(options.cpusPerTask) + ": expected 1..1024");
    }
    if (!slurmTime(options.time)) {
        throw InvalidInput("--time " + options.time + ": expected a Slurm time such as 90, 04:00:00 or 1-12:00:00");
    }
    if (!slurmSize(options.memory)) {
        throw InvalidInput("--mem " + options.memory + ": expected a Slurm size such as 8G or 16000M");
    }
    if (!plainName(options.partition) || !plainName(options.jobName) || options.jobName.empty()) {
        throw InvalidInput("--partition / --job-name: letters, digits, '_', '.' and '-' only");
    }
}

std::string sbatchArrayScript(const fs::path& facsmap, const fs::path& manifest, const fs::path& out,
                              const SlurmOptions& options) {
    validateSlurmOptions(options);
    checkAbsolute(facsmap, "facsmap");
    checkAbsolute(manifest, "manifest");
    checkAbsolute(out, "--out");
    std::string text = header(options, options.jobName, out / "logs" / "shard-%a.job-%A.log");
    text += "#SBATCH --array=0-" + std::to_string(options.shards - 1) + "\n";
    text += "# One array task per shard of the manifest; a task that dies is resubmitted with\n";
    text += "#   sbatch --array=<task> " + (out / "batch.sbatch").string() + "\n";
    text += "# and resumes: the jobs its targets completed are verified and skipped.\n";
    text += "set -euo pipefail\n";
    text += "exec " + quoted(facsmap.string()) + " batch " + quoted(manifest.string()) + " --out " +
            quoted(out.string()) + " --shard \"${SLURM_ARRAY_TASK_ID}/" + std::to_string(options.shards) +
            "\" --threads \"${SLURM_CPUS_PER_TASK:-" + std::to_string(options.cpusPerTask) + "}\"\n";
    return text;
}

std::string sbatchMergeScript(const fs::path& facsmap, const fs::path& manifest, const fs::path& out,
                              const SlurmOptions& options) {
    validateSlurmOptions(options);
    checkAbsolute(facsmap, "facsmap");
    checkAbsolute(manifest, "manifest");
    checkAbsolute(out, "--out");
    SlurmOptions merge = options;
    merge.cpusPerTask = 1;
    merge.memory = "1G";
    std::string text = header(merge, options.jobName + "-merge", out / "logs" / "merge.log");
    text += "# Submit after the array: sbatch --dependency=afterany:<array job id> " + (out / "merge.sbatch").string() +
            "\n";
    text += "set -euo pipefail\n";
    text += "exec " + quoted(facsmap.string()) + " batch " + quoted(manifest.string()) + " --out " +
            quoted(out.string()) + " --merge " + std::to_string(options.shards) + "\n";
    return text;
}

} // namespace facsmap
