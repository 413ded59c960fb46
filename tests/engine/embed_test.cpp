// The small embedding surface (facsmap/playback/embed.hpp): it compiles without Vulkan-Hpp and Eigen (checked right
// after the include, before anything else of facsmap's), and a host that uses only it gets the frames of the full
// API bit for bit, with every upload recorded into its own command buffer.

#include "facsmap/playback/embed.hpp"

#ifdef VULKAN_HPP_NAMESPACE
#error "facsmap/playback/embed.hpp brings Vulkan-Hpp into the host"
#endif
#ifdef EIGEN_WORLD_VERSION
#error "facsmap/playback/embed.hpp brings Eigen into the host"
#endif

#include "host_device.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/vulkan_error.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/rig/compact_vertex.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <filesystem>
#include <memory>
#include <vector>

namespace facsmap {
namespace {

// The full API's frame of `rig` at time t of `recipe`, on the same device (the reference).
std::vector<std::byte> fullApiFrame(const Context& context, const PlaybackRig& rig, const char* recipe, double t,
                                    PlayerVertexFormat format = PlayerVertexFormat::PositionNormalPacked) {
    PlayerOptions options;
    options.readback = true;
    options.format = format;
    Player player(context, rig, options);
    player.setRecipe(builtinRecipe(recipe));
    const PlayerFrame frame = player.submit(t);
    player.wait(frame);
    const std::span<const std::byte> bytes = player.frameBytes(frame);
    return {bytes.begin(), bytes.end()};
}

TEST(EmbedSurface, AHostOfTheSmallHeaderGetsTheFullApisFrames) {
    SampledRigOptions sampling;
    sampling.densePoints = 8'000;
    const Rig rig = makeSyntheticSampledRig(30, sampling);
    const std::filesystem::path file =
        std::filesystem::temp_directory_path() / ("facsmap_embed_test_" + std::to_string(::getpid()) + ".facsrig");
    writeRig(file, rig);
    const PlaybackRig playback = buildPlaybackRig(rig);
    test::HostDevice host;
    embed::Device device;
    device.instance = host.instance;
    device.physicalDevice = host.physical;
    device.device = host.device;
    device.queue = host.queue;
    device.queueFamily = host.family;
    EXPECT_TRUE(embed::missingRequirements(device).empty());
    {
        const Context verify(host.adopted()); // the full API on the same device: buffers and the reference
        embed::Engine engine(device);
        test::HostCommands commands(host);
        // Setup: the rig's upload and the outputs' rest frames recorded into the host's command buffer.
        const VkCommandBuffer setup = commands.begin();
        engine.beginUploads(setup);
        const embed::Rig face(engine, file);
        EXPECT_EQ(face.vertices(), playback.denseVertices);
        EXPECT_EQ(face.auNames(), playback.auNames);
        EXPECT_TRUE(face.triangles().empty()) << "a sampled point cloud has no triangles";
        const std::uint64_t frameBytes = std::uint64_t{embed::vertexStride(face.format())} * face.vertices();
        std::vector<std::unique_ptr<DeviceBuffer>> buffers;
        std::vector<embed::Output> outputs;
        for (int s = 0; s < 2; ++s) {
            buffers.push_back(std::make_unique<DeviceBuffer>(verify, frameBytes));
            outputs.push_back(embed::Output{buffers.back()->handle(), 0, frameBytes});
        }
        embed::Face player(face);
        player.setOutputs(outputs, setup);
        const std::vector<embed::Rig> three(3, face);
        embed::Crowd crowd(three);
        std::vector<std::unique_ptr<DeviceBuffer>> crowdBuffers;
        std::vector<embed::Output> crowdOutputs;
        for (int s = 0; s < 2; ++s) {
            crowdBuffers.push_back(std::make_unique<DeviceBuffer>(verify, crowd.outputBytes()));
            crowdOutputs.push_back(embed::Output{crowdBuffers.back()->handle(), 0, crowd.outputBytes()});
        }
        crowd.setOutputs(crowdOutputs, setup);
        commands.submitAndWait();
        engine.endUploads();
        EXPECT_THROW(engine.endUploads(), InvalidInput) << "no window open";

        player.setRecipe("surprise");
        for (std::uint32_t k = 0; k < 3; ++k) {
            crowd.setRecipe(k, "surprise");
            crowd.setTime(k, 0.3 * k);
        }
        const std::vector<std::byte> want = fullApiFrame(verify, playback, "surprise", 0.6);
        player.record(commands.begin(), 1, 0.6);
        crowd.record(commands.cmd, 0);
        commands.submitAndWait();
        std::vector<std::byte> got(frameBytes);
        buffers[1]->read(0, got);
        EXPECT_EQ(got, want);
        for (std::uint32_t k = 0; k < 3; ++k) {
            const std::vector<std::byte> instance = fullApiFrame(verify, playback, "surprise", 0.3 * k);
            std::vector<std::byte> bytes(frameBytes);
            crowdBuffers[0]->read(crowd.outputOffset(k), bytes);
            EXPECT_EQ(bytes, instance) << "face " << k;
        }
        // The compact format through the small header: the full API's bytes, in the box the rig tells.
        const embed::Rig compact(engine, file, embed::VertexFormat::Compact);
        EXPECT_EQ(embed::vertexStride(compact.format()), 8u);
        const PositionBox box = positionBox(playback);
        const std::array<float, 6> told = compact.positionBox();
        for (int a = 0; a < 3; ++a) {
            EXPECT_EQ(told[a], box.origin[a]);
            EXPECT_EQ(told[3 + a], box.extent[a]);
        }
        const std::uint64_t compactBytes = std::uint64_t{8} * compact.vertices();
        std::vector<std::unique_ptr<DeviceBuffer>> compactBuffers;
        std::vector<embed::Output> compactOutputs;
        for (int s = 0; s < 2; ++s) {
            compactBuffers.push_back(std::make_unique<DeviceBuffer>(verify, compactBytes));
            compactOutputs.push_back(embed::Output{compactBuffers.back()->handle(), 0, compactBytes});
        }
        embed::Face compactFace(compact);
        compactFace.setOutputs(compactOutputs);
        compactFace.setRecipe("surprise");
        compactFace.record(commands.begin(), 0, 0.6);
        commands.submitAndWait();
        std::vector<std::byte> compactGot(compactBytes);
        compactBuffers[0]->read(0, compactGot);
        EXPECT_EQ(compactGot,
                  fullApiFrame(verify, playback, "surprise", 0.6, PlayerVertexFormat::PositionNormalCompact));

        // Refusals stay facsmap::Error; a lost device and out of memory are told apart.
        EXPECT_THROW(player.record(commands.cmd, 2, 0.0), InvalidInput);
        EXPECT_THROW(embed::Rig(engine, file.string() + ".missing"), Error);
        const InvalidInput invalid("x");
        EXPECT_FALSE(embed::isDeviceLost(invalid));
        EXPECT_TRUE(embed::isDeviceLost(DeviceLost("testing")));
        EXPECT_TRUE(embed::isOutOfDeviceMemory(OutOfDeviceMemory("testing", vk::Result::eErrorOutOfDeviceMemory)));
    }
    std::filesystem::remove(file);
    EXPECT_EQ(host.validationMessages.load(), 0) << host.lastMessage;
}

} // namespace
} // namespace facsmap
