#pragma once
// `facsmap transfer` as functions, so `facsmap batch` runs the same code on many targets in one process, reading the
// source once.

#include "facsmap/pipeline/transfer_pipeline.hpp"

#include <memory>
#include <string>
#include <vector>

namespace facsmap::cli {

struct TransferArgs {
    std::string sourceNeutral;
    std::vector<std::string> sourceShapes;
    std::string sourceLandmarks;
    std::string templateMesh;
    std::string templateLandmarks;
    std::string templateRegion;
    std::string sourceRegion;
    std::string target;
    std::string targetRegion;
    std::string targetLandmarks;
    std::string out;
    unsigned threads = 0;
    /// Timings in report.json (the per-stage seconds and the conform reports' *_s). The batch leaves them out so that
    /// its outputs are byte-identical from run to run (its shard summaries carry the seconds).
    bool reportSeconds = true;
};

/// The source side of a transfer, read once: the source face and, when given, the template.
struct TransferSource {
    SourceFace face;
    std::unique_ptr<TemplateFace> templ;
    double readSeconds = 0.0;
};

/// Reads the source and the template of `args`. @throws IoError naming the file.
TransferSource readTransferSource(const TransferArgs& args);

/// Reads the target of `args`, runs the transfer and writes args.out (staged; report.json last). A `cache` kept
/// over many calls with one source shares the factorisation and the source's transforms between the targets.
void transferOnto(const TransferArgs& args, const TransferSource& source, TransferCache* cache = nullptr);

} // namespace facsmap::cli
