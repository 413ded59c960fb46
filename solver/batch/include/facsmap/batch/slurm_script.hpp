#pragma once
/// @file
/// sbatch scripts for a batch: a job array with one task per shard, and the merge that runs after it.

#include <cstdint>
#include <filesystem>
#include <string>

namespace facsmap {

struct SlurmOptions {
    std::uint32_t shards = 1;      ///< array tasks 0..shards-1
    std::uint32_t cpusPerTask = 2; ///< --cpus-per-task; the task passes SLURM_CPUS_PER_TASK to --threads
    std::string time = "04:00:00"; ///< --time per task
    std::string memory = "8G";     ///< --mem per task
    std::string partition;         ///< "" = the cluster's default
    std::string jobName = "facsmap-batch";
};

/// Checks the options (shards >= 1, cpus >= 1, time and memory in sbatch's forms, names without spaces or quotes).
/// @throws InvalidInput naming the option.
void validateSlurmOptions(const SlurmOptions& options);

/// The job array script: every task runs `facsmap batch MANIFEST --out OUT --shard $SLURM_ARRAY_TASK_ID/N`; its log
/// goes to OUT/logs/shard-<task>.job-<array job id>.log (a resubmitted task keeps the log of its first try). Paths must be absolute (the job runs in another working directory).
std::string sbatchArrayScript(const std::filesystem::path& facsmap, const std::filesystem::path& manifest,
                              const std::filesystem::path& out, const SlurmOptions& options);

/// The merge script (submit with --dependency=afterany:<array job id>): `facsmap batch MANIFEST --out OUT --merge N`.
std::string sbatchMergeScript(const std::filesystem::path& facsmap, const std::filesystem::path& manifest,
                              const std::filesystem::path& out, const SlurmOptions& options);

} // namespace facsmap
