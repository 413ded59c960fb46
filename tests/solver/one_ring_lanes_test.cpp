// The transform fit with one AU per vector lane (solver/transfer/src/one_ring_lanes.hpp): every AU's Delta = T - I is the
// scalar fit's (OneRingBasis::transformsInto) bit for bit, rounded to float, whichever AUs share its group and
// wherever the group's lanes land in the table.

#include "one_ring_lanes.hpp"

#include "procedural_meshes.hpp"

#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace facsmap {
namespace {

// Deformations that reach every branch of the fit: still regions (T = I exactly), a smooth bend, noise, an obtuse
// and a collapsed (degenerate) triangle, a flattened patch.
std::vector<Positions> testShapes(const Mesh& grid, const std::vector<Triangle>& triangles) {
    const Positions& p = grid.positions;
    std::vector<Positions> shapes;
    shapes.push_back(p); // no motion at all
    Positions bend = p;
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
        if (p(i, 0) > 0.5) bend(i, 2) += 0.3 * (p(i, 0) - 0.5) * (p(i, 0) - 0.5);
    }
    shapes.push_back(bend);
    std::mt19937 rng(3);
    std::normal_distribution<double> g(0.0, 0.01);
    Positions noisy = p;
    for (Eigen::Index i = 0; i < p.rows(); i += 3) {
        for (int k = 0; k < 3; ++k) noisy(i, k) += g(rng);
    }
    shapes.push_back(noisy);
    Positions collapsed = p;
    const Triangle t = triangles[triangles.size() / 2];
    collapsed.row(t[0]) = collapsed.row(t[1]); // degenerate triangles around t[0]
    const Triangle u = triangles[triangles.size() / 3];
    collapsed.row(u[0]) = 0.5 * (collapsed.row(u[1]) + collapsed.row(u[2])) + Eigen::RowVector3d(0, 0, 1e-4); // obtuse
    shapes.push_back(collapsed);
    Positions flat = p;
    for (Eigen::Index i = 0; i < p.rows(); ++i) {
        if (p(i, 1) < 0.4) flat(i, 2) = 0.0;
    }
    shapes.push_back(flat);
    return shapes;
}

TEST(OneRingLanes, EveryLaneIsTheScalarFitBitForBit) {
    const Mesh grid = test::bumpyGrid(15, 0.3);
    const std::vector<Triangle> triangles = grid.triangles();
    const OneRings rings(static_cast<std::size_t>(grid.vertexCount()), triangles);
    const OneRingBasis basis(rings, grid.positions, triangles);
    const std::vector<Positions> shapes = testShapes(grid, triangles);
    const std::size_t n = basis.vertexCount();
    std::vector<std::vector<float>> expected;
    for (const Positions& shape : shapes) {
        std::vector<double> table(9 * n);
        basis.transformsInto(shape, table);
        std::vector<float> delta(9 * n);
        for (std::size_t k = 0; k < table.size(); ++k) {
            delta[k] = static_cast<float>(table[k] - (k % 9 % 4 == 0 ? 1.0 : 0.0));
        }
        expected.push_back(delta);
    }
    detail::FitWorkspace workspace;
    std::size_t nonZero = 0;
    for (std::size_t count = 1; count <= detail::kFitLanes; ++count) {
        for (std::size_t first = 0; first + count <= shapes.size(); ++first) {
            // Lanes land `offset` floats into rows of `stride`, entries `component` apart, as in a smoothing table.
            const std::size_t offset = 1, component = count + 2, stride = 9 * component + 3;
            std::vector<float> out(stride * n, -99.0f);
            std::vector<const Positions*> group;
            for (std::size_t a = 0; a < count; ++a) group.push_back(&shapes[first + a]);
            detail::fitDeviations(basis, group, out.data() + offset, stride, component, workspace);
            for (std::size_t a = 0; a < count; ++a) {
                for (std::size_t i = 0; i < n; ++i) {
                    for (std::size_t c = 0; c < 9; ++c) {
                        const float got = out[offset + i * stride + c * component + a];
                        ASSERT_EQ(got, expected[first + a][9 * i + c]) << "shape " << first + a << " in a group of "
                                                                       << count << ", vertex " << i << " entry " << c;
                        nonZero += got != 0.0f ? 1 : 0;
                    }
                }
            }
            // Nothing outside the lanes is written.
            for (std::size_t i = 0; i < n; ++i) {
                for (std::size_t k = 0; k < stride; ++k) {
                    const bool lane = k >= offset && (k - offset) % component < count && (k - offset) / component < 9;
                    if (!lane) {
                        ASSERT_EQ(out[i * stride + k], -99.0f) << "vertex " << i << " float " << k;
                    }
                }
            }
        }
    }
    EXPECT_GT(nonZero, n); // the shapes do deform
    // The still shape is exactly I everywhere.
    for (float d : expected[0]) ASSERT_EQ(d, 0.0f);
}

TEST(OneRingLanes, RefusesTooManyShapesAndWrongSizes) {
    const Mesh grid = test::bumpyGrid(7, 0.3);
    const std::vector<Triangle> triangles = grid.triangles();
    const OneRings rings(static_cast<std::size_t>(grid.vertexCount()), triangles);
    const OneRingBasis basis(rings, grid.positions, triangles);
    const std::size_t n = basis.vertexCount();
    detail::FitWorkspace workspace;
    std::vector<const Positions*> many(detail::kFitLanes + 1, &grid.positions);
    std::vector<float> out(9 * many.size() * n);
    EXPECT_THROW(detail::fitDeviations(basis, many, out.data(), 9 * many.size(), many.size(), workspace), InvalidInput);
    const Positions wrong = grid.positions.topRows(grid.positions.rows() - 1);
    const Positions* one[1] = {&wrong};
    EXPECT_THROW(detail::fitDeviations(basis, one, out.data(), 9, 1, workspace), InvalidInput);
}

} // namespace
} // namespace facsmap
