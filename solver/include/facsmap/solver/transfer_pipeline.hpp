#pragma once
/// @file
/// The whole transfer of one source onto one target (ARCHITECTURE.md data flow), shared by `facsmap transfer` and
/// `facsmap demo`: conform the template to the target (and to the source when the template is not the source),
/// read every source AU frame in template space, transfer them with one prefactored solve, bind the dense target
/// to the conformed template, and assemble the Rig.

#include "facsmap/solver/conform.hpp"
#include "facsmap/solver/deviation_transfer.hpp"
#include "facsmap/solver/landmarks.hpp"
#include "facsmap/solver/mesh.hpp"
#include "facsmap/solver/progress.hpp"
#include "facsmap/solver/rig.hpp"
#include "facsmap/solver/surface_binding.hpp"

#include <optional>
#include <string>
#include <vector>

namespace facsmap {

/// A captured source: neutral plus one full mesh per AU peak frame (same topology), and its landmarks.
struct SourceFace {
    Mesh neutral;
    std::vector<std::string> shapeNames;
    std::vector<Positions> shapes;
    Landmarks landmarks;
};

/// A template other than the source neutral (optional).
struct TemplateFace {
    Mesh mesh;
    Landmarks landmarks;
};

struct TransferPipelineOptions {
    /// Template vertices taking part (sorted unique original indices); empty = all.
    std::vector<std::uint32_t> templateRegion;
    /// Target vertices the template is fitted to (sorted unique); empty = all. The others (a body's eyes, teeth and
    /// joint helpers) are still in the rig, bound with weight 0: they stay still. Vertex landmarks are original
    /// target indices and must lie inside.
    std::vector<std::uint32_t> targetRegion;
    ConformOptions conform;
    DeviationTransferOptions transfer;
    BindingOptions binding;
    /// Relative motion tolerance of the anchor set (vertices still in every source shape), see stillVertices().
    double anchorTolerance = 1.0e-3;
};

/// Seconds per stage, for report.json and the benchmark.
struct TransferTimings {
    double conformSource = 0.0;
    double conformTarget = 0.0;
    double factor = 0.0;
    double transfer = 0.0;
    double bind = 0.0;
};

struct TransferPipelineResult {
    Rig rig;
    ConformResult targetConform;          ///< the template conformed to the target (full template order)
    std::optional<ConformResult> sourceConform; ///< when the template is not the source
    std::vector<std::uint32_t> regionVertices;  ///< template vertex index of each rig template vertex
    std::size_t anchorCount = 0;
    double solveResidual = 0.0;
    TransferTimings seconds;
};

/// Runs the pipeline. `templateFace` null: the template is the source neutral (cut to options.templateRegion).
/// @throws InvalidInput for inconsistent sources (shape sizes), missing landmarks and every error of
///         conformTemplate, DeviationTransfer and bindToSurface; SolverError when a solve fails.
TransferPipelineResult runTransferPipeline(const SourceFace& source, const TemplateFace* templateFace,
                                           const Mesh& target, const Landmarks& targetLandmarks,
                                           const TransferPipelineOptions& options = {}, Progress* progress = nullptr);

/// Every source shape read on a template conformed onto the source (`templateOnSource`: its positions, n x 3),
/// through a binding of the template to the source surface in which every template vertex follows (no falloff).
/// The pipeline reads the source this way when the template is not the source.
/// @throws InvalidInput as bindToSurface.
std::vector<Positions> sourceShapesOnTemplate(const SourceFace& source, const Positions& templateOnSource);

/// Every source shape on the target's own vertices (same count and order as rig.target): the rig played at weight 1
/// for one shape. Positions only.
Positions shapeOnTarget(const Rig& rig, std::size_t shape);

} // namespace facsmap
