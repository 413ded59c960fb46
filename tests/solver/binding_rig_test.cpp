#include "procedural_meshes.hpp"
#include "test_data.hpp"

#include "facsmap/solver/discrete_geometry.hpp"
#include "facsmap/solver/error.hpp"
#include "facsmap/solver/rig_file.hpp"
#include "facsmap/solver/surface_binding.hpp"

#include <gtest/gtest.h>

#include <fstream>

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
    const Eigen::Vector3d m = (b0 * normals.row(t[0]) + b.b1 * normals.row(t[1]) + b.b2 * normals.row(t[2])).normalized();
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
                   surface.positions.row(static_cast<Eigen::Index>(i)).transpose()).norm(), 1e-5);
    }
    // A translated template carries its own vertices along exactly.
    const Positions moved = surface.positions.rowwise() + Eigen::RowVector3d(0.1, -0.2, 0.05);
    const Evaluated e = evaluate(binding, surface.positions, surface, moved);
    EXPECT_LT((e.positions - moved).cwiseAbs().maxCoeff(), 1e-5);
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
                                 dense.row(static_cast<Eigen::Index>(i)).transpose()).norm());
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
    points << 0.5, 0.5, 0.01 * diagonal,  // close: weight 1
        0.5, 0.5, 0.05 * diagonal,        // in the fade
        0.5, 0.5, 0.2 * diagonal,         // far: 0
        1.0 + 0.02 * diagonal, 0.5, 0.0,  // beyond the border: 0
        0.5, 0.5, -0.005 * diagonal;      // just below: 1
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
    for (std::size_t k = 0; k < a.shapeDisplacements.size(); ++k) EXPECT_EQ(a.shapeDisplacements[k], b.shapeDisplacements[k]);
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
