#include "facsmap/batch/manifest.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/core/error.hpp"

#include "whole_file.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <charconv>
#include <set>

namespace facsmap {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

// A problem found while parsing, before we know whether the caller wants InvalidInput (text) or IoError (file).
struct Problem {
    std::string message;
};

void rejectUnknownKeys(const Json& object, std::initializer_list<const char*> known, const std::string& where) {
    for (auto it = object.begin(); it != object.end(); ++it) {
        const std::string& key = it.key(); // a named reference: clang 14 cannot capture a structured binding
        if (std::none_of(known.begin(), known.end(), [&](const char* k) { return key == k; })) {
            std::string list;
            for (const char* k : known) {
                list += (list.empty() ? "" : ", ") + std::string(k);
            }
            throw Problem{where + ": unknown key \"" + key + "\" (expected: " + list + ")"};
        }
    }
}

const Json& member(const Json& object, const char* key, const std::string& where) {
    const auto it = object.find(key);
    if (it == object.end()) {
        throw Problem{where + ": missing \"" + key + "\""};
    }
    return *it;
}

std::string text(const Json& value, const char* key, const std::string& where) {
    if (!value.is_string() || value.get<std::string>().empty()) {
        throw Problem{where + ": \"" + key + "\" must be a non-empty string"};
    }
    return value.get<std::string>();
}

std::string optionalText(const Json& object, const char* key, const std::string& where) {
    return object.contains(key) ? text(object[key], key, where) : std::string();
}

fs::path pathIn(const fs::path& folder, const std::string& value) {
    const fs::path path(value);
    return (path.is_absolute() ? path : folder / path).lexically_normal();
}

fs::path requiredPath(const Json& object, const char* key, const std::string& where, const fs::path& folder) {
    return pathIn(folder, text(member(object, key, where), key, where));
}

fs::path optionalPath(const Json& object, const char* key, const std::string& where, const fs::path& folder) {
    const std::string value = optionalText(object, key, where);
    return value.empty() ? fs::path() : pathIn(folder, value);
}

bool validId(const std::string& id) {
    return !id.empty() && id.size() <= 128 && id[0] != '.' && std::all_of(id.begin(), id.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
               c == '.';
    });
}

BatchSource parseSource(const Json& source, const fs::path& folder) {
    const std::string where = "\"source\"";
    if (!source.is_object()) {
        throw Problem{where + " must be an object"};
    }
    rejectUnknownKeys(source,
                      {"neutral", "shapes", "landmarks", "region", "template", "template_landmarks", "template_region"},
                      where);
    BatchSource result;
    result.neutral = requiredPath(source, "neutral", where, folder);
    result.shapes = requiredPath(source, "shapes", where, folder);
    result.landmarks = requiredPath(source, "landmarks", where, folder);
    result.region = optionalText(source, "region", where);
    result.templateMesh = optionalPath(source, "template", where, folder);
    result.templateLandmarks = optionalPath(source, "template_landmarks", where, folder);
    result.templateRegion = optionalText(source, "template_region", where);
    if (result.templateMesh.empty() != result.templateLandmarks.empty()) {
        throw Problem{where + ": \"template\" and \"template_landmarks\" go together"};
    }
    return result;
}

std::vector<BatchTarget> parseTargets(const Json& targets, const fs::path& folder) {
    if (!targets.is_array() || targets.empty()) {
        throw Problem{"\"targets\" must be a non-empty array"};
    }
    std::vector<BatchTarget> result;
    std::set<std::string> ids;
    for (std::size_t i = 0; i < targets.size(); ++i) {
        const std::string where = "target " + std::to_string(i);
        const Json& target = targets[i];
        if (!target.is_object()) {
            throw Problem{where + " must be an object"};
        }
        rejectUnknownKeys(target, {"id", "mesh", "landmarks", "region"}, where);
        BatchTarget t;
        t.id = text(member(target, "id", where), "id", where);
        if (!validId(t.id)) {
            throw Problem{
                where + ": id \"" + t.id +
                "\" must be 1-128 letters, digits, '-', '_' or '.', not starting with '.' (it names a folder)"};
        }
        if (!ids.insert(t.id).second) {
            throw Problem{where + ": id \"" + t.id + "\" is used twice"};
        }
        t.mesh = requiredPath(target, "mesh", where, folder);
        t.landmarks = requiredPath(target, "landmarks", where, folder);
        t.region = optionalText(target, "region", where);
        result.push_back(std::move(t));
    }
    return result;
}

std::string recipeFolderName(const std::string& recipe) {
    const fs::path path(recipe);
    return path.has_extension() || path.has_parent_path() ? path.stem().string() : recipe;
}

RenderJob parseRender(const Json& options, const fs::path& folder) {
    const std::string where = "job \"render\"";
    if (!options.is_object()) {
        throw Problem{where + " must be an object"};
    }
    rejectUnknownKeys(options, {"recipes", "stimuli", "size", "fps", "view", "peak", "samples"}, where);
    RenderJob job;
    const std::vector<std::string> builtins = builtinRecipeNames();
    if (options.contains("recipes")) {
        const Json& recipes = options["recipes"];
        if (!recipes.is_array()) {
            throw Problem{where + ": \"recipes\" must be an array of built-in names or recipe files"};
        }
        for (const Json& recipe : recipes) {
            const std::string value = text(recipe, "recipes", where);
            const bool builtin = std::find(builtins.begin(), builtins.end(), value) != builtins.end();
            job.recipes.push_back(
                RenderRecipe{recipeFolderName(value), builtin ? value : pathIn(folder, value).string()});
        }
    }
    if (options.contains("stimuli")) {
        const fs::path stimuli = pathIn(folder, text(options["stimuli"], "stimuli", where));
        std::error_code error;
        if (!fs::is_directory(stimuli, error)) {
            throw Problem{where + ": \"stimuli\" " + stimuli.string() + " is not a folder"};
        }
        std::vector<fs::path> files;
        for (const auto& entry : fs::directory_iterator(stimuli)) {
            const std::string name = entry.path().filename().string();
            if (entry.is_regular_file() && entry.path().extension() == ".json" && name.rfind("stimulus_", 0) == 0) {
                files.push_back(entry.path());
            }
        }
        std::sort(files.begin(), files.end());
        for (const fs::path& file : files) {
            job.recipes.push_back(RenderRecipe{file.stem().string(), file.string()});
        }
    }
    if (job.recipes.empty()) {
        throw Problem{where + ": give \"recipes\" or \"stimuli\" (a folder of recipe files)"};
    }
    std::set<std::string> names;
    for (const RenderRecipe& recipe : job.recipes) {
        if (!validId(recipe.name) || !names.insert(recipe.name).second) {
            throw Problem{where + ": recipe \"" + recipe.recipe + "\" gives the output folder \"" + recipe.name +
                          "\", which is not a plain name or is used twice"};
        }
    }
    if (options.contains("size")) {
        job.size = text(options["size"], "size", where);
    }
    if (options.contains("fps")) {
        if (!options["fps"].is_number() || !(options["fps"].get<double>() > 0.0)) {
            throw Problem{where + ": \"fps\" must be a number > 0"};
        }
        job.fps = options["fps"].get<double>();
    }
    if (options.contains("view")) {
        job.view = text(options["view"], "view", where);
    }
    if (options.contains("samples")) {
        const Json& samples = options["samples"];
        if (!samples.is_number_unsigned() || (samples.get<std::uint32_t>() != 1 && samples.get<std::uint32_t>() != 2 &&
                                              samples.get<std::uint32_t>() != 4 && samples.get<std::uint32_t>() != 8)) {
            throw Problem{where + ": \"samples\" must be 1, 2, 4 or 8"};
        }
        job.samples = samples.get<std::uint32_t>();
    }
    if (options.contains("peak")) {
        if (!options["peak"].is_boolean()) {
            throw Problem{where + ": \"peak\" must be true or false"};
        }
        job.peak = options["peak"].get<bool>();
    }
    return job;
}

BatchJob parseJob(const Json& job, const fs::path& folder) {
    BatchJob result;
    if (job.is_string()) {
        const std::string name = job.get<std::string>();
        if (name != "transfer") {
            throw Problem{"job \"" + name + "\": only \"transfer\" is written as a plain string; write " +
                          "{\"render\": {...}} or {\"export\": {...}}"};
        }
        return result;
    }
    if (!job.is_object() || job.size() != 1) {
        throw Problem{"a job is \"transfer\", {\"render\": {...}} or {\"export\": {...}}"};
    }
    // (Not a structured binding of *job.items().begin(): that refers into a temporary iteration proxy.)
    const std::string name = job.begin().key();
    const Json& options = job.begin().value();
    if (name == "transfer") {
        if (!options.is_object() || !options.empty()) {
            throw Problem{"job \"transfer\" takes no options"};
        }
    } else if (name == "render") {
        result.kind = BatchJob::Kind::Render;
        result.render = parseRender(options, folder);
    } else if (name == "export") {
        result.kind = BatchJob::Kind::Export;
        if (!options.is_object()) {
            throw Problem{"job \"export\" must be an object"};
        }
        rejectUnknownKeys(options, {"recipe"}, "job \"export\"");
        const std::string recipe = optionalText(options, "recipe", "job \"export\"");
        const std::vector<std::string> builtins = builtinRecipeNames();
        const bool builtin = std::find(builtins.begin(), builtins.end(), recipe) != builtins.end();
        result.exportJob.recipe = recipe.empty() || builtin ? recipe : pathIn(folder, recipe).string();
    } else {
        throw Problem{"unknown job \"" + name + "\" (expected transfer, render, export)"};
    }
    return result;
}

BatchManifest parse(const std::string& content, const fs::path& folder) {
    Json root;
    try {
        root = Json::parse(content);
    } catch (const Json::exception& e) { // parse_error, and out_of_range for a number beyond double
        throw Problem{std::string("malformed JSON: ") + e.what()};
    }
    if (!root.is_object()) {
        throw Problem{"a manifest must be a JSON object with \"source\", \"targets\" and \"jobs\""};
    }
    rejectUnknownKeys(root, {"source", "targets", "jobs"}, "manifest");
    BatchManifest manifest;
    manifest.source = parseSource(member(root, "source", "manifest"), folder);
    manifest.targets = parseTargets(member(root, "targets", "manifest"), folder);
    const Json& jobs = member(root, "jobs", "manifest");
    if (!jobs.is_array() || jobs.empty()) {
        throw Problem{"\"jobs\" must be a non-empty array"};
    }
    std::set<std::string> names;
    for (const Json& job : jobs) {
        manifest.jobs.push_back(parseJob(job, folder));
        if (!names.insert(manifest.jobs.back().name()).second) {
            throw Problem{"job \"" + manifest.jobs.back().name() + "\" is listed twice"};
        }
    }
    if (manifest.jobs.front().kind != BatchJob::Kind::Transfer) {
        throw Problem{"the first job must be \"transfer\" (render and export read the rig it writes)"};
    }
    return manifest;
}

} // namespace

std::string BatchJob::name() const {
    switch (kind) {
    case Kind::Transfer:
        return "transfer";
    case Kind::Render:
        return "render";
    case Kind::Export:
        return "export";
    }
    return "?";
}

std::string BatchJob::optionsKey() const {
    Json key = {{"job", name()}};
    if (kind == Kind::Render) {
        Json recipes = Json::array();
        for (const RenderRecipe& recipe : render.recipes) {
            recipes.push_back({recipe.name, recipe.recipe});
        }
        key["recipes"] = recipes;
        key["size"] = render.size;
        key["fps"] = render.fps;
        key["view"] = render.view;
        key["peak"] = render.peak;
        key["samples"] = render.samples;
    } else if (kind == Kind::Export) {
        key["recipe"] = exportJob.recipe;
    }
    return key.dump();
}

BatchManifest parseManifest(const std::string& text, const fs::path& origin, const fs::path& folder) {
    try {
        BatchManifest manifest = parse(text, fs::absolute(folder));
        manifest.file = fs::absolute(origin).lexically_normal();
        return manifest;
    } catch (const Problem& problem) {
        throw InvalidInput(origin.string() + ": " + problem.message);
    }
}

BatchManifest readManifest(const fs::path& file) {
    const std::optional<std::string> content = detail::readWholeFile(file);
    if (!content) {
        throw IoError(file, "cannot open the manifest");
    }
    try {
        BatchManifest manifest = parse(*content, fs::absolute(file).parent_path());
        manifest.file = fs::absolute(file).lexically_normal();
        return manifest;
    } catch (const Problem& problem) {
        throw IoError(file, problem.message);
    }
}

Shard parseShard(const std::string& text) {
    const auto slash = text.find('/');
    Shard shard;
    auto number = [&](std::string_view part, std::uint32_t& value) {
        const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), value);
        return ec == std::errc() && end == part.data() + part.size() && !part.empty();
    };
    if (slash == std::string::npos || !number(std::string_view(text).substr(0, slash), shard.index) ||
        !number(std::string_view(text).substr(slash + 1), shard.count) || shard.count == 0 || shard.count > 100000 ||
        shard.index >= shard.count) {
        throw InvalidInput("--shard " + text + ": expected I/N with 0 <= I < N <= 100000 (e.g. 0/4)");
    }
    return shard;
}

std::vector<std::size_t> shardTargets(const BatchManifest& manifest, Shard shard) {
    std::vector<std::size_t> indices;
    for (std::size_t i = shard.index; i < manifest.targets.size(); i += shard.count) {
        indices.push_back(i);
    }
    return indices;
}

} // namespace facsmap
