#pragma once
/// @file
/// The whole transfer of one source onto one target (docs/ARCHITECTURE.md data flow), shared by `facsmap transfer` and
/// `facsmap demo`: conform the template to the target (and to the source when the template is not the source),
/// read every source AU frame in template space, transfer them with one prefactored solve, bind the dense target
/// to the conformed template, and assemble the Rig (docs/METHOD.md sections 1-3).

#include "facsmap/registration/conform.hpp"
#include "facsmap/transfer/deviation_transfer.hpp"
#include "facsmap/transfer/transfer_cache.hpp"
#include "facsmap/core/landmarks.hpp"
#include "facsmap/core/mesh.hpp"
#include "facsmap/core/progress.hpp"
#include "facsmap/rig/rig.hpp"
#include "facsmap/binding/surface_binding.hpp"

#include <filesystem>
#include <optional>
#include <span>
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
    /// Source vertices the template is conformed and bound to when the template is not the source (sorted unique
    /// original indices of the source neutral): the neutral and every shape are cut to it, shapes keep their vertex
    /// numbering (row v of a shape is vertex v of the neutral). Empty: see sourceLandmarkComponents. Source vertex
    /// landmarks must lie inside. When the template is the source, the source region is the template region: it is
    /// used as templateRegion when that is empty and must equal it otherwise.
    std::vector<std::uint32_t> sourceRegion;
    /// With no sourceRegion and a template that is not the source: use only the connected components of the source
    /// neutral that hold a source landmark (a position landmark: its nearest vertex). A capture rig like ICT-FaceKit
    /// carries separate strips (eyelashes, eye occlusion), eyeballs and teeth beside the skin; the template's lid rims
    /// would bind to the strips, which do not blink. A source in one piece is unchanged.
    bool sourceLandmarkComponents = true;
    ConformOptions conform;
    DeviationTransferOptions transfer;
    BindingOptions binding;
    /// Relative motion tolerance of the anchor set (vertices still in every source shape), see stillVertices().
    double anchorTolerance = 1.0e-3;
    /// How errors of conforming the template to the target / the source name them ("head.obj with head.json"):
    /// an InvalidInput of that fit reads "<name>: <what is wrong>".
    std::string targetName = "target";
    std::string sourceName = "source";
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
    ConformResult targetConform;                ///< the template conformed to the target (full template order)
    std::optional<ConformResult> sourceConform; ///< when the template is not the source
    std::vector<std::uint32_t> regionVertices;  ///< template vertex index of each rig template vertex
    /// Source vertices the template was conformed and bound to (sorted; empty when the template is the source).
    std::vector<std::uint32_t> sourceRegionVertices;
    std::size_t anchorCount = 0;
    double solveResidual = 0.0;
    double solvePivotRatio = 0.0; ///< PrefactoredSolver::pivotRatio of the transfer's factorisation
    TransferTimings seconds;
};

/// Runs the pipeline. `templateFace` null: the template is the source neutral (cut to options.templateRegion).
/// Otherwise the template is conformed to the source neutral cut to options.sourceRegion (or to its landmark
/// components, see TransferPipelineOptions) and every source shape is read through a binding onto that cut.
/// @throws InvalidInput for inconsistent sources (shape sizes), missing landmarks, a source region out of range or
///         without faces, source landmarks outside it, and every error of
///         conformTemplate, DeviationTransfer and bindToSurface; SolverError when a solve fails.
/// `cache`: kept by a caller that transfers one source onto many targets (a batch); the targets then share the
/// transfer's factorisation and the source's prepared transforms wherever they are equal. The results are the same
/// bits with or without it.
TransferPipelineResult runTransferPipeline(const SourceFace& source, const TemplateFace* templateFace,
                                           const Mesh& target, const Landmarks& targetLandmarks,
                                           const TransferPipelineOptions& options = {}, Progress* progress = nullptr,
                                           TransferCache* cache = nullptr);

/// Every source shape read on a template conformed onto the source (`templateOnSource`: its positions, n x 3),
/// through a binding of the template to the source surface in which every template vertex follows (no falloff).
/// The pipeline reads the source this way when the template is not the source.
/// @throws InvalidInput as bindToSurface.
std::vector<Positions> sourceShapesOnTemplate(const SourceFace& source, const Positions& templateOnSource);

/// The source cut to `region` (sorted unique original indices of the neutral): the neutral as cutToVertices cuts it,
/// every shape's rows of the region, vertex landmarks renumbered into the cut (position landmarks kept).
/// @throws InvalidInput naming `landmarksFile` when a vertex landmark lies outside the region ("outside the source
///         region"); InvalidInput when the region is not sorted and unique within the neutral, or holds no face.
SourceFace cutSourceFace(const SourceFace& source, std::span<const std::uint32_t> region,
                         const std::filesystem::path& landmarksFile = "source landmarks");

/// The vertices of the connected components of the source neutral that hold a source landmark (sorted); every vertex
/// when that is all of them. A position landmark counts for the component of its nearest vertex.
std::vector<std::uint32_t> sourceLandmarkRegion(const SourceFace& source);

/// Every source shape on the target's own vertices (same count and order as rig.target): the rig played at weight 1
/// for one shape. Positions only.
Positions shapeOnTarget(const Rig& rig, std::size_t shape);

} // namespace facsmap
