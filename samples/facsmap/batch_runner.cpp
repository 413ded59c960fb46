#include "batch_runner.hpp"

#include "export_command.hpp"
#include "output_directory.hpp"
#include "render_command.hpp"
#include "source_loading.hpp"
#include "transfer_command.hpp"

#include "facsmap/batch/done_record.hpp"
#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/checksum.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/core/stopwatch.hpp"

#include <cstdio>
#include <iostream>
#include <optional>

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

// What a job's key says about a file it reads: its path and checksum.
std::string fileKey(const fs::path& file) {
    return file.empty() ? std::string("-") : file.string() + "=" + checksumHex(fileChecksum(file));
}

// Everything the transfers read from the source side, so a changed shape reruns every transfer.
std::string sourceKey(const BatchSource& source) {
    std::string key = fileKey(source.neutral) + ";" + fileKey(source.landmarks) + ";" + source.region + ";" +
                      fileKey(source.templateMesh) + ";" + fileKey(source.templateLandmarks) + ";" +
                      source.templateRegion;
    for (const fs::path& shape : shapeFiles({source.shapes.string()})) {
        key += ";" + fileKey(shape);
    }
    return key;
}

std::string reasonOf(const std::exception& e) {
    if (const auto* fsError = dynamic_cast<const fs::filesystem_error*>(&e)) {
        return fsError->path1().string() + ": " + fsError->code().message();
    }
    return e.what();
}

class ShardRunner {
  public:
    ShardRunner(const BatchManifest& manifest, Shard shard, fs::path out, unsigned threads)
        : manifest_(manifest), shard_(shard), out_(fs::absolute(std::move(out)).lexically_normal()), threads_(threads),
          sourceKey_(sourceKey(manifest.source)) {}

    ShardSummary run() {
        const Stopwatch clock;
        ShardSummary summary{shard_, {}, 0.0};
        fs::create_directories(out_ / "shards");
        const std::string summaryName = shardSummaryPath(out_, shard_).filename().string();
        removeStalePartials(out_ / "shards", [&](const std::string& name) { return name == summaryName; });
        const std::vector<std::size_t> targets = shardTargets(manifest_, shard_);
        for (std::size_t k = 0; k < targets.size(); ++k) {
            const BatchTarget& target = manifest_.targets[targets[k]];
            std::printf("batch shard %u/%u: target %zu of %zu: %s\n", shard_.index, shard_.count, k + 1, targets.size(),
                        target.id.c_str());
            std::fflush(stdout);
            summary.targets.push_back(runTarget(target));
            summary.seconds = clock.seconds();
            // After every target: a killed shard still says how far it got.
            writeSummary(summary);
        }
        const TransferCache::Counts shared = transferCache_.counts();
        if (shared.factorsBuilt + shared.factorsShared > 0) {
            std::printf(
                "batch shard %u/%u: transfer factorisations %zu built, %zu shared; source transforms %zu built, "
                "%zu shared\n",
                shard_.index, shard_.count, shared.factorsBuilt, shared.factorsShared, shared.sourcesBuilt,
                shared.sourcesShared);
        }
        return summary;
    }

  private:
    TargetOutcome runTarget(const BatchTarget& target) {
        const fs::path folder = out_ / target.id;
        // This shard owns the target: whatever a killed run left of it goes, on whichever node that run was.
        const auto everything = [](const std::string&) { return true; };
        removeStalePartials(out_, [&](const std::string& name) { return name == target.id; });
        fs::create_directories(folder);
        removeStalePartials(folder, everything);
        if (fs::is_directory(folder / "render")) {
            removeStalePartials(folder / "render", everything);
        }
        DoneRecord record = readDoneRecord(folder / "done.json");
        TargetOutcome outcome{target.id, {}};
        for (const BatchJob& job : manifest_.jobs) {
            const Stopwatch clock;
            JobOutcome result{job.name(), "done", 0.0, {}};
            try {
                const std::string key = jobKey(job, target, folder);
                const JobRecord* done = record.find(job.name());
                if (done != nullptr && done->key == key && filesIntact(folder, *done)) {
                    result.status = "skipped";
                } else {
                    // The old entry may stay until the job is done: files it no longer matches fail its checksums.
                    record.put(JobRecord{job.name(), key, runJob(job, target, folder)});
                    writeDoneRecord(folder / "done.json", record);
                }
            } catch (const std::exception& e) {
                result.status = "failed";
                result.reason = reasonOf(e);
            }
            result.seconds = clock.seconds();
            std::printf("  %s: %s %s (%.2f s)%s%s\n", target.id.c_str(), job.name().c_str(), result.status.c_str(),
                        result.seconds, result.reason.empty() ? "" : ": ", result.reason.c_str());
            std::fflush(stdout);
            outcome.jobs.push_back(result);
            if (result.status == "failed") {
                break; // the later jobs read what this one writes
            }
        }
        return outcome;
    }

    std::string jobKey(const BatchJob& job, const BatchTarget& target, const fs::path& folder) const {
        std::string key = job.optionsKey();
        if (job.kind == BatchJob::Kind::Transfer) {
            return key + ";" + sourceKey_ + ";" + fileKey(target.mesh) + ";" + fileKey(target.landmarks) + ";" +
                   target.region;
        }
        key += ";rig=" + checksumHex(fileChecksum(folder / "rig.facsrig"));
        auto addRecipe = [&](const std::string& recipe) {
            key += ";" + (fs::path(recipe).is_absolute() ? fileKey(recipe) : recipe);
        };
        if (job.kind == BatchJob::Kind::Render) {
            for (const RenderRecipe& recipe : job.render.recipes) {
                addRecipe(recipe.recipe);
            }
        } else if (!job.exportJob.recipe.empty()) {
            addRecipe(job.exportJob.recipe);
        }
        return key;
    }

    std::vector<RecordedFile> runJob(const BatchJob& job, const BatchTarget& target, const fs::path& folder) {
        switch (job.kind) {
        case BatchJob::Kind::Transfer:
            return runTransferJob(target, folder);
        case BatchJob::Kind::Render:
            return runRenderJob(job.render, folder);
        case BatchJob::Kind::Export:
            return runExportJob(job.exportJob, target, folder);
        }
        return {};
    }

    std::vector<RecordedFile> runTransferJob(const BatchTarget& target, const fs::path& folder) {
        TransferArgs args = transferArgs();
        args.target = target.mesh.string();
        args.targetLandmarks = target.landmarks.string();
        args.targetRegion = target.region;
        args.out = folder.string();
        if (!source_) {
            source_ = readTransferSource(args); // once per shard, and only when a transfer has to run
        }
        // A rerun replaces the whole result: no shape of an earlier source is left behind.
        for (const char* name : {"rig.facsrig", "conformed.obj", "report.json"}) {
            fs::remove(folder / name);
        }
        fs::remove_all(folder / "shapes");
        transferOnto(args, *source_, &transferCache_);
        std::vector<RecordedFile> files;
        for (const char* name : {"conformed.obj", "report.json", "rig.facsrig"}) {
            files.push_back(RecordedFile{name, fileChecksum(folder / name)});
        }
        for (RecordedFile& shape : checksumFiles(folder, "shapes")) {
            files.push_back(std::move(shape));
        }
        return files;
    }

    std::vector<RecordedFile> runRenderJob(const RenderJob& job, const fs::path& folder) {
        fs::remove_all(folder / "render");
        for (const RenderRecipe& recipe : job.recipes) {
            RenderArgs args;
            args.rig = (folder / "rig.facsrig").string();
            args.recipe = recipe.recipe;
            args.out = (folder / "render" / recipe.name).string();
            args.size = job.size;
            args.fps = job.fps;
            args.view = job.view;
            args.peak = job.peak;
            args.samples = job.samples;
            renderAnimation(args);
        }
        return checksumFiles(folder, "render");
    }

    std::vector<RecordedFile> runExportJob(const ExportJob& job, const BatchTarget& target, const fs::path& folder) {
        ExportArgs args;
        args.rig = (folder / "rig.facsrig").string();
        args.out = (folder / (target.id + ".glb")).string();
        args.recipe = job.recipe;
        runExport(args);
        return {RecordedFile{target.id + ".glb", fileChecksum(args.out)}};
    }

    TransferArgs transferArgs() const {
        const BatchSource& source = manifest_.source;
        TransferArgs args;
        args.sourceNeutral = source.neutral.string();
        args.sourceShapes = {source.shapes.string()};
        args.sourceLandmarks = source.landmarks.string();
        args.templateMesh = source.templateMesh.string();
        args.templateLandmarks = source.templateLandmarks.string();
        args.templateRegion = source.templateRegion;
        // The source's region: what is transferred. Without a template the source is its own template (transfer's
        // --template-region); with one, it is where the template is conformed and bound (--source-region).
        if (!source.region.empty()) {
            (source.templateMesh.empty() ? args.templateRegion : args.sourceRegion) = source.region;
        }
        args.threads = threads_;
        args.reportSeconds = false; // the outputs must not depend on the run; the seconds go to the summary
        return args;
    }

    void writeSummary(const ShardSummary& summary) const {
        const std::string text = shardSummaryJson(summary);
        writeFileAtomically(shardSummaryPath(out_, shard_), [&](std::ostream& os) { os << text; });
    }

    const BatchManifest& manifest_;
    Shard shard_;
    fs::path out_;
    unsigned threads_;
    std::string sourceKey_;
    std::optional<TransferSource> source_;
    // Targets of one template share the transfer's factorisation and the source's transforms (same bits).
    TransferCache transferCache_;
};

} // namespace

void runBatchShard(const BatchManifest& manifest, Shard shard, const fs::path& out, unsigned threads) {
    checkOutputDirectory(out);
    const ShardSummary summary = ShardRunner(manifest, shard, out, threads).run();
    std::size_t failed = 0;
    for (const TargetOutcome& target : summary.targets) {
        failed += target.failed() ? 1 : 0;
    }
    if (shard.count == 1) {
        (void)writeMergedSummary(manifest, {summary}, out);
    }
    std::printf("batch shard %u/%u: %zu targets, %zu failed, %.1f s (%s)\n", shard.index, shard.count,
                summary.targets.size(), failed, summary.seconds, shardSummaryPath(out, shard).c_str());
    if (failed > 0) {
        throw Error("batch: " + std::to_string(failed) + " of " + std::to_string(summary.targets.size()) +
                    " targets of shard " + std::to_string(shard.index) + "/" + std::to_string(shard.count) +
                    " failed (" + shardSummaryPath(out, shard).string() + " says why)");
    }
}

std::size_t writeMergedSummary(const BatchManifest& manifest, const std::vector<ShardSummary>& shards,
                               const fs::path& out) {
    const std::string text = mergeShardSummaries(manifest, shards);
    writeFileAtomically(out / "summary.json", [&](std::ostream& os) { os << text; });
    std::size_t failed = 0;
    for (const ShardSummary& shard : shards) {
        for (const TargetOutcome& target : shard.targets) {
            failed += target.failed() ? 1 : 0;
        }
    }
    std::printf("wrote %s (%zu targets, %zu failed)\n", (out / "summary.json").c_str(), manifest.targets.size(),
                failed);
    return failed;
}

} // namespace facsmap::cli
