// facsmap ict-identity --data DIR [--modes 10] [--seed 0 | --weights w0,w1,...] [--full-head] --out FILE.obj
// Writes a new face made from ICT-FaceKit's identity PCA modes: neutral + sum_k w_k (identity_k - neutral), the way
// upstream makes identities (weights ~ N(0,1)). By default only the skin (vertices 0..11247, the part a scan of a
// person would show; faces entirely inside it) is written, in ICT's vertex order, so ICT's landmark file
// (data/landmarks/ict_neutral.json) applies to the result unchanged. --seed draws the weights with std::mt19937_64
// and std::normal_distribution (deterministic for one standard library); --weights gives them explicitly.

#include "commands.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/io/mesh_io.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace facsmap::cli {
namespace {

namespace fs = std::filesystem;

struct IctIdentityArgs {
    std::string data;
    std::uint32_t modes = 10;
    std::uint64_t seed = 0;
    std::vector<double> weights;
    bool fullHead = false;
    std::string out;
};

constexpr std::uint32_t kIctSkinVertices = 11248;
constexpr std::uint32_t kIctModes = 10;

void runIctIdentity(const IctIdentityArgs& args) {
    const fs::path ict = fs::path(args.data) / "ict-facekit";
    if (!fs::is_directory(ict / "identities")) {
        throw InvalidInput("--data " + args.data + ": no ict-facekit/identities folder there");
    }
    std::vector<double> weights = args.weights;
    if (weights.empty()) {
        if (args.modes < 1 || args.modes > kIctModes) {
            throw InvalidInput("--modes " + std::to_string(args.modes) + ": ICT-FaceKit has modes 1.." +
                               std::to_string(kIctModes));
        }
        std::mt19937_64 rng(args.seed);
        std::normal_distribution<double> normal(0.0, 1.0);
        for (std::uint32_t k = 0; k < args.modes; ++k) {
            weights.push_back(normal(rng));
        }
    } else if (weights.size() > kIctModes) {
        throw InvalidInput("--weights: " + std::to_string(weights.size()) + " weights for " +
                           std::to_string(kIctModes) + " modes");
    }
    const Mesh neutral = readMesh(ict / "generic_neutral_mesh.obj");
    Mesh face = neutral;
    face.normals = Positions();
    for (std::size_t k = 0; k < weights.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "identity%03zu.obj", k);
        const Mesh mode = readMesh(ict / "identities" / name);
        if (mode.vertexCount() != neutral.vertexCount()) {
            throw IoError(ict / "identities" / name, "vertex count differs from the neutral's");
        }
        face.positions += weights[k] * (mode.positions - neutral.positions);
    }
    if (!args.fullHead) {
        Mesh skin;
        skin.positions = face.positions.topRows(kIctSkinVertices);
        for (std::size_t f = 0; f < face.faces.size(); ++f) {
            const auto v = face.faces[f];
            if (std::all_of(v.begin(), v.end(), [](std::uint32_t i) { return i < kIctSkinVertices; })) {
                skin.faces.add(v);
            }
        }
        face = std::move(skin);
    }
    writeMesh(args.out, face);
    std::cout << "wrote " << args.out << ": " << face.vertexCount() << " vertices, " << face.faces.size()
              << " faces; identity weights";
    for (double w : weights) {
        std::cout << ' ' << w;
    }
    std::cout << "\n";
}

} // namespace

void addIctIdentityCommand(CLI::App& app) {
    auto args = std::make_shared<IctIdentityArgs>();
    CLI::App* cmd = app.add_subcommand("ict-identity", "write a new face from ICT-FaceKit's identity modes "
                                                       "(landmarks: data/landmarks/ict_neutral.json)");
    cmd->add_option("--data", args->data, "shared data directory (holds ict-facekit/)")->required();
    cmd->add_option("--modes", args->modes, "identity modes to draw weights for (1..10)")->capture_default_str();
    cmd->add_option("--seed", args->seed, "seed of the N(0,1) weights")->capture_default_str();
    cmd->add_option("--weights", args->weights, "explicit weights instead (comma-separated)")->delimiter(',');
    cmd->add_flag("--full-head", args->fullHead, "write every ICT vertex (eyes, teeth...), not only the skin");
    cmd->add_option("--out", args->out, "output mesh (.obj or .ply)")->required();
    cmd->callback([args] { runIctIdentity(*args); });
}

} // namespace facsmap::cli
