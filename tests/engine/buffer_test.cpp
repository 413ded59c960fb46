#include "vulkan_fixture.hpp"

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/frame_ring.hpp"
#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

namespace facsmap::test {
namespace {

using BufferTest = VulkanTest;

TEST_F(BufferTest, RoundTripsFloats) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<float> dist(-1e3f, 1e3f);
    std::vector<float> values(1001);
    for (float& v : values) {
        v = dist(rng);
    }
    Buffer<float> buffer(ctx(), values.size());
    EXPECT_EQ(buffer.count(), values.size());
    EXPECT_EQ(buffer.raw().size(), values.size() * sizeof(float));
    buffer.upload(values);
    EXPECT_EQ(buffer.download(), values); // bit-exact: nothing converts on the way
}

TEST_F(BufferTest, PartialUploadAndDownload) {
    Buffer<uint32_t> buffer(ctx(), 100);
    buffer.raw().fill(0xdeadbeefu);
    const std::vector<uint32_t> part = {1, 2, 3, 4, 5};
    buffer.upload(part, 40);
    const std::vector<uint32_t> all = buffer.download();
    for (std::size_t i = 0; i < all.size(); ++i) {
        const uint32_t expected = i >= 40 && i < 45 ? static_cast<uint32_t>(i - 39) : 0xdeadbeefu;
        ASSERT_EQ(all[i], expected) << "element " << i;
    }
    EXPECT_EQ(buffer.download(41, 3), (std::vector<uint32_t>{2, 3, 4}));
}

TEST_F(BufferTest, RejectsRangesOutsideTheBuffer) {
    Buffer<float> buffer(ctx(), 10);
    const std::vector<float> values(4, 1.0f);
    EXPECT_THROW(buffer.upload(values, 7), InvalidInput);
    EXPECT_THROW((void)buffer.download(8, 3), InvalidInput);
    EXPECT_THROW((void)buffer.range(0, 11), InvalidInput);
    EXPECT_THROW(DeviceBuffer(ctx(), 0), InvalidInput);
}

// Larger than lavapipe's 128 MiB maxStorageBufferRange and than one staging chunk: moves in pieces.
TEST_F(BufferTest, RoundTripsBufferLargerThanStorageBufferRange) {
    const std::size_t count = (ctx().maxStorageBufferRange() + (std::size_t{24} << 20)) / sizeof(uint32_t);
    std::vector<uint32_t> values(count);
    for (std::size_t i = 0; i < count; ++i) {
        values[i] = static_cast<uint32_t>(i * 2654435761u) ^ static_cast<uint32_t>(i >> 20);
    }
    Buffer<uint32_t> buffer(ctx(), count);
    ASSERT_GT(buffer.raw().size(), ctx().maxStorageBufferRange());
    buffer.upload(values);
    const std::vector<uint32_t> back = buffer.download();
    ASSERT_EQ(back.size(), values.size());
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < count; ++i) {
        mismatches += back[i] != values[i] ? 1 : 0;
    }
    EXPECT_EQ(mismatches, 0u);
}

TEST_F(BufferTest, StagingUploaderGathersManyWritesAcrossChunks) {
    DeviceBuffer a(ctx(), 4096);
    DeviceBuffer b(ctx(), 4096);
    a.fill(0);
    b.fill(0);
    // A 1 KiB staging buffer: the 64 writes of 100 bytes need several flushes and split writes.
    StagingUploader uploader(ctx(), 1024);
    std::vector<std::byte> expectedA(4096, std::byte{0});
    std::vector<std::byte> expectedB(4096, std::byte{0});
    for (int i = 0; i < 64; ++i) {
        std::vector<std::byte> bytes(100);
        for (std::size_t j = 0; j < bytes.size(); ++j) {
            bytes[j] = static_cast<std::byte>((i * 31 + static_cast<int>(j)) & 0xff);
        }
        DeviceBuffer& target = i % 2 == 0 ? a : b;
        std::vector<std::byte>& expected = i % 2 == 0 ? expectedA : expectedB;
        const std::size_t offset = static_cast<std::size_t>(i / 2) * 120;
        uploader.write(target, offset, bytes);
        std::copy(bytes.begin(), bytes.end(), expected.begin() + static_cast<std::ptrdiff_t>(offset));
    }
    uploader.flush();
    std::vector<std::byte> backA(4096);
    std::vector<std::byte> backB(4096);
    a.read(0, backA);
    b.read(0, backB);
    EXPECT_EQ(backA, expectedA);
    EXPECT_EQ(backB, expectedB);
    EXPECT_THROW(uploader.write(a, 4000, std::vector<std::byte>(97)), InvalidInput);
}

TEST_F(BufferTest, HostStagingBufferIsMappedAndRoundTrips) {
    Buffer<int> buffer(ctx(), 64, MemoryPlacement::HostStaging);
    EXPECT_NE(buffer.raw().mapped(), nullptr);
    std::vector<int> values(64);
    std::iota(values.begin(), values.end(), 5);
    buffer.upload(values);
    EXPECT_EQ(buffer.download(), values);
}

TEST_F(BufferTest, CommandRunnerRunsRecordedCopies) {
    Buffer<uint32_t> source(ctx(), 256);
    Buffer<uint32_t> destination(ctx(), 256);
    std::vector<uint32_t> values(256);
    std::iota(values.begin(), values.end(), 1000u);
    source.upload(values);
    CommandRunner runner(ctx());
    for (int round = 0; round < 3; ++round) { // reusable: begin() records anew each time
        runner.run([&](vk::CommandBuffer cmd) {
            cmd.fillBuffer(destination.handle(), 0, VK_WHOLE_SIZE, 0u);
            memoryBarrier(cmd, vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite,
                          vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite);
            cmd.copyBuffer(source.handle(), destination.handle(), vk::BufferCopy(0, 0, 128 * sizeof(uint32_t)));
        });
    }
    const std::vector<uint32_t> back = destination.download();
    for (std::size_t i = 0; i < back.size(); ++i) {
        ASSERT_EQ(back[i], i < 128 ? values[i] : 0u) << i;
    }
}

TEST_F(BufferTest, FrameRingHandsOutSlotsInTurnAndWaitsForTheirLastFrame) {
    EXPECT_THROW(FrameRing(ctx(), 0, "a test"), InvalidInput);
    FrameRing ring(ctx(), 3, "a test");
    ASSERT_EQ(ring.size(), 3u);
    std::array<Buffer<uint32_t>, 3> outputs = {Buffer<uint32_t>(ctx(), 64), Buffer<uint32_t>(ctx(), 64),
                                               Buffer<uint32_t>(ctx(), 64)};
    for (uint32_t frame = 0; frame < 8; ++frame) {
        EXPECT_EQ(ring.next(), frame % 3);
        const uint32_t slot = ring.acquire(); // frames 3.. reuse a slot: its earlier frame has finished
        ASSERT_EQ(slot, frame % 3);
        const vk::CommandBuffer cmd = ring.begin(slot, vk::CommandBufferUsageFlagBits::eOneTimeSubmit);
        cmd.fillBuffer(outputs[slot].handle(), 0, VK_WHOLE_SIZE, frame);
        transferToHostBarrier(cmd);
        cmd.end();
        ring.submit(slot);
    }
    ring.waitIdle();
    const uint32_t last[3] = {6, 7, 5}; // the last frame each slot ran
    for (uint32_t s = 0; s < 3; ++s) {
        for (const uint32_t v : outputs[s].download()) {
            ASSERT_EQ(v, last[s]) << s;
        }
    }
}

} // namespace
} // namespace facsmap::test
