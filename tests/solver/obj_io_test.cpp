#include "facsmap/io/mesh_io.hpp"

#include "io_test_util.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <cstring>
#include <random>

namespace facsmap {
namespace {

using test::expectIoError;
using test::ScratchDir;
using test::writeBytes;
using Where = IoError::Where;

TEST(ObjRead, TrianglesQuadsAndPolygonsKeptAsGiven) {
    ScratchDir dir("obj");
    const auto file = writeBytes(dir / "mixed.obj", "# mixed\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"
                                                    "f 1 2 3\nf 1 2 3 4\nf 2 5 6 3 4\n");
    const Mesh mesh = readMesh(file);
    ASSERT_EQ(mesh.vertexCount(), 6u);
    ASSERT_EQ(mesh.faces.size(), 3u);
    EXPECT_EQ(mesh.faces.arity(0), 3u);
    EXPECT_EQ(mesh.faces.arity(1), 4u);
    EXPECT_EQ(mesh.faces.arity(2), 5u);
    const std::vector<std::uint32_t> pentagon(mesh.faces[2].begin(), mesh.faces[2].end());
    EXPECT_EQ(pentagon, (std::vector<std::uint32_t>{1, 4, 5, 2, 3}));
    EXPECT_EQ(mesh.positions(4, 0), 2.0);
}

TEST(ObjRead, PointOnlyFileIsAPointCloud) {
    ScratchDir dir("obj");
    const auto file = writeBytes(dir / "points.obj", "v 0 0 0\nv 1 2 3\nv -1 -2 -3.5\n");
    const Mesh mesh = readMesh(file);
    EXPECT_TRUE(mesh.isPointCloud());
    ASSERT_EQ(mesh.vertexCount(), 3u);
    EXPECT_EQ(mesh.positions(2, 2), -3.5);
}

TEST(ObjRead, SlashFormsRelativeIndicesAndPerVertexAttributes) {
    ScratchDir dir("obj");
    // v/vt/vn with a consistent one-to-one mapping: kept per vertex; negative indices are relative.
    const auto file = writeBytes(dir / "attrs.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                                    "vn 0 0 1\nvn 0 0 1\nvn 0 1 0\nf -3/-3/-3 -2/-2/-2 -1/-1/-1\n");
    const Mesh mesh = readMesh(file);
    ASSERT_EQ(mesh.faces.size(), 1u);
    EXPECT_EQ(mesh.faces[0][0], 0u);
    EXPECT_EQ(mesh.faces[0][2], 2u);
    ASSERT_EQ(mesh.normals.rows(), 3);
    EXPECT_EQ(mesh.normals(2, 1), 1.0);
    ASSERT_EQ(mesh.texcoords.rows(), 3);
    EXPECT_EQ(mesh.texcoords(1, 0), 1.0);
}

TEST(ObjRead, InconsistentPerCornerAttributesAreDropped) {
    ScratchDir dir("obj");
    // Vertex 1 gets vt 1 in one face and vt 3 in the other: a seam, not representable per vertex.
    const auto file =
        writeBytes(dir / "seam.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n"
                                     "vn 0 0 1\nvn 1 0 0\n"
                                     "f 1/1 2/2 3/3\nf 1/3 4/4 3/3\nf 2//1 4//2 3//1\n");
    const Mesh mesh = readMesh(file);
    EXPECT_EQ(mesh.faces.size(), 3u);
    EXPECT_EQ(mesh.texcoords.rows(), 0);
    EXPECT_EQ(mesh.normals.rows(), 0); // vertex 0 is never given a normal
}

TEST(ObjRead, CrlfAndMissingMtlAndComments) {
    ScratchDir dir("obj");
    const auto file = writeBytes(dir / "crlf.OBJ", "mtllib nowhere.mtl\r\nusemtl skin\r\ng head\r\ns 1\r\n"
                                                   "v 0 0 0\r\nv 1 0 0 # trailing comment\r\nv 0 1 0\r\nv 1 1 0\r\n"
                                                   "f 1 2 4 3\r\n");
    const Mesh mesh = readMesh(file);
    EXPECT_EQ(mesh.vertexCount(), 4u);
    ASSERT_EQ(mesh.faces.size(), 1u);
    EXPECT_EQ(mesh.faces.arity(0), 4u);
    EXPECT_EQ(mesh.positions(1, 0), 1.0);
}

TEST(ObjRead, RejectsEmptyFile) {
    ScratchDir dir("obj");
    const auto empty = writeBytes(dir / "empty.obj", "");
    expectIoError([&] { readMesh(empty); }, empty, Where::None, 0, "empty");
    const auto comments = writeBytes(dir / "comments.obj", "# nothing\n\nmtllib a.mtl\n");
    expectIoError([&] { readMesh(comments); }, comments, Where::None, 0, "no vertices");
}

TEST(ObjRead, RejectsNonFiniteCoordinatesWithLine) {
    ScratchDir dir("obj");
    const auto nan = writeBytes(dir / "nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\n");
    expectIoError([&] { readMesh(nan); }, nan, Where::Line, 2, "non-finite");
    const auto inf = writeBytes(dir / "inf.obj", "v 0 0 0\nv 1 0 0\n\nv 0 -inf 0\n");
    expectIoError([&] { readMesh(inf); }, inf, Where::Line, 4, "non-finite");
    const auto huge = writeBytes(dir / "huge.obj", "v 0 0 1e999\n");
    expectIoError([&] { readMesh(huge); }, huge, Where::Line, 1, "vertex");
}

TEST(ObjRead, RejectsMalformedNumbersWithLine) {
    ScratchDir dir("obj");
    const auto text = writeBytes(dir / "word.obj", "v 0 0 0\nv 1 zero 0\n");
    expectIoError([&] { readMesh(text); }, text, Where::Line, 2, "not a number");
    const auto shortLine = writeBytes(dir / "short.obj", "v 0 0\n");
    expectIoError([&] { readMesh(shortLine); }, shortLine, Where::Line, 1, "needs 3 numbers");
    const auto badIndex = writeBytes(dir / "badindex.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n");
    expectIoError([&] { readMesh(badIndex); }, badIndex, Where::Line, 4, "not a vertex index");
}

TEST(ObjRead, RejectsOutOfRangeIndicesWithLine) {
    ScratchDir dir("obj");
    const auto high = writeBytes(dir / "high.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n");
    expectIoError([&] { readMesh(high); }, high, Where::Line, 5, "vertex 4");
    const auto zero = writeBytes(dir / "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n");
    expectIoError([&] { readMesh(zero); }, zero, Where::Line, 4, "index 0");
    const auto negative = writeBytes(dir / "negative.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n");
    expectIoError([&] { readMesh(negative); }, negative, Where::Line, 4, "relative vertex index -4");
    const auto normal = writeBytes(dir / "normal.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//2\n");
    expectIoError([&] { readMesh(normal); }, normal, Where::Line, 5, "normal 2");
    // A corner repeated within a face (also through a relative index): degenerate by construction.
    const auto repeated = writeBytes(dir / "repeated.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 -3\n");
    expectIoError([&] { readMesh(repeated); }, repeated, Where::Line, 5, "uses vertex 1 twice");
    // A hostile polygon of 200,000 corners: found by sorting (a pairwise test would take ~2e10 comparisons).
    std::string vertices;
    std::string face = "f";
    for (int k = 1; k <= 200000; ++k) {
        vertices += "v " + std::to_string(k) + " 0 0\n";
        face += " " + std::to_string(k);
    }
    const auto huge = writeBytes(dir / "huge.obj", vertices + face + " 77777\n");
    expectIoError([&] { readMesh(huge); }, huge, Where::Line, 200001, "uses vertex 77777 twice");
    EXPECT_EQ(repeatedCorner(std::vector<std::uint32_t>{5, 9, 2}), std::nullopt);
    EXPECT_EQ(repeatedCorner(std::vector<std::uint32_t>{5, 9, 2, 9}), std::optional<std::uint32_t>(9));
}

TEST(MeshRead, ManyFilesInOrderAndTheFirstFailureReported) {
    ScratchDir dir("obj");
    std::vector<std::filesystem::path> files;
    for (int k = 0; k < 9; ++k) {
        files.push_back(writeBytes(dir / ("m" + std::to_string(k) + ".obj"),
                                   "v " + std::to_string(k) + " 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
    }
    const std::vector<Mesh> meshes = readMeshes(files, 4);
    ASSERT_EQ(meshes.size(), files.size());
    for (int k = 0; k < 9; ++k) EXPECT_EQ(meshes[static_cast<std::size_t>(k)].positions(0, 0), k);
    // Two bad files: the one earlier in the list is the one reported, whatever the threads.
    files[6] = writeBytes(dir / "late.obj", "v 0 0 0\nf 1 2 3\n");
    files[2] = writeBytes(dir / "early.obj", "v 0 0\n");
    for (unsigned threads : {1U, 2U, 4U}) {
        expectIoError([&] { readMeshes(files, threads); }, files[2], Where::Line, 1, "needs 3 numbers");
    }
    EXPECT_TRUE(readMeshes({}).empty());
}

TEST(ObjRead, RejectsFacesWithFewerThanThreeVertices) {
    ScratchDir dir("obj");
    const auto two = writeBytes(dir / "two.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2\n");
    expectIoError([&] { readMesh(two); }, two, Where::Line, 5, "at least 3");
    const auto none = writeBytes(dir / "none.obj", "v 0 0 0\nf\n");
    expectIoError([&] { readMesh(none); }, none, Where::Line, 2, "at least 3");
}

TEST(MeshIo, UnknownExtensionAndMissingFile) {
    ScratchDir dir("obj");
    const auto stl = writeBytes(dir / "mesh.stl", "solid x\n");
    expectIoError([&] { readMesh(stl); }, stl, Where::None, 0, "unknown mesh format");
    const auto missing = dir / "missing.obj";
    expectIoError([&] { readMesh(missing); }, missing, Where::None, 0, "cannot open");
    EXPECT_THROW(writeMesh(dir / "out.stl", Mesh{}), IoError);
}

Mesh randomMesh(std::uint32_t seed, bool withNormals) {
    std::mt19937 rng(seed);
    // Coordinates across many magnitudes, so shortest-digit printing is exercised on awkward values.
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    std::uniform_int_distribution<int> exponent(-12, 6);
    Mesh mesh;
    const int n = 200;
    mesh.positions.resize(n, 3);
    for (int i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) mesh.positions(i, k) = unit(rng) * std::pow(10.0, exponent(rng));
    }
    mesh.positions(0, 0) = 0.1;
    mesh.positions(0, 1) = -0.0;
    mesh.positions(0, 2) = 1.0 / 3.0;
    if (withNormals) {
        mesh.normals = Positions::Random(n, 3);
    }
    std::uniform_int_distribution<std::uint32_t> vertex(0, n - 1);
    for (int f = 0; f < 150; ++f) {
        const std::size_t arity = 3 + static_cast<std::size_t>(f % 4);
        std::vector<std::uint32_t> polygon;
        while (polygon.size() < arity) { // distinct corners: a repeated one is invalid (degenerate) input
            const std::uint32_t v = vertex(rng);
            if (std::find(polygon.begin(), polygon.end(), v) == polygon.end()) polygon.push_back(v);
        }
        mesh.faces.add(polygon);
    }
    return mesh;
}

bool bitEqual(const Positions& a, const Positions& b) {
    return a.rows() == b.rows() &&
           std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}

TEST(MeshRoundTrip, ObjPlyObjIsBitExactInEveryPlyEncoding) {
    ScratchDir dir("roundtrip");
    const Mesh original = randomMesh(7, false);
    writeMesh(dir / "a.obj", original);
    const Mesh fromObj = readMesh(dir / "a.obj");
    ASSERT_TRUE(bitEqual(original.positions, fromObj.positions));
    using Encoding = PlyWriteOptions::Encoding;
    for (const Encoding encoding : {Encoding::BinaryLittleEndian, Encoding::BinaryBigEndian, Encoding::Ascii}) {
        SCOPED_TRACE(static_cast<int>(encoding));
        PlyWriteOptions options;
        options.encoding = encoding;
        writeMesh(dir / "b.ply", fromObj, options);
        const Mesh fromPly = readMesh(dir / "b.ply");
        EXPECT_TRUE(bitEqual(fromObj.positions, fromPly.positions));
        EXPECT_EQ(fromObj.faces, fromPly.faces);
        writeMesh(dir / "c.obj", fromPly);
        const Mesh back = readMesh(dir / "c.obj");
        EXPECT_TRUE(bitEqual(original.positions, back.positions));
        EXPECT_EQ(original.faces, back.faces);
    }
    // No temporary files are left behind.
    std::size_t files = 0;
    for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path())) ++files;
    EXPECT_EQ(files, 3u);
}

TEST(MeshRoundTrip, NormalsAndPointCloudsSurvive) {
    ScratchDir dir("roundtrip");
    const Mesh withNormals = randomMesh(11, true);
    for (const char* name : {"n.obj", "n.ply"}) {
        writeMesh(dir / name, withNormals);
        const Mesh back = readMesh(dir / name);
        EXPECT_TRUE(bitEqual(withNormals.normals, back.normals)) << name;
        EXPECT_EQ(withNormals.faces, back.faces) << name;
    }
    Mesh cloud;
    cloud.positions = Positions::Random(50, 3);
    for (const char* name : {"p.obj", "p.ply"}) {
        writeMesh(dir / name, cloud);
        const Mesh back = readMesh(dir / name);
        EXPECT_TRUE(back.isPointCloud()) << name;
        EXPECT_TRUE(bitEqual(cloud.positions, back.positions)) << name;
    }
}

TEST(MeshWrite, RejectsInvalidMeshAndLeavesNoFile) {
    ScratchDir dir("write");
    Mesh bad;
    bad.positions = Positions::Zero(3, 3);
    bad.faces.add({0, 1, 5});
    EXPECT_THROW(writeMesh(dir / "bad.obj", bad), InvalidInput);
    EXPECT_THROW(writeMesh(dir / "bad.ply", bad), InvalidInput);
    EXPECT_FALSE(std::filesystem::exists(dir / "bad.obj"));
    EXPECT_FALSE(std::filesystem::exists(dir / "bad.ply"));
    EXPECT_THROW(writeMesh(dir / "no-such-dir" / "x.obj", randomMesh(1, false)), IoError);
}

} // namespace
} // namespace facsmap
