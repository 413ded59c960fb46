// ComputePipeline, GpuTimer, StreamCopyKernel and BlendKernel against CPU references.
#include "vulkan_fixture.hpp"

#include "facsmap/baselines/blend.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/compute_pipeline.hpp"
#include "facsmap/gpu/gpu_timer.hpp"
#include "facsmap/baselines/stream_copy.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <facsmap/shaders/stream_copy_comp.h>

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <random>
#include <vector>

namespace facsmap::test {
namespace {

using PipelineTest = VulkanTest;
using BlendTest = VulkanTest;

ComputePipelineDesc copyDesc(uint32_t maxSets = 16) {
    ComputePipelineDesc desc;
    desc.storageBuffers = 2;
    desc.maxDescriptorSets = maxSets;
    return desc;
}

BlendOptions blendOptions(uint32_t workgroupSize, vk::DeviceSize maxBindingBytes) {
    BlendOptions options;
    options.workgroupSize = workgroupSize;
    options.maxBindingBytes = maxBindingBytes;
    return options;
}

struct TooLargePush {
    float values[33]; // 132 bytes > 128
};

TEST_F(PipelineTest, PushConstantsLargerThanDeviceLimitThrow) {
    if (ctx().limits().maxPushConstantsSize >= sizeof(TooLargePush)) {
        GTEST_SKIP() << "device allows " << ctx().limits().maxPushConstantsSize << " bytes of push constants";
    }
    try {
        const ComputePipeline<TooLargePush> pipeline(ctx(), stream_copy_comp, copyDesc());
        FAIL() << "132 bytes of push constants must be refused";
    } catch (const VulkanError& e) {
        EXPECT_NE(std::string(e.what()).find("maxPushConstantsSize"), std::string::npos) << e.what();
    }
}

TEST_F(PipelineTest, DescriptorRangesAreChecked) {
    const ComputePipeline<StreamCopyPush> pipeline(ctx(), stream_copy_comp, copyDesc(1));
    const DeviceBuffer buffer(ctx(), 4096);
    const vk::raii::DescriptorSet set = pipeline.allocateSet();
    const vk::DeviceSize maxRange = ctx().maxStorageBufferRange();
    const BufferRange tooLarge[] = {BufferRange{buffer.handle(), 0, maxRange + 16}, buffer.range(0, 16)};
    EXPECT_THROW(pipeline.updateSet(*set, tooLarge), InvalidInput);
    const BufferRange one[] = {buffer.range(0, 16)};
    EXPECT_THROW(pipeline.updateSet(*set, one), InvalidInput);
    const vk::DeviceSize alignment = ctx().limits().minStorageBufferOffsetAlignment;
    if (alignment > 1) {
        const BufferRange misaligned[] = {buffer.range(alignment / 2, 16), buffer.range(0, 16)};
        EXPECT_THROW(pipeline.updateSet(*set, misaligned), InvalidInput);
    }
    const BufferRange good[] = {buffer.range(0, 2048), buffer.range(2048, 2048)};
    EXPECT_NO_THROW(pipeline.updateSet(*set, good));
}

TEST_F(PipelineTest, GridFoldsLargeGroupCountsIntoTwoDimensions) {
    const ComputePipeline<StreamCopyPush> pipeline(ctx(), stream_copy_comp, copyDesc());
    const uint32_t maxX = ctx().limits().maxComputeWorkGroupCount[0];
    const uint64_t groups = uint64_t{maxX} * 3 + 17;
    const GroupGrid grid = pipeline.gridFor(groups);
    EXPECT_LE(grid.x, maxX);
    EXPECT_GE(uint64_t{grid.x} * grid.y, groups);
    EXPECT_LT(uint64_t{grid.x} * (grid.y - 1), groups); // no whole row of idle groups
    EXPECT_EQ(pipeline.gridFor(5).x, 5u);
    EXPECT_EQ(pipeline.gridFor(5).y, 1u);
}

// Copies through several chunks (binding limit forced down) and a grid wider than one row.
TEST_F(PipelineTest, StreamCopyCopiesEveryVec4) {
    const std::size_t count = 4 * 300'000 + 8; // floats: 300,002 vec4s
    std::vector<float> values(count);
    std::iota(values.begin(), values.end(), 0.5f);
    Buffer<float> source(ctx(), count);
    Buffer<float> destination(ctx(), count);
    source.upload(values);
    destination.raw().fill(0);
    StreamCopyKernel copy(ctx(), source.raw(), destination.raw(), count * sizeof(float), 64, 1 << 20);
    EXPECT_GT(copy.chunkCount(), 1u);
    const double ms = copy.run();
    EXPECT_GT(ms, 0.0);
    EXPECT_EQ(destination.download(), values);
    EXPECT_THROW(StreamCopyKernel(ctx(), source.raw(), destination.raw(), 20), InvalidInput);
    EXPECT_THROW(StreamCopyKernel(ctx(), source.raw(), destination.raw(), (count + 4) * sizeof(float)), InvalidInput);
}

TEST_F(PipelineTest, GpuTimerMeasuresPositivePlausibleTime) {
    const std::size_t bytes = std::size_t{32} << 20;
    const DeviceBuffer source(ctx(), bytes);
    const DeviceBuffer destination(ctx(), bytes);
    source.fill(1);
    StreamCopyKernel copy(ctx(), source, destination, bytes);
    (void)copy.run(); // first dispatch compiles the shader on lavapipe
    const double ms = copy.run();
    EXPECT_GT(ms, 0.0);
    EXPECT_LT(ms, 60'000.0) << "a 32 MiB copy cannot take a minute: timestampPeriod misapplied?";
    EXPECT_THROW((void)GpuTimer(ctx(), 0), InvalidInput);
    const GpuTimer timer(ctx(), 2);
    EXPECT_THROW((void)timer.milliseconds(2), InvalidInput);
}

struct BlendCase {
    std::vector<float> base;
    std::vector<float> displacements;
};

BlendCase randomCase(uint32_t vertices, uint32_t sets, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> position(-1.0f, 1.0f);
    std::uniform_real_distribution<float> offset(-0.1f, 0.1f);
    BlendCase c;
    c.base.resize(std::size_t{3} * vertices);
    c.displacements.resize(std::size_t{3} * vertices * sets);
    for (float& v : c.base) {
        v = position(rng);
    }
    for (float& d : c.displacements) {
        d = offset(rng);
    }
    return c;
}

std::vector<float> randomWeights(uint32_t sets, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> weight(-0.5f, 1.0f);
    std::vector<float> w(sets);
    for (float& x : w) {
        x = weight(rng);
    }
    return w;
}

// Compares with a double-precision reference; returns the number of components off by more than the tolerance.
std::size_t countMismatches(const BlendCase& c, std::span<const float> weights, const std::vector<float>& gpu) {
    const std::size_t perSet = c.base.size();
    std::size_t bad = 0;
    for (std::size_t i = 0; i < perSet; ++i) {
        double x = c.base[i];
        double magnitude = std::abs(c.base[i]);
        for (std::size_t k = 0; k < weights.size(); ++k) {
            const double term = double{weights[k]} * c.displacements[k * perSet + i];
            x += term;
            magnitude += std::abs(term);
        }
        // 1e-5 relative to the size of what was summed: float rounding of 35 terms stays well inside.
        if (std::abs(gpu[i] - x) > 1e-5 * std::max(1.0, magnitude)) {
            if (bad < 5) {
                ADD_FAILURE() << "component " << i << ": gpu " << gpu[i] << " vs cpu " << x;
            }
            ++bad;
        }
    }
    return bad;
}

TEST_F(BlendTest, MatchesCpuReference100kVertices35Sets) {
    const uint32_t vertices = 100'000;
    const uint32_t sets = 35;
    const BlendCase c = randomCase(vertices, sets, 11);
    BlendKernel blend(ctx(), vertices, sets);
    EXPECT_EQ(blend.chunkCount(), 1u);
    blend.setBase(c.base);
    blend.setDisplacements(c.displacements);
    for (uint32_t seed : {1u, 2u}) { // a second run checks the weights are replaced, not kept
        const std::vector<float> weights = randomWeights(sets, seed);
        const double ms = blend.run(weights);
        EXPECT_GT(ms, 0.0);
        EXPECT_EQ(countMismatches(c, weights, blend.result()), 0u) << "weights seed " << seed;
    }
}

// Chunking forced by a small binding limit, with a vertex count not a multiple of 4.
TEST_F(BlendTest, ChunkedLayoutMatchesCpuReference) {
    const uint32_t vertices = 10'001;
    const uint32_t sets = 7;
    const BlendCase c = randomCase(vertices, sets, 12);
    BlendKernel blend(ctx(), vertices, sets, blendOptions(64, 64 * 1024));
    EXPECT_GT(blend.chunkCount(), 3u);
    blend.setBase(c.base);
    blend.setDisplacements(c.displacements);
    const std::vector<float> weights = randomWeights(sets, 3);
    (void)blend.run(weights);
    EXPECT_EQ(countMismatches(c, weights, blend.result()), 0u);
}

// 1M vertices x 35 sets = 420 MB of displacements, over three times lavapipe's 128 MiB binding limit.
TEST_F(BlendTest, DisplacementsPastStorageBufferRange) {
    const uint32_t vertices = 1'000'000;
    const uint32_t sets = 35;
    ASSERT_GT(vk::DeviceSize{12} * vertices * sets, ctx().maxStorageBufferRange());
    const BlendCase c = randomCase(vertices, sets, 13);
    BlendKernel blend(ctx(), vertices, sets);
    EXPECT_GT(blend.chunkCount(), 1u);
    blend.setBase(c.base);
    blend.setDisplacements(c.displacements);
    const std::vector<float> weights = randomWeights(sets, 4);
    (void)blend.run(weights);
    EXPECT_EQ(countMismatches(c, weights, blend.result()), 0u);
}

TEST_F(BlendTest, RejectsWrongSizes) {
    EXPECT_THROW(BlendKernel(ctx(), 0, 3), InvalidInput);
    EXPECT_THROW(BlendKernel(ctx(), 10, 0), InvalidInput);
    BlendKernel blend(ctx(), 10, 3);
    EXPECT_THROW(blend.setBase(std::vector<float>(29)), InvalidInput);
    EXPECT_THROW(blend.setDisplacements(std::vector<float>(89)), InvalidInput);
    EXPECT_THROW((void)blend.run(std::vector<float>(2)), InvalidInput);
}

} // namespace
} // namespace facsmap::test
