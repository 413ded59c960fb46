#include "facsmap/registration/conform.hpp"

#include "facsmap/core/error.hpp"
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
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>

namespace facsmap {

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double rmsRadius(const Positions& p) {
    const Eigen::RowVector3d c = p.colwise().mean();
    return std::sqrt((p.rowwise() - c).rowwise().squaredNorm().mean());
}

} // namespace

ConformResult conformTemplate(const Mesh& templateMesh, const Landmarks& templateLandmarks, const Mesh& target,
                              const Landmarks& targetLandmarks, const ConformOptions& options, Progress* progress) {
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
    const auto tStart = Clock::now();
    reportStage(progress, "prepare");

    // Region.
    std::vector<std::uint32_t> region = options.region;
    if (region.empty()) {
        region.resize(templateMesh.vertexCount());
        std::iota(region.begin(), region.end(), 0U);
    }
    const SubMesh sub = cutToVertices(templateMesh, region);
    // Triangulate with the template's own positions once: the split of each quad is part of its topology.
    const std::vector<Triangle> triangles = sub.mesh.triangles();
    if (triangles.empty()) {
        throw InvalidInput("template: the region keeps no face (does --template-region cover whole faces?)");
    }
    {
        std::size_t zero = 0;
        const double d2 = std::pow(boundsOf(sub.mesh.positions).diagonal(), 2);
        for (const Triangle& t : triangles) {
            const Eigen::Vector3d a = sub.mesh.positions.row(t[0]);
            const double area = (Eigen::Vector3d(sub.mesh.positions.row(t[1])) - a)
                                    .cross(Eigen::Vector3d(sub.mesh.positions.row(t[2])) - a)
                                    .norm();
            zero += area <= 1e-14 * d2 ? 1 : 0;
        }
        if (zero * 100 > triangles.size() || !(d2 > 0.0)) {
            throw InvalidInput("template: " + std::to_string(zero) + " of " + std::to_string(triangles.size()) +
                               " triangles have zero area (degenerate template)");
        }
    }

    // Landmarks common to both, template ones as region vertices.
    std::vector<std::string> names;
    std::vector<std::uint32_t> lmVertex;
    std::vector<Eigen::Vector3d> lmTarget;
    const detail::KdTree3 regionTree(sub.mesh.positions);
    std::vector<std::string> unmatched;
    for (const auto& [name, lm] : templateLandmarks.byName) {
        if (!targetLandmarks.contains(name)) {
            unmatched.push_back(name);
            continue;
        }
        std::uint32_t v = 0;
        if (lm.vertex) {
            if (*lm.vertex >= templateMesh.vertexCount()) {
                throw InvalidInput("template landmark '" + name + "': vertex " + std::to_string(*lm.vertex) +
                                   " is out of range (" + std::to_string(templateMesh.vertexCount()) + " vertices)");
            }
            if (sub.fromOriginal[*lm.vertex] < 0) {
                throw InvalidInput("template landmark '" + name + "': vertex " + std::to_string(*lm.vertex) +
                                   " is outside the template region");
            }
            v = static_cast<std::uint32_t>(sub.fromOriginal[*lm.vertex]);
        } else {
            v = regionTree.nearest(*lm.position).first;
        }
        names.push_back(name);
        lmVertex.push_back(v);
        lmTarget.push_back(targetLandmarks.positionOf(name, target)); // throws for an out-of-range vertex
    }
    std::string list; // the names in common, for the messages below
    for (const auto& name : names) {
        list += (list.empty() ? "" : ", ") + name;
    }
    if (names.size() < 5) {
        throw InvalidInput("template and target have " + std::to_string(names.size()) + " landmarks in common (" +
                           (list.empty() ? "none" : list) + "); at least 5 are needed");
    }
    const auto nl = static_cast<Eigen::Index>(names.size());
    Positions lmFrom(nl, 3);
    Positions lmTo(nl, 3);
    for (Eigen::Index l = 0; l < nl; ++l) {
        lmFrom.row(l) = sub.mesh.positions.row(lmVertex[static_cast<std::size_t>(l)]);
        lmTo.row(l) = lmTarget[static_cast<std::size_t>(l)].transpose();
    }

    // Named before the fit: umeyama alone would only say that "the points" are degenerate.
    auto spanned = [](const Positions& points) {
        const Eigen::RowVector3d mean = points.colwise().mean();
        const Eigen::Matrix3d scatter = (points.rowwise() - mean).transpose() * (points.rowwise() - mean);
        const Eigen::Vector3d spread = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvalues();
        return spread[2] > 0.0 && spread[1] > 1e-12 * spread[2]; // not all on one point or one line
    };
    if (!spanned(lmTo)) {
        throw InvalidInput("target landmarks: the " + std::to_string(names.size()) + " in common with the template (" +
                           list + ") lie on one point or one line; they cannot place the template");
    }
    if (!spanned(lmFrom)) {
        throw InvalidInput("template landmarks: the " + std::to_string(names.size()) + " in common with the target (" +
                           list + ") lie on one point or one line; they cannot place the template");
    }

    ConformResult result;
    RegistrationReport& report = result.report;
    report.unmatchedLandmarks = std::move(unmatched);
    report.targetKind = target.isPointCloud() ? "point cloud" : "mesh";
    report.targetUnits = targetLandmarks.units;
    report.templateVertices = region.size();
    report.targetPoints = target.vertexCount();

    // Landmark similarity; a check that the labels agree and that the face is where its landmarks are.
    const Similarity landmarkT = umeyama(lmFrom, lmTo);
    report.landmarkTransform = landmarkT;
    const double lmSpread = rmsRadius(lmTo);
    {
        const Positions moved = landmarkT.apply(lmFrom);
        const double residual = std::sqrt((moved - lmTo).rowwise().squaredNorm().mean());
        if (residual > options.maxLandmarkResidual * lmSpread) {
            throw InvalidInput("landmarks disagree: after the best similarity their RMS residual is " +
                               std::to_string(residual) + " (" + std::to_string(100.0 * residual / lmSpread) +
                               "% of their spread); check the labels (subject's right is -X on most faces)");
        }
    }
    {
        // One pass over the face instead of a k-d tree: building a tree over a 1M-point cloud for a dozen
        // queries took longer than the scan.
        std::vector<double> nearest2(static_cast<std::size_t>(nl), std::numeric_limits<double>::infinity());
        for (Eigen::Index i = 0; i < target.positions.rows(); ++i) {
            for (Eigen::Index l = 0; l < nl; ++l) {
                double& best = nearest2[static_cast<std::size_t>(l)];
                best = std::min(best, (target.positions.row(i) - lmTo.row(l)).squaredNorm());
            }
        }
        for (Eigen::Index l = 0; l < nl; ++l) {
            const double d = std::sqrt(nearest2[static_cast<std::size_t>(l)]);
            if (d > 0.15 * lmSpread) {
                throw InvalidInput("target landmark '" + names[static_cast<std::size_t>(l)] +
                                   "' has no target point near it (nearest is " + std::to_string(d) + " away)");
            }
        }
    }

    // Target query.
    const Positions templateNormals = vertexNormals(sub.mesh.positions, triangles);
    std::unique_ptr<SurfaceQuery> query;
    if (target.isPointCloud()) {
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
            orientNormalsLike(target.positions, normals, landmarkT.apply(sub.mesh.positions),
                              landmarkT.applyToDirections(templateNormals), 0.3 * lmSpread, options.threads);
        }
        if (boundary.empty()) {
            boundary = estimateCloudBoundary(target.positions, normals, kCloudBoundaryNeighbours,
                                             kCloudBoundaryThreshold, options.threads);
        }
        query = std::make_unique<PointCloudQuery>(target.positions, normals, std::move(boundary));
    } else {
        query = std::make_unique<TriangleMeshQuery>(target.positions, target.triangles());
    }
    report.secondsPrepare = secondsSince(tStart);
    reportDone(progress);

    // Rigid.
    reportStage(progress, "rigid");
    const auto tRigid = Clock::now();
    RigidIcpOptions rigidOptions = options.rigid;
    rigidOptions.threads = options.threads;
    const RigidIcpResult icp =
        rigidIcp(sub.mesh.positions, templateNormals, *query, landmarkT, lmFrom, lmTo, rigidOptions);
    result.rigid = icp.transform;
    report.rigidTransform = icp.transform;
    report.icpIterations = icp.iterations;
    report.icpPairs = icp.pairsUsed;
    report.icpRms = icp.rmsDistance;
    const Positions rigidPositions = icp.transform.apply(sub.mesh.positions);
    report.secondsRigid = secondsSince(tRigid);
    reportDone(progress);

    // Nonrigid.
    Positions fitted = rigidPositions;
    const auto tNonrigid = Clock::now();
    if (options.nonrigidStage) {
        NonrigidOptions nonrigidOptions = options.nonrigid;
        nonrigidOptions.threads = options.threads;
        // Estimated normals' signs are a guess (see NonrigidOptions::unsignedTargetNormals): on a 200k-sample
        // cloud of an ICT identity the signed test left surface RMS 0.022 cm, the unsigned one 0.0073.
        nonrigidOptions.unsignedTargetNormals = nonrigidOptions.unsignedTargetNormals || report.targetNormalsEstimated;
        NonrigidResult nr =
            nonrigidRegister(rigidPositions, triangles, *query, lmVertex, lmTo, nonrigidOptions, progress);
        fitted = std::move(nr.positions);
        nr.positions = Positions();
        report.nonrigid = std::move(nr);
    }
    report.secondsNonrigid = secondsSince(tNonrigid);

    // Report.
    reportStage(progress, "report");
    const auto tReport = Clock::now();
    const std::size_t n = region.size();
    std::vector<double> distance(n);
    std::vector<char> covered(n);
    const bool cloud = query->isPointCloud();
    const Positions fittedNormals = vertexNormals(fitted, triangles);
    const double minCos = std::cos(options.nonrigid.maxNormalAngleDegrees * M_PI / 180.0);
    detail::parallelFor(
        n,
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t i = begin; i < end; ++i) {
                const auto row = static_cast<Eigen::Index>(i);
                const SurfaceSample s = query->closest(fitted.row(row).transpose());
                distance[i] = cloud ? s.sampleDistance : s.distance; // as SurfaceQuery::distanceTo
                // The fit's own acceptance rule: a point of the face the template could have been drawn to.
                const double cosine = fittedNormals.row(row).dot(s.normal.transpose());
                covered[i] = (!s.onBoundary && cosine >= minCos) ? 1 : 0;
            }
        },
        2048, options.threads);
    const auto coveredOnly = [&](const std::vector<std::size_t>& subset) {
        std::vector<double> d;
        d.reserve(subset.size());
        for (std::size_t i : subset) {
            if (covered[i] != 0) {
                d.push_back(distance[i]);
            }
        }
        return distanceStats(d);
    };
    std::vector<std::size_t> all(n);
    std::iota(all.begin(), all.end(), std::size_t{0});
    report.distance = distanceStats(distance);
    report.covered = coveredOnly(all);
    std::vector<double> backDistance;
    std::vector<std::uint32_t> backTriangle; // closest triangle of the fitted template, per face point
    const TriangleMeshQuery fittedQuery(fitted, triangles);
    {
        // The other direction: how far the face's points are from the conformed template, over the points whose
        // closest template point is inside the template (a bust's shoulders are not) with a compatible normal.
        const Positions& points = query->points();
        const Positions& pointNormals = cloud ? static_cast<const PointCloudQuery&>(*query).normals()
                                              : static_cast<const TriangleMeshQuery&>(*query).vertexNormals();
        backDistance.assign(static_cast<std::size_t>(points.rows()), std::numeric_limits<double>::quiet_NaN());
        backTriangle.assign(backDistance.size(), 0);
        std::vector<std::uint32_t> hintOf(backDistance.size(), 0); // answering triangle, per position in the order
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
                        backDistance[i] = s.distance;
                        backTriangle[i] = s.element;
                    }
                }
            },
            8, options.threads); // 8 blocks = 2,048 points at least per thread, as parallelFor's default
        report.targetToTemplate = distanceStats(backDistance);
    }
    result.positions = icp.transform.apply(templateMesh.positions);
    result.inRegion.assign(templateMesh.vertexCount(), false);
    result.distance.assign(templateMesh.vertexCount(), std::numeric_limits<double>::quiet_NaN());
    std::vector<std::uint32_t> regionIndex(templateMesh.vertexCount(), UINT32_MAX);
    for (std::size_t i = 0; i < n; ++i) {
        regionIndex[region[i]] = static_cast<std::uint32_t>(i);
        result.positions.row(region[i]) = fitted.row(static_cast<Eigen::Index>(i));
        result.inRegion[region[i]] = true;
        result.distance[region[i]] = distance[i];
    }
    for (const NamedRegion& r : options.reportRegions) {
        const auto vertices = parseVertexRanges(r.ranges, templateMesh.vertexCount());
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
        std::vector<double> back;
        for (std::size_t i = 0; i < backDistance.size(); ++i) {
            const Triangle& t = fittedQuery.triangles()[backTriangle[i]];
            if (std::isfinite(backDistance[i]) && inside[region[t[0]]] && inside[region[t[1]]] &&
                inside[region[t[2]]]) {
                back.push_back(backDistance[i]);
            }
        }
        report.regions.push_back({r.name, r.ranges, distanceStats(d), coveredOnly(subset), distanceStats(back)});
    }
    const Positions rigidLm = icp.transform.apply(lmFrom);
    for (Eigen::Index l = 0; l < nl; ++l) {
        report.landmarks.push_back({names[static_cast<std::size_t>(l)], (rigidLm.row(l) - lmTo.row(l)).norm(),
                                    (fitted.row(lmVertex[static_cast<std::size_t>(l)]) - lmTo.row(l)).norm()});
    }
    report.triangles = triangleQuality(rigidPositions, fitted, triangles);
    report.secondsReport = secondsSince(tReport);
    reportDone(progress);
    return result;
}

} // namespace facsmap
