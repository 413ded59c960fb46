// Crowd: every instance's frame is bit-identical to a Player's of the same rig asset and drive (recipe at its own
// time, AU, shape or named weights), in both vertex formats; frames recorded into a host command buffer equal
// submitted ones; host-provided outputs; dispatches and allocations that do not grow with the instance count and the
// device memory a further instance costs; the refusals. Also: Players sharing one RigAsset play what a Player that
// uploaded its own rig plays.

#include "vulkan_fixture.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/playback/crowd.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

namespace facsmap {
namespace {

using test::VulkanTest;

PlaybackRig testRig(int resolution, std::size_t densePoints, std::uint64_t seed) {
    SampledRigOptions options;
    options.densePoints = densePoints;
    options.seed = seed;
    options.fadedFraction = 0.3;
    options.staticFraction = 0.2;
    options.staticRun = 1500; // whole still blocks, and partly still ones
    return buildPlaybackRig(makeSyntheticSampledRig(resolution, options));
}

struct Positions {
    std::vector<float> positions, normals;
};

// How an instance is driven, applied alike to a Crowd instance and to a Player.
struct Drive {
    enum Kind { Recipe, AuWeights, ShapeWeights, Named } kind = Recipe;
    std::string recipe = "happiness";
    double time = 0.0;
};

std::vector<float> rampWeights(std::size_t n, float scale) {
    std::vector<float> w(n);
    for (std::size_t k = 0; k < n; ++k) {
        w[k] = scale * static_cast<float>((k * 37) % 11) / 10.0f;
    }
    return w;
}

template <class Target, class... Instance>
void apply(Target& target, const Drive& d, const RigAsset& rig, Instance... instance) {
    switch (d.kind) {
    case Drive::Recipe:
        target.setRecipe(instance..., builtinRecipe(d.recipe));
        break;
    case Drive::AuWeights:
        target.setAuWeights(instance..., rampWeights(rig.auCount(), 1.2f));
        break;
    case Drive::ShapeWeights:
        target.setShapeWeights(instance..., rampWeights(rig.shapeCount(), 0.9f));
        break;
    case Drive::Named: {
        const NamedWeight named[] = {{rig.auNames()[0], 0.8f}, {rig.auNames()[2], 0.35f}};
        target.setWeights(instance..., named);
        break;
    }
    }
}

Positions playerFrame(const std::shared_ptr<const RigAsset>& asset, const Drive& d, PlayerVertexFormat format) {
    PlayerOptions options;
    options.format = format;
    Player player(asset, options);
    apply(player, d, *asset);
    const PlayerFrame frame = player.submit(d.time);
    player.wait(frame);
    Positions p;
    player.download(frame, p.positions, p.normals);
    return p;
}

class CrowdTest : public VulkanTest {
  protected:
    static void SetUpTestSuite() {
        VulkanTest::SetUpTestSuite();
        rigA_ = std::make_unique<PlaybackRig>(testRig(40, 20'000, 7));
        rigB_ = std::make_unique<PlaybackRig>(testRig(30, 6'000, 3));
    }
    static void TearDownTestSuite() {
        rigA_.reset();
        rigB_.reset();
        VulkanTest::TearDownTestSuite();
    }
    static const PlaybackRig& rigA() { return *rigA_; }
    static const PlaybackRig& rigB() { return *rigB_; }

  private:
    inline static std::unique_ptr<PlaybackRig> rigA_, rigB_;
};

TEST_F(CrowdTest, EveryInstanceIsBitIdenticalToAPlayerOfItsRig) {
    for (const PlayerVertexFormat format :
         {PlayerVertexFormat::PositionNormalPacked, PlayerVertexFormat::PositionNormalFloat,
          PlayerVertexFormat::PositionNormalCompact}) {
        const RigAssetOptions assetOptions{.format = format};
        const auto a = RigAsset::create(ctx(), rigA(), assetOptions);
        const auto b = RigAsset::create(ctx(), rigB(), assetOptions);
        // Two rigs interleaved, every kind of drive, recipes at different times.
        const std::vector<std::shared_ptr<const RigAsset>> assets = {a, b, a, a, b, a};
        const std::vector<Drive> drives = {
            {Drive::Recipe, "happiness", 0.45}, {Drive::Recipe, "surprise", 0.7}, {Drive::AuWeights, "", 0.0},
            {Drive::ShapeWeights, "", 0.0},     {Drive::Named, "", 0.0},          {Drive::Recipe, "happiness", 1.3}};
        CrowdOptions options;
        options.format = format;
        Crowd crowd(assets, options);
        EXPECT_EQ(crowd.groupCount(), 2u);
        for (std::uint32_t k = 0; k < assets.size(); ++k) {
            apply(crowd, drives[k], *assets[k], k);
            crowd.setTime(k, drives[k].time);
        }
        const PlayerFrame frame = crowd.submit();
        crowd.wait(frame);
        EXPECT_GT(crowd.gpuMilliseconds(frame), 0.0);
        for (std::uint32_t k = 0; k < assets.size(); ++k) {
            Positions got;
            crowd.download(frame, k, got.positions, got.normals);
            const Positions want = playerFrame(assets[k], drives[k], format);
            EXPECT_EQ(got.positions, want.positions) << "instance " << k;
            EXPECT_EQ(got.normals, want.normals) << "instance " << k;
        }
        // And a Player on a shared asset plays what a Player that uploaded the rig itself plays.
        PlayerOptions own;
        own.format = format;
        Player player(ctx(), rigA(), own);
        apply(player, drives[0], *a);
        const PlayerFrame f = player.submit(drives[0].time);
        player.wait(f);
        Positions alone;
        player.download(f, alone.positions, alone.normals);
        const Positions shared = playerFrame(a, drives[0], format);
        EXPECT_EQ(alone.positions, shared.positions);
        EXPECT_EQ(alone.normals, shared.normals);
    }
}

// Outputs beyond one binding: bands of instances, four to a map dispatch; every instance still a Player's frame.
TEST_F(CrowdTest, OutputsBeyondOneBindingAreBandsOfOneDispatch) {
    const auto a = RigAsset::create(ctx(), rigB());
    const vk::DeviceSize frameBytes =
        vk::DeviceSize{vertexStride(PlayerVertexFormat::PositionNormalPacked)} * a->denseVertices();
    CrowdOptions options;
    options.maxBindingBytes = 3 * frameBytes + 1024; // three instances a band
    const std::vector<std::shared_ptr<const RigAsset>> twelve(12, a), fourteen(14, a);
    EXPECT_EQ(Crowd(twelve, options).dispatchesPerFrame(), 4u) << "4 bands: one map dispatch";
    Crowd crowd(fourteen, options);
    EXPECT_EQ(crowd.dispatchesPerFrame(), 5u) << "5 bands: two map dispatches";
    for (std::uint32_t k = 0; k < crowd.instanceCount(); ++k) {
        crowd.setRecipe(k, builtinRecipe("happiness"));
        crowd.setTime(k, 0.1 * k);
    }
    const PlayerFrame frame = crowd.submit();
    crowd.wait(frame);
    for (std::uint32_t k = 0; k < crowd.instanceCount(); ++k) {
        Positions got;
        crowd.download(frame, k, got.positions, got.normals);
        const Positions want =
            playerFrame(a, Drive{Drive::Recipe, "happiness", 0.1 * k}, PlayerVertexFormat::PositionNormalPacked);
        EXPECT_EQ(got.positions, want.positions) << "instance " << k;
        EXPECT_EQ(got.normals, want.normals) << "instance " << k;
    }
}

TEST_F(CrowdTest, HostRecordedFramesAndHostOutputsEqualSubmittedOnes) {
    const auto a = RigAsset::create(ctx(), rigA());
    const auto b = RigAsset::create(ctx(), rigB());
    const std::vector<std::shared_ptr<const RigAsset>> assets = {b, a, b};
    Crowd crowd(assets);
    for (std::uint32_t k = 0; k < assets.size(); ++k) {
        crowd.setRecipe(k, builtinRecipe(k == 1 ? "anger" : "surprise"));
        crowd.setTime(k, 0.3 + 0.2 * k);
    }
    const PlayerFrame submitted = crowd.submit();
    crowd.wait(submitted);
    std::vector<std::byte> expected(crowd.outputBytes());
    crowd.output(submitted.slot).read(0, expected);

    // Recorded into the host's command buffer, into the other slot.
    const vk::raii::CommandPool pool(
        ctx().device(),
        vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, ctx().queueFamily()));
    vk::raii::CommandBuffers buffers(ctx().device(),
                                     vk::CommandBufferAllocateInfo(*pool, vk::CommandBufferLevel::ePrimary, 1));
    const vk::raii::Fence fence(ctx().device(), vk::FenceCreateInfo());
    const auto runHost = [&](std::uint32_t slot) {
        const vk::CommandBuffer cmd = *buffers[0];
        cmd.reset();
        cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
        const PlayerFrame recorded = crowd.record(cmd, slot);
        cmd.end();
        ctx().queue().submit(vk::SubmitInfo({}, {}, cmd), *fence);
        EXPECT_EQ(ctx().device().waitForFences(*fence, VK_TRUE, UINT64_MAX), vk::Result::eSuccess);
        ctx().device().resetFences(*fence);
        return recorded;
    };
    const PlayerFrame recorded = runHost(1 - submitted.slot);
    std::vector<std::byte> actual(crowd.outputBytes());
    crowd.output(recorded.slot).read(0, actual);
    EXPECT_EQ(actual, expected);
    EXPECT_THROW((void)crowd.record(*buffers[0], 2), InvalidInput);

    // The host's own buffers, at an aligned offset: the same bytes at the same offsets.
    const vk::DeviceSize offset = ctx().limits().minStorageBufferOffsetAlignment * 3;
    std::vector<std::unique_ptr<DeviceBuffer>> hostBuffers;
    std::vector<PlayerOutput> outputs;
    for (int s = 0; s < 2; ++s) {
        hostBuffers.push_back(std::make_unique<DeviceBuffer>(ctx(), offset + crowd.outputBytes()));
        outputs.push_back(PlayerOutput{hostBuffers.back()->handle(), offset, crowd.outputBytes()});
    }
    crowd.setOutputs(outputs);
    const PlayerFrame intoHost = runHost(0);
    std::vector<std::byte> host(crowd.outputBytes());
    hostBuffers[intoHost.slot]->read(offset, host);
    EXPECT_EQ(host, expected);
    std::vector<float> p, n;
    EXPECT_THROW(crowd.download(intoHost, 0, p, n), InvalidInput);
    outputs[1].size = crowd.outputBytes() - 1;
    EXPECT_THROW(crowd.setOutputs(outputs), InvalidInput);

    // No engine outputs: nothing to write into until the host gives its own.
    CrowdOptions none;
    none.engineOutputs = false;
    Crowd bare(assets, none);
    EXPECT_THROW((void)bare.submit(), InvalidInput);
    EXPECT_THROW((void)bare.output(0), InvalidInput);
    EXPECT_LT(bare.deviceBytes() + 2 * crowd.outputBytes(), crowd.deviceBytes() + 1);

    // The same for a Player: no engine outputs allocated, frames refused until the host's buffers come, then the
    // same frame as an engine-output player's.
    PlayerOptions engine, bring;
    bring.engineOutputs = false;
    const vk::DeviceSize before = ctx().allocatedBytes();
    Player withOutputs(a, engine);
    const vk::DeviceSize engineBytes = ctx().allocatedBytes() - before;
    Player withoutOutputs(a, bring);
    const vk::DeviceSize playerFrame = vk::DeviceSize{vertexStride(engine.format)} * a->denseVertices();
    EXPECT_LE(ctx().allocatedBytes() - before - engineBytes + 2 * playerFrame, engineBytes);
    EXPECT_THROW((void)withoutOutputs.submit(0.5), InvalidInput);
    EXPECT_THROW((void)withoutOutputs.output(0), InvalidInput);
    std::vector<std::unique_ptr<DeviceBuffer>> playerBuffers;
    std::vector<PlayerOutput> playerOutputs;
    for (int s = 0; s < 2; ++s) {
        playerBuffers.push_back(std::make_unique<DeviceBuffer>(ctx(), playerFrame));
        playerOutputs.push_back(PlayerOutput{playerBuffers.back()->handle(), 0, playerFrame});
    }
    withoutOutputs.setOutputs(playerOutputs);
    withOutputs.setRecipe(builtinRecipe("anger"));
    withoutOutputs.setRecipe(builtinRecipe("anger"));
    const PlayerFrame want = withOutputs.submit(0.8), got = withoutOutputs.submit(0.8);
    withOutputs.wait(want);
    withoutOutputs.wait(got);
    std::vector<std::byte> wantBytes(playerFrame), gotBytes(playerFrame);
    withOutputs.output(want.slot).read(0, wantBytes);
    playerBuffers[got.slot]->read(0, gotBytes);
    EXPECT_EQ(gotBytes, wantBytes);
}

// Uploads recorded into the host's command buffer (RecordedUploads): the asset's upload, a player's and a crowd's
// rest frames; once the host submitted them, the frames equal those of objects that uploaded by themselves.
TEST_F(CrowdTest, UploadsRecordedIntoTheHostsCommandBufferGiveTheSameFrames) {
    const vk::raii::CommandPool pool(ctx().device(), vk::CommandPoolCreateInfo({}, ctx().queueFamily()));
    vk::raii::CommandBuffers buffers(ctx().device(),
                                     vk::CommandBufferAllocateInfo(*pool, vk::CommandBufferLevel::ePrimary, 1));
    const vk::CommandBuffer cmd = *buffers[0];
    cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
    RecordedUploads uploads(ctx(), cmd);
    const auto recorded = RigAsset::create(ctx(), rigA(), RigAssetOptions{.uploads = &uploads});
    EXPECT_GT(uploads.stagingBytes(), 0u);
    PlayerOptions playerOptions;
    playerOptions.uploads = &uploads;
    Player player(recorded, playerOptions);
    const std::vector<std::shared_ptr<const RigAsset>> two = {recorded, recorded};
    CrowdOptions crowdOptions;
    crowdOptions.uploads = &uploads;
    Crowd crowd(two, crowdOptions);
    cmd.end();
    const vk::raii::Fence fence(ctx().device(), vk::FenceCreateInfo());
    ctx().queue().submit(vk::SubmitInfo({}, {}, cmd), *fence);
    ASSERT_EQ(ctx().device().waitForFences(*fence, VK_TRUE, UINT64_MAX), vk::Result::eSuccess);

    const auto own = RigAsset::create(ctx(), rigA());
    EXPECT_EQ(recorded->deviceBytes(), own->deviceBytes());
    const Drive drive{Drive::Recipe, "surprise", 0.6};
    const Positions want = playerFrame(own, drive, PlayerVertexFormat::PositionNormalPacked);
    apply(player, drive, *recorded);
    const PlayerFrame f = player.submit(drive.time);
    player.wait(f);
    Positions got;
    player.download(f, got.positions, got.normals);
    EXPECT_EQ(got.positions, want.positions);
    EXPECT_EQ(got.normals, want.normals);
    // Still vertices of the crowd's outputs hold the rest frame the recorded copies wrote.
    const PlayerFrame c = crowd.submit();
    crowd.wait(c);
    Positions rest;
    crowd.download(c, 1, rest.positions, rest.normals);
    const Positions atRest =
        playerFrame(own, Drive{Drive::Recipe, "surprise", 0.0}, PlayerVertexFormat::PositionNormalPacked);
    EXPECT_EQ(rest.positions, atRest.positions);
}

// What the batch costs as it grows: dispatches and allocations fixed, each further instance of one rig its outputs,
// its parameters and its template frame.
TEST_F(CrowdTest, DispatchesAndAllocationsDoNotGrowWithTheInstances) {
    const auto a = RigAsset::create(ctx(), rigB());
    const auto b = RigAsset::create(ctx(), rigA());
    const std::size_t heldBefore = ctx().allocationCount();
    const std::vector<std::shared_ptr<const RigAsset>> one = {a};
    const std::vector<std::shared_ptr<const RigAsset>> many(64, a);
    const Crowd small(one), large(many);
    EXPECT_EQ(small.dispatchesPerFrame(), 4u); // weights, blend, normals, map
    EXPECT_EQ(large.dispatchesPerFrame(), small.dispatchesPerFrame());
    EXPECT_EQ(large.allocations(), small.allocations());
    EXPECT_EQ(ctx().allocationCount() - heldBefore, small.allocations() + large.allocations());
    const vk::DeviceSize perInstance = (large.deviceBytes() - small.deviceBytes()) / 63;
    const vk::DeviceSize outputs = 2 * (large.outputOffset(1) - large.outputOffset(0)); // 2 slots
    std::printf("crowd of 64: %llu bytes a further instance: %llu of outputs, %llu of template frame (%u template "
                "vertices), the rest parameters and curve offsets\n",
                static_cast<unsigned long long>(perInstance), static_cast<unsigned long long>(outputs),
                static_cast<unsigned long long>(Crowd::scratchBytesPerInstance(*a)), a->templateVertices());
    EXPECT_LE(perInstance, outputs + 64 * 1024);
    EXPECT_GE(perInstance, outputs + Crowd::scratchBytesPerInstance(*a));

    std::vector<std::shared_ptr<const RigAsset>> mixed = many;
    mixed.insert(mixed.begin() + 10, 5, b);
    const Crowd two(mixed);
    EXPECT_EQ(two.groupCount(), 2u);
    EXPECT_EQ(two.dispatchesPerFrame(), 8u);
    EXPECT_EQ(two.allocations(), small.allocations() + 2); // one more rig group: its template frames and weights
    // Instances of one rig are adjacent in the output, each range aligned.
    const vk::DeviceSize alignment = ctx().limits().minStorageBufferOffsetAlignment;
    for (std::uint32_t k = 0; k < two.instanceCount(); ++k) {
        EXPECT_EQ(two.outputOffset(k) % alignment, 0u) << k;
    }
    EXPECT_EQ(two.outputOffset(15) - two.outputOffset(9), two.outputOffset(1) - two.outputOffset(0));
}

TEST_F(CrowdTest, RefusesWhatItCannotPlay) {
    const auto a = RigAsset::create(ctx(), rigB());
    const std::vector<std::shared_ptr<const RigAsset>> none;
    EXPECT_THROW(Crowd{none}, InvalidInput);
    const std::vector<std::shared_ptr<const RigAsset>> withNull = {a, nullptr};
    EXPECT_THROW(Crowd{withNull}, InvalidInput);
    const auto floats =
        RigAsset::create(ctx(), rigB(), RigAssetOptions{.format = PlayerVertexFormat::PositionNormalFloat});
    const std::vector<std::shared_ptr<const RigAsset>> otherFormat = {a, floats};
    EXPECT_THROW(Crowd{otherFormat}, InvalidInput);
    RigAssetOptions chunkedOptions;
    chunkedOptions.maxBindingBytes = 32 * 1024; // 1024 vertices a chunk: several
    const auto chunked = RigAsset::create(ctx(), rigB(), chunkedOptions);
    ASSERT_GT(chunked->chunks().size(), 1u);
    const std::vector<std::shared_ptr<const RigAsset>> withChunked = {chunked};
    EXPECT_THROW(Crowd{withChunked}, InvalidInput);
    CrowdOptions badOptions;
    badOptions.framesInFlight = 0;
    const std::vector<std::shared_ptr<const RigAsset>> one = {a};
    EXPECT_THROW(Crowd(one, badOptions), InvalidInput);

    Crowd crowd(one);
    EXPECT_THROW(crowd.setTime(1, 0.0), InvalidInput);
    EXPECT_THROW(crowd.setTime(0, std::nan("")), InvalidInput);
    EXPECT_THROW(crowd.setRecipe(1, builtinRecipe("happiness")), InvalidInput);
    const std::vector<float> wrongCount(a->auCount() + 1, 0.5f);
    EXPECT_THROW(crowd.setAuWeights(0, wrongCount), InvalidInput);
    const NamedWeight unknown[] = {{"noSuchShape", 1.0f}};
    EXPECT_THROW(crowd.setWeights(0, unknown), InvalidInput);
    const double times[] = {0.1, 0.2};
    EXPECT_THROW(crowd.setTimes(times), InvalidInput);
    // A Player refuses an asset uploaded for other options.
    PlayerOptions packed;
    EXPECT_THROW(Player(floats, packed), InvalidInput);
}

} // namespace
} // namespace facsmap
