// Every mesh in ../shared/data loads with its documented counts (skipped with a message when the data is absent).

#include "facsmap/io/mesh_io.hpp"
#include "facsmap/core/mesh_topology.hpp"

#include "test_data.hpp"

#include <gtest/gtest.h>

#include <algorithm>

namespace facsmap {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> meshFilesIn(const fs::path& dir) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(dir)) {
        if (isMeshFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    return files;
}

void expectCounts(const Mesh& mesh, std::size_t vertices, std::size_t faces, std::size_t arity, std::size_t ofArity) {
    EXPECT_EQ(mesh.vertexCount(), vertices);
    EXPECT_EQ(mesh.faces.size(), faces);
    const auto histogram = mesh.faces.arityHistogram();
    ASSERT_TRUE(histogram.count(arity));
    EXPECT_EQ(histogram.at(arity), ofArity);
    EXPECT_NO_THROW(mesh.validate("shared mesh"));
}

TEST(SharedData, IctNeutralExpressionsAndIdentitiesShareOneTopology) {
    FACSMAP_REQUIRE_DATA(data);
    const Mesh neutral = readMesh(data / "ict-facekit" / "generic_neutral_mesh.obj");
    expectCounts(neutral, 26719, 26384, 4, 25836);
    EXPECT_EQ(neutral.faces.arityHistogram().at(3), 548u);
    const auto expressions = meshFilesIn(data / "ict-facekit" / "expressions");
    const auto identities = meshFilesIn(data / "ict-facekit" / "identities");
    EXPECT_EQ(expressions.size(), 35u);
    EXPECT_EQ(identities.size(), 10u);
    for (const auto* set : {&expressions, &identities}) {
        for (const fs::path& file : *set) {
            SCOPED_TRACE(file.string());
            const Mesh shape = readMesh(file);
            EXPECT_EQ(shape.vertexCount(), neutral.vertexCount());
            EXPECT_EQ(shape.faces, neutral.faces);
        }
    }
}

TEST(SharedData, LeePerrySmithHead) {
    FACSMAP_REQUIRE_DATA(data);
    const Mesh head = readMesh(data / "lee-perry-smith-head" / "head.OBJ"); // CRLF, head.mtl absent
    expectCounts(head, 8844, 8842, 4, 8842);
    Eigen::Index nose = 0;
    head.positions.col(2).maxCoeff(&nose);
    EXPECT_EQ(nose, 4191);
}

TEST(SharedData, MakeHumanBaseMesh) {
    FACSMAP_REQUIRE_DATA(data);
    const Mesh body = readMesh(data / "makehuman-cc0" / "base.obj");
    expectCounts(body, 19158, 18486, 4, 18486);
    EXPECT_EQ(analyseMesh(body).unitGuess, "dm (body-sized)");
}

TEST(SharedData, MediaPipeFaces) {
    FACSMAP_REQUIRE_DATA(data);
    const fs::path dir = data / "mediapipe-face-geometry";
    const Mesh canonical = readMesh(dir / "canonical_face_model.obj");
    expectCounts(canonical, 468, 898, 3, 898);
    EXPECT_EQ(analyseMesh(canonical).unitGuess, "cm (face/head-sized)");
    expectCounts(readMesh(dir / "face_model_with_iris.obj"), 478, 906, 3, 906);
    const Mesh portrait = readMesh(dir / "derived" / "portrait_face_geometry.obj");
    expectCounts(portrait, 468, 898, 3, 898);
    EXPECT_EQ(portrait.faces, canonical.faces);
}

TEST(SharedData, EveryMeshFileLoads) {
    FACSMAP_REQUIRE_DATA(data);
    std::size_t loaded = 0;
    for (const auto& entry : fs::recursive_directory_iterator(data)) {
        if (entry.is_regular_file() && isMeshFile(entry.path())) {
            SCOPED_TRACE(entry.path().string());
            EXPECT_GT(readMesh(entry.path()).vertexCount(), 0u);
            ++loaded;
        }
    }
    EXPECT_GE(loaded, 51u);
}

TEST(SharedData, IctRoundTripsThroughBinaryPlyBitExact) {
    FACSMAP_REQUIRE_DATA(data);
    test::ScratchDir dir("ict-roundtrip");
    const Mesh neutral = readMesh(data / "ict-facekit" / "generic_neutral_mesh.obj");
    writeMesh(dir / "n.ply", neutral);
    const Mesh ply = readMesh(dir / "n.ply");
    writeMesh(dir / "n.obj", ply);
    const Mesh obj = readMesh(dir / "n.obj");
    EXPECT_TRUE(obj.positions == neutral.positions);
    EXPECT_EQ(obj.faces, neutral.faces);
}

} // namespace
} // namespace facsmap
