#include "facsmap/io/obj_io.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "text_file.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

namespace facsmap {
namespace {

bool isBlank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// One line of the file, consumed token by token.
struct LineCursor {
    const char* p;
    const char* end;

    void skipBlanks() {
        while (p < end && isBlank(*p)) {
            ++p;
        }
    }
    bool atEnd() {
        skipBlanks();
        return p >= end || *p == '#';
    }
    std::string_view token() {
        skipBlanks();
        const char* start = p;
        while (p < end && !isBlank(*p)) {
            ++p;
        }
        return {start, static_cast<std::size_t>(p - start)};
    }
};

// Parses one real number with std::from_chars (correctly rounded, so printed shortest digits read back bit-exact).
bool parseReal(std::string_view text, double& value) {
    const char* first = text.data();
    const char* last = first + text.size();
    if (first < last && *first == '+') {
        ++first; // from_chars does not take a leading '+', OBJ writers sometimes emit one
    }
    const auto [ptr, ec] = std::from_chars(first, last, value);
    return ec == std::errc() && ptr == last && first != last;
}

bool parseInteger(const char* first, const char* last, long long& value) {
    if (first < last && *first == '+') {
        ++first;
    }
    const auto [ptr, ec] = std::from_chars(first, last, value);
    return ec == std::errc() && ptr == last && first != last;
}

struct ObjParser {
    explicit ObjParser(const std::filesystem::path& source) : file(source) {}

    const std::filesystem::path& file;
    std::size_t line = 0;

    std::vector<double> positions;
    std::vector<double> normals;
    std::vector<double> texcoords;
    std::vector<std::uint32_t> faceOffsets{0};
    std::vector<std::uint32_t> faceIndices;
    std::vector<std::int32_t> cornerNormal;   // per corner: vn index or -1
    std::vector<std::int32_t> cornerTexcoord; // per corner: vt index or -1
    std::size_t largestIndexLine = 0;         // where the largest (possibly forward) vertex reference is
    std::uint64_t largestIndex = 0;
    std::uint64_t largestNormal = 0, largestNormalLine = 0;
    std::uint64_t largestTexcoord = 0, largestTexcoordLine = 0;

    [[noreturn]] void fail(const std::string& problem) const { throw IoError::atLine(file, line, problem); }

    void readReals(LineCursor& cursor, std::vector<double>& out, int required, const char* what) {
        for (int k = 0; k < required; ++k) {
            const std::string_view text = cursor.token();
            if (text.empty() || text[0] == '#') {
                fail(std::string(what) + " needs " + std::to_string(required) + " numbers, found " + std::to_string(k));
            }
            double value = 0.0;
            if (!parseReal(text, value)) {
                fail(std::string(what) + ": '" + std::string(text) + "' is not a number");
            }
            if (!std::isfinite(value)) {
                fail(std::string(what) + ": non-finite coordinate '" + std::string(text) + "'");
            }
            out.push_back(value);
        }
        // Extra values (a "w", or vertex colours after x y z) carry nothing Mesh keeps.
    }

    // Resolves a 1-based or negative (relative) OBJ reference to a 0-based index; `count` is how many exist so far.
    std::uint64_t resolve(const char* first, const char* last, std::size_t count, const char* what) {
        long long value = 0;
        if (!parseInteger(first, last, value)) {
            fail(std::string("face: '") + std::string(first, last) + "' is not a " + what + " index");
        }
        if (value == 0) {
            fail(std::string("face: ") + what + " index 0 (OBJ indices start at 1)");
        }
        if (value < 0) {
            const long long resolved = static_cast<long long>(count) + value;
            if (resolved < 0) {
                fail(std::string("face: relative ") + what + " index " + std::to_string(value) +
                     " points before the first " + what + " (only " + std::to_string(count) + " so far)");
            }
            return static_cast<std::uint64_t>(resolved);
        }
        return static_cast<std::uint64_t>(value - 1);
    }

    void readFace(LineCursor& cursor) {
        std::size_t corners = 0;
        while (!cursor.atEnd()) {
            const std::string_view corner = cursor.token();
            const char* first = corner.data();
            const char* last = first + corner.size();
            const char* slash1 = static_cast<const char*>(std::memchr(first, '/', corner.size()));
            const char* vEnd = slash1 != nullptr ? slash1 : last;
            const std::uint64_t v = resolve(first, vEnd, positions.size() / 3, "vertex");
            if (v >= std::numeric_limits<std::uint32_t>::max()) {
                fail("face: vertex index " + std::to_string(v + 1) + " is too large");
            }
            if (v >= largestIndex) {
                largestIndex = v;
                largestIndexLine = line;
            }
            std::int32_t vt = -1;
            std::int32_t vn = -1;
            if (slash1 != nullptr) {
                const char* tFirst = slash1 + 1;
                const char* slash2 =
                    static_cast<const char*>(std::memchr(tFirst, '/', static_cast<std::size_t>(last - tFirst)));
                const char* tEnd = slash2 != nullptr ? slash2 : last;
                if (tEnd > tFirst) {
                    const std::uint64_t t = resolve(tFirst, tEnd, texcoords.size() / 2, "texture coordinate");
                    vt = static_cast<std::int32_t>(std::min<std::uint64_t>(t, INT32_MAX));
                    if (t >= largestTexcoord) {
                        largestTexcoord = t;
                        largestTexcoordLine = line;
                    }
                }
                if (slash2 != nullptr && slash2 + 1 < last) {
                    const std::uint64_t n = resolve(slash2 + 1, last, normals.size() / 3, "normal");
                    vn = static_cast<std::int32_t>(std::min<std::uint64_t>(n, INT32_MAX));
                    if (n >= largestNormal) {
                        largestNormal = n;
                        largestNormalLine = line;
                    }
                }
            }
            faceIndices.push_back(static_cast<std::uint32_t>(v));
            cornerTexcoord.push_back(vt);
            cornerNormal.push_back(vn);
            ++corners;
        }
        if (corners < 3) {
            fail("face with " + std::to_string(corners) + " vertices; a face needs at least 3");
        }
        // A corner repeated within a face makes it degenerate by construction (no area, no normal, a 1-ring that
        // meets itself).
        const std::span<const std::uint32_t> face(faceIndices.data() + (faceIndices.size() - corners), corners);
        if (const auto v = repeatedCorner(face)) {
            fail("face uses vertex " + std::to_string(*v + 1) + " twice");
        }
        faceOffsets.push_back(static_cast<std::uint32_t>(faceIndices.size()));
    }

    void parse(std::string_view text) {
        const char* p = text.data();
        const char* end = p + text.size();
        if (text.size() >= 3 && std::memcmp(p, "\xEF\xBB\xBF", 3) == 0) {
            p += 3; // UTF-8 byte order mark
        }
        bool anyContent = false;
        while (p < end) {
            ++line;
            const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<std::size_t>(end - p)));
            if (eol == nullptr) {
                eol = end;
            }
            LineCursor cursor{p, eol};
            p = eol + 1;
            if (cursor.atEnd()) {
                continue;
            }
            anyContent = true;
            const std::string_view keyword = cursor.token();
            if (keyword == "v") {
                readReals(cursor, positions, 3, "vertex");
            } else if (keyword == "f") {
                readFace(cursor);
            } else if (keyword == "vt") {
                // u and v; a third (w) is allowed and ignored. Some exporters write a single value: pad with 0.
                readReals(cursor, texcoords, 1, "texture coordinate");
                if (cursor.atEnd()) {
                    texcoords.push_back(0.0);
                } else {
                    readReals(cursor, texcoords, 1, "texture coordinate");
                }
            } else if (keyword == "vn") {
                readReals(cursor, normals, 3, "normal");
            }
            // Everything else (mtllib, usemtl, g, o, s, l, p, vp, ...) describes nothing Mesh keeps; materials
            // are never opened, so a missing .mtl cannot fail the read.
        }
        if (!anyContent) {
            throw IoError(file, "empty file (no vertices)");
        }
        line = 0;
    }

    // Per-vertex attribute from per-corner references: kept only when each vertex has exactly one.
    static bool perVertex(const std::vector<std::int32_t>& corner, const std::vector<std::uint32_t>& indices,
                          std::size_t vertices, std::size_t available, std::vector<std::int64_t>& mapping) {
        mapping.assign(vertices, -1);
        bool anyReference = false;
        for (std::size_t c = 0; c < corner.size(); ++c) {
            if (corner[c] < 0) {
                continue;
            }
            anyReference = true;
            std::int64_t& slot = mapping[indices[c]];
            if (slot >= 0 && slot != corner[c]) {
                return false;
            }
            slot = corner[c];
        }
        if (!anyReference) {
            // No face references them: meaningful per vertex only when there is one per vertex.
            if (available != vertices) {
                return false;
            }
            for (std::size_t v = 0; v < vertices; ++v) {
                mapping[v] = static_cast<std::int64_t>(v);
            }
            return true;
        }
        // Vertices in no face (or in faces without this attribute) get none from the faces; when the
        // references are the identity and there is one value per vertex (as our writer produces), they take theirs.
        bool identity = available == vertices;
        bool complete = true;
        for (std::size_t v = 0; v < vertices; ++v) {
            complete = complete && mapping[v] >= 0;
            identity = identity && (mapping[v] < 0 || mapping[v] == static_cast<std::int64_t>(v));
        }
        if (complete) {
            return true;
        }
        if (!identity) {
            return false;
        }
        for (std::size_t v = 0; v < vertices; ++v) {
            mapping[v] = static_cast<std::int64_t>(v);
        }
        return true;
    }

    Mesh finish() {
        const std::size_t vertexCount = positions.size() / 3;
        if (vertexCount == 0) {
            throw IoError(file, "no vertices ('v' lines)");
        }
        if (!faceIndices.empty() && largestIndex >= vertexCount) {
            throw IoError::atLine(file, largestIndexLine,
                                  "face uses vertex " + std::to_string(largestIndex + 1) + " but the file has only " +
                                      std::to_string(vertexCount) + " vertices");
        }
        const bool anyNormalRef = std::any_of(cornerNormal.begin(), cornerNormal.end(), [](auto n) { return n >= 0; });
        if (anyNormalRef && largestNormal >= normals.size() / 3) {
            throw IoError::atLine(file, largestNormalLine,
                                  "face uses normal " + std::to_string(largestNormal + 1) + " but the file has only " +
                                      std::to_string(normals.size() / 3) + " normals");
        }
        const bool anyTexRef = std::any_of(cornerTexcoord.begin(), cornerTexcoord.end(), [](auto t) { return t >= 0; });
        if (anyTexRef && largestTexcoord >= texcoords.size() / 2) {
            throw IoError::atLine(file, largestTexcoordLine,
                                  "face uses texture coordinate " + std::to_string(largestTexcoord + 1) +
                                      " but the file has only " + std::to_string(texcoords.size() / 2));
        }
        Mesh mesh;
        mesh.positions = Eigen::Map<const Positions>(positions.data(), static_cast<Eigen::Index>(vertexCount), 3);
        mesh.faces.reserve(faceOffsets.size() - 1, faceIndices.size());
        for (std::size_t f = 0; f + 1 < faceOffsets.size(); ++f) {
            mesh.faces.add(std::span(faceIndices.data() + faceOffsets[f], faceOffsets[f + 1] - faceOffsets[f]));
        }
        std::vector<std::int64_t> mapping;
        if (!normals.empty() && perVertex(cornerNormal, faceIndices, vertexCount, normals.size() / 3, mapping)) {
            mesh.normals.resize(static_cast<Eigen::Index>(vertexCount), 3);
            for (std::size_t v = 0; v < vertexCount; ++v) {
                for (int k = 0; k < 3; ++k) {
                    mesh.normals(static_cast<Eigen::Index>(v), k) =
                        normals[static_cast<std::size_t>(mapping[v]) * 3 + k];
                }
            }
        }
        if (!texcoords.empty() && perVertex(cornerTexcoord, faceIndices, vertexCount, texcoords.size() / 2, mapping)) {
            mesh.texcoords.resize(static_cast<Eigen::Index>(vertexCount), 2);
            for (std::size_t v = 0; v < vertexCount; ++v) {
                for (int k = 0; k < 2; ++k) {
                    mesh.texcoords(static_cast<Eigen::Index>(v), k) =
                        texcoords[static_cast<std::size_t>(mapping[v]) * 2 + k];
                }
            }
        }
        return mesh;
    }
};

void appendReal(std::string& out, double value) {
    char buffer[32];
    // Shortest representation that reads back to exactly this double.
    const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
    out.append(buffer, ptr);
}

void appendIndex(std::string& out, std::uint64_t value) {
    char buffer[24];
    const auto [ptr, ec] = std::to_chars(buffer, buffer + sizeof(buffer), value);
    out.append(buffer, ptr);
}

} // namespace

Mesh parseObj(std::string_view text, const std::filesystem::path& file) {
    ObjParser parser(file);
    const std::size_t estimate = text.size() / 40;
    parser.positions.reserve(estimate * 3);
    parser.faceIndices.reserve(estimate * 4);
    parser.cornerNormal.reserve(estimate * 4);
    parser.cornerTexcoord.reserve(estimate * 4);
    parser.parse(text);
    return parser.finish();
}

Mesh readObj(const std::filesystem::path& file) {
    const detail::FileBytes bytes(file);
    return parseObj(bytes.view(), file);
}

void writeObj(const std::filesystem::path& file, const Mesh& mesh) {
    mesh.validate(file.string());
    std::string out;
    out.reserve(static_cast<std::size_t>(mesh.positions.rows()) * 40 + mesh.faces.indices().size() * 8);
    out += "# written by facsmap\n";
    auto appendRow = [&out](const char* keyword, const auto& row) {
        out += keyword;
        for (Eigen::Index k = 0; k < row.size(); ++k) {
            out += ' ';
            appendReal(out, row(k));
        }
        out += '\n';
    };
    for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v) {
        appendRow("v", mesh.positions.row(v));
    }
    const bool hasTex = mesh.texcoords.rows() != 0;
    const bool hasNormals = mesh.normals.rows() != 0;
    for (Eigen::Index v = 0; v < mesh.texcoords.rows(); ++v) {
        appendRow("vt", mesh.texcoords.row(v));
    }
    for (Eigen::Index v = 0; v < mesh.normals.rows(); ++v) {
        appendRow("vn", mesh.normals.row(v));
    }
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
        out += 'f';
        for (const std::uint32_t v : mesh.faces[f]) {
            out += ' ';
            appendIndex(out, std::uint64_t{v} + 1);
            if (hasTex || hasNormals) {
                out += '/';
                if (hasTex) {
                    appendIndex(out, std::uint64_t{v} + 1);
                }
                if (hasNormals) {
                    out += '/';
                    appendIndex(out, std::uint64_t{v} + 1);
                }
            }
        }
        out += '\n';
    }
    writeFileAtomically(
        file, [&out](std::ostream& stream) { stream.write(out.data(), static_cast<std::streamsize>(out.size())); });
}

} // namespace facsmap
