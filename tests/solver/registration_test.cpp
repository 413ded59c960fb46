// Correspondence on procedural meshes: closest points, normals, Umeyama, ICP, nonrigid ICP, regions, reports.

#include "facsmap/registration/conform.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/registration/nonrigid_registration.hpp"
#include "facsmap/geometry/point_normals.hpp"
#include "facsmap/registration/registration_report.hpp"
#include "facsmap/registration/rigid_registration.hpp"
#include "facsmap/geometry/surface_query.hpp"
#include "facsmap/core/mesh_topology.hpp"
#include "facsmap/core/vertex_region.hpp"

// Private steps of the nonrigid registration (solver/registration/src).
#include "anderson_acceleration.hpp"
#include "fold_repair.hpp"
#include "nicp_system.hpp"
#include "vertex_rings.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <numbers>
#include <random>

namespace facsmap {
namespace {

// A bumpy height field z = h(x, y) on [-1, 1]^2, n x n vertices, as quads.
Mesh heightField(int n, double bump, double phase = 0.0) {
    Mesh m;
    m.positions.resize(n * n, 3);
    for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
            const double x = -1.0 + 2.0 * i / (n - 1);
            const double y = -1.0 + 2.0 * j / (n - 1);
            const double z = bump * (std::sin(2.0 * x + phase) * std::cos(1.5 * y) + 0.5 * x * x - 0.3 * y * y);
            m.positions.row(j * n + i) << x, y, z;
        }
    }
    for (int j = 0; j + 1 < n; ++j) {
        for (int i = 0; i + 1 < n; ++i) {
            const auto a = static_cast<std::uint32_t>(j * n + i);
            const auto nn = static_cast<std::uint32_t>(n);
            m.faces.add({a, a + 1, a + 1 + nn, a + nn});
        }
    }
    return m;
}

Similarity exampleSimilarity() {
    Similarity t;
    t.rotation =
        Eigen::AngleAxisd(30.0 * std::numbers::pi / 180.0, Eigen::Vector3d(1, 2, 0.5).normalized()).toRotationMatrix();
    t.scale = 10.0;                                       // cm -> mm
    t.translation = Eigen::Vector3d(1000.0, -20.0, 35.0); // one metre away
    return t;
}

TEST(ClosestPoint, MatchesBruteForceOnTheSurface) {
    const Mesh m = heightField(15, 0.3);
    const auto tris = m.triangles();
    const TriangleMeshQuery query(m.positions, tris);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1.3, 1.3);
    for (int k = 0; k < 300; ++k) {
        const Eigen::Vector3d q(u(rng), u(rng), u(rng) * 0.5);
        double best = std::numeric_limits<double>::infinity();
        for (const Triangle& t : tris) {
            Eigen::Vector3d b;
            const Eigen::Vector3d p =
                closestPointOnTriangle(q, m.positions.row(t[0]), m.positions.row(t[1]), m.positions.row(t[2]), b);
            best = std::min(best, (p - q).norm());
        }
        const SurfaceSample s = query.closest(q);
        EXPECT_NEAR(s.distance, best, 1e-12);
        const Triangle& t = tris[s.element];
        const Eigen::Vector3d fromBary = s.barycentric[0] * m.positions.row(t[0]).transpose() +
                                         s.barycentric[1] * m.positions.row(t[1]).transpose() +
                                         s.barycentric[2] * m.positions.row(t[2]).transpose();
        EXPECT_LT((fromBary - s.point).norm(), 1e-12);
        EXPECT_NEAR(s.barycentric.sum(), 1.0, 1e-12);
    }
}

TEST(ClosestPoint, AHintChangesNothingButTheSearch) {
    const Mesh m = heightField(15, 0.3);
    const auto tris = m.triangles();
    const TriangleMeshQuery query(m.positions, tris);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> u(-1.3, 1.3);
    std::uniform_int_distribution<std::uint32_t> anyTriangle(0, static_cast<std::uint32_t>(tris.size() - 1));
    for (int k = 0; k < 300; ++k) {
        const Eigen::Vector3d q(u(rng), u(rng), u(rng) * 0.5);
        const SurfaceSample plain = query.closest(q);
        // A good hint (the answer for a point nearby), a wrong one, and none.
        const SurfaceSample nearby = query.closest(q + Eigen::Vector3d(0.01, -0.02, 0.01));
        for (std::uint32_t hint : {nearby.element, anyTriangle(rng), std::numeric_limits<std::uint32_t>::max()}) {
            const SurfaceSample s = query.closest(q, hint);
            EXPECT_NEAR(s.distance, plain.distance, 1e-12);
            EXPECT_LT((s.point - plain.point).norm(), 1e-9);
            EXPECT_LT((s.normal - plain.normal).norm(), 1e-9);
            EXPECT_EQ(s.onBoundary, plain.onBoundary);
        }
    }
}

TEST(ClosestPoint, FlagsBoundaryOnlyOffTheEdge) {
    const Mesh m = heightField(9, 0.0);
    const TriangleMeshQuery query(m.positions, m.triangles());
    EXPECT_FALSE(query.closest({0.1, 0.2, 0.5}).onBoundary);
    EXPECT_TRUE(query.closest({1.5, 0.2, 0.1}).onBoundary);
    EXPECT_TRUE(query.closest({1.5, 1.5, 0.0}).onBoundary);
    EXPECT_NEAR(query.closest({1.5, 0.2, 0.0}).distance, 0.5, 1e-12);
}

TEST(ClosestPoint, PointCloudProjectsOnTheTangentPlane) {
    const Mesh m = heightField(41, 0.0);
    Positions normals = Positions::Zero(m.positions.rows(), 3);
    normals.col(2).setOnes();
    const PointCloudQuery query(m.positions, normals);
    const SurfaceSample s = query.closest({0.013, 0.021, 0.2});
    EXPECT_NEAR(s.distance, 0.2, 1e-12); // to the plane, not to the nearest sample
    EXPECT_GT(s.sampleDistance, 0.2);
}

TEST(PointNormals, PcaNormalsOfACloudAgreeWithTheMesh) {
    const Mesh m = heightField(60, 0.2);
    const Positions meshNormals = vertexNormals(m.positions, m.triangles());
    Positions pca = estimatePointNormals(m.positions, 12);
    orientNormalsLike(m.positions, pca, m.positions, meshNormals, 1.0);
    double worst = 1.0;
    for (Eigen::Index i = 0; i < pca.rows(); ++i) {
        worst = std::min(worst, pca.row(i).dot(meshNormals.row(i)));
    }
    EXPECT_GT(worst, 0.97);
    const std::vector<bool> edge = estimateCloudBoundary(m.positions, pca);
    EXPECT_TRUE(edge[0]);             // a corner
    EXPECT_FALSE(edge[30 * 60 + 30]); // the middle
}

TEST(Umeyama, RecoversAKnownSimilarityExactly) {
    std::mt19937 rng(3);
    std::normal_distribution<double> g;
    Positions from(20, 3);
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        from.row(i) << g(rng), g(rng), g(rng);
    }
    const Similarity t = exampleSimilarity();
    const Similarity got = umeyama(from, t.apply(from));
    EXPECT_NEAR(got.scale, t.scale, 1e-10);
    EXPECT_LT((got.rotation - t.rotation).norm(), 1e-12);
    EXPECT_LT((got.translation - t.translation).norm(), 1e-9);
    const Similarity back = got.then(got.inverse());
    EXPECT_LT((back.apply(Positions(from)) - from).norm(), 1e-9);
}

TEST(Umeyama, RejectsTooFewOrCollinearPoints) {
    Positions two(2, 3);
    two << 0, 0, 0, 1, 0, 0;
    EXPECT_THROW(umeyama(two, two), InvalidInput);
    Positions line(4, 3);
    line << 0, 0, 0, 1, 0, 0, 2, 0, 0, 3, 0, 0;
    EXPECT_THROW(umeyama(line, line), InvalidInput);
}

TEST(RigidIcp, RecoversRotationScaleAndTranslationFromRoughLandmarks) {
    const Mesh surface = heightField(40, 0.35);
    const Similarity truth = exampleSimilarity();
    Mesh target = surface;
    target.positions = truth.apply(surface.positions);
    const TriangleMeshQuery query(target.positions, target.triangles());
    // Landmarks with noise (5% of the size): ICP must do the rest.
    std::mt19937 rng(11);
    std::normal_distribution<double> g(0.0, 0.05);
    const std::vector<Eigen::Index> ids{0, 39, 1560, 1599, 820, 300, 1200};
    Positions lmFrom(static_cast<Eigen::Index>(ids.size()), 3);
    Positions lmTo(lmFrom.rows(), 3);
    for (std::size_t k = 0; k < ids.size(); ++k) {
        lmFrom.row(static_cast<Eigen::Index>(k)) = surface.positions.row(ids[k]);
        const Eigen::Vector3d noisy =
            surface.positions.row(ids[k]).transpose() + Eigen::Vector3d(g(rng), g(rng), g(rng));
        lmTo.row(static_cast<Eigen::Index>(k)) = truth.apply(noisy).transpose();
    }
    const Similarity initial = umeyama(lmFrom, lmTo);
    EXPECT_GT((initial.rotation - truth.rotation).norm(), 1e-3); // the landmarks alone are off
    RigidIcpOptions options;
    options.landmarkShare = 0.0; // noisy landmarks would bias the optimum
    const RigidIcpResult r = rigidIcp(surface.positions, vertexNormals(surface.positions, surface.triangles()), query,
                                      initial, lmFrom, lmTo, options);
    EXPECT_NEAR(r.transform.scale, truth.scale, 1e-3 * truth.scale);
    EXPECT_LT((r.transform.rotation - truth.rotation).norm(), 1e-3);
    EXPECT_LT((r.transform.apply(surface.positions) - target.positions).rowwise().norm().maxCoeff(),
              0.01 * truth.scale);
}

TEST(PointNormals, OnePassGivesWhatTheTwoCallsGive) {
    // A cloud in random order (as scans and samplers give them): the one-pass version works in its own order.
    const Mesh m = heightField(50, 0.2);
    std::vector<Eigen::Index> shuffle(static_cast<std::size_t>(m.positions.rows()));
    std::iota(shuffle.begin(), shuffle.end(), Eigen::Index{0});
    std::mt19937 rng(5);
    std::shuffle(shuffle.begin(), shuffle.end(), rng);
    Positions cloud(m.positions.rows(), 3);
    for (std::size_t k = 0; k < shuffle.size(); ++k) {
        cloud.row(static_cast<Eigen::Index>(k)) = m.positions.row(shuffle[k]);
    }
    const Positions normals = estimatePointNormals(cloud, 12);
    const std::vector<bool> edge = estimateCloudBoundary(cloud, normals, 16, 0.5);
    const CloudNormals both = estimateCloudNormals(cloud, 12, 16, 0.5);
    ASSERT_EQ(both.normals.rows(), normals.rows());
    EXPECT_LT((both.normals - normals).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_EQ(both.boundary, edge);
    EXPECT_GT(std::count(edge.begin(), edge.end(), true), 0);
    EXPECT_THROW(estimateCloudNormals(cloud, 2), InvalidInput);
}

TEST(NonrigidIcp, FitsADeformedSurfaceKeepingCorrespondence) {
    const Mesh templ = heightField(30, 0.2);
    Mesh target = heightField(60, 0.2);
    // A smooth nonrigid change of shape: stretch, bend and a bump.
    auto deform = [](const Eigen::Vector3d& p) {
        return Eigen::Vector3d(1.1 * p.x() + 0.05 * p.y() * p.y(), 0.95 * p.y(),
                               p.z() + 0.15 * std::exp(-4.0 * (p.x() * p.x() + p.y() * p.y())) + 0.1 * p.x() * p.y());
    };
    for (Eigen::Index i = 0; i < target.positions.rows(); ++i) {
        target.positions.row(i) = deform(target.positions.row(i).transpose()).transpose();
    }
    const TriangleMeshQuery query(target.positions, target.triangles());
    const std::vector<std::uint32_t> lm{0, 29, 870, 899, 435, 120, 750};
    Positions lmTo(static_cast<Eigen::Index>(lm.size()), 3);
    for (std::size_t k = 0; k < lm.size(); ++k) {
        lmTo.row(static_cast<Eigen::Index>(k)) = deform(templ.positions.row(lm[k]).transpose()).transpose();
    }
    const auto tris = templ.triangles();
    // Accelerated (the default) and plain inner iterations must both fit.
    for (const int depth : {NonrigidOptions{}.andersonDepth, 0}) {
        NonrigidOptions options;
        options.andersonDepth = depth;
        const NonrigidResult r = nonrigidRegister(templ.positions, tris, query, lm, lmTo, options);
        ASSERT_EQ(r.stages.size(), options.stiffness.size());
        EXPECT_GT(r.factorNonzeros, 0.0);
        double surface2 = 0.0;
        double corr2 = 0.0;
        // Over the interior: the outer rings of the template take no data term (template boundary) by design.
        double n = 0.0;
        for (Eigen::Index i = 0; i < r.positions.rows(); ++i) {
            const Eigen::Index gi = i % 30;
            const Eigen::Index gj = i / 30;
            if (gi < 3 || gj < 3 || gi > 26 || gj > 26) {
                continue;
            }
            surface2 += std::pow(query.distanceTo(r.positions.row(i).transpose()), 2);
            corr2 += (r.positions.row(i).transpose() - deform(templ.positions.row(i).transpose())).squaredNorm();
            n += 1.0;
        }
        std::printf("[ grid     ] Anderson depth %d: interior surface RMS %.5f, correspondence RMS %.5f\n", depth,
                    std::sqrt(surface2 / n), std::sqrt(corr2 / n));
        EXPECT_LT(std::sqrt(surface2 / n), 2e-3); // measured 0.00029 both ways
        // A smooth patch with 7 landmarks leaves tangential sliding to the stiffness, which resists the 10% stretch:
        // the energy's minimum is not the true correspondence, and the nearer a run gets to it the larger this
        // error (plain steps, 8 / 15 / 60 a stage: 0.025 / 0.042 / 0.099). Anderson acceleration gets nearer in 8
        // (measured 0.081), so its bound is looser than about one grid spacing (0.069), the bound of plain steps.
        EXPECT_LT(std::sqrt(corr2 / n), depth == 0 ? 0.07 : 0.09);
        const TriangleQuality q = triangleQuality(templ.positions, r.positions, tris);
        EXPECT_EQ(q.degenerate, 0U);
        EXPECT_EQ(q.flipped, 0U);
    }
}

TEST(NonrigidIcp, UnsignedNormalsFitACloudWhoseNormalSignsAreGuessedWrong) {
    // A cloud's estimated normals have no sign; where the guess is wrong on a patch (an ear fold on a real face), the
    // signed normal test rejects every pair there and the patch floats on stiffness. The unsigned test fits it.
    const Mesh templ = heightField(30, 0.2);
    const Mesh target = heightField(60, 0.2, 0.3);
    Positions normals = vertexNormals(target.positions, target.triangles());
    auto inPatch = [](const Eigen::Vector3d& p) { return std::abs(p.x() - 0.6) < 0.2 && std::abs(p.y() - 0.5) < 0.2; };
    for (Eigen::Index i = 0; i < normals.rows(); ++i) {
        if (inPatch(target.positions.row(i).transpose())) normals.row(i) *= -1.0;
    }
    const PointCloudQuery cloud(target.positions, normals);
    const TriangleMeshQuery surface(target.positions, target.triangles());
    const std::vector<std::uint32_t> lm{0, 29, 870, 899, 435};
    Positions lmTo(static_cast<Eigen::Index>(lm.size()), 3);
    for (std::size_t k = 0; k < lm.size(); ++k) {
        lmTo.row(static_cast<Eigen::Index>(k)) =
            surface.closest(templ.positions.row(lm[k]).transpose()).point.transpose();
    }
    double patchRms[2] = {0.0, 0.0};
    for (const bool unsignedNormals : {false, true}) {
        NonrigidOptions options;
        options.unsignedTargetNormals = unsignedNormals;
        const NonrigidResult r = nonrigidRegister(templ.positions, templ.triangles(), cloud, lm, lmTo, options);
        double sum2 = 0.0;
        int count = 0;
        for (Eigen::Index i = 0; i < r.positions.rows(); ++i) {
            if (!inPatch(templ.positions.row(i).transpose())) continue;
            sum2 += std::pow(surface.distanceTo(r.positions.row(i).transpose()), 2);
            ++count;
        }
        ASSERT_GT(count, 10);
        patchRms[unsignedNormals ? 1 : 0] = std::sqrt(sum2 / count);
    }
    std::printf("[ cloud    ] flipped-normal patch surface RMS: signed %.5f, unsigned %.5f\n", patchRms[0],
                patchRms[1]);
    EXPECT_LT(patchRms[1], 5e-4);              // measured 0.00016
    EXPECT_GT(patchRms[0], 3.0 * patchRms[1]); // the signed test leaves the patch off the surface (measured 0.00071)
}

TEST(NonrigidIcp, FoldRepairUnfoldsWhatALandmarkTurnedOver) {
    // A flat patch whose centre landmark is pulled 0.4 (5.8 grid spacings) sideways while the data term holds its
    // neighbours in the plane: the soft last stage turns triangles over around it (measured 2 flipped); the
    // repair rounds stiffen the edges there until the patch moves as one (4 rounds).
    const Mesh templ = heightField(30, 0.0);
    const Mesh target = heightField(60, 0.0);
    const TriangleMeshQuery query(target.positions, target.triangles());
    const auto tris = templ.triangles();
    const std::vector<std::uint32_t> lm{0, 29, 870, 899, 435};
    Positions lmTo(static_cast<Eigen::Index>(lm.size()), 3);
    for (std::size_t k = 0; k < lm.size(); ++k) {
        lmTo.row(static_cast<Eigen::Index>(k)) = templ.positions.row(lm[k]);
    }
    lmTo(4, 0) += 0.4;
    NonrigidOptions plain;
    plain.foldRepairRounds = 0;
    const NonrigidResult folded = nonrigidRegister(templ.positions, tris, query, lm, lmTo, plain);
    const TriangleQuality before = triangleQuality(templ.positions, folded.positions, tris);
    EXPECT_GT(before.flipped + before.degenerate, 0U);
    const NonrigidResult repaired = nonrigidRegister(templ.positions, tris, query, lm, lmTo);
    const TriangleQuality after = triangleQuality(templ.positions, repaired.positions, tris);
    EXPECT_EQ(after.flipped + after.degenerate, 0U);
    ASSERT_GT(repaired.stages.size(), NonrigidOptions{}.stiffness.size());
    EXPECT_TRUE(repaired.stages.back().foldRepair);
    // Still on the surface, away from the template's rim (no data term there, by design).
    double worst = 0.0;
    for (Eigen::Index i = 0; i < repaired.positions.rows(); ++i) {
        if (i % 30 >= 3 && i / 30 >= 3 && i % 30 <= 26 && i / 30 <= 26) {
            worst = std::max(worst, query.distanceTo(repaired.positions.row(i).transpose()));
        }
    }
    std::printf("[ fold     ] before: %zu flipped, %zu degenerate; after: worst interior distance %.5f\n",
                before.flipped, before.degenerate, worst);
    EXPECT_LT(worst, 1e-3);
}

TEST(NonrigidIcp, RejectsBadInput) {
    const Mesh templ = heightField(5, 0.1);
    const TriangleMeshQuery query(templ.positions, templ.triangles());
    const std::vector<std::uint32_t> lm{100};
    Positions lmTo = Positions::Zero(1, 3);
    EXPECT_THROW(nonrigidRegister(templ.positions, templ.triangles(), query, lm, lmTo), InvalidInput);
    EXPECT_THROW(nonrigidRegister(templ.positions, {}, query, {}, Positions(0, 3)), InvalidInput);
}

TEST(VertexRegion, ParsesRangesAndCutsWholeFaces) {
    EXPECT_EQ(parseVertexRanges("0-2,5, 4-4", 6), (std::vector<std::uint32_t>{0, 1, 2, 4, 5}));
    EXPECT_THROW(parseVertexRanges("0-6", 6), InvalidInput);
    EXPECT_THROW(parseVertexRanges("3-1", 6), InvalidInput);
    EXPECT_THROW(parseVertexRanges("a-b", 6), InvalidInput);
    EXPECT_THROW(parseVertexRanges("", 6), InvalidInput);
    const Mesh m = heightField(3, 0.0); // 4 quads
    const SubMesh sub = cutToVertices(m, parseVertexRanges("0-5", 9));
    EXPECT_EQ(sub.mesh.vertexCount(), 6U);
    EXPECT_EQ(sub.mesh.faces.size(), 2U);
    EXPECT_EQ(sub.fromOriginal[7], -1);
}

TEST(RegistrationReport, StatisticsAndTriangleQuality) {
    const std::vector<double> d{1, 2, 3, 4, std::nan("")};
    const DistanceStats s = distanceStats(d);
    EXPECT_EQ(s.count, 4U);
    EXPECT_DOUBLE_EQ(s.mean, 2.5);
    EXPECT_DOUBLE_EQ(s.max, 4.0);
    EXPECT_DOUBLE_EQ(s.rms, std::sqrt(7.5));
    Positions ref(3, 3);
    ref << 0, 0, 0, 1, 0, 0, 0, 1, 0;
    Positions flipped = ref;
    flipped.row(2) << 0, -1, 0;
    Positions flat = ref;
    flat.row(2) << 0.5, 1e-6, 0;
    const std::vector<Triangle> t{{0, 1, 2}};
    EXPECT_EQ(triangleQuality(ref, flipped, t).flipped, 1U);
    EXPECT_EQ(triangleQuality(ref, flat, t).degenerate, 1U);
    EXPECT_EQ(triangleQuality(ref, ref, t).degenerate + triangleQuality(ref, ref, t).flipped, 0U);
}

Landmarks gridLandmarks(const std::vector<std::uint32_t>& ids) {
    Landmarks l;
    const char* names[] = {"a", "b", "c", "d", "e", "f", "g"};
    for (std::size_t k = 0; k < ids.size(); ++k) {
        l.byName[names[k]].vertex = ids[k];
    }
    return l;
}

TEST(Conform, FailsClearlyOnBadInput) {
    const Mesh templ = heightField(12, 0.2);
    const Landmarks four = gridLandmarks({0, 11, 132, 143});
    EXPECT_THROW(conformTemplate(templ, four, templ, four), InvalidInput); // fewer than 5 in common
    const Landmarks five = gridLandmarks({0, 11, 132, 143, 70});
    const Landmarks outOfRange = gridLandmarks({0, 11, 132, 143, 700});
    EXPECT_THROW(conformTemplate(templ, five, templ, outOfRange), InvalidInput);
    Mesh far = templ;
    far.positions.array() += 100.0; // no target data near the landmarks
    Landmarks positional;
    for (const auto& [name, lm] : five.byName) {
        positional.byName[name].position = templ.positions.row(*lm.vertex).transpose();
    }
    EXPECT_THROW(conformTemplate(templ, five, far, positional), InvalidInput);
    Mesh flat = templ;
    flat.positions.col(0).setZero();
    flat.positions.col(1).setZero();
    EXPECT_THROW(conformTemplate(flat, five, templ, five), InvalidInput); // degenerate template

    // The messages say which side is wrong and how (the CLI adds the file names).
    auto expectMessage = [](const auto& call, const std::string& part) {
        try {
            call();
            ADD_FAILURE() << "no InvalidInput; expected one saying '" << part << "'";
        } catch (const InvalidInput& e) {
            EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
        }
    };
    Landmarks onALine;
    for (const auto& [name, lm] : five.byName) {
        onALine.byName[name].position = Eigen::Vector3d(0.1 * static_cast<double>(*lm.vertex % 7), 0.0, 0.0);
    }
    expectMessage([&] { conformTemplate(templ, five, templ, onALine); }, "target landmarks: the 5 in common");
    expectMessage([&] { conformTemplate(templ, five, templ, onALine); }, "lie on one point or one line");
    Mesh collapsed = templ;
    collapsed.positions.rowwise() = Eigen::RowVector3d(1.0, 2.0, 3.0);
    expectMessage([&] { conformTemplate(templ, five, collapsed, five); }, "target: all its 144 points coincide");
}

TEST(Conform, ReportsTemplateLandmarksTheTargetLacks) {
    const Mesh templ = heightField(12, 0.2);
    const Landmarks six = gridLandmarks({0, 11, 132, 143, 70, 30});
    const Landmarks five = gridLandmarks({0, 11, 132, 143, 70});
    const ConformResult r = conformTemplate(templ, six, templ, five);
    EXPECT_EQ(r.report.unmatchedLandmarks, std::vector<std::string>{"f"});
    EXPECT_EQ(r.report.landmarks.size(), 5U);
    EXPECT_NE(reportToJson(r.report).find("\"unmatched_template_landmarks\": [\n    \"f\""), std::string::npos)
        << reportToJson(r.report);
    EXPECT_TRUE(conformTemplate(templ, five, templ, six).report.unmatchedLandmarks.empty()); // extra target ones
}

TEST(Conform, PointCloudTargetInAnotherPose) {
    const Mesh templ = heightField(25, 0.25);
    Mesh dense = heightField(80, 0.25, 0.15);
    const Similarity pose = exampleSimilarity();
    Mesh cloud;
    cloud.positions = pose.apply(dense.positions);
    const Landmarks lmT = gridLandmarks({0, 24, 600, 624, 312, 100});
    Landmarks lmX;
    for (const auto& [name, lm] : lmT.byName) {
        const Eigen::Vector3d p = templ.positions.row(*lm.vertex).transpose();
        const Eigen::Vector3d onDense(
            p.x(), p.y(),
            0.25 * (std::sin(2.0 * p.x() + 0.15) * std::cos(1.5 * p.y()) + 0.5 * p.x() * p.x() - 0.3 * p.y() * p.y()));
        lmX.byName[name].position = pose.apply(onDense);
    }
    const ConformResult r = conformTemplate(templ, lmT, cloud, lmX);
    EXPECT_TRUE(r.report.targetNormalsEstimated);
    EXPECT_NEAR(r.rigid.scale, 10.0, 0.3);
    const TriangleMeshQuery truth(pose.apply(dense.positions), dense.triangles());
    double sum2 = 0.0;
    for (Eigen::Index i = 0; i < r.positions.rows(); ++i) {
        sum2 += std::pow(truth.distanceTo(r.positions.row(i).transpose()), 2);
    }
    const double rms = std::sqrt(sum2 / static_cast<double>(r.positions.rows()));
    std::printf("[ patch    ] surface RMS %.5f (patch size %.1f)\n", rms, 2.0 * pose.scale);
    EXPECT_LT(rms, 0.005 * pose.scale); // 0.25% of the patch size (measured 0.039 = 0.2%)
    EXPECT_EQ(r.report.triangles.degenerate + r.report.triangles.flipped, 0U);
    EXPECT_NE(reportToJson(r.report).find("\"stages\""), std::string::npos);
}

TEST(Conform, ResultDoesNotDependOnThreads) {
    // Every stage (cloud normals, rigid, nonrigid, report) runs on ConformOptions::threads; each point's query is
    // written by one thread and its hint chain does not cross a thread's range, so the fit is the same bits.
    // Large enough for every parallel loop to split (at least 2,048 items a thread): 4,225 template vertices,
    // 10,000 cloud points.
    const Mesh templ = heightField(65, 0.25);
    Mesh dense = heightField(100, 0.25, 0.15);
    Mesh cloud;
    cloud.positions = dense.positions;
    const Landmarks lmT = gridLandmarks({0, 64, 4160, 4224, 2112, 400});
    Landmarks lmX;
    for (const auto& [name, lm] : lmT.byName) {
        const Eigen::Vector3d p = templ.positions.row(*lm.vertex).transpose();
        lmX.byName[name].position = Eigen::Vector3d(
            p.x(), p.y(),
            0.25 * (std::sin(2.0 * p.x() + 0.15) * std::cos(1.5 * p.y()) + 0.5 * p.x() * p.x() - 0.3 * p.y() * p.y()));
    }
    ConformOptions one;
    one.threads = 1;
    const ConformResult reference = conformTemplate(templ, lmT, cloud, lmX, one);
    for (const unsigned threads : {2U, 3U}) {
        ConformOptions options;
        options.threads = threads;
        const ConformResult r = conformTemplate(templ, lmT, cloud, lmX, options);
        EXPECT_EQ(r.positions, reference.positions) << threads << " threads";
        EXPECT_EQ(r.distance, reference.distance) << threads << " threads";
    }
}

// The NICP's steps one by one, on meshes small enough to check by hand.

// Two triangles of the unit square (0, 1, 2), (0, 2, 3), diagonal 0-2.
Positions unitSquare() {
    Positions p(4, 3);
    p << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
    return p;
}

TEST(NicpSteps, SystemEnergyAndSolveOfAUniformShift) {
    const Positions rest = unitSquare();
    const std::vector<Triangle> tris{{0, 1, 2}, {0, 2, 3}};
    Faces faces;
    for (const Triangle& t : tris) faces.add(t);
    const std::vector<std::uint32_t> landmarks{1};
    Positions landmarkGoal(1, 3);
    const Eigen::RowVector3d shift(0.1, -0.2, 0.3);
    landmarkGoal.row(0) = rest.row(1) + shift;
    const std::vector<Edge> edges = edgesOf(faces);
    ASSERT_EQ(edges.size(), 5U);
    NicpSystem system(rest, edges, std::vector<double>(edges.size(), 1.0), 1.0, landmarks, landmarkGoal);
    const Eigen::MatrixXd x = system.identityAffines();
    EXPECT_EQ(system.deformed(x), rest);
    NicpPairs pairs{rest.rowwise() + shift, {1.0, 1.0, 0.0, 1.0}}; // vertex 2 has no pair
    // E at the identity: three pairs and a landmark each |shift|^2 off, no stiffness (all affines equal).
    const double alpha = 2.0;
    const double beta = 3.0;
    EXPECT_NEAR(system.energy(alpha, beta, x, rest, pairs), (3.0 + beta * beta) * shift.squaredNorm(), 1e-12);
    // The minimiser moves every vertex by the shift: E = 0 up to the Tikhonov term.
    system.assemble(alpha, beta, pairs.weight);
    const Eigen::MatrixXd dense = Eigen::MatrixXd(system.matrix());
    EXPECT_LT((dense - dense.transpose()).norm(), 1e-12);
    const Eigen::MatrixXd solved = dense.ldlt().solve(system.rightHandSide(beta, x, pairs.weight, pairs, rest));
    const Positions moved = system.deformed(solved);
    EXPECT_LT(((moved - rest).rowwise() - shift).cwiseAbs().maxCoeff(), 1e-6);
    EXPECT_LT(system.energy(alpha, beta, solved, moved, pairs), 1e-12);
    // Stiffer edges weigh the same differences of affines more.
    Eigen::MatrixXd bent = x;
    bent(system.rowOf(3) + 3, 2) = 0.5; // vertex 3 translated along z
    const double soft = system.energy(alpha, beta, bent, system.deformed(bent), pairs);
    system.stiffen(std::vector<bool>{true, false, true, true}, 4.0); // edges 0-2, 0-3, 2-3 (vertex 3's: 0-3, 2-3)
    const double stiff = system.energy(alpha, beta, bent, system.deformed(bent), pairs);
    EXPECT_NEAR(stiff - soft, 3.0 * alpha * alpha * 2.0 * 0.25, 1e-12); // 2 edges of 0.5^2, 4 - 1 = 3 times more
}

TEST(NicpSteps, WithinRingsGrowsByEdges) {
    // A strip of the 6 triangles (k, k + 1, k + 2): vertex k's neighbours are k - 2 .. k + 2.
    Faces faces;
    for (std::uint32_t k = 0; k + 2 < 8; ++k) faces.add({k, k + 1, k + 2});
    const VertexAdjacency adjacency = vertexAdjacency(faces, 8);
    std::vector<bool> seed(8, false);
    seed[0] = true;
    EXPECT_EQ(withinRings(seed, adjacency, 0), seed);
    EXPECT_EQ(withinRings(seed, adjacency, 1),
              (std::vector<bool>{true, true, true, false, false, false, false, false}));
    EXPECT_EQ(withinRings(seed, adjacency, 2), (std::vector<bool>{true, true, true, true, true, false, false, false}));
}

TEST(NicpSteps, CountFoldsMarksTheTurnedTriangle) {
    const Positions rest = unitSquare();
    const std::vector<Triangle> tris{{0, 1, 2}, {0, 2, 3}};
    std::vector<bool> folded(4, true);
    EXPECT_EQ(countFolds(rest, rest, tris, folded), 0U);
    EXPECT_EQ(folded, std::vector<bool>(4, false));
    Positions current = rest;
    current.row(3) << 1.5, -0.5, 0.0; // across the diagonal: (0, 2, 3) turns over, (0, 1, 2) stays
    EXPECT_EQ(countFolds(rest, current, tris, folded), 1U);
    EXPECT_EQ(folded, (std::vector<bool>{true, false, true, true}));
}

TEST(NicpSteps, AndersonSolvesALinearFixedPointInFewSteps) {
    // x <- M x + c contracts slowly (0.95); with the whole history Anderson's extrapolation is exact after
    // dimension + 1 steps, where plain steps are still 0.95^k off.
    Eigen::Matrix3d m;
    m << 0.95, 0.02, 0.0, 0.0, 0.7, 0.1, 0.05, 0.0, 0.5;
    const Eigen::Vector3d c(1.0, -2.0, 0.5);
    const Eigen::Vector3d fixedPoint = (Eigen::Matrix3d::Identity() - m).lu().solve(c);
    AndersonAcceleration anderson(5);
    Eigen::MatrixXd x = Eigen::MatrixXd::Zero(3, 1);
    Eigen::MatrixXd plain = x;
    for (int k = 0; k < 6; ++k) {
        const Eigen::MatrixXd g = m * x + c;
        anderson.step(x, g);
        plain = m * plain + c;
    }
    EXPECT_LT((x - fixedPoint).norm(), 1e-8 * fixedPoint.norm());
    EXPECT_GT((plain - fixedPoint).norm(), 0.1 * fixedPoint.norm());
    AndersonAcceleration none(0); // depth 0: plain steps
    Eigen::MatrixXd y = Eigen::MatrixXd::Zero(3, 1);
    EXPECT_FALSE(none.step(y, m * y + c));
    EXPECT_EQ(y, (m * Eigen::MatrixXd::Zero(3, 1) + c).eval());
}

} // namespace
} // namespace facsmap
