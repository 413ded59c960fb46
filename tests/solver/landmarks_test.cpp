#include "facsmap/io/landmarks_json.hpp"

#include "io_test_util.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

namespace facsmap {
namespace {

using test::expectIoError;
using test::ScratchDir;
using test::writeBytes;
using Where = IoError::Where;

Mesh triangle() {
    Mesh mesh;
    mesh.positions.resize(3, 3);
    mesh.positions << 0, 0, 0, 1, 0, 0, 0, 1, 0;
    mesh.faces.add({0, 1, 2});
    return mesh;
}

TEST(Landmarks, ReadsTheArchitectureExample) {
    ScratchDir dir("lm");
    const auto file = writeBytes(dir / "l.json", R"({"units":"cm","landmarks":{"nose_tip":{"vertex":2},)"
                                                 R"("chin":{"position":[0,-7.6,10.4]}}})");
    const Landmarks landmarks = readLandmarks(file);
    EXPECT_EQ(landmarks.units, "cm");
    ASSERT_EQ(landmarks.byName.size(), 2u);
    EXPECT_EQ(*landmarks.byName.at("nose_tip").vertex, 2u);
    EXPECT_FALSE(landmarks.byName.at("nose_tip").position);
    EXPECT_EQ(landmarks.byName.at("chin").position->y(), -7.6);
    const Mesh mesh = triangle();
    EXPECT_EQ(landmarks.positionOf("nose_tip", mesh), Eigen::Vector3d(0, 1, 0));
    EXPECT_EQ(landmarks.positionOf("chin", mesh), Eigen::Vector3d(0, -7.6, 10.4));
    EXPECT_THROW(landmarks.positionOf("ear", mesh), InvalidInput);
    EXPECT_NO_THROW(checkLandmarks(landmarks, mesh, file));
}

TEST(Landmarks, WriteReadRoundTrip) {
    ScratchDir dir("lm");
    Landmarks landmarks;
    landmarks.units = "mm";
    landmarks.byName["a"].vertex = 17;
    landmarks.byName["b"].position = Eigen::Vector3d(0.1, 1.0 / 3.0, -2e-9);
    landmarks.byName["c"].vertex = 3;
    landmarks.byName["c"].position = Eigen::Vector3d(1, 2, 3);
    writeLandmarks(dir / "out.json", landmarks);
    const Landmarks back = readLandmarks(dir / "out.json");
    EXPECT_EQ(back.units, "mm");
    ASSERT_EQ(back.byName.size(), 3u);
    EXPECT_EQ(*back.byName.at("a").vertex, 17u);
    EXPECT_EQ(*back.byName.at("b").position, *landmarks.byName.at("b").position); // bit-exact
    EXPECT_EQ(*back.byName.at("c").vertex, 3u);
    EXPECT_EQ(*back.byName.at("c").position, Eigen::Vector3d(1, 2, 3));
}

TEST(Landmarks, ErrorsNameTheFileAndTheLandmark) {
    ScratchDir dir("lm");
    const auto syntax =
        writeBytes(dir / "syntax.json", "{\n  \"landmarks\": {\n    \"a\": {\"vertex\": 1},,\n  }\n}\n");
    expectIoError([&] { readLandmarks(syntax); }, syntax, Where::Line, 3, "malformed JSON");
    const auto none = writeBytes(dir / "none.json", R"({"units":"cm"})");
    expectIoError([&] { readLandmarks(none); }, none, Where::None, 0, "no \"landmarks\"");
    const auto empty = writeBytes(dir / "empty.json", R"({"landmarks":{"chin":{}}})");
    expectIoError([&] { readLandmarks(empty); }, empty, Where::None, 0, "landmark 'chin'");
    const auto negative = writeBytes(dir / "negative.json", R"({"landmarks":{"nose_tip":{"vertex":-3}}})");
    expectIoError([&] { readLandmarks(negative); }, negative, Where::None, 0, "landmark 'nose_tip'");
    const auto fractional = writeBytes(dir / "fractional.json", R"({"landmarks":{"nose_tip":{"vertex":2.5}}})");
    expectIoError([&] { readLandmarks(fractional); }, fractional, Where::None, 0, "non-negative integer");
    const auto shortPos = writeBytes(dir / "short.json", R"({"landmarks":{"chin":{"position":[1,2]}}})");
    expectIoError([&] { readLandmarks(shortPos); }, shortPos, Where::None, 0, "landmark 'chin'");
    const auto text = writeBytes(dir / "text.json", R"({"landmarks":{"chin":{"position":[1,"2",3]}}})");
    expectIoError([&] { readLandmarks(text); }, text, Where::None, 0, "3 numbers");
    expectIoError([&] { readLandmarks(dir / "missing.json"); }, dir / "missing.json", Where::None, 0, "cannot open");

    const auto range = writeBytes(dir / "range.json", R"({"landmarks":{"nose_tip":{"vertex":3}}})");
    const Landmarks outOfRange = readLandmarks(range);
    expectIoError([&] { checkLandmarks(outOfRange, triangle(), range); }, range, Where::None, 0,
                  "landmark 'nose_tip': vertex 3 is out of range");
    EXPECT_THROW(outOfRange.positionOf("nose_tip", triangle()), InvalidInput);
}

} // namespace
} // namespace facsmap
