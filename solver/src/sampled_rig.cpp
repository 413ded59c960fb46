#include "facsmap/solver/sampled_rig.hpp"

#include "facsmap/solver/error.hpp"
#include "facsmap/solver/point_normals.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

namespace facsmap {
namespace {

// Uniform in [0, 1) from the raw engine output (std distributions differ between standard libraries).
double unit(std::mt19937_64& rng) {
    return static_cast<double>(rng() >> 11) * (1.0 / 9007199254740992.0);
}

} // namespace

Rig makeSampledRig(const Mesh& templateMesh, std::span<const std::string> shapeNames,
                   std::span<const Positions> shapeDisplacements, std::span<const ActionUnit> actionUnits,
                   const SampledRigOptions& options) {
    if (templateMesh.isPointCloud()) {
        throw InvalidInput("makeSampledRig: the template has no faces");
    }
    if (shapeNames.size() != shapeDisplacements.size()) {
        throw InvalidInput("makeSampledRig: shape names and displacement sets differ in count");
    }
    for (const Positions& d : shapeDisplacements) {
        if (d.rows() != templateMesh.positions.rows()) {
            throw InvalidInput("makeSampledRig: a displacement set does not match the template's vertex count");
        }
    }
    const auto inUnit = [](double f) { return f >= 0.0 && f <= 1.0; };
    if (!inUnit(options.fadedFraction) || !inUnit(options.staticFraction) || options.densePoints == 0) {
        throw InvalidInput("makeSampledRig: fractions must lie in [0, 1] and densePoints be positive");
    }
    const Positions& x = templateMesh.positions;
    const std::vector<Triangle> triangles = templateMesh.triangles();
    const Positions normals = vertexNormals(x, triangles);

    std::vector<double> cumulativeArea(triangles.size());
    double area = 0.0, edges = 0.0;
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        const Eigen::Vector3d a = x.row(triangles[t][0]), b = x.row(triangles[t][1]), c = x.row(triangles[t][2]);
        area += 0.5 * (b - a).cross(c - a).norm();
        edges += (b - a).norm() + (c - b).norm() + (a - c).norm();
        cumulativeArea[t] = area;
    }
    if (!(area > 0.0)) {
        throw InvalidInput("makeSampledRig: the template has no area");
    }
    const double maxOffset = options.maxOffset * edges / (3.0 * static_cast<double>(triangles.size()));

    Rig rig;
    rig.templateNeutral = x;
    rig.binding.templateTriangles = triangles;
    rig.shapeNames.assign(shapeNames.begin(), shapeNames.end());
    rig.shapeDisplacements.assign(shapeDisplacements.begin(), shapeDisplacements.end());
    rig.actionUnits.assign(actionUnits.begin(), actionUnits.end());
    rig.target.positions.resize(static_cast<Eigen::Index>(options.densePoints), 3);
    rig.binding.points.resize(options.densePoints);

    std::mt19937_64 rng(options.seed);
    bool staticRun = false;
    for (std::size_t i = 0; i < options.densePoints; ++i) {
        if (options.staticRun > 0 && i % options.staticRun == 0) {
            staticRun = unit(rng) < options.staticFraction;
        }
        const double pick = unit(rng) * area;
        const auto t = static_cast<std::size_t>(
            std::min<std::ptrdiff_t>(std::lower_bound(cumulativeArea.begin(), cumulativeArea.end(), pick) -
                                         cumulativeArea.begin(),
                                     static_cast<std::ptrdiff_t>(triangles.size() - 1)));
        // Uniform on the triangle: the square-root fold.
        const double r1 = std::sqrt(unit(rng)), r2 = unit(rng);
        BoundPoint& b = rig.binding.points[i];
        b.triangle = static_cast<std::uint32_t>(t);
        b.b1 = static_cast<float>(r1 * (1.0 - r2));
        b.b2 = static_cast<float>(r1 * r2);
        b.offset = static_cast<float>((2.0 * unit(rng) - 1.0) * maxOffset);
        const double faded = unit(rng);
        b.weight = staticRun ? 0.0f : (faded < options.fadedFraction ? static_cast<float>(unit(rng)) : 1.0f);
        // The rest position is the binding's own q(0) with the binding's float values, so the binding is exact.
        const double b1 = b.b1, b2 = b.b2, b0 = 1.0 - b1 - b2;
        const Triangle& tri = triangles[t];
        const Eigen::Vector3d n =
            b0 * normals.row(tri[0]) + b1 * normals.row(tri[1]) + b2 * normals.row(tri[2]);
        const Eigen::Vector3d m = n.norm() > 0.0 ? Eigen::Vector3d(n.normalized()) : Eigen::Vector3d::Zero();
        const Eigen::Vector3d q = b0 * x.row(tri[0]).transpose() + b1 * x.row(tri[1]).transpose() +
                                  b2 * x.row(tri[2]).transpose() + double{b.offset} * m;
        rig.target.positions.row(static_cast<Eigen::Index>(i)) = q.transpose();
    }
    return rig;
}

} // namespace facsmap
