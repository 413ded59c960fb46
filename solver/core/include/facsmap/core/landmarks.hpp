#pragma once
/// @file
/// Named landmarks on a mesh (facsmap/io/landmarks_json.hpp reads and writes them as JSON:
/// {"units":"cm","landmarks":{"nose_tip":{"vertex":4857},"chin":{"position":[0,-7.6,10.4]}}}).
/// Each landmark is a vertex index of its mesh, or a 3D point, or both (the vertex wins when both are given).

#include "facsmap/core/mesh.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace facsmap {

struct Landmark {
    std::optional<std::uint32_t> vertex;
    std::optional<Eigen::Vector3d> position;
};

struct Landmarks {
    std::string units; ///< as written in the file ("cm", "mm", ...); empty when the file gives none
    std::map<std::string, Landmark> byName;

    /// The landmark's point: the mesh vertex when it has one, else its stored position.
    /// @throws InvalidInput when the name is unknown or its vertex index is out of range for `mesh`.
    Eigen::Vector3d positionOf(const std::string& name, const Mesh& mesh) const;
    bool contains(const std::string& name) const { return byName.count(name) != 0; }
};

/// Checks that every landmark with a vertex index is within `mesh`.
/// @throws IoError naming `file` and the first landmark whose vertex is out of range.
void checkLandmarks(const Landmarks& landmarks, const Mesh& mesh, const std::filesystem::path& file);

/// Renumbers vertex landmarks into a cut of their mesh (`fromOriginal`: original index -> cut index, -1 outside;
/// see vertex_region.hpp's SubMesh). Position landmarks are kept as they are.
/// @throws InvalidInput naming `file` when a landmark vertex lies outside the cut ("outside the <regionName> region").
Landmarks landmarksInCut(const Landmarks& landmarks, std::span<const std::int64_t> fromOriginal,
                         const std::filesystem::path& file, std::string_view regionName = "target");

} // namespace facsmap
