// facsmap info FILE... [--json]: what a mesh file holds (counts, face arities, bounds, unit guess, topology).

#include "commands.hpp"

#include "facsmap/io/mesh_io.hpp"
#include "facsmap/core/mesh_topology.hpp"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

namespace facsmap::cli {
namespace {

struct InfoOptions {
    std::vector<std::string> files;
    bool json = false;
};

std::string arityName(std::size_t arity) {
    if (arity == 3) return "triangles";
    if (arity == 4) return "quads";
    return std::to_string(arity) + "-gons";
}

nlohmann::ordered_json toJson(const std::string& file, const Mesh& mesh, const MeshStats& stats) {
    nlohmann::ordered_json json;
    json["file"] = file;
    json["vertices"] = stats.vertices;
    json["faces"] = stats.faces;
    nlohmann::ordered_json arity = nlohmann::ordered_json::object();
    for (const auto& [n, count] : stats.facesByArity) arity[std::to_string(n)] = count;
    json["faces_by_arity"] = arity;
    if (stats.bounds) {
        json["bounds"] = {{"min", {stats.bounds->min.x(), stats.bounds->min.y(), stats.bounds->min.z()}},
                          {"max", {stats.bounds->max.x(), stats.bounds->max.y(), stats.bounds->max.z()}}};
    }
    json["unit_guess"] = stats.unitGuess;
    json["normals"] = mesh.normals.rows() != 0;
    json["texcoords"] = mesh.texcoords.rows() != 0;
    json["edges"] = stats.edges;
    json["boundary_edges"] = stats.boundaryEdges;
    json["boundary_loops"] = stats.boundaryLoops;
    json["non_manifold_edges"] = stats.nonManifoldEdges;
    json["components"] = stats.components;
    json["isolated_vertices"] = stats.isolatedVertices;
    return json;
}

void printText(const std::string& file, const Mesh& mesh, const MeshStats& stats) {
    std::printf("%s\n", file.c_str());
    std::printf("  vertices            %zu%s\n", stats.vertices, mesh.isPointCloud() ? " (point cloud)" : "");
    std::string arity;
    for (const auto& [n, count] : stats.facesByArity) {
        arity += (arity.empty() ? "" : ", ") + std::to_string(count) + " " + arityName(n);
    }
    std::printf("  faces               %zu%s%s%s\n", stats.faces, arity.empty() ? "" : " (", arity.c_str(),
                arity.empty() ? "" : ")");
    if (stats.bounds) {
        const Bounds& b = *stats.bounds;
        std::printf("  bounds min          %.6g %.6g %.6g\n", b.min.x(), b.min.y(), b.min.z());
        std::printf("  bounds max          %.6g %.6g %.6g\n", b.max.x(), b.max.y(), b.max.z());
        std::printf("  extent              %.6g x %.6g x %.6g\n", b.extent().x(), b.extent().y(), b.extent().z());
    }
    std::printf("  unit guess          %s\n", stats.unitGuess.c_str());
    std::printf("  normals, texcoords  %s, %s (per vertex)\n", mesh.normals.rows() != 0 ? "yes" : "no",
                mesh.texcoords.rows() != 0 ? "yes" : "no");
    std::printf("  edges               %zu (%zu boundary)\n", stats.edges, stats.boundaryEdges);
    std::printf("  boundary loops      %zu\n", stats.boundaryLoops);
    std::printf("  non-manifold edges  %zu\n", stats.nonManifoldEdges);
    std::printf("  components          %zu\n", stats.components);
    std::printf("  isolated vertices   %zu\n", stats.isolatedVertices);
}

void runInfo(const InfoOptions& options) {
    for (const std::string& file : options.files) {
        const Mesh mesh = readMesh(file);
        const MeshStats stats = analyseMesh(mesh);
        if (options.json) {
            std::cout << toJson(file, mesh, stats).dump() << '\n';
        } else {
            printText(file, mesh, stats);
        }
    }
    std::cout.flush();
}

} // namespace

void addInfoCommand(CLI::App& app) {
    auto options = std::make_shared<InfoOptions>();
    CLI::App* sub =
        app.add_subcommand("info", "Print vertex/face counts, bounds, a unit guess and topology of mesh files");
    sub->add_option("files", options->files, "OBJ or PLY files")->required();
    sub->add_flag("--json", options->json, "One JSON object per line per file");
    sub->callback([options] { runInfo(*options); });
}

} // namespace facsmap::cli
