#include "facsmap/registration/landmark_search.hpp"

#include "pose_search.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/core/vertex_region.hpp"

#include "facsmap/geometry/detail/kd_tree.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <numeric>
#include <sstream>

namespace facsmap {
namespace {

constexpr std::size_t kTemplateSamples = 400;
// The inner face: template vertices within this many times the farthest landmark's distance from the nose tip.
constexpr double kInnerFace = 1.3;
// Poses this far apart count as different orientations (a runner-up, an ambiguity).
constexpr double kDistinctDegrees = 30.0;
// A pose more than this many face sizes from the best is another face; it makes the search refuse when it covers
// the template within kSecondFaceCoverage of the best (two ICT heads side by side: equal; the shared faces' best
// poses that far away cover at least 0.2 less).
constexpr double kSecondFaceApart = 1.0;
constexpr double kSecondFaceCoverage = 0.05;
// The refinement's landmarks only say where to start: the pose search's guesses are off by up to a centimetre, so
// they are weighted like a few data points and the surface decides.
constexpr double kRefineLandmarkWeight = 1.0;
constexpr double kRefineLandmarkFloor = 0.05;
constexpr double kRefineLandmarkShare = 0.02;
// A point cloud larger than this is refined through a stride subsample of this size.
constexpr std::size_t kRefinePoints = 200000;

std::string percent(double share) {
    std::ostringstream s;
    s << std::fixed << std::setprecision(0) << 100.0 * share << " %";
    return s.str();
}

void checkTarget(const Mesh& target) {
    if (target.positions.rows() < 100) {
        throw InvalidInput("landmark search: the target has " + std::to_string(target.positions.rows()) +
                           " points; at least 100 are needed to find a face");
    }
    if (!target.positions.allFinite()) throw InvalidInput("landmark search: the target has a non-finite coordinate");
}

// Template landmark name -> original template vertex (positions snap to the nearest vertex of the region).
std::vector<std::pair<std::string, std::uint32_t>> templateVertices(const Mesh& templateMesh, const Landmarks& marks,
                                                                    const SubMesh& cut) {
    std::vector<std::pair<std::string, std::uint32_t>> out;
    for (const auto& [name, mark] : marks.byName) {
        std::uint32_t v = 0;
        if (mark.vertex) {
            v = *mark.vertex;
            if (v >= templateMesh.vertexCount()) {
                throw InvalidInput("landmark search: template landmark " + name + " vertex " + std::to_string(v) +
                                   " is out of range");
            }
        } else {
            double best = std::numeric_limits<double>::infinity();
            for (std::uint32_t o : cut.toOriginal) {
                const double d = (templateMesh.positions.row(o).transpose() - *mark.position).norm();
                if (d < best) {
                    best = d;
                    v = o;
                }
            }
        }
        if (cut.fromOriginal[v] < 0) {
            throw InvalidInput("landmark search: template landmark " + name + " lies outside the template region");
        }
        out.emplace_back(name, v);
    }
    return out;
}

} // namespace

ConformOptions landmarkRefinement(bool pointCloud) {
    ConformOptions o;
    o.nonrigid.stiffness = {10, 2, 0.8};
    o.rigid.maxIterations = 10;
    o.nonrigid.maxInnerIterations = pointCloud ? 8 : 5;
    o.measureTargetToTemplate = false; // the search reads the fit, not the report
    return o;
}

Landmarks LandmarkSearchResult::asLandmarks(const std::string& units) const {
    Landmarks out;
    out.units = units;
    for (const FoundLandmark& f : landmarks) {
        Landmark l;
        if (f.vertex >= 0) {
            l.vertex = static_cast<std::uint32_t>(f.vertex);
        } else {
            l.position = f.position;
        }
        out.byName[f.name] = l;
    }
    return out;
}

LandmarkSearchResult findLandmarks(const Mesh& templateMesh, const Landmarks& templateLandmarks, const Mesh& target,
                                   const LandmarkSearchOptions& options, Progress* progress) {
    checkTarget(target);
    std::vector<std::uint32_t> region = options.region;
    if (region.empty()) {
        region.resize(templateMesh.vertexCount());
        std::iota(region.begin(), region.end(), 0u);
    }
    const SubMesh cut = cutToVertices(templateMesh, region);
    if (cut.mesh.faces.empty()) throw InvalidInput("landmark search: the template region has no faces");
    const auto marks = templateVertices(templateMesh, templateLandmarks, cut);
    const auto nose = std::find_if(marks.begin(), marks.end(), [](const auto& m) { return m.first == "nose_tip"; });
    if (nose == marks.end()) throw InvalidInput("landmark search: the template landmarks have no nose_tip");

    LandmarkSearchResult result;
    Stopwatch watch;
    reportStage(progress, "pose search");
    // The search matches the template's inner face only, the part around its landmarks that every face scan and mask
    // has (a face region with ears and the top of the forehead would put a mask's best pose at a patch of its cheek).
    const Eigen::Vector3d noseAt = templateMesh.positions.row(nose->second).transpose();
    double reach = 0.0;
    for (const auto& [name, v] : marks)
        reach = std::max(reach, (templateMesh.positions.row(v).transpose() - noseAt).norm());
    std::vector<std::uint32_t> inner;
    for (std::uint32_t v : region) {
        if ((templateMesh.positions.row(v).transpose() - noseAt).norm() <= kInnerFace * reach) inner.push_back(v);
    }
    const SubMesh innerCut = cutToVertices(templateMesh, inner);
    if (innerCut.mesh.faces.empty())
        throw InvalidInput("landmark search: the template has no faces around its landmarks");
    std::vector<std::uint32_t> innerMarks;
    for (const auto& [name, v] : marks) {
        if (innerCut.fromOriginal[v] >= 0) innerMarks.push_back(static_cast<std::uint32_t>(innerCut.fromOriginal[v]));
    }
    // Up: from the chin to the eyes' centre, when the template names them (the search ranks a pose with a body above
    // its head after one without).
    Eigen::Vector3d up = Eigen::Vector3d::Zero();
    {
        Eigen::Vector3d eyes = Eigen::Vector3d::Zero(), chin = Eigen::Vector3d::Zero();
        int eyeCount = 0, chinCount = 0;
        for (const auto& [name, v] : marks) {
            const Eigen::Vector3d p = templateMesh.positions.row(v).transpose();
            if (name.find("_eye_") != std::string::npos) {
                eyes += p;
                ++eyeCount;
            } else if (name == "chin") {
                chin = p;
                chinCount = 1;
            }
        }
        if (eyeCount > 0 && chinCount > 0) up = eyes / eyeCount - chin;
    }
    const detail::SearchTemplate face = detail::searchTemplate(
        innerCut.mesh.positions, innerCut.mesh.triangles(),
        static_cast<std::uint32_t>(innerCut.fromOriginal[nose->second]), innerMarks, kTemplateSamples, up);
    const detail::SearchTarget searched(target, options.searchPoints, options.threads);
    const detail::PoseSearchResult poses = detail::searchPoses(
        face, searched, {options.anchors, options.rolls, options.finalists, options.threads, options.minCoverage});
    if (poses.finalists.empty()) throw InvalidInput("landmark search: no face-like region (no nose-tip candidate)");
    const detail::ScoredPose& best = poses.finalists.front();
    result.pose = best.pose;
    result.coverage = best.coverage;
    result.featureCoverage = best.featureCoverage;
    result.mismatch = best.mismatch;
    result.hypotheses = poses.hypotheses;
    result.faceSize = best.pose.scale * face.diagonal;
    // The runner-up: the best other orientation within a face size (the same face turned); a second face: the best
    // pose farther away.
    result.runnerUpMismatch = 1.0;
    const detail::ScoredPose* second = nullptr;
    bool runnerUp = false;
    for (std::size_t k = 1; k < poses.finalists.size(); ++k) {
        const detail::ScoredPose& p = poses.finalists[k];
        const double angle = detail::rotationAngleDegrees(p.pose.rotation, best.pose.rotation);
        // Measured between the posed nose tips (a translation also changes with the scale alone).
        const double apart = (p.pose.apply(face.nose) - best.pose.apply(face.nose)).norm() / result.faceSize;
        if (apart > kSecondFaceApart) {
            if (second == nullptr && p.headClear()) second = &p; // a knee or a hand is not a second face
        } else if (angle > kDistinctDegrees && !runnerUp) {
            runnerUp = true;
            result.runnerUpMismatch = p.mismatch;
            result.runnerUpDegrees = angle;
            result.runnerUpCoverage = p.coverage;
            result.runnerUpApart = apart;
        }
    }
    result.secondsSearch = watch.seconds();
    // Refused before the stage is reported done: a refusal is the command's only line on stderr.
    if (best.coverage < options.minCoverage) {
        throw InvalidInput("landmark search: no face-like region: the best pose puts only " + percent(best.coverage) +
                           " of the template on the target (needs " + percent(options.minCoverage) + ")");
    }
    if (second != nullptr && second->coverage >= best.coverage - kSecondFaceCoverage) {
        std::ostringstream s;
        s << std::fixed << std::setprecision(1) << "landmark search: several faces: a second face-like region "
          << (second->pose.translation - best.pose.translation).norm() / result.faceSize << " face sizes away covers "
          << percent(second->coverage) << " of the template (the best " << percent(best.coverage)
          << "); cut the target to one face";
        throw InvalidInput(s.str());
    }
    if (result.runnerUpMismatch < result.mismatch + options.ambiguityMargin) {
        std::ostringstream s;
        s << std::fixed << std::setprecision(0) << "landmark search: ambiguous orientation: two poses "
          << result.runnerUpDegrees << " degrees apart fit alike (mismatch " << std::setprecision(3) << result.mismatch
          << " and " << result.runnerUpMismatch << ")";
        throw InvalidInput(s.str());
    }

    reportDone(progress);

    // Landmarks at the pose (on the nearest target point), then (refine) where the conformed template puts them.
    const detail::KdTree3 tree(target.positions);
    Positions found(static_cast<Eigen::Index>(marks.size()), 3);
    std::vector<double> fit(marks.size(), 0.0);
    Landmarks guessed;
    for (std::size_t k = 0; k < marks.size(); ++k) {
        const Eigen::Vector3d at =
            result.pose.apply(Eigen::Vector3d(templateMesh.positions.row(marks[k].second).transpose()));
        found.row(static_cast<Eigen::Index>(k)) = target.positions.row(tree.nearest(at).first);
        Landmark l;
        l.position = found.row(static_cast<Eigen::Index>(k)).transpose();
        guessed.byName[marks[k].first] = l;
    }
    watch.restart();
    if (options.refine) {
        ConformOptions conform = options.conform.value_or(landmarkRefinement(target.isPointCloud()));
        conform.region = region;
        conform.threads = options.threads;
        conform.nonrigid.landmarkWeight = kRefineLandmarkWeight;
        conform.nonrigid.landmarkFloor = kRefineLandmarkFloor;
        conform.rigid.landmarkShare = kRefineLandmarkShare;
        // A big cloud is fitted through a subsample of it (a point every millimetre or so on a head is as much as
        // the template's own vertices can follow; the normals of a million points alone took 1.6 s).
        Mesh fewer;
        const auto n = static_cast<std::size_t>(target.positions.rows());
        if (target.isPointCloud() && n > kRefinePoints) {
            const std::size_t stride = (n + kRefinePoints - 1) / kRefinePoints;
            fewer.positions.resize(static_cast<Eigen::Index>((n + stride - 1) / stride), 3);
            for (Eigen::Index k = 0; k < fewer.positions.rows(); ++k)
                fewer.positions.row(k) = target.positions.row(k * static_cast<Eigen::Index>(stride));
        }
        const Mesh& fittedTo = fewer.positions.rows() > 0 ? fewer : target;
        const ConformResult fitted =
            conformTemplate(templateMesh, templateLandmarks, fittedTo, guessed, conform, progress,
                            fewer.positions.rows() > 0 ? nullptr : searched.meshQuery());
        for (std::size_t k = 0; k < marks.size(); ++k) {
            found.row(static_cast<Eigen::Index>(k)) = fitted.positions.row(marks[k].second);
            fit[k] = fitted.distance[marks[k].second];
        }
    }
    result.secondsRefine = watch.seconds();

    // Snap to the target: its nearest vertex (a mesh), or its nearest point when that close (a cloud).
    const double clarity = std::clamp((result.runnerUpMismatch - result.mismatch) / 0.2, 0.0, 1.0);
    for (std::size_t k = 0; k < marks.size(); ++k) {
        FoundLandmark f;
        f.name = marks[k].first;
        const Eigen::Vector3d p = found.row(static_cast<Eigen::Index>(k)).transpose();
        const auto [v, d2] = tree.nearest(p);
        const bool snap = !target.isPointCloud() || std::sqrt(d2) <= result.faceSize / 50.0;
        f.vertex = snap ? static_cast<std::int64_t>(v) : -1;
        f.position = snap ? Eigen::Vector3d(target.positions.row(v).transpose()) : p;
        const double off = std::isfinite(fit[k]) ? fit[k] : result.faceSize;
        f.confidence = clarity * std::exp(-off / (0.01 * result.faceSize));
        result.landmarks.push_back(f);
    }
    return result;
}

} // namespace facsmap
