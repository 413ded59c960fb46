// facsmap export RIG --out FILE.glb [--recipe NAME|FILE.json] [--fps 30] [--units U] [--epsilon E] [--morphs aus|shapes]
// Writes the rig as binary glTF 2.0 (facsmap/export/gltf_export.hpp), on the CPU only: the dense target in metres, one
// morph target per AU (the AU at weight 1, exactly as playback gives it) or per source shape under its source name,
// and, with a recipe, its animation of the morph weights.

#include "commands.hpp"
#include "export_command.hpp"
#include "gltf_summary.hpp"
#include "terminal_progress.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/export/gltf_export.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

namespace facsmap::cli {

std::string describeGltfExport(const std::filesystem::path& file, const std::string& sourceUnits,
                               const GltfExportStats& stats) {
    std::size_t sparse = 0;
    std::size_t deltaBytes = 0;
    std::size_t denseBytes = 0;
    for (std::size_t a = 0; a < stats.positionDeltas.size(); ++a) {
        sparse += stats.positionDeltas[a].sparse ? 1 : 0;
        deltaBytes += stats.positionDeltas[a].bytes + stats.normalDeltas[a].bytes;
        denseBytes += stats.positionDeltas[a].denseBytes + stats.normalDeltas[a].denseBytes;
    }
    char line[512];
    std::snprintf(line, sizeof line,
                  "wrote %s: %zu vertices, %zu triangles%s, %zu morph targets (%zu with sparse positions), "
                  "%zu animation frames; coordinates scaled %s -> m (x%g); %zu bytes (morph deltas %zu bytes, "
                  "all dense would be %zu)",
                  file.string().c_str(), stats.vertices, stats.triangles, stats.triangles == 0 ? " (points)" : "",
                  stats.targetNames.size(), sparse, stats.animationFrames, sourceUnits.c_str(), stats.metresPerUnit,
                  stats.fileBytes, deltaBytes, denseBytes);
    std::string text = line;
    if (stats.restNormalFallbacks > 0) {
        text += "\n  note: " + std::to_string(stats.restNormalFallbacks) +
                " vertices have no rest normal (no area around them) and were given +Z";
    }
    return text;
}

void runExport(const ExportArgs& args) {
    TerminalProgress progress;
    progress.stage("loading rig");
    const Rig rig = readRig(args.rig);
    std::optional<Recipe> recipe;
    if (!args.recipe.empty()) {
        recipe = loadRecipe(args.recipe);
    }
    progress.stage("export glTF");
    GltfExportOptions options;
    options.fps = args.fps;
    options.units = args.units;
    options.positionEpsilon = args.epsilon;
    options.morphs = args.morphs == "shapes" ? GltfMorphs::Shapes : GltfMorphs::ActionUnits;
    const std::filesystem::path out(args.out);
    if (out.has_parent_path()) {
        std::filesystem::create_directories(out.parent_path());
    }
    const GltfExportStats stats = exportGltf(args.out, rig, recipe ? &*recipe : nullptr, options);
    progress.done();
    std::cout << describeGltfExport(args.out, args.units.empty() ? rig.units : args.units, stats) << '\n';
}

void addExportCommand(CLI::App& app) {
    auto args = std::make_shared<ExportArgs>();
    CLI::App* cmd = app.add_subcommand(
        "export", "write a rig as glTF 2.0 (.glb): morph target per AU or per source shape, optional recipe "
                  "animation, metres");
    cmd->add_option("rig", args->rig, "rig file (.facsrig)")->required();
    cmd->add_option("--out", args->out, "output .glb file")->required();
    cmd->add_option("--recipe", args->recipe, "built-in recipe name or recipe JSON file: adds its animation");
    cmd->add_option("--fps", args->fps, "animation keyframes per second (default 30)");
    cmd->add_option("--units", args->units,
                    "units of the rig's coordinates (mm, cm, dm, m, km, in, ft); "
                    "default: the rig's own");
    cmd->add_option("--epsilon", args->epsilon,
                    "a vertex moves in an AU above this fraction of the face's bounding-box diagonal; smaller "
                    "deltas are written as zero (sparse morph targets)")
        ->capture_default_str();
    cmd->add_option("--morphs", args->morphs,
                    "aus: a morph target per AU; shapes: one per transferred source shape under the source's name "
                    "(ARKit-style jawOpen, mouthSmile_L for ICT-FaceKit), for blendshape-weight trackers")
        ->check(CLI::IsMember({"aus", "shapes"}))
        ->capture_default_str();
    cmd->callback([args] { runExport(*args); });
}

} // namespace facsmap::cli
