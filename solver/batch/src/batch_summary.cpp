#include "facsmap/batch/batch_summary.hpp"

#include "facsmap/core/error.hpp"

#include "whole_file.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>

namespace facsmap {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

struct Counts {
    std::size_t done = 0, skipped = 0, failed = 0;
};

// A target is "failed" when a job failed, "skipped" when every job was verified from an earlier run, else "done".
Counts countTargets(const std::vector<TargetOutcome>& targets) {
    Counts counts;
    for (const TargetOutcome& t : targets) {
        if (t.failed()) {
            ++counts.failed;
        } else if (std::all_of(t.jobs.begin(), t.jobs.end(),
                               [](const JobOutcome& j) { return j.status == "skipped"; })) {
            ++counts.skipped;
        } else {
            ++counts.done;
        }
    }
    return counts;
}

} // namespace

bool TargetOutcome::failed() const {
    return std::any_of(jobs.begin(), jobs.end(), [](const JobOutcome& j) { return j.status == "failed"; });
}

fs::path shardSummaryPath(const fs::path& out, Shard shard) {
    return out / "shards" / ("shard-" + std::to_string(shard.index) + "-of-" + std::to_string(shard.count) + ".json");
}

std::string shardSummaryJson(const ShardSummary& summary) {
    const Counts counts = countTargets(summary.targets);
    Json targets = Json::array();
    for (const TargetOutcome& t : summary.targets) {
        Json jobs = Json::array();
        for (const JobOutcome& j : t.jobs) {
            Json job{{"job", j.job}, {"status", j.status}, {"seconds", j.seconds}};
            if (!j.reason.empty()) {
                job["reason"] = j.reason;
            }
            jobs.push_back(std::move(job));
        }
        targets.push_back(Json{{"id", t.id}, {"jobs", std::move(jobs)}});
    }
    const Json root{{"shard", summary.shard.index}, {"shards", summary.shard.count}, {"done", counts.done},
                    {"skipped", counts.skipped},    {"failed", counts.failed},       {"seconds", summary.seconds},
                    {"targets", std::move(targets)}};
    return root.dump(1) + "\n";
}

ShardSummary parseShardSummary(const std::string& text, const fs::path& origin) {
    try {
        const Json root = Json::parse(text);
        ShardSummary summary;
        summary.shard.index = root.at("shard").get<std::uint32_t>();
        summary.shard.count = root.at("shards").get<std::uint32_t>();
        summary.seconds = root.at("seconds").get<double>();
        for (const Json& t : root.at("targets")) {
            TargetOutcome target{t.at("id").get<std::string>(), {}};
            for (const Json& j : t.at("jobs")) {
                target.jobs.push_back(JobOutcome{j.at("job").get<std::string>(), j.at("status").get<std::string>(),
                                                 j.at("seconds").get<double>(), j.value("reason", std::string())});
            }
            summary.targets.push_back(std::move(target));
        }
        return summary;
    } catch (const std::exception& e) {
        throw IoError(origin, std::string("not a shard summary: ") + e.what());
    }
}

ShardSummary readShardSummary(const fs::path& file) {
    const std::optional<std::string> text = detail::readWholeFile(file);
    if (!text) {
        throw IoError(file, "missing: that shard has not finished (resubmit it, then merge again)");
    }
    return parseShardSummary(*text, file);
}

std::string mergeShardSummaries(const BatchManifest& manifest, const std::vector<ShardSummary>& shards) {
    std::map<std::string, const TargetOutcome*> byId;
    for (const ShardSummary& shard : shards) {
        if (shard.shard.count != shards.size()) {
            throw InvalidInput("merge: shard " + std::to_string(shard.shard.index) + " is of a run in " +
                               std::to_string(shard.shard.count) + " shards, not " + std::to_string(shards.size()));
        }
        for (const TargetOutcome& t : shard.targets) {
            byId[t.id] = &t;
        }
    }
    Json targets = Json::array();
    std::size_t ok = 0;
    std::size_t failed = 0;
    for (const BatchTarget& target : manifest.targets) {
        const auto it = byId.find(target.id);
        if (it == byId.end()) {
            throw InvalidInput("merge: no shard summary reports target \"" + target.id + "\" of " +
                               manifest.file.string());
        }
        Json entry{{"id", target.id}};
        const TargetOutcome& outcome = *it->second;
        if (outcome.failed()) {
            ++failed;
            const JobOutcome& job = outcome.jobs.back();
            entry["status"] = "failed";
            entry["job"] = job.job;
            entry["reason"] = job.reason;
        } else {
            ++ok;
            entry["status"] = "ok";
        }
        targets.push_back(std::move(entry));
    }
    const Json root{{"manifest", manifest.file.string()},
                    {"targets_ok", ok},
                    {"targets_failed", failed},
                    {"targets", std::move(targets)}};
    return root.dump(1) + "\n";
}

} // namespace facsmap
