#include "facsmap/core/landmarks.hpp"

#include "facsmap/core/error.hpp"

#include <string>

namespace facsmap {

Eigen::Vector3d Landmarks::positionOf(const std::string& name, const Mesh& mesh) const {
    const auto it = byName.find(name);
    if (it == byName.end()) {
        throw InvalidInput("no landmark named '" + name + "'");
    }
    const Landmark& landmark = it->second;
    if (landmark.vertex) {
        if (*landmark.vertex >= mesh.vertexCount()) {
            throw InvalidInput("landmark '" + name + "': vertex " + std::to_string(*landmark.vertex) +
                               " is out of range (mesh has " + std::to_string(mesh.vertexCount()) + " vertices)");
        }
        return mesh.positions.row(*landmark.vertex).transpose();
    }
    if (landmark.position) {
        return *landmark.position;
    }
    throw InvalidInput("landmark '" + name + "' has neither a vertex nor a position");
}

void checkLandmarks(const Landmarks& landmarks, const Mesh& mesh, const std::filesystem::path& file) {
    for (const auto& [name, landmark] : landmarks.byName) {
        if (landmark.vertex && *landmark.vertex >= mesh.vertexCount()) {
            throw IoError(file, "landmark '" + name + "': vertex " + std::to_string(*landmark.vertex) +
                                    " is out of range (the mesh has " + std::to_string(mesh.vertexCount()) +
                                    " vertices)");
        }
    }
}

Landmarks landmarksInCut(const Landmarks& landmarks, std::span<const std::int64_t> fromOriginal,
                         const std::filesystem::path& file, std::string_view regionName) {
    Landmarks out = landmarks;
    for (auto& [name, lm] : out.byName) {
        if (!lm.vertex) {
            continue;
        }
        const std::int64_t inside = *lm.vertex < fromOriginal.size() ? fromOriginal[*lm.vertex] : -1;
        if (inside < 0) {
            throw InvalidInput(file.string() + ": landmark '" + name + "' (vertex " + std::to_string(*lm.vertex) +
                               ") is outside the " + std::string(regionName) + " region");
        }
        lm.vertex = static_cast<std::uint32_t>(inside);
    }
    return out;
}

} // namespace facsmap
