#pragma once
/// @file
/// The batch manifest: one source, many targets, the jobs to run on every target (docs/batch.md).
///
/// {"source": {"neutral": N, "shapes": DIR, "landmarks": L, "region": "0-11247",
///             "template": T, "template_landmarks": TL, "template_region": R},     // template keys optional
///  "targets": [{"id": "a", "mesh": M, "landmarks": L, "region": R}, ...],         // region optional
///  "jobs": ["transfer",
///           {"render": {"recipes": ["happiness", "my.json"], "stimuli": DIR, "size": "256x256", "fps": 30,
///                       "view": "front", "peak": false, "samples": 4}},
///           {"export": {"recipe": "happiness"}}]}
/// The source's "region" is the part of it that is transferred: `facsmap transfer`'s --template-region when the source
/// is its own template (no "template"), its --source-region otherwise. Relative paths are relative to the manifest's
/// folder. Target ids name output folders: letters, digits, '-', '_'
/// and '.', not starting with '.', unique. "transfer" must come first (the other jobs read its rig). Unknown keys are
/// errors: they are typos more often than not.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facsmap {

struct BatchSource {
    std::filesystem::path neutral;
    std::filesystem::path shapes; ///< a folder of shape meshes
    std::filesystem::path landmarks;
    std::string region; ///< vertex ranges of the source that are transferred ("" = transfer's default)
    std::filesystem::path templateMesh;
    std::filesystem::path templateLandmarks;
    std::string templateRegion;
};

struct BatchTarget {
    std::string id;
    std::filesystem::path mesh;
    std::filesystem::path landmarks;
    std::string region;
};

/// One recipe a render job plays: its output folder name and what loadRecipe reads (a built-in name or a file).
struct RenderRecipe {
    std::string name;
    std::string recipe;
};

struct RenderJob {
    /// The listed ones, then the stimuli folder's stimulus_*.json in name order (what `facsmap stimuli` writes; its
    /// stimuli.json beside them is the parameters, not a recipe).
    std::vector<RenderRecipe> recipes;
    std::string size = "256x256";
    double fps = 30.0;
    std::string view = "front";
    bool peak = false;         ///< one frame per recipe, at its peak
    std::uint32_t samples = 4; ///< MSAA samples (1 renders ~1.5x faster on lavapipe)
};

struct ExportJob {
    std::string recipe; ///< "" = morph targets only
};

struct BatchJob {
    enum class Kind { Transfer, Render, Export };
    Kind kind = Kind::Transfer;
    RenderJob render;
    ExportJob exportJob;
    /// "transfer", "render" or "export": the job's name in done records and summaries (unique per manifest).
    std::string name() const;
    /// The job's options as canonical JSON: part of its done-record key, so editing them reruns it.
    std::string optionsKey() const;
};

struct BatchManifest {
    std::filesystem::path file; ///< absolute
    BatchSource source;
    std::vector<BatchTarget> targets;
    std::vector<BatchJob> jobs;
};

/// Parses manifest text; relative paths are resolved against `folder`; `origin` names the text in messages.
/// A stimuli folder is listed here (it must exist). @throws InvalidInput naming origin and the key.
BatchManifest parseManifest(const std::string& text, const std::filesystem::path& origin,
                            const std::filesystem::path& folder);

/// Reads a manifest file. @throws IoError naming the file for every problem in it.
BatchManifest readManifest(const std::filesystem::path& file);

/// A shard: part `index` (0-based) of `count`.
struct Shard {
    std::uint32_t index = 0;
    std::uint32_t count = 1;
};

/// Parses "I/N" with 0 <= I < N <= 100000. @throws InvalidInput quoting the text.
Shard parseShard(const std::string& text);

/// The targets of a shard, as indices into manifest.targets: every N-th from I (round robin, so shards get mixed
/// targets and stay balanced when the manifest is sorted by size). Depends on the manifest order only.
std::vector<std::size_t> shardTargets(const BatchManifest& manifest, Shard shard);

} // namespace facsmap
