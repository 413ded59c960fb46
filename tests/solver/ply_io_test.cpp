#include "facsmap/io/mesh_io.hpp"

#include "io_test_util.hpp"
#include "test_data.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>

namespace facsmap {
namespace {

using test::expectIoError;
using test::ScratchDir;
using test::writeBytes;
using Where = IoError::Where;

// Binary PLY bytes built by hand, so the reader is checked against the format, not against our writer.
class Bytes {
  public:
    explicit Bytes(bool bigEndian) : big_(bigEndian) {}
    template <typename T> Bytes& put(T value) {
        unsigned char raw[sizeof(T)];
        std::memcpy(raw, &value, sizeof(T));
        if (big_ == (std::endian::native == std::endian::little)) {
            for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
        }
        text.append(reinterpret_cast<const char*>(raw), sizeof(T));
        return *this;
    }
    std::string text;

  private:
    bool big_;
};

std::string binaryQuadPly(bool big) {
    std::string header = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                         " 1.0\ncomment mixed types and extra properties\n"
                         "element vertex 4\nproperty float x\nproperty double y\nproperty short z\n"
                         "property uchar red\nproperty list uchar int extra\n"
                         "element face 2\nproperty uchar flags\nproperty list ushort uint vertex_index\n"
                         "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
    Bytes data(big);
    const float xs[] = {0.5F, 1.5F, 1.5F, 0.5F};
    const double ys[] = {0.25, 0.25, 1.25, 1.25};
    for (int v = 0; v < 4; ++v) {
        data.put(xs[v]).put(ys[v]).put(static_cast<std::int16_t>(-v)).put(std::uint8_t{255});
        data.put(std::uint8_t{2}).put(std::int32_t{7}).put(std::int32_t{8});
    }
    data.put(std::uint8_t{1}).put(std::uint16_t{3}).put(0U).put(1U).put(2U);
    data.put(std::uint8_t{0}).put(std::uint16_t{4}).put(0U).put(1U).put(2U).put(3U);
    data.put(0).put(1);
    return header + data.text;
}

TEST(PlyRead, BinaryLittleAndBigEndianWithMixedTypesAndSkippedProperties) {
    ScratchDir dir("ply");
    for (bool big : {false, true}) {
        const auto file = writeBytes(dir / (big ? "be.ply" : "le.ply"), binaryQuadPly(big));
        const Mesh mesh = readMesh(file);
        ASSERT_EQ(mesh.vertexCount(), 4u) << big;
        EXPECT_EQ(mesh.positions(1, 0), 1.5);
        EXPECT_EQ(mesh.positions(2, 1), 1.25);
        EXPECT_EQ(mesh.positions(3, 2), -3.0);
        ASSERT_EQ(mesh.faces.size(), 2u);
        EXPECT_EQ(mesh.faces.arity(0), 3u);
        EXPECT_EQ(mesh.faces.arity(1), 4u);
        EXPECT_EQ(mesh.faces[1][3], 3u);
    }
}

TEST(PlyRead, AsciiWithNormalsCrlfAndPointCloud) {
    ScratchDir dir("ply");
    const auto mesh = writeBytes(dir / "a.PLY", "ply\r\nformat ascii 1.0\r\nelement vertex 3\r\nproperty float x\r\n"
                                                "property float y\r\nproperty float z\r\nproperty float nx\r\n"
                                                "property float ny\r\nproperty float nz\r\nelement face 1\r\n"
                                                "property list uchar int vertex_indices\r\nend_header\r\n"
                                                "0 0 0 0 0 1\r\n1 0 0 0 0 1\r\n0 1 0 0 0 1\r\n3 0 1 2\r\n");
    const Mesh m = readMesh(mesh);
    EXPECT_EQ(m.vertexCount(), 3u);
    ASSERT_EQ(m.normals.rows(), 3);
    EXPECT_EQ(m.normals(1, 2), 1.0);
    EXPECT_EQ(m.faces.size(), 1u);

    const auto cloud = writeBytes(dir / "cloud.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\n"
                                                     "property double y\nproperty double z\nelement face 0\n"
                                                     "property list uchar int vertex_indices\nend_header\n"
                                                     "1 2 3\n4 5 6\n");
    const Mesh c = readMesh(cloud);
    EXPECT_TRUE(c.isPointCloud());
    EXPECT_EQ(c.positions(1, 2), 6.0);
    const auto noFaces = writeBytes(dir / "noface.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                                        "property float y\nproperty float z\nend_header\n7 8 9\n");
    EXPECT_TRUE(readMesh(noFaces).isPointCloud());
}

TEST(PlyRead, RejectsBadHeaderWithLine) {
    ScratchDir dir("ply");
    const auto notPly = writeBytes(dir / "notply.ply", "obj\nformat ascii 1.0\n");
    expectIoError([&] { readMesh(notPly); }, notPly, Where::Line, 1, "not a PLY file");
    const auto format = writeBytes(dir / "format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n");
    expectIoError([&] { readMesh(format); }, format, Where::Line, 2, "unknown PLY format");
    const auto type = writeBytes(dir / "type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                                   "property quad y\nend_header\n");
    expectIoError([&] { readMesh(type); }, type, Where::Line, 5, "unknown property type");
    const auto unterminated = writeBytes(dir / "unterminated.ply", "ply\nformat ascii 1.0\nelement vertex 1\n");
    expectIoError([&] { readMesh(unterminated); }, unterminated, Where::Line, 0, "end_header");
    const auto noXyz = writeBytes(dir / "noxyz.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                                                     "property float y\nend_header\n1 2\n");
    expectIoError([&] { readMesh(noXyz); }, noXyz, Where::Line, 3, "x, y or z");
    const auto empty = writeBytes(dir / "empty.ply", "");
    expectIoError([&] { readMesh(empty); }, empty, Where::None, 0, "empty");
}

TEST(PlyRead, RejectsTruncatedBinaryDataWithByteOffset) {
    ScratchDir dir("ply");
    const std::string whole = binaryQuadPly(false);
    // Cut inside the third vertex: the error names the offset where the missing value starts.
    const std::size_t headerSize = whole.find("end_header\n") + 11;
    const std::size_t vertexSize = 4 + 8 + 2 + 1 + 1 + 8;
    const std::size_t cut = headerSize + 2 * vertexSize + 6;
    const auto file = writeBytes(dir / "truncated.ply", whole.substr(0, cut));
    expectIoError([&] { readMesh(file); }, file, Where::Byte, headerSize + 2 * vertexSize + 4, "truncated");
    const auto noData = writeBytes(dir / "nodata.ply", whole.substr(0, headerSize));
    expectIoError([&] { readMesh(noData); }, noData, Where::Byte, headerSize, "truncated");
    const auto ascii = writeBytes(dir / "ascii.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\n"
                                                     "property float y\nproperty float z\nend_header\n1 2 3\n4 5\n");
    expectIoError([&] { readMesh(ascii); }, ascii, Where::Line, 0, "truncated");
}

TEST(PlyRead, RejectsBadIndicesNanAndSmallFaces) {
    ScratchDir dir("ply");
    const std::string header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                               "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    const std::string vertices = "0 0 0\n1 0 0\n0 1 0\n";
    const auto high = writeBytes(dir / "high.ply", header + vertices + "3 0 1 3\n");
    expectIoError([&] { readMesh(high); }, high, Where::Line, 13, "uses vertex 3");
    const auto negative = writeBytes(dir / "negative.ply", header + vertices + "3 0 -1 2\n");
    expectIoError([&] { readMesh(negative); }, negative, Where::Line, 13, "uses vertex -1");
    const auto repeated = writeBytes(dir / "repeated.ply", header + vertices + "3 0 2 2\n");
    expectIoError([&] { readMesh(repeated); }, repeated, Where::Line, 13, "uses vertex 2 twice");
    const auto small = writeBytes(dir / "small.ply", header + vertices + "2 0 1\n");
    expectIoError([&] { readMesh(small); }, small, Where::Line, 13, "at least 3");
    const auto nan = writeBytes(dir / "nan.ply", header + "0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n");
    expectIoError([&] { readMesh(nan); }, nan, Where::Line, 11, "non-finite");

    // The same in binary: offsets point at the start of the offending item.
    std::string binaryHeader = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n"
                               "property float y\nproperty float z\nelement face 1\n"
                               "property list uchar int vertex_indices\nend_header\n";
    Bytes data(false);
    data.put(0.0F).put(0.0F).put(0.0F).put(1.0F).put(std::numeric_limits<float>::infinity()).put(0.0F);
    data.put(0.0F).put(1.0F).put(0.0F).put(std::uint8_t{3}).put(0).put(1).put(2);
    const auto inf = writeBytes(dir / "inf.ply", binaryHeader + data.text);
    expectIoError([&] { readMesh(inf); }, inf, Where::Byte, binaryHeader.size() + 12, "non-finite");
    Bytes faces(false);
    faces.put(0.0F).put(0.0F).put(0.0F).put(1.0F).put(0.0F).put(0.0F).put(0.0F).put(1.0F).put(0.0F);
    faces.put(std::uint8_t{3}).put(0).put(1).put(9);
    const auto binaryHigh = writeBytes(dir / "binhigh.ply", binaryHeader + faces.text);
    expectIoError([&] { readMesh(binaryHigh); }, binaryHigh, Where::Byte, binaryHeader.size() + 36, "uses vertex 9");
}

TEST(PlyWrite, FloatPrecisionOptionAndLargePolygons) {
    ScratchDir dir("ply");
    Mesh mesh;
    const int n = 300; // a 300-gon needs a uint list count
    mesh.positions.resize(n, 3);
    std::vector<std::uint32_t> polygon;
    for (int i = 0; i < n; ++i) {
        mesh.positions.row(i) << std::cos(i * 0.021), std::sin(i * 0.021), 0.1;
        polygon.push_back(static_cast<std::uint32_t>(i));
    }
    mesh.faces.add(polygon);
    PlyWriteOptions options;
    options.encoding = PlyWriteOptions::Encoding::BinaryBigEndian;
    options.doublePrecision = false;
    writePly(dir / "f.ply", mesh, options);
    const Mesh back = readPly(dir / "f.ply");
    EXPECT_EQ(back.faces, mesh.faces);
    for (int i = 0; i < n; ++i) {
        EXPECT_EQ(back.positions(i, 0), static_cast<double>(static_cast<float>(mesh.positions(i, 0))));
    }
}

TEST(PlyWrite, VertexColoursAndScalarsInEveryEncoding) {
    ScratchDir dir("ply");
    Mesh mesh;
    mesh.positions.resize(4, 3);
    mesh.positions << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5;
    mesh.faces.add({0, 1, 2, 3});
    PlyWriteOptions options;
    options.colours = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {150, 150, 150}};
    options.scalars = {0.0f, 0.25f, 0.5f, std::numeric_limits<float>::quiet_NaN()};
    options.comment = "distance to the face";
    for (const auto encoding : {PlyWriteOptions::Encoding::Ascii, PlyWriteOptions::Encoding::BinaryLittleEndian,
                                PlyWriteOptions::Encoding::BinaryBigEndian}) {
        options.encoding = encoding;
        writePly(dir / "c.ply", mesh, options);
        std::ifstream in(dir / "c.ply", std::ios::binary);
        const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        EXPECT_NE(text.find("comment distance to the face\n"), std::string::npos);
        EXPECT_NE(text.find("property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float quality\n"),
                  std::string::npos);
        // The reader skips the extra properties: the geometry comes back whole.
        const Mesh back = readPly(dir / "c.ply");
        EXPECT_EQ(back.faces, mesh.faces);
        EXPECT_EQ(back.positions, mesh.positions);
        if (encoding == PlyWriteOptions::Encoding::Ascii) {
            EXPECT_NE(text.find("1 1 0 0 0 255 0.5\n"), std::string::npos) << text;
        }
    }
    options.colours.pop_back();
    EXPECT_THROW(writePly(dir / "bad.ply", mesh, options), InvalidInput);
    EXPECT_FALSE(std::filesystem::exists(dir / "bad.ply"));
}

} // namespace
} // namespace facsmap
