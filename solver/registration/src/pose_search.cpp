#include "pose_search.hpp"

#include "facsmap/core/detail/parallel_for.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/geometry/point_normals.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>

namespace facsmap::detail {
namespace {

// Samples scored per hypothesis, per ICP step, and for the final score (prefixes of the farthest-point order).
constexpr std::size_t kCoarseSamples = 48;
constexpr std::size_t kIcpSamples = 200;
constexpr std::size_t kCoarsePoints = 25000;
// A coarse score stops after this many samples when their mean mismatch is above kEarlyMismatch (a pose whose first
// samples, spread over the whole face, mostly miss the target): the pose search's time went 1.10 -> 0.4 s on Lee
// Perry-Smith, the same finalists.
constexpr std::size_t kEarlySamples = 16;
constexpr double kEarlyMismatch = 0.75;
// Tolerances as fractions of the face's diagonal at the hypothesis' scale: a coarse hypothesis only has to land
// near the surface; a refined pose has to lie on it (the ICT face's diagonal is about 30 cm: 1.2 and 0.6 cm).
constexpr double kCoarseTolerance = 0.08; // forgives the scale steps below (a third off: 1.5 cm at the eyes)
constexpr double kScaleTolerance = 0.04;
constexpr double kFineTolerance = 0.02;
// Normals of a pair may differ by up to 60 degrees (unsigned: a cloud's PCA normals have no reliable sign).
constexpr double kMinNormalCos = 0.5;
constexpr double kHeadTop = 2.0;
constexpr double kPolishDegrees = 20.0;
constexpr int kPolishRounds = 3;

// Forward directions tried around each anchor's normal: the normal and six at this angle from it.
constexpr double kForwardSpreadDegrees = 20.0;
// The face region's diagonal as fractions of the target's: a face mask (smaller than the template's face region), a head, a bust, a whole body.
constexpr double kScaleShares[] = {1.6, 1.0, 0.6, 0.35, 0.2, 0.12};
// Protrusion radii as fractions of the target's diagonal (a nose at the scale of a head and of a body).
constexpr double kProtrusionRadii[] = {0.02, 0.05};
// Candidates are points about this fraction of the radius apart (a stride of the points): at a fixed 6,000 of a
// whole body's 100k, the nearest to MakeHuman's nose tip was 1.4 cm off it and lay below its neighbours' mean.
constexpr double kCandidateSpacing = 1.0 / 6.0;
// The best coarse hypotheses have their scale refined between the steps of kScaleShares (a ratio of 1.7).
constexpr std::size_t kScaleRefined = 256;
constexpr double kScaleSteps[] = {0.75, 0.83, 0.91, 1.0, 1.1, 1.21, 1.33};
constexpr int kIcpIterations = 15;
// Feature samples: within this fraction of the farthest landmark's distance from the nose of a landmark.
constexpr double kFeatureRadius = 0.2;
// A cloud's normals from the PCA of this many neighbours among the searched points (12, conform's choice for a whole
// cloud, left random clumps of a subsample with ill-posed normals: the ICT cloud's true pose scored as no face).
constexpr std::size_t kCloudNormalNeighbours = 24;

struct Hypothesis {
    Eigen::Matrix3d rotation;
    Eigen::Vector3d anchor;
    double scale = 1.0;
};

Similarity poseOf(const SearchTemplate& face, const Hypothesis& h) {
    Similarity s;
    s.scale = h.scale;
    s.rotation = h.rotation;
    s.translation = h.anchor - h.scale * (h.rotation * face.nose);
    return s;
}

// Truncated squared distances of the first `count` samples at `pose`, with tolerance `tolerance` (target units);
// `match(q, normal)` gives the squared distance from q to the target there and the target's normal. With `early`,
// stops after kEarlySamples that mostly miss.
template <class Match> ScoredPose scoreWith(const SearchTemplate& face, const Similarity& pose, std::size_t count,
                                            double tolerance, bool early, const Match& match) {
    count = std::min<std::size_t>(count, static_cast<std::size_t>(face.samples.rows()));
    const double t2 = tolerance * tolerance;
    double sum = 0.0;
    std::size_t covered = 0, features = 0, featuresCovered = 0;
    std::size_t scored = count;
    for (std::size_t i = 0; i < count; ++i) {
        if (early && i == kEarlySamples && sum > kEarlyMismatch * t2 * static_cast<double>(i)) {
            scored = i; // most of the first samples are off the target: a wrong pose, no need to look further
            break;
        }
        const auto r = static_cast<Eigen::Index>(i);
        const Eigen::Vector3d q = pose.apply(Eigen::Vector3d(face.samples.row(r).transpose()));
        Eigen::Vector3d normal;
        const double d2 = match(q, normal);
        const Eigen::Vector3d n = pose.rotation * face.normals.row(r).transpose();
        const bool agree = std::abs(n.dot(normal)) >= kMinNormalCos;
        sum += agree ? std::min(d2, t2) : t2;
        const bool on = agree && d2 < t2;
        covered += on ? 1 : 0;
        if (face.feature[i]) {
            ++features;
            featuresCovered += on ? 1 : 0;
        }
    }
    ScoredPose s;
    s.pose = pose;
    s.mismatch = sum / (t2 * static_cast<double>(scored));
    s.coverage = static_cast<double>(covered) / static_cast<double>(scored);
    s.featureCoverage = features == 0 ? 0.0 : static_cast<double>(featuresCovered) / static_cast<double>(features);
    return s;
}

// A hypothesis' score: against the nearest points of the target's coarse subset, stopping early on a wrong pose.
ScoredPose score(const SearchTemplate& face, const SearchTarget& target, const Similarity& pose, std::size_t count,
                 double tolerance) {
    return scoreWith(face, pose, count, tolerance, true, [&](const Eigen::Vector3d& q, Eigen::Vector3d& normal) {
        const auto [j, d2] = target.coarseTree().nearest(q);
        normal = target.coarseNormals().row(j).transpose();
        return d2;
    });
}

// The refined pose's score: against the target's surface itself (SearchTarget::closest), every sample.
ScoredPose fineScore(const SearchTemplate& face, const SearchTarget& target, const Similarity& pose, double tolerance) {
    return scoreWith(face, pose, static_cast<std::size_t>(face.samples.rows()), tolerance, false,
                     [&](const Eigen::Vector3d& q, Eigen::Vector3d& normal) {
                         Eigen::Vector3d point;
                         target.closest(q, point, normal);
                         return (q - point).squaredNorm();
                     });
}

// Target points above the posed head (along the template's up, more than kHeadTop face radii above the nose tip and
// within as many of its axis) per target point within a face radius of the nose tip: none for a face, whose body if
// any is below it; many for a knee or a hand, which a low-poly face resembles as much (MakeHuman in the sweep).
double aboveOf(const SearchTemplate& face, const SearchTarget& target, const Similarity& pose) {
    if (face.up.isZero()) return 0.0;
    const Eigen::Vector3d nose = pose.apply(face.nose);
    const Eigen::Vector3d up = pose.rotation * face.up;
    const double r = pose.scale * face.radius, top = kHeadTop * r;
    std::size_t near = 0, above = 0;
    const Positions& points = target.coarsePoints();
    for (Eigen::Index j = 0; j < points.rows(); ++j) {
        const Eigen::Vector3d d = points.row(j).transpose() - nose;
        const double h = d.dot(up);
        if (d.squaredNorm() <= r * r) ++near;
        if (h > top && (d - h * up).squaredNorm() <= top * top) ++above;
    }
    return static_cast<double>(above) / static_cast<double>(std::max<std::size_t>(near, 1));
}

// Trimmed similarity ICP from `pose`: nearest target points of the first kIcpSamples samples, pairs farther than
// 2.5 median distances or with disagreeing normals dropped, Umeyama on the rest.
Similarity refine(const SearchTemplate& face, const SearchTarget& target, Similarity pose) {
    const std::size_t count = std::min<std::size_t>(kIcpSamples, static_cast<std::size_t>(face.samples.rows()));
    std::vector<double> distance(count);
    std::vector<std::uint32_t> match(count);
    std::vector<Eigen::Vector3d> foot(count);
    std::vector<char> agree(count);
    for (int it = 0; it < kIcpIterations; ++it) {
        for (std::size_t i = 0; i < count; ++i) {
            const auto r = static_cast<Eigen::Index>(i);
            const Eigen::Vector3d q = pose.apply(Eigen::Vector3d(face.samples.row(r).transpose()));
            const auto [j, d2] = target.tree().nearest(q);
            match[i] = j;
            foot[i] = target.foot(q, j);
            distance[i] = std::sqrt(d2);
            const Eigen::Vector3d n = pose.rotation * face.normals.row(r).transpose();
            agree[i] = std::abs(n.dot(target.normals().row(j).transpose())) >= kMinNormalCos ? 1 : 0;
        }
        std::vector<double> sorted = distance;
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(count / 2), sorted.end());
        const double limit = std::max(2.5 * sorted[count / 2], 0.005 * pose.scale * face.diagonal);
        std::vector<Eigen::Index> kept;
        for (std::size_t i = 0; i < count; ++i) {
            if (agree[i] && distance[i] <= limit) kept.push_back(static_cast<Eigen::Index>(i));
        }
        if (kept.size() < 12) break;
        Positions from(static_cast<Eigen::Index>(kept.size()), 3), to(static_cast<Eigen::Index>(kept.size()), 3);
        for (std::size_t k = 0; k < kept.size(); ++k) {
            from.row(static_cast<Eigen::Index>(k)) = face.samples.row(kept[k]);
            to.row(static_cast<Eigen::Index>(k)) = foot[static_cast<std::size_t>(kept[k])].transpose();
        }
        try {
            pose = umeyama(from, to);
        } catch (const InvalidInput&) {
            break; // collinear pairs: keep the last pose
        }
    }
    return pose;
}

// The best finalist (when it covers settings.polishFrom of the template) refined again from itself turned by kPolishDegrees about each of its axes, both ways; the best
// of those replaces it while one scores lower (kPolishRounds at most). The refinement from a hypothesis 15-20 degrees
// off can stop 30-40 degrees off on a low-poly face in a body's cloud (MakeHuman in the sweep, landmarks 4-6 cm off).
void polish(const SearchTemplate& face, const SearchTarget& target, std::vector<ScoredPose>& finalists,
            const PoseSearchSettings& settings) {
    // Only a pose that is a face already: polished, the back of a head went from 34 to 46 % (refused below 50).
    if (finalists.empty() || !finalists.front().headClear() || finalists.front().coverage < settings.polishFrom) return;
    for (int round = 0; round < kPolishRounds; ++round) {
        const ScoredPose& best = finalists.front();
        std::vector<ScoredPose> turned(6);
        parallelFor(
            turned.size(),
            [&](std::size_t begin, std::size_t end) {
                for (std::size_t k = begin; k < end; ++k) {
                    const double angle = (k % 2 == 0 ? 1.0 : -1.0) * kPolishDegrees * std::numbers::pi / 180.0;
                    const Eigen::Vector3d axis = best.pose.rotation.col(static_cast<Eigen::Index>(k / 2));
                    Similarity start = best.pose;
                    const Eigen::Vector3d nose = best.pose.apply(face.nose);
                    start.rotation = Eigen::AngleAxisd(angle, axis).toRotationMatrix() * best.pose.rotation;
                    start.translation = nose - start.scale * (start.rotation * face.nose); // turned about the nose
                    const Similarity pose = refine(face, target, start);
                    turned[k] = fineScore(face, target, pose, kFineTolerance * pose.scale * face.diagonal);
                    turned[k].above = aboveOf(face, target, pose);
                    turned[k].hypothesis = best.hypothesis;
                }
            },
            1, settings.threads);
        const auto better = std::min_element(turned.begin(), turned.end(),
                                             [](const auto& a, const auto& b) { return a.mismatch < b.mismatch; });
        if (!(better->mismatch < best.mismatch) || !better->headClear()) return;
        finalists.front() = *better;
    }
}

// `count` points spread over a mesh's surface by area, deterministically (stratified along the triangles' cumulative
// area, barycentrics from the R2 low-discrepancy sequence), with their triangles' unit normals. A coarse mesh
// (MediaPipe's 468 vertices) has its vertices a centimetre apart: the surface, not the vertices, is what a pose
// must lie on.
double surfaceSamples(const Mesh& mesh, std::size_t count, Positions& points, Positions& normals) {
    const std::vector<Triangle> tris = mesh.triangles();
    std::vector<double> cumulative(tris.size());
    std::vector<Eigen::Vector3d> normal(tris.size());
    double total = 0.0;
    for (std::size_t t = 0; t < tris.size(); ++t) {
        const Eigen::Vector3d a = mesh.positions.row(tris[t][0]), b = mesh.positions.row(tris[t][1]),
                              c = mesh.positions.row(tris[t][2]);
        const Eigen::Vector3d cross = (b - a).cross(c - a);
        total += 0.5 * cross.norm();
        cumulative[t] = total;
        normal[t] = cross.norm() > 0.0 ? Eigen::Vector3d(cross.normalized()) : Eigen::Vector3d::Zero();
    }
    if (!(total > 0.0)) throw InvalidInput("landmark search: the target mesh has no area");
    points.resize(static_cast<Eigen::Index>(count), 3);
    normals.resize(static_cast<Eigen::Index>(count), 3);
    constexpr double g = 1.32471795724474602596; // the plastic number: R2 = frac(i / g, i / g^2)
    std::size_t t = 0;
    for (std::size_t i = 0; i < count; ++i) {
        const double at = (static_cast<double>(i) + 0.5) / static_cast<double>(count) * total;
        while (t + 1 < tris.size() && cumulative[t] < at) ++t;
        double u = std::fmod(0.5 + static_cast<double>(i) / g, 1.0),
               v = std::fmod(0.5 + static_cast<double>(i) / (g * g), 1.0);
        if (u + v > 1.0) {
            u = 1.0 - u;
            v = 1.0 - v;
        }
        const Eigen::Vector3d a = mesh.positions.row(tris[t][0]), b = mesh.positions.row(tris[t][1]),
                              c = mesh.positions.row(tris[t][2]);
        points.row(static_cast<Eigen::Index>(i)) = (a + u * (b - a) + v * (c - a)).transpose();
        normals.row(static_cast<Eigen::Index>(i)) = normal[t].transpose();
    }
    return total;
}

struct Anchor {
    std::uint32_t point = 0;
    Eigen::Vector3d forward = Eigen::Vector3d::UnitZ(); // the mean normal around it (a faceted nose tip's own
                                                        // normal is off the face's forward by up to 40 degrees)
};

// Candidate nose tips: the points that stand out most from the mean of their neighbours within `radius`, along
// their normal, at least `radius` apart.
std::vector<Anchor> protrusions(const SearchTarget& target, double radius, std::size_t keep, unsigned threads) {
    const auto n = static_cast<std::size_t>(target.points().rows());
    const double spacing = kCandidateSpacing * radius;
    const double stride =
        std::clamp(spacing * spacing / std::max(target.pointArea(), 1e-300), 1.0, static_cast<double>(n));
    std::vector<std::uint32_t> candidates;
    for (std::size_t i = 0; i < n; i += static_cast<std::size_t>(stride))
        candidates.push_back(static_cast<std::uint32_t>(i));
    std::vector<double> height(candidates.size(), -std::numeric_limits<double>::infinity());
    std::vector<Eigen::Vector3d> forward(candidates.size(), Eigen::Vector3d::UnitZ());
    parallelFor(
        candidates.size(),
        [&](std::size_t begin, std::size_t end) {
            std::vector<std::pair<std::uint32_t, double>> near;
            for (std::size_t k = begin; k < end; ++k) {
                const Eigen::Vector3d p = target.points().row(candidates[k]).transpose();
                target.tree().radius(p, radius, near);
                if (near.size() < 8) continue;
                Eigen::Vector3d mean = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
                const Eigen::Vector3d own = target.normals().row(candidates[k]).transpose();
                for (const auto& [j, d2] : near) {
                    mean += target.points().row(j).transpose();
                    const Eigen::Vector3d nj = target.normals().row(j).transpose();
                    normal += nj.dot(own) < 0.0 ? Eigen::Vector3d(-nj) : nj;
                }
                mean /= static_cast<double>(near.size());
                height[k] = (p - mean).dot(own);
                if (normal.norm() > 0.0) forward[k] = normal.normalized();
            }
        },
        256, threads);
    std::vector<std::size_t> order(candidates.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return height[a] > height[b]; });
    std::vector<Anchor> kept;
    for (std::size_t k : order) {
        if (!(height[k] > 0.0) || kept.size() == keep) break;
        const Eigen::Vector3d p = target.points().row(candidates[k]).transpose();
        const bool apart = std::all_of(kept.begin(), kept.end(), [&](const Anchor& a) {
            return (target.points().row(a.point).transpose() - p).norm() >= radius;
        });
        if (apart) kept.push_back({candidates[k], forward[k]});
    }
    return kept;
}

// Unit vectors perpendicular to `d`.
void basisAround(const Eigen::Vector3d& d, Eigen::Vector3d& u, Eigen::Vector3d& v) {
    const Eigen::Vector3d helper = std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
    u = d.cross(helper).normalized();
    v = d.cross(u);
}

std::vector<Hypothesis> hypotheses(const SearchTemplate& face, const SearchTarget& target,
                                   const PoseSearchSettings& settings) {
    std::vector<Anchor> anchors;
    for (double share : kProtrusionRadii) {
        for (const Anchor& a : protrusions(target, share * target.diagonal(), settings.anchors, settings.threads)) {
            if (std::none_of(anchors.begin(), anchors.end(), [&](const Anchor& b) { return b.point == a.point; }))
                anchors.push_back(a);
        }
    }
    const double spread = kForwardSpreadDegrees * std::numbers::pi / 180.0;
    std::vector<Hypothesis> out;
    for (const Anchor& anchor : anchors) {
        const std::uint32_t a = anchor.point;
        const Eigen::Vector3d normal = anchor.forward;
        Eigen::Vector3d u, v;
        basisAround(normal, u, v);
        std::vector<Eigen::Vector3d> forwards{normal};
        for (int k = 0; k < 6; ++k) {
            const double phi = k * std::numbers::pi / 3.0;
            forwards.push_back(
                (std::cos(spread) * normal + std::sin(spread) * (std::cos(phi) * u + std::sin(phi) * v)).normalized());
        }
        for (const Eigen::Vector3d& f : forwards) {
            const Eigen::Matrix3d align = Eigen::Quaterniond::FromTwoVectors(face.forward, f).toRotationMatrix();
            for (int roll = 0; roll < settings.rolls; ++roll) {
                const double angle = 2.0 * std::numbers::pi * roll / settings.rolls;
                const Eigen::Matrix3d rotation = Eigen::AngleAxisd(angle, f).toRotationMatrix() * align;
                for (double share : kScaleShares) {
                    out.push_back(
                        {rotation, target.points().row(a).transpose(), share * target.diagonal() / face.diagonal});
                }
            }
        }
    }
    return out;
}

} // namespace

SearchTemplate searchTemplate(const Positions& positions, std::span<const Triangle> triangles, std::uint32_t nose,
                              std::span<const std::uint32_t> landmarks, std::size_t samples,
                              const Eigen::Vector3d& up) {
    const auto n = static_cast<std::size_t>(positions.rows());
    SearchTemplate face;
    const Positions normals = vertexNormals(positions, triangles);
    face.nose = positions.row(nose).transpose();
    face.diagonal = boundsOf(positions).diagonal();
    // Forward: the mean normal around the nose (its sides cancel; cheeks and forehead face forward).
    Eigen::Vector3d forward = Eigen::Vector3d::Zero();
    for (std::size_t v = 0; v < n; ++v) {
        const auto r = static_cast<Eigen::Index>(v);
        if ((positions.row(r).transpose() - face.nose).norm() < 0.25 * face.diagonal) forward += normals.row(r);
    }
    if (forward.norm() == 0.0) throw InvalidInput("landmark search: the template has no normals around its nose tip");
    face.forward = forward.normalized();
    const Eigen::Vector3d across = up - up.dot(face.forward) * face.forward;
    if (across.norm() > 1e-9 * std::max(1.0, up.norm())) face.up = across.normalized();
    for (std::size_t v = 0; v < n; ++v)
        face.radius =
            std::max(face.radius, (positions.row(static_cast<Eigen::Index>(v)).transpose() - face.nose).norm());
    // Farthest-point order from the nose tip; ties to the lowest index.
    std::vector<double> distance(n, std::numeric_limits<double>::infinity());
    std::vector<std::uint32_t> picked;
    std::uint32_t next = nose;
    samples = std::min(samples, n);
    while (picked.size() < samples) {
        picked.push_back(next);
        const Eigen::Vector3d p = positions.row(next).transpose();
        double farthest = -1.0;
        for (std::size_t v = 0; v < n; ++v) {
            distance[v] = std::min(distance[v], (positions.row(static_cast<Eigen::Index>(v)).transpose() - p).norm());
            if (distance[v] > farthest) {
                farthest = distance[v];
                next = static_cast<std::uint32_t>(v);
            }
        }
    }
    face.samples.resize(static_cast<Eigen::Index>(picked.size()), 3);
    face.normals.resize(static_cast<Eigen::Index>(picked.size()), 3);
    double reach = 0.0;
    for (std::uint32_t l : landmarks) reach = std::max(reach, (positions.row(l).transpose() - face.nose).norm());
    face.feature.assign(picked.size(), 0);
    for (std::size_t k = 0; k < picked.size(); ++k) {
        face.samples.row(static_cast<Eigen::Index>(k)) = positions.row(picked[k]);
        face.normals.row(static_cast<Eigen::Index>(k)) = normals.row(picked[k]);
        for (std::uint32_t l : landmarks) {
            if ((positions.row(picked[k]) - positions.row(l)).norm() <= kFeatureRadius * reach) face.feature[k] = 1;
        }
    }
    return face;
}

SearchTarget::SearchTarget(const Mesh& target, std::size_t maxPoints, unsigned threads) {
    double area = 0.0; // a mesh's; a cloud's is estimated from its spacing below
    if (target.isPointCloud()) {
        const auto n = static_cast<std::size_t>(target.positions.rows());
        const std::size_t stride = std::max<std::size_t>(1, (n + maxPoints - 1) / std::max<std::size_t>(maxPoints, 1));
        std::vector<std::size_t> picked;
        for (std::size_t i = 0; i < n; i += stride) picked.push_back(i);
        points_.resize(static_cast<Eigen::Index>(picked.size()), 3);
        for (std::size_t k = 0; k < picked.size(); ++k)
            points_.row(static_cast<Eigen::Index>(k)) = target.positions.row(picked[k]);
        normals_ = estimatePointNormals(points_, kCloudNormalNeighbours, threads);
    } else {
        area = surfaceSamples(target, maxPoints, points_, normals_);
        exact_ = std::make_unique<TriangleMeshQuery>(target.positions, target.triangles());
    }
    // Outward: flipped when they point inwards on the whole (a mesh wound the other way, a cloud's PCA signs).
    const Eigen::RowVector3d centroid = points_.colwise().mean();
    double outward = 0.0;
    for (Eigen::Index i = 0; i < points_.rows(); ++i) outward += (points_.row(i) - centroid).dot(normals_.row(i));
    if (outward < 0.0) normals_ = -normals_;
    tree_ = std::make_unique<KdTree3>(points_);
    diagonal_ = boundsOf(points_).diagonal();
    const auto n = static_cast<std::size_t>(points_.rows());
    const std::size_t coarseStride = std::max<std::size_t>(1, (n + kCoarsePoints - 1) / kCoarsePoints);
    coarsePoints_.resize(static_cast<Eigen::Index>((n + coarseStride - 1) / coarseStride), 3);
    coarseNormals_.resize(coarsePoints_.rows(), 3);
    for (Eigen::Index k = 0; k < coarsePoints_.rows(); ++k) {
        coarsePoints_.row(k) = points_.row(k * static_cast<Eigen::Index>(coarseStride));
        coarseNormals_.row(k) = normals_.row(k * static_cast<Eigen::Index>(coarseStride));
    }
    coarseTree_ = std::make_unique<KdTree3>(coarsePoints_);
    // The mean spacing of the samples (their surface area shared out, from the mean nearest-neighbour distance of
    // a stride of them), three of which a query may lie off its nearest sample along the surface.
    double sum = 0.0;
    std::size_t count = 0;
    const std::size_t stride = std::max<std::size_t>(1, static_cast<std::size_t>(points_.rows()) / 2000);
    for (Eigen::Index i = 0; i < points_.rows(); i += static_cast<Eigen::Index>(stride)) {
        std::uint32_t index[2];
        double d2[2];
        if (tree_->knn(points_.row(i).transpose(), 2, index, d2) == 2) {
            sum += std::sqrt(d2[1]);
            ++count;
        }
    }
    const double spacing = count == 0 ? 0.0 : sum / static_cast<double>(count);
    spacing2_ = 9.0 * spacing * spacing;
    // A random sample's share of the surface is about (2 x its mean nearest-neighbour distance)^2; a mesh's
    // stratified samples lie more evenly, closer to their share's side apart, so its own area is used.
    pointArea_ = area > 0.0 ? area / static_cast<double>(points_.rows()) : 4.0 * spacing * spacing;
}

void SearchTarget::closest(const Eigen::Vector3d& q, Eigen::Vector3d& point, Eigen::Vector3d& normal) const {
    if (exact_) {
        const SurfaceSample s = exact_->closest(q);
        point = s.point;
        normal = s.normal;
        return;
    }
    const std::uint32_t j = tree_->nearest(q).first;
    point = foot(q, j);
    normal = normals_.row(j).transpose();
}

Eigen::Vector3d SearchTarget::foot(const Eigen::Vector3d& q, std::uint32_t j) const {
    const Eigen::Vector3d p = points_.row(j).transpose(), n = normals_.row(j).transpose();
    return (q - p).squaredNorm() <= spacing2_ ? Eigen::Vector3d(q - (q - p).dot(n) * n) : p;
}

PoseSearchResult searchPoses(const SearchTemplate& face, const SearchTarget& target,
                             const PoseSearchSettings& settings) {
    const std::vector<Hypothesis> all = hypotheses(face, target, settings);
    std::vector<ScoredPose> coarse(all.size());
    parallelFor(
        all.size(),
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t h = begin; h < end; ++h) {
                const Similarity pose = poseOf(face, all[h]);
                coarse[h] = score(face, target, pose, kCoarseSamples, kCoarseTolerance * pose.scale * face.diagonal);
                coarse[h].hypothesis = h;
            }
        },
        512, settings.threads);
    std::vector<std::size_t> order(coarse.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return coarse[a].mismatch < coarse[b].mismatch; });
    // Scale between the coarse steps, scored at the tighter tolerance, for the best coarse hypotheses.
    order.resize(std::min(order.size(), kScaleRefined));
    parallelFor(
        order.size(),
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) {
                const std::size_t h = order[k];
                ScoredPose best;
                best.mismatch = std::numeric_limits<double>::infinity();
                for (double step : kScaleSteps) {
                    Hypothesis scaled = all[h];
                    scaled.scale *= step;
                    const Similarity pose = poseOf(face, scaled);
                    const ScoredPose s =
                        score(face, target, pose, kCoarseSamples, kScaleTolerance * pose.scale * face.diagonal);
                    if (s.mismatch < best.mismatch) best = s;
                }
                best.hypothesis = h;
                coarse[h] = best;
            }
        },
        16, settings.threads);
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return coarse[a].mismatch < coarse[b].mismatch; });
    // The finalists: the best hypotheses that are not near-copies of a better one.
    std::vector<std::size_t> finalists;
    for (std::size_t h : order) {
        if (finalists.size() == settings.finalists) break;
        const Similarity& p = coarse[h].pose;
        const bool distinct = std::all_of(finalists.begin(), finalists.end(), [&](std::size_t f) {
            const Similarity& q = coarse[f].pose;
            return rotationAngleDegrees(p.rotation, q.rotation) > 15.0 || std::abs(p.scale / q.scale - 1.0) > 0.2 ||
                   (p.translation - q.translation).norm() > 0.05 * q.scale * face.diagonal;
        });
        if (distinct) finalists.push_back(h);
    }
    PoseSearchResult result;
    result.hypotheses = all.size();
    result.finalists.resize(finalists.size());
    parallelFor(
        finalists.size(),
        [&](std::size_t begin, std::size_t end) {
            for (std::size_t k = begin; k < end; ++k) {
                const Similarity pose = refine(face, target, coarse[finalists[k]].pose);
                result.finalists[k] = fineScore(face, target, pose, kFineTolerance * pose.scale * face.diagonal);
                result.finalists[k].above = aboveOf(face, target, pose);
                result.finalists[k].hypothesis = finalists[k];
            }
        },
        1, settings.threads);
    std::stable_sort(result.finalists.begin(), result.finalists.end(), [](const ScoredPose& a, const ScoredPose& b) {
        // A pose with a body above its head ranks after every one without (ScoredPose::headClear).
        return a.headClear() != b.headClear() ? a.headClear() : a.mismatch < b.mismatch;
    });
    polish(face, target, result.finalists, settings);
    return result;
}

double rotationAngleDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    const double c = std::clamp(((a.transpose() * b).trace() - 1.0) / 2.0, -1.0, 1.0);
    return std::acos(c) * 180.0 / std::numbers::pi;
}

} // namespace facsmap::detail
