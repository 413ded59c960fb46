#include "facsmap/pipeline/transfer_pipeline.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/rig/facs_table.hpp"
#include "facsmap/core/mesh_topology.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/core/vertex_region.hpp"
#include "facsmap/transfer/transfer_cache.hpp"

#include <Eigen/LU>

#include <numeric>

namespace facsmap {
namespace {

Positions selectRows(const Positions& all, std::span<const std::uint32_t> rows) {
    Positions out(static_cast<Eigen::Index>(rows.size()), 3);
    for (std::size_t i = 0; i < rows.size(); ++i) {
        out.row(static_cast<Eigen::Index>(i)) = all.row(rows[i]);
    }
    return out;
}

void checkSource(const SourceFace& source) {
    source.neutral.validate("source neutral");
    if (source.shapes.size() != source.shapeNames.size()) {
        throw InvalidInput("source: " + std::to_string(source.shapes.size()) + " shapes but " +
                           std::to_string(source.shapeNames.size()) + " names");
    }
    if (source.shapes.empty()) {
        throw InvalidInput("source: no AU shapes to transfer");
    }
    for (std::size_t k = 0; k < source.shapes.size(); ++k) {
        if (source.shapes[k].rows() != source.neutral.positions.rows()) {
            throw InvalidInput("source shape '" + source.shapeNames[k] + "' has " +
                               std::to_string(source.shapes[k].rows()) + " vertices, the neutral " +
                               std::to_string(source.neutral.vertexCount()) + ": AU frames must share its topology");
        }
        if (!source.shapes[k].allFinite()) {
            throw InvalidInput("source shape '" + source.shapeNames[k] + "' has a non-finite coordinate");
        }
    }
}

std::vector<std::uint32_t> allVertices(std::size_t n) {
    std::vector<std::uint32_t> all(n);
    std::iota(all.begin(), all.end(), 0u);
    return all;
}

// Every source AU frame read on the template: the template's own rows when the template is the source, otherwise
// through a binding of the template (conformed onto the source) to the source surface.
std::vector<Positions> sourceFramesInTemplateSpace(const SourceFace& source, const SubMesh* templateOnSource,
                                                   const Positions& templateOnSourcePositions,
                                                   std::span<const std::uint32_t> region, Positions& neutralOut) {
    if (templateOnSource == nullptr) {
        std::vector<Positions> frames;
        frames.reserve(source.shapes.size());
        neutralOut = selectRows(source.neutral.positions, region);
        for (const Positions& shape : source.shapes) {
            frames.push_back(selectRows(shape, region));
        }
        return frames;
    }
    neutralOut = templateOnSourcePositions;
    return sourceShapesOnTemplate(source, templateOnSourcePositions);
}

// The source the template is conformed and bound to: the source itself, or its cut to the source region (explicit,
// or the landmark components). `storage` holds a cut; `used` gets the source vertices taking part.
const SourceFace& sourceForTemplate(const SourceFace& source, const TransferPipelineOptions& options,
                                    SourceFace& storage, std::vector<std::uint32_t>& used) {
    std::vector<std::uint32_t> region = options.sourceRegion;
    // A source without faces has no pieces; binding to it fails later with its own message.
    if (region.empty() && options.sourceLandmarkComponents && !source.neutral.faces.empty()) {
        region = sourceLandmarkRegion(source);
    }
    if (region.empty() || region.size() == source.neutral.vertexCount()) {
        used = allVertices(source.neutral.vertexCount());
        return source; // in one piece (or every piece holds a landmark): nothing to cut
    }
    storage = cutSourceFace(source, region);
    used = std::move(region);
    return storage;
}

// The template vertices taking part (original indices): the template region, which is the source region when the
// template is the source; all when neither is given.
std::vector<std::uint32_t> templateRegionOf(const TemplateFace* templateFace, const Mesh& templateMesh,
                                            const TransferPipelineOptions& options) {
    std::vector<std::uint32_t> templateRegion = options.templateRegion;
    if (templateFace == nullptr && !options.sourceRegion.empty()) {
        // The template is the source: its region is the source region.
        if (templateRegion.empty()) {
            templateRegion = options.sourceRegion;
        } else if (templateRegion != options.sourceRegion) {
            throw InvalidInput("the template is the source, but the source region and the template region differ");
        }
    }
    return templateRegion.empty() ? allVertices(templateMesh.vertexCount()) : templateRegion;
}

// The template on the target (or on its region), named after the target's file in messages. conformTemplate reports
// its own stages (rigid, nonrigid alpha=...).
ConformResult conformToTarget(const Mesh& templateMesh, const Landmarks& templateLandmarks, const Mesh& target,
                              const Landmarks& targetLandmarks, const ConformOptions& conformOptions,
                              const TransferPipelineOptions& options, Progress* progress) {
    return namingInvalidInput(options.targetName, [&] {
        if (options.targetRegion.empty()) {
            return conformTemplate(templateMesh, templateLandmarks, target, targetLandmarks, conformOptions, progress);
        }
        const SubMesh fitted = cutToVertices(target, options.targetRegion);
        return conformTemplate(templateMesh, templateLandmarks, fitted.mesh,
                               landmarksInCut(targetLandmarks, fitted.fromOriginal, "target"), conformOptions,
                               progress);
    });
}

// The linear part of source -> target: the target's rigid transform after the inverse of the source's (when the
// template was conformed to the source).
Eigen::Matrix3d sourceToTargetLinear(const TransferPipelineResult& result) {
    const Similarity& toTarget = result.targetConform.rigid;
    Eigen::Matrix3d linear = toTarget.scale * toTarget.rotation;
    if (result.sourceConform) {
        const Similarity& toSource = result.sourceConform->rigid;
        linear = linear * (toSource.scale * toSource.rotation).inverse();
    }
    return linear;
}

// Deviation transfer: one factorisation, every AU in one multi-column back-substitution; the displacements go to
// the rig. With a cache the factorisation and the source's prepared transforms of an earlier target are reused
// where they are the same.
void transferShapes(const Mesh& conformed, const Positions& sourceTemplateNeutral,
                    const std::vector<Positions>& sourceFrames, const TransferPipelineOptions& options,
                    TransferPipelineResult& result, Progress* progress, TransferCache* cache) {
    DeviationTransferOptions transferOptions = options.transfer;
    transferOptions.sourceToTarget = sourceToTargetLinear(result);
    const std::vector<std::uint32_t> anchors =
        stillVertices(sourceTemplateNeutral, sourceFrames, options.anchorTolerance);
    result.anchorCount = anchors.size();
    const std::vector<Triangle> triangles = conformed.triangles();
    Stopwatch stage;
    reportStage(progress, "factor transfer system");
    const DeviationTransfer transfer(conformed.positions, triangles, anchors, transferOptions,
                                     cache != nullptr ? &cache->factors() : nullptr);
    reportDone(progress);
    result.seconds.factor = stage.seconds();
    stage.restart();
    reportStage(progress, "transfer " + std::to_string(sourceFrames.size()) + " shapes");
    TransferResult transferred;
    if (cache != nullptr) {
        const TransferCache::PreparedSource prepared =
            cache->source(sourceTemplateNeutral, triangles, sourceFrames, transferOptions);
        transferred = transfer.transfer(*prepared.source, *prepared.transforms, sourceFrames);
    } else {
        transferred = transfer.transfer(sourceTemplateNeutral, sourceFrames);
    }
    reportDone(progress);
    result.seconds.transfer = stage.seconds();
    result.solveResidual = transferred.solveResidual;
    result.solvePivotRatio = transferred.pivotRatio;
    result.rig.shapeDisplacements = std::move(transferred.displacements);
}

// Movement mapping: the dense target bound to the conformed template; outside the target region nothing moves.
Binding bindTarget(const Mesh& conformed, const Mesh& target, const TransferPipelineOptions& options) {
    Binding binding = bindToSurface(conformed, target, options.binding);
    if (!options.targetRegion.empty()) {
        std::vector<char> inside(target.vertexCount(), 0);
        for (std::uint32_t v : options.targetRegion) {
            inside[v] = 1;
        }
        for (std::size_t v = 0; v < inside.size(); ++v) {
            if (inside[v] == 0) {
                binding.points[v].weight = 0.0f; // not fitted: stays still
            }
        }
    }
    return binding;
}

} // namespace

SourceFace cutSourceFace(const SourceFace& source, std::span<const std::uint32_t> region,
                         const std::filesystem::path& landmarksFile) {
    const SubMesh cut = cutToVertices(source.neutral, region);
    if (cut.mesh.faces.empty()) {
        throw InvalidInput("source region has no face: it must cover a surface, not only points");
    }
    SourceFace out;
    out.neutral = cut.mesh;
    out.landmarks = landmarksInCut(source.landmarks, cut.fromOriginal, landmarksFile, "source");
    out.shapeNames = source.shapeNames;
    out.shapes.reserve(source.shapes.size());
    for (const Positions& shape : source.shapes) {
        if (shape.rows() != source.neutral.positions.rows()) {
            throw InvalidInput("source shape has " + std::to_string(shape.rows()) + " vertices, the neutral " +
                               std::to_string(source.neutral.vertexCount()));
        }
        out.shapes.push_back(selectRows(shape, cut.toOriginal));
    }
    return out;
}

std::vector<std::uint32_t> sourceLandmarkRegion(const SourceFace& source) {
    const Mesh& mesh = source.neutral;
    const Components components = connectedComponents(mesh.faces, mesh.vertexCount());
    std::vector<char> keep(components.count, 0);
    for (const auto& [name, landmark] : source.landmarks.byName) {
        std::uint32_t vertex = 0;
        if (landmark.vertex) {
            vertex = *landmark.vertex;
        } else if (landmark.position) {
            Eigen::Index nearest = 0;
            (mesh.positions.rowwise() - landmark.position->transpose()).rowwise().squaredNorm().minCoeff(&nearest);
            vertex = static_cast<std::uint32_t>(nearest);
        } else {
            continue;
        }
        if (vertex >= mesh.vertexCount()) {
            throw InvalidInput("source landmark '" + name + "' (vertex " + std::to_string(vertex) +
                               ") is out of range (the neutral has " + std::to_string(mesh.vertexCount()) +
                               " vertices)");
        }
        keep[components.label[vertex]] = 1;
    }
    std::vector<std::uint32_t> region;
    for (std::uint32_t v = 0; v < mesh.vertexCount(); ++v) {
        if (keep[components.label[v]] != 0) {
            region.push_back(v);
        }
    }
    return region;
}

std::vector<Positions> sourceShapesOnTemplate(const SourceFace& source, const Positions& templateOnSource) {
    BindingOptions followEverywhere;
    // The template lies on the source after conforming: every vertex must follow it, none fades.
    followEverywhere.fadeStart = 1.0e9;
    followEverywhere.fadeEnd = 2.0e9;
    followEverywhere.boundaryFadeEnd = 2.0e9;
    const Binding binding = bindToSurface(source.neutral, templateOnSource, followEverywhere);
    const Positions restNormals = vertexNormals(source.neutral.positions, binding.templateTriangles);
    std::vector<Positions> frames;
    frames.reserve(source.shapes.size());
    Positions normals;
    for (const Positions& shape : source.shapes) {
        Positions moved;
        applyBinding(binding, templateOnSource, Positions(), source.neutral.positions, restNormals, shape,
                     vertexNormals(shape, binding.templateTriangles), moved, normals);
        frames.push_back(std::move(moved));
    }
    return frames;
}

TransferPipelineResult runTransferPipeline(const SourceFace& source, const TemplateFace* templateFace,
                                           const Mesh& target, const Landmarks& targetLandmarks,
                                           const TransferPipelineOptions& options, Progress* progress,
                                           TransferCache* cache) {
    checkSource(source);
    target.validate("target");
    const Mesh& templateMesh = templateFace != nullptr ? templateFace->mesh : source.neutral;
    const Landmarks& templateLandmarks = templateFace != nullptr ? templateFace->landmarks : source.landmarks;
    const std::vector<std::uint32_t> region = templateRegionOf(templateFace, templateMesh, options);
    const SubMesh cut = cutToVertices(templateMesh, region);
    if (cut.mesh.faces.empty()) {
        throw InvalidInput("template region has no face: it must cover a surface, not only points");
    }

    TransferPipelineResult result;
    ConformOptions conformOptions = options.conform;
    conformOptions.region = region;

    // 1. The template on the source (only when it is not the source itself).
    Positions templateOnSource;
    SourceFace sourceCut;
    const SourceFace& bound =
        templateFace != nullptr ? sourceForTemplate(source, options, sourceCut, result.sourceRegionVertices) : source;
    if (templateFace != nullptr) {
        const Stopwatch stage;
        reportStage(progress, "conform template to source");
        // conformTemplate's own messages say what is wrong ("target landmarks: ...") but not which of the files.
        result.sourceConform = namingInvalidInput(options.sourceName, [&] {
            return conformTemplate(templateMesh, templateLandmarks, bound.neutral, bound.landmarks, conformOptions,
                                   nullptr);
        });
        templateOnSource = selectRows(result.sourceConform->positions, region);
        reportDone(progress);
        result.seconds.conformSource = stage.seconds();
    }
    Positions sourceTemplateNeutral;
    const std::vector<Positions> sourceFrames = sourceFramesInTemplateSpace(
        bound, templateFace != nullptr ? &cut : nullptr, templateOnSource, region, sourceTemplateNeutral);

    // 2. The template on the target.
    const Stopwatch targetStage;
    result.targetConform =
        conformToTarget(templateMesh, templateLandmarks, target, targetLandmarks, conformOptions, options, progress);
    result.seconds.conformTarget = targetStage.seconds();
    Mesh conformed = cut.mesh;
    conformed.positions = selectRows(result.targetConform.positions, region);
    conformed.normals.resize(0, 3);

    // 3. Deviation transfer.
    transferShapes(conformed, sourceTemplateNeutral, sourceFrames, options, result, progress, cache);

    // 4. Movement mapping.
    const Stopwatch bindStage;
    reportStage(progress, "bind " + std::to_string(target.vertexCount()) + " target vertices");
    result.rig.binding = bindTarget(conformed, target, options);
    reportDone(progress);
    result.seconds.bind = bindStage.seconds();

    result.rig.units = targetLandmarks.units;
    result.rig.target = target;
    result.rig.templateNeutral = conformed.positions;
    result.rig.shapeNames = source.shapeNames;
    result.rig.actionUnits = ictFacsTable(source.shapeNames);
    result.regionVertices = region;
    return result;
}

Positions shapeOnTarget(const Rig& rig, std::size_t shape) {
    if (shape >= rig.shapeDisplacements.size()) {
        throw InvalidInput("rig has no shape " + std::to_string(shape));
    }
    const auto& triangles = rig.binding.templateTriangles;
    const Positions restNormals = vertexNormals(rig.templateNeutral, triangles);
    const Positions deformed = rig.templateNeutral + rig.shapeDisplacements[shape];
    Positions positions;
    Positions normals;
    applyBinding(rig.binding, rig.target.positions, Positions(), rig.templateNeutral, restNormals, deformed,
                 vertexNormals(deformed, triangles), positions, normals);
    return positions;
}

} // namespace facsmap
