// Player: GPU frames against the CPU reference of the same quantised rig (frame_reference.hpp), caller-provided
// outputs, frames in flight; the quantised reference against binding.hpp's formula on the unquantised rig
// (applyBinding); an ICT identity rig with real expression deltas; a rig made by the real transfer pipeline
// (ICT-FaceKit onto a random ICT identity) with its own binding.

#include "host_device.hpp"
#include "vulkan_fixture.hpp"

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/rig/facs_table.hpp"
#include "facsmap/rig/compact_vertex.hpp"
#include "facsmap/rig/frame_reference.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/binding/surface_binding.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"
#include "facsmap/pipeline/transfer_pipeline.hpp"
#include "facsmap/core/vertex_region.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <malloc.h>
#include <cstdlib>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <cstring>
#include <memory>

namespace facsmap {
namespace {

using test::VulkanTest;

Rig proceduralRig(std::size_t densePoints) {
    SampledRigOptions options;
    options.densePoints = densePoints;
    options.seed = 7;
    options.fadedFraction = 0.3;
    options.staticFraction = 0.2;
    options.staticRun = 3000; // not a multiple of the block size: partly static blocks exist too
    return makeSyntheticSampledRig(60, options);
}

// Every AU gets a curve; AU 0 two overlapping ones (their sum is clamped to 1).
std::vector<PackedCurve> testCurves(std::size_t auCount) {
    std::vector<PackedCurve> curves;
    for (std::size_t a = 0; a < auCount; ++a) {
        CurveParams p;
        p.onsetLatency = 0.2 + 0.01 * static_cast<double>(a % 5);
        p.peakLatency = 0.6;
        p.offsetLatency = 1.2;
        p.peakAmplitude = 0.4 + 0.5 * static_cast<double>(a % 3) / 2.0;
        p.acceleration = 1.0 + 0.2 * static_cast<double>(a % 4);
        curves.push_back(PackedCurve{AuCurve(p).segments(0.0), static_cast<std::uint32_t>(a)});
    }
    CurveParams extra;
    extra.onsetLatency = 0.1;
    extra.peakLatency = 0.5;
    extra.offsetLatency = 1.0;
    extra.peakAmplitude = 0.9;
    curves.push_back(PackedCurve{AuCurve(extra).segments(0.05), 0});
    return curves;
}

DenseFrame cpuFrame(const PlaybackRig& rig, std::span<const PackedCurve> curves, float t) {
    const PlaybackCurves sorted = sortCurvesByAu(curves, rig.auCount());
    return referenceFrame(rig, shapeWeightsFromAus(rig, auWeightsFromCurves(sorted, t)));
}

double diagonalOf(const PlaybackRig& rig) {
    float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
    for (std::size_t i = 0; i < rig.restTemplate.size(); ++i) {
        lo[i % 3] = std::min(lo[i % 3], rig.restTemplate[i]);
        hi[i % 3] = std::max(hi[i % 3], rig.restTemplate[i]);
    }
    return std::sqrt(double(hi[0] - lo[0]) * (hi[0] - lo[0]) + double(hi[1] - lo[1]) * (hi[1] - lo[1]) +
                     double(hi[2] - lo[2]) * (hi[2] - lo[2]));
}

double maxAbsDifference(const std::vector<float>& a, const std::vector<float>& b) {
    EXPECT_EQ(a.size(), b.size());
    double worst = 0.0;
    for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i) {
        const double d = std::abs(double(a[i]) - double(b[i]));
        worst = std::isnan(d) ? 1e30 : std::max(worst, d);
    }
    return worst;
}

// A frame the host holds back: submitted with `sync`, it waits for value 1 of a timeline semaphore that only
// release() signals (a setter that waited for the device meanwhile would never return).
struct HostHold {
    explicit HostHold(const Context& on)
        : context(on), timeline(on.device(), vk::SemaphoreCreateInfo({}, &type)), semaphore(*timeline) {
        sync.wait = {&semaphore, 1};
        sync.waitStages = {&stage, 1};
        sync.waitValues = {&waitValue, 1};
    }
    HostHold(const HostHold&) = delete;
    HostHold& operator=(const HostHold&) = delete;
    void release() const { context.device().signalSemaphore(vk::SemaphoreSignalInfo(semaphore, 1)); }

    const Context& context;
    const vk::SemaphoreTypeCreateInfo type{vk::SemaphoreType::eTimeline, 0};
    const vk::raii::Semaphore timeline;
    const vk::Semaphore semaphore;
    const vk::PipelineStageFlags stage = vk::PipelineStageFlagBits::eComputeShader;
    const std::uint64_t waitValue = 1;
    SubmitSync sync;
};

class PlayerTest : public VulkanTest {
  protected:
    static void SetUpTestSuite() {
        VulkanTest::SetUpTestSuite();
        rig_ = std::make_unique<PlaybackRig>(buildPlaybackRig(proceduralRig(1'000'000)));
    }
    static void TearDownTestSuite() {
        rig_.reset();
        VulkanTest::TearDownTestSuite();
    }
    static const PlaybackRig& rig() { return *rig_; }

  private:
    inline static std::unique_ptr<PlaybackRig> rig_;
};

TEST_F(PlayerTest, FloatFramesMatchTheCpuReferenceAtEveryPhase) {
    PlayerOptions options;
    options.format = PlayerVertexFormat::PositionNormalFloat;
    options.framesInFlight = 1;
    Player player(ctx(), rig(), options);
    const std::vector<PackedCurve> curves = testCurves(rig().auCount());
    player.setCurves(curves);
    EXPECT_GT(player.activeVertices(), 0u);
    EXPECT_LT(player.activeVertices(), rig().denseVertices); // static runs are skipped
    const double diagonal = diagonalOf(rig());
    std::vector<float> positions, normals;
    for (const float t : {0.0f, 0.3f, 0.6f, 0.9f, 1.5f}) { // before onset, rising, peak, falling, after offset
        const PlayerFrame frame = player.submit(t);
        player.wait(frame);
        player.download(frame, positions, normals);
        const DenseFrame expected = cpuFrame(rig(), curves, t);
        EXPECT_LE(maxAbsDifference(positions, expected.positions), 1e-5 * diagonal) << "t = " << t;
        EXPECT_LE(maxAbsDifference(normals, expected.normals), 1e-5) << "t = " << t;
        EXPECT_GT(player.gpuMilliseconds(frame), 0.0);
    }
    // Before the onset and after the offset the frame is the rest pose: the reference's p(0) ~ c + w q(0) = p_rest.
    const PlayerFrame late = player.submit(5.0);
    player.wait(late);
    player.download(late, positions, normals);
    const DenseFrame rest = referenceFrame(rig(), std::vector<float>(rig().shapeCount, 0.0f));
    EXPECT_LE(maxAbsDifference(positions, rest.positions), 1e-5 * diagonal);
}

TEST_F(PlayerTest, PackedFramesMatchTheReferenceWithinOneNormalStep) {
    PlayerOptions options;
    options.maxBindingBytes = 8u << 20; // forces several chunks
    Player player(ctx(), rig(), options);
    EXPECT_GT(player.chunkCount(), 1u);
    const std::vector<PackedCurve> curves = testCurves(rig().auCount());
    player.setCurves(curves);
    const PlayerFrame frame = player.submit(0.6);
    player.wait(frame);
    std::vector<float> positions, normals;
    player.download(frame, positions, normals);
    const DenseFrame expected = cpuFrame(rig(), curves, 0.6f);
    EXPECT_LE(maxAbsDifference(positions, expected.positions), 1e-5 * diagonalOf(rig()));
    // 10-bit snorm: half a step of rounding plus a step where GPU and CPU floats fall either side of a boundary.
    EXPECT_LE(maxAbsDifference(normals, expected.normals), 1.5 / 511.0 + 1e-6);
}

// PositionNormalCompact (compact_vertex.hpp): every frame word within one quantisation step of the CPU reference
// packed the same way (GPU and CPU floats may fall either side of a rounding boundary), and the decoded frame within
// the documented budget: half a position step plus the float frame's own tolerance, 0.95 degrees a normal.
TEST_F(PlayerTest, CompactFramesMatchTheReferenceWithinTheQuantisationBudget) {
    PlayerOptions options;
    options.format = PlayerVertexFormat::PositionNormalCompact;
    options.framesInFlight = 1;
    options.readback = true;
    options.maxBindingBytes = 8u << 20; // several chunks, each with its own descriptor set and push block
    Player player(ctx(), rig(), options);
    EXPECT_GT(player.chunkCount(), 1u);
    EXPECT_EQ(vertexStride(options.format), 8u);
    const PositionBox& box = player.asset()->positionBox();
    const std::vector<PackedCurve> curves = testCurves(rig().auCount());
    player.setCurves(curves);
    const double diagonal = diagonalOf(rig());
    const double cosBudget = std::cos(0.951 * 3.14159265358979 / 180.0);
    std::vector<float> positions, normals;
    for (const float t : {0.0f, 0.6f, 1.5f}) {
        const PlayerFrame frame = player.submit(t);
        player.wait(frame);
        player.download(frame, positions, normals);
        const DenseFrame expected = cpuFrame(rig(), curves, t);
        const std::span<const std::byte> bytes = player.frameBytes(frame);
        ASSERT_EQ(bytes.size(), std::size_t{8} * rig().denseVertices);
        std::size_t sameWords = 0, worstStep = 0;
        double worstPosition[3] = {0.0, 0.0, 0.0}, worstCos = 1.0;
        for (std::uint32_t i = 0; i < rig().denseVertices; ++i) {
            std::uint32_t gpu[2], cpu[2];
            std::memcpy(gpu, bytes.data() + std::size_t{8} * i, sizeof gpu);
            packCompactVertex(&expected.positions[3 * i], &expected.normals[3 * i], box, cpu);
            sameWords += (gpu[0] == cpu[0]) + (gpu[1] == cpu[1]);
            const std::uint32_t g[3] = {gpu[0] & 0xFFFFu, gpu[0] >> 16, gpu[1] & 0xFFFFu};
            const std::uint32_t c[3] = {cpu[0] & 0xFFFFu, cpu[0] >> 16, cpu[1] & 0xFFFFu};
            for (int a = 0; a < 3; ++a) {
                worstStep = std::max<std::size_t>(worstStep, g[a] > c[a] ? g[a] - c[a] : c[a] - g[a]);
                worstPosition[a] =
                    std::max(worstPosition[a], std::abs(double(positions[3 * i + a]) - expected.positions[3 * i + a]));
            }
            const double dot = double(normals[3 * i]) * expected.normals[3 * i] +
                               double(normals[3 * i + 1]) * expected.normals[3 * i + 1] +
                               double(normals[3 * i + 2]) * expected.normals[3 * i + 2];
            const bool zero = expected.normals[3 * i] == 0.0f && expected.normals[3 * i + 1] == 0.0f &&
                              expected.normals[3 * i + 2] == 0.0f;
            worstCos = zero ? worstCos : std::min(worstCos, dot);
        }
        EXPECT_LE(worstStep, 1u) << "t = " << t;
        EXPECT_GE(double(sameWords), 0.99 * 2 * rig().denseVertices) << "t = " << t;
        for (int a = 0; a < 3; ++a) {
            EXPECT_LE(worstPosition[a], 0.5 * box.step(a) + 1e-5 * diagonal) << "t = " << t << ", axis " << a;
        }
        EXPECT_GE(worstCos, cosBudget) << "t = " << t;
    }
}

TEST_F(PlayerTest, CallerProvidedOutputsReceiveTheSameFrames) {
    PlayerOptions options;
    options.framesInFlight = 2;
    Player owned(ctx(), rig(), options);
    Player hosted(ctx(), rig(), options);
    const std::vector<PackedCurve> curves = testCurves(rig().auCount());
    owned.setCurves(curves);
    hosted.setCurves(curves);
    const vk::DeviceSize offset = 4096;
    const vk::DeviceSize bytes = vk::DeviceSize{16} * rig().denseVertices;
    DeviceBuffer a(ctx(), offset + bytes), b(ctx(), offset + bytes);
    a.fill(0xFFFFFFFFu);
    b.fill(0xFFFFFFFFu);
    const PlayerOutput outputs[] = {{a.handle(), offset}, {b.handle(), offset}};
    hosted.setOutputs(outputs);
    for (const double t : {0.45, 0.7}) {
        const PlayerFrame f1 = owned.submit(t);
        const PlayerFrame f2 = hosted.submit(t);
        owned.wait(f1);
        hosted.wait(f2);
        std::vector<std::byte> expected(bytes), actual(bytes);
        owned.output(f1.slot).read(0, expected);
        (f2.slot == 0 ? a : b).read(offset, actual);
        EXPECT_TRUE(expected == actual) << "t = " << t;
    }
    std::vector<float> p, n;
    EXPECT_THROW(hosted.download(PlayerFrame{0, 0.0}, p, n), InvalidInput);
    // A range the host says is a vertex short of a frame is refused before anything is written.
    const PlayerOutput tooSmall[] = {{a.handle(), offset, bytes - 16}, {b.handle(), offset, bytes}};
    EXPECT_THROW(hosted.setOutputs(tooSmall), InvalidInput);
    const PlayerOutput exact[] = {{a.handle(), offset, bytes}, {b.handle(), offset, bytes}};
    EXPECT_NO_THROW(hosted.setOutputs(exact));
}

// Embedding: the host records the frame into its own command buffer and submits it itself (no submit, fence or wait
// of the player's); the frame is the one submit() makes, byte for byte, and the recorded barrier satisfies validation
// for a draw-side read.
TEST_F(PlayerTest, HostRecordedFramesEqualSubmittedOnes) {
    PlayerOptions options;
    options.framesInFlight = 2;
    options.readback = true;
    Player player(ctx(), rig(), options);
    player.setCurves(testCurves(rig().auCount()));
    const vk::raii::CommandPool pool(
        ctx().device(),
        vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, ctx().queueFamily()));
    vk::raii::CommandBuffers buffers(ctx().device(),
                                     vk::CommandBufferAllocateInfo(*pool, vk::CommandBufferLevel::ePrimary, 1));
    const vk::raii::Fence fence(ctx().device(), vk::FenceCreateInfo());
    for (const double t : {0.45, 0.7}) {
        const PlayerFrame submitted = player.submit(t);
        player.wait(submitted);
        const std::vector<std::byte> expected(player.frameBytes(submitted).begin(), player.frameBytes(submitted).end());
        const vk::CommandBuffer cmd = *buffers[0];
        cmd.reset();
        cmd.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
        const PlayerFrame recorded = player.record(cmd, 1 - submitted.slot, t); // the slot not just used
        cmd.end();
        ctx().queue().submit(vk::SubmitInfo({}, {}, cmd), *fence);
        ASSERT_EQ(ctx().device().waitForFences(*fence, VK_TRUE, UINT64_MAX), vk::Result::eSuccess);
        ctx().device().resetFences(*fence);
        const std::span<const std::byte> actual = player.frameBytes(recorded);
        EXPECT_TRUE(std::equal(expected.begin(), expected.end(), actual.begin(), actual.end())) << "t = " << t;
        EXPECT_GT(player.gpuMilliseconds(recorded), 0.0);
    }
    EXPECT_THROW((void)player.record(*buffers[0], 2, 0.0), InvalidInput);
}

// A host's frame sync through timeline semaphores: the frame waits for a value the host signals later (it cannot run
// before), then signals the next value; it is the same frame as a plain submit's.
TEST_F(PlayerTest, SubmitWaitsForAndSignalsTimelineValues) {
    ASSERT_TRUE(ctx().timelineSemaphores()) << ctx().deviceName() << " has no timeline semaphores";
    PlayerOptions options;
    options.readback = true;
    Player player(ctx(), rig(), options);
    player.setCurves(testCurves(rig().auCount()));
    const PlayerFrame plain = player.submit(0.6);
    player.wait(plain);
    const std::vector<std::byte> expected(player.frameBytes(plain).begin(), player.frameBytes(plain).end());

    const HostHold hold(ctx()); // waits for 1
    const std::uint64_t signalValue = 2;
    SubmitSync sync = hold.sync;
    sync.signal = {&hold.semaphore, 1};
    sync.signalValues = {&signalValue, 1};
    const PlayerFrame frame = player.submit(0.6, sync);
    EXPECT_EQ(hold.timeline.getCounterValue(), 0u) << "the frame ran before the value it waits for";
    hold.release();
    EXPECT_EQ(ctx().device().waitSemaphores(vk::SemaphoreWaitInfo({}, hold.semaphore, signalValue), UINT64_MAX),
              vk::Result::eSuccess);
    player.wait(frame);
    const std::span<const std::byte> actual = player.frameBytes(frame);
    EXPECT_TRUE(std::equal(expected.begin(), expected.end(), actual.begin(), actual.end()));
    SubmitSync mismatched = sync;
    mismatched.waitStages = {};
    EXPECT_THROW((void)player.submit(0.6, mismatched), InvalidInput);
}

// A face tracker's weights: per frame, per slot, with no wait. Frame A waits on a timeline value the host has not yet
// signalled while the weights of frame B are set and B is submitted (a setter that waited for the device would never
// return); each frame then holds its own weights, clamped to [0, 1] as the reference clamps them.
TEST_F(PlayerTest, WeightsDriveEachFrameWithoutWaiting) {
    ASSERT_TRUE(ctx().timelineSemaphores()) << ctx().deviceName() << " has no timeline semaphores";
    ASSERT_EQ(rig().shapeNames.size(), rig().shapeCount) << "the synthetic rig names its shapes";
    PlayerOptions options;
    options.format = PlayerVertexFormat::PositionNormalFloat;
    options.readback = true;
    Player player(ctx(), rig(), options);
    std::vector<float> auWeights(rig().auCount()), shapeWeights(rig().shapeCount);
    for (std::size_t a = 0; a < auWeights.size(); ++a) {
        auWeights[a] = 0.1f + 0.8f * static_cast<float>(a % 7) / 6.0f;
    }
    auWeights.front() = 1.7f; // clamped to 1
    auWeights.back() = -0.3f; // clamped to 0
    for (std::size_t j = 0; j < shapeWeights.size(); ++j) {
        shapeWeights[j] = 0.9f - 0.7f * static_cast<float>(j % 5) / 4.0f;
    }
    shapeWeights[1] = 2.0f;

    HostHold hold(ctx());
    player.setAuWeights(auWeights);
    const PlayerFrame a = player.submit(0.0, hold.sync);
    player.setShapeWeights(shapeWeights);
    const PlayerFrame b = player.submit(0.0);
    hold.release();

    const double diagonal = diagonalOf(rig());
    std::vector<float> positions, normals;
    player.wait(a);
    player.download(a, positions, normals);
    const DenseFrame expectedA = referenceFrame(rig(), shapeWeightsFromAus(rig(), clampedWeights(auWeights)));
    EXPECT_LE(maxAbsDifference(positions, expectedA.positions), 1e-5 * diagonal);
    EXPECT_LE(maxAbsDifference(normals, expectedA.normals), 1e-5);
    player.wait(b);
    player.download(b, positions, normals);
    const DenseFrame expectedB = referenceFrame(rig(), clampedWeights(shapeWeights));
    EXPECT_LE(maxAbsDifference(positions, expectedB.positions), 1e-5 * diagonal);
    EXPECT_LE(maxAbsDifference(normals, expectedB.normals), 1e-5);
    const std::vector<std::byte> bytesB(player.frameBytes(b).begin(), player.frameBytes(b).end());

    // By name: the same shape weights give the same bytes; names left out weigh 0.
    std::vector<NamedWeight> named;
    for (std::size_t j = 0; j < shapeWeights.size(); ++j) {
        named.push_back({rig().shapeNames[j], shapeWeights[j]});
    }
    player.setWeights(named);
    const PlayerFrame byName = player.submit(0.0);
    player.wait(byName);
    const std::span<const std::byte> bytesByName = player.frameBytes(byName);
    EXPECT_TRUE(std::equal(bytesB.begin(), bytesB.end(), bytesByName.begin(), bytesByName.end()));
    const std::vector<NamedWeight> oneAu = {{rig().auNames[2], 0.75f}};
    player.setWeights(oneAu);
    const PlayerFrame single = player.submit(0.0);
    player.wait(single);
    player.download(single, positions, normals);
    std::vector<float> onlyAu2(rig().auCount(), 0.0f);
    onlyAu2[2] = 0.75f;
    const DenseFrame expectedSingle = referenceFrame(rig(), shapeWeightsFromAus(rig(), onlyAu2));
    EXPECT_LE(maxAbsDifference(positions, expectedSingle.positions), 1e-5 * diagonal);

    // A recipe takes over again.
    const std::vector<PackedCurve> curves = testCurves(rig().auCount());
    player.setCurves(curves);
    const PlayerFrame curveFrame = player.submit(0.6);
    player.wait(curveFrame);
    player.download(curveFrame, positions, normals);
    EXPECT_LE(maxAbsDifference(positions, cpuFrame(rig(), curves, 0.6f).positions), 1e-5 * diagonal);

    const auto refusal = [&](auto&& call) {
        try {
            call();
        } catch (const InvalidInput& e) {
            return std::string(e.what());
        }
        return std::string("(accepted)");
    };
    const std::vector<float> tooFew(rig().auCount() - 1, 0.5f);
    EXPECT_NE(refusal([&] { player.setAuWeights(tooFew); }).find("weights for a rig of"), std::string::npos);
    std::vector<float> withNan(rig().shapeCount, 0.0f);
    withNan[3] = std::nanf("");
    EXPECT_NE(refusal([&] { player.setShapeWeights(withNan); }).find("weight 3 is not finite"), std::string::npos);
    const std::vector<NamedWeight> unknown = {{"noSuchShape", 1.0f}};
    EXPECT_NE(refusal([&] { player.setWeights(unknown); }).find("'noSuchShape' is neither an AU nor a shape"),
              std::string::npos);
    const std::vector<NamedWeight> mixed = {{rig().auNames[0], 0.5f}, {rig().shapeNames[0], 0.5f}};
    EXPECT_NE(refusal([&] { player.setWeights(mixed); }).find("mixed"), std::string::npos);
    const std::vector<NamedWeight> twice = {{rig().shapeNames[0], 0.5f}, {rig().shapeNames[0], 0.2f}};
    EXPECT_NE(refusal([&] { player.setWeights(twice); }).find("given twice"), std::string::npos);
    // A refused call leaves the curves in charge.
    const PlayerFrame after = player.submit(0.6);
    player.wait(after);
    player.download(after, positions, normals);
    EXPECT_LE(maxAbsDifference(positions, cpuFrame(rig(), curves, 0.6f).positions), 1e-5 * diagonal);
}

// A new recipe waits for no frame in flight: frame A, held by a timeline value the host has not signalled, keeps the
// curves it was submitted with while three times as many curves are set and frame B plays them (its slot's curve
// buffer grows while that slot is idle); frame C, in A's slot, takes them once A is done.
TEST_F(PlayerTest, RecipesChangeWithoutWaitingForFramesInFlight) {
    ASSERT_TRUE(ctx().timelineSemaphores()) << ctx().deviceName() << " has no timeline semaphores";
    PlayerOptions options;
    options.format = PlayerVertexFormat::PositionNormalFloat;
    options.readback = true;
    Player player(ctx(), rig(), options);
    const std::vector<PackedCurve> first = testCurves(rig().auCount());
    std::vector<PackedCurve> second;
    for (std::uint32_t a = 0; a < rig().auCount(); ++a) {
        for (int k = 0; k < 3; ++k) { // three overlapping events per AU (summed, clamped)
            CurveParams p;
            p.onsetLatency = 0.05 * k + 0.01 * (a % 3);
            p.peakLatency = 0.5 + 0.1 * k;
            p.offsetLatency = 1.4;
            p.peakAmplitude = 0.2 + 0.1 * k;
            second.push_back(PackedCurve{AuCurve(p).segments(0.0), a});
        }
    }
    player.setCurves(first);

    HostHold hold(ctx());
    const PlayerFrame a = player.submit(0.6, hold.sync);
    player.setCurves(second); // a setter that waited for the device would never return: A waits for the host
    const PlayerFrame b = player.submit(0.6);
    hold.release();

    const double tolerance = 1e-5 * diagonalOf(rig());
    std::vector<float> positions, normals;
    const auto expectFrame = [&](const PlayerFrame& frame, const std::vector<PackedCurve>& curves, const char* name) {
        player.wait(frame);
        player.download(frame, positions, normals);
        EXPECT_LE(maxAbsDifference(positions, cpuFrame(rig(), curves, 0.6f).positions), tolerance) << name;
    };
    expectFrame(a, first, "frame A");         // read before its slot is reused
    const PlayerFrame c = player.submit(0.6); // A's slot: takes the new curves
    expectFrame(b, second, "frame B");
    expectFrame(c, second, "frame C");
    EXPECT_GT(maxAbsDifference(cpuFrame(rig(), first, 0.6f).positions, cpuFrame(rig(), second, 0.6f).positions),
              100 * tolerance)
        << "the two recipes must differ for this test to mean anything";
}

// A host's own loader entry points (as volk or a host's layer gives them): everything facsmap calls is loaded through
// them, so the host sees facsmap's queue submits and the pipeline cache its pipelines are made with.
namespace counting {
std::atomic<int> submits{0};
std::atomic<int> pipelines{0};
VkPipelineCache lastCache = VK_NULL_HANDLE;
PFN_vkQueueSubmit realQueueSubmit = nullptr;
PFN_vkCreateComputePipelines realCreateComputePipelines = nullptr;
PFN_vkGetDeviceProcAddr realGetDeviceProcAddr = nullptr;
VKAPI_ATTR VkResult VKAPI_CALL queueSubmit(VkQueue queue, uint32_t count, const VkSubmitInfo* infos, VkFence fence) {
    ++submits;
    return realQueueSubmit(queue, count, infos, fence);
}
VKAPI_ATTR VkResult VKAPI_CALL createComputePipelines(VkDevice device, VkPipelineCache cache, uint32_t count,
                                                      const VkComputePipelineCreateInfo* infos,
                                                      const VkAllocationCallbacks* allocator, VkPipeline* out) {
    ++pipelines;
    lastCache = cache;
    return realCreateComputePipelines(device, cache, count, infos, allocator, out);
}
VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL getDeviceProcAddr(VkDevice device, const char* name) {
    // A loader's vkGetDeviceProcAddr returns itself for its own name (Vulkan-Hpp reloads it through itself).
    if (std::strcmp(name, "vkGetDeviceProcAddr") == 0) {
        return reinterpret_cast<PFN_vkVoidFunction>(&getDeviceProcAddr);
    }
    if (std::strcmp(name, "vkQueueSubmit") == 0) {
        realQueueSubmit = reinterpret_cast<PFN_vkQueueSubmit>(realGetDeviceProcAddr(device, name));
        return reinterpret_cast<PFN_vkVoidFunction>(&queueSubmit);
    }
    if (std::strcmp(name, "vkCreateComputePipelines") == 0) {
        realCreateComputePipelines =
            reinterpret_cast<PFN_vkCreateComputePipelines>(realGetDeviceProcAddr(device, name));
        return reinterpret_cast<PFN_vkVoidFunction>(&createComputePipelines);
    }
    return realGetDeviceProcAddr(device, name);
}
VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL getInstanceProcAddr(VkInstance instance, const char* name) {
    if (std::strcmp(name, "vkGetDeviceProcAddr") == 0) {
        realGetDeviceProcAddr = reinterpret_cast<PFN_vkGetDeviceProcAddr>(vkGetInstanceProcAddr(instance, name));
        return reinterpret_cast<PFN_vkVoidFunction>(&getDeviceProcAddr);
    }
    return vkGetInstanceProcAddr(instance, name);
}
} // namespace counting

TEST(PlayerEmbedding, TheHostsLoaderSeesEverySubmitAndRecordedFramesMakeNone) {
    SampledRigOptions sampling;
    sampling.densePoints = 20'000;
    const PlaybackRig rig = buildPlaybackRig(makeSyntheticSampledRig(30, sampling));
    test::HostDevice host;
    VkPipelineCacheCreateInfo cacheInfo{};
    cacheInfo.sType = VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO;
    VkPipelineCache cache = VK_NULL_HANDLE;
    ASSERT_EQ(vkCreatePipelineCache(host.device, &cacheInfo, nullptr, &cache), VK_SUCCESS);
    {
        AdoptedDevice adopted = host.adopted();
        adopted.getInstanceProcAddr = &counting::getInstanceProcAddr;
        adopted.pipelineCache = cache;
        const Context context(adopted);
        ASSERT_NE(context.pipelineCache(), nullptr);
        counting::submits = 0;
        counting::pipelines = 0;
        PlayerOptions options;
        options.readback = true;
        Player player(context, rig, options);
        EXPECT_EQ(counting::pipelines.load(), 3) << "the player's three kernels, made through the host's loader";
        EXPECT_EQ(counting::lastCache, cache) << "facsmap's pipelines did not go into the host's cache";
        player.setRecipe(builtinRecipe("happiness"));
        const int initialisation = counting::submits.load();
        EXPECT_GT(initialisation, 0) << "the rig's uploads were not loaded through the host's loader";
        const PlayerFrame submitted = player.submit(0.7);
        player.wait(submitted);
        EXPECT_EQ(counting::submits.load(), initialisation + 1) << "submit() is one vkQueueSubmit";
        const std::vector<std::byte> expected(player.frameBytes(submitted).begin(), player.frameBytes(submitted).end());

        // The host's frame loop: facsmap records, the host submits (its own vkQueueSubmit, not counted).
        test::HostCommands commands(host);
        const int beforeLoop = counting::submits.load();
        for (int k = 0; k < 5; ++k) {
            const PlayerFrame frame = player.record(commands.begin(), static_cast<std::uint32_t>(k % 2), 0.7);
            commands.submitAndWait();
            const std::span<const std::byte> bytes = player.frameBytes(frame);
            EXPECT_TRUE(std::equal(expected.begin(), expected.end(), bytes.begin(), bytes.end())) << "frame " << k;
        }
        EXPECT_EQ(counting::submits.load(), beforeLoop) << "facsmap submitted in the host's frame loop";
    }
    vkDestroyPipelineCache(host.device, cache, nullptr); // still the host's: facsmap did not destroy it
    EXPECT_EQ(host.validationMessages.load(), 0) << host.lastMessage;
}

// The host's allocation callbacks: every object facsmap creates on the adopted device goes through them, and every
// one is freed again when the player, the crowd and the Context are gone.
namespace counted {
std::atomic<long> allocations{0};
std::atomic<long> live{0};
void* VKAPI_CALL allocate(void*, size_t size, size_t alignment, VkSystemAllocationScope) {
    ++allocations;
    ++live;
    return std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
}
void* VKAPI_CALL reallocate(void*, void* original, size_t size, size_t alignment, VkSystemAllocationScope scope) {
    if (original == nullptr) {
        return allocate(nullptr, size, alignment, scope);
    }
    // The old block's size is unknown here: a fresh block of `size` with the old bytes up to what malloc kept.
    void* fresh = std::aligned_alloc(alignment, (size + alignment - 1) / alignment * alignment);
    std::memcpy(fresh, original, std::min(size, malloc_usable_size(original)));
    std::free(original);
    return fresh;
}
void VKAPI_CALL release(void*, void* memory) {
    if (memory != nullptr) {
        --live;
        std::free(memory);
    }
}
} // namespace counted

TEST(PlayerEmbedding, EveryObjectGoesThroughTheHostsAllocationCallbacks) {
    SampledRigOptions sampling;
    sampling.densePoints = 5'000;
    const PlaybackRig rig = buildPlaybackRig(makeSyntheticSampledRig(30, sampling));
    test::HostDevice host;
    VkAllocationCallbacks callbacks{};
    callbacks.pfnAllocation = &counted::allocate;
    callbacks.pfnReallocation = &counted::reallocate;
    callbacks.pfnFree = &counted::release;
    counted::allocations = 0;
    counted::live = 0;
    {
        AdoptedDevice adopted = host.adopted();
        adopted.allocator = &callbacks;
        const Context context(adopted);
        const auto asset = RigAsset::create(context, rig);
        Player player(asset);
        player.setRecipe(builtinRecipe("happiness"));
        const PlayerFrame frame = player.submit(0.5);
        player.wait(frame);
        EXPECT_GT(counted::allocations.load(), 50) << "buffers, memory, views, pipelines, pools, fences";
        EXPECT_GT(counted::live.load(), 0);
    }
    EXPECT_EQ(counted::live.load(), 0) << "facsmap left objects of the host's allocator behind";
    EXPECT_EQ(host.validationMessages.load(), 0) << host.lastMessage;
}

TEST_F(PlayerTest, FramesInFlightGiveTheSameResultsAsOneFrameAtATime) {
    const std::vector<PackedCurve> curves = testCurves(rig().auCount());
    PlayerOptions single;
    single.framesInFlight = 1;
    single.readback = true;
    Player one(ctx(), rig(), single);
    one.setCurves(curves);
    PlayerOptions triple = single;
    triple.framesInFlight = 3;
    Player three(ctx(), rig(), triple);
    three.setCurves(curves);
    const double times[] = {0.25, 0.4, 0.55, 0.8, 1.1, 0.33};
    std::vector<PlayerFrame> frames;
    std::vector<std::vector<std::byte>> inFlight;
    for (std::size_t k = 0; k < std::size(times); ++k) {
        if (frames.size() == 3) { // the slot about to be reused: collect its frame first
            three.wait(frames.front());
            const auto bytes = three.frameBytes(frames.front());
            inFlight.emplace_back(bytes.begin(), bytes.end());
            frames.erase(frames.begin());
        }
        frames.push_back(three.submit(times[k]));
    }
    for (const PlayerFrame& f : frames) {
        three.wait(f);
        const auto bytes = three.frameBytes(f);
        inFlight.emplace_back(bytes.begin(), bytes.end());
    }
    ASSERT_EQ(inFlight.size(), std::size(times));
    for (std::size_t k = 0; k < std::size(times); ++k) {
        const PlayerFrame f = one.submit(times[k]);
        one.wait(f);
        const auto bytes = one.frameBytes(f);
        EXPECT_TRUE(std::equal(bytes.begin(), bytes.end(), inFlight[k].begin(), inFlight[k].end()))
            << "t = " << times[k];
    }
}

TEST(PlaybackRigTest, QuantisedReferenceFollowsTheBindingFormula) {
    const Rig rig = proceduralRig(50'000);
    const PlaybackRig playback = buildPlaybackRig(rig);
    std::vector<float> shapeWeights(playback.shapeCount);
    for (std::size_t j = 0; j < shapeWeights.size(); ++j) {
        shapeWeights[j] = 0.2f + 0.6f * static_cast<float>(j % 4) / 3.0f;
    }
    const DenseFrame frame = referenceFrame(playback, shapeWeights);
    // binding.hpp's formula on the unquantised binding (applyBinding), template normals as the player makes them.
    Positions deformed = rig.templateNeutral;
    for (std::size_t j = 0; j < rig.shapeDisplacements.size(); ++j) {
        deformed += double{shapeWeights[j]} * rig.shapeDisplacements[j];
    }
    const Positions restNormals = vertexNormals(rig.templateNeutral, rig.binding.templateTriangles);
    const Positions deformedNormals = vertexNormals(deformed, rig.binding.templateTriangles);
    Positions positions, normals;
    applyBinding(rig.binding, rig.target.positions, Positions(), rig.templateNeutral, restNormals, deformed,
                 deformedNormals, positions, normals);
    const double diagonal = diagonalOf(playback);
    double worstP = 0.0, worstN = 0.0;
    for (Eigen::Index i = 0; i < positions.rows(); ++i) {
        for (int c = 0; c < 3; ++c) {
            worstP = std::max(worstP, std::abs(positions(i, c) - frame.positions[3 * i + c]));
            worstN = std::max(worstN, std::abs(normals(i, c) - frame.normals[3 * i + c]));
        }
    }
    // Quantisation: the falloff weight to 1/4095 of a displacement, the rest-normal term to ~1/256.
    EXPECT_LE(worstP, 1e-4 * diagonal);
    EXPECT_LE(worstN, 1e-2);
    EXPECT_GT(worstP, 0.0); // the test compares two different computations
}

// The rest complement c of a fully bound vertex its binding reproduces is stored as 0 (playback_rig.hpp); a faded
// vertex, or one the binding misses by more than the tolerance, keeps its own. Either way the rest frame gives back
// the target's positions.
TEST(PlaybackRigTest, BoundVerticesTheBindingReproducesStoreNoRestComplement) {
    SampledRigOptions options;
    options.densePoints = 20'000;
    options.seed = 3;
    options.fadedFraction = 0.3;
    Rig rig = makeSyntheticSampledRig(30, options);
    const PlaybackRig exact = buildPlaybackRig(rig);
    const double diagonal = diagonalOf(exact);
    // One fully bound vertex moved off its binding by 1e-3 of the template's size (100 times the tolerance).
    std::size_t moved = 0;
    while (rig.binding.points[moved].weight != 1.0f) ++moved;
    rig.target.positions(static_cast<Eigen::Index>(moved), 1) += 1e-3 * diagonal;
    const PlaybackRig playback = buildPlaybackRig(rig);
    auto restOf = [&](std::size_t i) {
        float c[3];
        std::memcpy(c, playback.records.data() + std::size_t{kPlaybackRecordWords} * i + FACSMAP_RECORD_REST_WORD,
                    sizeof c);
        return std::max({std::abs(c[0]), std::abs(c[1]), std::abs(c[2])});
    };
    std::size_t zero = 0, own = 0;
    for (std::size_t i = 0; i < playback.denseVertices; ++i) {
        const bool bound = rig.binding.points[i].weight == 1.0f && i != moved;
        if (bound) {
            EXPECT_EQ(restOf(i), 0.0f) << "dense vertex " << i;
        } else {
            EXPECT_GT(restOf(i), 0.0f) << "dense vertex " << i;
        }
        (bound ? zero : own) += 1;
    }
    EXPECT_GT(zero, playback.denseVertices / 2);
    EXPECT_GT(own, playback.denseVertices / 5);
    EXPECT_NEAR(restOf(moved), 1e-3 * diagonal, 1e-6 * diagonal);
    const DenseFrame rest = referenceFrame(playback, std::vector<float>(playback.shapeCount, 0.0f));
    double worst = 0.0;
    for (std::size_t i = 0; i < playback.denseVertices; ++i) {
        for (int c = 0; c < 3; ++c) {
            worst = std::max(worst, std::abs(rig.target.positions(static_cast<Eigen::Index>(i), c) -
                                             double{rest.positions[3 * i + c]}));
        }
    }
    EXPECT_LE(worst, kPlaybackRestTolerance * diagonal + 1e-6 * diagonal);
}

// Vertices with a rest complement of their own (faded ones, the still vertices of partly still blocks) beside fully
// bound ones without, found through the rest masks, give the reference's frames: in one chunk, in several (each its
// own rest table and masks), and with 16-vertex workgroups (a mask's group then spans two blocks, one may be still).
TEST_F(VulkanTest, VerticesWithAndWithoutRestComplementsMatchTheReference) {
    SampledRigOptions options;
    options.densePoints = 200'000;
    options.seed = 5;
    options.fadedFraction = 0.01;
    options.staticFraction = 0.2;
    options.staticRun = 3000;
    const PlaybackRig rig = buildPlaybackRig(makeSyntheticSampledRig(60, options));
    const std::vector<PackedCurve> curves = testCurves(rig.auCount());
    const double diagonal = diagonalOf(rig);
    struct Layout {
        vk::DeviceSize maxBinding;
        std::uint32_t workgroupSize;
    };
    for (const Layout layout : {Layout{0, 256}, Layout{vk::DeviceSize{3} << 19, 256}, Layout{0, 16}}) {
        const auto asset = RigAsset::create(ctx(), rig,
                                            RigAssetOptions{.format = PlayerVertexFormat::PositionNormalFloat,
                                                            .workgroupSize = layout.workgroupSize,
                                                            .maxBindingBytes = layout.maxBinding});
        EXPECT_EQ(asset->chunks().size() > 1, layout.maxBinding > 0);
        EXPECT_GT(asset->restVertices(), asset->activeVertices() / 200);
        EXPECT_LT(asset->restVertices(), asset->activeVertices() / 4);
        PlayerOptions playerOptions;
        playerOptions.format = PlayerVertexFormat::PositionNormalFloat;
        playerOptions.maxBindingBytes = layout.maxBinding;
        playerOptions.workgroupSize = layout.workgroupSize;
        Player player(asset, playerOptions);
        player.setCurves(curves);
        std::vector<float> positions, normals;
        for (const float t : {0.6f, 5.0f}) {
            const PlayerFrame frame = player.submit(t);
            player.wait(frame);
            player.download(frame, positions, normals);
            const DenseFrame expected = cpuFrame(rig, curves, t);
            EXPECT_LE(maxAbsDifference(positions, expected.positions), 1e-5 * diagonal)
                << "t = " << t << ", " << asset->chunks().size() << " chunks, workgroups of " << layout.workgroupSize;
            EXPECT_LE(maxAbsDifference(normals, expected.normals), 1e-5) << "t = " << t;
        }
    }
    EXPECT_EQ(ctx().validationMessageCount(), 0u) << ctx().lastValidationMessage();
}

TEST_F(VulkanTest, IctIdentityRigMatchesTheReferenceAndTheTemplate) {
    FACSMAP_REQUIRE_DATA(data);
    const std::filesystem::path ict = data / "ict-facekit";
    Rig rig;
    rig.target = readMesh(ict / "generic_neutral_mesh.obj");
    rig.templateNeutral = rig.target.positions;
    rig.binding.templateTriangles = rig.target.triangles();
    // Identity binding: every vertex is the corner of one of its triangles, offset 0, weight 1.
    rig.binding.points.assign(rig.target.vertexCount(), BoundPoint{});
    std::vector<bool> bound(rig.target.vertexCount(), false);
    for (std::size_t t = 0; t < rig.binding.templateTriangles.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = rig.binding.templateTriangles[t][k];
            if (!bound[v]) {
                bound[v] = true;
                rig.binding.points[v] =
                    BoundPoint{static_cast<std::uint32_t>(t), k == 1 ? 1.0f : 0.0f, k == 2 ? 1.0f : 0.0f, 0.0f, 1.0f};
            }
        }
    }
    for (const char* name :
         {"mouthSmile_L", "mouthSmile_R", "jawOpen", "browInnerUp_L", "browInnerUp_R", "eyeBlink_L", "eyeBlink_R"}) {
        rig.shapeNames.emplace_back(name);
        rig.shapeDisplacements.push_back(readMesh(ict / "expressions" / (std::string(name) + ".obj")).positions -
                                         rig.templateNeutral);
    }
    rig.actionUnits = ictFacsTable(rig.shapeNames);
    const PlaybackRig playback = buildPlaybackRig(rig);
    PlayerOptions options;
    options.format = PlayerVertexFormat::PositionNormalFloat;
    Player player(ctx(), playback, options);
    Recipe recipe = builtinRecipe("happiness");
    for (AuEvent& e : recipe.events) {
        if (e.au == "AU6") e.au = "AU27"; // the rig has AU1, AU12, AU27, AU45 only
    }
    player.setRecipe(recipe);
    const std::vector<PackedCurve> packed = packRecipe(recipe, playback.auNames);
    const double diagonal = diagonalOf(playback);
    for (const double t : {0.0, 0.5, 1.0}) {
        const PlayerFrame frame = player.submit(t);
        player.wait(frame);
        std::vector<float> positions, normals;
        player.download(frame, positions, normals);
        const DenseFrame expected = cpuFrame(playback, packed, static_cast<float>(t));
        EXPECT_LE(maxAbsDifference(positions, expected.positions), 1e-5 * diagonal) << "t = " << t;
        EXPECT_LE(maxAbsDifference(normals, expected.normals), 1e-5) << "t = " << t;
        // Identity binding: the dense target IS the blended template, x + sum_j s_j D_j.
        const std::vector<float> auWeights = auWeightsAt(recipe, playback.auNames, t);
        const std::vector<float> shapeWeights = shapeWeightsFromAus(playback, auWeights);
        double worst = 0.0;
        for (Eigen::Index v = 0; v < rig.templateNeutral.rows(); ++v) {
            Eigen::RowVector3d x = rig.templateNeutral.row(v);
            for (std::size_t j = 0; j < shapeWeights.size(); ++j) {
                x += double{shapeWeights[j]} * rig.shapeDisplacements[j].row(v);
            }
            for (int c = 0; c < 3; ++c) {
                worst = std::max(worst, std::abs(x(c) - positions[3 * v + c]));
            }
        }
        EXPECT_LE(worst, 1e-4 * diagonal) << "t = " << t; // barycentric 1/65535 and float rounding
    }
}

// The whole transfer (conform, deviation transfer, bindToSurface) of ICT-FaceKit's skin region and its 35
// expressions onto a random ICT identity's skin: the binding is the transfer's own (offsets, partial weights), not an
// identity one. Cost: the conform dominates (~16 s on the 2-core machines), nothing is cached between runs.
using PlayerTransferTest = VulkanTest;

TEST_F(PlayerTransferTest, TransferredIctIdentityRigMatchesTheReference) {
    FACSMAP_REQUIRE_DATA(data);
    namespace fs = std::filesystem;
    const fs::path ict = data / "ict-facekit";
    SourceFace source;
    source.neutral = readMesh(ict / "generic_neutral_mesh.obj");
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(ict / "expressions")) {
        if (isMeshFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
        source.shapeNames.push_back(file.stem().string());
        source.shapes.push_back(readMesh(file).positions);
    }
    source.landmarks = readLandmarks(fs::path(FACSMAP_PLAYER_SOURCE_DIR) / "data" / "landmarks" / "ict_neutral.json");
    // The peer identity: numpy.random.default_rng(0).standard_normal(10) as PCA weights.
    const double weights[10] = {0.12573022, -0.13210486, 0.64042265, 0.10490012,  -0.53566937,
                                0.36159505, 1.30400005,  0.94708096, -0.70373524, -1.26542147};
    Mesh identity = source.neutral;
    for (int k = 0; k < 10; ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "identity%03d.obj", k);
        identity.positions += weights[k] * (readMesh(ict / "identities" / name).positions - source.neutral.positions);
    }
    const std::vector<std::uint32_t> skin = parseVertexRanges("0-11247", source.neutral.vertexCount());
    Mesh target = cutToVertices(identity, skin).mesh; // what a scan shows: the skin only
    target.normals = Positions();                     // the neutral's normals do not fit the identity
    TransferPipelineOptions options;
    options.templateRegion = skin;
    const TransferPipelineResult transferred = runTransferPipeline(source, nullptr, target, source.landmarks, options);
    const PlaybackRig playback = buildPlaybackRig(transferred.rig);
    ASSERT_EQ(playback.denseVertices, target.vertexCount());
    // The binding really is the transfer's: points off the template surface and points fading out exist.
    std::size_t offsetPoints = 0, fadedPoints = 0;
    for (const BoundPoint& p : transferred.rig.binding.points) {
        offsetPoints += p.offset != 0.0f ? 1 : 0;
        fadedPoints += p.weight < 1.0f ? 1 : 0;
    }
    EXPECT_GT(offsetPoints, 0u);
    EXPECT_GT(fadedPoints, 0u);

    PlayerOptions playerOptions;
    playerOptions.format = PlayerVertexFormat::PositionNormalFloat;
    Player player(ctx(), playback, playerOptions);
    const Recipe recipe = builtinRecipe("fear"); // 7 AUs, all in the ICT FACS table
    player.setRecipe(recipe);
    const std::vector<PackedCurve> packed = packRecipe(recipe, playback.auNames);
    const double diagonal = diagonalOf(playback);
    std::vector<float> positions, normals;
    double largestMotion = 0.0;
    const DenseFrame rest = referenceFrame(playback, std::vector<float>(playback.shapeCount, 0.0f));
    for (const double t : {0.0, 0.2, 0.5, 0.9, 1.4, recipe.duration() + 0.5}) {
        const PlayerFrame frame = player.submit(t);
        player.wait(frame);
        player.download(frame, positions, normals);
        const DenseFrame expected = cpuFrame(playback, packed, static_cast<float>(t));
        EXPECT_LE(maxAbsDifference(positions, expected.positions), 1e-5 * diagonal) << "t = " << t;
        // Normals are normalised sums of float cross products on both sides, summed in a different order; where a
        // vertex's triangles nearly cancel, rounding reaches ~1e-5 (1.4e-5 measured after the session-3 conform
        // changed this fit; the positions still agree to 1e-5 of the diagonal).
        EXPECT_LE(maxAbsDifference(normals, expected.normals), 5e-5) << "t = " << t;
        largestMotion = std::max(largestMotion, maxAbsDifference(expected.positions, rest.positions));
    }
    EXPECT_GT(largestMotion, 1e-3 * diagonal); // the frames compared are not all the rest pose
}

} // namespace
} // namespace facsmap
