#pragma once
// `facsmap transfer` as functions, so `facsmap batch` runs the same code on many targets in one process, reading the
// source once.

#include "facsmap/pipeline/transfer_pipeline.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

namespace facsmap::cli {

struct TransferArgs {
    std::string sourceNeutral;
    std::vector<std::string> sourceShapes;
    std::string sourceLandmarks; ///< empty: found on the source neutral by the template (auto_landmarks.hpp)
    std::string templateMesh;
    std::string templateLandmarks;
    std::string templateRegion;
    std::string sourceRegion;
    std::string target;
    std::string targetRegion;
    std::string targetLandmarks;
    std::string out;
    /// Data directory of the default template that finds the source's landmarks when neither --source-landmarks
    /// nor --template is given (empty: $FACSMAP_DATA or ../shared/data).
    std::string data;
    unsigned threads = 0;
    /// Timings in report.json (the per-stage seconds and the conform reports' *_s). The batch leaves them out so that
    /// its outputs are byte-identical from run to run (its shard summaries carry the seconds).
    bool reportSeconds = true;
};

/// The source side of a transfer, read once: the source face and, when given, the template.
struct TransferSource {
    SourceFace face;
    std::unique_ptr<TemplateFace> templ;
    /// How the source's landmarks were found when no --source-landmarks was given (auto_landmarks.hpp); null when
    /// they were read from the file.
    nlohmann::json automaticLandmarks;
    double readSeconds = 0.0;
};

/// Reads the source and the template of `args`; without --source-landmarks finds them on the source neutral with
/// the template (--template, or ICT-FaceKit's face of --data when there is none). @throws IoError naming the file;
/// InvalidInput naming the source neutral when its landmarks cannot be found.
TransferSource readTransferSource(const TransferArgs& args);

/// Reads the target of `args`, runs the transfer and writes args.out (staged; report.json last). A `cache` kept
/// over many calls with one source shares the factorisation and the source's transforms between the targets.
void transferOnto(const TransferArgs& args, const TransferSource& source, TransferCache* cache = nullptr);

} // namespace facsmap::cli
