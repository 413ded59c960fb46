// PositionNormalCompact's CPU side (facsmap/rig/compact_vertex.hpp): the octahedral normal and the unorm16 positions
// within the documented budget, and a position box that holds every frame the rig can make, so no frame clamps.

#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/rig/compact_vertex.hpp"
#include "facsmap/rig/frame_reference.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

namespace facsmap {
namespace {

constexpr double kDegrees = 180.0 / 3.14159265358979323846;

double angleDegrees(const float a[3], const float b[3]) {
    const double dot = double(a[0]) * b[0] + double(a[1]) * b[1] + double(a[2]) * b[2];
    return std::acos(std::min(1.0, dot)) * kDegrees;
}

TEST(CompactVertex, OctahedralNormalsWithinTheBudget) {
    std::mt19937 rng(5);
    std::normal_distribution<float> gauss;
    double worst = 0.0, sum = 0.0;
    constexpr int kCount = 200'000;
    for (int k = 0; k < kCount; ++k) {
        float n[3] = {gauss(rng), gauss(rng), gauss(rng)};
        const float l = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (float& c : n) c /= l;
        float back[3];
        unpackOctahedral(packOctahedral(n[0], n[1], n[2]), back[0], back[1], back[2]);
        EXPECT_NEAR(back[0] * back[0] + back[1] * back[1] + back[2] * back[2], 1.0f, 1e-5f);
        const double a = angleDegrees(n, back);
        worst = std::max(worst, a);
        sum += a;
    }
    EXPECT_LE(worst, 0.95);        // compact_vertex.hpp's budget
    EXPECT_LE(sum / kCount, 0.35); // mean 0.34
    EXPECT_GT(worst, 0.5);         // it is a 16-bit code: a test that could not see the quantisation means nothing
    // The axes come back exactly; a zero normal comes back as +z.
    for (const auto& axis : {std::array<float, 3>{1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}}) {
        float back[3];
        unpackOctahedral(packOctahedral(axis[0], axis[1], axis[2]), back[0], back[1], back[2]);
        EXPECT_NEAR(angleDegrees(axis.data(), back), 0.0, 1e-3);
    }
    float zero[3];
    unpackOctahedral(packOctahedral(0.0f, 0.0f, 0.0f), zero[0], zero[1], zero[2]);
    EXPECT_FLOAT_EQ(zero[2], 1.0f);
}

Rig fadedRig() {
    SampledRigOptions options;
    options.densePoints = 20'000;
    options.seed = 3;
    options.fadedFraction = 0.3;
    options.staticFraction = 0.2;
    return makeSyntheticSampledRig(40, options);
}

// Every frame inside the box, so the positions never clamp and round within half a step.
void expectInside(const DenseFrame& frame, const PositionBox& box, const char* what) {
    double worstLow = 1e30, worstHigh = -1e30, worstError[3] = {0.0, 0.0, 0.0};
    const float up[3] = {0.0f, 0.0f, 1.0f};
    for (std::size_t i = 0; i < frame.positions.size() / 3; ++i) {
        for (int a = 0; a < 3; ++a) {
            const double t = (double(frame.positions[3 * i + a]) - box.origin[a]) * box.scale(a);
            worstLow = std::min(worstLow, t);
            worstHigh = std::max(worstHigh, t);
        }
        std::uint32_t words[2];
        packCompactVertex(&frame.positions[3 * i], up, box, words);
        float p[3], n[3];
        unpackCompactVertex(words, box, p, n);
        for (int a = 0; a < 3; ++a) {
            worstError[a] = std::max(worstError[a], std::abs(double(p[a]) - frame.positions[3 * i + a]));
        }
    }
    EXPECT_GE(worstLow, 0.0) << what;
    EXPECT_LE(worstHigh, 65535.0) << what;
    for (int a = 0; a < 3; ++a) {
        // Half a step, and the float rounding of decoding (origin + q * step) on top.
        EXPECT_LE(worstError[a], 0.5 * box.step(a) * (1.0 + 1e-3) + 1e-6 * box.extent[a]) << what << " axis " << a;
    }
}

TEST(CompactVertex, TheBoxHoldsEveryFrameTheRigCanMake) {
    const PlaybackRig rig = buildPlaybackRig(fadedRig());
    const PositionBox box = positionBox(rig);
    for (int a = 0; a < 3; ++a) EXPECT_GT(box.extent[a], 0.0f);
    const std::size_t shapes = rig.shapeCount;
    expectInside(referenceFrame(rig, std::vector<float>(shapes, 0.0f)), box, "rest");
    expectInside(referenceFrame(rig, std::vector<float>(shapes, 1.0f)), box, "every shape at 1");
    expectInside(referenceFrame(rig, shapeWeightsFromAus(rig, std::vector<float>(rig.auCount(), 1.0f))), box,
                 "every AU at 1");
    for (std::size_t j = 0; j < shapes; ++j) {
        std::vector<float> one(shapes, 0.0f);
        one[j] = 1.0f;
        expectInside(referenceFrame(rig, one), box, "one shape at 1");
    }
    std::mt19937 rng(9);
    std::uniform_real_distribution<float> weight(0.0f, 1.0f);
    for (int k = 0; k < 8; ++k) {
        std::vector<float> random(shapes);
        for (float& w : random) w = weight(rng);
        expectInside(referenceFrame(rig, random), box, "random shape weights");
    }
}

// The device record holds the offset as snorm16 of the rig's largest |d| (gpu_interface.h); the host record, which
// the CPU reference reads, holds the very value the device decodes, within half a step of the binding's offset.
TEST(PlaybackRecord, OffsetsAreWholeStepsOfTheLargest) {
    const Rig rig = fadedRig();
    const PlaybackRig playback = buildPlaybackRig(rig);
    double largest = 0.0;
    for (const BoundPoint& b : rig.binding.points) largest = std::max(largest, double{std::abs(b.offset)});
    ASSERT_GT(largest, 0.0);
    EXPECT_FLOAT_EQ(playback.offsetScale, static_cast<float>(largest / kPlaybackOffsetMax));
    double worst = 0.0;
    for (std::uint32_t i = 0; i < playback.denseVertices; ++i) {
        float d;
        std::memcpy(&d, &playback.records[std::size_t{kPlaybackRecordWords} * i + FACSMAP_RECORD_OFFSET_WORD], 4);
        const std::int32_t q = quantiseOffset(d, playback.offsetScale);
        EXPECT_LE(std::abs(q), kPlaybackOffsetMax);
        EXPECT_EQ(d, static_cast<float>(q) * playback.offsetScale) << "vertex " << i; // what the shader computes
        worst = std::max(worst, std::abs(double{d} - rig.binding.points[i].offset));
    }
    EXPECT_LE(worst, 0.5 * playback.offsetScale * (1.0 + 1e-4));
    EXPECT_GT(worst, 0.0); // the offsets are quantised: the test can see it
}

} // namespace
} // namespace facsmap
