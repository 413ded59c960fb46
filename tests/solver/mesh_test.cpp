#include "facsmap/core/error.hpp"
#include "facsmap/core/mesh.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace facsmap {
namespace {

Mesh unitQuad() {
    Mesh mesh;
    mesh.positions.resize(4, 3);
    mesh.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
    mesh.faces.add({0, 1, 2, 3});
    return mesh;
}

TEST(Faces, KeepsPolygonsAsGiven) {
    Faces faces;
    faces.add({0, 1, 2});
    faces.add({0, 2, 3, 4});
    faces.add({0, 4, 5, 6, 7});
    EXPECT_EQ(faces.size(), 3u);
    EXPECT_EQ(faces.arity(1), 4u);
    EXPECT_EQ(faces[2][4], 7u);
    const auto histogram = faces.arityHistogram();
    EXPECT_EQ(histogram.at(3), 1u);
    EXPECT_EQ(histogram.at(4), 1u);
    EXPECT_EQ(histogram.at(5), 1u);
    EXPECT_EQ(faces.vertexBound(), 8u);
}

TEST(Faces, RejectsFacesWithFewerThanThreeVertices) {
    Faces faces;
    EXPECT_THROW(faces.add({0, 1}), InvalidInput);
    EXPECT_TRUE(faces.empty());
}

TEST(Faces, TriangulatesQuadsAlongTheShorterDiagonal) {
    Mesh mesh = unitQuad();
    mesh.positions.row(2) << 3, 3, 0; // makes diagonal 1-3 the shorter one
    const auto triangles = mesh.triangles();
    ASSERT_EQ(triangles.size(), 2u);
    EXPECT_EQ(triangles[0], (Triangle{0, 1, 3}));
    EXPECT_EQ(triangles[1], (Triangle{1, 2, 3}));
}

TEST(Faces, FansPolygons) {
    Faces faces;
    faces.add({0, 1, 2, 3, 4});
    Positions none(0, 3);
    const auto triangles = faces.triangulate(none);
    ASSERT_EQ(triangles.size(), 3u);
    EXPECT_EQ(triangles[2], (Triangle{0, 3, 4}));
}

TEST(Mesh, ValidateFindsNonFiniteCoordinatesAndBadIndices) {
    Mesh mesh = unitQuad();
    EXPECT_NO_THROW(mesh.validate("quad"));
    mesh.positions(2, 1) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(mesh.validate("quad"), InvalidInput);
    mesh = unitQuad();
    mesh.faces.add({1, 2, 9});
    EXPECT_THROW(mesh.validate("quad"), InvalidInput);
    mesh = unitQuad();
    mesh.faces.add({0, 2, 2});
    try {
        mesh.validate("quad");
        ADD_FAILURE() << "a face with a repeated vertex passed";
    } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("quad: face 1 uses vertex 2 twice"), std::string::npos) << e.what();
    }
}

TEST(Mesh, PointCloudHasNoFaces) {
    Mesh cloud;
    cloud.positions = Positions::Random(10, 3);
    EXPECT_TRUE(cloud.isPointCloud());
    const Bounds bounds = boundsOf(cloud.positions);
    EXPECT_LE(bounds.min.x(), bounds.max.x());
}

TEST(IoError, NamesFileAndLine) {
    const IoError error = IoError::atLine("face.obj", 12, "index 40 out of range");
    EXPECT_STREQ(error.what(), "face.obj:12: index 40 out of range");
    EXPECT_EQ(IoError::atByte("a.ply", 77, "truncated").what(), std::string("a.ply: byte 77: truncated"));
}

} // namespace
} // namespace facsmap
