#pragma once
/// @file
/// What a shard did (DIR/shards/shard-I-of-N.json, with its seconds) and the merge of all shards
/// (DIR/summary.json: deterministic, so a sharded, killed and resumed run gives the same file as one clean run).

#include "facsmap/batch/manifest.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace facsmap {

struct JobOutcome {
    std::string job;
    std::string status; ///< "done" (ran now), "skipped" (verified from an earlier run) or "failed"
    double seconds = 0.0;
    std::string reason; ///< the one-line error when failed
};

struct TargetOutcome {
    std::string id;
    std::vector<JobOutcome> jobs; ///< up to the first failure
    bool failed() const;
};

struct ShardSummary {
    Shard shard;
    std::vector<TargetOutcome> targets;
    double seconds = 0.0;
};

/// DIR/shards/shard-I-of-N.json
std::filesystem::path shardSummaryPath(const std::filesystem::path& out, Shard shard);

/// JSON text of a shard summary: counts (done, skipped, failed targets), seconds, and every target's jobs.
std::string shardSummaryJson(const ShardSummary& summary);

/// Parses what shardSummaryJson wrote. @throws IoError naming `origin`.
ShardSummary parseShardSummary(const std::string& text, const std::filesystem::path& origin);

/// Reads a shard summary file. @throws IoError naming the file: "missing" (the shard has not finished) or not one.
ShardSummary readShardSummary(const std::filesystem::path& file);

/// The merged summary of every shard of a run: each target of the manifest once, in manifest order, "ok" or "failed"
/// with its failed job and reason; the totals. No timings (they are in the shard files).
/// @throws InvalidInput naming the shard file missing, a target no shard reports, or shards of different counts.
std::string mergeShardSummaries(const BatchManifest& manifest, const std::vector<ShardSummary>& shards);

} // namespace facsmap
