// Writes the fuzz targets' seed corpora (one folder per target under the given folder) with facsmap's own writers:
// meshes in OBJ and all three PLY encodings, landmarks, the built-in recipes, a manifest, and rigs (a point cloud and
// a mesh target) with their payloads for the structure-aware rig target. Hand-written seeds for syntax the writers
// never produce (comments, negative OBJ indices, polygons) are kept in tests/fuzz/seeds/.
// Usage: fuzz_make_seeds OUT_DIR

#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/obj_io.hpp"
#include "facsmap/io/ply_io.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using namespace facsmap;

namespace {

// A 3 x 3 grid of vertices: four quads, bent so no two faces are coplanar.
Mesh grid() {
    Mesh mesh;
    mesh.positions.resize(9, 3);
    for (int i = 0; i < 9; ++i) {
        mesh.positions.row(i) << i % 3, i / 3, 0.1 * ((i * 7) % 5);
    }
    for (std::uint32_t y = 0; y < 2; ++y) {
        for (std::uint32_t x = 0; x < 2; ++x) {
            const std::uint32_t v = 3 * y + x;
            mesh.faces.add({v, v + 1, v + 4, v + 3});
        }
    }
    return mesh;
}

void writeText(const fs::path& file, const std::string& text) { std::ofstream(file, std::ios::binary) << text; }

std::vector<char> bytesOf(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void meshSeeds(const fs::path& out) {
    Mesh mesh = grid();
    writeObj(out / "obj" / "grid.obj", mesh);
    Mesh triangles = mesh;
    triangles.faces = Faces();
    for (const Triangle& t : mesh.triangles()) triangles.faces.add({t[0], t[1], t[2]});
    writeObj(out / "obj" / "triangles.obj", triangles);
    Mesh cloud = mesh;
    cloud.faces = Faces();
    writeObj(out / "obj" / "cloud.obj", cloud);
    PlyWriteOptions ply;
    const std::pair<const char*, PlyWriteOptions::Encoding> encodings[] = {
        {"ascii", PlyWriteOptions::Encoding::Ascii},
        {"binary_le", PlyWriteOptions::Encoding::BinaryLittleEndian},
        {"binary_be", PlyWriteOptions::Encoding::BinaryBigEndian}};
    for (const auto& [name, encoding] : encodings) {
        ply.encoding = encoding;
        ply.doublePrecision = encoding != PlyWriteOptions::Encoding::BinaryBigEndian;
        writePly(out / "ply" / (std::string(name) + ".ply"), mesh, ply);
        writePly(out / "ply" / (std::string(name) + "_cloud.ply"), cloud, ply);
    }
    ply.encoding = PlyWriteOptions::Encoding::Ascii;
    ply.scalars.assign(9, 0.5f);
    ply.colours.assign(9, {10, 20, 30});
    writePly(out / "ply" / "ascii_scalars_colours.ply", mesh, ply);
}

void landmarkSeeds(const fs::path& out) {
    Landmarks landmarks;
    landmarks.units = "cm";
    landmarks.byName["nose_tip"].vertex = 4;
    landmarks.byName["chin"].position = Eigen::Vector3d(1.0, -2.5, 0.25);
    writeLandmarks(out / "landmarks" / "mixed.json", landmarks);
    writeText(out / "landmarks" / "vertices.json",
              R"({"units": "mm", "landmarks": {"eye_l": {"vertex": 1}, "eye_r": {"vertex": 2}}})");
}

void recipeSeeds(const fs::path& out) {
    for (const std::string& name : builtinRecipeNames()) {
        writeText(out / "recipe" / (name + ".json"), recipeToJson(builtinRecipe(name)));
    }
}

void manifestSeeds(const fs::path& out) {
    writeText(out / "manifest" / "issue_form.json",
              R"({"source": {"neutral": "n.obj", "shapes": "shapes", "landmarks": "l.json", "region": "0-11247"},
 "targets": [{"id": "a", "mesh": "a.obj", "landmarks": "a.json"}, {"id": "b", "mesh": "b.ply", "landmarks": "b.json"}],
 "jobs": ["transfer", {"render": {"recipes": ["happiness"], "size": "256x256"}}, {"export": {"recipe": "anger"}}]})");
    writeText(out / "manifest" / "template.json",
              R"({"source": {"neutral": "n.obj", "shapes": "shapes", "landmarks": "l.json", "template": "t.obj",
 "template_landmarks": "t.json"}, "targets": [{"id": "a", "mesh": "a.obj", "landmarks": "a.json", "region": "0-9"}],
 "jobs": [{"render": {"recipes": ["surprise", "fear"], "fps": 24, "peak": true, "samples": 1}}]})");
}

void rigSeeds(const fs::path& out) {
    const Mesh mesh = grid();
    std::vector<Positions> shapes(2, Positions::Zero(9, 3));
    shapes[0](4, 2) = 0.5;
    shapes[1](1, 0) = -0.25;
    const std::vector<std::string> names = {"jawOpen", "mouthSmile_L"};
    const std::vector<ActionUnit> aus = {{"AU26", {{0, 1.0f}}}, {"AU12", {{1, 0.8f}, {0, 0.1f}}}};
    SampledRigOptions options;
    options.densePoints = 12;
    Rig cloud = makeSampledRig(mesh, names, shapes, aus, options);
    writeRig(out / "rig" / "cloud.facsrig", cloud);
    Rig withFaces = cloud;
    withFaces.target.faces.add({0, 1, 2});
    withFaces.target.faces.add({2, 3, 4, 5});
    withFaces.units = "mm";
    writeRig(out / "rig" / "mesh.facsrig", withFaces);
    // The structure-aware target's input: the section count (bytes 12..15 of the header) and the payload.
    for (const char* name : {"cloud", "mesh"}) {
        const std::vector<char> bytes = bytesOf(out / "rig" / (std::string(name) + ".facsrig"));
        std::string input(bytes.begin() + 12, bytes.begin() + 16);
        input.append(bytes.begin() + 32, bytes.end());
        writeText(out / "rig_payload" / (std::string(name) + ".bin"), input);
    }
}

} // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: %s OUT_DIR\n", argv[0]);
        return 2;
    }
    const fs::path out = argv[1];
    for (const char* target : {"obj", "ply", "landmarks", "recipe", "manifest", "rig", "rig_payload"}) {
        fs::create_directories(out / target);
    }
    try {
        meshSeeds(out);
        landmarkSeeds(out);
        recipeSeeds(out);
        manifestSeeds(out);
        rigSeeds(out);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fuzz_make_seeds: %s\n", e.what());
        return 1;
    }
    return 0;
}
