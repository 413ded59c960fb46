#include "procedural_meshes.hpp"
#include "test_data.hpp"

#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/rig/rig_file.hpp"
#include "facsmap/binding/surface_binding.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <random>

namespace facsmap {
namespace {

struct Evaluated {
    Positions positions;
    Positions normals;
};

Evaluated evaluate(const Binding& binding, const Positions& dense, const Mesh& rest, const Positions& deformed) {
    const Positions restNormals = vertexNormals(rest.positions, binding.templateTriangles);
    const Positions deformedNormals = vertexNormals(deformed, binding.templateTriangles);
    Evaluated e;
    applyBinding(binding, dense, Positions(), rest.positions, restNormals, deformed, deformedNormals, e.positions,
                 e.normals);
    return e;
}

// q(0) of binding.hpp's formula on the rest template, evaluated in double.
Eigen::Vector3d restSurfacePoint(const Binding& binding, std::size_t i, const Positions& x, const Positions& normals) {
    const BoundPoint& b = binding.points[i];
    const Triangle& t = binding.templateTriangles[b.triangle];
    const double b0 = 1.0 - b.b1 - b.b2;
    const Eigen::Vector3d m =
        (b0 * normals.row(t[0]) + b.b1 * normals.row(t[1]) + b.b2 * normals.row(t[2])).normalized();
    return (b0 * x.row(t[0]) + b.b1 * x.row(t[1]) + b.b2 * x.row(t[2])).transpose() + b.offset * m;
}

TEST(Binding, TemplateVerticesBindWithZeroOffset) {
    const Mesh surface = test::bumpyGrid(15, 0.3);
    const Binding binding = bindToSurface(surface, surface.positions);
    ASSERT_EQ(binding.points.size(), surface.vertexCount());
    const Positions normals = vertexNormals(surface.positions, binding.templateTriangles);
    for (std::size_t i = 0; i < binding.points.size(); ++i) {
        EXPECT_NEAR(binding.points[i].offset, 0.0f, 1e-6f);
        EXPECT_FLOAT_EQ(binding.points[i].weight, 1.0f);
        EXPECT_LT((restSurfacePoint(binding, i, surface.positions, normals) -
                   surface.positions.row(static_cast<Eigen::Index>(i)).transpose())
                      .norm(),
                  1e-5);
    }
    // A translated template carries its own vertices along exactly.
    const Positions moved = surface.positions.rowwise() + Eigen::RowVector3d(0.1, -0.2, 0.05);
    const Evaluated e = evaluate(binding, surface.positions, surface, moved);
    EXPECT_LT((e.positions - moved).cwiseAbs().maxCoeff(), 1e-5);
}

// The dense mesh rig of the render benchmark: the template's triangles cut on a barycentric grid, points on shared
// edges and corners made once (a watertight subdivision), each bound exactly to its triangle.
TEST(Binding, SubdividedRigSharesEdgePointsAndFollowsTheTemplate) {
    const Mesh surface = test::bumpyGrid(6, 0.3);
    const std::vector<Triangle> triangles = surface.triangles();
    const int d = 4;
    const Rig rig = makeSubdividedRig(surface, {}, {}, {}, d);
    // A grid of n x n quads (2 n^2 triangles) cut d times is a grid of (n d + 1)^2 vertices and 2 (n d)^2 triangles.
    const auto n = static_cast<std::size_t>(std::lround(std::sqrt(triangles.size() / 2.0)));
    ASSERT_EQ(2 * n * n, triangles.size());
    EXPECT_EQ(rig.target.vertexCount(), (n * d + 1) * (n * d + 1));
    EXPECT_EQ(rig.target.faces.size(), 2 * n * n * d * d);
    EXPECT_EQ(rig.binding.points.size(), rig.target.vertexCount());
    // Deformed with the template, every dense vertex stays on it (the binding formula, offset 0).
    const Positions moved = surface.positions.rowwise() + Eigen::RowVector3d(0.1, -0.2, 0.05);
    const Evaluated e = evaluate(rig.binding, rig.target.positions, surface, moved);
    const Positions expected = rig.target.positions.rowwise() + Eigen::RowVector3d(0.1, -0.2, 0.05);
    EXPECT_LT((e.positions - expected).cwiseAbs().maxCoeff(), 1e-5);
    EXPECT_THROW((void)makeSubdividedRig(surface, {}, {}, {}, 0), InvalidInput);
}

TEST(Binding, OffsetPointsAreReproducedAndFollowTheSurface) {
    const Mesh sphere = test::icosphere(3, 1.0);
    std::mt19937 rng(3);
    std::normal_distribution<double> g;
    std::uniform_real_distribution<double> radius(0.97, 1.03);
    Positions dense(2000, 3);
    for (Eigen::Index i = 0; i < dense.rows(); ++i) {
        const Eigen::Vector3d d(g(rng), g(rng), g(rng));
        dense.row(i) = radius(rng) * d.normalized().transpose();
    }
    const Binding binding = bindToSurface(sphere, dense);
    const Positions normals = vertexNormals(sphere.positions, binding.templateTriangles);
    double worst = 0.0;
    for (std::size_t i = 0; i < binding.points.size(); ++i) {
        worst = std::max(worst, (restSurfacePoint(binding, i, sphere.positions, normals) -
                                 dense.row(static_cast<Eigen::Index>(i)).transpose())
                                    .norm());
        // Offsets are measured from the flat triangles, which sag up to ~0.004 inside the unit sphere.
        EXPECT_NEAR(binding.points[i].offset, dense.row(static_cast<Eigen::Index>(i)).norm() - 1.0, 6e-3);
    }
    EXPECT_LT(worst, 1e-5);
    // Scaling the sphere by 1.5 about its centre: points follow (offsets keep their length along the normal).
    const Evaluated e = evaluate(binding, dense, sphere, 1.5 * sphere.positions);
    for (Eigen::Index i = 0; i < dense.rows(); ++i) {
        const double expected = 1.5 + (dense.row(i).norm() - 1.0);
        EXPECT_NEAR(e.positions.row(i).norm(), expected, 5e-3);
        EXPECT_GT(e.normals.row(i).dot(dense.row(i).normalized()), 0.999);
    }
}

TEST(Binding, WeightFadesWithDistanceAndBeyondTheBorder) {
    const Mesh grid = test::planarGrid(11, 0.0, 1); // unit square, diagonal sqrt(2)
    const double diagonal = std::sqrt(2.0);
    BindingOptions options; // fade 0.02 .. 0.08 of the diagonal, border 0.01
    Positions points(5, 3);
    points << 0.5, 0.5, 0.01 * diagonal, // close: weight 1
        0.5, 0.5, 0.05 * diagonal,       // in the fade
        0.5, 0.5, 0.2 * diagonal,        // far: 0
        1.0 + 0.02 * diagonal, 0.5, 0.0, // beyond the border: 0
        0.5, 0.5, -0.005 * diagonal;     // just below: 1
    const Binding binding = bindToSurface(grid, points, options);
    EXPECT_FLOAT_EQ(binding.points[0].weight, 1.0f);
    EXPECT_GT(binding.points[1].weight, 0.05f);
    EXPECT_LT(binding.points[1].weight, 0.95f);
    EXPECT_FLOAT_EQ(binding.points[2].weight, 0.0f);
    EXPECT_FLOAT_EQ(binding.points[3].weight, 0.0f);
    EXPECT_FLOAT_EQ(binding.points[4].weight, 1.0f);
    EXPECT_NEAR(binding.points[4].offset, -0.005 * diagonal, 1e-6);
    // Weight 0 stays still whatever the template does; weight 1 follows it.
    const Positions lifted = grid.positions.rowwise() + Eigen::RowVector3d(0, 0, 0.3);
    const Evaluated e = evaluate(binding, points, grid, lifted);
    EXPECT_LT((e.positions.row(2) - points.row(2)).norm(), 1e-6);
    EXPECT_NEAR(e.positions(0, 2) - points(0, 2), 0.3, 1e-5);
    EXPECT_THROW(bindToSurface(Mesh{}, points), InvalidInput);
}

TEST(Binding, BorderFadeIsContinuousForPointsOffTheSurface) {
    // Points 0.01 of the diagonal above the unit square (inside the distance falloff: weight 1) slide across its
    // border at x = 1: the weight falls smoothly with the distance beyond the border, with no step where the closest
    // point moves onto the border (measuring the full distance there would drop it from 1 to 0 at once).
    const Mesh grid = test::planarGrid(11, 0.0, 1);
    const double diagonal = std::sqrt(2.0);
    const double height = 0.01 * diagonal;
    Positions points(4, 3);
    points << 1.0 - 1e-4, 0.5, height,       // inside: 1
        1.0 + 1e-4, 0.5, height,             // just beyond: still ~1
        1.0 + 0.005 * diagonal, 0.5, height, // half way through the border fade (0.01 of the diagonal)
        1.0 + 0.012 * diagonal, 0.5, height; // beyond it: 0
    const Binding binding = bindToSurface(grid, points);
    EXPECT_FLOAT_EQ(binding.points[0].weight, 1.0f);
    EXPECT_GT(binding.points[1].weight, 0.99f);
    EXPECT_NEAR(binding.points[2].weight, 0.5f, 1e-3f);
    EXPECT_FLOAT_EQ(binding.points[3].weight, 0.0f);
}

// A template with a closed mouth slit, like the ICT skin conformed to a closed-lip scan: a grid over [-1, 1]^2
// (spacing 0.1) cut along y = 0 for |x| < 0.5 (corners at x = +-0.5 shared by both lips). The cut's two copies of
// each slit vertex are pushed past each other, so the lips overlap by 0.06 around the seam: the upper lip's edge
// sags below y = 0 just behind the surface, the lower lip's rises above it just in front, as conformed lips
// interpenetrate on a closed mouth. upperTriangle[t] says which lip (or which half of the face) triangle t belongs to.
struct SlitTemplate {
    Mesh mesh;
    std::vector<bool> upperTriangle;
};

SlitTemplate closedMouthTemplate() {
    constexpr int kN = 21; // vertices per side
    constexpr double kHalfSlit = 0.5;
    constexpr double kOverlap = 0.06;
    constexpr double kDepth = 0.02; // lip edges this far behind (upper) and in front (lower)
    SlitTemplate out;
    std::vector<Eigen::Vector3d> v;
    std::vector<std::uint32_t> index(kN * kN), lowerCopy(kN * kN);
    const double h = 2.0 / (kN - 1);
    for (int y = 0; y < kN; ++y) {
        for (int x = 0; x < kN; ++x) {
            const double px = -1.0 + x * h, py = -1.0 + y * h;
            const bool slit = y == kN / 2 && std::abs(px) < kHalfSlit - 1e-9;
            index[y * kN + x] = static_cast<std::uint32_t>(v.size());
            v.emplace_back(px, slit ? -kOverlap : py, slit ? -kDepth : 0.0);
            lowerCopy[y * kN + x] = index[y * kN + x];
            if (slit) {
                lowerCopy[y * kN + x] = static_cast<std::uint32_t>(v.size());
                v.emplace_back(px, kOverlap, kDepth);
            }
        }
    }
    out.mesh.positions.resize(static_cast<Eigen::Index>(v.size()), 3);
    for (std::size_t i = 0; i < v.size(); ++i) out.mesh.positions.row(static_cast<Eigen::Index>(i)) = v[i].transpose();
    for (int y = 0; y + 1 < kN; ++y) {
        const bool upper = y >= kN / 2;
        // The row below the slit uses the slit's lower copies.
        auto at = [&](int yy, int xx) {
            return yy == kN / 2 && !upper ? lowerCopy[yy * kN + xx] : index[yy * kN + xx];
        };
        for (int x = 0; x + 1 < kN; ++x) {
            out.mesh.faces.add({at(y, x), at(y, x + 1), at(y + 1, x + 1)});
            out.mesh.faces.add({at(y, x), at(y + 1, x + 1), at(y + 1, x)});
            out.upperTriangle.push_back(upper);
            out.upperTriangle.push_back(upper);
        }
    }
    return out;
}

// The target of the closed-lip tests: a finer welded grid (spacing 0.05) over the template's square, its lip seam
// closed (the row y = 0 is shared by both lips), with a little scan noise across the surface, so that closest point
// alone picks either template lip for the target rows beside the seam. (Three times that noise makes runs of wrong
// vertices along the seam, with as many wrong neighbours as right ones, which no majority of neighbours can repair.)
struct ClosedLipTarget {
    Mesh mesh;

    ClosedLipTarget() : mesh(test::planarGrid(41, 0.0, 1)) {
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> noise(-0.01, 0.01);
        for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
            mesh.positions(i, 0) = 2.0 * mesh.positions(i, 0) - 1.0;
            mesh.positions(i, 1) = 2.0 * mesh.positions(i, 1) - 1.0;
            mesh.positions(i, 2) = noise(rng);
        }
    }
    // A vertex of the lips: beside the mouth slit, off the seam row itself.
    bool lipVertex(Eigen::Index i) const {
        return std::abs(mesh.positions(i, 0)) < 0.5 && std::abs(mesh.positions(i, 1)) > 1e-9 &&
               std::abs(mesh.positions(i, 1)) < 0.3;
    }
    // The lip vertices bound to the other lip's template triangles; those within 0.2 of a corner go to `near`.
    int wrongSide(const SlitTemplate& templ, const Binding& binding, std::vector<Eigen::Index>* near) const {
        int wrong = 0;
        for (Eigen::Index i = 0; i < mesh.positions.rows(); ++i) {
            if (!lipVertex(i)) continue;
            const bool upper = mesh.positions(i, 1) > 0.0;
            if (templ.upperTriangle[binding.points[static_cast<std::size_t>(i)].triangle] != upper) {
                ++wrong;
                if (near != nullptr && std::abs(std::abs(mesh.positions(i, 0)) - 0.5) < 0.2) near->push_back(i);
            }
        }
        return wrong;
    }
};

TEST(Binding, ClosedLipSeamBindsEachLipToItsOwnSide) {
    const SlitTemplate templ = closedMouthTemplate();
    const ClosedLipTarget lips;
    const Mesh& target = lips.mesh;
    auto wrongSide = [&](const Binding& binding, std::vector<Eigen::Index>* near) {
        return lips.wrongSide(templ, binding, near);
    };
    auto lipVertex = [&](Eigen::Index i) { return lips.lipVertex(i); };
    // Closest point alone binds target vertices to the wrong lip, also near the corners (where the two template
    // lips are close along the surface): the case this test is about.
    std::vector<Eigen::Index> nearCorners;
    const Binding closest = bindToSurface(templ.mesh, target.positions);
    ASSERT_GT(wrongSide(closest, &nearCorners), 5);
    ASSERT_GT(nearCorners.size(), 1U);
    // Made consistent with the target's mesh, every lip vertex follows its own lip.
    const Binding binding = bindToSurface(templ.mesh, target);
    EXPECT_EQ(wrongSide(binding, nullptr), 0);
    // Elsewhere (away from the seam) the repair changes nothing.
    for (Eigen::Index i = 0; i < target.positions.rows(); ++i) {
        if (std::abs(target.positions(i, 1)) > 0.3) {
            EXPECT_EQ(binding.points[static_cast<std::size_t>(i)], closest.points[static_cast<std::size_t>(i)]) << i;
        }
    }
    // Opening the mouth (the template's lower half, the vertices of no upper triangle, drops by 0.2): every lip
    // vertex away from the corners moves with its own lip, none is torn off to the other.
    Positions opened = templ.mesh.positions;
    std::vector<char> inUpper(static_cast<std::size_t>(opened.rows()), 0);
    const std::vector<Triangle> triangles = templ.mesh.triangles();
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        if (!templ.upperTriangle[t]) continue;
        for (std::uint32_t v : triangles[t]) inUpper[v] = 1;
    }
    for (Eigen::Index v = 0; v < opened.rows(); ++v) {
        if (inUpper[static_cast<std::size_t>(v)] == 0) opened(v, 1) -= 0.2;
    }
    const Evaluated e = evaluate(binding, target.positions, templ.mesh, opened);
    for (Eigen::Index i = 0; i < target.positions.rows(); ++i) {
        // Triangles within |x| < 0.4 have no corner vertex (shared by both lips, still).
        if (!lipVertex(i) || std::abs(target.positions(i, 0)) > 0.35) continue;
        const double moved = target.positions(i, 1) - e.positions(i, 1);
        EXPECT_NEAR(moved, target.positions(i, 1) > 0.0 ? 0.0 : 0.2, 1e-3) << i;
    }
}

// The side each lip vertex is bound to should not hang on the particular fit (issue 17): the conformed template
// moved by small random tangential offsets (as a slightly different fit of the mouth would move it: within the
// surface, here the grid's plane), per vertex up to a third of the template's spacing and, on top, a smooth shift of
// the whole mouth up to half its spacing, for 30 seeds. The goal, no lip vertex on the other lip in any seed, is NOT
// met today: measured 22 of 30 seeds with 1-15 such vertices (closest point alone: 6-19 in every seed), at the
// corners and, where the smooth shift moves the template's lips by half a spacing, along the seam. Bounded at the
// measure so that a change that makes it worse fails.
TEST(Binding, ClosedLipSeamSidesUnderSmallChangesOfTheFit) {
    const SlitTemplate rest = closedMouthTemplate();
    const ClosedLipTarget lips;
    constexpr double kSpacing = 0.1;
    int closestWrongLeast = std::numeric_limits<int>::max();
    int seedsWrong = 0, worst = 0;
    for (unsigned seed = 1; seed <= 30; ++seed) {
        SlitTemplate templ = rest;
        std::mt19937 rng(seed);
        std::uniform_real_distribution<double> unit(-1.0, 1.0);
        const double shiftX = 0.5 * kSpacing * unit(rng), shiftY = 0.5 * kSpacing * unit(rng);
        const double waveX = 2.0 + 2.0 * unit(rng), waveY = 2.0 + 2.0 * unit(rng);
        for (Eigen::Index v = 0; v < templ.mesh.positions.rows(); ++v) {
            double dx = kSpacing / 3.0 * unit(rng), dy = kSpacing / 3.0 * unit(rng);
            // Keep the offsets within a disc, so no direction is favoured.
            while (dx * dx + dy * dy > kSpacing * kSpacing / 9.0) {
                dx = kSpacing / 3.0 * unit(rng);
                dy = kSpacing / 3.0 * unit(rng);
            }
            const double x = rest.mesh.positions(v, 0), y = rest.mesh.positions(v, 1);
            templ.mesh.positions(v, 0) += dx + shiftX * std::cos(waveX * y);
            templ.mesh.positions(v, 1) += dy + shiftY * std::cos(waveY * x);
        }
        closestWrongLeast =
            std::min(closestWrongLeast, lips.wrongSide(templ, bindToSurface(templ.mesh, lips.mesh.positions), nullptr));
        const int wrong = lips.wrongSide(templ, bindToSurface(templ.mesh, lips.mesh), nullptr);
        seedsWrong += wrong > 0 ? 1 : 0;
        worst = std::max(worst, wrong);
    }
    std::printf("[ seam     ] 30 perturbed fits: %d with lip vertices on the other lip, worst %d\n", seedsWrong, worst);
    EXPECT_LE(seedsWrong, 22);
    EXPECT_LE(worst, 15);
    // The case is the one of the test above in every seed: closest point alone binds some lip vertices wrong.
    EXPECT_GT(closestWrongLeast, 0);
}

Rig smallRig() {
    Rig rig;
    rig.units = "mm";
    const Mesh grid = test::bumpyGrid(6, 0.2);
    rig.templateNeutral = grid.positions;
    rig.target = test::planarGrid(4, 0.1, 2);
    rig.target.normals = Positions::Constant(rig.target.positions.rows(), 3, 0.5);
    rig.target.texcoords = TexCoords::Constant(rig.target.positions.rows(), 2, 0.25);
    rig.binding = bindToSurface(grid, rig.target.positions);
    rig.shapeNames = {"mouthSmile_L", "mouthSmile_R", "jawOpen"};
    for (int k = 0; k < 3; ++k) rig.shapeDisplacements.push_back(Positions::Random(grid.positions.rows(), 3));
    rig.actionUnits = {{"AU12", {{0, 1.0f}, {1, 1.0f}}}, {"AU26", {{2, 0.5f}}}};
    return rig;
}

void expectEqual(const Rig& a, const Rig& b) {
    EXPECT_EQ(a.units, b.units);
    EXPECT_EQ(a.target.positions, b.target.positions);
    EXPECT_EQ(a.target.faces, b.target.faces);
    EXPECT_EQ(a.target.normals, b.target.normals);
    EXPECT_EQ(a.target.texcoords, b.target.texcoords);
    EXPECT_EQ(a.templateNeutral, b.templateNeutral);
    EXPECT_EQ(a.binding, b.binding);
    EXPECT_EQ(a.shapeNames, b.shapeNames);
    ASSERT_EQ(a.shapeDisplacements.size(), b.shapeDisplacements.size());
    for (std::size_t k = 0; k < a.shapeDisplacements.size(); ++k)
        EXPECT_EQ(a.shapeDisplacements[k], b.shapeDisplacements[k]);
    EXPECT_EQ(a.actionUnits, b.actionUnits);
}

std::vector<char> readBytes(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}
void writeBytes(const std::filesystem::path& file, const std::vector<char>& bytes) {
    std::ofstream out(file, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

TEST(RigFile, RoundTripIsExact) {
    const test::ScratchDir dir("rig");
    const Rig rig = smallRig();
    writeRig(dir / "a.facsrig", rig);
    expectEqual(rig, readRig(dir / "a.facsrig"));
    Rig cloud = smallRig(); // a point-cloud target without normals or uvs
    cloud.target.faces = Faces();
    cloud.target.normals.resize(0, 3);
    cloud.target.texcoords.resize(0, 2);
    writeRig(dir / "b.facsrig", cloud);
    expectEqual(cloud, readRig(dir / "b.facsrig"));
    // No temporary file is left behind.
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 2);
}

TEST(RigFile, CorruptTruncatedAndWrongVersionFail) {
    const test::ScratchDir dir("rig");
    const std::filesystem::path file = dir / "r.facsrig";
    writeRig(file, smallRig());
    const std::vector<char> good = readBytes(file);

    std::vector<char> corrupt = good;
    corrupt[good.size() / 2] ^= 0x40;
    writeBytes(file, corrupt);
    try {
        readRig(file);
        FAIL() << "corrupt rig accepted";
    } catch (const IoError& e) {
        EXPECT_EQ(e.where(), IoError::Where::Byte);
        EXPECT_NE(std::string(e.what()).find("r.facsrig"), std::string::npos);
        EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos);
    }
    writeBytes(file, std::vector<char>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(good.size() - 17)));
    EXPECT_THROW(readRig(file), IoError);
    writeBytes(file, std::vector<char>(good.begin(), good.begin() + 20));
    EXPECT_THROW(readRig(file), IoError);
    std::vector<char> version = good;
    version[8] = 9;
    writeBytes(file, version);
    try {
        readRig(file);
        FAIL() << "wrong version accepted";
    } catch (const IoError& e) {
        EXPECT_EQ(e.position(), 8u);
        EXPECT_NE(std::string(e.what()).find("version"), std::string::npos);
    }
    std::vector<char> magic = good;
    magic[0] = 'X';
    writeBytes(file, magic);
    EXPECT_THROW(readRig(file), IoError);
    EXPECT_THROW(readRig(dir / "missing.facsrig"), IoError);
    Rig bad = smallRig();
    bad.actionUnits[0].shapes[0].shape = 7;
    EXPECT_THROW(writeRig(dir / "bad.facsrig", bad), InvalidInput);
}

} // namespace
} // namespace facsmap
