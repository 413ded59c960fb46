#include "facsmap/playback/crowd.hpp"

#include "rig_buffers.hpp"

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/compute_pipeline.hpp"
#include "facsmap/gpu/device_memory.hpp"
#include "facsmap/gpu/gpu_timer.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <facsmap/shaders/crowd_map_compact_comp.h>
#include <facsmap/shaders/crowd_map_float_comp.h>
#include <facsmap/shaders/crowd_map_packed_comp.h>
#include <facsmap/shaders/crowd_blend_comp.h>
#include <facsmap/shaders/crowd_weights_comp.h>
#include <facsmap/shaders/player_normals_comp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <numeric>
#include <string>

namespace facsmap {
namespace {

constexpr vk::DeviceSize kParamsBytes = vk::DeviceSize{4} * FACSMAP_BLEND_PARAMS_WORDS;

struct BlendPush {
    FACSMAP_BLEND_PUSH_MEMBERS
};
struct NormalsPush {
    FACSMAP_NORMALS_PUSH_MEMBERS
};
struct MapPush {
    FACSMAP_CROWD_MAP_PUSH_MEMBERS
};

std::span<const std::uint32_t> crowdMapShader(PlayerVertexFormat format) {
    switch (format) {
    case PlayerVertexFormat::PositionNormalFloat:
        return crowd_map_float_comp;
    case PlayerVertexFormat::PositionNormalCompact:
        return crowd_map_compact_comp;
    case PlayerVertexFormat::PositionNormalPacked:
        break;
    }
    return crowd_map_packed_comp;
}

vk::DeviceSize roundUp(vk::DeviceSize value, vk::DeviceSize multiple) {
    return (value + multiple - 1) / multiple * multiple;
}

const CrowdOptions& checkedOptions(const CrowdOptions& options) {
    if (options.framesInFlight < 1 || options.framesInFlight > 4) {
        throw InvalidInput("Crowd: framesInFlight " + std::to_string(options.framesInFlight) + "; 1 to 4 supported");
    }
    return options;
}

const Context& contextOf(std::span<const std::shared_ptr<const RigAsset>> instances) {
    if (instances.empty()) {
        throw InvalidInput("Crowd: no instances");
    }
    if (!instances.front()) {
        throw InvalidInput("Crowd: instance 0 has no rig asset");
    }
    return instances.front()->context();
}

} // namespace

// One rig's instances: they share the asset's buffers and are dispatched together (workgroup z = member).
struct Crowd::Group {
    struct Band {
        std::uint32_t first = 0; // member index
        std::uint32_t count = 0;
    };
    std::shared_ptr<const RigAsset> asset;
    std::vector<std::uint32_t> members; // instance indices
    std::uint32_t firstBlock = 0;       // parameter block of member 0
    vk::DeviceSize outputOffset = 0;    // member 0's output
    vk::DeviceSize outputStride = 0;    // bytes from one member's output to the next
    std::vector<Band> bands;            // members whose outputs one map binding holds
    /// Map dispatches: FACSMAP_CROWD_MAP_OUTPUTS bands each (their output ranges bound at once).
    std::uint32_t mapDispatches() const {
        return static_cast<std::uint32_t>((bands.size() + FACSMAP_CROWD_MAP_OUTPUTS - 1) / FACSMAP_CROWD_MAP_OUTPUTS);
    }
    std::unique_ptr<DeviceBuffer> frames;
    vk::raii::BufferView framesView{nullptr};
    std::unique_ptr<DeviceBuffer> shapeWeights; // crowd_weights.comp -> crowd_blend.comp, the non-zero ones
    vk::raii::BufferView shapeWeightsView{nullptr};
    vk::raii::DescriptorSet blendSet{nullptr}; // group buffers only: one for every slot
    vk::raii::DescriptorSet normalsSet{nullptr};
};

struct Crowd::Slot {
    Slot(const Context& context, vk::DeviceSize paramsBytes, vk::DeviceSize outputBytes, bool engineOutput)
        : params(context, paramsBytes, MemoryPlacement::HostStaging), timer(context, 4) {
        std::memset(params.mapped(), 0, paramsBytes);
        if (engineOutput) {
            output = std::make_unique<DeviceBuffer>(context, outputBytes, MemoryPlacement::DeviceLocal,
                                                    vk::BufferUsageFlagBits::eVertexBuffer);
        }
    }
    DeviceBuffer params; // one FACSMAP_BLEND_PARAMS_WORDS block an instance, in group order
    std::unique_ptr<DeviceBuffer> curves;
    std::unique_ptr<DeviceBuffer> curveOffsets;
    std::uint64_t curvesVersion = 0;
    std::unique_ptr<DeviceBuffer> output;
    GpuTimer timer;                                   // interval 0: the whole frame; 1, 2, 3: blend, normals, map
    std::vector<vk::raii::DescriptorSet> weightsSets; // per group (the slot's parameters and curves)
    std::vector<vk::raii::DescriptorSet> mapSets; // per group and map dispatch, group after group (the slot's output)
};

struct Crowd::Pipelines {
    Pipelines(const Context& context, const CrowdOptions& options, std::uint32_t groups, std::uint32_t mapDispatches)
        : weights(context, crowd_weights_comp,
                  ComputePipelineDesc{.storageBuffers = FACSMAP_CROWD_WEIGHTS_STORAGE_BUFFERS,
                                      .localSizeX = FACSMAP_CROWD_WEIGHTS_LOCAL_SIZE,
                                      .maxDescriptorSets = options.framesInFlight * groups}),
          blend(context, crowd_blend_comp,
                ComputePipelineDesc{.storageBuffers = FACSMAP_CROWD_BLEND_STORAGE_BUFFERS,
                                    .uniformTexelBuffers = FACSMAP_CROWD_BLEND_TEXEL_BUFFERS,
                                    .localSizeX = options.workgroupSize,
                                    .maxDescriptorSets = groups,
                                    .constants = blendConstants(context)}),
          normals(context, player_normals_comp,
                  ComputePipelineDesc{.storageBuffers = FACSMAP_NORMALS_STORAGE_BUFFERS,
                                      .uniformTexelBuffers = FACSMAP_NORMALS_TEXEL_BUFFERS,
                                      .localSizeX = options.workgroupSize,
                                      .maxDescriptorSets = groups}),
          map(context, crowdMapShader(options.format),
              ComputePipelineDesc{.storageBuffers = FACSMAP_CROWD_MAP_OUTPUTS,
                                  .uniformTexelBuffers = FACSMAP_CROWD_MAP_TEXEL_BUFFERS,
                                  .localSizeX = options.workgroupSize,
                                  .maxDescriptorSets = options.framesInFlight * mapDispatches,
                                  .constants = mapConstants(context)}) {}
    ComputePipeline<BlendPush> weights;
    ComputePipeline<BlendPush> blend;
    ComputePipeline<NormalsPush> normals;
    ComputePipeline<MapPush> map;
};

vk::DeviceSize Crowd::scratchBytesPerInstance(const RigAsset& asset) {
    return kFrameBytesPerVertex * asset.templateVertices();
}

Crowd::Crowd(std::span<const std::shared_ptr<const RigAsset>> instances, const CrowdOptions& options) try
    : context_(&contextOf(instances)), options_(checkedOptions(options)),
      ring_(*context_, options.framesInFlight, "the crowd") {
    const Context& context = *context_;
    if (options_.uploads != nullptr && &options_.uploads->context() != context_) {
        throw InvalidInput("Crowd: the recorded uploads belong to another Context");
    }
    const vk::DeviceSize bytesBefore = context.allocatedBytes();
    const std::size_t allocationsBefore = context.allocationCount();
    const std::uint32_t stride = vertexStride(options_.format);
    // Each instance's output starts at a multiple of the binding alignment and of the vertex stride.
    const vk::DeviceSize alignment =
        std::lcm<vk::DeviceSize>(context.limits().minStorageBufferOffsetAlignment, vk::DeviceSize{stride});
    instances_.resize(instances.size());
    for (std::size_t k = 0; k < instances.size(); ++k) {
        const std::shared_ptr<const RigAsset>& asset = instances[k];
        const std::string which = "Crowd: instance " + std::to_string(k);
        if (!asset) {
            throw InvalidInput(which + " has no rig asset");
        }
        if (&asset->context() != context_) {
            throw InvalidInput(which + "'s rig asset lives on another Context");
        }
        if (asset->options().format != options_.format || asset->options().workgroupSize != options_.workgroupSize) {
            throw InvalidInput(which + "'s rig asset was uploaded for another vertex format or workgroup size");
        }
        if (asset->chunks().size() != 1) {
            throw InvalidInput(which + "'s rig of " + std::to_string(asset->denseVertices()) +
                               " dense vertices needs " + std::to_string(asset->chunks().size()) +
                               " bindings; a crowd plays rigs of one (a Player plays any)");
        }
        auto found = std::find_if(groups_.begin(), groups_.end(), [&](const auto& g) { return g->asset == asset; });
        if (found == groups_.end()) {
            auto group = std::make_unique<Group>();
            group->asset = asset;
            groups_.push_back(std::move(group));
            found = groups_.end() - 1;
        }
        instances_[k].group = static_cast<std::uint32_t>(found - groups_.begin());
        (*found)->members.push_back(static_cast<std::uint32_t>(k));
        instances_[k].curves.offsets.assign(std::size_t{asset->auCount()} + 1, 0); // the rest frame until told
    }
    // Groups one after another: parameter blocks, outputs and bands.
    const vk::DeviceSize maxBinding = options_.maxBindingBytes > 0
                                          ? std::min(options_.maxBindingBytes, context.maxStorageBufferRange())
                                          : context.maxStorageBufferRange();
    const std::uint32_t maxTexels = context.limits().maxTexelBufferElements;
    std::uint32_t block = 0, bands = 0;
    for (const auto& group : groups_) {
        const RigAsset& asset = *group->asset;
        const vk::DeviceSize frameBytes = vk::DeviceSize{stride} * asset.denseVertices();
        const auto members = static_cast<std::uint32_t>(group->members.size());
        group->firstBlock = block;
        block += members;
        group->outputOffset = roundUp(outputBytes_, alignment);
        group->outputStride = roundUp(frameBytes, alignment);
        for (std::uint32_t m = 0; m < members; ++m) {
            instances_[group->members[m]].outputOffset = group->outputOffset + group->outputStride * m;
        }
        outputBytes_ = group->outputOffset + group->outputStride * (members - 1) + frameBytes;
        const auto perBand = static_cast<std::uint32_t>(
            std::max<vk::DeviceSize>(1, (maxBinding - frameBytes) / group->outputStride + 1));
        for (std::uint32_t first = 0; first < members; first += perBand) {
            group->bands.push_back({first, std::min(perBand, members - first)});
        }
        bands += group->mapDispatches();
        const vk::DeviceSize scratch = scratchBytesPerInstance(asset) * members;
        if (scratch > context.maxStorageBufferRange() ||
            std::uint64_t{FACSMAP_PLAYER_FRAME_VEC4S} * asset.templateVertices() * members > maxTexels) {
            throw VulkanError("Crowd: " + std::to_string(members) + " instances of a rig of " +
                              std::to_string(asset.templateVertices()) + " template vertices need " +
                              formatBytes(scratch) + " of template frames in one binding; " + context.deviceName() +
                              " allows " + formatBytes(context.maxStorageBufferRange()) + " and " +
                              std::to_string(maxTexels) + " texels");
        }
        group->frames = std::make_unique<DeviceBuffer>(context, scratch, MemoryPlacement::DeviceLocal,
                                                       vk::BufferUsageFlagBits::eUniformTexelBuffer);
        group->framesView = texelView(context, *group->frames, vk::Format::eR32G32B32A32Sfloat, 0, scratch);
        const vk::DeviceSize weightBytes =
            sizeof(std::uint32_t) * FACSMAP_CROWD_ACTIVE_WORDS(asset.shapeCount()) * members;
        group->shapeWeights = std::make_unique<DeviceBuffer>(context, weightBytes, MemoryPlacement::DeviceLocal,
                                                             vk::BufferUsageFlagBits::eUniformTexelBuffer);
        group->shapeWeightsView = texelView(context, *group->shapeWeights, vk::Format::eR32Uint, 0, weightBytes);
    }
    pipelines_ = std::make_unique<Pipelines>(context, options_, groupCount(), bands);
    for (const auto& group : groups_) {
        group->blendSet = pipelines_->blend.allocateSet();
        group->normalsSet = pipelines_->normals.allocateSet();
        updateGroupSets(*group);
    }
    packCurves();
    translateVkErrors("creating the crowd's frame slots", [&] {
        for (std::uint32_t s = 0; s < ring_.size(); ++s) {
            auto slot =
                std::make_unique<Slot>(context, kParamsBytes * instances_.size(), outputBytes_, options_.engineOutputs);
            for (const auto& group : groups_) {
                slot->weightsSets.push_back(pipelines_->weights.allocateSet());
                for (std::uint32_t d = 0; d < group->mapDispatches(); ++d) {
                    slot->mapSets.push_back(pipelines_->map.allocateSet());
                }
            }
            slots_.push_back(std::move(slot));
        }
    });
    for (std::uint32_t s = 0; s < ring_.size(); ++s) {
        syncSlot(s); // curve buffers made, sets written
        if (options_.engineOutputs) {
            copyRestFrames(slots_[s]->output->handle(), 0,
                           options_.uploads ? options_.uploads->commandBuffer() : vk::CommandBuffer{});
        }
    }
    options_.uploads = nullptr; // the host's, not kept
    createdBytes_ = context.allocatedBytes() - bytesBefore;
    createdAllocations_ = context.allocationCount() - allocationsBefore;
} catch (const OutOfDeviceMemory& e) {
    throw OutOfDeviceMemory("the crowd of " + std::to_string(instances.size()) + " instances does not fit: " + e.what(),
                            e.result());
}

Crowd::~Crowd() {
    try {
        waitIdle();
    } catch (...) {
    }
}

const RigAsset& Crowd::asset(std::uint32_t instance) const {
    checkInstance(instance, "asset");
    return *groups_[instances_[instance].group]->asset;
}

void Crowd::checkInstance(std::uint32_t instance, const char* what) const {
    if (instance >= instances_.size()) {
        throw InvalidInput(std::string("Crowd::") + what + ": instance " + std::to_string(instance) + " of " +
                           std::to_string(instances_.size()));
    }
}

void Crowd::setTime(std::uint32_t instance, double t) {
    checkInstance(instance, "setTime");
    if (!std::isfinite(t)) {
        throw InvalidInput("Crowd::setTime: time of instance " + std::to_string(instance) + " is not finite");
    }
    instances_[instance].time = t;
}

void Crowd::setTimes(std::span<const double> times) {
    if (times.size() != instances_.size()) {
        throw InvalidInput("Crowd::setTimes: " + std::to_string(times.size()) + " times for " +
                           std::to_string(instances_.size()) + " instances");
    }
    for (std::uint32_t k = 0; k < times.size(); ++k) {
        setTime(k, times[k]);
    }
}

void Crowd::setRecipe(std::uint32_t instance, const Recipe& recipe) {
    checkInstance(instance, "setRecipe");
    const std::vector<std::string>& aus = asset(instance).auNames();
    checkAgainst(recipe, aus);
    setCurves(instance, packRecipe(recipe, aus));
}

void Crowd::setCurves(std::uint32_t instance, std::span<const PackedCurve> curves) {
    checkInstance(instance, "setCurves");
    instances_[instance].curves = sortCurvesByAu(curves, asset(instance).auCount());
    instances_[instance].mode = FACSMAP_BLEND_MODE_CURVES;
    curvesDirty_ = true; // packed at the next frame, once for every instance changed before it
}

void Crowd::keepWeights(std::uint32_t instance, std::uint32_t mode, std::span<const float> weights,
                        std::uint32_t (RigAsset::*expected)() const, const char* what) {
    checkInstance(instance, what);
    checkWeights(weights, (asset(instance).*expected)(), std::string("Crowd::") + what);
    instances_[instance].weights.assign(weights.begin(), weights.end());
    instances_[instance].mode = mode;
}

void Crowd::setAuWeights(std::uint32_t instance, std::span<const float> weights) {
    keepWeights(instance, FACSMAP_BLEND_MODE_AU_WEIGHTS, weights, &RigAsset::auCount, "setAuWeights");
}

void Crowd::setShapeWeights(std::uint32_t instance, std::span<const float> weights) {
    keepWeights(instance, FACSMAP_BLEND_MODE_SHAPE_WEIGHTS, weights, &RigAsset::shapeCount, "setShapeWeights");
}

void Crowd::setWeights(std::uint32_t instance, std::span<const NamedWeight> weights) {
    checkInstance(instance, "setWeights");
    ResolvedWeights resolved;
    try {
        resolved = resolveNamedWeights(asset(instance).auNames(), asset(instance).shapeNames(), weights);
    } catch (const InvalidInput& e) {
        throw InvalidInput(std::string("Crowd::setWeights: ") + e.what());
    }
    if (resolved.shapes) {
        setShapeWeights(instance, resolved.weights);
    } else {
        setAuWeights(instance, resolved.weights);
    }
}

void Crowd::packCurves() {
    packedCurves_.clear();
    packedOffsets_.clear();
    curveBases_.assign(instances_.size(), 0);
    for (std::size_t k = 0; k < instances_.size(); ++k) {
        const PlaybackCurves& c = instances_[k].curves;
        const auto first = static_cast<std::uint32_t>(packedCurves_.size() / FACSMAP_CURVE_FLOATS);
        curveBases_[k] = static_cast<std::uint32_t>(packedOffsets_.size());
        for (const std::uint32_t o : c.offsets) {
            packedOffsets_.push_back(first + o);
        }
        packedCurves_.insert(packedCurves_.end(), c.curves.begin(), c.curves.end());
    }
    ++curvesVersion_;
    curvesDirty_ = false;
}

vk::DeviceSize Crowd::outputOffset(std::uint32_t instance) const {
    checkInstance(instance, "outputOffset");
    return instances_[instance].outputOffset;
}

BufferRange Crowd::outputRange(std::uint32_t slot, vk::DeviceSize offset, vk::DeviceSize bytes) const {
    if (callerOutputs_.empty()) {
        return slots_[slot]->output->range(offset, bytes);
    }
    return BufferRange{callerOutputs_[slot].buffer, callerOutputs_[slot].offset + offset, bytes};
}

const DeviceBuffer& Crowd::output(std::uint32_t slot) const {
    if (!slots_.at(slot)->output) {
        throw InvalidInput("Crowd::output: the crowd was made without engine outputs");
    }
    return *slots_[slot]->output;
}

void Crowd::checkOutputs(const char* what) const {
    if (!hasOutputs()) {
        throw InvalidInput(std::string("Crowd::") + what +
                           ": no outputs (made without engine outputs and no setOutputs yet)");
    }
}

void Crowd::copyRestFrames(vk::Buffer buffer, vk::DeviceSize offset, vk::CommandBuffer record) const {
    recordOrRun(*context_, record, "copying the rest frames into a crowd output", [&](vk::CommandBuffer cmd) {
        for (const Instance& instance : instances_) {
            const DeviceBuffer& rest = groups_[instance.group]->asset->buffers().restFrame;
            cmd.copyBuffer(rest.handle(), buffer, vk::BufferCopy(0, offset + instance.outputOffset, rest.size()));
        }
        transferToAllBarrier(cmd);
    });
}

void Crowd::setOutputs(std::span<const PlayerOutput> outputs, vk::CommandBuffer record) {
    checkCallerOutputs(*context_, outputs, ring_.size(), outputBytes_, "Crowd::setOutputs", "a frame of the crowd");
    if (!record) {
        waitIdle();
    }
    callerOutputs_.assign(outputs.begin(), outputs.end());
    for (const PlayerOutput& o : callerOutputs_) {
        copyRestFrames(o.buffer, o.offset, record);
    }
    for (std::uint32_t s = 0; s < slots_.size(); ++s) {
        updateSlotSets(s);
    }
}

void Crowd::syncSlot(std::uint32_t index) {
    if (curvesDirty_) {
        packCurves();
    }
    Slot& slot = *slots_[index];
    if (slot.curvesVersion != curvesVersion_) {
        const std::size_t curveBytes = std::max<std::size_t>(packedCurves_.size() * sizeof(float), 4);
        const std::size_t offsetBytes = packedOffsets_.size() * sizeof(std::uint32_t);
        bool grown = false;
        const vk::DeviceSize before = context_->allocatedBytes();
        if (!slot.curves || curveBytes > slot.curves->size()) {
            slot.curves = hostBuffer(*context_, curveBytes);
            grown = true;
        }
        if (!slot.curveOffsets) {
            slot.curveOffsets = hostBuffer(*context_, offsetBytes); // one entry an AU and instance, never grows
            grown = true;
        }
        if (grown && slot.curvesVersion != 0) {
            grownBytes_ += context_->allocatedBytes() - before;
        }
        if (!packedCurves_.empty()) {
            std::memcpy(slot.curves->mapped(), packedCurves_.data(), packedCurves_.size() * sizeof(float));
        }
        std::memcpy(slot.curveOffsets->mapped(), packedOffsets_.data(), offsetBytes);
        if (grown) {
            updateSlotSets(index); // the slot is idle: only its own sets change
        }
        slot.curvesVersion = curvesVersion_;
    }
    // Every instance's header (and its weights when weights drive it), in group order.
    for (const auto& group : groups_) {
        for (std::size_t m = 0; m < group->members.size(); ++m) {
            const std::uint32_t k = group->members[m];
            const Instance& instance = instances_[k];
            std::byte* block = slot.params.mapped() + kParamsBytes * (group->firstBlock + m);
            const float time = static_cast<float>(instance.time); // the curve shader's time is a float
            const std::uint32_t header[FACSMAP_BLEND_PARAMS_HEADER_WORDS] = {std::bit_cast<std::uint32_t>(time),
                                                                             instance.mode, curveBases_[k], 0};
            std::memcpy(block, header, sizeof header);
            if (instance.mode != FACSMAP_BLEND_MODE_CURVES) {
                std::memcpy(block + sizeof header, instance.weights.data(), instance.weights.size() * sizeof(float));
            }
        }
    }
}

void Crowd::updateGroupSets(Group& group) const {
    const auto whole = [](const DeviceBuffer& b) { return b.range(0, b.size()); };
    const RigAsset::Buffers& rig = group.asset->buffers();
    BufferRange blend[FACSMAP_CROWD_BLEND_STORAGE_BUFFERS];
    blend[FACSMAP_CROWD_BLEND_REST] = whole(rig.restTemplate);
    blend[FACSMAP_CROWD_BLEND_FRAME] = whole(*group.frames);
    pipelines_->blend.updateSet(*group.blendSet, blend);
    vk::BufferView blendViews[FACSMAP_CROWD_BLEND_TEXEL_BUFFERS];
    blendViews[FACSMAP_CROWD_BLEND_DISPLACEMENTS - FACSMAP_CROWD_BLEND_STORAGE_BUFFERS] = *rig.displacementsView;
    blendViews[FACSMAP_CROWD_BLEND_SHAPE_WEIGHTS - FACSMAP_CROWD_BLEND_STORAGE_BUFFERS] = *group.shapeWeightsView;
    pipelines_->blend.updateTexelBuffers(*group.blendSet, blendViews);

    BufferRange normals[FACSMAP_NORMALS_STORAGE_BUFFERS];
    normals[FACSMAP_NORMALS_FRAME] = whole(*group.frames);
    pipelines_->normals.updateSet(*group.normalsSet, normals);
    vk::BufferView normalViews[FACSMAP_NORMALS_TEXEL_BUFFERS];
    normalViews[FACSMAP_NORMALS_TRIANGLES - FACSMAP_NORMALS_STORAGE_BUFFERS] = *rig.paddedTrianglesView;
    normalViews[FACSMAP_NORMALS_VERTEX_TRIANGLE_OFFSETS - FACSMAP_NORMALS_STORAGE_BUFFERS] =
        *rig.vertexTriangleOffsetsView;
    normalViews[FACSMAP_NORMALS_VERTEX_TRIANGLES - FACSMAP_NORMALS_STORAGE_BUFFERS] = *rig.vertexTrianglesView;
    normalViews[FACSMAP_NORMALS_POSITIONS - FACSMAP_NORMALS_STORAGE_BUFFERS] = *group.framesView;
    pipelines_->normals.updateTexelBuffers(*group.normalsSet, normalViews);
}

void Crowd::updateSlotSets(std::uint32_t s) {
    const auto whole = [](const DeviceBuffer& b) { return b.range(0, b.size()); };
    const std::uint32_t stride = vertexStride(options_.format);
    Slot& slot = *slots_[s];
    std::size_t mapSet = 0;
    for (std::size_t g = 0; g < groups_.size(); ++g) {
        const Group& group = *groups_[g];
        const RigAsset::Buffers& rig = group.asset->buffers();
        BufferRange weights[FACSMAP_CROWD_WEIGHTS_STORAGE_BUFFERS];
        weights[FACSMAP_BLEND_PARAMS] = whole(slot.params);
        weights[FACSMAP_BLEND_CURVES] = whole(*slot.curves);
        weights[FACSMAP_BLEND_CURVE_OFFSETS] = whole(*slot.curveOffsets);
        weights[FACSMAP_BLEND_SHAPE_AU_OFFSETS] = whole(rig.shapeAuOffsets);
        weights[FACSMAP_BLEND_SHAPE_AUS] = whole(rig.shapeAus);
        weights[FACSMAP_BLEND_SHAPE_AU_WEIGHTS] = whole(rig.shapeAuWeights);
        weights[FACSMAP_CROWD_WEIGHTS_OUTPUT] = whole(*group.shapeWeights);
        pipelines_->weights.updateSet(*slot.weightsSets[g], weights);

        const vk::DeviceSize frameBytes = vk::DeviceSize{stride} * group.asset->denseVertices();
        for (std::uint32_t d = 0; d < group.mapDispatches() && hasOutputs(); ++d) {
            // Up to four bands' ranges; slots past the last band repeat it (bound, never written).
            BufferRange map[FACSMAP_CROWD_MAP_OUTPUTS];
            for (std::uint32_t j = 0; j < FACSMAP_CROWD_MAP_OUTPUTS; ++j) {
                const std::size_t b = std::min<std::size_t>(d * FACSMAP_CROWD_MAP_OUTPUTS + j, group.bands.size() - 1);
                const Group::Band& band = group.bands[b];
                map[j] = outputRange(s, group.outputOffset + group.outputStride * band.first,
                                     group.outputStride * (band.count - 1) + frameBytes);
            }
            const vk::DescriptorSet set = *slot.mapSets[mapSet++];
            pipelines_->map.updateSet(set, map);
            vk::BufferView views[FACSMAP_CROWD_MAP_TEXEL_BUFFERS];
            views[FACSMAP_CROWD_MAP_RECORDS - FACSMAP_CROWD_MAP_OUTPUTS] = *rig.recordViews[0];
            views[FACSMAP_CROWD_MAP_FRAME - FACSMAP_CROWD_MAP_OUTPUTS] = *group.framesView;
            views[FACSMAP_CROWD_MAP_ACTIVE_BLOCKS - FACSMAP_CROWD_MAP_OUTPUTS] = *rig.activeBlocksView;
            views[FACSMAP_CROWD_MAP_TRIANGLES - FACSMAP_CROWD_MAP_OUTPUTS] = *rig.paddedTrianglesView;
            views[FACSMAP_CROWD_MAP_RESTS - FACSMAP_CROWD_MAP_OUTPUTS] = *rig.restViews[0];
            views[FACSMAP_CROWD_MAP_REST_GROUPS - FACSMAP_CROWD_MAP_OUTPUTS] = *rig.restGroupViews[0];
            pipelines_->map.updateTexelBuffers(set, views);
        }
    }
}

void Crowd::recordFrame(vk::CommandBuffer cmd, std::uint32_t index) const {
    const Slot& slot = *slots_[index];
    const Pipelines& p = *pipelines_;
    const std::uint32_t stride = vertexStride(options_.format);
    translateVkErrors("recording a crowd frame", [&] {
        slot.timer.reset(cmd);
        slot.timer.start(cmd);
        // One template scratch serves every slot: the previous frame's compute work on this queue comes first.
        memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader, vk::AccessFlagBits::eShaderWrite,
                      vk::PipelineStageFlagBits::eComputeShader,
                      vk::AccessFlagBits::eShaderRead | vk::AccessFlagBits::eShaderWrite);
        slot.timer.start(cmd, 1);
        p.weights.bind(cmd);
        for (std::size_t g = 0; g < groups_.size(); ++g) {
            const Group& group = *groups_[g];
            const RigAsset& rig = *group.asset;
            p.weights.bindSet(cmd, *slot.weightsSets[g]);
            p.weights.push(cmd, BlendPush{rig.templateVertices(), rig.auCount(), rig.shapeCount(), group.firstBlock});
            cmd.dispatch(1, 1, static_cast<std::uint32_t>(group.members.size()));
        }
        computeToComputeBarrier(cmd);
        // A step of every template vertex of every instance: workgroup z is the instance.
        const auto overTemplates = [&](const auto& pipeline, auto setOf, auto pushOf) {
            pipeline.bind(cmd);
            for (const auto& group : groups_) {
                const std::uint32_t vertices = group->asset->templateVertices();
                pipeline.bindSet(cmd, setOf(*group));
                pipeline.push(cmd, pushOf(*group->asset));
                const GroupGrid grid = pipeline.gridFor((vertices + pipeline.localSizeX() - 1) / pipeline.localSizeX());
                cmd.dispatch(grid.x, grid.y, static_cast<std::uint32_t>(group->members.size()));
            }
        };
        overTemplates(
            p.blend, [](const Group& g) { return *g.blendSet; },
            [](const RigAsset& rig) {
                return BlendPush{rig.templateVertices(), rig.auCount(), rig.shapeCount(), 0};
            });
        computeToComputeBarrier(cmd);
        slot.timer.stop(cmd, 1);
        slot.timer.start(cmd, 2);
        overTemplates(
            p.normals, [](const Group& g) { return *g.normalsSet; },
            [](const RigAsset& rig) { return NormalsPush{rig.templateVertices()}; });
        computeToComputeBarrier(cmd);
        slot.timer.stop(cmd, 2);
        slot.timer.start(cmd, 3);
        p.map.bind(cmd);
        std::size_t mapSet = 0;
        for (const auto& group : groups_) {
            const RigAsset& rig = *group->asset;
            const RigAsset::Chunk& chunk = rig.chunks()[0];
            for (std::uint32_t d = 0; d < group->mapDispatches(); ++d) {
                const vk::DescriptorSet set = *slot.mapSets[mapSet++];
                if (chunk.activeBlocks == 0) {
                    continue;
                }
                const std::size_t firstBand = std::size_t{d} * FACSMAP_CROWD_MAP_OUTPUTS;
                const std::size_t endBand = std::min(firstBand + FACSMAP_CROWD_MAP_OUTPUTS, group->bands.size());
                std::uint32_t instances = 0;
                for (std::size_t b = firstBand; b < endBand; ++b) {
                    instances += group->bands[b].count;
                }
                p.map.bindSet(cmd, set);
                MapPush push{};
                push.vertices = chunk.vertices;
                push.listOffset = chunk.listOffset;
                push.blockCount = chunk.activeBlocks;
                setAssetPush(push, rig);
                push.templateVertices = rig.templateVertices();
                push.firstInstance = group->bands[firstBand].first;
                push.outputStride = static_cast<std::uint32_t>(group->outputStride / stride);
                push.bandInstances = group->bands[firstBand].count;
                p.map.push(cmd, push);
                const GroupGrid grid = p.map.gridFor(chunk.activeBlocks);
                cmd.dispatch(grid.x, grid.y, instances);
            }
        }
        slot.timer.stop(cmd, 3);
        slot.timer.stop(cmd);
    });
}

std::uint32_t Crowd::dispatchesPerFrame() const {
    std::uint32_t dispatches = 0;
    for (const auto& group : groups_) {
        dispatches += 3; // weights, blend, normals
        if (group->asset->chunks()[0].activeBlocks > 0) {
            dispatches += group->mapDispatches();
        }
    }
    return dispatches;
}

PlayerFrame Crowd::record(vk::CommandBuffer cmd, std::uint32_t slot) {
    if (slot >= slots_.size()) {
        throw InvalidInput("Crowd::record: slot " + std::to_string(slot) + " of " + std::to_string(slots_.size()));
    }
    context_->throwIfLost("recording a frame of the crowd");
    checkOutputs("record");
    syncSlot(slot); // visible to the device at the host's submit
    recordFrame(cmd, slot);
    translateVkErrors("recording a crowd frame", [&] {
        if (context_->queueFlags() & vk::QueueFlagBits::eGraphics) {
            computeToVertexBarrier(cmd);
        } else {
            memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader, vk::AccessFlagBits::eShaderWrite,
                          vk::PipelineStageFlagBits::eAllCommands, vk::AccessFlagBits::eMemoryRead);
        }
    });
    return PlayerFrame{slot, 0.0};
}

PlayerFrame Crowd::submit(const SubmitSync& sync) {
    checkOutputs("submit");
    const std::uint32_t index = ring_.acquire();
    syncSlot(index);
    const vk::CommandBuffer cmd = ring_.begin(index, vk::CommandBufferUsageFlagBits::eOneTimeSubmit);
    recordFrame(cmd, index);
    translateVkErrors("recording a crowd frame", [&] { cmd.end(); });
    ring_.submit(index, sync);
    return PlayerFrame{index, 0.0};
}

void Crowd::wait(const PlayerFrame& frame) const { ring_.wait(frame.slot); }

void Crowd::waitIdle() const { ring_.waitIdle(); }

double Crowd::gpuMilliseconds(const PlayerFrame& frame) const { return slots_.at(frame.slot)->timer.milliseconds(); }

PlayerStepTimes Crowd::stepMilliseconds(const PlayerFrame& frame) const {
    return stepTimesOf(slots_.at(frame.slot)->timer);
}

void Crowd::download(const PlayerFrame& frame, std::uint32_t instance, std::vector<float>& positions,
                     std::vector<float>& normals) const {
    checkInstance(instance, "download");
    if (!callerOutputs_.empty() || !options_.engineOutputs) {
        throw InvalidInput("Crowd::download: outputs are the caller's");
    }
    const RigAsset& rig = asset(instance);
    std::vector<std::byte> bytes(std::size_t{vertexStride(options_.format)} * rig.denseVertices());
    slots_.at(frame.slot)->output->read(instances_[instance].outputOffset, bytes);
    unpackVertices(bytes, options_.format, rig.positionBox(), positions, normals);
}

vk::DeviceSize Crowd::deviceBytes() const { return createdBytes_ + grownBytes_; }

std::size_t Crowd::allocations() const { return createdAllocations_; }

} // namespace facsmap
