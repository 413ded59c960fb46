// facsmap batch MANIFEST --out DIR [--shard I/N] [--threads T]
// facsmap batch MANIFEST --out DIR --emit slurm --shards N [--cpus-per-task C] [--time T] [--mem M] [--partition P]
// facsmap batch MANIFEST --out DIR --merge N
//
// Runs the manifest's jobs (transfer, render, export; facsmap/batch/manifest.hpp) on the targets of one shard, in
// this process, writing DIR/<id>/ per target. Every job's outputs are written atomically; its done record
// (DIR/<id>/done.json, facsmap/batch/done_record.hpp) is updated after it, so a rerun skips every job whose outputs
// are intact and reruns the rest: a killed shard resumes where it stopped. A failing target is recorded with its
// one-line reason and the shard goes on. DIR/shards/shard-I-of-N.json says what the shard did and how long it took;
// --merge gathers the shards into DIR/summary.json (which an unsharded run writes itself). --emit slurm writes the
// job-array and merge scripts for sbatch (the scheduler runs the shards; facsmap brings no scheduler of its own).

#include "batch_runner.hpp"
#include "commands.hpp"

#include "facsmap/batch/batch_summary.hpp"
#include "facsmap/batch/slurm_script.hpp"
#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"

#include <sys/stat.h>

#include <iostream>
#include <memory>

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

struct BatchArgs {
    std::string manifest;
    std::string out;
    std::string shard = "0/1";
    unsigned threads = 0;
    std::string emit;
    SlurmOptions slurm;
    std::uint32_t merge = 0;
};

void writeScript(const fs::path& file, const std::string& text) {
    writeFileAtomically(file, [&](std::ostream& os) { os << text; });
    ::chmod(file.c_str(), 0755);
}

void emitSlurm(const BatchArgs& args) {
    if (args.emit != "slurm") {
        throw InvalidInput("--emit " + args.emit + ": only slurm is known (see the README for Kubernetes)");
    }
    const BatchManifest manifest = readManifest(args.manifest);
    const fs::path out = fs::absolute(args.out).lexically_normal();
    const fs::path facsmap = fs::canonical("/proc/self/exe");
    const std::string array = sbatchArrayScript(facsmap, manifest.file, out, args.slurm);
    const std::string merge = sbatchMergeScript(facsmap, manifest.file, out, args.slurm);
    fs::create_directories(out / "logs");
    writeScript(out / "batch.sbatch", array);
    writeScript(out / "merge.sbatch", merge);
    std::cout << "wrote " << (out / "batch.sbatch").string() << " (" << args.slurm.shards << " array tasks over "
              << manifest.targets.size() << " targets) and " << (out / "merge.sbatch").string() << "\nsubmit:\n"
              << "  jid=$(sbatch --parsable " << (out / "batch.sbatch").string() << ")\n"
              << "  sbatch --dependency=afterany:$jid " << (out / "merge.sbatch").string() << "\n";
}

void merge(const BatchArgs& args) {
    const BatchManifest manifest = readManifest(args.manifest);
    std::vector<ShardSummary> shards;
    for (std::uint32_t i = 0; i < args.merge; ++i) {
        shards.push_back(readShardSummary(shardSummaryPath(args.out, Shard{i, args.merge})));
    }
    const std::size_t failed = writeMergedSummary(manifest, shards, args.out);
    if (failed > 0) {
        throw Error("batch: " + std::to_string(failed) + " of " + std::to_string(manifest.targets.size()) +
                    " targets failed (" + (fs::path(args.out) / "summary.json").string() + " says why)");
    }
}

} // namespace

void addBatchCommand(CLI::App& app) {
    auto args = std::make_shared<BatchArgs>();
    CLI::App* cmd = app.add_subcommand("batch", "run a manifest's jobs (transfer, render, export) on many targets: "
                                                "sharded, resumable, on one machine or a Slurm job array");
    cmd->add_option("manifest", args->manifest, "batch manifest JSON")->required();
    cmd->add_option("--out", args->out, "output directory: DIR/<target id>/ per target")->required();
    auto* shard =
        cmd->add_option("--shard", args->shard, "run shard I of N (0-based), e.g. 3/16")->capture_default_str();
    cmd->add_option("--threads", args->threads, "threads of the transfer (0: the cores); results do not depend on it")
        ->check(CLI::Range(0U, 256U));
    auto* emit = cmd->add_option("--emit", args->emit, "write scheduler scripts instead of running: slurm");
    auto* shards = cmd->add_option("--shards", args->slurm.shards, "with --emit: array tasks (shards)")->needs(emit);
    cmd->add_option("--cpus-per-task", args->slurm.cpusPerTask, "with --emit: CPUs per task")->needs(emit);
    cmd->add_option("--time", args->slurm.time, "with --emit: time limit per task")->needs(emit);
    cmd->add_option("--mem", args->slurm.memory, "with --emit: memory per task")->needs(emit);
    cmd->add_option("--partition", args->slurm.partition, "with --emit: partition")->needs(emit);
    cmd->add_option("--job-name", args->slurm.jobName, "with --emit: job name")->needs(emit);
    emit->needs(shards);
    cmd->add_option("--merge", args->merge, "gather the summaries of N shards into DIR/summary.json")
        ->excludes(emit)
        ->excludes(shard)
        ->check(CLI::Range(1U, 100000U));
    cmd->callback([args] {
        if (!args->emit.empty()) {
            emitSlurm(*args);
        } else if (args->merge > 0) {
            merge(*args);
        } else {
            const BatchManifest manifest = readManifest(args->manifest);
            runBatchShard(manifest, parseShard(args->shard), args->out, args->threads);
        }
    });
}

} // namespace facsmap::cli
