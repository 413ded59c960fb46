#include "facsmap/solver/surface_binding.hpp"

#include "facsmap/solver/discrete_geometry.hpp"
#include "facsmap/solver/error.hpp"
#include "facsmap/solver/surface_query.hpp"

#include "kd_tree.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <map>
#include <thread>

namespace facsmap {
namespace {

// Closest point of triangle abc to p: barycentrics (b1, b2) of b and c (surface_query's exact test).
Eigen::Vector2d closestBarycentric(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                   const Eigen::Vector3d& c) {
    Eigen::Vector3d bary;
    (void)closestPointOnTriangle(p, a, b, c, bary);
    return {bary[1], bary[2]};
}

double smoothstep(double edge0, double edge1, double x) {
    if (edge1 <= edge0) return x < edge0 ? 0.0 : 1.0;
    const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

template <typename Body>
void forChunks(std::size_t count, unsigned threads, const Body& body) {
    const unsigned workers = static_cast<unsigned>(std::min<std::size_t>(
        threads != 0 ? threads : std::max(1U, std::thread::hardware_concurrency()), std::max<std::size_t>(1, count / 4096 + 1)));
    if (workers <= 1) {
        body(std::size_t{0}, count);
        return;
    }
    std::vector<std::thread> pool;
    std::vector<std::exception_ptr> errors(workers);
    const std::size_t chunk = (count + workers - 1) / workers;
    for (unsigned w = 0; w < workers; ++w) {
        pool.emplace_back([&, w] {
            try {
                body(std::min(count, w * chunk), std::min(count, (w + 1) * chunk));
            } catch (...) {
                errors[w] = std::current_exception();
            }
        });
    }
    for (auto& t : pool) t.join();
    for (auto& e : errors) {
        if (e) std::rethrow_exception(e);
    }
}

} // namespace

Binding bindToSurface(const Mesh& conformedTemplate, const Positions& densePoints, const BindingOptions& options) {
    if (conformedTemplate.faces.empty()) {
        throw InvalidInput("bindToSurface: the template has no faces");
    }
    conformedTemplate.validate("bindToSurface: template");
    if (!densePoints.allFinite()) {
        throw InvalidInput("bindToSurface: dense points contain a non-finite coordinate");
    }
    const Positions& x = conformedTemplate.positions;
    Binding binding;
    binding.templateTriangles = conformedTemplate.triangles();
    const auto& tris = binding.templateTriangles;
    const Positions normals = vertexNormals(x, tris);
    const double diagonal = boundsOf(x).diagonal();

    // Vertex -> incident triangles (CSR) and the template's border edges (used by one triangle only).
    const auto n = static_cast<std::size_t>(x.rows());
    std::vector<std::uint32_t> start(n + 1, 0);
    for (const Triangle& t : tris) for (std::uint32_t v : t) ++start[v + 1];
    for (std::size_t v = 0; v < n; ++v) start[v + 1] += start[v];
    std::vector<std::uint32_t> incident(start.back());
    {
        std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
        for (std::size_t t = 0; t < tris.size(); ++t) for (std::uint32_t v : tris[t]) incident[fill[v]++] = static_cast<std::uint32_t>(t);
    }
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edgeUse;
    for (const Triangle& t : tris) {
        for (int e = 0; e < 3; ++e) {
            ++edgeUse[std::minmax(t[e], t[(e + 1) % 3])];
        }
    }
    // borderEdge[t][k]: the edge opposite corner k of triangle t lies on the border.
    std::vector<std::array<bool, 3>> borderEdge(tris.size());
    for (std::size_t t = 0; t < tris.size(); ++t) {
        for (int k = 0; k < 3; ++k) {
            borderEdge[t][k] = edgeUse[std::minmax(tris[t][(k + 1) % 3], tris[t][(k + 2) % 3])] == 1;
        }
    }

    const detail::KdTree3 tree(x);
    const std::size_t k = std::min<std::size_t>(std::max<std::size_t>(options.nearestVertices, 1), n);

    binding.points.resize(static_cast<std::size_t>(densePoints.rows()));
    forChunks(binding.points.size(), options.threads, [&](std::size_t begin, std::size_t end) {
        std::vector<std::uint32_t> nearest(k);
        std::vector<double> distances(k);
        for (std::size_t i = begin; i < end; ++i) {
            const Eigen::Vector3d p = densePoints.row(static_cast<Eigen::Index>(i)).transpose();
            const std::size_t found = tree.knn(p, k, nearest.data(), distances.data());
            double best = std::numeric_limits<double>::infinity();
            std::uint32_t bestTriangle = 0;
            Eigen::Vector2d bestBary(0, 0);
            for (std::size_t q = 0; q < found; ++q) {
                for (std::uint32_t s = start[nearest[q]]; s < start[nearest[q] + 1]; ++s) {
                    const Triangle& t = tris[incident[s]];
                    const Eigen::Vector3d a = x.row(t[0]), b = x.row(t[1]), c = x.row(t[2]);
                    const Eigen::Vector2d bary = closestBarycentric(p, a, b, c);
                    const double dist = (a + bary[0] * (b - a) + bary[1] * (c - a) - p).squaredNorm();
                    // Ties (a point closest to a shared edge or vertex) go to the lowest triangle index: deterministic.
                    if (dist < best || (dist == best && incident[s] < bestTriangle)) {
                        best = dist;
                        bestTriangle = incident[s];
                        bestBary = bary;
                    }
                }
            }
            const Triangle& t = tris[bestTriangle];
            const Eigen::Vector3d a = x.row(t[0]), b = x.row(t[1]), c = x.row(t[2]);
            const Eigen::Vector3d na = normals.row(t[0]), nb = normals.row(t[1]), nc = normals.row(t[2]);
            const double closest = std::sqrt(best);
            const bool onBorder = (bestBary[0] + bestBary[1] >= 1.0 - 1e-9 && borderEdge[bestTriangle][0]) ||
                                  (bestBary[0] <= 1e-9 && borderEdge[bestTriangle][1]) ||
                                  (bestBary[1] <= 1e-9 && borderEdge[bestTriangle][2]);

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
            Eigen::Vector3d u(bestBary[0], bestBary[1], 0.0);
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
                if (f.norm() <= 1e-9 * diagonal) {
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
            BoundPoint& bound = binding.points[i];
            bound.triangle = bestTriangle;
            bound.b1 = static_cast<float>(u[0]);
            bound.b2 = static_cast<float>(u[1]);
            bound.offset = static_cast<float>(u[2]);
            double weight = 1.0 - smoothstep(options.fadeStart * diagonal, options.fadeEnd * diagonal, closest);
            if (onBorder && closest > 1e-9 * diagonal) {
                weight = std::min(weight, 1.0 - smoothstep(0.0, options.boundaryFadeEnd * diagonal, closest));
            }
            bound.weight = static_cast<float>(weight);
        }
    });
    return binding;
}

void applyBinding(const Binding& binding, const Positions& targetRest, const Positions& targetRestNormals,
                  const Positions& restTemplate, const Positions& restTemplateNormals, const Positions& deformedTemplate,
                  const Positions& deformedTemplateNormals, Positions& positions, Positions& normals, unsigned threads) {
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
            if (v >= templateSize) throw InvalidInput("applyBinding: binding triangle uses a vertex beyond the template");
        }
    }
    for (const BoundPoint& b : binding.points) {
        if (b.triangle >= binding.templateTriangles.size()) throw InvalidInput("applyBinding: triangle index out of range");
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
            const V3 restNormal = targetRestNormals.rows() != 0 ? V3(targetRestNormals.row(r).transpose().cast<float>()) : m0;
            V3 normal = restNormal + b.weight * (m1 - m0);
            const float length = normal.norm();
            normal = length > 0.0f ? V3(normal / length) : restNormal;
            normals.row(r) = normal.cast<double>().transpose();
        }
    });
}

} // namespace facsmap
