#pragma once
// Small procedural meshes for the transfer, binding and rig tests.

#include "facsmap/core/mesh.hpp"

#include <Eigen/Geometry>

#include <cmath>
#include <map>
#include <random>

namespace facsmap::test {

/// An n x n vertex grid on z = 0 over [0, 1]^2, each quad split in two; interior vertices jittered in the plane.
inline Mesh planarGrid(int n, double jitter, unsigned seed) {
    Mesh mesh;
    mesh.positions.resize(n * n, 3);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-jitter, jitter);
    const double h = 1.0 / (n - 1);
    for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) {
            const bool interior = x > 0 && y > 0 && x < n - 1 && y < n - 1;
            mesh.positions.row(y * n + x) << x * h + (interior ? u(rng) * h : 0.0),
                y * h + (interior ? u(rng) * h : 0.0), 0.0;
        }
    }
    for (int y = 0; y + 1 < n; ++y) {
        for (int x = 0; x + 1 < n; ++x) {
            const auto a = static_cast<std::uint32_t>(y * n + x);
            const auto b = a + 1;
            const auto c = a + static_cast<std::uint32_t>(n) + 1;
            const auto d = a + static_cast<std::uint32_t>(n);
            mesh.faces.add({a, b, c});
            mesh.faces.add({a, c, d});
        }
    }
    return mesh;
}

/// Icosahedron subdivided `levels` times and projected on the sphere of the given radius.
inline Mesh icosphere(int levels, double radius) {
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    std::vector<Eigen::Vector3d> v = {{-1, t, 0},  {1, t, 0},  {-1, -t, 0}, {1, -t, 0}, {0, -1, t},  {0, 1, t},
                                      {0, -1, -t}, {0, 1, -t}, {t, 0, -1},  {t, 0, 1},  {-t, 0, -1}, {-t, 0, 1}};
    std::vector<Triangle> f = {{0, 11, 5},  {0, 5, 1},  {0, 1, 7},  {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                               {11, 10, 2}, {10, 7, 6}, {7, 1, 8},  {3, 9, 4},  {3, 4, 2},   {3, 2, 6}, {3, 6, 8},
                               {3, 8, 9},   {4, 9, 5},  {2, 4, 11}, {6, 2, 10}, {8, 6, 7},   {9, 8, 1}};
    for (auto& p : v) p.normalize();
    for (int level = 0; level < levels; ++level) {
        std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
        auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
            const auto key = std::minmax(a, b);
            const auto it = mid.find(key);
            if (it != mid.end()) return it->second;
            v.push_back((v[a] + v[b]).normalized());
            const auto index = static_cast<std::uint32_t>(v.size() - 1);
            mid.emplace(key, index);
            return index;
        };
        std::vector<Triangle> next;
        for (const Triangle& tri : f) {
            const std::uint32_t ab = midpoint(tri[0], tri[1]), bc = midpoint(tri[1], tri[2]),
                                ca = midpoint(tri[2], tri[0]);
            next.push_back({tri[0], ab, ca});
            next.push_back({tri[1], bc, ab});
            next.push_back({tri[2], ca, bc});
            next.push_back({ab, bc, ca});
        }
        f = std::move(next);
    }
    Mesh mesh;
    mesh.positions.resize(static_cast<Eigen::Index>(v.size()), 3);
    for (std::size_t i = 0; i < v.size(); ++i)
        mesh.positions.row(static_cast<Eigen::Index>(i)) = radius * v[i].transpose();
    for (const Triangle& tri : f) mesh.faces.add({tri[0], tri[1], tri[2]});
    return mesh;
}

/// A height field z = bump(x, y) on a planar grid: a smooth, curved, open surface.
inline Mesh bumpyGrid(int n, double height) {
    Mesh mesh = planarGrid(n, 0.2, 7);
    for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
        const double x = mesh.positions(i, 0) - 0.5, y = mesh.positions(i, 1) - 0.5;
        mesh.positions(i, 2) = height * std::exp(-8.0 * (x * x + y * y));
    }
    return mesh;
}

} // namespace facsmap::test
