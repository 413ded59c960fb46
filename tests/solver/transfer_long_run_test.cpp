// A long run of the library (issue 21): 100 whole transfers (conform, factor, 35 shapes, bind) in one process, as a
// host application that embeds facsmap runs them: OpenBLAS on one thread as facsmap/core/process_settings.hpp asks
// of hosts, but without the CLI's malloc tuning. The resident set must not climb (under 64 KiB a transfer between
// the 10th and the 100th; it settles near 22.6 MiB after ~200 transfers); the minor page faults per transfer are
// printed for the note.

#include "process_memory.hpp"

#include "facsmap/core/process_settings.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"
#include "facsmap/pipeline/transfer_pipeline.hpp"
#include "facsmap/transfer/transfer_cache.hpp"

#include <gtest/gtest.h>

#include <cstdio>

namespace facsmap {
namespace {

using test::minorFaults;
using test::residentBytes;

TEST(TransferLongRun, HundredTransfersInOneProcessKeepMemoryFlat) {
    (void)singleThreadedBlas(); // what a host does once at start (without it: ~3x slower here, docs/tuning.md)
    SyntheticFaceOptions faceOptions;
    faceOptions.resolution = 32;
    const SyntheticFace face = makeSyntheticFace(faceOptions);
    SourceFace source;
    source.neutral = face.neutral;
    source.shapeNames = face.shapeNames;
    source.shapes = face.shapes;
    source.landmarks = face.landmarks;
    TransferPipelineOptions options;
    options.conform.threads = 2;
    options.transfer.threads = 2;
    TransferCache cache;
    constexpr int kTransfers = 100;
    constexpr int kWarmUp = 10;
    double before = 0.0;
    long faultsBefore = 0;
    for (int k = 0; k < kTransfers; ++k) {
        if (k == kWarmUp) {
            before = residentBytes();
            faultsBefore = minorFaults();
        }
        // Another person every time, so that every transfer conforms and factors anew.
        SyntheticFaceOptions targetOptions = faceOptions;
        targetOptions.identity = syntheticIdentityFromSeed(static_cast<std::uint64_t>(k + 1));
        const SyntheticFace target = makeSyntheticFace(targetOptions);
        const TransferPipelineResult result =
            runTransferPipeline(source, nullptr, target.neutral, target.landmarks, options, nullptr, &cache);
        ASSERT_EQ(result.rig.shapeNames.size(), face.shapes.size());
    }
    const double after = residentBytes();
    const double slope = (after - before) / (kTransfers - kWarmUp);
    const double faults = static_cast<double>(minorFaults() - faultsBefore) / (kTransfers - kWarmUp);
    std::printf("transfers: %d, resident %.1f MiB after %d, %.1f MiB at the end: %.0f bytes a transfer; %.0f minor "
                "page faults a transfer\n",
                kTransfers, before / 1048576.0, kWarmUp, after / 1048576.0, slope, faults);
    EXPECT_LT(slope, 64.0 * 1024.0);
}

} // namespace
} // namespace facsmap
