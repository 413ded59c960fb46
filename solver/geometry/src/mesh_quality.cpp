#include "facsmap/geometry/mesh_quality.hpp"

#include <Eigen/Geometry>

namespace facsmap {

TriangleShape triangleShape(const Positions& reference, const Positions& deformed, const Triangle& t,
                            double degenerateRatio) {
    auto normal = [&](const Positions& p) {
        const Eigen::Vector3d a = p.row(t[0]);
        return Eigen::Vector3d((Eigen::Vector3d(p.row(t[1])) - a).cross(Eigen::Vector3d(p.row(t[2])) - a));
    };
    const Eigen::Vector3d r = normal(reference);
    const Eigen::Vector3d d = normal(deformed);
    const double ra = r.norm();
    if (!(ra > 0.0) || d.norm() < degenerateRatio * ra) {
        return TriangleShape::Degenerate;
    }
    return r.dot(d) < 0.0 ? TriangleShape::Flipped : TriangleShape::Kept;
}

TriangleQuality triangleQuality(const Positions& reference, const Positions& deformed,
                                std::span<const Triangle> triangles, double degenerateRatio) {
    TriangleQuality q;
    q.triangles = triangles.size();
    for (const Triangle& t : triangles) {
        const TriangleShape shape = triangleShape(reference, deformed, t, degenerateRatio);
        q.degenerate += shape == TriangleShape::Degenerate ? 1 : 0;
        q.flipped += shape == TriangleShape::Flipped ? 1 : 0;
    }
    return q;
}

} // namespace facsmap
