// GPU faults (issue 21) injected by VK_LAYER_FACSMAP_fault (tests/engine/fault_layer) under the real loader and
// lavapipe: a device heap too small for a rig, and a device lost in the middle of playback on a host's own device.
// The executable puts the layer under every instance it creates (VK_ADD_LAYER_PATH, VK_INSTANCE_LAYERS, set before
// main); each test turns its fault on through the layer's environment variables before it creates the device.

#include "host_device.hpp"
#include "scoped_env.hpp"
#include "vulkan_fixture.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/vulkan_error.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/render/offscreen_renderer.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace facsmap::test {
namespace {

constexpr vk::DeviceSize kMiB = vk::DeviceSize{1} << 20;

// Before any test creates an instance: the loader reads both at vkCreateInstance.
const bool layerLoaded = [] {
    ::setenv("VK_ADD_LAYER_PATH", FACSMAP_FAULT_LAYER_DIR, 1);
    ::setenv("VK_INSTANCE_LAYERS", "VK_LAYER_FACSMAP_fault", 1);
    return true;
}();

Rig sampledRig(std::size_t densePoints) {
    SampledRigOptions options;
    options.densePoints = densePoints;
    return makeSyntheticSampledRig(30, options);
}

PlaybackRig sampledPlaybackRig(std::size_t densePoints) { return buildPlaybackRig(sampledRig(densePoints)); }

// The device-local heap as the device reports it: the layer clamps it when its memory fault is on.
vk::DeviceSize deviceLocalHeap(const Context& context) {
    return context.heapBytesOfType(context.findMemoryType(~0u, vk::MemoryPropertyFlagBits::eDeviceLocal));
}

// What `body` throws as an Error (OutOfDeviceMemory, DeviceLost), or a line saying that it did not throw one.
template <class Error, class Body> std::string thrownMessage(Body body) {
    try {
        body();
    } catch (const Error& e) {
        return e.what();
    }
    return "(the expected error was not thrown)";
}

TEST(GpuFaults, AllocationsBeyondTheHeapAreRefusedWithTheirSizes) {
    const ScopedEnv limit("FACSMAP_FAULT_DEVICE_MEMORY_BYTES", std::to_string(16 * kMiB).c_str());
    const Context context(validatedOptions());
    ASSERT_EQ(deviceLocalHeap(context), 16 * kMiB)
        << "VK_LAYER_FACSMAP_fault is not loaded (ctest sets VK_ADD_LAYER_PATH and VK_INSTANCE_LAYERS)";

    const std::string tooLarge = thrownMessage<OutOfDeviceMemory>([&] { DeviceBuffer buffer(context, 32 * kMiB); });
    EXPECT_NE(tooLarge.find("one allocation of 32.0 MiB"), std::string::npos) << tooLarge;
    EXPECT_NE(tooLarge.find("heap holds 16.0 MiB"), std::string::npos) << tooLarge;
    {
        const DeviceBuffer first(context, 10 * kMiB);
        EXPECT_EQ(context.allocatedBytes(), first.size());
        const std::string full = thrownMessage<OutOfDeviceMemory>([&] { DeviceBuffer second(context, 10 * kMiB); });
        EXPECT_NE(full.find("10.0 MiB more asked for"), std::string::npos) << full;
        EXPECT_NE(full.find("facsmap has 10.0 MiB"), std::string::npos) << full;
        EXPECT_NE(full.find("ErrorOutOfDeviceMemory"), std::string::npos) << full;
    }
    EXPECT_EQ(context.allocatedBytes(), 0u);
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

TEST(GpuFaults, ARigTooLargeForTheDeviceIsRefusedAndASmallerOneStillPlays) {
    const ScopedEnv limit("FACSMAP_FAULT_DEVICE_MEMORY_BYTES", std::to_string(24 * kMiB).c_str());
    const Context context(validatedOptions());
    ASSERT_EQ(deviceLocalHeap(context), 24 * kMiB) << "VK_LAYER_FACSMAP_fault is not loaded";

    const PlaybackRig large = sampledPlaybackRig(600'000); // 24 B records + 2 x 16 B outputs a dense vertex
    const std::string message = thrownMessage<OutOfDeviceMemory>([&] { Player player(context, large); });
    EXPECT_NE(message.find("the player of a rig of 600000 dense"), std::string::npos) << message;
    EXPECT_NE(message.find("does not fit: out of device memory"), std::string::npos) << message;
    EXPECT_NE(message.find("heap holds 24.0 MiB"), std::string::npos) << message;
    EXPECT_EQ(context.allocatedBytes(), 0u) << "the refused player left memory allocated";

    // Nothing of the refused player is left behind: the same device plays a rig that fits.
    const PlaybackRig small = sampledPlaybackRig(5'000);
    PlayerOptions options;
    options.readback = true;
    Player player(context, small, options);
    player.setRecipe(builtinRecipe("happiness"));
    const PlayerFrame frame = player.submit(1.0);
    player.wait(frame);
    std::vector<float> positions;
    std::vector<float> normals;
    player.download(frame, positions, normals);
    ASSERT_EQ(positions.size(), 3 * small.denseVertices);
    EXPECT_TRUE(std::isfinite(positions.front()));
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

TEST(GpuFaults, ALostDeviceIsReportedAndTheHostCarriesOn) {
    const PlaybackRig rig = sampledPlaybackRig(5'000);
    {
        HostDevice host;
        {
            const Context context(host.adopted());
            Player player(context, rig);
            player.setRecipe(builtinRecipe("happiness"));
            for (int k = 0; k < 3; ++k) {
                player.wait(player.submit(0.1 * k));
            }
            // The driver resets under the player: the next frame is refused as lost, and so is all that follows.
            const ScopedEnv lose("FACSMAP_FAULT_LOSE_DEVICE_AFTER_SUBMITS", "0");
            const std::string lost = thrownMessage<DeviceLost>([&] { (void)player.submit(0.4); });
            EXPECT_NE(lost.find("the Vulkan device was lost while submitting a frame of the player"), std::string::npos)
                << lost;
            EXPECT_TRUE(context.deviceLost());
            const std::string later = thrownMessage<DeviceLost>([&] { (void)player.submit(0.5); });
            EXPECT_NE(later.find("lost earlier"), std::string::npos) << later;
            const std::string upload = thrownMessage<DeviceLost>([&] {
                Buffer<float> buffer(context, 16);
                buffer.upload(std::vector<float>(16, 1.0f));
            });
            EXPECT_NE(upload.find("lost earlier"), std::string::npos) << upload;
            // A new recipe is the host's business (kept until a slot is next submitted): the submit refuses.
            player.setRecipe(builtinRecipe("sadness"));
            EXPECT_THROW((void)player.submit(0.6), DeviceLost);
        } // the player and the context go without throwing or waiting forever
        EXPECT_EQ(vkDeviceWaitIdle(host.device), VK_ERROR_DEVICE_LOST) << "the host sees the loss too";
        EXPECT_EQ(host.validationMessages.load(), 0) << host.lastMessage;
    } // the host destroys its device and instance
    // The process carries on: a new device plays the same rig.
    const Context fresh(validatedOptions());
    Player player(fresh, rig);
    player.setRecipe(builtinRecipe("happiness"));
    player.wait(player.submit(1.0));
    EXPECT_FALSE(fresh.deviceLost());
    EXPECT_EQ(fresh.validationMessageCount(), 0u) << fresh.lastValidationMessage();
}

// A queue without timestamps (some compute-only and mobile queues): facsmap plays and renders on it, and GPU times read
// NaN instead of failing.
TEST(GpuFaults, AQueueWithoutTimestampsStillPlays) {
    const ScopedEnv noTimestamps("FACSMAP_FAULT_NO_TIMESTAMPS", "1");
    const Context context(validatedOptions());
    ASSERT_EQ(context.timestampValidBits(), 0u) << "VK_LAYER_FACSMAP_fault is not loaded";
    Player player(context, sampledPlaybackRig(5'000));
    player.setRecipe(builtinRecipe("happiness"));
    const PlayerFrame frame = player.submit(1.0);
    player.wait(frame);
    EXPECT_TRUE(std::isnan(player.gpuMilliseconds(frame)));
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

// A device without 64-bit atomics (many mobile and older GPUs): the Context does not enable them, Automatic draws a
// dense cloud with the graphics pipeline instead, and asking for the compute rasteriser is refused by name.
TEST(GpuFaults, ADeviceWithoutInt64AtomicsRendersWithTheGraphicsPipeline) {
    const ScopedEnv noAtomics("FACSMAP_FAULT_NO_INT64_ATOMICS", "1");
    const Context context(validatedOptions());
    ASSERT_FALSE(context.int64Atomics()) << "VK_LAYER_FACSMAP_fault is not loaded";
    const Rig rig = sampledRig(kComputeRasterPoints);
    RendererOptions options;
    options.width = 128;
    options.height = 128;
    const OffscreenRenderer renderer(context, rig, options);
    EXPECT_EQ(renderer.rasterizer(), Rasterizer::Graphics);
    options.rasterizer = Rasterizer::Compute;
    try {
        const OffscreenRenderer refused(context, rig, options);
        ADD_FAILURE() << "the compute rasteriser was made without 64-bit atomics";
    } catch (const VulkanError& e) {
        EXPECT_NE(std::string(e.what()).find("64-bit buffer atomics"), std::string::npos) << e.what();
    }
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

// A device without 3-component texel buffers (many mobile GPUs): the blend reads the displacements as single floats
// instead of RGB texels, and the frames are the same bytes.
TEST(GpuFaults, ADeviceWithoutRgbTexelsBlendsTheSameFrames) {
    const PlaybackRig rig = sampledPlaybackRig(20'000);
    auto frameOn = [&](const Context& context, double time = 1.0) {
        PlayerOptions options;
        options.readback = true;
        Player player(context, rig, options);
        player.setRecipe(builtinRecipe("happiness"));
        const PlayerFrame frame = player.submit(time);
        player.wait(frame);
        const std::span<const std::byte> bytes = player.frameBytes(frame);
        EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
        return std::vector<std::byte>(bytes.begin(), bytes.end());
    };
    const Context healthy(validatedOptions());
    ASSERT_TRUE(healthy.uniformTexels(vk::Format::eR32G32B32Sfloat)) << "lavapipe has R32G32B32_SFLOAT texel buffers";
    const std::vector<std::byte> expected = frameOn(healthy);
    ASSERT_FALSE(frameOn(healthy, 0.0) == expected) << "the frame compared moves";
    const ScopedEnv noRgb("FACSMAP_FAULT_NO_RGB32_TEXELS", "1");
    const Context context(validatedOptions());
    ASSERT_FALSE(context.uniformTexels(vk::Format::eR32G32B32Sfloat)) << "VK_LAYER_FACSMAP_fault is not loaded";
    EXPECT_TRUE(frameOn(context) == expected);
}

} // namespace
} // namespace facsmap::test
