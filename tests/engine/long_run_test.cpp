// Long runs (issue 21): 10,000 played frames and 1,000 rendered frames keep the process's memory flat. The slope of
// the resident set after a warm-up (the median over segments, memorySlope) must stay under 1 KiB a frame; a leak of
// one small allocation per frame (a descriptor set, a command buffer, a staging vector) shows as a steady climb. The
// figures are printed for the note; the bound is a correctness property, not a speed.

#include "process_memory.hpp"
#include "vulkan_fixture.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/render/offscreen_renderer.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace facsmap {
namespace {

using test::VulkanTest;

using test::residentBytes;

Rig sampledRig() {
    SampledRigOptions options;
    options.densePoints = 20'000;
    return makeSyntheticSampledRig(40, options);
}

// The resident set's slope per frame after `warmUp` calls of `frame`: the frames after the warm-up are cut into
// kSegments equal segments and the median of their slopes is returned. A leak climbs in every segment; a one-time
// step (a malloc arena or a driver thread's stack touched first when the machine is loaded, as seen once in CI) lands
// in one segment and moves the median by nothing. The device memory facsmap holds (Context::allocatedBytes, every
// allocation counted) must not change at all.
template <typename Frame>
double memorySlope(const Context& context, const char* what, std::size_t frames, std::size_t warmUp, Frame frame) {
    constexpr std::size_t kSegments = 5;
    const std::size_t segment = (frames - warmUp) / kSegments;
    std::vector<double> resident; // at the warm-up and at the end of each segment
    vk::DeviceSize deviceBefore = 0;
    for (std::size_t k = 0; k < warmUp + kSegments * segment; ++k) {
        if (k == warmUp) {
            deviceBefore = context.allocatedBytes();
        }
        if (k >= warmUp && (k - warmUp) % segment == 0) {
            resident.push_back(residentBytes());
        }
        frame(k);
    }
    resident.push_back(residentBytes());
    std::vector<double> slopes;
    std::string segments;
    for (std::size_t s = 0; s < kSegments; ++s) {
        slopes.push_back((resident[s + 1] - resident[s]) / static_cast<double>(segment));
        segments += (s ? ", " : "") + std::to_string(static_cast<long long>(slopes.back()));
    }
    std::vector<double> sorted = slopes;
    std::sort(sorted.begin(), sorted.end());
    const double slope = sorted[kSegments / 2];
    std::printf("%s: %zu frames, resident %.1f MiB after %zu, %.1f MiB at the end; bytes a frame in %zu segments of "
                "%zu frames: %s (median %.1f); device memory %.1f MiB after %zu and at the end %.1f MiB\n",
                what, warmUp + kSegments * segment, resident.front() / 1048576.0, warmUp, resident.back() / 1048576.0,
                kSegments, segment, segments.c_str(), slope, deviceBefore / 1048576.0, warmUp,
                context.allocatedBytes() / 1048576.0);
    EXPECT_EQ(context.allocatedBytes(), deviceBefore) << what << ": device memory grew";
    return slope;
}

TEST_F(VulkanTest, TenThousandPlayedFramesKeepMemoryFlat) {
    const PlaybackRig rig = buildPlaybackRig(sampledRig());
    PlayerOptions options;
    options.framesInFlight = 2;
    options.readback = true;
    Player player(ctx(), rig, options);
    const Recipe happiness = builtinRecipe("happiness"), surprise = builtinRecipe("surprise");
    // Warmed up once both recipes have been played (a slot's curve buffer grows to the larger one, once).
    const double slope = memorySlope(ctx(), "playback", 10'000, 2'500, [&](std::size_t k) {
        if (k % 1000 == 0) { // a new recipe now and then: each slot takes it at its next frame
            player.setRecipe(k % 2000 == 0 ? happiness : surprise);
        }
        const PlayerFrame frame = player.submit(0.004 * static_cast<double>(k % 1000));
        player.wait(frame);
        (void)player.frameBytes(frame);
    });
    EXPECT_LT(slope, 1024.0);
}

TEST_F(VulkanTest, AThousandRenderedFramesKeepMemoryFlat) {
    const Rig rig = sampledRig();
    const PlaybackRig playback = buildPlaybackRig(rig);
    Player player(ctx(), playback, PlayerOptions{});
    player.setRecipe(builtinRecipe("surprise"));
    RendererOptions options;
    options.width = 64;
    options.height = 64;
    OffscreenRenderer renderer(ctx(), rig, options);
    const Camera camera = renderer.camera();
    const double slope = memorySlope(ctx(), "render", 1'000, 100, [&](std::size_t k) {
        const vk::Semaphore ready = renderer.nextWaitSemaphore();
        const PlayerFrame frame = player.submit(0.03 * static_cast<double>(k % 100), ready);
        const RenderTicket ticket =
            renderer.render(player.output(frame.slot).handle(), 0, player.format(), camera, ready);
        (void)renderer.pixels(ticket);
    });
    EXPECT_LT(slope, 1024.0);
}

} // namespace
} // namespace facsmap
