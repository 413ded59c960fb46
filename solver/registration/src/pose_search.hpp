#pragma once
// Private: the global pose search of landmark_search.hpp. The template face is placed on the target by hypotheses
// (a nose-tip candidate of the target, a forward direction near that point's normal, a roll about it, a scale), each
// scored on a few template samples; the best few are refined by a trimmed similarity ICP and scored again on more.

#include "facsmap/core/mesh.hpp"
#include "facsmap/geometry/surface_query.hpp"
#include "facsmap/registration/rigid_registration.hpp"

#include "facsmap/geometry/detail/kd_tree.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace facsmap::detail {

// The template side: samples of its region in farthest-point order from the nose tip (any prefix is spread over the
// whole face), their unit normals, the nose tip, the face's forward direction and its bounding-box diagonal.
struct SearchTemplate {
    double radius = 0.0;                          // the farthest region vertex from the nose tip
    Eigen::Vector3d up = Eigen::Vector3d::Zero(); // chin to eyes, across `forward`; zero when the landmarks lack them
    Positions samples;
    Positions normals;
    std::vector<char> feature; // per sample: near a landmark (eyes, nose, mouth, chin)
    Eigen::Vector3d nose = Eigen::Vector3d::Zero();
    Eigen::Vector3d forward = Eigen::Vector3d::UnitZ();
    double diagonal = 0.0;
};

// `positions` / `triangles`: the template region; `nose`: its nose-tip vertex; `landmarks`: the vertices of all its
// landmarks (the samples within a fifth of the farthest one's distance from the nose are features).
// `up`: the template's chin-to-eyes direction (zero: unknown).
SearchTemplate searchTemplate(const Positions& positions, std::span<const Triangle> triangles, std::uint32_t nose,
                              std::span<const std::uint32_t> landmarks, std::size_t samples,
                              const Eigen::Vector3d& up = Eigen::Vector3d::Zero());

// The target side: at most `maxPoints` of its points (a stride subsample), their outward unit normals, a k-d tree.
class SearchTarget {
  public:
    SearchTarget(const Mesh& target, std::size_t maxPoints, unsigned threads);
    SearchTarget(const SearchTarget&) = delete;
    SearchTarget& operator=(const SearchTarget&) = delete;

    const Positions& points() const noexcept { return points_; }
    const Positions& normals() const noexcept { return normals_; }
    const KdTree3& tree() const noexcept { return *tree_; }
    // A quarter-size subset (at most kCoarsePoints) with its own tree, for the many coarse scores: their tolerance
    // is a few times its spacing.
    const Positions& coarseNormals() const noexcept { return coarseNormals_; }
    const KdTree3& coarseTree() const noexcept { return *coarseTree_; }
    const Positions& coarsePoints() const noexcept { return coarsePoints_; }
    // The foot of q on the surface at point j: on its tangent plane within three sample spacings (a sparse sampling
    // of a big target, a body, leaves a face's points a centimetre apart), else the point itself.
    Eigen::Vector3d foot(const Eigen::Vector3d& q, std::uint32_t j) const;
    // The closest point of the target's surface to q and the unsigned normal there: exact on a mesh (the samples of
    // a whole body leave a low-poly face too few of them to tell an upright face from an upside-down one), the foot
    // at the nearest sample on a cloud.
    void closest(const Eigen::Vector3d& q, Eigen::Vector3d& point, Eigen::Vector3d& normal) const;
    double diagonal() const noexcept { return diagonal_; }
    // The surface area per point.
    double pointArea() const noexcept { return pointArea_; }
    // A mesh's exact closest-point structure over the whole target (null for a cloud), for the refinement's conform.
    const TriangleMeshQuery* meshQuery() const noexcept { return exact_.get(); }

  private:
    Positions points_;
    Positions normals_;
    std::unique_ptr<KdTree3> tree_;
    Positions coarsePoints_;
    Positions coarseNormals_;
    std::unique_ptr<KdTree3> coarseTree_;
    std::unique_ptr<TriangleMeshQuery> exact_; // meshes
    double diagonal_ = 0.0;
    double pointArea_ = 0.0;
    double spacing2_ = 0.0;
};

struct ScoredPose {
    Similarity pose;
    double mismatch = 1.0; // mean truncated squared distance over the tolerance squared (0 on the surface, 1 off)
    double above = 0.0;    // target points above the posed head per point around the face (finalists only)
    // Nothing much above the head (a face, with its body if any below it, not a knee or a hand).
    bool headClear() const noexcept { return above <= 0.5; }
    double coverage = 0.0;        // share of the samples within the tolerance, normals agreeing
    double featureCoverage = 0.0; // the same over the feature samples
    std::size_t hypothesis = 0;
};

struct PoseSearchSettings {
    std::size_t anchors = 24; // per protrusion radius
    int rolls = 12;
    std::size_t finalists = 24;
    unsigned threads = 0;
    double polishFrom = 0.5; // the best pose is polished when it covers this share (the refusal's minimum)
};

struct PoseSearchResult {
    std::vector<ScoredPose> finalists; // refined, best first
    std::size_t hypotheses = 0;
};

PoseSearchResult searchPoses(const SearchTemplate& face, const SearchTarget& target,
                             const PoseSearchSettings& settings);

// The angle in degrees between two rotations.
double rotationAngleDegrees(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

} // namespace facsmap::detail
