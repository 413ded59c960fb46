#include "facsmap/binding/surface_binding.hpp"

#include "facsmap/core/error.hpp"

#include "seam_consistency.hpp"
#include "template_surface.hpp"
#include "facsmap/core/detail/parallel_for.hpp"

#include <Eigen/Core>

#include <algorithm>
#include <limits>
#include <vector>

namespace facsmap {
namespace {

using detail::TemplateSurface;

// body(begin, end) over contiguous ranges of [0, count) on the requested threads (0: the cores), at least 2048
// points a thread.
template <typename Body> void forChunks(std::size_t count, unsigned threads, const Body& body) {
    detail::parallelFor(count, body, 2048, threads);
}

detail::Falloff falloffOf(const BindingOptions& options) {
    return {options.fadeStart, options.fadeEnd, options.boundaryFadeEnd};
}

Binding bindPoints(const TemplateSurface& surface, const Positions& densePoints, const BindingOptions& options) {
    Binding binding;
    binding.templateTriangles = surface.triangles();
    const std::size_t k =
        std::min<std::size_t>(std::max<std::size_t>(options.nearestVertices, 1), surface.vertexCount());
    binding.points.resize(static_cast<std::size_t>(densePoints.rows()));
    forChunks(binding.points.size(), options.threads, [&](std::size_t begin, std::size_t end) {
        std::vector<std::uint32_t> nearest(k);
        std::vector<double> distances(k);
        // Which point last considered each triangle: the k nearest vertices share most of their incident triangles
        // (8 vertices, ~48 incidences, ~20 triangles), and each is tested once. The winner does not change: ties go
        // to the lowest triangle index whatever the order.
        std::vector<std::size_t> consideredFor(surface.triangles().size(), std::numeric_limits<std::size_t>::max());
        for (std::size_t i = begin; i < end; ++i) {
            const Eigen::Vector3d p = densePoints.row(static_cast<Eigen::Index>(i)).transpose();
            const std::size_t found = surface.tree().knn(p, k, nearest.data(), distances.data());
            double best = std::numeric_limits<double>::infinity();
            std::uint32_t bestTriangle = 0;
            Eigen::Vector2d bestBary(0, 0);
            for (std::size_t q = 0; q < found; ++q) {
                for (std::uint32_t t : surface.incident(nearest[q])) {
                    if (consideredFor[t] == i) continue;
                    consideredFor[t] = i;
                    surface.consider(p, t, best, bestTriangle, bestBary);
                }
            }
            binding.points[i] = surface.bind(p, bestTriangle, bestBary, best);
        }
    });
    return binding;
}

void checkInputs(const Mesh& conformedTemplate, const Positions& densePoints) {
    if (conformedTemplate.faces.empty()) {
        throw InvalidInput("bindToSurface: the template has no faces");
    }
    conformedTemplate.validate("bindToSurface: template");
    if (!densePoints.allFinite()) {
        throw InvalidInput("bindToSurface: dense points contain a non-finite coordinate");
    }
}

} // namespace

Binding bindToSurface(const Mesh& conformedTemplate, const Positions& densePoints, const BindingOptions& options) {
    checkInputs(conformedTemplate, densePoints);
    const TemplateSurface surface(conformedTemplate, falloffOf(options));
    return bindPoints(surface, densePoints, options);
}

Binding bindToSurface(const Mesh& conformedTemplate, const Mesh& target, const BindingOptions& options) {
    checkInputs(conformedTemplate, target.positions);
    target.validate("bindToSurface: target");
    const TemplateSurface surface(conformedTemplate, falloffOf(options));
    Binding binding = bindPoints(surface, target.positions, options);
    if (!target.faces.empty()) detail::SeamConsistency(surface, target, binding).run(options.threads);
    return binding;
}

void applyBinding(const Binding& binding, const Positions& targetRest, const Positions& targetRestNormals,
                  const Positions& restTemplate, const Positions& restTemplateNormals,
                  const Positions& deformedTemplate, const Positions& deformedTemplateNormals, Positions& positions,
                  Positions& normals, unsigned threads) {
    const auto count = static_cast<Eigen::Index>(binding.points.size());
    if (targetRest.rows() != count || (targetRestNormals.rows() != 0 && targetRestNormals.rows() != count)) {
        throw InvalidInput("applyBinding: target rest positions/normals do not match the binding's " +
                           std::to_string(count) + " points");
    }
    const Eigen::Index templateSize = restTemplate.rows();
    if (restTemplateNormals.rows() != templateSize || deformedTemplate.rows() != templateSize ||
        deformedTemplateNormals.rows() != templateSize) {
        throw InvalidInput("applyBinding: template positions/normals differ in size");
    }
    for (const Triangle& t : binding.templateTriangles) {
        for (std::uint32_t v : t) {
            if (v >= templateSize)
                throw InvalidInput("applyBinding: binding triangle uses a vertex beyond the template");
        }
    }
    for (const BoundPoint& b : binding.points) {
        if (b.triangle >= binding.templateTriangles.size())
            throw InvalidInput("applyBinding: triangle index out of range");
    }
    positions.resize(count, 3);
    normals.resize(count, 3);
    using V3 = Eigen::Vector3f;
    auto row = [](const Positions& m, std::uint32_t i) -> V3 { return m.row(i).transpose().cast<float>(); };
    forChunks(binding.points.size(), threads, [&](std::size_t begin, std::size_t end) {
        for (std::size_t i = begin; i < end; ++i) {
            const BoundPoint& b = binding.points[i];
            const Triangle& t = binding.templateTriangles[b.triangle];
            const float b0 = 1.0f - b.b1 - b.b2;
            auto surface = [&](const Positions& xs, const Positions& ns, V3& q, V3& m) {
                const V3 interpolated = b0 * row(ns, t[0]) + b.b1 * row(ns, t[1]) + b.b2 * row(ns, t[2]);
                const float length = interpolated.norm();
                m = length > 0.0f ? V3(interpolated / length) : V3::Zero();
                q = b0 * row(xs, t[0]) + b.b1 * row(xs, t[1]) + b.b2 * row(xs, t[2]) + b.offset * m;
            };
            V3 q0, m0, q1, m1;
            surface(restTemplate, restTemplateNormals, q0, m0);
            surface(deformedTemplate, deformedTemplateNormals, q1, m1);
            const auto r = static_cast<Eigen::Index>(i);
            const V3 rest = targetRest.row(r).transpose().cast<float>();
            positions.row(r) = (rest + b.weight * (q1 - q0)).cast<double>().transpose();
            const V3 restNormal =
                targetRestNormals.rows() != 0 ? V3(targetRestNormals.row(r).transpose().cast<float>()) : m0;
            V3 normal = restNormal + b.weight * (m1 - m0);
            const float length = normal.norm();
            normal = length > 0.0f ? V3(normal / length) : restNormal;
            normals.row(r) = normal.cast<double>().transpose();
        }
    });
}

} // namespace facsmap
