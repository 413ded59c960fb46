#include "facsmap/export/gltf_export.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/rig/frame_reference.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/geometry/point_normals.hpp"

// Debian's libtinygltf-dev ships tinygltf compiled as a shared library (libtinygltf.so, built with its stb_image and
// nlohmann json), so this file only includes the declarations: defining TINYGLTF_IMPLEMENTATION here as well would
// put a second copy of every symbol next to the library's. No image is ever read or written (no textures).
#include <tiny_gltf.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <string>

namespace facsmap {
namespace {

struct Unit {
    std::string_view name;
    double metres;
};
constexpr std::array<Unit, 7> kUnits{
    {{"mm", 1e-3}, {"cm", 1e-2}, {"dm", 1e-1}, {"m", 1.0}, {"km", 1e3}, {"in", 0.0254}, {"ft", 0.3048}}};

// The BIN chunk of a .glb: every buffer view starts on a 4-byte boundary (the spec's alignment for floats and u32).
class BinaryBuffer {
  public:
    explicit BinaryBuffer(tinygltf::Model& model) : model_(model) {}

    int addView(const void* data, std::size_t bytes, int target) {
        tinygltf::BufferView view;
        view.buffer = 0;
        view.byteOffset = bytes_.size();
        view.byteLength = bytes;
        view.target = target;
        const auto* p = static_cast<const unsigned char*>(data);
        bytes_.insert(bytes_.end(), p, p + bytes);
        bytes_.resize((bytes_.size() + 3) & ~std::size_t{3}, 0);
        model_.bufferViews.push_back(view);
        return static_cast<int>(model_.bufferViews.size() - 1);
    }
    std::size_t size() const { return bytes_.size(); }
    std::vector<unsigned char> take() { return std::move(bytes_); }

  private:
    tinygltf::Model& model_;
    std::vector<unsigned char> bytes_;
};

std::size_t padded(std::size_t bytes) { return (bytes + 3) & ~std::size_t{3}; }

int addAccessor(tinygltf::Model& model, tinygltf::Accessor accessor) {
    model.accessors.push_back(std::move(accessor));
    return static_cast<int>(model.accessors.size() - 1);
}

// Per-component min and max of a float VEC3 array (the validator compares them with the data exactly, so they are
// taken from the floats as written).
void setBoundsVec3(tinygltf::Accessor& accessor, const std::vector<float>& values) {
    std::array<float, 3> lo{std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                            std::numeric_limits<float>::max()};
    std::array<float, 3> hi{-lo[0], -lo[1], -lo[2]};
    for (std::size_t i = 0; i < values.size(); i += 3) {
        for (int c = 0; c < 3; ++c) {
            lo[c] = std::min(lo[c], values[i + c]);
            hi[c] = std::max(hi[c], values[i + c]);
        }
    }
    accessor.minValues = {lo[0], lo[1], lo[2]};
    accessor.maxValues = {hi[0], hi[1], hi[2]};
}

int denseVec3(tinygltf::Model& model, BinaryBuffer& bin, const std::vector<float>& values, bool bounds,
              const std::string& name) {
    tinygltf::Accessor accessor;
    accessor.bufferView = bin.addView(values.data(), values.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor.type = TINYGLTF_TYPE_VEC3;
    accessor.count = values.size() / 3;
    accessor.name = name;
    if (bounds) {
        setBoundsVec3(accessor, values);
    }
    return addAccessor(model, std::move(accessor));
}

// One morph-target delta (3 floats per vertex, already thresholded: vertices that do not move are exactly zero):
// sparse when the listed vertices take fewer bytes than the dense array, dense otherwise.
int deltaAccessor(tinygltf::Model& model, BinaryBuffer& bin, const std::vector<float>& delta,
                  const std::vector<std::uint32_t>& moved, bool bounds, const std::string& name,
                  GltfDeltaStats& stats) {
    const std::size_t count = delta.size() / 3;
    stats.moved = moved.size();
    stats.denseBytes = 12 * count;
    const std::size_t indexBytes = count <= 256 ? 1 : (count <= 65536 ? 2 : 4);
    const std::size_t sparseBytes = padded(indexBytes * moved.size()) + 12 * moved.size();
    if (sparseBytes >= stats.denseBytes) {
        stats.sparse = false;
        stats.bytes = stats.denseBytes;
        return denseVec3(model, bin, delta, bounds, name);
    }
    stats.sparse = true;
    stats.bytes = sparseBytes;
    tinygltf::Accessor accessor;
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor.type = TINYGLTF_TYPE_VEC3;
    accessor.count = count;
    accessor.name = name;
    if (bounds) {
        setBoundsVec3(accessor, delta); // over the whole (effective) array, zeros included
    }
    if (!moved.empty()) {
        // No base buffer view: the base is all zeros (glTF 2.0, accessor.bufferView), the moved vertices override it.
        std::vector<float> values;
        values.reserve(3 * moved.size());
        for (const std::uint32_t v : moved) {
            values.insert(values.end(), delta.begin() + 3 * std::ptrdiff_t{v},
                          delta.begin() + 3 * std::ptrdiff_t{v} + 3);
        }
        int indexView = -1;
        int indexType = 0;
        if (indexBytes == 1) {
            const std::vector<std::uint8_t> idx(moved.begin(), moved.end());
            indexView = bin.addView(idx.data(), idx.size(), 0);
            indexType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
        } else if (indexBytes == 2) {
            const std::vector<std::uint16_t> idx(moved.begin(), moved.end());
            indexView = bin.addView(idx.data(), idx.size() * 2, 0);
            indexType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
        } else {
            indexView = bin.addView(moved.data(), moved.size() * 4, 0);
            indexType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
        }
        accessor.sparse.isSparse = true;
        accessor.sparse.count = static_cast<int>(moved.size());
        accessor.sparse.indices.bufferView = indexView;
        accessor.sparse.indices.byteOffset = 0;
        accessor.sparse.indices.componentType = indexType;
        accessor.sparse.values.bufferView = bin.addView(values.data(), values.size() * sizeof(float), 0);
        accessor.sparse.values.byteOffset = 0;
    }
    return addAccessor(model, std::move(accessor));
}

// Zeroes every vertex whose delta is at or below `epsilon` and lists the others (ascending, as sparse indices must be).
std::vector<std::uint32_t> thresholdDelta(std::vector<float>& delta, double epsilon, GltfDeltaStats& stats) {
    std::vector<std::uint32_t> moved;
    for (std::size_t v = 0; 3 * v < delta.size(); ++v) {
        float* d = delta.data() + 3 * v;
        const double length = std::sqrt(double{d[0]} * d[0] + double{d[1]} * d[1] + double{d[2]} * d[2]);
        if (length > epsilon) {
            moved.push_back(static_cast<std::uint32_t>(v));
        } else {
            stats.maxDroppedDelta = std::max(stats.maxDroppedDelta, length);
            d[0] = d[1] = d[2] = 0.0f;
        }
    }
    return moved;
}

void checkFinite(const std::vector<float>& values, const std::string& what) {
    for (std::size_t i = 0; i < values.size(); ++i) {
        if (!std::isfinite(values[i])) {
            throw InvalidInput("glTF export: " + what + " is not finite at target vertex " + std::to_string(i / 3) +
                               " (a NaN or infinite displacement in the rig?)");
        }
    }
}

// Rest normals: the target's own if it has them, else area-weighted normals of its triangles, else (point cloud)
// the playback's rest normals. A vertex without one (no area, zero normal) gets +Z, counted.
std::vector<float> restNormals(const Rig& rig, const std::vector<Triangle>& triangles,
                               const std::vector<float>& playbackRest, std::size_t& fallbacks) {
    const std::size_t n = rig.target.vertexCount();
    Positions normals;
    if (rig.target.normals.rows() == static_cast<Eigen::Index>(n)) {
        normals = rig.target.normals;
    } else if (!triangles.empty()) {
        normals = vertexNormals(rig.target.positions, triangles);
    } else {
        normals.resize(static_cast<Eigen::Index>(n), 3);
        for (std::size_t i = 0; i < 3 * n; ++i) {
            normals(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = playbackRest[i];
        }
    }
    std::vector<float> out(3 * n);
    for (std::size_t i = 0; i < n; ++i) {
        Eigen::Vector3d v = normals.row(static_cast<Eigen::Index>(i)).transpose();
        const double length = v.norm();
        if (!(length > 1e-12) || !std::isfinite(length)) {
            v = Eigen::Vector3d::UnitZ();
            ++fallbacks;
        } else {
            v /= length;
        }
        for (int c = 0; c < 3; ++c) {
            out[3 * i + c] = static_cast<float>(v[c]);
        }
    }
    return out;
}

tinygltf::Value stringArray(const std::vector<std::string>& names) {
    tinygltf::Value::Array array;
    for (const std::string& name : names) {
        array.emplace_back(name);
    }
    return tinygltf::Value(std::move(array));
}

void addAnimation(tinygltf::Model& model, BinaryBuffer& bin, const PlaybackRig& playback, const Recipe& recipe,
                  double fps, GltfMorphs morphs, GltfExportStats& stats) {
    const PlaybackCurves curves = sortCurvesByAu(packRecipe(recipe, playback.auNames), playback.auCount());
    const auto frames = static_cast<std::size_t>(std::floor(recipe.duration() * fps)) + 1;
    std::vector<float> times(frames);
    std::vector<float> weights;
    weights.reserve(frames * stats.targetNames.size());
    for (std::size_t k = 0; k < frames; ++k) {
        times[k] = static_cast<float>(static_cast<double>(k) / fps);
        const std::vector<float> aus = auWeightsFromCurves(curves, times[k]);
        const std::vector<float> w = morphs == GltfMorphs::Shapes ? shapeWeightsFromAus(playback, aus) : aus;
        weights.insert(weights.end(), w.begin(), w.end());
    }
    tinygltf::Accessor input;
    input.bufferView = bin.addView(times.data(), times.size() * sizeof(float), 0);
    input.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    input.type = TINYGLTF_TYPE_SCALAR;
    input.count = frames;
    input.minValues = {times.front()};
    input.maxValues = {times.back()};
    input.name = "time";
    tinygltf::Accessor output;
    output.bufferView = bin.addView(weights.data(), weights.size() * sizeof(float), 0);
    output.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    output.type = TINYGLTF_TYPE_SCALAR;
    output.count = weights.size();
    output.name = "weights";

    tinygltf::AnimationSampler sampler;
    sampler.input = addAccessor(model, std::move(input));
    sampler.output = addAccessor(model, std::move(output));
    sampler.interpolation = "LINEAR";
    tinygltf::AnimationChannel channel;
    channel.sampler = 0;
    channel.target_node = 0;
    channel.target_path = "weights";
    tinygltf::Animation animation;
    animation.name = recipe.name;
    animation.samplers.push_back(sampler);
    animation.channels.push_back(channel);
    model.animations.push_back(std::move(animation));
    stats.animationFrames = frames;
}

void checkExportInputs(const Rig& rig, const GltfExportOptions& options) {
    if (rig.target.vertexCount() == 0) {
        throw InvalidInput("glTF export: the rig's target has no vertices");
    }
    rig.target.validate("glTF export: the rig's target");
    if (!rig.templateNeutral.allFinite()) {
        throw InvalidInput("glTF export: the rig's template has a non-finite coordinate");
    }
    if (!(options.fps > 0.0 && options.fps <= 1000.0)) {
        throw InvalidInput("glTF export: fps " + std::to_string(options.fps) + ": expected a rate in (0, 1000]");
    }
    if (!(options.positionEpsilon >= 0.0) || !(options.normalEpsilon >= 0.0)) {
        throw InvalidInput("glTF export: the motion epsilons must be >= 0");
    }
}

// The asset header, with facsmap's extras: the file is in metres, converted from `sourceUnits`.
void describeAsset(tinygltf::Model& model, const std::string& sourceUnits, double scale) {
    model.asset.version = "2.0";
    model.asset.generator = "facsmap glTF export";
    tinygltf::Value::Object facsmap;
    facsmap["units"] = tinygltf::Value(std::string("m"));
    facsmap["sourceUnits"] = tinygltf::Value(sourceUnits);
    facsmap["metresPerSourceUnit"] = tinygltf::Value(scale);
    facsmap["morphTargets"] = tinygltf::Value(std::string("one per Action Unit, delta at weight 1"));
    tinygltf::Value::Object extras;
    extras["facsmap"] = tinygltf::Value(std::move(facsmap));
    model.asset.extras = tinygltf::Value(std::move(extras));
}

// The target's rest positions in metres, as floats.
std::vector<float> restPositions(const Rig& rig, double scale) {
    const std::size_t n = rig.target.vertexCount();
    std::vector<float> positions(3 * n);
    for (std::size_t i = 0; i < 3 * n; ++i) {
        positions[i] = static_cast<float>(
            scale * rig.target.positions(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)));
    }
    return positions;
}

// TEXCOORD_0 of the target's texture coordinates (glTF's v runs downwards).
int texcoordAccessor(tinygltf::Model& model, BinaryBuffer& bin, const Mesh& target) {
    const std::size_t n = target.vertexCount();
    std::vector<float> uv(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
        uv[2 * i] = static_cast<float>(target.texcoords(static_cast<Eigen::Index>(i), 0));
        uv[2 * i + 1] = static_cast<float>(1.0 - target.texcoords(static_cast<Eigen::Index>(i), 1));
    }
    tinygltf::Accessor accessor;
    accessor.bufferView = bin.addView(uv.data(), uv.size() * sizeof(float), TINYGLTF_TARGET_ARRAY_BUFFER);
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    accessor.type = TINYGLTF_TYPE_VEC2;
    accessor.count = n;
    accessor.name = "texcoord";
    return addAccessor(model, std::move(accessor));
}

// The primitive's triangles and its one material; a point cloud is drawn as points, without either.
void addSurface(tinygltf::Model& model, BinaryBuffer& bin, const std::vector<Triangle>& triangles, std::size_t vertices,
                tinygltf::Primitive& primitive) {
    if (triangles.empty()) {
        primitive.mode = TINYGLTF_MODE_POINTS;
        primitive.indices = -1;
        primitive.material = -1;
        return;
    }
    primitive.mode = TINYGLTF_MODE_TRIANGLES;
    tinygltf::Accessor accessor;
    accessor.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    accessor.type = TINYGLTF_TYPE_SCALAR;
    accessor.count = 3 * triangles.size();
    accessor.name = "indices";
    // 65535 is the primitive-restart value of u16 indices and may not appear as an index.
    if (vertices <= 65535) {
        std::vector<std::uint16_t> idx;
        idx.reserve(3 * triangles.size());
        for (const Triangle& t : triangles) {
            idx.insert(idx.end(), {static_cast<std::uint16_t>(t[0]), static_cast<std::uint16_t>(t[1]),
                                   static_cast<std::uint16_t>(t[2])});
        }
        accessor.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
        accessor.bufferView = bin.addView(idx.data(), idx.size() * 2, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    } else {
        accessor.bufferView =
            bin.addView(triangles.data(), triangles.size() * sizeof(Triangle), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
    }
    primitive.indices = addAccessor(model, std::move(accessor));
    tinygltf::Material material;
    material.name = "facsmap-skin";
    material.pbrMetallicRoughness.baseColorFactor = {0.8, 0.74, 0.7, 1.0};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 0.6;
    material.doubleSided = true; // scans and masks are open surfaces, seen from behind through the holes
    model.materials.push_back(material);
    primitive.material = 0;
}

// The GLB header counts bytes in 32 bits; 64 MiB are kept for the JSON chunk.
bool exceedsGlbLimit(std::size_t binaryBytes) {
    return binaryBytes > std::size_t{0xFFFFFFFFu} - (std::size_t{64} << 20);
}

// The shape weights of morph target k: its AU at 1 through the AU table, or its shape at 1.
std::vector<float> targetShapeWeights(const PlaybackRig& playback, GltfMorphs morphs, std::size_t k) {
    if (morphs == GltfMorphs::Shapes) {
        std::vector<float> shapes(playback.shapeCount, 0.0f);
        shapes[k] = 1.0f;
        return shapes;
    }
    std::vector<float> auWeights(playback.auCount(), 0.0f);
    auWeights[k] = 1.0f;
    return shapeWeightsFromAus(playback, auWeights);
}

// One morph target per AU (or shape): the playback frame with it at 1, minus the rest frame (positions in metres).
void addMorphTargets(tinygltf::Model& model, BinaryBuffer& bin, const Rig& rig, const PlaybackRig& playback,
                     const DenseFrame& rest, double scale, const GltfExportOptions& options,
                     tinygltf::Primitive& primitive, GltfExportStats& stats) {
    const std::size_t n = rig.target.vertexCount();
    const double positionEpsilon = options.positionEpsilon * boundsOf(rig.target.positions).diagonal() * scale;
    for (std::size_t a = 0; a < stats.targetNames.size(); ++a) {
        const std::string& name = stats.targetNames[a];
        const DenseFrame frame =
            referenceFrame(playback, targetShapeWeights(playback, options.morphs, a), options.threads);
        std::vector<float> dp(3 * n);
        std::vector<float> dn(3 * n);
        for (std::size_t i = 0; i < 3 * n; ++i) {
            dp[i] = static_cast<float>(scale * (double{frame.positions[i]} - double{rest.positions[i]}));
            dn[i] = frame.normals[i] - rest.normals[i];
        }
        checkFinite(dp, name + "'s position delta");
        checkFinite(dn, name + "'s normal delta");
        GltfDeltaStats ps;
        GltfDeltaStats ns;
        const std::vector<std::uint32_t> movedP = thresholdDelta(dp, positionEpsilon, ps);
        const std::vector<std::uint32_t> movedN = thresholdDelta(dn, options.normalEpsilon, ns);
        std::map<std::string, int> target;
        target["POSITION"] = deltaAccessor(model, bin, dp, movedP, true, name + " position", ps);
        target["NORMAL"] = deltaAccessor(model, bin, dn, movedN, false, name + " normal", ns);
        primitive.targets.push_back(std::move(target));
        stats.positionDeltas.push_back(ps);
        stats.normalDeltas.push_back(ns);
        if (exceedsGlbLimit(bin.size())) {
            throw InvalidInput("glTF export: the rig's morph targets exceed glTF's 4 GiB binary limit");
        }
    }
}

// The one mesh (its morph target names and zero weights), its node and the default scene.
void addScene(tinygltf::Model& model, tinygltf::Primitive primitive, const std::vector<std::string>& targetNames,
              const std::string& name) {
    tinygltf::Mesh mesh;
    mesh.name = name;
    mesh.primitives.push_back(std::move(primitive));
    if (!targetNames.empty()) {
        mesh.weights.assign(targetNames.size(), 0.0);
        tinygltf::Value::Object extras;
        extras["targetNames"] = stringArray(targetNames);
        mesh.extras = tinygltf::Value(std::move(extras));
    }
    model.meshes.push_back(std::move(mesh));
    tinygltf::Node node;
    node.name = name;
    node.mesh = 0;
    model.nodes.push_back(std::move(node));
    tinygltf::Scene scene;
    scene.name = name;
    scene.nodes = {0};
    model.scenes.push_back(std::move(scene));
    model.defaultScene = 0;
}

// tinygltf serialises into a stream that writeFileAtomically owns: the .glb appears whole or not at all.
void writeGlb(const std::filesystem::path& file, tinygltf::Model& model) {
    writeFileAtomically(file, [&](std::ostream& os) {
        tinygltf::TinyGLTF writer;
        if (!writer.WriteGltfSceneToStream(&model, os, false, true)) {
            throw IoError(file, "tinygltf could not serialise the glTF model");
        }
    });
}

} // namespace

double metresPerUnit(std::string_view units) {
    for (const Unit& unit : kUnits) {
        if (unit.name == units) {
            return unit.metres;
        }
    }
    std::string known;
    for (const Unit& unit : kUnits) {
        known += (known.empty() ? "" : ", ") + std::string(unit.name);
    }
    throw InvalidInput(
        "glTF export: " +
        (units.empty() ? std::string("the rig has no units") : "unknown units '" + std::string(units) + "'") +
        "; glTF is in metres, so the units must be one of " + known + " (facsmap export --units)");
}

GltfExportStats exportGltf(const std::filesystem::path& file, const Rig& rig, const Recipe* recipe,
                           const GltfExportOptions& options) {
    checkExportInputs(rig, options);
    const std::size_t n = rig.target.vertexCount();
    GltfExportStats stats;
    stats.vertices = n;
    const std::string sourceUnits = options.units.empty() ? rig.units : options.units;
    stats.metresPerUnit = metresPerUnit(sourceUnits);
    const double scale = stats.metresPerUnit;
    const PlaybackRig playback = buildPlaybackRig(rig, options.threads);
    stats.targetNames = options.morphs == GltfMorphs::Shapes ? playback.shapeNames : playback.auNames;
    if (recipe != nullptr) {
        validateRecipe(*recipe);
        checkAgainst(*recipe, playback.auNames);
    }

    tinygltf::Model model;
    describeAsset(model, sourceUnits, scale);
    BinaryBuffer bin(model);

    // Rest geometry in metres.
    const std::vector<Triangle> triangles =
        rig.target.isPointCloud() ? std::vector<Triangle>{} : rig.target.triangles();
    stats.triangles = triangles.size();
    const std::vector<float> noShapes(playback.shapeCount, 0.0f);
    const DenseFrame rest = referenceFrame(playback, noShapes, options.threads);
    checkFinite(rest.positions, "the rest frame");
    const std::vector<float> positions = restPositions(rig, scale);
    const std::vector<float> normals = restNormals(rig, triangles, rest.normals, stats.restNormalFallbacks);
    tinygltf::Primitive primitive;
    primitive.attributes["POSITION"] = denseVec3(model, bin, positions, true, "position");
    primitive.attributes["NORMAL"] = denseVec3(model, bin, normals, false, "normal");
    if (rig.target.texcoords.rows() == static_cast<Eigen::Index>(n)) {
        primitive.attributes["TEXCOORD_0"] = texcoordAccessor(model, bin, rig.target);
    }
    addSurface(model, bin, triangles, n, primitive);
    addMorphTargets(model, bin, rig, playback, rest, scale, options, primitive, stats);
    addScene(model, std::move(primitive), stats.targetNames, options.name);
    if (recipe != nullptr) {
        if (playback.auCount() == 0) {
            throw InvalidInput("glTF export: the rig has no AUs to animate");
        }
        addAnimation(model, bin, playback, *recipe, options.fps, options.morphs, stats);
    }

    stats.binaryBytes = bin.size();
    if (exceedsGlbLimit(stats.binaryBytes)) {
        throw InvalidInput("glTF export: the file would exceed glTF's 4 GiB binary limit");
    }
    tinygltf::Buffer buffer;
    buffer.data = bin.take();
    model.buffers.push_back(std::move(buffer));
    writeGlb(file, model);
    std::error_code ec;
    stats.fileBytes = static_cast<std::size_t>(std::filesystem::file_size(file, ec));
    return stats;
}

} // namespace facsmap
