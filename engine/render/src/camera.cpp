#include "facsmap/render/camera.hpp"

#include "facsmap/core/error.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace facsmap {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr std::size_t kSpacingSamples = 128;

constexpr std::size_t kSpacingNeighbours = 8;

// Mean spacing from the local density around a strided sample of vertices: with r_k the distance to the k-th
// nearest neighbour, k points share a disc of area pi r_k^2, so one point has 1/density = pi r_k^2 / k and the
// spacing is r_k sqrt(pi / k); the median over the sample. Unlike the nearest-neighbour distance this does not
// shrink for randomly sampled clouds (whose nearest neighbours are much closer than their mean spacing). A
// brute-force scan is cheap at 128 samples (~0.1 s at 1M vertices) and needs no spatial index.
double medianSpacing(const Positions& p) {
    const std::size_t n = static_cast<std::size_t>(p.rows());
    if (n < 2) {
        return 0.0;
    }
    const std::size_t k = std::min(kSpacingNeighbours, n - 1);
    const std::size_t samples = std::min(n, kSpacingSamples);
    std::vector<double> spacing;
    spacing.reserve(samples);
    std::vector<double> nearest; // the k smallest squared distances, ascending
    for (std::size_t s = 0; s < samples; ++s) {
        const std::size_t i = s * n / samples;
        const Eigen::Vector3d q = p.row(static_cast<Eigen::Index>(i)).transpose();
        nearest.assign(k, std::numeric_limits<double>::infinity());
        for (std::size_t j = 0; j < n; ++j) {
            const double d = (p.row(static_cast<Eigen::Index>(j)).transpose() - q).squaredNorm();
            // Coincident duplicates (and the point itself) say nothing about spacing.
            if (d > 0.0 && d < nearest.back()) {
                nearest.back() = d;
                for (std::size_t m = k - 1; m > 0 && nearest[m] < nearest[m - 1]; --m)
                    std::swap(nearest[m], nearest[m - 1]);
            }
        }
        if (std::isfinite(nearest.back())) {
            spacing.push_back(std::sqrt(nearest.back()) * std::sqrt(kPi / static_cast<double>(k)));
        }
    }
    if (spacing.empty()) {
        return 0.0;
    }
    std::nth_element(spacing.begin(), spacing.begin() + static_cast<std::ptrdiff_t>(spacing.size() / 2), spacing.end());
    return spacing[spacing.size() / 2];
}

// Sum of the triangles' area vectors, each scaled by the mean of its corners' weights (all 1 when `weights` is empty).
Eigen::Vector3d areaWeightedNormal(const Positions& p, const std::vector<Triangle>& triangles,
                                   const std::vector<double>& weights = {}) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    const auto rows = static_cast<std::uint32_t>(p.rows());
    for (const Triangle& t : triangles) {
        if (t[0] >= rows || t[1] >= rows || t[2] >= rows) continue;
        const double w = weights.empty() ? 1.0 : (weights[t[0]] + weights[t[1]] + weights[t[2]]) / 3.0;
        if (w == 0.0) continue;
        const Eigen::Vector3d a = p.row(t[0]).transpose();
        const Eigen::Vector3d b = p.row(t[1]).transpose();
        const Eigen::Vector3d c = p.row(t[2]).transpose();
        sum += w * (b - a).cross(c - a);
    }
    return sum;
}

// Per template vertex: how far the rig's shapes move it (sum of displacement lengths); empty when nothing moves.
std::vector<double> templateMotion(const Rig& rig) {
    const Eigen::Index n = rig.templateNeutral.rows();
    std::vector<double> motion(static_cast<std::size_t>(n), 0.0);
    double total = 0.0;
    for (const Positions& d : rig.shapeDisplacements) {
        if (d.rows() != n || !d.allFinite()) continue;
        for (Eigen::Index v = 0; v < n; ++v) {
            const double m = d.row(v).norm();
            motion[static_cast<std::size_t>(v)] += m;
            total += m;
        }
    }
    if (!(total > 0.0)) motion.clear();
    return motion;
}

std::array<float, 16> toArray(const Eigen::Matrix4d& m) {
    std::array<float, 16> out{};
    for (int c = 0; c < 4; ++c) {
        for (int r = 0; r < 4; ++r) {
            out[static_cast<std::size_t>(4 * c + r)] = static_cast<float>(m(r, c));
        }
    }
    return out;
}

Eigen::Matrix4d viewOf(const Camera& camera) {
    const Eigen::Vector3d f = (camera.target - camera.eye).normalized();
    const Eigen::Vector3d s = f.cross(camera.up).normalized();
    const Eigen::Vector3d u = s.cross(f);
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.block<1, 3>(0, 0) = s.transpose();
    m.block<1, 3>(1, 0) = u.transpose();
    m.block<1, 3>(2, 0) = -f.transpose();
    m(0, 3) = -s.dot(camera.eye);
    m(1, 3) = -u.dot(camera.eye);
    m(2, 3) = f.dot(camera.eye);
    return m;
}

Eigen::Matrix4d projectionOf(const Camera& camera) {
    // Right-handed camera looking down -Z into Vulkan clip space: y flipped (image rows top-down), depth in [0, 1].
    const double t = std::tan(0.5 * camera.verticalFovDegrees * kPi / 180.0);
    const double n = camera.nearPlane;
    const double f = camera.farPlane;
    Eigen::Matrix4d m = Eigen::Matrix4d::Zero();
    m(0, 0) = 1.0 / (camera.aspect * t);
    m(1, 1) = -1.0 / t;
    m(2, 2) = f / (n - f);
    m(2, 3) = n * f / (n - f);
    m(3, 2) = -1.0;
    return m;
}

} // namespace

FaceFrame faceFrameOf(const Rig& rig) {
    const Positions& p = rig.target.positions;
    const std::size_t n = static_cast<std::size_t>(p.rows());
    if (n == 0) {
        throw InvalidInput("faceFrameOf: the rig's target has no vertices");
    }
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
        if (!p.row(i).allFinite()) {
            throw InvalidInput("faceFrameOf: target vertex " + std::to_string(i) + " has a non-finite coordinate");
        }
    }
    // The region: vertices the template moves (nonzero falloff); all of them for a rig without such weights.
    std::vector<Eigen::Index> region;
    if (rig.binding.points.size() == n) {
        for (std::size_t i = 0; i < n; ++i) {
            if (rig.binding.points[i].weight > 0.0f) region.push_back(static_cast<Eigen::Index>(i));
        }
    }
    if (region.empty()) {
        region.resize(n);
        for (std::size_t i = 0; i < n; ++i) region[i] = static_cast<Eigen::Index>(i);
    }
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const Eigen::Index i : region) centroid += p.row(i).transpose();
    centroid /= static_cast<double>(region.size());

    // Forward: the template's mean normal where the expressions move it. A template covering the whole head (ICT's
    // skin region) has a plain mean normal near zero or pointing down the neck opening; the AU shapes move the
    // face side only, so weighting by motion makes it point out of the face.
    Eigen::Vector3d forward = Eigen::Vector3d::Zero();
    const bool haveTemplate =
        !rig.binding.templateTriangles.empty() && rig.templateNeutral.rows() > 0 && rig.templateNeutral.allFinite();
    std::vector<double> motion;
    if (haveTemplate) {
        motion = templateMotion(rig);
        forward = areaWeightedNormal(rig.templateNeutral, rig.binding.templateTriangles, motion);
        if (forward.norm() == 0.0) forward = areaWeightedNormal(rig.templateNeutral, rig.binding.templateTriangles);
    }
    if (forward.norm() == 0.0 && !rig.target.faces.empty()) {
        forward = areaWeightedNormal(p, rig.target.triangles());
    }
    if (forward.norm() == 0.0 && rig.target.normals.rows() == p.rows()) {
        for (const Eigen::Index i : region) forward += rig.target.normals.row(i).transpose();
    }
    if (!std::isfinite(forward.norm()) || forward.norm() == 0.0) {
        forward = Eigen::Vector3d::UnitZ();
    }
    forward.normalize();
    // The moving part of a head lies in front of the head's centroid: if it lies clearly behind it, the template's
    // winding points inwards and forward is flipped. (A face-only template gives no such hint; its winding decides.)
    if (!motion.empty()) {
        Eigen::Vector3d moving = Eigen::Vector3d::Zero();
        double total = 0.0;
        for (Eigen::Index v = 0; v < rig.templateNeutral.rows(); ++v) {
            moving += motion[static_cast<std::size_t>(v)] * rig.templateNeutral.row(v).transpose();
            total += motion[static_cast<std::size_t>(v)];
        }
        moving /= total;
        const Eigen::Vector3d all = rig.templateNeutral.colwise().mean().transpose();
        if ((moving - all).dot(forward) < -0.05 * boundsOf(rig.templateNeutral).diagonal()) forward = -forward;
    }

    Eigen::Vector3d up = Eigen::Vector3d::UnitY();
    if (std::abs(up.dot(forward)) < std::cos(45.0 * kPi / 180.0)) {
        // +Y is up; only the heading comes from the normal. The moving part of a face (jaw, lips, cheeks) faces
        // forward and down, so its mean normal tilts down by 20-35 degrees (synthetic face, ICT): levelled here.
        forward = (forward - forward.dot(up) * up).normalized();
    } else {
        // Largest spread of the region across forward, signed towards +Y (else +Z).
        Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
        for (const Eigen::Index i : region) {
            Eigen::Vector3d d = p.row(i).transpose() - centroid;
            d -= d.dot(forward) * forward;
            cov += d * d.transpose();
        }
        const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
        up = eig.eigenvectors().col(2);
        up = (up - up.dot(forward) * forward).normalized();
        const double sy = up.dot(Eigen::Vector3d::UnitY());
        if (sy < 0.0 || (sy == 0.0 && up.z() < 0.0)) up = -up;
    }
    const Eigen::Vector3d right = up.cross(forward).normalized();

    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d hi = -lo;
    for (const Eigen::Index i : region) {
        const Eigen::Vector3d d = p.row(i).transpose() - centroid;
        const Eigen::Vector3d local(d.dot(right), d.dot(up), d.dot(forward));
        lo = lo.cwiseMin(local);
        hi = hi.cwiseMax(local);
    }
    const Eigen::Vector3d mid = 0.5 * (lo + hi);
    FaceFrame frame;
    frame.center = centroid + mid.x() * right + mid.y() * up + mid.z() * forward;
    frame.right = right;
    frame.up = up;
    frame.forward = forward;
    // A single vertex (or a flat region) still gets a box with some size, so cameras stay defined.
    const double size = std::max((hi - lo).maxCoeff(), 1e-6 * std::max(1.0, centroid.norm()));
    frame.halfExtents = (0.5 * (hi - lo)).cwiseMax(Eigen::Vector3d::Constant(0.01 * size));
    frame.pointSpacing = medianSpacing(p);
    if (frame.pointSpacing <= 0.0) frame.pointSpacing = 0.01 * size;
    frame.regionVertices = region.size();
    return frame;
}

std::array<float, 16> Camera::viewMatrix() const { return toArray(viewOf(*this)); }

std::array<float, 16> Camera::projectionMatrix() const { return toArray(projectionOf(*this)); }

std::array<float, 16> Camera::viewProjection() const { return toArray(projectionOf(*this) * viewOf(*this)); }

std::optional<Eigen::Vector2d> Camera::project(const Eigen::Vector3d& world, std::uint32_t width,
                                               std::uint32_t height) const {
    const Eigen::Vector4d clip = projectionOf(*this) * viewOf(*this) * world.homogeneous();
    if (!(clip.w() > 0.0)) {
        return std::nullopt;
    }
    const double x = clip.x() / clip.w();
    const double y = clip.y() / clip.w();
    return Eigen::Vector2d(0.5 * (x + 1.0) * width, 0.5 * (y + 1.0) * height);
}

Camera frameCamera(const FaceFrame& frame, const CameraOptions& options, double aspect) {
    if (!(aspect > 0.0) || !std::isfinite(aspect)) {
        throw InvalidInput("frameCamera: aspect " + std::to_string(aspect) + " is not a positive number");
    }
    if (!(options.verticalFovDegrees > 0.0 && options.verticalFovDegrees < 170.0)) {
        throw InvalidInput("frameCamera: vertical field of view " + std::to_string(options.verticalFovDegrees) +
                           " degrees; must be in (0, 170)");
    }
    if (!(options.margin >= 1.0) || !std::isfinite(options.margin) || !std::isfinite(options.turntableDegrees)) {
        throw InvalidInput("frameCamera: margin " + std::to_string(options.margin) + " must be >= 1");
    }
    double degrees = 0.0;
    switch (options.view) {
    case CameraView::Front:
        degrees = 0.0;
        break;
    case CameraView::ThreeQuarter:
        degrees = 45.0;
        break;
    case CameraView::Profile:
        degrees = 90.0;
        break;
    case CameraView::Turntable:
        degrees = options.turntableDegrees;
        break;
    }
    const double a = degrees * kPi / 180.0;
    // The direction from the face to the camera, turned about up towards the subject's left (+right).
    const Eigen::Vector3d toEye = std::cos(a) * frame.forward + std::sin(a) * frame.right;
    const Eigen::Vector3d camRight = frame.up.cross(toEye).normalized();
    const double ty = std::tan(0.5 * options.verticalFovDegrees * kPi / 180.0) / options.margin;
    const double tx = ty * aspect;
    // The nearest distance along toEye at which each box corner projects inside the image (exact for a pinhole).
    double distance = 0.0;
    double depthReach = 0.0;
    for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d local((c & 1 ? 1 : -1) * frame.halfExtents.x(), (c & 2 ? 1 : -1) * frame.halfExtents.y(),
                                    (c & 4 ? 1 : -1) * frame.halfExtents.z());
        const Eigen::Vector3d d = local.x() * frame.right + local.y() * frame.up + local.z() * frame.forward;
        const double x = d.dot(camRight);
        const double y = d.dot(frame.up);
        const double z = d.dot(toEye); // towards the camera
        distance = std::max({distance, z + std::abs(x) / tx, z + std::abs(y) / ty});
        depthReach = std::max(depthReach, std::abs(z));
    }
    const double size = 2.0 * frame.halfExtents.maxCoeff();
    Camera camera;
    camera.target = frame.center;
    camera.eye = frame.center + distance * toEye;
    camera.up = frame.up;
    camera.verticalFovDegrees = options.verticalFovDegrees;
    camera.aspect = aspect;
    camera.nearPlane = std::max(distance - depthReach - size, 0.01 * distance);
    camera.farPlane = distance + 20.0 * size;
    return camera;
}

} // namespace facsmap
