#include "facsmap/core/vertex_region.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <charconv>
#include <string>

namespace facsmap {

namespace {

std::uint64_t parseIndex(std::string_view token, std::string_view whole) {
    std::uint64_t value = 0;
    const auto* first = token.data();
    const auto* last = token.data() + token.size();
    const auto [ptr, ec] = std::from_chars(first, last, value);
    if (token.empty() || ec != std::errc() || ptr != last) {
        throw InvalidInput("vertex region '" + std::string(whole) + "': '" + std::string(token) +
                           "' is not a vertex index");
    }
    return value;
}

std::string_view trim(std::string_view s) {
    while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) {
        s.remove_prefix(1);
    }
    while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) {
        s.remove_suffix(1);
    }
    return s;
}

} // namespace

std::vector<std::uint32_t> parseVertexRanges(std::string_view text, std::size_t vertexCount) {
    std::vector<std::uint32_t> out;
    if (trim(text).empty()) {
        throw InvalidInput("vertex region is empty");
    }
    std::size_t start = 0;
    while (start <= text.size()) {
        const std::size_t comma = std::min(text.find(',', start), text.size());
        const std::string_view part = trim(text.substr(start, comma - start));
        const std::size_t dash = part.find('-');
        const std::uint64_t lo = parseIndex(trim(part.substr(0, dash)), text);
        const std::uint64_t hi = dash == std::string_view::npos ? lo : parseIndex(trim(part.substr(dash + 1)), text);
        if (hi < lo) {
            throw InvalidInput("vertex region '" + std::string(text) + "': range " + std::string(part) +
                               " is reversed");
        }
        if (hi >= vertexCount) {
            throw InvalidInput("vertex region '" + std::string(text) + "': vertex " + std::to_string(hi) +
                               " is out of range (the mesh has " + std::to_string(vertexCount) + " vertices)");
        }
        for (std::uint64_t i = lo; i <= hi; ++i) {
            out.push_back(static_cast<std::uint32_t>(i));
        }
        start = comma + 1;
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

SubMesh cutToVertices(const Mesh& mesh, std::span<const std::uint32_t> vertices) {
    SubMesh sub;
    const std::size_t n = mesh.vertexCount();
    sub.fromOriginal.assign(n, -1);
    for (std::size_t k = 0; k < vertices.size(); ++k) {
        if (vertices[k] >= n || (k > 0 && vertices[k] <= vertices[k - 1])) {
            throw InvalidInput("cutToVertices: indices must be sorted, unique and below " + std::to_string(n));
        }
        sub.fromOriginal[vertices[k]] = static_cast<std::int64_t>(k);
    }
    sub.toOriginal.assign(vertices.begin(), vertices.end());
    const auto m = static_cast<Eigen::Index>(vertices.size());
    sub.mesh.positions.resize(m, 3);
    if (mesh.normals.rows() != 0) {
        sub.mesh.normals.resize(m, 3);
    }
    if (mesh.texcoords.rows() != 0) {
        sub.mesh.texcoords.resize(m, 2);
    }
    for (Eigen::Index k = 0; k < m; ++k) {
        const auto o = static_cast<Eigen::Index>(vertices[static_cast<std::size_t>(k)]);
        sub.mesh.positions.row(k) = mesh.positions.row(o);
        if (mesh.normals.rows() != 0) {
            sub.mesh.normals.row(k) = mesh.normals.row(o);
        }
        if (mesh.texcoords.rows() != 0) {
            sub.mesh.texcoords.row(k) = mesh.texcoords.row(o);
        }
    }
    std::vector<std::uint32_t> face;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
        face.clear();
        bool inside = true;
        for (std::uint32_t vtx : mesh.faces[f]) {
            if (sub.fromOriginal[vtx] < 0) {
                inside = false;
                break;
            }
            face.push_back(static_cast<std::uint32_t>(sub.fromOriginal[vtx]));
        }
        if (inside) {
            sub.mesh.faces.add(face);
        }
    }
    return sub;
}

} // namespace facsmap
