#include "facsmap/playback/player.hpp"

#include "rig_buffers.hpp"

#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/device_memory.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <facsmap/shaders/player_blend_comp.h>
#include <facsmap/shaders/player_map_compact_comp.h>
#include <facsmap/shaders/player_map_float_comp.h>
#include <facsmap/shaders/player_map_packed_comp.h>
#include <facsmap/shaders/player_normals_comp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <string>

namespace facsmap {
namespace {

std::span<const std::uint32_t> mapShader(PlayerVertexFormat format) {
    switch (format) {
    case PlayerVertexFormat::PositionNormalFloat:
        return player_map_float_comp;
    case PlayerVertexFormat::PositionNormalCompact:
        return player_map_compact_comp;
    case PlayerVertexFormat::PositionNormalPacked:
        break;
    }
    return player_map_packed_comp;
}

ComputePipelineDesc stepDesc(const PlayerOptions& options, std::uint32_t storageBuffers, std::uint32_t texelBuffers = 0,
                             std::uint32_t setsPerSlot = 1) {
    return ComputePipelineDesc{.storageBuffers = storageBuffers,
                               .uniformTexelBuffers = texelBuffers,
                               .localSizeX = options.workgroupSize,
                               .maxDescriptorSets = options.framesInFlight * setsPerSlot};
}

ComputePipelineDesc blendDesc(const PlayerOptions& options, const Context& context) {
    ComputePipelineDesc desc = stepDesc(options, FACSMAP_BLEND_STORAGE_BUFFERS, FACSMAP_BLEND_TEXEL_BUFFERS);
    desc.constants = blendConstants(context);
    return desc;
}

ComputePipelineDesc mapDesc(const PlayerOptions& options, const Context& context) {
    ComputePipelineDesc desc = stepDesc(options, FACSMAP_MAP_STORAGE_BUFFERS, FACSMAP_MAP_TEXEL_BUFFERS, kMaxChunks);
    desc.constants = mapConstants(context);
    return desc;
}

const PlayerOptions& checkedOptions(const PlayerOptions& options, const RigAsset& asset) {
    if (options.framesInFlight < 1 || options.framesInFlight > 4) {
        throw InvalidInput("Player: framesInFlight " + std::to_string(options.framesInFlight) + "; 1 to 4 supported");
    }
    const RigAssetOptions& a = asset.options();
    if (a.format != options.format || a.workgroupSize != options.workgroupSize ||
        a.maxBindingBytes != options.maxBindingBytes) {
        throw InvalidInput("Player: the rig asset was uploaded for another vertex format, workgroup size or largest "
                           "binding than the player's options");
    }
    return options;
}

} // namespace

RigAssetOptions assetOptions(const PlayerOptions& options) {
    return RigAssetOptions{options.format, options.workgroupSize, options.maxBindingBytes, options.uploads};
}

// What a frame slot owns besides the FrameRing's command buffer and fence.
struct Player::Slot {
    Slot(const Context& context, vk::DeviceSize frameBytes, vk::DeviceSize outputBytes, bool engineOutput,
         bool readback)
        : params(context, FACSMAP_BLEND_PARAMS_WORDS * sizeof(float), MemoryPlacement::HostStaging),
          frame(context, frameBytes, MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
          frameView(texelView(context, frame, vk::Format::eR32G32B32A32Sfloat, 0, frameBytes)), timer(context, 4) {
        if (engineOutput) {
            // The output doubles as a vertex buffer so the offscreen renderer draws it without a copy.
            output = std::make_unique<DeviceBuffer>(context, outputBytes, MemoryPlacement::DeviceLocal,
                                                    vk::BufferUsageFlagBits::eVertexBuffer);
        }
        if (readback) {
            readbackBuffer = std::make_unique<DeviceBuffer>(context, outputBytes, MemoryPlacement::HostStaging);
        }
    }
    DeviceBuffer params;
    // The curves this slot's frames evaluate (host-visible: written when the slot is next submitted or recorded,
    // so a new recipe waits for no frame in flight), and which version of Player::curves_ they hold.
    std::unique_ptr<DeviceBuffer> curves;
    std::unique_ptr<DeviceBuffer> curveOffsets;
    std::uint64_t curvesVersion = 0;
    DeviceBuffer frame;
    vk::raii::BufferView frameView; // the frame as R32G32B32A32_SFLOAT texels (the normals' and the map's gathers)
    std::unique_ptr<DeviceBuffer> output; // none when the options say the host brings its own
    std::unique_ptr<DeviceBuffer> readbackBuffer;
    GpuTimer timer; // interval 0: the whole frame; 1, 2, 3: blend, normals, map
    vk::raii::DescriptorSet blendSet{nullptr};
    vk::raii::DescriptorSet normalsSet{nullptr};
    std::vector<vk::raii::DescriptorSet> mapSets;
};

Player::Player(const Context& context, const PlaybackRig& rig, const PlayerOptions& options) try
    : Player(std::shared_ptr<const RigAsset>(new RigAsset(context, rig, assetOptions(options), false)), options, 0) {
} catch (const OutOfDeviceMemory& e) {
    // The members are gone by now (a function-try-block's handler runs after them); the rig says what was asked for.
    throw OutOfDeviceMemory("the player of a rig of " + std::to_string(rig.denseVertices) + " dense and " +
                                std::to_string(rig.templateVertices) + " template vertices (" +
                                formatBytes(rig.bytes()) + ") does not fit: " + e.what(),
                            e.result());
}

Player::Player(std::shared_ptr<const RigAsset> asset, const PlayerOptions& options) try
    : Player(std::move(asset), options, 0) {
} catch (const OutOfDeviceMemory& e) {
    throw OutOfDeviceMemory("the player's frame slots do not fit: " + std::string(e.what()), e.result());
}

Player::Player(std::shared_ptr<const RigAsset> asset, const PlayerOptions& options, int)
    : context_(&asset->context()), options_(checkedOptions(options, *asset)), asset_(std::move(asset)),
      blend_(*context_, player_blend_comp, blendDesc(options, *context_)),
      normals_(*context_, player_normals_comp,
               stepDesc(options, FACSMAP_NORMALS_STORAGE_BUFFERS, FACSMAP_NORMALS_TEXEL_BUFFERS)),
      map_(*context_, mapShader(options.format), mapDesc(options, *context_)),
      ring_(*context_, options.framesInFlight, "the player") {
    curves_.offsets.assign(std::size_t{asset_->auCount()} + 1, 0); // no curves: every AU at 0 until a recipe is set
    createSlots();
    updateDescriptorSets();
    if (options_.engineOutputs) {
        const vk::CommandBuffer record = options_.uploads ? options_.uploads->commandBuffer() : vk::CommandBuffer{};
        for (std::uint32_t s = 0; s < ring_.size(); ++s) {
            copyRestFrameInto(slots_[s]->output->handle(), 0, record);
        }
        recordAll();
    }                           // else recorded by setOutputs, once the frames have somewhere to go
    options_.uploads = nullptr; // the host's, not kept
}

bool Player::hasOutputs() const { return options_.engineOutputs || !callerOutputs_.empty(); }

void Player::checkOutputs(const char* what) const {
    if (!hasOutputs()) {
        throw InvalidInput(std::string("Player::") + what +
                           ": no outputs (made without engine outputs and no setOutputs yet)");
    }
}

void Player::createSlots() {
    const Context& context = *context_;
    const vk::DeviceSize outputBytes = vk::DeviceSize{vertexStride(options_.format)} * denseVertices();
    translateVkErrors("creating the player's frame slots", [&] {
        for (std::uint32_t s = 0; s < ring_.size(); ++s) {
            auto slot = std::make_unique<Slot>(context, kFrameBytesPerVertex * templateVertices(), outputBytes,
                                               options_.engineOutputs, options_.readback);
            slot->blendSet = blend_.allocateSet();
            slot->normalsSet = normals_.allocateSet();
            for (std::size_t c = 0; c < asset_->chunks().size(); ++c) {
                slot->mapSets.push_back(map_.allocateSet());
            }
            slot->curves = hostBuffer(context, FACSMAP_CURVE_FLOATS * sizeof(float));
            slot->curveOffsets = hostBuffer(context, sizeof(std::uint32_t) * (std::size_t{asset_->auCount()} + 1));
            slots_.push_back(std::move(slot));
        }
    });
}

Player::~Player() {
    // Destructors never throw: a lost device leaves nothing to wait for.
    try {
        waitIdle();
    } catch (...) {
    }
}

BufferRange Player::outputRange(std::uint32_t slot, vk::DeviceSize offset, vk::DeviceSize bytes) const {
    if (callerOutputs_.empty()) {
        return slots_[slot]->output->range(offset, bytes);
    }
    return BufferRange{callerOutputs_[slot].buffer, callerOutputs_[slot].offset + offset, bytes};
}

void Player::updateDescriptorSets() {
    for (std::uint32_t s = 0; s < slots_.size(); ++s) {
        updateSlotSets(s);
    }
}

void Player::updateSlotSets(std::uint32_t s) {
    const std::uint32_t stride = vertexStride(options_.format);
    const auto whole = [](const DeviceBuffer& b) { return b.range(0, b.size()); };
    const RigAsset::Buffers& rig = asset_->buffers();
    Slot& slot = *slots_[s];
    BufferRange blend[FACSMAP_BLEND_STORAGE_BUFFERS];
    blend[FACSMAP_BLEND_PARAMS] = whole(slot.params);
    blend[FACSMAP_BLEND_CURVES] = whole(*slot.curves);
    blend[FACSMAP_BLEND_CURVE_OFFSETS] = whole(*slot.curveOffsets);
    blend[FACSMAP_BLEND_SHAPE_AU_OFFSETS] = whole(rig.shapeAuOffsets);
    blend[FACSMAP_BLEND_SHAPE_AUS] = whole(rig.shapeAus);
    blend[FACSMAP_BLEND_SHAPE_AU_WEIGHTS] = whole(rig.shapeAuWeights);
    blend[FACSMAP_BLEND_REST] = whole(rig.restTemplate);
    blend[FACSMAP_BLEND_FRAME] = whole(slot.frame);
    blend_.updateSet(*slot.blendSet, blend);
    const vk::BufferView blendViews[FACSMAP_BLEND_TEXEL_BUFFERS] = {*rig.displacementsView};
    blend_.updateTexelBuffers(*slot.blendSet, blendViews);

    BufferRange normals[FACSMAP_NORMALS_STORAGE_BUFFERS];
    normals[FACSMAP_NORMALS_FRAME] = whole(slot.frame);
    normals_.updateSet(*slot.normalsSet, normals);
    vk::BufferView normalViews[FACSMAP_NORMALS_TEXEL_BUFFERS];
    normalViews[FACSMAP_NORMALS_TRIANGLES - FACSMAP_NORMALS_STORAGE_BUFFERS] = *rig.paddedTrianglesView;
    normalViews[FACSMAP_NORMALS_VERTEX_TRIANGLE_OFFSETS - FACSMAP_NORMALS_STORAGE_BUFFERS] =
        *rig.vertexTriangleOffsetsView;
    normalViews[FACSMAP_NORMALS_VERTEX_TRIANGLES - FACSMAP_NORMALS_STORAGE_BUFFERS] = *rig.vertexTrianglesView;
    normalViews[FACSMAP_NORMALS_POSITIONS - FACSMAP_NORMALS_STORAGE_BUFFERS] = *slot.frameView;
    normals_.updateTexelBuffers(*slot.normalsSet, normalViews);

    for (std::size_t c = 0; c < asset_->chunks().size() && hasOutputs(); ++c) {
        const RigAsset::Chunk& chunk = asset_->chunks()[c];
        BufferRange map[FACSMAP_MAP_STORAGE_BUFFERS];
        map[FACSMAP_MAP_OUTPUT] =
            outputRange(s, vk::DeviceSize{stride} * chunk.firstVertex, vk::DeviceSize{stride} * chunk.vertices);
        map_.updateSet(*slot.mapSets[c], map);
        // Texel bindings follow the storage buffers.
        vk::BufferView views[FACSMAP_MAP_TEXEL_BUFFERS];
        views[FACSMAP_MAP_RECORDS - FACSMAP_MAP_STORAGE_BUFFERS] = *rig.recordViews[c];
        views[FACSMAP_MAP_FRAME - FACSMAP_MAP_STORAGE_BUFFERS] = *slot.frameView;
        views[FACSMAP_MAP_TRIANGLES - FACSMAP_MAP_STORAGE_BUFFERS] = *rig.paddedTrianglesView;
        views[FACSMAP_MAP_ACTIVE_BLOCKS - FACSMAP_MAP_STORAGE_BUFFERS] = *rig.activeBlocksView;
        views[FACSMAP_MAP_RESTS - FACSMAP_MAP_STORAGE_BUFFERS] = *rig.restViews[c];
        views[FACSMAP_MAP_REST_GROUPS - FACSMAP_MAP_STORAGE_BUFFERS] = *rig.restGroupViews[c];
        map_.updateTexelBuffers(*slot.mapSets[c], views);
    }
}

void Player::recordSlot(std::uint32_t index) {
    const vk::CommandBuffer cmd = ring_.begin(index);
    recordFrame(cmd, index);
    translateVkErrors("recording a player frame", [&] { cmd.end(); });
}

PlayerFrame Player::record(vk::CommandBuffer cmd, std::uint32_t slot, double t) {
    if (slot >= slots_.size()) {
        throw InvalidInput("Player::record: slot " + std::to_string(slot) + " of " + std::to_string(slots_.size()));
    }
    context_->throwIfLost("recording a frame of the player");
    checkOutputs("record");
    writeSlotParams(slot, t); // visible to the device at the host's submit
    recordFrame(cmd, slot);
    translateVkErrors("recording a player frame", [&] {
        // The barrier contract of the header: the output's writes made visible to the host's draw.
        if (context_->queueFlags() & vk::QueueFlagBits::eGraphics) {
            computeToVertexBarrier(cmd);
        } else {
            memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader | vk::PipelineStageFlagBits::eTransfer,
                          vk::AccessFlagBits::eShaderWrite | vk::AccessFlagBits::eTransferWrite,
                          vk::PipelineStageFlagBits::eAllCommands, vk::AccessFlagBits::eMemoryRead);
        }
    });
    return PlayerFrame{slot, t};
}

void Player::writeSlotParams(std::uint32_t slot, double t) {
    syncSlotCurves(slot);
    std::byte* params = slots_[slot]->params.mapped();
    const float time = static_cast<float>(t); // the curve shader's time is a float
    const std::uint32_t header[FACSMAP_BLEND_PARAMS_HEADER_WORDS] = {std::bit_cast<std::uint32_t>(time), mode_, 0, 0};
    std::memcpy(params, header, sizeof header);
    if (mode_ != FACSMAP_BLEND_MODE_CURVES) {
        std::memcpy(params + sizeof header, weights_.data(), weights_.size() * sizeof(float));
    }
}

void Player::recordFrame(vk::CommandBuffer cmd, std::uint32_t index) const {
    const Slot& slot = *slots_[index];
    translateVkErrors("recording a player frame", [&] {
        slot.timer.reset(cmd);
        slot.timer.start(cmd);
        slot.timer.start(cmd, 1);
        blend_.bind(cmd);
        blend_.bindSet(cmd, *slot.blendSet);
        blend_.push(cmd, BlendPush{templateVertices(), asset_->auCount(), asset_->shapeCount(), 0});
        blend_.dispatchInvocations(cmd, templateVertices());
        computeToComputeBarrier(cmd);
        slot.timer.stop(cmd, 1);
        slot.timer.start(cmd, 2);
        normals_.bind(cmd);
        normals_.bindSet(cmd, *slot.normalsSet);
        normals_.push(cmd, NormalsPush{templateVertices()});
        normals_.dispatchInvocations(cmd, templateVertices());
        computeToComputeBarrier(cmd);
        slot.timer.stop(cmd, 2);
        slot.timer.start(cmd, 3);
        map_.bind(cmd);
        for (std::size_t c = 0; c < asset_->chunks().size(); ++c) {
            const RigAsset::Chunk& chunk = asset_->chunks()[c];
            if (chunk.activeBlocks == 0) {
                continue;
            }
            map_.bindSet(cmd, *slot.mapSets[c]);
            MapPush push{};
            push.vertices = chunk.vertices;
            push.listOffset = chunk.listOffset;
            push.blockCount = chunk.activeBlocks;
            setAssetPush(push, *asset_);
            map_.push(cmd, push);
            const GroupGrid grid = map_.gridFor(chunk.activeBlocks);
            cmd.dispatch(grid.x, grid.y, 1);
        }
        if (slot.readbackBuffer) {
            computeToTransferBarrier(cmd);
            const vk::DeviceSize bytes = vk::DeviceSize{vertexStride(options_.format)} * denseVertices();
            const BufferRange out = outputRange(index, 0, bytes);
            cmd.copyBuffer(out.buffer, slot.readbackBuffer->handle(), vk::BufferCopy(out.offset, 0, bytes));
            transferToHostBarrier(cmd);
        }
        slot.timer.stop(cmd, 3);
        slot.timer.stop(cmd);
    });
}

void Player::recordAll() {
    for (std::uint32_t s = 0; s < slots_.size(); ++s) {
        recordSlot(s);
    }
}

void Player::copyRestFrameInto(vk::Buffer buffer, vk::DeviceSize offset, vk::CommandBuffer record) const {
    const DeviceBuffer& rest = asset_->buffers().restFrame;
    recordOrRun(*context_, record, "copying the rest frame into a player output", [&](vk::CommandBuffer cmd) {
        cmd.copyBuffer(rest.handle(), buffer, vk::BufferCopy(0, offset, rest.size()));
        transferToAllBarrier(cmd);
    });
}

void Player::syncSlotCurves(std::uint32_t index) {
    Slot& slot = *slots_[index];
    if (slot.curvesVersion == curvesVersion_) {
        return;
    }
    const std::size_t bytes = curves_.curves.size() * sizeof(float);
    if (bytes > slot.curves->size()) {
        // The slot is idle (its fence waited, or the host's contract for record()): only its own descriptor set
        // and its own pre-recorded command buffer change.
        slot.curves = hostBuffer(*context_, bytes);
        updateSlotSets(index);
        recordSlot(index);
    }
    if (bytes > 0) {
        std::memcpy(slot.curves->mapped(), curves_.curves.data(), bytes);
    }
    std::memcpy(slot.curveOffsets->mapped(), curves_.offsets.data(), curves_.offsets.size() * sizeof(std::uint32_t));
    slot.curvesVersion = curvesVersion_;
}

void Player::setRecipe(const Recipe& recipe) {
    checkAgainst(recipe, asset_->auNames());
    const std::vector<PackedCurve> packed = packRecipe(recipe, asset_->auNames());
    setCurves(packed);
}

void Player::setCurves(std::span<const PackedCurve> curves) {
    curves_ = sortCurvesByAu(curves, asset_->auCount());
    curveCount_ = static_cast<std::uint32_t>(curves_.curves.size() / FACSMAP_CURVE_FLOATS);
    ++curvesVersion_; // each slot takes them at its next submit or record
    mode_ = FACSMAP_BLEND_MODE_CURVES;
}

void Player::keepWeights(std::uint32_t mode, std::span<const float> weights, std::size_t expected, const char* what) {
    checkWeights(weights, expected, std::string("Player::") + what);
    weights_.assign(weights.begin(), weights.end());
    mode_ = mode;
}

void Player::setAuWeights(std::span<const float> weights) {
    keepWeights(FACSMAP_BLEND_MODE_AU_WEIGHTS, weights, asset_->auCount(), "setAuWeights");
}

void Player::setShapeWeights(std::span<const float> weights) {
    keepWeights(FACSMAP_BLEND_MODE_SHAPE_WEIGHTS, weights, asset_->shapeCount(), "setShapeWeights");
}

void Player::setWeights(std::span<const NamedWeight> weights) {
    ResolvedWeights resolved;
    try {
        resolved = resolveNamedWeights(asset_->auNames(), asset_->shapeNames(), weights);
    } catch (const InvalidInput& e) {
        throw InvalidInput(std::string("Player::setWeights: ") + e.what());
    }
    if (resolved.shapes) {
        setShapeWeights(resolved.weights);
    } else {
        setAuWeights(resolved.weights);
    }
}

void Player::setOutputs(std::span<const PlayerOutput> outputs, vk::CommandBuffer record) {
    const vk::DeviceSize frameBytes = vk::DeviceSize{vertexStride(options_.format)} * denseVertices();
    checkCallerOutputs(*context_, outputs, ring_.size(), frameBytes, "Player::setOutputs",
                       "a frame of " + std::to_string(denseVertices()) + " vertices");
    if (!record) {
        waitIdle();
    }
    callerOutputs_.assign(outputs.begin(), outputs.end());
    for (const PlayerOutput& o : callerOutputs_) {
        copyRestFrameInto(o.buffer, o.offset, record);
    }
    updateDescriptorSets();
    recordAll();
}

PlayerFrame Player::submit(double t, vk::Semaphore signal) {
    SubmitSync sync;
    if (signal) {
        sync.signal = std::span<const vk::Semaphore>(&signal, 1);
    }
    return submit(t, sync);
}

PlayerFrame Player::submit(double t, const SubmitSync& sync) {
    checkOutputs("submit");
    const std::uint32_t index = ring_.acquire();
    writeSlotParams(index, t);
    ring_.submit(index, sync);
    return PlayerFrame{index, t};
}

void Player::wait(const PlayerFrame& frame) const { ring_.wait(frame.slot); }

void Player::waitIdle() const { ring_.waitIdle(); }

double Player::gpuMilliseconds(const PlayerFrame& frame) const { return slots_.at(frame.slot)->timer.milliseconds(); }

PlayerStepTimes Player::stepMilliseconds(const PlayerFrame& frame) const {
    return stepTimesOf(slots_.at(frame.slot)->timer);
}

std::span<const std::byte> Player::frameBytes(const PlayerFrame& frame) const {
    const Slot& slot = *slots_.at(frame.slot);
    if (!slot.readbackBuffer) {
        throw InvalidInput("Player::frameBytes: the player was created without readback");
    }
    return {slot.readbackBuffer->mapped(), static_cast<std::size_t>(slot.readbackBuffer->size())};
}

void Player::download(const PlayerFrame& frame, std::vector<float>& positions, std::vector<float>& normals) const {
    const Slot& slot = *slots_.at(frame.slot);
    const std::uint32_t stride = vertexStride(options_.format);
    std::vector<std::byte> copy;
    std::span<const std::byte> bytes;
    if (slot.readbackBuffer) {
        bytes = frameBytes(frame);
    } else {
        if (!callerOutputs_.empty() || !slot.output) {
            throw InvalidInput("Player::download: outputs are the caller's and the player has no readback");
        }
        copy.resize(slot.output->size());
        slot.output->read(0, copy);
        bytes = copy;
    }
    unpackVertices(bytes.first(std::size_t{stride} * denseVertices()), options_.format, asset_->positionBox(),
                   positions, normals);
}

const DeviceBuffer& Player::output(std::uint32_t slot) const {
    if (!slots_.at(slot)->output) {
        throw InvalidInput("Player::output: the player was made without engine outputs");
    }
    return *slots_[slot]->output;
}

double Player::bytesPerFrame() const {
    const double n = templateVertices();
    const double curves = 96.0 * curveCount_ + 4.0 * (asset_->auCount() + 1) + 4.0 * (asset_->shapeCount() + 1) +
                          8.0 * asset_->tableEntries();
    const double blend = n * 12.0 + n * 12.0 * asset_->shapeCount() + n * 16.0;
    // Triangles are read as padded (a, b, c, 0) texels.
    const double normals = 4.0 * (n + 1) + 12.0 * asset_->triangleCount() /* CSR entries */ +
                           16.0 * asset_->triangleCount() + 16.0 * n + 16.0 * n;
    // Records and outputs of the active blocks, rest texels of the vertices that have one, a rest mask a group of
    // 32, the block list, and the triangles and the template frame the corners are gathered from.
    const double active = static_cast<double>(asset_->activeVertices());
    const double map = active * (kRecordBytes + vertexStride(options_.format)) +
                       16.0 * static_cast<double>(asset_->restVertices()) + 8.0 * active / FACSMAP_REST_GROUP +
                       4.0 * active / options_.workgroupSize + 16.0 * asset_->triangleCount() +
                       kFrameBytesPerVertex * n;
    return curves + blend + normals + map;
}

} // namespace facsmap
