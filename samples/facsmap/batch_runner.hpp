#pragma once
// The part of `facsmap batch` that runs a shard: the jobs of every target, skipping the verified ones, recording
// each, writing the shard summary. The commands' own code does the work (transfer_command.hpp, render_command.hpp,
// export_command.hpp), so a batch result is exactly what the single commands write.

#include "facsmap/batch/batch_summary.hpp"
#include "facsmap/batch/manifest.hpp"

#include <filesystem>

namespace facsmap::cli {

/// Runs `shard` of the manifest into `out` and writes its summary (and, for an unsharded run, DIR/summary.json).
/// @throws Error when the source cannot be read (no target could succeed), and, after the summary is written, when a
///         target failed (so the process exits non-zero and a scheduler sees the task fail).
void runBatchShard(const BatchManifest& manifest, Shard shard, const std::filesystem::path& out, unsigned threads);

/// Writes DIR/summary.json (atomically) from the shards' summaries; returns how many targets failed.
std::size_t writeMergedSummary(const BatchManifest& manifest, const std::vector<ShardSummary>& shards,
                               const std::filesystem::path& out);

} // namespace facsmap::cli
