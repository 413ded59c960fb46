// facsmap bench crowd: N faces a frame, as one Crowd (facsmap/playback/crowd.hpp) against N separate Players on the
// same device in the same run. N in {1, 8, 64, 256} instances of {10k, 100k} dense vertices, of one rig and of 4
// different rigs (case suffix -4rigs). The rigs are the synthetic face (fixtures/synthetic_face.hpp) at a crowd
// level of detail (resolution 40: ~1.2k template vertices, its 20 AUs and ICT-FaceKit's FACS table) sampled
// densely; every instance plays happiness at its own time. Per case: GPU milliseconds of a crowd frame and of the
// N Players' frames (timestamps, medians; the players' frame is the sum of their N frames), CPU milliseconds to
// record a crowd frame into a command buffer, dispatches and submits a frame, device allocations and bytes (rig
// assets included), and what a further instance of one rig costs on the device besides its outputs.
// FACSMAP_CROWD_CASES (comma-separated case names) restricts the run to those cases.

#include "bench_registry.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/playback/crowd.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace facsmap::cli {
namespace {

std::shared_ptr<const RigAsset> crowdAsset(const Context& context, int resolution, std::size_t dense,
                                           std::uint64_t seed) {
    SampledRigOptions options;
    options.densePoints = dense;
    options.seed = seed;
    return RigAsset::create(context, buildPlaybackRig(makeSyntheticSampledRig(resolution, options)));
}

} // namespace

void benchCrowd(BenchEnv& env) {
    const Context context;
    const std::string device = context.deviceName();
    auto add = [&](const std::string& caseName, const std::string& metric, double value, const std::string& unit) {
        env.report.add({"crowd", caseName, metric, value, unit, device});
    };
    const Recipe happiness = builtinRecipe("happiness");
    const int frames = env.quick ? 5 : 15;
    const std::vector<std::uint32_t> counts =
        env.quick ? std::vector<std::uint32_t>{1, 8} : std::vector<std::uint32_t>{1, 8, 64, 256};
    const std::vector<std::size_t> sizes =
        env.quick ? std::vector<std::size_t>{10'000} : std::vector<std::size_t>{10'000, 100'000};

    // A command buffer of the bench's own, as a host's, for the record timing.
    const vk::raii::CommandPool pool(
        context.device(),
        vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, context.queueFamily()));
    vk::raii::CommandBuffers hostBuffers(context.device(),
                                         vk::CommandBufferAllocateInfo(*pool, vk::CommandBufferLevel::ePrimary, 1));

    for (const std::size_t dense : sizes) {
        // One rig, and four (different templates and samplings).
        std::vector<std::shared_ptr<const RigAsset>> rigs;
        for (int r = 0; r < 4; ++r) {
            rigs.push_back(crowdAsset(context, 40 + 4 * r, dense, 1 + static_cast<std::uint64_t>(r)));
        }
        const RigAsset& first = *rigs.front();
        std::fprintf(stderr, "crowd: rigs of %zu dense vertices, templates of %u..%u vertices, %u AUs\n", dense,
                     first.templateVertices(), rigs.back()->templateVertices(), first.auCount());
        // The single-instance crowd, for what a further instance costs.
        const std::vector<std::shared_ptr<const RigAsset>> single = {rigs.front()};
        const vk::DeviceSize singleBytes = Crowd(single).deviceBytes();

        for (const std::uint32_t n : counts) {
            for (const bool mixed : {false, true}) {
                if (mixed && n < 4) continue;
                const std::string name =
                    "crowd-" + std::to_string(n) + "x" + std::to_string(dense / 1000) + "k" + (mixed ? "-4rigs" : "");
                if (!caseSelected("FACSMAP_CROWD_CASES", name)) continue;
                std::vector<std::shared_ptr<const RigAsset>> instances;
                for (std::uint32_t k = 0; k < n; ++k) {
                    instances.push_back(rigs[mixed ? k % 4 : 0]);
                }
                vk::DeviceSize assetBytes = 0;
                std::size_t assetAllocations = 0;
                for (int r = 0; r < (mixed ? 4 : 1); ++r) {
                    assetBytes += rigs[r]->deviceBytes();
                    assetAllocations += rigs[r]->allocations();
                }
                std::fprintf(stderr, "crowd: %s\n", name.c_str());

                double crowdMs = 0.0, recordMs = 0.0;
                {
                    Crowd crowd(instances);
                    for (std::uint32_t k = 0; k < n; ++k) {
                        crowd.setRecipe(k, happiness);
                    }
                    std::vector<double> gpu, record, blend, normals, map;
                    for (int f = 0; f < frames + 1; ++f) {
                        for (std::uint32_t k = 0; k < n; ++k) {
                            crowd.setTime(k, 0.05 * f + 0.013 * k);
                        }
                        const PlayerFrame frame = crowd.submit();
                        crowd.wait(frame);
                        if (f > 0) { // the first compiles the shaders
                            gpu.push_back(crowd.gpuMilliseconds(frame));
                            const PlayerStepTimes steps = crowd.stepMilliseconds(frame);
                            blend.push_back(steps.blend);
                            normals.push_back(steps.normals);
                            map.push_back(steps.map);
                        }
                        // Recording alone (parameters written, commands recorded), into a host's command buffer.
                        const vk::CommandBuffer cmd = *hostBuffers[0];
                        cmd.reset();
                        cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
                        const Stopwatch watch;
                        (void)crowd.record(cmd, 1 - frame.slot);
                        record.push_back(watch.seconds() * 1e3);
                        cmd.end();
                    }
                    crowdMs = median(gpu);
                    recordMs = median(record);
                    add(name, "gpu_ms", crowdMs, "ms");
                    add(name, "blend_ms", median(blend), "ms");
                    add(name, "normals_ms", median(normals), "ms");
                    add(name, "map_ms", median(map), "ms");
                    add(name, "cpu_record_ms", recordMs, "ms");
                    add(name, "dispatches_per_frame", crowd.dispatchesPerFrame(), "1");
                    add(name, "submits_per_frame", 1, "1");
                    add(name, "allocations", static_cast<double>(crowd.allocations() + assetAllocations), "1");
                    add(name, "device_bytes", static_cast<double>(crowd.deviceBytes() + assetBytes) / 1e6, "MB");
                    if (!mixed && n > 1) {
                        const double further = static_cast<double>(crowd.deviceBytes() - singleBytes) / (n - 1);
                        const double outputs = 2.0 * static_cast<double>(crowd.outputOffset(1) - crowd.outputOffset(0));
                        add(name, "further_instance_bytes", further / 1024.0, "KiB");
                        add(name, "further_instance_beyond_outputs", (further - outputs) / 1024.0, "KiB");
                    }
                }
                {
                    // N Players on the same assets (nothing uploaded twice), each its own submit a frame.
                    std::vector<std::unique_ptr<Player>> players;
                    const vk::DeviceSize before = context.allocatedBytes();
                    const std::size_t allocationsBefore = context.allocationCount();
                    for (std::uint32_t k = 0; k < n; ++k) {
                        players.push_back(std::make_unique<Player>(instances[k]));
                        players.back()->setRecipe(happiness);
                    }
                    const vk::DeviceSize playerBytes = context.allocatedBytes() - before;
                    const std::size_t playerAllocations = context.allocationCount() - allocationsBefore;
                    std::vector<double> gpu;
                    std::vector<PlayerFrame> submitted(n);
                    const int playerFrames = n >= 64 ? std::min(frames, 5) : frames;
                    for (int f = 0; f < playerFrames + 1; ++f) {
                        for (std::uint32_t k = 0; k < n; ++k) {
                            submitted[k] = players[k]->submit(0.05 * f + 0.013 * k);
                        }
                        double sum = 0.0;
                        for (std::uint32_t k = 0; k < n; ++k) {
                            players[k]->wait(submitted[k]);
                            sum += players[k]->gpuMilliseconds(submitted[k]);
                        }
                        if (f > 0) gpu.push_back(sum);
                    }
                    const double playersMs = median(gpu);
                    add(name, "players_gpu_ms", playersMs, "ms");
                    add(name, "players_dispatches_per_frame", 3.0 * n, "1");
                    add(name, "players_submits_per_frame", n, "1");
                    add(name, "players_allocations", static_cast<double>(playerAllocations + assetAllocations), "1");
                    add(name, "players_device_bytes", static_cast<double>(playerBytes + assetBytes) / 1e6, "MB");
                    add(name, "speedup_vs_players", playersMs / crowdMs, "1");
                }
            }
        }
    }
}

} // namespace facsmap::cli
