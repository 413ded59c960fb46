#include "procedural_meshes.hpp"
#include "test_data.hpp"

#include "facsmap/transfer/deviation_transfer.hpp"
#include "facsmap/transfer/transfer_cache.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/io/mesh_io.hpp"

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <numeric>

namespace facsmap {
namespace {

// A smooth local "expression" of a bumpy grid: a compactly supported push along z and a sideways slide, so the
// vertices outside its support are exactly still (the anchors).
Positions expression(const Positions& neutral, double cx, double cy, double amount) {
    Positions shape = neutral;
    for (Eigen::Index i = 0; i < neutral.rows(); ++i) {
        const double dx = neutral(i, 0) - cx, dy = neutral(i, 1) - cy;
        const double s = std::max(0.0, 1.0 - (dx * dx + dy * dy) / 0.09);
        const double g = s * s * s;
        shape(i, 2) += amount * g;
        shape(i, 0) += 0.5 * amount * g;
    }
    return shape;
}

TEST(DeviationTransfer, IdenticalTargetReproducesTheSource) {
    const Mesh grid = test::bumpyGrid(25, 0.3);
    const auto triangles = grid.triangles();
    const std::vector<Positions> shapes = {expression(grid.positions, 0.4, 0.5, 0.1),
                                           expression(grid.positions, 0.6, 0.4, -0.05)};
    const auto anchors = stillVertices(grid.positions, shapes, 0.0); // exactly still only
    ASSERT_FALSE(anchors.empty());
    for (const TransferMode mode : {TransferMode::Residual, TransferMode::Plain}) {
        DeviationTransferOptions options;
        options.mode = mode;
        options.normalWeight = mode == TransferMode::Plain ? 1.0 : 0.0;    // exercise both system shapes
        options.transformSmoothing = mode == TransferMode::Plain ? 0 : 20; // smoothing needs the carried residual
        const DeviationTransfer transfer(grid.positions, triangles, anchors, options);
        const TransferResult result = transfer.transfer(grid.positions, shapes);
        ASSERT_EQ(result.displacements.size(), 2u);
        EXPECT_LT(result.solveResidual, 1e-8);
        for (std::size_t k = 0; k < shapes.size(); ++k) {
            const Positions reference = shapes[k] - grid.positions;
            const double relative = (result.displacements[k] - reference).norm() / reference.norm();
            if (mode == TransferMode::Residual) {
                EXPECT_LT(relative, 1e-6) << "shape " << k;
            } else {
                EXPECT_LT(relative, 0.1) << "shape " << k; // the plain 1-ring fit loses some detail
            }
        }
    }
}

TEST(DeviationTransfer, FollowsARotatedAndScaledTarget) {
    const Mesh grid = test::bumpyGrid(21, 0.3);
    const auto triangles = grid.triangles();
    const std::vector<Positions> shapes = {expression(grid.positions, 0.5, 0.5, 0.1)};
    const Eigen::Matrix3d similarity =
        1.7 * Eigen::AngleAxisd(0.9, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
    const Positions target = grid.positions * similarity.transpose();
    DeviationTransferOptions options;
    options.sourceToTarget = similarity;
    const DeviationTransfer transfer(target, triangles, stillVertices(grid.positions, shapes, 0.0), options);
    const TransferResult result = transfer.transfer(grid.positions, shapes);
    const Positions reference = (shapes[0] - grid.positions) * similarity.transpose();
    EXPECT_LT((result.displacements[0] - reference).norm() / reference.norm(), 1e-6);
}

TEST(DeviationTransfer, PreparedSourceTransformsGiveTheSameResult) {
    // A batch prepares the source's transforms once; every target must get exactly what a plain call gives it,
    // for any thread count.
    const Mesh grid = test::bumpyGrid(21, 0.3);
    const auto triangles = grid.triangles();
    const std::vector<Positions> shapes = {expression(grid.positions, 0.4, 0.5, 0.1),
                                           expression(grid.positions, 0.6, 0.4, -0.05),
                                           expression(grid.positions, 0.5, 0.6, 0.07)};
    const auto anchors = stillVertices(grid.positions, shapes, 0.0);
    Positions target = grid.positions;
    target.col(2) *= 1.4; // a different face: the transforms act on a different 1-ring
    for (const int passes : {0, 3, 20}) {
        DeviationTransferOptions options;
        options.transformSmoothing = passes;
        options.threads = 1;
        const DeviationTransfer transfer(target, triangles, anchors, options);
        const TransferSource source(grid.positions, triangles);
        const TransferResult plain = transfer.transfer(source, shapes);
        for (const unsigned threads : {1U, 3U}) {
            const SourceTransforms prepared(source, shapes, passes, threads);
            const TransferResult reused = transfer.transfer(source, prepared, shapes);
            ASSERT_EQ(reused.displacements.size(), shapes.size());
            for (std::size_t k = 0; k < shapes.size(); ++k) {
                EXPECT_EQ(reused.displacements[k], plain.displacements[k]) << "passes " << passes << " shape " << k;
            }
            if (passes == 0) {
                // Unsmoothed, each shape's deviations are its transforms minus I, in single precision.
                for (std::size_t k = 0; k < shapes.size(); ++k) {
                    const std::vector<float> deviations = prepared.deviations(k);
                    const std::vector<Eigen::Matrix3d> transforms = source.basis().transforms(shapes[k]);
                    ASSERT_EQ(deviations.size(), 9 * transforms.size());
                    for (std::size_t i = 0; i < transforms.size(); ++i) {
                        const Eigen::Matrix3d delta = transforms[i] - Eigen::Matrix3d::Identity();
                        for (int c = 0; c < 9; ++c) {
                            ASSERT_EQ(deviations[9 * i + static_cast<std::size_t>(c)],
                                      static_cast<float>(delta(c % 3, c / 3)))
                                << "shape " << k << " vertex " << i << " entry " << c;
                        }
                    }
                }
                EXPECT_THROW(prepared.deviations(shapes.size()), InvalidInput);
            }
        }
    }
    DeviationTransferOptions options;
    const DeviationTransfer transfer(target, triangles, anchors, options);
    const TransferSource source(grid.positions, triangles);
    const SourceTransforms otherSmoothing(source, shapes, options.transformSmoothing + 1);
    EXPECT_THROW(transfer.transfer(source, otherSmoothing, shapes), InvalidInput);
    const SourceTransforms fewerShapes(source, std::span<const Positions>(shapes.data(), 2),
                                       options.transformSmoothing);
    EXPECT_THROW(transfer.transfer(source, fewerShapes, shapes), InvalidInput);
    EXPECT_THROW(SourceTransforms(source, shapes, -1), InvalidInput);
}

TEST(DeviationTransfer, CacheSharesEqualSystemsAndGivesTheSameBits) {
    // A batch transfers one source onto many targets of one template: with uniform weights their matrices are equal
    // and the cache factors once; what each target gets must be exactly what a fresh transfer gives it.
    const Mesh grid = test::bumpyGrid(17, 0.3);
    const auto triangles = grid.triangles();
    const std::vector<Positions> shapes = {expression(grid.positions, 0.4, 0.5, 0.1),
                                           expression(grid.positions, 0.6, 0.4, -0.05)};
    const auto anchors = stillVertices(grid.positions, shapes, 0.0);
    DeviationTransferOptions options;
    options.threads = 1;
    TransferCache cache;
    for (const double depth : {1.4, 0.8, 1.1}) {
        Positions target = grid.positions;
        target.col(2) *= depth;
        const DeviationTransfer fresh(target, triangles, anchors, options);
        const TransferResult expected = fresh.transfer(grid.positions, shapes);
        const DeviationTransfer shared(target, triangles, anchors, options, &cache.factors());
        const TransferCache::PreparedSource prepared = cache.source(grid.positions, triangles, shapes, options);
        const TransferResult got = shared.transfer(*prepared.source, *prepared.transforms, shapes);
        ASSERT_EQ(got.displacements.size(), shapes.size());
        for (std::size_t k = 0; k < shapes.size(); ++k) {
            EXPECT_EQ(got.displacements[k], expected.displacements[k]) << "depth " << depth << " shape " << k;
        }
        EXPECT_EQ(got.solveResidual, expected.solveResidual);
    }
    EXPECT_EQ(cache.counts().factorsBuilt, 1U);
    EXPECT_EQ(cache.counts().factorsShared, 2U);
    EXPECT_EQ(cache.counts().sourcesBuilt, 1U);
    EXPECT_EQ(cache.counts().sourcesShared, 2U);

    // Other anchors, cotangent weights of another target, another shape or smoothing: built anew, never shared.
    std::vector<std::uint32_t> fewer(anchors.begin(),
                                     anchors.begin() + static_cast<std::ptrdiff_t>(anchors.size() / 2));
    (void)DeviationTransfer(grid.positions, triangles, fewer, options, &cache.factors());
    EXPECT_EQ(cache.counts().factorsBuilt, 2U);
    DeviationTransferOptions cotangent = options;
    cotangent.edgeWeighting = EdgeWeighting::Cotangent;
    Positions deeper = grid.positions;
    deeper.col(2) *= 1.5;
    (void)DeviationTransfer(grid.positions, triangles, anchors, cotangent, &cache.factors());
    (void)DeviationTransfer(deeper, triangles, anchors, cotangent, &cache.factors());
    EXPECT_EQ(cache.counts().factorsBuilt, 4U);
    std::vector<Positions> changed = shapes;
    changed[1](5, 2) += 1e-12;
    (void)cache.source(grid.positions, triangles, changed, options);
    DeviationTransferOptions smoother = options;
    smoother.transformSmoothing += 1;
    (void)cache.source(grid.positions, triangles, changed, smoother);
    EXPECT_EQ(cache.counts().sourcesBuilt, 3U);
    EXPECT_EQ(cache.counts().sourcesShared, 2U);
}

TEST(DeviationTransfer, ResultDoesNotDependOnThreadsOrBatching) {
    // The AUs are fitted and smoothed in batches of up to 8 per worker (how many per batch follows from the thread
    // count) and solved in column blocks spread over the cores: every AU's result must be the same bits anyway.
    const Mesh grid = test::bumpyGrid(15, 0.3);
    const auto triangles = grid.triangles();
    std::vector<Positions> shapes;
    for (int k = 0; k < 19; ++k) {
        shapes.push_back(expression(grid.positions, 0.3 + 0.02 * k, 0.4 + 0.01 * k, 0.05 + 0.003 * k));
    }
    const auto anchors = stillVertices(grid.positions, shapes, 0.0);
    Positions target = grid.positions;
    target.col(2) *= 1.3;
    const TransferSource source(grid.positions, triangles);
    // The default system, the plain one with the curvature-normal term, and one onto a rotated, scaled target.
    std::vector<DeviationTransferOptions> variants(3);
    variants[1].mode = TransferMode::Plain;
    variants[1].normalWeight = 1.0;
    variants[1].transformSmoothing = 0;
    variants[2].sourceToTarget = 1.7 * Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    for (std::size_t variant = 0; variant < variants.size(); ++variant) {
        DeviationTransferOptions one = variants[variant];
        one.threads = 1;
        const Positions variantTarget = target * one.sourceToTarget.transpose();
        const TransferResult reference =
            DeviationTransfer(variantTarget, triangles, anchors, one).transfer(source, shapes);
        for (const unsigned threads : {2U, 3U, 5U}) {
            DeviationTransferOptions options = variants[variant];
            options.threads = threads;
            const DeviationTransfer transfer(variantTarget, triangles, anchors, options);
            const TransferResult all = transfer.transfer(source, shapes);
            for (std::size_t k = 0; k < shapes.size(); ++k) {
                EXPECT_EQ(all.displacements[k], reference.displacements[k])
                    << "variant " << variant << ", " << threads << " threads, shape " << k;
            }
            // Alone, in a batch of its own.
            const TransferResult alone = transfer.transfer(source, std::span<const Positions>(shapes.data() + 7, 1));
            EXPECT_EQ(alone.displacements[0], reference.displacements[7]) << "variant " << variant << ", " << threads;
        }
    }
}

TEST(DeviationTransfer, RejectsBadInput) {
    const Mesh grid = test::bumpyGrid(8, 0.3);
    const auto triangles = grid.triangles();
    const std::vector<std::uint32_t> outOfRange = {1000};
    EXPECT_THROW(DeviationTransfer(grid.positions, triangles, outOfRange), InvalidInput);
    const std::vector<std::uint32_t> none;
    EXPECT_THROW(DeviationTransfer(grid.positions, triangles, none), SolverError); // no gauge: singular
    const std::vector<std::uint32_t> one = {0};
    const DeviationTransfer transfer(grid.positions, triangles, one);
    const std::vector<Positions> wrong = {Positions::Zero(3, 3)};
    EXPECT_THROW(transfer.transfer(grid.positions, wrong), InvalidInput);
}

// ICT: template = neutral skin region 0..11247 (faces inside it), source = ICT expressions, target = the peer
// identity (10 modes, w = numpy default_rng(0).standard_normal(10)), same topology: the conformed template IS the target.
struct IctCase {
    Positions neutral;
    std::vector<Triangle> triangles;
    std::vector<Positions> shapes;
    std::vector<std::string> names;
    Positions target;
};

IctCase loadIct(const std::filesystem::path& data) {
    namespace fs = std::filesystem;
    const fs::path ict = data / "ict-facekit";
    const Mesh neutral = readMesh(ict / "generic_neutral_mesh.obj");
    constexpr Eigen::Index skin = 11248;
    IctCase c;
    c.neutral = neutral.positions.topRows(skin);
    Faces faces;
    for (std::size_t f = 0; f < neutral.faces.size(); ++f) {
        const auto v = neutral.faces[f];
        if (std::all_of(v.begin(), v.end(), [](std::uint32_t i) { return i < skin; })) faces.add(v);
    }
    c.triangles = faces.triangulate(c.neutral);
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(ict / "expressions")) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
        c.shapes.push_back(readMesh(f).positions.topRows(skin));
        c.names.push_back(f.stem().string());
    }
    // numpy.random.default_rng(0).standard_normal(10): the weights of the peer figures.
    const double weights[10] = {0.12573022, -0.13210486, 0.64042265, 0.10490012,  -0.53566937,
                                0.36159505, 1.30400005,  0.94708096, -0.70373524, -1.26542147};
    c.target = c.neutral;
    for (int k = 0; k < 10; ++k) {
        char name[32];
        std::snprintf(name, sizeof(name), "identity%03d.obj", k);
        c.target += weights[k] * (readMesh(ict / "identities" / name).positions.topRows(skin) - c.neutral);
    }
    return c;
}

struct Scores {
    double median = 0.0;
    double worst = 0.0;
    std::string worstName;
};

// rel_err over the face region 0..9408; the reference is target + (E - neutral).
Scores score(const IctCase& c, const std::vector<Positions>& displacements) {
    std::vector<double> errors;
    for (std::size_t k = 0; k < c.shapes.size(); ++k) {
        const Positions reference = (c.shapes[k] - c.neutral).topRows(9409);
        errors.push_back((displacements[k].topRows(9409) - reference).norm() / reference.norm());
    }
    Scores s;
    if (errors.empty()) {
        return s;
    }
    const auto worst = std::max_element(errors.begin(), errors.end());
    s.worst = *worst;
    s.worstName = c.names[static_cast<std::size_t>(worst - errors.begin())];
    std::sort(errors.begin(), errors.end());
    s.median = errors[errors.size() / 2];
    return s;
}

TEST(DeviationTransferIct, SameTopologyTargetQualityAndGauge) {
    FACSMAP_REQUIRE_DATA(data);
    const IctCase c = loadIct(data);
    ASSERT_EQ(c.shapes.size(), 35u);
    const auto anchors = stillVertices(c.neutral, c.shapes, 1e-3);

    const DeviationTransfer transfer(c.target, c.triangles, anchors);
    const TransferResult result = transfer.transfer(c.neutral, c.shapes);
    EXPECT_LT(result.solveResidual, 1e-8);
    const Scores ours = score(c, result.displacements);

    DeviationTransferOptions plainOptions;
    plainOptions.mode = TransferMode::Plain;
    plainOptions.transformSmoothing = 0;
    plainOptions.normalWeight = 1.0;
    plainOptions.edgeWeighting = EdgeWeighting::Cotangent;
    const Scores plain = score(
        c, DeviationTransfer(c.target, c.triangles, anchors, plainOptions).transfer(c.neutral, c.shapes).displacements);

    std::vector<Positions> copied;
    for (const Positions& shape : c.shapes) copied.push_back(shape - c.neutral); // naive baseline
    const Scores naive = score(c, copied);
    std::printf("[ict same-topology] ours median %.4f worst %.4f (%s) | plain 1-ring median %.4f worst %.4f (%s) | "
                "naive copy median %.4f worst %.4f\n",
                ours.median, ours.worst, ours.worstName.c_str(), plain.median, plain.worst, plain.worstName.c_str(),
                naive.median, naive.worst);
    EXPECT_LE(ours.median, 0.03);
    EXPECT_LE(ours.worst, 0.06);
    EXPECT_LT(ours.median, plain.median);

    // Gauge: the head and neck (9409..11247) must not drift: its mean translation, against the source's own, stays
    // below 1% of the AU's largest motion. Blinks close the eye: the eyeBlink transfer error is within the goal too.
    double worstDrift = 0.0;
    for (std::size_t k = 0; k < c.shapes.size(); ++k) {
        const Positions reference = c.shapes[k] - c.neutral;
        const Eigen::RowVector3d drift =
            (result.displacements[k] - reference).middleRows(9409, 11248 - 9409).colwise().mean();
        worstDrift = std::max(worstDrift, drift.norm() / reference.rowwise().norm().maxCoeff());
    }
    std::printf("[ict gauge] worst far-region mean drift %.4f of the largest motion\n", worstDrift);
    EXPECT_LT(worstDrift, 0.01);
}

} // namespace
} // namespace facsmap
