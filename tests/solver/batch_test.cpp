#include "facsmap/batch/batch_summary.hpp"
#include "facsmap/batch/done_record.hpp"
#include "facsmap/batch/manifest.hpp"
#include "facsmap/batch/slurm_script.hpp"
#include "facsmap/core/checksum.hpp"
#include "facsmap/core/error.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <numeric>
#include <set>
#include <string>
#include <vector>

namespace facsmap {
namespace {

namespace fs = std::filesystem;

// The smallest form the issue asks every manifest reader to accept.
const char* kManifest = R"({"source": {"neutral": "src/n.obj", "shapes": "src/shapes", "landmarks": "src/l.json",
  "region": "0-11247"},
 "targets": [{"id": "a", "mesh": "t/a.obj", "landmarks": "t/a.json"},
             {"id": "b", "mesh": "/abs/b.ply", "landmarks": "t/b.json", "region": "0-99"}],
 "jobs": ["transfer", {"render": {"recipes": ["happiness"], "size": "256x256"}}]})";

std::string messageOf(const std::function<void()>& action) {
    try {
        action();
    } catch (const Error& e) {
        return e.what();
    }
    return "";
}

void writeText(const fs::path& file, const std::string& text) {
    fs::create_directories(file.parent_path());
    std::ofstream(file, std::ios::binary) << text;
}

TEST(BatchManifest, TheIssueFormParsesWithPathsRelativeToTheManifest) {
    const BatchManifest m = parseManifest(kManifest, "/data/m.json", "/data");
    EXPECT_EQ(m.source.neutral, fs::path("/data/src/n.obj"));
    EXPECT_EQ(m.source.shapes, fs::path("/data/src/shapes"));
    EXPECT_EQ(m.source.region, "0-11247");
    ASSERT_EQ(m.targets.size(), 2U);
    EXPECT_EQ(m.targets[0].mesh, fs::path("/data/t/a.obj"));
    EXPECT_EQ(m.targets[1].mesh, fs::path("/abs/b.ply"));
    EXPECT_EQ(m.targets[1].region, "0-99");
    ASSERT_EQ(m.jobs.size(), 2U);
    EXPECT_EQ(m.jobs[0].kind, BatchJob::Kind::Transfer);
    ASSERT_EQ(m.jobs[1].kind, BatchJob::Kind::Render);
    ASSERT_EQ(m.jobs[1].render.recipes.size(), 1U);
    EXPECT_EQ(m.jobs[1].render.recipes[0].name, "happiness");
    EXPECT_EQ(m.jobs[1].render.recipes[0].recipe, "happiness"); // built-in: not a path
    EXPECT_EQ(m.jobs[1].render.size, "256x256");
}

TEST(BatchManifest, OptionsKeyChangesWithTheOptions) {
    const BatchManifest a = parseManifest(kManifest, "m.json", "/data");
    std::string edited = kManifest;
    edited.replace(edited.find("256x256"), 7, "512x512");
    const BatchManifest b = parseManifest(edited, "m.json", "/data");
    EXPECT_EQ(a.jobs[0].optionsKey(), b.jobs[0].optionsKey());
    EXPECT_NE(a.jobs[1].optionsKey(), b.jobs[1].optionsKey());
}

TEST(BatchManifest, StimuliFolderListsItsRecipesInNameOrder) {
    test::ScratchDir dir("batch-stimuli");
    writeText(dir / "stim/stimulus_000001.json", "{}");
    writeText(dir / "stim/stimulus_000000.json", "{}");
    writeText(dir / "stim/trials.csv", "x");
    writeText(dir / "stim/stimuli.json", "{}"); // the parameters, not a recipe
    std::string text = kManifest;
    const std::string recipes = "\"recipes\": [\"happiness\"]";
    text.replace(text.find(recipes), recipes.size(), "\"stimuli\": \"stim\"");
    const BatchManifest m = parseManifest(text, dir / "m.json", dir.path());
    ASSERT_EQ(m.jobs[1].render.recipes.size(), 2U);
    EXPECT_EQ(m.jobs[1].render.recipes[0].name, "stimulus_000000");
    EXPECT_EQ(m.jobs[1].render.recipes[1].recipe, (dir / "stim/stimulus_000001.json").string());
}

TEST(BatchManifest, MistakesAreRefusedNamingTheFileAndTheKey) {
    auto problem = [](std::string text, const std::string& from, const std::string& to) {
        text.replace(text.find(from), from.size(), to);
        return messageOf([&] { (void)parseManifest(text, "m.json", "/data"); });
    };
    EXPECT_NE(problem(kManifest, "\"region\": \"0-11247\"", "\"regoin\": \"0\"")
                  .find("m.json: \"source\": unknown key \"regoin\""),
              std::string::npos);
    EXPECT_NE(problem(kManifest, "\"id\": \"b\"", "\"id\": \"a\"").find("used twice"), std::string::npos);
    EXPECT_NE(problem(kManifest, "\"id\": \"b\"", "\"id\": \"../b\"").find("names a folder"), std::string::npos);
    EXPECT_NE(problem(kManifest, "\"id\": \"b\"", "\"id\": \".b\"").find("names a folder"), std::string::npos);
    EXPECT_NE(problem(kManifest, "\"jobs\": [\"transfer\", ", "\"jobs\": [").find("first job must be \"transfer\""),
              std::string::npos);
    EXPECT_NE(problem(kManifest, "\"transfer\"", "\"transfre\"").find("job \"transfre\""), std::string::npos);
    EXPECT_NE(problem(kManifest, "\"mesh\": \"t/a.obj\", ", "").find("target 0: missing \"mesh\""), std::string::npos);
    EXPECT_NE(problem(kManifest, "\"recipes\": [\"happiness\"], ", "").find("give \"recipes\" or \"stimuli\""),
              std::string::npos);
    EXPECT_NE(problem(kManifest, "\"jobs\": [", "\"jobs\": [\"transfer\", ").find("listed twice"), std::string::npos);
    EXPECT_NE(messageOf([] { (void)parseManifest("{\"source\": ", "m.json", "/data"); }).find("m.json: malformed JSON"),
              std::string::npos);
    EXPECT_NE(messageOf([] { (void)readManifest("/nonexistent/m.json"); }).find("/nonexistent/m.json"),
              std::string::npos);
}

TEST(BatchShard, ParsesOnlyValidShards) {
    EXPECT_EQ(parseShard("3/16").index, 3U);
    EXPECT_EQ(parseShard("3/16").count, 16U);
    for (const char* bad : {"4/4", "1/0", "-1/2", "a/b", "1", "1/2/3", "/2", "1/", " 1/2"}) {
        EXPECT_THROW((void)parseShard(bad), InvalidInput) << bad;
    }
}

TEST(BatchShard, ShardsPartitionTheTargets) {
    BatchManifest m;
    for (int i = 0; i < 23; ++i) {
        m.targets.push_back(BatchTarget{"t" + std::to_string(i), {}, {}, {}});
    }
    for (std::uint32_t n : {1U, 2U, 4U, 7U, 23U, 40U}) {
        std::vector<int> seen(23, 0);
        std::size_t largest = 0;
        std::size_t smallest = 1000;
        for (std::uint32_t i = 0; i < n; ++i) {
            const std::vector<std::size_t> part = shardTargets(m, Shard{i, n});
            EXPECT_EQ(part, shardTargets(m, Shard{i, n})); // deterministic
            largest = std::max(largest, part.size());
            smallest = std::min(smallest, part.size());
            for (std::size_t t : part) {
                ++seen[t];
            }
        }
        EXPECT_TRUE(std::all_of(seen.begin(), seen.end(), [](int c) { return c == 1; })) << n << " shards";
        EXPECT_LE(largest - smallest, 1U) << "balanced";
    }
}

TEST(Checksum, FileChecksumEqualsTheChecksumOfItsBytes) {
    test::ScratchDir dir("checksum");
    std::vector<std::uint8_t> bytes(3 * (1 << 20) + 77);
    std::iota(bytes.begin(), bytes.end(), std::uint8_t{3});
    // Sizes around the 8- and 32-byte steps and the 1 MiB read block.
    for (std::size_t size : {0UL, 1UL, 7UL, 8UL, 31UL, 32UL, 33UL, 100UL, (1UL << 20) - 1, 1UL << 20, bytes.size()}) {
        const std::span<const std::uint8_t> part(bytes.data(), size);
        std::ofstream(dir / "f", std::ios::binary)
            .write(reinterpret_cast<const char*>(part.data()), static_cast<std::streamsize>(size));
        EXPECT_EQ(fileChecksum(dir / "f"), checksum64(part)) << size;
    }
    std::vector<std::uint8_t> other = bytes;
    other[1000] ^= 1;
    EXPECT_NE(checksum64(other), checksum64(bytes));
    EXPECT_EQ(checksumHex(0xabcULL), "0000000000000abc");
    EXPECT_THROW((void)fileChecksum(dir / "missing"), IoError);
}

TEST(DoneRecord, RoundTripsAndFindsDamagedFiles) {
    test::ScratchDir dir("done-record");
    writeText(dir / "rig.facsrig", "rig bytes");
    writeText(dir / "render/happiness/frame_00000.png", "png");
    writeText(dir / "render/happiness/frame_00001.png", "png 2");
    DoneRecord record;
    record.put(JobRecord{"render", "key-1", checksumFiles(dir.path(), "render")});
    record.put(JobRecord{"transfer", "key-0", {RecordedFile{"rig.facsrig", fileChecksum(dir / "rig.facsrig")}}});
    ASSERT_EQ(record.find("render")->files.size(), 2U);
    EXPECT_EQ(record.find("render")->files[0].path, "render/happiness/frame_00000.png");
    writeDoneRecord(dir / "done.json", record);
    const DoneRecord back = readDoneRecord(dir / "done.json");
    ASSERT_EQ(back.jobs.size(), 2U);
    EXPECT_EQ(*back.find("render"), *record.find("render"));
    EXPECT_TRUE(filesIntact(dir.path(), *back.find("render")));

    writeText(dir / "render/happiness/frame_00001.png", "png 3"); // same size, other bytes
    EXPECT_FALSE(filesIntact(dir.path(), *back.find("render")));
    fs::remove(dir / "rig.facsrig");
    EXPECT_FALSE(filesIntact(dir.path(), *back.find("transfer")));

    writeText(dir / "done.json", "{\"jobs\": [{\"job\": 1");
    EXPECT_TRUE(readDoneRecord(dir / "done.json").jobs.empty()) << "a damaged record means: redo everything";
    EXPECT_TRUE(readDoneRecord(dir / "missing.json").jobs.empty());
    record.drop("render");
    EXPECT_EQ(record.find("render"), nullptr);
}

ShardSummary shardOf(std::uint32_t index, std::uint32_t count, std::vector<TargetOutcome> targets) {
    return ShardSummary{Shard{index, count}, std::move(targets), 1.5};
}

TEST(BatchSummary, ShardSummaryRoundTripsAndMergeFollowsTheManifest) {
    const BatchManifest m = parseManifest(kManifest, "/data/m.json", "/data");
    const ShardSummary s0 = shardOf(
        0, 2,
        {TargetOutcome{"a", {JobOutcome{"transfer", "skipped", 0.1, ""}, JobOutcome{"render", "done", 2.0, ""}}}});
    const ShardSummary s1 =
        shardOf(1, 2, {TargetOutcome{"b", {JobOutcome{"transfer", "failed", 0.2, "b.ply: no such file"}}}});
    const ShardSummary back = parseShardSummary(shardSummaryJson(s1), "s1.json");
    ASSERT_EQ(back.targets.size(), 1U);
    EXPECT_EQ(back.targets[0].jobs[0].reason, "b.ply: no such file");
    EXPECT_TRUE(back.targets[0].failed());
    EXPECT_EQ(shardSummaryPath("/out", Shard{1, 2}), fs::path("/out/shards/shard-1-of-2.json"));

    const std::string merged = mergeShardSummaries(m, {s1, s0});
    EXPECT_EQ(merged, mergeShardSummaries(m, {s0, s1})) << "independent of the shard order";
    EXPECT_LT(merged.find("\"a\""), merged.find("\"b\"")) << "manifest order";
    EXPECT_NE(merged.find("\"reason\": \"b.ply: no such file\""), std::string::npos);
    EXPECT_EQ(merged.find("seconds"), std::string::npos) << "no timings: the merge is deterministic";
    // The same outcome whether a job ran now or was verified from an earlier run.
    const ShardSummary s0Again = shardOf(
        0, 2, {TargetOutcome{"a", {JobOutcome{"transfer", "done", 3.0, ""}, JobOutcome{"render", "done", 2.5, ""}}}});
    EXPECT_EQ(mergeShardSummaries(m, {s0Again, s1}), merged);

    EXPECT_NE(messageOf([&] { (void)mergeShardSummaries(m, {s0}); }).find("shard 0 is of a run in 2 shards"),
              std::string::npos);
    EXPECT_NE(messageOf([&] {
                  (void)mergeShardSummaries(m, {s0, shardOf(1, 2, {})});
              }).find("target \"b\""),
              std::string::npos);
    EXPECT_THROW((void)parseShardSummary("{\"shard\": 0}", "s.json"), IoError);
}

TEST(SlurmScript, ArrayTaskPerShardAndAMergeAfter) {
    SlurmOptions options;
    options.shards = 4;
    options.cpusPerTask = 2;
    options.partition = "cpu";
    const std::string array = sbatchArrayScript("/opt/facsmap/bin/facsmap", "/data/it's.json", "/scratch/out", options);
    EXPECT_EQ(array.rfind("#!/bin/bash\n", 0), 0U);
    EXPECT_NE(array.find("#SBATCH --array=0-3\n"), std::string::npos);
    EXPECT_NE(array.find("#SBATCH --cpus-per-task=2\n"), std::string::npos);
    EXPECT_NE(array.find("#SBATCH --partition=cpu\n"), std::string::npos);
    EXPECT_NE(array.find("#SBATCH --output=/scratch/out/logs/shard-%a.job-%A.log\n"), std::string::npos);
    EXPECT_NE(array.find("exec '/opt/facsmap/bin/facsmap' batch '/data/it'\\''s.json' --out '/scratch/out' "
                         "--shard \"${SLURM_ARRAY_TASK_ID}/4\" --threads \"${SLURM_CPUS_PER_TASK:-2}\"\n"),
              std::string::npos)
        << array;
    const std::string merge = sbatchMergeScript("/opt/facsmap/bin/facsmap", "/data/m.json", "/scratch/out", options);
    EXPECT_NE(merge.find("--merge 4\n"), std::string::npos);
    EXPECT_EQ(merge.find("--array"), std::string::npos);

    EXPECT_THROW((void)sbatchArrayScript("facsmap", "/m.json", "/out", options), InvalidInput);
    options.time = "four hours";
    EXPECT_THROW(validateSlurmOptions(options), InvalidInput);
    options.time = "1-12:00:00";
    EXPECT_NO_THROW(validateSlurmOptions(options));
    options.partition = "cpu; rm -rf /";
    EXPECT_THROW(validateSlurmOptions(options), InvalidInput);
    options.partition = "";
    options.shards = 0;
    EXPECT_THROW(validateSlurmOptions(options), InvalidInput);
}

} // namespace
} // namespace facsmap
