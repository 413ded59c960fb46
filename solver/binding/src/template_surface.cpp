#include "template_surface.hpp"

#include "facsmap/geometry/point_normals.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <map>

namespace facsmap::detail {
namespace {

double smoothstep(double edge0, double edge1, double x) {
    if (edge1 <= edge0) return x < edge0 ? 0.0 : 1.0;
    const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

} // namespace

TemplateSurface::TemplateSurface(const Mesh& conformedTemplate, const Falloff& falloff)
    : x_(conformedTemplate.positions), tris_(conformedTemplate.triangles()), normals_(vertexNormals(x_, tris_)),
      diagonal_(boundsOf(x_).diagonal()), tree_(x_), falloff_(falloff) {
    const auto n = static_cast<std::size_t>(x_.rows());
    start_.assign(n + 1, 0);
    for (const Triangle& t : tris_)
        for (std::uint32_t v : t) ++start_[v + 1];
    for (std::size_t v = 0; v < n; ++v) start_[v + 1] += start_[v];
    incident_.resize(start_.back());
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t t = 0; t < tris_.size(); ++t)
        for (std::uint32_t v : tris_[t]) incident_[fill[v]++] = static_cast<std::uint32_t>(t);
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUse;
    for (const Triangle& t : tris_) {
        for (int e = 0; e < 3; ++e) ++edgeUse[std::minmax(t[e], t[(e + 1) % 3])];
    }
    // borderEdge_[t][k]: the edge opposite corner k of triangle t lies on the border.
    borderEdge_.resize(tris_.size());
    for (std::size_t t = 0; t < tris_.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            borderEdge_[t][k] = edgeUse[std::minmax(tris_[t][(k + 1) % 3], tris_[t][(k + 2) % 3])] == 1;
        }
    }
    neighbourStart_.assign(n + 1, 0);
    for (const auto& [edge, use] : edgeUse) {
        ++neighbourStart_[edge.first + 1];
        ++neighbourStart_[edge.second + 1];
    }
    for (std::size_t v = 0; v < n; ++v) neighbourStart_[v + 1] += neighbourStart_[v];
    neighbours_.resize(neighbourStart_.back());
    std::vector<std::uint32_t> next(neighbourStart_.begin(), neighbourStart_.end() - 1);
    for (const auto& [edge, use] : edgeUse) {
        neighbours_[next[edge.first]++] = edge.second;
        neighbours_[next[edge.second]++] = edge.first;
    }
}

BoundPoint TemplateSurface::bind(const Eigen::Vector3d& p, std::uint32_t triangle, const Eigen::Vector2d& bary,
                                 double best) const {
    const Triangle& t = tris_[triangle];
    const Eigen::Vector3d a = x_.row(t[0]), b = x_.row(t[1]), c = x_.row(t[2]);
    const Eigen::Vector3d na = normals_.row(t[0]), nb = normals_.row(t[1]), nc = normals_.row(t[2]);
    const double closest = std::sqrt(best);
    const bool onBorder = (bary[0] + bary[1] >= 1.0 - 1e-9 && borderEdge_[triangle][0]) ||
                          (bary[0] <= 1e-9 && borderEdge_[triangle][1]) ||
                          (bary[1] <= 1e-9 && borderEdge_[triangle][2]);

    // Newton on F(b1, b2, d) = b0 a + b1 b + b2 c + d m(b) - p with m the normalised interpolated normal.
    auto evaluate = [&](const Eigen::Vector3d& u, Eigen::Vector3d& f, Eigen::Matrix3d* jacobian) {
        const Eigen::Vector3d m = (1 - u[0] - u[1]) * na + u[0] * nb + u[1] * nc;
        const double length = m.norm();
        const Eigen::Vector3d mh = m / length;
        f = a + u[0] * (b - a) + u[1] * (c - a) + u[2] * mh - p;
        if (jacobian != nullptr) {
            const Eigen::Matrix3d project = (Eigen::Matrix3d::Identity() - mh * mh.transpose()) / length;
            jacobian->col(0) = (b - a) + u[2] * project * (nb - na);
            jacobian->col(1) = (c - a) + u[2] * project * (nc - na);
            jacobian->col(2) = mh;
        }
        return length > 1e-12;
    };
    Eigen::Vector3d u(bary[0], bary[1], 0.0);
    Eigen::Vector3d f;
    if (evaluate(u, f, nullptr)) {
        const Eigen::Vector3d m = ((1 - u[0] - u[1]) * na + u[0] * nb + u[1] * nc).normalized();
        u[2] = (p - (a + u[0] * (b - a) + u[1] * (c - a))).dot(m);
    }
    Eigen::Vector3d refined = u;
    bool converged = false;
    for (int iteration = 0; iteration < 8; ++iteration) {
        Eigen::Matrix3d jacobian;
        if (!evaluate(refined, f, &jacobian)) break;
        if (f.norm() <= 1e-9 * diagonal_) {
            converged = true;
            break;
        }
        const Eigen::FullPivLU<Eigen::Matrix3d> lu(jacobian);
        if (!lu.isInvertible()) break;
        refined -= lu.solve(f);
    }
    // Only accept a solution that stays on (or just beside) the closest triangle; buildPlaybackRig moves
    // the small excursions onto the triangle for quantisation.
    const bool inside = refined[0] >= -0.05 && refined[1] >= -0.05 && refined[0] + refined[1] <= 1.05;
    if (converged && inside && refined.allFinite()) {
        u = refined;
    }
    BoundPoint bound;
    bound.triangle = triangle;
    bound.b1 = static_cast<float>(u[0]);
    bound.b2 = static_cast<float>(u[1]);
    bound.offset = static_cast<float>(u[2]);
    double weight = 1.0 - smoothstep(falloff_.fadeStart * diagonal_, falloff_.fadeEnd * diagonal_, closest);
    if (onBorder && closest > 1e-9 * diagonal_) {
        // How far the point lies beyond the border: its distance from the border within the triangle's plane.
        // (Its full distance would make the weight jump where a point off the surface by some offset passes
        // the border: from 1 just inside to the fade of that offset just outside, a spike at the mouth corners
        // of a closed-lip target.)
        const Eigen::Vector3d cross = (b - a).cross(c - a);
        const Eigen::Vector3d away = p - (a + bary[0] * (b - a) + bary[1] * (c - a));
        double beyond = closest; // a degenerate triangle has no plane
        if (cross.norm() > 0.0) {
            const Eigen::Vector3d normal = cross.normalized();
            beyond = (away - away.dot(normal) * normal).norm();
        }
        weight = std::min(weight, 1.0 - smoothstep(0.0, falloff_.boundaryFadeEnd * diagonal_, beyond));
    }
    bound.weight = static_cast<float>(weight);
    return bound;
}

} // namespace facsmap::detail
