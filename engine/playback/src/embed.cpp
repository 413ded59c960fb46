// The small embedding surface (facsmap/playback/embed.hpp) over the full API: each type holds the one it wraps.

#include "facsmap/playback/embed.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/vulkan_error.hpp"
#include "facsmap/playback/crowd.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/rig/rig_file.hpp"

#include <optional>

namespace facsmap::embed {
namespace {

AdoptedDevice adopted(const Device& d) {
    AdoptedDevice a;
    a.instance = d.instance;
    a.physicalDevice = d.physicalDevice;
    a.device = d.device;
    a.queue = d.queue;
    a.queueFamily = d.queueFamily;
    a.apiVersion = d.apiVersion;
    a.timelineSemaphores = d.timelineSemaphores;
    a.getInstanceProcAddr = d.getInstanceProcAddr;
    a.getDeviceProcAddr = d.getDeviceProcAddr;
    a.pipelineCache = d.pipelineCache;
    a.allocator = d.allocator;
    return a;
}

PlayerVertexFormat formatOf(VertexFormat format) {
    switch (format) {
    case VertexFormat::Float:
        return PlayerVertexFormat::PositionNormalFloat;
    case VertexFormat::Compact:
        return PlayerVertexFormat::PositionNormalCompact;
    case VertexFormat::Packed:
        break;
    }
    return PlayerVertexFormat::PositionNormalPacked;
}

std::vector<PlayerOutput> outputsOf(std::span<const Output> outputs) {
    std::vector<PlayerOutput> result;
    for (const Output& o : outputs) {
        result.push_back(PlayerOutput{o.buffer, o.offset, o.size});
    }
    return result;
}

std::vector<NamedWeight> weightsOf(std::span<const Weight> weights) {
    std::vector<NamedWeight> result;
    for (const Weight& w : weights) {
        result.push_back(NamedWeight{w.name, w.weight});
    }
    return result;
}

} // namespace

std::vector<std::string> missingRequirements(const Device& device) {
    return facsmap::missingRequirements(adopted(device), false);
}

bool isDeviceLost(const std::exception& e) { return dynamic_cast<const DeviceLost*>(&e) != nullptr; }

bool isOutOfDeviceMemory(const std::exception& e) { return dynamic_cast<const OutOfDeviceMemory*>(&e) != nullptr; }

std::uint32_t vertexStride(VertexFormat format) { return facsmap::vertexStride(formatOf(format)); }

struct Engine::Impl {
    explicit Impl(const Device& device) : context(adopted(device)) {}
    Context context;
    std::optional<RecordedUploads> uploads;
    RecordedUploads* recording() { return uploads ? &*uploads : nullptr; }
};

Engine::Engine(const Device& device) : impl_(std::make_unique<Impl>(device)) {}

Engine::~Engine() = default;

std::string Engine::deviceName() const { return impl_->context.deviceName(); }

std::uint64_t Engine::deviceBytes() const { return impl_->context.allocatedBytes(); }

void Engine::beginUploads(VkCommandBuffer cmd) {
    if (impl_->uploads) {
        throw InvalidInput("Engine::beginUploads: an upload window is open already (endUploads first)");
    }
    impl_->uploads.emplace(impl_->context, cmd);
}

void Engine::endUploads() {
    if (!impl_->uploads) {
        throw InvalidInput("Engine::endUploads: no upload window is open (beginUploads first)");
    }
    impl_->uploads.reset();
}

struct Rig::Impl {
    Engine::Impl* engine = nullptr;
    std::shared_ptr<const RigAsset> asset;
    VertexFormat format = VertexFormat::Packed;
    std::vector<std::uint32_t> triangles;
    std::array<float, 6> bounds{};
};

Rig::Rig(Engine& engine, const std::filesystem::path& file, VertexFormat format) {
    const facsmap::Rig rig = readRig(file);
    auto impl = std::make_shared<Impl>();
    impl->engine = engine.impl_.get();
    impl->format = format;
    for (const Triangle& t : rig.target.triangles()) {
        impl->triangles.insert(impl->triangles.end(), t.begin(), t.end());
    }
    for (int c = 0; c < 3; ++c) {
        impl->bounds[c] = static_cast<float>(rig.target.positions.col(c).minCoeff());
        impl->bounds[3 + c] = static_cast<float>(rig.target.positions.col(c).maxCoeff());
    }
    RigAssetOptions options;
    options.format = formatOf(format);
    options.uploads = impl->engine->recording();
    impl->asset = RigAsset::create(engine.impl_->context, buildPlaybackRig(rig), options);
    impl_ = std::move(impl);
}

Rig::~Rig() = default;

std::uint32_t Rig::vertices() const { return impl_->asset->denseVertices(); }
const std::vector<std::uint32_t>& Rig::triangles() const { return impl_->triangles; }
std::array<float, 6> Rig::bounds() const { return impl_->bounds; }
const std::vector<std::string>& Rig::auNames() const { return impl_->asset->auNames(); }
const std::vector<std::string>& Rig::shapeNames() const { return impl_->asset->shapeNames(); }
std::uint64_t Rig::deviceBytes() const { return impl_->asset->deviceBytes(); }
VertexFormat Rig::format() const { return impl_->format; }
std::array<float, 6> Rig::positionBox() const {
    const PositionBox& box = impl_->asset->positionBox();
    return {box.origin[0], box.origin[1], box.origin[2], box.extent[0], box.extent[1], box.extent[2]};
}

struct Face::Impl {
    Impl(const std::shared_ptr<const RigAsset>& asset, const PlayerOptions& options) : player(asset, options) {}
    Player player;
};

Face::Face(const Rig& rig, std::uint32_t slots) {
    PlayerOptions options;
    options.framesInFlight = slots;
    options.format = formatOf(rig.impl_->format);
    options.engineOutputs = false;
    options.uploads = rig.impl_->engine->recording();
    impl_ = std::make_unique<Impl>(rig.impl_->asset, options);
}

Face::~Face() = default;

void Face::setRecipe(const std::string& nameOrFile) { impl_->player.setRecipe(loadRecipe(nameOrFile)); }

void Face::setWeights(std::span<const Weight> weights) { impl_->player.setWeights(weightsOf(weights)); }

void Face::setOutputs(std::span<const Output> outputs, VkCommandBuffer record) {
    impl_->player.setOutputs(outputsOf(outputs), record);
}

void Face::record(VkCommandBuffer cmd, std::uint32_t slot, double t) { (void)impl_->player.record(cmd, slot, t); }

struct Crowd::Impl {
    Impl(std::span<const std::shared_ptr<const RigAsset>> assets, const CrowdOptions& options)
        : crowd(assets, options) {}
    facsmap::Crowd crowd;
};

Crowd::Crowd(std::span<const Rig> faces, std::uint32_t slots) {
    if (faces.empty()) {
        throw InvalidInput("Crowd: no faces");
    }
    CrowdOptions options;
    options.framesInFlight = slots;
    options.format = formatOf(faces.front().impl_->format);
    options.engineOutputs = false;
    std::vector<std::shared_ptr<const RigAsset>> assets;
    for (const Rig& rig : faces) {
        assets.push_back(rig.impl_->asset);
    }
    impl_ = std::make_unique<Impl>(assets, options);
}

Crowd::~Crowd() = default;

std::uint32_t Crowd::size() const { return impl_->crowd.instanceCount(); }

void Crowd::setRecipe(std::uint32_t face, const std::string& nameOrFile) {
    impl_->crowd.setRecipe(face, loadRecipe(nameOrFile));
}

void Crowd::setWeights(std::uint32_t face, std::span<const Weight> weights) {
    impl_->crowd.setWeights(face, weightsOf(weights));
}

void Crowd::setTime(std::uint32_t face, double t) { impl_->crowd.setTime(face, t); }

std::uint64_t Crowd::outputBytes() const { return impl_->crowd.outputBytes(); }

std::uint64_t Crowd::outputOffset(std::uint32_t face) const { return impl_->crowd.outputOffset(face); }

void Crowd::setOutputs(std::span<const Output> outputs, VkCommandBuffer record) {
    impl_->crowd.setOutputs(outputsOf(outputs), record);
}

void Crowd::record(VkCommandBuffer cmd, std::uint32_t slot) { (void)impl_->crowd.record(cmd, slot); }

} // namespace facsmap::embed
