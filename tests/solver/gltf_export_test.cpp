// glTF export: the .glb is read back with tinygltf and every number checked against the CPU playback reference;
// with FACSMAP_GLTF_VALIDATE set (CMake passes node, the validator script and the validator's folder) every file
// written here also has to pass the Khronos glTF Validator with zero errors.

#include "test_data.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/rig/facs_table.hpp"
#include "facsmap/rig/frame_reference.hpp"
#include "facsmap/export/gltf_export.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/binding/surface_binding.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"

#include <tiny_gltf.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>

namespace facsmap {
namespace {

// The synthetic face as a rig in millimetres: a coarse template (quads) bound by a denser triangulated sampling of the
// same surface, the procedural shapes as displacements and the ICT FACS table.
Rig syntheticRig(bool pointCloud) {
    SyntheticFaceOptions templateOptions;
    templateOptions.resolution = 24;
    const SyntheticFace face = makeSyntheticFace(templateOptions);
    SyntheticFaceOptions targetOptions;
    targetOptions.resolution = 36;
    targetOptions.triangles = true;
    targetOptions.unitsPerCm = 10.0;
    targetOptions.units = "mm";
    const SyntheticFace target = makeSyntheticFace(targetOptions);

    Rig rig;
    rig.units = "mm";
    Mesh templateMm = face.neutral;
    templateMm.positions *= 10.0;
    rig.templateNeutral = templateMm.positions;
    rig.target = target.neutral;
    if (pointCloud) {
        rig.target.faces = Faces();
        rig.target.normals.resize(0, 3);
        rig.target.texcoords.resize(0, 2);
    }
    rig.binding = bindToSurface(templateMm, rig.target.positions);
    rig.shapeNames = face.shapeNames;
    for (const Positions& shape : face.shapes) {
        rig.shapeDisplacements.push_back(10.0 * (shape - face.neutral.positions));
    }
    rig.actionUnits = ictFacsTable(rig.shapeNames);
    return rig;
}

tinygltf::Model load(const std::filesystem::path& file) {
    tinygltf::TinyGLTF loader;
    tinygltf::Model model;
    std::string err;
    std::string warn;
    const bool ok = loader.LoadBinaryFromFile(&model, &err, &warn, file.string());
    EXPECT_TRUE(ok) << err;
    EXPECT_TRUE(err.empty()) << err;
    return model;
}

std::size_t componentBytes(int type) {
    switch (type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return 1;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
        return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
        return 4;
    default:
        ADD_FAILURE() << "unexpected component type " << type;
        return 4;
    }
}

std::uint32_t readIndex(const unsigned char* p, int type) {
    switch (type) {
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
        return p[0];
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
    }
    default: {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
    }
    }
}

const unsigned char* viewData(const tinygltf::Model& model, int view, std::size_t byteOffset, std::size_t bytes) {
    const tinygltf::BufferView& bv = model.bufferViews.at(static_cast<std::size_t>(view));
    EXPECT_LE(byteOffset + bytes, bv.byteLength);
    const tinygltf::Buffer& buffer = model.buffers.at(static_cast<std::size_t>(bv.buffer));
    EXPECT_LE(bv.byteOffset + bv.byteLength, buffer.data.size());
    return buffer.data.data() + bv.byteOffset + byteOffset;
}

// A float accessor decoded the way a glTF reader does: base view (or zeros), then the sparse substitutions.
std::vector<float> decodeFloats(const tinygltf::Model& model, int index,
                                std::vector<std::uint32_t>* sparseIndices = nullptr) {
    const tinygltf::Accessor& a = model.accessors.at(static_cast<std::size_t>(index));
    EXPECT_EQ(a.componentType, TINYGLTF_COMPONENT_TYPE_FLOAT);
    const std::size_t width =
        static_cast<std::size_t>(tinygltf::GetNumComponentsInType(static_cast<std::uint32_t>(a.type)));
    std::vector<float> out(a.count * width, 0.0f);
    if (a.bufferView >= 0) {
        const tinygltf::BufferView& bv = model.bufferViews.at(static_cast<std::size_t>(a.bufferView));
        EXPECT_EQ(bv.byteStride, 0u);
        std::memcpy(out.data(), viewData(model, a.bufferView, a.byteOffset, out.size() * 4), out.size() * 4);
    }
    if (a.sparse.isSparse) {
        const auto count = static_cast<std::size_t>(a.sparse.count);
        const int type = a.sparse.indices.componentType;
        const unsigned char* idx =
            viewData(model, a.sparse.indices.bufferView, static_cast<std::size_t>(a.sparse.indices.byteOffset),
                     count * componentBytes(type));
        const unsigned char* val = viewData(model, a.sparse.values.bufferView,
                                            static_cast<std::size_t>(a.sparse.values.byteOffset), count * width * 4);
        for (std::size_t s = 0; s < count; ++s) {
            const std::uint32_t v = readIndex(idx + s * componentBytes(type), type);
            EXPECT_LT(v, a.count);
            if (sparseIndices != nullptr) {
                if (!sparseIndices->empty()) {
                    EXPECT_GT(v, sparseIndices->back()) << "sparse indices must increase";
                }
                sparseIndices->push_back(v);
            }
            std::memcpy(out.data() + v * width, val + s * width * 4, width * 4);
        }
    }
    return out;
}

void expectBounds(const tinygltf::Model& model, int index, const std::vector<float>& values) {
    const tinygltf::Accessor& a = model.accessors.at(static_cast<std::size_t>(index));
    ASSERT_EQ(a.minValues.size(), 3u);
    ASSERT_EQ(a.maxValues.size(), 3u);
    for (int c = 0; c < 3; ++c) {
        float lo = values[static_cast<std::size_t>(c)];
        float hi = lo;
        for (std::size_t i = static_cast<std::size_t>(c); i < values.size(); i += 3) {
            lo = std::min(lo, values[i]);
            hi = std::max(hi, values[i]);
        }
        EXPECT_EQ(a.minValues[static_cast<std::size_t>(c)], double{lo});
        EXPECT_EQ(a.maxValues[static_cast<std::size_t>(c)], double{hi});
    }
}

// Runs the Khronos glTF Validator on `file` when the build configured it (zero errors required).
void expectValidatorPasses(const std::filesystem::path& file) {
#ifdef FACSMAP_GLTF_VALIDATE
    const auto quoted = [](const std::string& s) { return "'" + s + "'"; };
    const std::string command = quoted(FACSMAP_NODE_EXE) + " " + quoted(FACSMAP_GLTF_VALIDATOR_SCRIPT) + " " +
                                quoted(FACSMAP_GLTF_VALIDATOR_DIR) + " " + quoted(file.string());
    EXPECT_EQ(std::system(command.c_str()), 0) << "the Khronos glTF Validator refused it (or is missing): " << command;
#else
    (void)file;
#endif
}

// Vertex i of a morph target's POSITION delta against the reference (frame - rest, mm -> m): the reference delta's
// length and the largest difference of a component.
std::pair<double, double> compareDelta(const DenseFrame& frame, const DenseFrame& rest, const std::vector<float>& delta,
                                       std::size_t i) {
    double length = 0.0;
    double diff = 0.0;
    for (std::size_t c = 0; c < 3; ++c) {
        const double ref = 1e-3 * (double{frame.positions[3 * i + c]} - double{rest.positions[3 * i + c]});
        length += ref * ref;
        diff = std::max(diff, std::abs(double{delta[3 * i + c]} - ref));
    }
    return {std::sqrt(length), diff};
}

TEST(GltfExport, MorphTargetsAndAnimationMatchPlayback) {
    const test::ScratchDir dir("gltf");
    const Rig rig = syntheticRig(false);
    const Recipe recipe = builtinRecipe("happiness");
    GltfExportOptions options;
    options.fps = 30.0;
    const GltfExportStats stats = exportGltf(dir / "face.glb", rig, &recipe, options);
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 1) << "a temporary was left";
    EXPECT_EQ(stats.fileBytes, std::filesystem::file_size(dir / "face.glb"));
    EXPECT_DOUBLE_EQ(stats.metresPerUnit, 1e-3);
    const tinygltf::Model model = load(dir / "face.glb");

    const std::size_t n = rig.target.vertexCount();
    const std::vector<Triangle> triangles = rig.target.triangles();
    ASSERT_EQ(model.meshes.size(), 1u);
    ASSERT_EQ(model.meshes[0].primitives.size(), 1u);
    const tinygltf::Primitive& prim = model.meshes[0].primitives[0];
    EXPECT_EQ(prim.mode, TINYGLTF_MODE_TRIANGLES);
    ASSERT_EQ(model.nodes.size(), 1u);
    EXPECT_EQ(model.nodes[0].mesh, 0);
    ASSERT_EQ(model.scenes.size(), 1u);
    EXPECT_EQ(model.defaultScene, 0);
    EXPECT_EQ(model.asset.version, "2.0");

    // Indices: the target's triangulation.
    const tinygltf::Accessor& indices = model.accessors.at(static_cast<std::size_t>(prim.indices));
    ASSERT_EQ(indices.count, 3 * triangles.size());
    EXPECT_EQ(indices.componentType, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT);
    const unsigned char* idx = viewData(model, indices.bufferView, indices.byteOffset, indices.count * 2);
    for (std::size_t t = 0; t < triangles.size(); ++t) {
        for (std::size_t k = 0; k < 3; ++k) {
            ASSERT_EQ(readIndex(idx + 2 * (3 * t + k), indices.componentType), triangles[t][k]);
        }
    }

    // Rest positions in metres, with exact bounds; unit normals.
    const int positionAccessor = prim.attributes.at("POSITION");
    ASSERT_EQ(model.accessors.at(static_cast<std::size_t>(positionAccessor)).count, n);
    const std::vector<float> positions = decodeFloats(model, positionAccessor);
    for (std::size_t i = 0; i < 3 * n; ++i) {
        ASSERT_NEAR(positions[i],
                    1e-3 * rig.target.positions(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)),
                    1e-8);
    }
    expectBounds(model, positionAccessor, positions);
    const std::vector<float> normals = decodeFloats(model, prim.attributes.at("NORMAL"));
    ASSERT_EQ(normals.size(), 3 * n);
    for (std::size_t i = 0; i < n; ++i) {
        EXPECT_NEAR(std::hypot(normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]), 1.0, 1e-6);
    }
    EXPECT_EQ(prim.attributes.count("TEXCOORD_0"),
              rig.target.texcoords.rows() == static_cast<Eigen::Index>(n) ? 1u : 0u);

    // One morph target per AU, named in extras.targetNames, default weights 0.
    const PlaybackRig playback = buildPlaybackRig(rig);
    ASSERT_EQ(prim.targets.size(), rig.actionUnits.size());
    ASSERT_GT(prim.targets.size(), 10u);
    const tinygltf::Value& names = model.meshes[0].extras.Get("targetNames");
    ASSERT_TRUE(names.IsArray());
    ASSERT_EQ(names.ArrayLen(), rig.actionUnits.size());
    ASSERT_EQ(model.meshes[0].weights.size(), rig.actionUnits.size());
    for (std::size_t a = 0; a < rig.actionUnits.size(); ++a) {
        EXPECT_EQ(names.Get(static_cast<int>(a)).Get<std::string>(), rig.actionUnits[a].name);
        EXPECT_EQ(model.meshes[0].weights[a], 0.0);
    }

    // Each delta equals playback with that AU at 1 minus the rest frame (metres), sparse where few vertices move.
    const std::vector<float> zeros(playback.shapeCount, 0.0f);
    const DenseFrame rest = referenceFrame(playback, zeros);
    const double epsilon = options.positionEpsilon * boundsOf(rig.target.positions).diagonal() * 1e-3;
    std::size_t sparseTargets = 0;
    std::size_t checkedSparseValues = 0;
    for (std::size_t a = 0; a < prim.targets.size(); ++a) {
        SCOPED_TRACE(rig.actionUnits[a].name);
        std::vector<float> w(playback.auCount(), 0.0f);
        w[a] = 1.0f;
        const DenseFrame frame = referenceFrame(playback, shapeWeightsFromAus(playback, w));
        const int accessor = prim.targets[a].at("POSITION");
        ASSERT_EQ(prim.targets[a].count("NORMAL"), 1u);
        std::vector<std::uint32_t> listed;
        const std::vector<float> delta = decodeFloats(model, accessor, &listed);
        ASSERT_EQ(delta.size(), 3 * n);
        expectBounds(model, accessor, delta);
        const bool sparse = model.accessors.at(static_cast<std::size_t>(accessor)).sparse.isSparse;
        EXPECT_EQ(sparse, stats.positionDeltas[a].sparse);
        EXPECT_EQ(sparse, model.accessors.at(static_cast<std::size_t>(accessor)).bufferView < 0);
        sparseTargets += sparse ? 1 : 0;
        std::size_t moved = 0;
        std::size_t next = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const auto [refLength, diff] = compareDelta(frame, rest, delta, i);
            const bool isListed = next < listed.size() && listed[next] == i;
            next += isListed ? 1 : 0;
            if (refLength > epsilon) {
                ++moved;
                ASSERT_LT(diff, 1e-6) << "vertex " << i;
                if (sparse) {
                    ASSERT_TRUE(isListed) << "moving vertex " << i << " missing from the sparse indices";
                    ++checkedSparseValues;
                }
            } else {
                // Not moving: written as exactly zero.
                ASSERT_EQ(delta[3 * i] == 0.0f && delta[3 * i + 1] == 0.0f && delta[3 * i + 2] == 0.0f, true) << i;
            }
        }
        EXPECT_EQ(moved, stats.positionDeltas[a].moved);
        if (sparse) {
            EXPECT_EQ(listed.size(), moved);
            EXPECT_LT(stats.positionDeltas[a].bytes, stats.positionDeltas[a].denseBytes);
        } else {
            EXPECT_GE(moved * 14 + 4, 12 * n) << "dense although sparse would be smaller";
        }
    }
    // The synthetic AUs are local (a blink moves the lids only): most of them must come out sparse.
    EXPECT_GT(sparseTargets, prim.targets.size() / 2);
    EXPECT_GT(checkedSparseValues, 100u);

    // The animation: one LINEAR weights channel sampling the recipe's curves at 30 fps.
    ASSERT_EQ(model.animations.size(), 1u);
    const tinygltf::Animation& animation = model.animations[0];
    EXPECT_EQ(animation.name, "happiness");
    ASSERT_EQ(animation.channels.size(), 1u);
    EXPECT_EQ(animation.channels[0].target_path, "weights");
    EXPECT_EQ(animation.channels[0].target_node, 0);
    const tinygltf::AnimationSampler& sampler =
        animation.samplers.at(static_cast<std::size_t>(animation.channels[0].sampler));
    EXPECT_EQ(sampler.interpolation, "LINEAR");
    const std::vector<float> times = decodeFloats(model, sampler.input);
    const std::vector<float> weights = decodeFloats(model, sampler.output);
    const std::size_t frames = static_cast<std::size_t>(std::floor(recipe.duration() * 30.0)) + 1;
    ASSERT_EQ(times.size(), frames);
    ASSERT_EQ(stats.animationFrames, frames);
    ASSERT_EQ(weights.size(), frames * rig.actionUnits.size());
    const tinygltf::Accessor& input = model.accessors.at(static_cast<std::size_t>(sampler.input));
    ASSERT_EQ(input.minValues.size(), 1u);
    EXPECT_EQ(input.minValues[0], double{times.front()});
    EXPECT_EQ(input.maxValues[0], double{times.back()});
    std::vector<std::string> auNames;
    for (const ActionUnit& au : rig.actionUnits) auNames.push_back(au.name);
    const PlaybackCurves curves = sortCurvesByAu(packRecipe(recipe, auNames), playback.auCount());
    float peak12 = 0.0f;
    const auto au12 = static_cast<std::size_t>(std::find(auNames.begin(), auNames.end(), "AU12") - auNames.begin());
    for (std::size_t k = 0; k < frames; ++k) {
        EXPECT_EQ(times[k], static_cast<float>(static_cast<double>(k) / 30.0));
        const std::vector<float> exact = auWeightsFromCurves(curves, times[k]);
        const std::vector<float> curve = auWeightsAt(recipe, auNames, times[k]);
        for (std::size_t a = 0; a < auNames.size(); ++a) {
            const float got = weights[k * auNames.size() + a];
            EXPECT_EQ(got, exact[a]);
            EXPECT_NEAR(got, curve[a], 1e-5) << auNames[a] << " at " << times[k];
        }
        peak12 = std::max(peak12, weights[k * auNames.size() + au12]);
    }
    EXPECT_GT(peak12, 0.5f);
    expectValidatorPasses(dir / "face.glb");
}

// Shape morphs: one target per source shape under its name, each the playback frame with that shape at 1 (as
// Player::setShapeWeights gives it) minus rest, and a recipe's keyframes as shape weights through the AU table.
TEST(GltfExport, ShapeMorphTargetsCarryTheSourceNamesAndMatchPlayback) {
    const test::ScratchDir dir("gltf");
    const Rig rig = syntheticRig(false);
    const Recipe recipe = builtinRecipe("surprise");
    GltfExportOptions options;
    options.morphs = GltfMorphs::Shapes;
    options.fps = 10.0;
    const GltfExportStats stats = exportGltf(dir / "shapes.glb", rig, &recipe, options);
    EXPECT_EQ(stats.targetNames, rig.shapeNames);
    const tinygltf::Model model = load(dir / "shapes.glb");
    const tinygltf::Primitive& prim = model.meshes.at(0).primitives.at(0);
    ASSERT_EQ(prim.targets.size(), rig.shapeNames.size());
    ASSERT_NE(rig.shapeNames.size(), rig.actionUnits.size()) << "the fixture must tell shapes from AUs";
    const tinygltf::Value& names = model.meshes[0].extras.Get("targetNames");
    ASSERT_EQ(names.ArrayLen(), rig.shapeNames.size());
    ASSERT_EQ(model.meshes[0].weights.size(), rig.shapeNames.size());

    const PlaybackRig playback = buildPlaybackRig(rig);
    const DenseFrame rest = referenceFrame(playback, std::vector<float>(playback.shapeCount, 0.0f));
    const std::size_t n = rig.target.vertexCount();
    const double epsilon = options.positionEpsilon * boundsOf(rig.target.positions).diagonal() * 1e-3;
    std::size_t moving = 0;
    for (std::size_t j = 0; j < prim.targets.size(); ++j) {
        SCOPED_TRACE(rig.shapeNames[j]);
        EXPECT_EQ(names.Get(static_cast<int>(j)).Get<std::string>(), rig.shapeNames[j]);
        std::vector<float> w(playback.shapeCount, 0.0f);
        w[j] = 1.0f;
        const DenseFrame frame = referenceFrame(playback, w);
        const std::vector<float> delta = decodeFloats(model, prim.targets[j].at("POSITION"));
        ASSERT_EQ(delta.size(), 3 * n);
        for (std::size_t i = 0; i < n; ++i) {
            const auto [length, diff] = compareDelta(frame, rest, delta, i);
            if (length > epsilon) {
                ++moving;
                ASSERT_LT(diff, 1e-6) << "vertex " << i;
            } else {
                ASSERT_TRUE(delta[3 * i] == 0.0f && delta[3 * i + 1] == 0.0f && delta[3 * i + 2] == 0.0f) << i;
            }
        }
    }
    EXPECT_GT(moving, 1000u);

    // Keyframes: the recipe's AU weights through the AU table, exactly.
    const tinygltf::AnimationSampler& sampler = model.animations.at(0).samplers.at(0);
    const std::vector<float> times = decodeFloats(model, sampler.input);
    const std::vector<float> weights = decodeFloats(model, sampler.output);
    ASSERT_EQ(weights.size(), times.size() * playback.shapeCount);
    const PlaybackCurves curves = sortCurvesByAu(packRecipe(recipe, playback.auNames), playback.auCount());
    float largest = 0.0f;
    for (std::size_t k = 0; k < times.size(); ++k) {
        const std::vector<float> expected = shapeWeightsFromAus(playback, auWeightsFromCurves(curves, times[k]));
        for (std::size_t j = 0; j < playback.shapeCount; ++j) {
            ASSERT_EQ(weights[k * playback.shapeCount + j], expected[j]) << rig.shapeNames[j] << " at " << times[k];
            largest = std::max(largest, expected[j]);
        }
    }
    EXPECT_GT(largest, 0.5f);
    expectValidatorPasses(dir / "shapes.glb");
}

TEST(GltfExport, PointCloudTargetExportsAsPoints) {
    const test::ScratchDir dir("gltf");
    const Rig rig = syntheticRig(true);
    const GltfExportStats stats = exportGltf(dir / "cloud.glb", rig);
    const tinygltf::Model model = load(dir / "cloud.glb");
    ASSERT_EQ(model.meshes.size(), 1u);
    const tinygltf::Primitive& prim = model.meshes[0].primitives.at(0);
    EXPECT_EQ(prim.mode, TINYGLTF_MODE_POINTS);
    EXPECT_EQ(prim.indices, -1);
    EXPECT_EQ(model.accessors.at(static_cast<std::size_t>(prim.attributes.at("POSITION"))).count,
              rig.target.vertexCount());
    EXPECT_EQ(prim.targets.size(), rig.actionUnits.size());
    EXPECT_TRUE(model.animations.empty());
    EXPECT_EQ(stats.triangles, 0u);
    EXPECT_EQ(stats.animationFrames, 0u);
    expectValidatorPasses(dir / "cloud.glb");
}

TEST(GltfExport, BadInputIsRefused) {
    const test::ScratchDir dir("gltf");
    const std::filesystem::path file = dir / "bad.glb";
    EXPECT_THROW(exportGltf(file, Rig{}), InvalidInput);

    Rig nan = syntheticRig(false);
    nan.target.positions(3, 1) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(exportGltf(file, nan), InvalidInput);

    Rig nanShape = syntheticRig(false);
    nanShape.shapeDisplacements[0].setConstant(std::numeric_limits<double>::quiet_NaN());
    try {
        exportGltf(file, nanShape);
        ADD_FAILURE() << "a NaN displacement was exported";
    } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
    }

    Rig unitless = syntheticRig(false);
    unitless.units = "";
    EXPECT_THROW(exportGltf(file, unitless), InvalidInput);
    GltfExportOptions inches;
    inches.units = "in";
    EXPECT_DOUBLE_EQ(exportGltf(file, unitless, nullptr, inches).metresPerUnit, 0.0254);
    std::filesystem::remove(file);

    const Rig good = syntheticRig(false);
    Recipe missing;
    missing.name = "needs-au43";
    missing.events.push_back({"AU43", CurveParams{}, 0.0});
    EXPECT_THROW(exportGltf(file, good, &missing), InvalidInput);
    GltfExportOptions badFps;
    badFps.fps = 0.0;
    const Recipe happiness = builtinRecipe("happiness");
    EXPECT_THROW(exportGltf(file, good, &happiness, badFps), InvalidInput);
    EXPECT_FALSE(std::filesystem::exists(file));
    EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.path()), {}), 0) << "a temporary was left";
}

} // namespace
} // namespace facsmap
