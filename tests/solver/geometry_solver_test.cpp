#include "procedural_meshes.hpp"

#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/transfer/one_ring_transform.hpp"
#include "facsmap/numerics/prefactored_solver.hpp"

#include <Eigen/SparseCholesky>
#include <gtest/gtest.h>

#include <algorithm>

#include <limits>
#include <random>

namespace facsmap {
namespace {

TEST(DiscreteGeometry, LaplacianOfAPlaneVanishesInside) {
    const Mesh grid = test::planarGrid(12, 0.3, 1);
    const auto triangles = grid.triangles();
    const Eigen::SparseMatrix<double> laplacian = cotangentLaplacian(grid.positions, triangles);
    const Positions lx = laplacian * grid.positions;
    const OneRings rings(grid.vertexCount(), triangles);
    int interior = 0;
    for (std::size_t i = 0; i < grid.vertexCount(); ++i) {
        if (!rings.isBoundary(i)) {
            ++interior;
            EXPECT_LT(lx.row(static_cast<Eigen::Index>(i)).norm(), 1e-12) << "vertex " << i;
        }
    }
    EXPECT_EQ(interior, 10 * 10);
    // Rows sum to zero: constants are in the kernel.
    const Eigen::VectorXd ones = Eigen::VectorXd::Ones(laplacian.rows());
    EXPECT_LT((laplacian * ones).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(DiscreteGeometry, MeanCurvatureOfASphereIsOneOverRadius) {
    const double radius = 2.5;
    const Mesh sphere = test::icosphere(3, radius);
    const auto triangles = sphere.triangles();
    const Positions hn = meanCurvatureNormals(sphere.positions, triangles);
    const Eigen::VectorXd areas = mixedVoronoiAreas(sphere.positions, triangles);
    EXPECT_NEAR(areas.sum(), 4.0 * M_PI * radius * radius, 0.02 * 4.0 * M_PI * radius * radius);
    for (Eigen::Index i = 0; i < hn.rows(); ++i) {
        EXPECT_NEAR(hn.row(i).norm(), 1.0 / radius, 0.02 / radius) << "vertex " << i;
        EXPECT_GT(hn.row(i).dot(sphere.positions.row(i)), 0.0) << "points outward";
    }
    const Positions normals = vertexNormals(sphere.positions, triangles);
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        EXPECT_GT(normals.row(i).dot(sphere.positions.row(i).normalized()), 0.999);
    }
}

TEST(DiscreteGeometry, DegenerateTrianglesStayFinite) {
    Mesh mesh;
    mesh.positions.resize(4, 3);
    mesh.positions << 0, 0, 0, 1, 0, 0, 2, 0, 0, 1, 1, 0; // triangle 0-1-2 has zero area
    mesh.faces.add({0, 1, 2});
    mesh.faces.add({0, 1, 3});
    const auto triangles = mesh.triangles();
    const Eigen::SparseMatrix<double> laplacian = cotangentLaplacian(mesh.positions, triangles);
    EXPECT_TRUE(Eigen::MatrixXd(laplacian).allFinite());
    EXPECT_TRUE(meanCurvatureNormals(mesh.positions, triangles).allFinite());
    CotangentOptions clamped;
    clamped.clampNegativeWeights = true;
    const Eigen::MatrixXd dense(cotangentLaplacian(mesh.positions, triangles, clamped));
    for (Eigen::Index i = 0; i < 4; ++i) {
        for (Eigen::Index j = 0; j < 4; ++j) {
            if (i != j) {
                EXPECT_LE(dense(i, j), 0.0);
            }
        }
    }
}

TEST(DiscreteGeometry, OneRingsAreOrderedFans) {
    const Mesh grid = test::planarGrid(5, 0.0, 1);
    const auto triangles = grid.triangles();
    const OneRings rings(grid.vertexCount(), triangles);
    // Interior vertex 12 (centre) has 6 neighbours; consecutive ones share a triangle.
    const auto ring = rings.neighbours(12);
    ASSERT_EQ(ring.size(), 6u);
    EXPECT_FALSE(rings.isBoundary(12));
    EXPECT_TRUE(rings.isBoundary(0));
    for (std::size_t k = 0; k < ring.size(); ++k) {
        const std::uint32_t a = ring[k], b = ring[(k + 1) % ring.size()];
        const bool shared = std::any_of(triangles.begin(), triangles.end(), [&](const Triangle& t) {
            return std::count(t.begin(), t.end(), 12u) && std::count(t.begin(), t.end(), a) &&
                   std::count(t.begin(), t.end(), b);
        });
        EXPECT_TRUE(shared) << a << " " << b;
    }
    EXPECT_THROW(OneRings(3, std::vector<Triangle>{{0, 1, 5}}), InvalidInput);
}

TEST(OneRingTransform, UndeformedGivesIdentityAndRotationGivesTheRotation) {
    const Mesh sphere = test::icosphere(2, 1.0);
    const auto triangles = sphere.triangles();
    const OneRings rings(sphere.vertexCount(), triangles);
    const OneRingBasis basis(rings, sphere.positions, triangles);
    for (const Eigen::Matrix3d& t : basis.transforms(sphere.positions)) {
        EXPECT_LT((t - Eigen::Matrix3d::Identity()).norm(), 1e-12);
    }
    const Eigen::Matrix3d rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Positions rotated = sphere.positions * rotation.transpose();
    for (const Eigen::Matrix3d& t : basis.transforms(rotated)) {
        EXPECT_LT((t - rotation).norm(), 1e-3); // Tikhonov towards I biases by ~regularisation
    }
    // A flat patch: the normal column falls back to the unit normal times the mean edge length.
    const Mesh grid = test::planarGrid(6, 0.2, 3);
    const auto gridTriangles = grid.triangles();
    const OneRings gridRings(grid.vertexCount(), gridTriangles);
    const Positions columns = oneRingNormalColumns(grid.positions, gridTriangles, gridRings);
    const Eigen::VectorXd edges = meanRingEdgeLengths(grid.positions, gridRings);
    for (Eigen::Index i = 0; i < columns.rows(); ++i) {
        EXPECT_NEAR(std::abs(columns(i, 2)), edges[i], 1e-12);
    }
    const OneRingBasis gridBasis(gridRings, grid.positions, gridTriangles);
    // Only vertex 14 moves: exactly I wherever the closed 1-ring is still, the full fit elsewhere.
    Positions nudged = grid.positions;
    nudged(14, 2) += 0.05;
    const std::vector<Eigen::Matrix3d> nudgedTransforms = gridBasis.transforms(nudged);
    int fitted = 0;
    for (std::size_t i = 0; i < grid.vertexCount(); ++i) {
        const auto ring = gridRings.neighbours(i);
        const bool near = i == 14 || std::find(ring.begin(), ring.end(), 14u) != ring.end();
        if (near) {
            ++fitted;
            EXPECT_GT((nudgedTransforms[i] - Eigen::Matrix3d::Identity()).norm(), 1e-3) << "vertex " << i;
        } else {
            EXPECT_EQ(nudgedTransforms[i], Eigen::Matrix3d::Identity()) << "vertex " << i;
        }
    }
    EXPECT_EQ(fitted, 1 + static_cast<int>(gridRings.neighbours(14).size()));
    const Positions stretched = grid.positions * Eigen::Vector3d(1.2, 0.9, 1.0).asDiagonal();
    for (const Eigen::Matrix3d& t : gridBasis.transforms(stretched)) {
        EXPECT_TRUE(t.allFinite());
        EXPECT_NEAR(t(0, 0), 1.2, 1e-3);
        EXPECT_NEAR(t(1, 1), 0.9, 1e-3);
    }
}

Eigen::SparseMatrix<double> randomSpd(int n, unsigned seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_int_distribution<int> pick(0, n - 1);
    std::vector<Eigen::Triplet<double>> entries;
    for (int k = 0; k < 4 * n; ++k) entries.emplace_back(pick(rng), pick(rng), u(rng));
    Eigen::SparseMatrix<double> b(n, n);
    b.setFromTriplets(entries.begin(), entries.end());
    Eigen::SparseMatrix<double> identity(n, n);
    identity.setIdentity();
    return Eigen::SparseMatrix<double>(b.transpose() * b) + 0.1 * identity;
}

class PrefactoredSolverBackends : public ::testing::TestWithParam<SolverBackend> {};

TEST_P(PrefactoredSolverBackends, SolvesManyRightHandSides) {
    const Eigen::SparseMatrix<double> a = randomSpd(300, 5);
    const PrefactoredSolver solver(a, GetParam());
    std::mt19937 rng(9);
    std::normal_distribution<double> g;
    Eigen::MatrixXd rhs(300, 7);
    for (Eigen::Index i = 0; i < rhs.size(); ++i) rhs.data()[i] = g(rng);
    const Eigen::MatrixXd x = solver.solve(rhs);
    EXPECT_LT(solver.residual(x, rhs), 1e-10);
    EXPECT_LT((Eigen::MatrixXd(a) * x - rhs).norm() / rhs.norm(), 1e-10);
    // The residual of a wrong solution: the worst column's |A x - b| / |b|, as a dense product gives it.
    Eigen::MatrixXd wrong = x;
    wrong.col(5) *= 1.01;
    wrong(17, 2) += 0.5;
    const Eigen::MatrixXd product = Eigen::MatrixXd(a) * wrong - rhs;
    double expected = 0.0;
    for (Eigen::Index c = 0; c < rhs.cols(); ++c) {
        expected = std::max(expected, product.col(c).norm() / rhs.col(c).norm());
    }
    EXPECT_GT(expected, 1e-3);
    EXPECT_NEAR(solver.residual(wrong, rhs), expected, 1e-12 * expected);
    const Eigen::MatrixXd again = solver.solve(rhs.col(3));
    EXPECT_LT((again - x.col(3)).norm(), 1e-10 * x.col(3).norm());
    EXPECT_THROW(solver.solve(Eigen::MatrixXd::Ones(299, 1)), SolverError);
    Eigen::MatrixXd bad = rhs;
    bad(4, 2) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(solver.solve(bad), SolverError);
}

TEST(PrefactoredSolverLdlt, BitIdenticalToEigenForAnyColumnCount) {
    // The row-major gathering sweeps promise Eigen's operations in Eigen's order for every column, whatever block
    // (padded to a multiple of 4 columns, 1 to 8 vectors wide) the column is solved in.
    const Eigen::SparseMatrix<double> a = randomSpd(400, 7);
    const PrefactoredSolver solver(a, SolverBackend::EigenLdlt);
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> eigen(a);
    std::mt19937 rng(3);
    std::normal_distribution<double> g;
    for (const Eigen::Index columns : {1, 3, 4, 5, 8, 31, 33, 70}) {
        Eigen::MatrixXd rhs(400, columns);
        for (Eigen::Index i = 0; i < rhs.size(); ++i) rhs.data()[i] = g(rng);
        const Eigen::MatrixXd x = solver.solve(rhs);
        const Eigen::MatrixXd reference = eigen.solve(rhs);
        EXPECT_EQ(x, reference) << columns << " columns";
        for (const unsigned threads : {1U, 3U}) {
            EXPECT_EQ(solver.solve(rhs, threads), reference) << columns << " columns, " << threads << " threads";
            EXPECT_EQ(solver.residual(x, rhs, threads), solver.residual(x, rhs)) << threads << " threads";
        }
        const Eigen::Index last = columns - 1;
        EXPECT_EQ(Eigen::MatrixXd(solver.solve(rhs.col(last))), Eigen::MatrixXd(x.col(last))) << columns << " columns";
    }
}

TEST_P(PrefactoredSolverBackends, RejectsNonFiniteAndIndefiniteMatrices) {
    const SolverBackend backend = GetParam();
    Eigen::SparseMatrix<double> a = randomSpd(50, 2);
    a.coeffRef(3, 3) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(PrefactoredSolver(a, backend), SolverError);
    Eigen::SparseMatrix<double> indefinite = randomSpd(50, 2);
    indefinite.coeffRef(10, 10) = -1e3;
    EXPECT_THROW(PrefactoredSolver(indefinite, backend), SolverError);
    Eigen::SparseMatrix<double> singular(20, 20); // all zero but one entry
    singular.coeffRef(0, 0) = 1.0;
    EXPECT_THROW(PrefactoredSolver(singular, backend), SolverError);
    EXPECT_THROW(PrefactoredSolver(Eigen::SparseMatrix<double>(3, 4), backend), SolverError);
}

INSTANTIATE_TEST_SUITE_P(Backends, PrefactoredSolverBackends,
                         ::testing::Values(SolverBackend::Automatic, SolverBackend::EigenLdlt));

} // namespace
} // namespace facsmap
