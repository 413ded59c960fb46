#include "facsmap/registration/conform.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/geometry/surface_query.hpp"
#include "facsmap/core/vertex_region.hpp"
#include "facsmap/geometry/detail/kd_tree.hpp"
#include "facsmap/core/detail/parallel_for.hpp"
#include "facsmap/geometry/detail/spatial_order.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>

namespace facsmap {

namespace {

double rmsRadius(const Positions& p) {
    const Eigen::RowVector3d c = p.colwise().mean();
    return std::sqrt((p.rowwise() - c).rowwise().squaredNorm().mean());
}

void checkInputs(const Mesh& templateMesh, const Mesh& target) {
    templateMesh.validate("template");
    target.validate("target");
    if (templateMesh.isPointCloud()) {
        throw InvalidInput("template: it has no faces (the template must be a mesh)");
    }
    if (target.vertexCount() < 3) {
        throw InvalidInput("target: it has fewer than 3 points");
    }
    if (!(boundsOf(target.positions).diagonal() > 0.0)) {
        throw InvalidInput("target: all its " + std::to_string(target.vertexCount()) + " points coincide");
    }
}

// The part of the template that is fitted: its vertices (original indices), the cut mesh and its triangles.
struct TemplateRegion {
    std::vector<std::uint32_t> vertices;
    SubMesh sub;
    std::vector<Triangle> triangles;
};

TemplateRegion cutRegion(const Mesh& templateMesh, const std::vector<std::uint32_t>& requested) {
    TemplateRegion region;
    region.vertices = requested;
    if (region.vertices.empty()) {
        region.vertices.resize(templateMesh.vertexCount());
        std::iota(region.vertices.begin(), region.vertices.end(), 0U);
    }
    region.sub = cutToVertices(templateMesh, region.vertices);
    // Triangulate with the template's own positions once: the split of each quad is part of its topology.
    region.triangles = region.sub.mesh.triangles();
    if (region.triangles.empty()) {
        throw InvalidInput("template: the region keeps no face (does --template-region cover whole faces?)");
    }
    return region;
}

void checkTriangleAreas(const TemplateRegion& region) {
    const Positions& x = region.sub.mesh.positions;
    std::size_t zero = 0;
    const double d2 = std::pow(boundsOf(x).diagonal(), 2);
    for (const Triangle& t : region.triangles) {
        const Eigen::Vector3d a = x.row(t[0]);
        const double area = (Eigen::Vector3d(x.row(t[1])) - a).cross(Eigen::Vector3d(x.row(t[2])) - a).norm();
        zero += area <= 1e-14 * d2 ? 1 : 0;
    }
    if (zero * 100 > region.triangles.size() || !(d2 > 0.0)) {
        throw InvalidInput("template: " + std::to_string(zero) + " of " + std::to_string(region.triangles.size()) +
                           " triangles have zero area (degenerate template)");
    }
}

// The landmarks both sides name, template ones as region vertices, in the template file's order.
struct LandmarkPairs {
    std::vector<std::string> names;
    std::vector<std::uint32_t> vertex; // region vertex of each template landmark
    Positions from;                    // template positions (region), one row per pair
    Positions to;                      // target positions
    std::vector<std::string> unmatched;
    std::string list; // the names, for messages

    Eigen::Index count() const { return static_cast<Eigen::Index>(names.size()); }
};

LandmarkPairs pairLandmarks(const Mesh& templateMesh, const TemplateRegion& region, const Landmarks& templateLandmarks,
                            const Mesh& target, const Landmarks& targetLandmarks) {
    LandmarkPairs pairs;
    std::vector<Eigen::Vector3d> onTarget;
    const detail::KdTree3 regionTree(region.sub.mesh.positions);
    for (const auto& [name, lm] : templateLandmarks.byName) {
        if (!targetLandmarks.contains(name)) {
            pairs.unmatched.push_back(name);
            continue;
        }
        std::uint32_t v = 0;
        if (lm.vertex) {
            if (*lm.vertex >= templateMesh.vertexCount()) {
                throw InvalidInput("template landmark '" + name + "': vertex " + std::to_string(*lm.vertex) +
                                   " is out of range (" + std::to_string(templateMesh.vertexCount()) + " vertices)");
            }
            if (region.sub.fromOriginal[*lm.vertex] < 0) {
                throw InvalidInput("template landmark '" + name + "': vertex " + std::to_string(*lm.vertex) +
                                   " is outside the template region");
            }
            v = static_cast<std::uint32_t>(region.sub.fromOriginal[*lm.vertex]);
        } else {
            v = regionTree.nearest(*lm.position).first;
        }
        pairs.names.push_back(name);
        pairs.vertex.push_back(v);
        onTarget.push_back(targetLandmarks.positionOf(name, target)); // throws for an out-of-range vertex
    }
    for (const auto& name : pairs.names) {
        pairs.list += (pairs.list.empty() ? "" : ", ") + name;
    }
    if (pairs.names.size() < 5) {
        throw InvalidInput("template and target have " + std::to_string(pairs.names.size()) + " landmarks in common (" +
                           (pairs.list.empty() ? "none" : pairs.list) + "); at least 5 are needed");
    }
    const Eigen::Index nl = pairs.count();
    pairs.from.resize(nl, 3);
    pairs.to.resize(nl, 3);
    for (Eigen::Index l = 0; l < nl; ++l) {
        pairs.from.row(l) = region.sub.mesh.positions.row(pairs.vertex[static_cast<std::size_t>(l)]);
        pairs.to.row(l) = onTarget[static_cast<std::size_t>(l)].transpose();
    }
    return pairs;
}

bool spanned(const Positions& points) {
    const Eigen::RowVector3d mean = points.colwise().mean();
    const Eigen::Matrix3d scatter = (points.rowwise() - mean).transpose() * (points.rowwise() - mean);
    const Eigen::Vector3d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
    return spread[2] > 0.0 && spread[1] > 1e-12 * spread[2]; // not all on one point or one line
}

// Named before the fit: umeyama alone would only say that "the points" are degenerate.
void checkLandmarksSpan(const LandmarkPairs& pairs) {
    if (!spanned(pairs.to)) {
        throw InvalidInput("target landmarks: the " + std::to_string(pairs.names.size()) +
                           " in common with the template (" + pairs.list +
                           ") lie on one point or one line; they cannot place the template");
    }
    if (!spanned(pairs.from)) {
        throw InvalidInput("template landmarks: the " + std::to_string(pairs.names.size()) +
                           " in common with the target (" + pairs.list +
                           ") lie on one point or one line; they cannot place the template");
    }
}

// A check that the labels agree: the best similarity leaves a small residual.
void checkLandmarkResidual(const Similarity& landmarkT, const LandmarkPairs& pairs, double spread, double maxResidual) {
    const Positions moved = landmarkT.apply(pairs.from);
    const double residual = std::sqrt((moved - pairs.to).rowwise().squaredNorm().mean());
    if (residual > maxResidual * spread) {
        throw InvalidInput("landmarks disagree: after the best similarity their RMS residual is " +
                           std::to_string(residual) + " (" + std::to_string(100.0 * residual / spread) +
                           "% of their spread); check the labels (subject's right is -X on most faces)");
    }
}

// A check that the face is where its landmarks are.
void checkTargetNearLandmarks(const Mesh& target, const LandmarkPairs& pairs, double spread) {
    // One pass over the face instead of a k-d tree: building a tree over a 1M-point cloud for a dozen
    // queries took longer than the scan.
    const Eigen::Index nl = pairs.count();
    std::vector<double> nearest2(static_cast<std::size_t>(nl), std::numeric_limits<double>::infinity());
    for (Eigen::Index i = 0; i < target.positions.rows(); ++i) {
        for (Eigen::Index l = 0; l < nl; ++l) {
            double& best = nearest2[static_cast<std::size_t>(l)];
            best = std::min(best, (target.positions.row(i) - pairs.to.row(l)).squaredNorm());
        }
    }
    for (Eigen::Index l = 0; l < nl; ++l) {
        const double d = std::sqrt(nearest2[static_cast<std::size_t>(l)]);
        if (d > 0.15 * spread) {
            throw InvalidInput("target landmark '" + pairs.names[static_cast<std::size_t>(l)] +
                               "' has no target point near it (nearest is " + std::to_string(d) + " away)");
        }
    }
}

// The closest-point query of the target: its triangles, or for a cloud its samples with unit normals (estimated
// and oriented like the landmark-placed template when it has none) and edge flags. Sets
// report.targetNormalsEstimated.
std::unique_ptr<SurfaceQuery> makeTargetQuery(const Mesh& target, const TemplateRegion& region,
                                              const Positions& templateNormals, const Similarity& landmarkT,
                                              double landmarkSpread, const ConformOptions& options,
                                              RegistrationReport& report) {
    if (!target.isPointCloud()) {
        return std::make_unique<TriangleMeshQuery>(target.positions, target.triangles());
    }
    Positions normals = target.normals;
    std::vector<bool> boundary;
    if (normals.rows() == 0) {
        // Normals and edge flags from one neighbour search (the flags do not depend on the normals' signs).
        CloudNormals estimated =
            estimateCloudNormals(target.positions, options.normalNeighbours, kCloudBoundaryNeighbours,
                                 kCloudBoundaryThreshold, options.threads);
        normals = std::move(estimated.normals);
        boundary = std::move(estimated.boundary);
        report.targetNormalsEstimated = true;
    }
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        const double len = normals.row(i).norm();
        normals.row(i) = len > 0.0 ? Eigen::RowVector3d(normals.row(i) / len) : Eigen::RowVector3d(0, 0, 1);
    }
    if (report.targetNormalsEstimated) {
        // PCA normals have no sign: agree with the landmark-aligned template where it is near.
        orientNormalsLike(target.positions, normals, landmarkT.apply(region.sub.mesh.positions),
                          landmarkT.applyToDirections(templateNormals), 0.3 * landmarkSpread, options.threads);
    }
    if (boundary.empty()) {
        boundary = estimateCloudBoundary(target.positions, normals, kCloudBoundaryNeighbours, kCloudBoundaryThreshold,
                                         options.threads);
    }
    return std::make_unique<PointCloudQuery>(target.positions, normals, std::move(boundary));
}

RigidIcpResult fitRigid(const TemplateRegion& region, const Positions& templateNormals, const SurfaceQuery& query,
                        const Similarity& landmarkT, const LandmarkPairs& pairs, const ConformOptions& options,
                        RegistrationReport& report) {
    RigidIcpOptions rigidOptions = options.rigid;
    rigidOptions.threads = options.threads;
    RigidIcpResult icp =
        rigidIcp(region.sub.mesh.positions, templateNormals, query, landmarkT, pairs.from, pairs.to, rigidOptions);
    report.rigidTransform = icp.transform;
    report.icpIterations = icp.iterations;
    report.icpPairs = icp.pairsUsed;
    report.icpRms = icp.rmsDistance;
    return icp;
}

// The nonrigid fit from the rigid positions; its log goes to report.nonrigid (without the positions).
Positions fitNonrigid(const Positions& rigidPositions, const TemplateRegion& region, const SurfaceQuery& query,
                      const LandmarkPairs& pairs, const ConformOptions& options, RegistrationReport& report,
                      Progress* progress) {
    NonrigidOptions nonrigidOptions = options.nonrigid;
    nonrigidOptions.threads = options.threads;
    // Estimated normals' signs are a guess (see NonrigidOptions::unsignedTargetNormals): on a 200k-sample
    // cloud of an ICT identity the signed test left surface RMS 0.022 cm, the unsigned one 0.0073.
    nonrigidOptions.unsignedTargetNormals = nonrigidOptions.unsignedTargetNormals || report.targetNormalsEstimated;
    NonrigidResult nr =
        nonrigidRegister(rigidPositions, region.triangles, query, pairs.vertex, pairs.to, nonrigidOptions, progress);
    Positions fitted = std::move(nr.positions);
    nr.positions = Positions();
    report.nonrigid = std::move(nr);
    return fitted;
}

// Per fitted region vertex: its distance to the face and whether the face has data for it.
struct TemplateToTarget {
    std::vector<double> distance;
    std::vector<char> covered;

    // Statistics of the covered vertices among `subset` (region indices).
    DistanceStats coveredOnly(const std::vector<std::size_t>& subset) const {
        std::vector<double> d;
        d.reserve(subset.size());
        for (std::size_t i : subset) {
            if (covered[i] != 0) {
                d.push_back(distance[i]);
            }
        }
        return distanceStats(d);
    }
};

TemplateToTarget measureTemplateToTarget(const Positions& fitted, const std::vector<Triangle>& triangles,
                                         const SurfaceQuery& query, double minCos, unsigned threads) {
    const auto n = static_cast<std::size_t>(fitted.rows());
    TemplateToTarget m;
    m.distance.resize(n);
    m.covered.resize(n);
    const bool cloud = query.isPointCloud();
    const Positions fittedNormals = vertexNormals(fitted, triangles);
    detail::parallelFor(
        n,
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) {
                const auto row = static_cast<Eigen::Index>(i);
                const SurfaceSample s = query.closest(fitted.row(row).transpose());
                m.distance[i] = cloud ? s.sampleDistance : s.distance; // as SurfaceQuery::distanceTo
                // The fit's own acceptance rule: a point of the face the template could have been drawn to.
                const double cosine = fittedNormals.row(row).dot(s.normal.transpose());
                m.covered[i] = (!s.onBoundary && cosine >= minCos) ? 1 : 0;
            }
        },
        2048, threads);
    return m;
}

// Per face point: its distance to the conformed template (NaN where not accepted) and the closest template triangle.
struct TargetToTemplate {
    std::vector<double> distance;
    std::vector<std::uint32_t> triangle;
};

// The other direction: how far the face's points are from the conformed template, over the points whose closest
// template point is inside the template (a bust's shoulders are not) with a compatible normal.
TargetToTemplate measureTargetToTemplate(const SurfaceQuery& query, const TriangleMeshQuery& fittedQuery, double minCos,
                                         unsigned threads) {
    const Positions& points = query.points();
    const Positions& pointNormals = query.isPointCloud() ? static_cast<const PointCloudQuery&>(query).normals()
                                                         : static_cast<const TriangleMeshQuery&>(query).vertexNormals();
    TargetToTemplate m;
    m.distance.assign(static_cast<std::size_t>(points.rows()), std::numeric_limits<double>::quiet_NaN());
    m.triangle.assign(m.distance.size(), 0);
    std::vector<std::uint32_t> hintOf(m.distance.size(), 0); // answering triangle, per position in the order
    // In spatial order (a cloud comes in any order): consecutive queries then share the tree's nodes in cache
    // and each answer is a good hint for the next. Hints run within fixed blocks of the order, so the answers
    // (which of equally near triangles is named) do not depend on how many threads split the work.
    const std::vector<std::uint32_t> order = detail::spatialOrder(points);
    constexpr std::size_t hintBlock = 256;
    const std::size_t blocks = (order.size() + hintBlock - 1) / hintBlock;
    detail::parallelFor(
        blocks,
        [&](std::size_t blockBegin, std::size_t blockEnd) {
            for (std::size_t k = blockBegin * hintBlock; k < std::min(order.size(), blockEnd * hintBlock); ++k) {
                const std::size_t i = order[k];
                const auto row = static_cast<Eigen::Index>(i);
                const std::uint32_t hint =
                    k % hintBlock == 0 ? std::numeric_limits<std::uint32_t>::max() : hintOf[k - 1];
                const SurfaceSample s = fittedQuery.closest(points.row(row).transpose(), hint);
                hintOf[k] = s.element;
                // Same acceptance as above: inner geometry (a bust's inside, eye sockets) has no template part.
                if (!s.onBoundary && pointNormals.row(row).dot(s.normal.transpose()) >= minCos) {
                    m.distance[i] = s.distance;
                    m.triangle[i] = s.element;
                }
            }
        },
        8, threads); // 8 blocks = 2,048 points at least per thread, as parallelFor's default
    return m;
}

// The fitted region back in the whole template (the rest moved rigidly), with the distances per template vertex.
void placeInTemplate(const Mesh& templateMesh, const TemplateRegion& region, const Positions& fitted,
                     const Similarity& rigid, const std::vector<double>& distance, ConformResult& result) {
    result.positions = rigid.apply(templateMesh.positions);
    result.inRegion.assign(templateMesh.vertexCount(), false);
    result.distance.assign(templateMesh.vertexCount(), std::numeric_limits<double>::quiet_NaN());
    for (std::size_t i = 0; i < region.vertices.size(); ++i) {
        const std::uint32_t v = region.vertices[i];
        result.positions.row(v) = fitted.row(static_cast<Eigen::Index>(i));
        result.inRegion[v] = true;
        result.distance[v] = distance[i];
    }
}

RegionDistance measureRegion(const NamedRegion& named, const Mesh& templateMesh, const TemplateRegion& region,
                             const std::vector<std::uint32_t>& regionIndex, const ConformResult& result,
                             const TemplateToTarget& forward, const TargetToTemplate& back,
                             const TriangleMeshQuery& fittedQuery) {
    const auto vertices = parseVertexRanges(named.ranges, templateMesh.vertexCount());
    std::vector<double> d;
    std::vector<std::size_t> subset;
    for (std::uint32_t vtx : vertices) {
        if (result.inRegion[vtx]) {
            d.push_back(result.distance[vtx]);
            subset.push_back(regionIndex[vtx]);
        }
    }
    // Face points whose closest template triangle lies wholly in the region.
    std::vector<char> inside(templateMesh.vertexCount(), 0);
    for (std::uint32_t vtx : vertices) {
        inside[vtx] = 1;
    }
    std::vector<double> backInside;
    const std::vector<std::uint32_t>& r = region.vertices;
    for (std::size_t i = 0; i < back.distance.size(); ++i) {
        const Triangle& t = fittedQuery.triangles()[back.triangle[i]];
        if (std::isfinite(back.distance[i]) && inside[r[t[0]]] && inside[r[t[1]]] && inside[r[t[2]]]) {
            backInside.push_back(back.distance[i]);
        }
    }
    return {named.name, named.ranges, distanceStats(d), forward.coveredOnly(subset), distanceStats(backInside)};
}

// Everything the report says about the fit (distances both ways, per region, landmark residuals, triangles), and
// the fitted region placed in the whole template.
void measureFit(const Mesh& templateMesh, const TemplateRegion& region, const LandmarkPairs& pairs,
                const SurfaceQuery& query, const Similarity& rigid, const Positions& rigidPositions,
                const Positions& fitted, const ConformOptions& options, ConformResult& result) {
    RegistrationReport& report = result.report;
    const std::size_t n = region.vertices.size();
    const double minCos = std::cos(options.nonrigid.maxNormalAngleDegrees * M_PI / 180.0);
    const TemplateToTarget forward = measureTemplateToTarget(fitted, region.triangles, query, minCos, options.threads);
    std::vector<std::size_t> all(n);
    std::iota(all.begin(), all.end(), std::size_t{0});
    report.faceSize = (fitted.colwise().maxCoeff() - fitted.colwise().minCoeff()).norm();
    report.distance = distanceStats(forward.distance);
    report.covered = forward.coveredOnly(all);
    const TriangleMeshQuery fittedQuery(fitted, region.triangles);
    const TargetToTemplate back = options.measureTargetToTemplate
                                      ? measureTargetToTemplate(query, fittedQuery, minCos, options.threads)
                                      : TargetToTemplate{};
    report.targetToTemplate = distanceStats(back.distance);
    placeInTemplate(templateMesh, region, fitted, rigid, forward.distance, result);
    std::vector<std::uint32_t> regionIndex(templateMesh.vertexCount(), UINT32_MAX);
    for (std::size_t i = 0; i < n; ++i) {
        regionIndex[region.vertices[i]] = static_cast<std::uint32_t>(i);
    }
    for (const NamedRegion& r : options.reportRegions) {
        report.regions.push_back(
            measureRegion(r, templateMesh, region, regionIndex, result, forward, back, fittedQuery));
    }
    const Positions rigidLm = rigid.apply(pairs.from);
    for (Eigen::Index l = 0; l < pairs.count(); ++l) {
        report.landmarks.push_back({pairs.names[static_cast<std::size_t>(l)], (rigidLm.row(l) - pairs.to.row(l)).norm(),
                                    (fitted.row(pairs.vertex[static_cast<std::size_t>(l)]) - pairs.to.row(l)).norm()});
    }
    report.triangles = triangleQuality(rigidPositions, fitted, region.triangles);
}

} // namespace

ConformResult conformTemplate(const Mesh& templateMesh, const Landmarks& templateLandmarks, const Mesh& target,
                              const Landmarks& targetLandmarks, const ConformOptions& options, Progress* progress,
                              const SurfaceQuery* meshQuery) {
    checkInputs(templateMesh, target);
    Stopwatch stage;
    reportStage(progress, "prepare");
    const TemplateRegion region = cutRegion(templateMesh, options.region);
    checkTriangleAreas(region);
    const LandmarkPairs pairs = pairLandmarks(templateMesh, region, templateLandmarks, target, targetLandmarks);
    checkLandmarksSpan(pairs);

    ConformResult result;
    RegistrationReport& report = result.report;
    report.unmatchedLandmarks = pairs.unmatched;
    report.targetKind = target.isPointCloud() ? "point cloud" : "mesh";
    report.targetUnits = targetLandmarks.units;
    report.templateVertices = region.vertices.size();
    report.targetPoints = target.vertexCount();

    const Similarity landmarkT = umeyama(pairs.from, pairs.to);
    report.landmarkTransform = landmarkT;
    const double landmarkSpread = rmsRadius(pairs.to);
    checkLandmarkResidual(landmarkT, pairs, landmarkSpread, options.maxLandmarkResidual);
    checkTargetNearLandmarks(target, pairs, landmarkSpread);
    const Positions templateNormals = vertexNormals(region.sub.mesh.positions, region.triangles);
    const std::unique_ptr<SurfaceQuery> built =
        meshQuery != nullptr && !target.isPointCloud()
            ? nullptr
            : makeTargetQuery(target, region, templateNormals, landmarkT, landmarkSpread, options, report);
    const SurfaceQuery* query = built ? built.get() : meshQuery;
    report.secondsPrepare = stage.seconds();
    reportDone(progress);

    reportStage(progress, "rigid");
    stage.restart();
    const RigidIcpResult icp = fitRigid(region, templateNormals, *query, landmarkT, pairs, options, report);
    result.rigid = icp.transform;
    const Positions rigidPositions = icp.transform.apply(region.sub.mesh.positions);
    report.secondsRigid = stage.seconds();
    reportDone(progress);

    Positions fitted = rigidPositions;
    stage.restart();
    if (options.nonrigidStage) {
        fitted = fitNonrigid(rigidPositions, region, *query, pairs, options, report, progress);
    }
    report.secondsNonrigid = stage.seconds();

    reportStage(progress, "report");
    stage.restart();
    measureFit(templateMesh, region, pairs, *query, icp.transform, rigidPositions, fitted, options, result);
    report.secondsReport = stage.seconds();
    reportDone(progress);
    return result;
}

} // namespace facsmap
