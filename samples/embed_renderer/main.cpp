// embed_renderer [RIG] --out DIR [--frames N] [--size PIXELS] [--recipe NAME] [--live] [--crowd N] [--no-validation]
// A host renderer playing a facsmap rig in its own frame (README "Embedding"). Per frame: the host waits for the
// slot's fence and begins its command buffer, facsmap records the frame's dispatches into it (Player::record), the
// host records its draw and submits once; the frame is read back, written as DIR/frame_NNN.png and checked against
// facsmap's CPU reference of the same frame. facsmap's uploads are recorded into the host's setup command buffer.
// Exits 1 when a frame is off, when facsmap submitted anything at all (counted through the loader the host hands
// it), or on any validation / synchronization validation message.
// Without RIG it plays a built-in synthetic rig; --live drives it by a tracker's blendshape weights instead of the
// recipe (Player::setWeights, by the source's shape names). --crowd N plays N faces of one shared rig asset as one
// facsmap::Crowd (each at its own phase, drawn side by side from one vertex buffer) instead of a Player.

#include "counting_loader.hpp"
#include "demo_rig.hpp"
#include "host_renderer.hpp"

#include <facsmap/animation/recipe.hpp>
#include <facsmap/gpu/context.hpp>
#include <facsmap/imaging/image_io.hpp>
#include <facsmap/playback/crowd.hpp>
#include <facsmap/playback/player.hpp>
#include <facsmap/playback/rig_asset.hpp>
#include <facsmap/rig/frame_reference.hpp>
#include <facsmap/rig/playback_rig.hpp>
#include <facsmap/rig/rig_file.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace {

struct Args {
    std::string rig;
    std::string out;
    int frames = 24;
    std::uint32_t size = 256;
    std::string recipe = "happiness";
    bool live = false;
    int crowd = 0; ///< > 0: a Crowd of this many faces instead of a Player
    bool validation = true;
};

Args parse(int argc, char** argv) {
    Args args;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        const auto value = [&]() -> std::string {
            if (i + 1 >= argc) {
                throw std::runtime_error(a + " needs a value");
            }
            return argv[++i];
        };
        if (a == "--out") {
            args.out = value();
        } else if (a == "--frames") {
            args.frames = std::stoi(value());
        } else if (a == "--size") {
            args.size = static_cast<std::uint32_t>(std::stoul(value()));
        } else if (a == "--recipe") {
            args.recipe = value();
        } else if (a == "--live") {
            args.live = true;
        } else if (a == "--crowd") {
            args.crowd = std::stoi(value());
        } else if (a == "--no-validation") {
            args.validation = false;
        } else if (!a.empty() && a[0] != '-' && args.rig.empty()) {
            args.rig = a;
        } else {
            throw std::runtime_error("unknown argument '" + a +
                                     "'; usage: embed_renderer [RIG] --out DIR [--frames N] [--size PIXELS] "
                                     "[--recipe NAME] [--live] [--crowd N] [--no-validation]");
        }
    }
    if (args.out.empty() || args.frames < 1 || args.size < 16 || args.size > 4096 || args.crowd < 0 ||
        args.crowd > 256) {
        throw std::runtime_error(
            "usage: embed_renderer [RIG] --out DIR [--frames N >= 1] [--size 16..4096] [--crowd 1..256]");
    }
    return args;
}

// A tracker's signal: the jaw opens and closes once over the clip, the smile follows half a cycle later.
std::vector<facsmap::NamedWeight> trackerWeights(const facsmap::PlaybackRig& rig, double phase) {
    std::vector<facsmap::NamedWeight> weights;
    const double pi = 3.14159265358979;
    for (const std::string& name : rig.shapeNames) {
        if (name == "jawOpen") {
            weights.push_back({name, static_cast<float>(0.5 - 0.5 * std::cos(2.0 * pi * phase))});
        } else if (name.rfind("mouthSmile", 0) == 0) {
            weights.push_back({name, static_cast<float>(0.5 - 0.5 * std::cos(2.0 * pi * phase + pi))});
        }
    }
    if (weights.empty() && !rig.shapeNames.empty()) { // a source without these names: its first shape
        weights.push_back({rig.shapeNames.front(), static_cast<float>(0.5 - 0.5 * std::cos(2.0 * pi * phase))});
    }
    return weights;
}

// facsmap's 16-byte vertex: the normal as A2B10G10R10_SNORM (facsmap/playback/player.hpp).
float snorm10(std::uint32_t bits) {
    const int q = static_cast<int>(bits & 0x3FFu) - ((bits & 0x200u) != 0 ? 1024 : 0);
    return std::max(static_cast<float>(q) / 511.0f, -1.0f);
}

struct FrameCheck {
    double position = 0.0;
    double normal = 0.0;
};

// The largest differences of a read-back frame from facsmap's CPU reference of the same weights.
FrameCheck compare(std::span<const std::byte> bytes, std::uint32_t stride, const facsmap::DenseFrame& reference) {
    FrameCheck worst;
    const std::size_t n = reference.positions.size() / 3;
    for (std::size_t i = 0; i < n; ++i) {
        float p[3], nrm[3];
        std::memcpy(p, bytes.data() + stride * i, sizeof p);
        if (stride == 16) {
            std::uint32_t packed = 0;
            std::memcpy(&packed, bytes.data() + stride * i + 12, 4);
            nrm[0] = snorm10(packed), nrm[1] = snorm10(packed >> 10), nrm[2] = snorm10(packed >> 20);
        } else {
            std::memcpy(nrm, bytes.data() + stride * i + 12, sizeof nrm);
        }
        for (int c = 0; c < 3; ++c) {
            worst.position = std::max(worst.position, double(std::abs(p[c] - reference.positions[3 * i + c])));
            worst.normal = std::max(worst.normal, double(std::abs(nrm[c] - reference.normals[3 * i + c])));
        }
    }
    return worst;
}

int run(const Args& args) {
    namespace fs = std::filesystem;
    const facsmap::Rig rig = args.rig.empty() ? embed::makeDemoRig() : facsmap::readRig(args.rig);
    if (rig.target.isPointCloud()) {
        throw std::runtime_error(args.rig + ": the rig's target is a point cloud; this sample draws triangle meshes");
    }
    const facsmap::PlaybackRig playback = facsmap::buildPlaybackRig(rig);

    embed::HostOptions hostOptions;
    hostOptions.width = hostOptions.height = args.size;
    hostOptions.validation = args.validation;
    embed::HostRenderer host(hostOptions);
    facsmap::AdoptedDevice adopted = host.adopted();
    adopted.getInstanceProcAddr = &embed::countingGetInstanceProcAddr;
    const std::vector<std::string> missing = facsmap::missingRequirements(adopted, false);
    if (!missing.empty()) {
        throw std::runtime_error(host.deviceName() + " cannot play facsmap rigs: " + missing.front());
    }
    const facsmap::Context context(adopted);

    const facsmap::PlayerVertexFormat format = host.packedNormals() ? facsmap::PlayerVertexFormat::PositionNormalPacked
                                                                    : facsmap::PlayerVertexFormat::PositionNormalFloat;
    const std::uint32_t stride = facsmap::vertexStride(format);
    // A Player, or a Crowd of args.crowd faces sharing one rig asset (uploaded once). facsmap's uploads are
    // recorded into the host's setup command buffer: facsmap submits nothing, not even while initialising.
    const VkCommandBuffer setup = host.beginSetup();
    facsmap::RecordedUploads uploads(context, setup); // kept until the setup submission finished
    std::optional<facsmap::Player> player;
    std::optional<facsmap::Crowd> crowd;
    const auto faces = static_cast<std::uint32_t>(std::max(args.crowd, 1));
    if (args.crowd > 0) {
        const auto asset = facsmap::RigAsset::create(context, playback, {.format = format, .uploads = &uploads});
        const std::vector<std::shared_ptr<const facsmap::RigAsset>> instances(faces, asset);
        crowd.emplace(instances, facsmap::CrowdOptions{
                                     .framesInFlight = hostOptions.slots, .format = format, .engineOutputs = false});
    } else {
        player.emplace(
            context, playback,
            facsmap::PlayerOptions{
                .framesInFlight = hostOptions.slots, .format = format, .engineOutputs = false, .uploads = &uploads});
    }

    // The host's vertex buffers, the target's triangles, a view of its bounds.
    embed::MeshView view;
    view.vertexStride = stride;
    for (const facsmap::Triangle& t : rig.target.triangles()) {
        view.indices.insert(view.indices.end(), t.begin(), t.end());
    }
    const Eigen::RowVector3d lo = rig.target.positions.colwise().minCoeff();
    const Eigen::RowVector3d hi = rig.target.positions.colwise().maxCoeff();
    const Eigen::RowVector3d centre = 0.5 * (lo + hi);
    view.centre = {float(centre.x()), float(centre.y()), float(centre.z())};
    view.halfExtent = float(0.5 * (hi - lo).maxCoeff());
    std::vector<VkDeviceSize> faceOffsets(1, 0);
    if (crowd) {
        faceOffsets.clear();
        for (std::uint32_t k = 0; k < faces; ++k) {
            faceOffsets.push_back(crowd->outputOffset(k));
        }
        view.faceOffsets = faceOffsets;
    }
    host.createMesh(crowd ? crowd->outputBytes() : VkDeviceSize{stride} * playback.denseVertices, view);
    std::vector<facsmap::PlayerOutput> outputs;
    for (std::uint32_t s = 0; s < hostOptions.slots; ++s) {
        outputs.push_back({host.vertexBuffer(s), 0, host.vertexBytes()});
    }
    if (crowd) {
        crowd->setOutputs(outputs, setup); // the rest frames, copied by the setup submission
    } else {
        player->setOutputs(outputs, setup);
    }
    host.submitSetup();

    const facsmap::Recipe recipe = facsmap::loadRecipe(args.recipe);
    std::optional<facsmap::PlaybackCurves> curves;
    if (!args.live) {
        for (std::uint32_t k = 0; k < faces; ++k) {
            crowd ? crowd->setRecipe(k, recipe) : player->setRecipe(recipe);
        }
        curves = facsmap::sortCurvesByAu(facsmap::packRecipe(recipe, playback.auNames), playback.auCount());
    }
    const int initialisationSubmits = embed::countedSubmits();

    fs::create_directories(args.out);
    const double diagonal = (hi - lo).norm();
    FrameCheck worst;
    // Per slot: the frame in flight and each face's shape weights.
    std::vector<std::optional<std::pair<int, std::vector<std::vector<float>>>>> inFlight(hostOptions.slots);
    const auto collect = [&](std::uint32_t slot) {
        if (!inFlight[slot]) {
            return;
        }
        host.waitSlot(slot);
        const auto& [frame, faceWeights] = *inFlight[slot];
        const std::span<const std::byte> vertices = host.vertexReadback(slot);
        for (std::uint32_t k = 0; k < faces; ++k) {
            const facsmap::DenseFrame reference = facsmap::referenceFrame(playback, faceWeights[k]);
            const FrameCheck c = compare(vertices.subspan(faceOffsets[k]), stride, reference);
            worst.position = std::max(worst.position, c.position);
            worst.normal = std::max(worst.normal, c.normal);
        }
        char name[32];
        std::snprintf(name, sizeof name, "frame_%03d.png", frame);
        facsmap::writePng(fs::path(args.out) / name,
                          facsmap::Image(host.width(), host.height(), host.imagePixels(slot)));
        inFlight[slot].reset();
    };
    for (int k = 0; k < args.frames; ++k) {
        const std::uint32_t slot = static_cast<std::uint32_t>(k) % hostOptions.slots;
        collect(slot);
        std::vector<std::vector<float>> faceWeights;
        float firstTime = 0.0f; // the first face's (the Player's)
        for (std::uint32_t f = 0; f < faces; ++f) {
            // Each face of a crowd at its own phase of the clip.
            double phase = args.frames > 1 ? double(k) / (args.frames - 1) : 0.0;
            phase = std::fmod(phase + double(f) / faces, 1.0 + 1e-9);
            const float t = static_cast<float>(phase * recipe.duration());
            if (f == 0) {
                firstTime = t;
            }
            std::vector<float> shapeWeights;
            if (args.live) {
                const std::vector<facsmap::NamedWeight> weights = trackerWeights(playback, phase);
                crowd ? crowd->setWeights(f, weights) : player->setWeights(weights); // no wait
                shapeWeights.assign(playback.shapeCount, 0.0f);
                for (const facsmap::NamedWeight& w : weights) {
                    const auto j = std::find(playback.shapeNames.begin(), playback.shapeNames.end(), w.name);
                    shapeWeights[static_cast<std::size_t>(j - playback.shapeNames.begin())] = w.weight;
                }
                shapeWeights = facsmap::clampedWeights(shapeWeights);
            } else {
                if (crowd) {
                    crowd->setTime(f, t);
                }
                shapeWeights = facsmap::shapeWeightsFromAus(playback, facsmap::auWeightsFromCurves(*curves, t));
            }
            faceWeights.push_back(std::move(shapeWeights));
        }
        const VkCommandBuffer cmd = host.beginFrame(slot);
        if (crowd) {
            (void)crowd->record(cmd, slot);
        } else {
            (void)player->record(cmd, slot, firstTime);
        }
        host.drawAndSubmit(slot);
        inFlight[slot] = std::make_pair(k, std::move(faceWeights));
    }
    for (std::uint32_t s = 0; s < hostOptions.slots; ++s) {
        collect(s);
    }
    const int loopSubmits = embed::countedSubmits() - initialisationSubmits;

    // The player tests' tolerances: positions to 1e-5 of the face, normals to one 10-bit step (or float rounding).
    const double positionTolerance = 1e-5 * diagonal;
    const double normalTolerance = stride == 16 ? 1.5 / 511.0 + 1e-6 : 1e-5;
    std::printf("embed_renderer: %d frames of %u face%s of a %u-vertex rig (%s) on %s, %s, drawn by the host, %s\n",
                args.frames, faces, faces > 1 ? "s" : "", playback.denseVertices,
                args.rig.empty() ? "built-in" : args.rig.c_str(), host.deviceName().c_str(),
                crowd ? "one facsmap::Crowd" : "a facsmap::Player",
                args.live ? "driven by tracker weights (setWeights)" : ("playing " + recipe.name).c_str());
    std::printf("  facsmap queue submits: %d while initialising, %d in the frame loop; host submits: %d\n",
                initialisationSubmits, loopSubmits, host.hostSubmits());
    std::printf("  largest difference from facsmap's CPU reference: positions %.3g (tolerance %.3g), normals %.3g "
                "(tolerance %.3g)\n",
                worst.position, positionTolerance, worst.normal, normalTolerance);
    std::printf("  validation%s messages: %d\n", args.validation ? " + synchronization validation" : " (off)",
                host.validationMessages());
    std::printf("  wrote %s/frame_000.png .. frame_%03d.png\n", args.out.c_str(), args.frames - 1);
    const bool ok = initialisationSubmits == 0 && loopSubmits == 0 && worst.position <= positionTolerance &&
                    worst.normal <= normalTolerance && host.validationMessages() == 0;
    if (!ok) {
        std::fprintf(stderr, "embed_renderer: FAILED%s\n",
                     host.validationMessages() > 0 ? (": " + host.lastValidationMessage()).c_str() : "");
    }
    return ok ? 0 : 1;
}

} // namespace

int main(int argc, char** argv) {
    try {
        return run(parse(argc, argv));
    } catch (const std::exception& e) {
        std::fprintf(stderr, "embed_renderer: %s\n", e.what());
        return 1;
    }
}
