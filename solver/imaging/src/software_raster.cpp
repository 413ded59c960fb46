#include "facsmap/imaging/software_raster.hpp"

#include "facsmap/core/error.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace facsmap {

Eigen::Vector3d OrthographicCamera::project(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d v = rotation * (p - centre);
    return {0.5 * width + scale * v.x(), 0.5 * height - scale * v.y(), v.z()};
}

Eigen::Matrix3d viewRotation(double yawDegrees, double pitchDegrees) {
    constexpr double kDeg = 3.14159265358979323846 / 180.0;
    // Rotating the camera by +yaw about Y is rotating the world by -yaw in the camera's frame.
    const Eigen::Matrix3d yaw = Eigen::AngleAxisd(-yawDegrees * kDeg, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const Eigen::Matrix3d pitch = Eigen::AngleAxisd(pitchDegrees * kDeg, Eigen::Vector3d::UnitX()).toRotationMatrix();
    return pitch * yaw;
}

OrthographicCamera frameOrthographic(const Positions& positions, std::span<const std::uint32_t> subset,
                                     const Eigen::Matrix3d& rotation, std::uint32_t width, std::uint32_t height,
                                     double margin) {
    if (positions.rows() == 0) {
        throw InvalidInput("frameOrthographic: no positions");
    }
    if (width == 0 || height == 0) {
        throw InvalidInput("frameOrthographic: an image side is 0");
    }
    if (!(margin >= 0.0 && margin <= 0.45)) {
        throw InvalidInput("frameOrthographic: margin " + std::to_string(margin) + " outside [0, 0.45]");
    }
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    auto add = [&](Eigen::Index i) {
        if (i >= positions.rows()) {
            throw InvalidInput("frameOrthographic: subset vertex " + std::to_string(i) + " out of range");
        }
        const Eigen::Vector3d v = rotation * positions.row(i).transpose();
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
    };
    if (subset.empty()) {
        for (Eigen::Index i = 0; i < positions.rows(); ++i) {
            add(i);
        }
    } else {
        for (std::uint32_t i : subset) {
            add(static_cast<Eigen::Index>(i));
        }
    }
    OrthographicCamera camera;
    camera.rotation = rotation;
    camera.width = width;
    camera.height = height;
    camera.centre = rotation.transpose() * (0.5 * (lo + hi));
    const double w = std::max(hi.x() - lo.x(), 1e-12);
    const double h = std::max(hi.y() - lo.y(), 1e-12);
    const double usable = 1.0 - 2.0 * margin;
    camera.scale = std::min(usable * width / w, usable * height / h);
    return camera;
}

RasterImage rasterize(const Positions& positions, std::span<const Triangle> triangles, std::span<const Rgba8> colours,
                      const OrthographicCamera& camera, Rgba8 background) {
    if (colours.size() != static_cast<std::size_t>(positions.rows())) {
        throw InvalidInput("rasterize: " + std::to_string(colours.size()) + " colours for " +
                           std::to_string(positions.rows()) + " vertices");
    }
    RasterImage out;
    out.image = Image(camera.width, camera.height, background);
    out.depth.assign(static_cast<std::size_t>(camera.width) * camera.height, -std::numeric_limits<float>::infinity());
    const auto n = static_cast<std::uint32_t>(positions.rows());
    std::vector<Eigen::Vector3d> projected(n);
    for (std::uint32_t i = 0; i < n; ++i) {
        projected[i] = camera.project(positions.row(i).transpose());
    }
    const Eigen::Vector3d towardsViewer = camera.rotation.transpose() * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d light = (camera.rotation.transpose() * Eigen::Vector3d(-0.3, 0.4, 1.0)).normalized();
    for (const Triangle& t : triangles) {
        if (t[0] >= n || t[1] >= n || t[2] >= n) {
            throw InvalidInput("rasterize: a triangle refers to a vertex out of range");
        }
        const Eigen::Vector3d& a = projected[t[0]];
        const Eigen::Vector3d& b = projected[t[1]];
        const Eigen::Vector3d& c = projected[t[2]];
        // Flat (per-triangle) shading: the face normal in world space, two-sided so open meshes look solid.
        const Eigen::Vector3d e1 = positions.row(t[1]) - positions.row(t[0]);
        const Eigen::Vector3d e2 = positions.row(t[2]) - positions.row(t[0]);
        Eigen::Vector3d normal = e1.cross(e2);
        const double len = normal.norm();
        if (!(len > 0.0)) {
            continue;
        }
        normal /= len;
        if (normal.dot(towardsViewer) < 0.0) {
            normal = -normal;
        }
        const double shade = 0.25 + 0.75 * std::max(0.0, normal.dot(light));
        const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
        if (std::abs(area) < 1e-12) {
            continue;
        }
        const auto x0 = static_cast<std::int64_t>(std::max(0.0, std::floor(std::min({a.x(), b.x(), c.x()}))));
        const auto y0 = static_cast<std::int64_t>(std::max(0.0, std::floor(std::min({a.y(), b.y(), c.y()}))));
        const auto x1 =
            static_cast<std::int64_t>(std::min<double>(camera.width - 1.0, std::ceil(std::max({a.x(), b.x(), c.x()}))));
        const auto y1 = static_cast<std::int64_t>(
            std::min<double>(camera.height - 1.0, std::ceil(std::max({a.y(), b.y(), c.y()}))));
        const Rgba8 ca = colours[t[0]];
        const Rgba8 cb = colours[t[1]];
        const Rgba8 cc = colours[t[2]];
        for (std::int64_t y = y0; y <= y1; ++y) {
            for (std::int64_t x = x0; x <= x1; ++x) {
                const double px = static_cast<double>(x) + 0.5;
                const double py = static_cast<double>(y) + 0.5;
                const double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
                const double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
                const double w2 = 1.0 - w0 - w1;
                if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) {
                    continue;
                }
                const auto depth = static_cast<float>(w0 * a.z() + w1 * b.z() + w2 * c.z());
                const std::size_t at = static_cast<std::size_t>(y) * camera.width + static_cast<std::size_t>(x);
                if (depth <= out.depth[at]) {
                    continue;
                }
                out.depth[at] = depth;
                auto mix = [&](std::uint8_t u, std::uint8_t v, std::uint8_t s) {
                    const double value = shade * (w0 * u + w1 * v + w2 * s);
                    return static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
                };
                out.image.set(x, y, Rgba8{mix(ca.r, cb.r, cc.r), mix(ca.g, cb.g, cc.g), mix(ca.b, cb.b, cc.b), 255});
            }
        }
    }
    return out;
}

bool visibleIn(const RasterImage& raster, const OrthographicCamera& camera, const Eigen::Vector3d& p,
               double tolerance) {
    const Eigen::Vector3d q = camera.project(p);
    const auto x = static_cast<std::int64_t>(std::floor(q.x()));
    const auto y = static_cast<std::int64_t>(std::floor(q.y()));
    if (x < 0 || y < 0 || x >= camera.width || y >= camera.height) {
        return false;
    }
    const float d = raster.depth[static_cast<std::size_t>(y) * camera.width + static_cast<std::size_t>(x)];
    return !std::isfinite(d) || q.z() >= static_cast<double>(d) - tolerance;
}

} // namespace facsmap
