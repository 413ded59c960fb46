#include "facsmap/core/mesh_topology.hpp"

#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

namespace facsmap {
namespace {

Mesh cube() {
    Mesh mesh;
    mesh.positions.resize(8, 3);
    for (int i = 0; i < 8; ++i) {
        mesh.positions.row(i) << (i & 1), (i >> 1) & 1, (i >> 2) & 1;
    }
    mesh.faces.add({0, 2, 3, 1});
    mesh.faces.add({4, 5, 7, 6});
    mesh.faces.add({0, 1, 5, 4});
    mesh.faces.add({2, 6, 7, 3});
    mesh.faces.add({0, 4, 6, 2});
    mesh.faces.add({1, 3, 7, 5});
    return mesh;
}

// An n x n grid of quads in the plane z = 0, offset by `shift` vertices.
void addGrid(Mesh& mesh, int n, double x0) {
    const auto base = static_cast<std::uint32_t>(mesh.positions.rows());
    Positions grid((n + 1) * (n + 1), 3);
    for (int j = 0; j <= n; ++j) {
        for (int i = 0; i <= n; ++i) grid.row(j * (n + 1) + i) << x0 + i, j, 0;
    }
    Positions all(mesh.positions.rows() + grid.rows(), 3);
    all << mesh.positions, grid;
    mesh.positions = all;
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const auto v = static_cast<std::uint32_t>(base + j * (n + 1) + i);
            mesh.faces.add({v, v + 1, v + static_cast<std::uint32_t>(n) + 2, v + static_cast<std::uint32_t>(n) + 1});
        }
    }
}

TEST(MeshTopology, ClosedCubeHasNoBoundary) {
    const MeshStats stats = analyseMesh(cube());
    EXPECT_EQ(stats.vertices, 8u);
    EXPECT_EQ(stats.faces, 6u);
    EXPECT_EQ(stats.facesByArity.at(4), 6u);
    EXPECT_EQ(stats.edges, 12u);
    EXPECT_EQ(stats.boundaryEdges, 0u);
    EXPECT_EQ(stats.boundaryLoops, 0u);
    EXPECT_EQ(stats.nonManifoldEdges, 0u);
    EXPECT_EQ(stats.components, 1u);
    EXPECT_EQ(stats.isolatedVertices, 0u);
    const auto boundary = boundaryVertices(cube().faces, 8);
    EXPECT_EQ(std::count(boundary.begin(), boundary.end(), true), 0);
}

TEST(MeshTopology, GridHasOneBoundaryLoop) {
    Mesh mesh;
    addGrid(mesh, 4, 0.0);
    const MeshStats stats = analyseMesh(mesh);
    EXPECT_EQ(stats.boundaryLoops, 1u);
    EXPECT_EQ(stats.boundaryEdges, 16u);
    EXPECT_EQ(stats.edges, 40u);
    EXPECT_EQ(stats.components, 1u);
    const auto boundary = boundaryVertices(mesh.faces, mesh.vertexCount());
    EXPECT_EQ(std::count(boundary.begin(), boundary.end(), true), 16);
    EXPECT_FALSE(boundary[6]); // an interior vertex of the 5 x 5 lattice
    EXPECT_TRUE(boundary[5]);
}

TEST(MeshTopology, TwoComponentsAndAnIsolatedVertex) {
    Mesh mesh;
    addGrid(mesh, 2, 0.0);
    addGrid(mesh, 3, 10.0);
    Positions withExtra(mesh.positions.rows() + 1, 3);
    withExtra << mesh.positions, Eigen::RowVector3d(50, 50, 50);
    mesh.positions = withExtra;
    const MeshStats stats = analyseMesh(mesh);
    EXPECT_EQ(stats.components, 2u);
    EXPECT_EQ(stats.boundaryLoops, 2u);
    EXPECT_EQ(stats.isolatedVertices, 1u);
    const Components components = connectedComponents(mesh.faces, mesh.vertexCount());
    EXPECT_EQ(components.count, 3u);
    EXPECT_EQ(components.label[0], 0u);
    EXPECT_EQ(components.label[9], 1u);
    EXPECT_EQ(components.label.back(), 2u);
}

TEST(MeshTopology, NonManifoldFanIsCounted) {
    // Three triangles share the edge 0-1.
    Mesh mesh;
    mesh.positions.resize(5, 3);
    mesh.positions << 0, 0, 0, 1, 0, 0, 0.5, 1, 0, 0.5, -1, 0, 0.5, 0, 1;
    mesh.faces.add({0, 1, 2});
    mesh.faces.add({1, 0, 3});
    mesh.faces.add({0, 1, 4});
    const MeshStats stats = analyseMesh(mesh);
    EXPECT_EQ(stats.nonManifoldEdges, 1u);
    EXPECT_EQ(stats.edges, 7u);
    EXPECT_EQ(stats.boundaryEdges, 6u);
    const auto edges = edgesOf(mesh.faces);
    ASSERT_FALSE(edges.empty());
    EXPECT_EQ(edges.front().a, 0u);
    EXPECT_EQ(edges.front().b, 1u);
    EXPECT_EQ(edges.front().faceCount, 3u);
}

TEST(MeshTopology, AdjacencyIsSymmetricAndSorted) {
    const Mesh mesh = cube();
    const VertexAdjacency adjacency = vertexAdjacency(mesh.faces, 8);
    for (std::size_t v = 0; v < 8; ++v) {
        const auto n = adjacency.of(v);
        EXPECT_EQ(n.size(), 3u);
        EXPECT_TRUE(std::is_sorted(n.begin(), n.end()));
        for (const std::uint32_t w : n) {
            const auto back = adjacency.of(w);
            EXPECT_NE(std::find(back.begin(), back.end(), v), back.end());
        }
    }
    EXPECT_THROW(vertexAdjacency(mesh.faces, 5), InvalidInput);
}

TEST(MeshTopology, PointCloudAndUnitGuesses) {
    Mesh cloud;
    cloud.positions = Positions::Random(10, 3);
    const MeshStats stats = analyseMesh(cloud);
    EXPECT_EQ(stats.components, 0u);
    EXPECT_EQ(stats.isolatedVertices, 10u);
    EXPECT_EQ(stats.boundaryLoops, 0u);

    auto box = [](double x, double y, double z) { return Bounds{Eigen::Vector3d::Zero(), Eigen::Vector3d(x, y, z)}; };
    EXPECT_EQ(guessUnit(box(15, 20, 12)), "cm (face/head-sized)");
    EXPECT_EQ(guessUnit(box(150, 200, 120)), "mm (face/head-sized)");
    EXPECT_EQ(guessUnit(box(0.45, 0.42, 0.27)), "m (face/head-sized)");
    EXPECT_EQ(guessUnit(box(9.9, 16.9, 4.4)), "dm (body-sized)"); // MakeHuman base mesh
    EXPECT_EQ(guessUnit(box(60, 175, 30)), "cm (body-sized)");
    EXPECT_EQ(guessUnit(box(0.001, 0.001, 0.001)), "unknown");
}

} // namespace
} // namespace facsmap

namespace facsmap {
namespace {

TEST(MeshTopology, TriangleBorderEdgesOfAQuadAndAFan) {
    // Two triangles of a quad (0 1 2 3) share the diagonal 0-2; a third hangs off edge 2-3 alone.
    const std::vector<Triangle> triangles = {{0, 1, 2}, {0, 2, 3}, {3, 2, 4}};
    const auto border = triangleBorderEdges(triangles);
    ASSERT_EQ(border.size(), 3U);
    // Triangle 0: edge opposite 0 is 1-2 (border), opposite 1 is 2-0 (diagonal), opposite 2 is 0-1 (border).
    EXPECT_EQ(border[0], (std::array<bool, 3>{true, false, true}));
    // Triangle 1: 2-3 is shared with triangle 2, 3-0 border, 0-2 diagonal.
    EXPECT_EQ(border[1], (std::array<bool, 3>{false, true, false}));
    // Triangle 2: 2-4 and 4-3 border, 3-2 shared.
    EXPECT_EQ(border[2], (std::array<bool, 3>{true, true, false}));
    EXPECT_TRUE(triangleBorderEdges({}).empty());
}

} // namespace
} // namespace facsmap
