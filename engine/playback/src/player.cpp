#include "facsmap/playback/player.hpp"

#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/device_memory.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <facsmap/shaders/player_blend_comp.h>
#include <facsmap/shaders/player_corners_comp.h>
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

// A persistently mapped buffer the host writes and the device reads (a slot's curves).
std::unique_ptr<DeviceBuffer> hostBuffer(const Context& context, std::size_t bytes) {
    auto buffer = std::make_unique<DeviceBuffer>(context, bytes, MemoryPlacement::HostStaging);
    std::memset(buffer->mapped(), 0, bytes);
    return buffer;
}

constexpr std::uint32_t kMaxAus = FACSMAP_PLAYER_MAX_AUS;
constexpr std::uint32_t kMaxShapes = FACSMAP_PLAYER_MAX_SHAPES;
// On the device a record is padded to 8 words, two R32G32B32A32_UINT texels: the map step reads records, triangle
// corners and the active-block list through uniform texel buffers, because lavapipe (Mesa 22.3) loads a storage
// buffer lane by lane with a branch per load instruction while it fetches texels for all lanes at once
// (bench playback map_ms); fewer, wider fetches win as well.
constexpr std::uint32_t kDeviceRecordWords = FACSMAP_DEVICE_RECORD_WORDS;
constexpr std::uint32_t kRecordTexels = FACSMAP_DEVICE_RECORD_TEXELS;
static_assert(4 * kRecordTexels == kDeviceRecordWords && kPlaybackRecordWords <= kDeviceRecordWords);
constexpr std::uint32_t kCornerTexels = FACSMAP_PLAYER_CORNER_TEXELS;
constexpr vk::DeviceSize kRecordBytes = vk::DeviceSize{4} * kDeviceRecordWords;
constexpr vk::DeviceSize kCornerBytes = vk::DeviceSize{16} * kCornerTexels;
constexpr vk::DeviceSize kFrameBytesPerVertex = vk::DeviceSize{16} * FACSMAP_PLAYER_FRAME_VEC4S;
// Chunks are counted by planChunks; 4 M vertices need one, so 64 map descriptor sets per slot are ample.
constexpr std::uint32_t kMaxChunks = 64;

std::vector<std::uint32_t> paddedRecords(const PlaybackRig& rig) {
    std::vector<std::uint32_t> padded(std::size_t{kDeviceRecordWords} * rig.denseVertices, 0u);
    for (std::size_t i = 0; i < rig.denseVertices; ++i) {
        std::copy_n(rig.records.data() + kPlaybackRecordWords * i, kPlaybackRecordWords,
                    padded.data() + kDeviceRecordWords * i);
    }
    return padded;
}

// DeviceBuffer refuses 0 bytes; an empty table still gets one word so every binding is valid.
vk::DeviceSize atLeastWord(std::size_t bytes) { return std::max<vk::DeviceSize>(bytes, 4); }

// `gathered`: also read through a uniform texel buffer (the gathers of the blend, normals and corner steps).
template <class T>
DeviceBuffer storageFor(const Context& context, const std::vector<T>& values, bool gathered = false) {
    return DeviceBuffer(context, atLeastWord(sizeof(T) * values.size()), MemoryPlacement::DeviceLocal,
                        gathered ? vk::BufferUsageFlags(vk::BufferUsageFlagBits::eUniformTexelBuffer)
                                 : vk::BufferUsageFlags{});
}

template <class T> std::span<const std::byte> bytesOf(const std::vector<T>& v) {
    return std::as_bytes(std::span<const T>(v));
}

void checkBinding(const Context& context, vk::DeviceSize bytes, const char* what) {
    if (bytes > context.maxStorageBufferRange()) {
        throw VulkanError(std::string("Player: ") + what + " needs " + std::to_string(bytes) +
                          " bytes in one binding; " + context.deviceName() + " allows " +
                          std::to_string(context.maxStorageBufferRange()));
    }
}

std::span<const std::uint32_t> mapShader(PlayerVertexFormat format) {
    return format == PlayerVertexFormat::PositionNormalFloat ? std::span<const std::uint32_t>(player_map_float_comp)
                                                             : std::span<const std::uint32_t>(player_map_packed_comp);
}

ComputePipelineDesc stepDesc(const PlayerOptions& options, std::uint32_t storageBuffers, std::uint32_t texelBuffers = 0,
                             std::uint32_t setsPerSlot = 1) {
    return ComputePipelineDesc{.storageBuffers = storageBuffers,
                               .uniformTexelBuffers = texelBuffers,
                               .localSizeX = options.workgroupSize,
                               .maxDescriptorSets = options.framesInFlight * setsPerSlot};
}

// The rest frame: what the map step would write for a still vertex (p = c, n = normalize(cn)), so a still vertex
// reads the same whether or not its block runs.
std::vector<std::uint32_t> restFrameOf(const PlaybackRig& rig, PlayerVertexFormat format) {
    const std::uint32_t words = vertexStride(format) / 4;
    std::vector<std::uint32_t> rest(std::size_t{words} * rig.denseVertices);
    for (std::uint32_t i = 0; i < rig.denseVertices; ++i) {
        const std::uint32_t* r = rig.records.data() + std::size_t{kPlaybackRecordWords} * i;
        float cn[3];
        unpackSnorm10(r[FACSMAP_RECORD_REST_NORMAL_WORD], cn[0], cn[1], cn[2]);
        const float ls = 4.0f * (cn[0] * cn[0] + cn[1] * cn[1] + cn[2] * cn[2]);
        float n[3] = {0.0f, 0.0f, 0.0f};
        if (ls > 0.0f) {
            const float l = std::sqrt(ls);
            for (int c = 0; c < 3; ++c) {
                n[c] = 2.0f * cn[c] / l;
            }
        }
        std::uint32_t* o = rest.data() + std::size_t{words} * i;
        std::copy_n(r + FACSMAP_RECORD_REST_WORD, 3, o);
        if (format == PlayerVertexFormat::PositionNormalFloat) {
            std::memcpy(o + 3, n, sizeof n);
        } else {
            o[3] = packSnorm10(n[0], n[1], n[2]);
        }
    }
    return rest;
}

const PlayerOptions& checkedOptions(const PlayerOptions& options, const PlaybackRig& rig) {
    if (options.framesInFlight < 1 || options.framesInFlight > 4) {
        throw InvalidInput("Player: framesInFlight " + std::to_string(options.framesInFlight) + "; 1 to 4 supported");
    }
    if (options.workgroupSize == 0 || (256 % options.workgroupSize != 0 && options.workgroupSize % 256 != 0)) {
        throw InvalidInput("Player: workgroup size " + std::to_string(options.workgroupSize) +
                           " must divide 256 or be a multiple of it");
    }
    if (rig.auCount() > kMaxAus || rig.shapeCount > kMaxShapes) {
        throw InvalidInput("Player: " + std::to_string(rig.auCount()) + " AUs and " + std::to_string(rig.shapeCount) +
                           " shapes; at most " + std::to_string(kMaxAus) + " and " + std::to_string(kMaxShapes));
    }
    if (rig.denseVertices == 0 || rig.templateVertices == 0) {
        throw InvalidInput("Player: empty rig");
    }
    return options;
}

} // namespace

std::uint32_t vertexStride(PlayerVertexFormat format) {
    return format == PlayerVertexFormat::PositionNormalFloat ? 4u * FACSMAP_FLOAT_VERTEX_WORDS
                                                             : 4u * FACSMAP_PACKED_VERTEX_WORDS;
}

vk::raii::BufferView texelView(const Context& context, const DeviceBuffer& buffer, vk::Format format,
                               vk::DeviceSize offset, vk::DeviceSize bytes) {
    return translateVkErrors("creating a texel buffer view", [&] {
        return vk::raii::BufferView(context.device(),
                                    vk::BufferViewCreateInfo({}, buffer.handle(), format, offset, bytes));
    });
}

// The rig on the device, uploaded once, and the rest frame every output starts from.
struct Player::RigBuffers {
    RigBuffers(const Context& context, const PlaybackRig& rig, const PlayerOptions& options)
        : restTemplate(storageFor(context, rig.restTemplate)),
          displacements(storageFor(context, rig.displacements, true)),
          triangles(storageFor(context, rig.triangles, true)),
          vertexTriangleOffsets(storageFor(context, rig.vertexTriangleOffsets, true)),
          vertexTriangles(storageFor(context, rig.vertexTriangles, true)),
          shapeAuOffsets(storageFor(context, rig.shapeAuOffsets)), shapeAus(storageFor(context, rig.shapeAus)),
          shapeAuWeights(storageFor(context, rig.shapeAuWeights)),
          records(context, kRecordBytes * rig.denseVertices, MemoryPlacement::DeviceLocal,
                  vk::BufferUsageFlagBits::eUniformTexelBuffer),
          activeBlocks(
              context,
              atLeastWord(sizeof(std::uint32_t) *
                          ((std::size_t{rig.denseVertices} + options.workgroupSize - 1) / options.workgroupSize)),
              MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
          restFrame(context, vk::DeviceSize{vertexStride(options.format)} * rig.denseVertices),
          displacementsView(wholeView(context, displacements, vk::Format::eR32Sfloat)),
          trianglesView(wholeView(context, triangles, vk::Format::eR32Uint)),
          vertexTriangleOffsetsView(wholeView(context, vertexTriangleOffsets, vk::Format::eR32Uint)),
          vertexTrianglesView(wholeView(context, vertexTriangles, vk::Format::eR32Uint)) {}

    DeviceBuffer restTemplate;
    DeviceBuffer displacements;
    DeviceBuffer triangles;
    DeviceBuffer vertexTriangleOffsets;
    DeviceBuffer vertexTriangles;
    DeviceBuffer shapeAuOffsets;
    DeviceBuffer shapeAus;
    DeviceBuffer shapeAuWeights;
    DeviceBuffer records; // kDeviceRecordWords per dense vertex
    DeviceBuffer activeBlocks;
    DeviceBuffer restFrame;
    // The gathers of the blend and normals steps, shared by every slot's descriptor sets.
    vk::raii::BufferView displacementsView;
    vk::raii::BufferView trianglesView;
    vk::raii::BufferView vertexTriangleOffsetsView;
    vk::raii::BufferView vertexTrianglesView;

  private:
    static vk::raii::BufferView wholeView(const Context& context, const DeviceBuffer& buffer, vk::Format format) {
        return texelView(context, buffer, format, 0, buffer.size());
    }
};

// What a frame slot owns besides the FrameRing's command buffer and fence.
struct Player::Slot {
    Slot(const Context& context, vk::DeviceSize frameBytes, vk::DeviceSize cornerBytes, vk::DeviceSize outputBytes,
         bool readback)
        : params(context, FACSMAP_BLEND_PARAMS_WORDS * sizeof(float), MemoryPlacement::HostStaging),
          frame(context, frameBytes, MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
          frameView(texelView(context, frame, vk::Format::eR32G32B32A32Sfloat, 0, frameBytes)),
          corners(context, cornerBytes, MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
          cornersView(texelView(context, corners, vk::Format::eR32G32B32A32Sfloat, 0, cornerBytes)),
          // The output doubles as a vertex buffer so the offscreen renderer draws it without a copy.
          output(context, outputBytes, MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eVertexBuffer),
          timer(context, 4) {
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
    vk::raii::BufferView frameView; // the frame as R32G32B32A32_SFLOAT texels (the normals' and corners' gathers)
    DeviceBuffer corners;           // kCornerBytes per binding triangle (player_corners.comp)
    vk::raii::BufferView cornersView;
    // Texel views the map step reads (kept per slot, beside its descriptor sets): records of each chunk, block list.
    std::vector<vk::raii::BufferView> recordViews;
    vk::raii::BufferView activeBlocksView{nullptr};
    DeviceBuffer output;
    std::unique_ptr<DeviceBuffer> readbackBuffer;
    GpuTimer timer; // interval 0: the whole frame; 1, 2, 3: blend, normals, map
    vk::raii::DescriptorSet blendSet{nullptr};
    vk::raii::DescriptorSet normalsSet{nullptr};
    vk::raii::DescriptorSet cornersSet{nullptr};
    std::vector<vk::raii::DescriptorSet> mapSets;
};

Player::Player(const Context& context, const PlaybackRig& rig, const PlayerOptions& options) try
    : context_(&context), options_(checkedOptions(options, rig)), denseVertices_(rig.denseVertices),
      templateVertices_(rig.templateVertices), auCount_(rig.auCount()), auNames_(rig.auNames),
      shapeCount_(rig.shapeCount), shapeNames_(rig.shapeNames),
      triangleCount_(static_cast<std::uint32_t>(rig.triangles.size() / 3)),
      tableEntries_(static_cast<std::uint32_t>(rig.shapeAus.size())), rigBytes_(rig.bytes()),
      blend_(context, player_blend_comp, stepDesc(options, FACSMAP_BLEND_STORAGE_BUFFERS, FACSMAP_BLEND_TEXEL_BUFFERS)),
      normals_(context, player_normals_comp,
               stepDesc(options, FACSMAP_NORMALS_STORAGE_BUFFERS, FACSMAP_NORMALS_TEXEL_BUFFERS)),
      corners_(context, player_corners_comp,
               stepDesc(options, FACSMAP_CORNERS_STORAGE_BUFFERS, FACSMAP_CORNERS_TEXEL_BUFFERS)),
      map_(context, mapShader(options.format),
           stepDesc(options, FACSMAP_MAP_STORAGE_BUFFERS, FACSMAP_MAP_TEXEL_BUFFERS, kMaxChunks)),
      ring_(context, options.framesInFlight, "the player") {
    checkDeviceLimits(rig);
    const std::vector<std::uint32_t> activeBlockList = planChunks(rig);
    uploadRig(rig, activeBlockList);
    createSlots();
    for (std::uint32_t s = 0; s < ring_.size(); ++s) {
        copyRestFrameInto(slots_[s]->output.handle(), 0);
    }
    updateDescriptorSets();
    recordAll();
} catch (const OutOfDeviceMemory& e) {
    // The members are gone by now (a function-try-block's handler runs after them); the rig says what was asked for.
    throw OutOfDeviceMemory("the player of a rig of " + std::to_string(rig.denseVertices) + " dense and " +
                                std::to_string(rig.templateVertices) + " template vertices (" +
                                formatBytes(rig.bytes()) + ") does not fit: " + e.what(),
                            e.result());
}

void Player::checkDeviceLimits(const PlaybackRig& rig) const {
    const Context& context = *context_;
    checkBinding(context, sizeof(float) * rig.displacements.size(), "the template displacements");
    checkBinding(context, sizeof(std::uint32_t) * rig.vertexTriangles.size(), "the vertex-triangle lists");
    checkBinding(context, kFrameBytesPerVertex * templateVertices_, "the template frame");
    const std::uint32_t maxTexels = context.limits().maxTexelBufferElements;
    const auto checkTexels = [&](std::uint64_t texels, const char* what) {
        if (texels > maxTexels) {
            throw VulkanError("Player: " + std::string(what) + " need " + std::to_string(texels) + " texels; " +
                              context.deviceName() + " allows " + std::to_string(maxTexels) + " in a texel buffer");
        }
    };
    checkTexels(rig.displacements.size(), "the template displacements");
    checkTexels(rig.vertexTriangles.size(), "the vertex-triangle lists");
    checkTexels(std::uint64_t{FACSMAP_PLAYER_FRAME_VEC4S} * templateVertices_, "the template frame");
    if (std::uint64_t{kCornerTexels} * triangleCount_ > maxTexels) {
        throw VulkanError("Player: " + std::to_string(triangleCount_) + " binding triangles need " +
                          std::to_string(std::uint64_t{kCornerTexels} * triangleCount_) + " texels; " +
                          context.deviceName() + " allows " + std::to_string(maxTexels) + " in a texel buffer");
    }
}

// Chunks of whole 256-vertex granules (every record and output offset then stays aligned) that fit a binding and a
// texel buffer view; in each, the blocks of workgroupSize vertices that hold a moving vertex. Returns the blocks of
// all chunks, chunk after chunk (Chunk::listOffset says where each chunk's begin).
std::vector<std::uint32_t> Player::planChunks(const PlaybackRig& rig) {
    const std::uint32_t wg = options_.workgroupSize;
    vk::DeviceSize maxBinding = context_->maxStorageBufferRange();
    if (options_.maxBindingBytes > 0) {
        maxBinding = std::min(maxBinding, options_.maxBindingBytes);
    }
    const std::uint32_t granule = std::max<std::uint32_t>(wg, 256);
    const vk::DeviceSize perVertex = std::max<vk::DeviceSize>(kRecordBytes, vertexStride(options_.format));
    const std::uint32_t maxTexels = context_->limits().maxTexelBufferElements;
    const vk::DeviceSize fit =
        std::min<vk::DeviceSize>(maxBinding / perVertex, maxTexels / kRecordTexels) / granule * granule;
    if (fit == 0) {
        throw VulkanError("Player: a binding of " + std::to_string(maxBinding) + " bytes cannot hold " +
                          std::to_string(granule) + " dense vertices");
    }
    const auto chunkVertices = static_cast<std::uint32_t>(std::min<vk::DeviceSize>(fit, denseVertices_));
    std::vector<std::uint32_t> activeList;
    for (std::uint32_t first = 0; first < denseVertices_; first += chunkVertices) {
        Chunk chunk;
        chunk.firstVertex = first;
        chunk.vertices = std::min(chunkVertices, denseVertices_ - first);
        chunk.listOffset = static_cast<std::uint32_t>(activeList.size());
        const std::uint32_t blocks = (chunk.vertices + wg - 1) / wg;
        for (std::uint32_t b = 0; b < blocks; ++b) {
            const std::uint32_t begin = first + b * wg;
            const std::uint32_t end = std::min(begin + wg, first + chunk.vertices);
            for (std::uint32_t i = begin; i < end; ++i) {
                if (!rig.isStatic(i)) {
                    activeList.push_back(b);
                    activeVertices_ += end - begin;
                    break;
                }
            }
        }
        chunk.activeBlocks = static_cast<std::uint32_t>(activeList.size()) - chunk.listOffset;
        chunks_.push_back(chunk);
    }
    if (chunks_.size() > kMaxChunks) {
        throw VulkanError("Player: " + std::to_string(chunks_.size()) + " chunks of dense vertices; at most " +
                          std::to_string(kMaxChunks));
    }
    return activeList;
}

void Player::uploadRig(const PlaybackRig& rig, std::span<const std::uint32_t> activeBlockList) {
    rig_ = std::make_unique<RigBuffers>(*context_, rig, options_);
    StagingUploader uploader(*context_);
    uploader.write(rig_->restTemplate, 0, bytesOf(rig.restTemplate));
    if (!rig.displacements.empty()) uploader.write(rig_->displacements, 0, bytesOf(rig.displacements));
    uploader.write(rig_->triangles, 0, bytesOf(rig.triangles));
    uploader.write(rig_->vertexTriangleOffsets, 0, bytesOf(rig.vertexTriangleOffsets));
    if (!rig.vertexTriangles.empty()) uploader.write(rig_->vertexTriangles, 0, bytesOf(rig.vertexTriangles));
    uploader.write(rig_->shapeAuOffsets, 0, bytesOf(rig.shapeAuOffsets));
    if (!rig.shapeAus.empty()) uploader.write(rig_->shapeAus, 0, bytesOf(rig.shapeAus));
    if (!rig.shapeAuWeights.empty()) uploader.write(rig_->shapeAuWeights, 0, bytesOf(rig.shapeAuWeights));
    uploader.write(rig_->records, 0, bytesOf(paddedRecords(rig)));
    if (!activeBlockList.empty()) uploader.write(rig_->activeBlocks, 0, std::as_bytes(activeBlockList));
    uploader.write(rig_->restFrame, 0, bytesOf(restFrameOf(rig, options_.format)));
    uploader.flush();
    curves_.offsets.assign(std::size_t{auCount_} + 1, 0); // no curves: every AU at 0 until a recipe is set
}

void Player::createSlots() {
    const Context& context = *context_;
    const vk::DeviceSize outputBytes = vk::DeviceSize{vertexStride(options_.format)} * denseVertices_;
    translateVkErrors("creating the player's frame slots", [&] {
        for (std::uint32_t s = 0; s < ring_.size(); ++s) {
            auto slot =
                std::make_unique<Slot>(context, kFrameBytesPerVertex * templateVertices_,
                                       atLeastWord(kCornerBytes * triangleCount_), outputBytes, options_.readback);
            slot->blendSet = blend_.allocateSet();
            slot->normalsSet = normals_.allocateSet();
            slot->cornersSet = corners_.allocateSet();
            for (const Chunk& chunk : chunks_) {
                slot->mapSets.push_back(map_.allocateSet());
                slot->recordViews.push_back(texelView(context, rig_->records, vk::Format::eR32G32B32A32Uint,
                                                      kRecordBytes * chunk.firstVertex, kRecordBytes * chunk.vertices));
            }
            slot->activeBlocksView =
                texelView(context, rig_->activeBlocks, vk::Format::eR32Uint, 0, rig_->activeBlocks.size());
            slot->frame.fill(0);
            slot->curves = hostBuffer(context, FACSMAP_CURVE_FLOATS * sizeof(float));
            slot->curveOffsets = hostBuffer(context, sizeof(std::uint32_t) * (std::size_t{auCount_} + 1));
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
        return slots_[slot]->output.range(offset, bytes);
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
    const RigBuffers& rig = *rig_;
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
    normalViews[FACSMAP_NORMALS_TRIANGLES - FACSMAP_NORMALS_STORAGE_BUFFERS] = *rig.trianglesView;
    normalViews[FACSMAP_NORMALS_VERTEX_TRIANGLE_OFFSETS - FACSMAP_NORMALS_STORAGE_BUFFERS] =
        *rig.vertexTriangleOffsetsView;
    normalViews[FACSMAP_NORMALS_VERTEX_TRIANGLES - FACSMAP_NORMALS_STORAGE_BUFFERS] = *rig.vertexTrianglesView;
    normalViews[FACSMAP_NORMALS_POSITIONS - FACSMAP_NORMALS_STORAGE_BUFFERS] = *slot.frameView;
    normals_.updateTexelBuffers(*slot.normalsSet, normalViews);

    BufferRange corners[FACSMAP_CORNERS_STORAGE_BUFFERS];
    corners[FACSMAP_CORNERS_TRIANGLES] = whole(rig.triangles);
    corners[FACSMAP_CORNERS_CORNERS] = whole(slot.corners);
    corners_.updateSet(*slot.cornersSet, corners);
    const vk::BufferView cornerViews[FACSMAP_CORNERS_TEXEL_BUFFERS] = {*slot.frameView};
    corners_.updateTexelBuffers(*slot.cornersSet, cornerViews);

    for (std::size_t c = 0; c < chunks_.size(); ++c) {
        const Chunk& chunk = chunks_[c];
        BufferRange map[FACSMAP_MAP_STORAGE_BUFFERS];
        map[FACSMAP_MAP_OUTPUT] =
            outputRange(s, vk::DeviceSize{stride} * chunk.firstVertex, vk::DeviceSize{stride} * chunk.vertices);
        map_.updateSet(*slot.mapSets[c], map);
        // Texel bindings follow the storage buffers.
        vk::BufferView views[FACSMAP_MAP_TEXEL_BUFFERS];
        views[FACSMAP_MAP_RECORDS - FACSMAP_MAP_STORAGE_BUFFERS] = *slot.recordViews[c];
        views[FACSMAP_MAP_CORNERS - FACSMAP_MAP_STORAGE_BUFFERS] = *slot.cornersView;
        views[FACSMAP_MAP_ACTIVE_BLOCKS - FACSMAP_MAP_STORAGE_BUFFERS] = *slot.activeBlocksView;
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
        blend_.push(cmd, BlendPush{templateVertices_, auCount_, shapeCount_});
        blend_.dispatchInvocations(cmd, templateVertices_);
        computeToComputeBarrier(cmd);
        slot.timer.stop(cmd, 1);
        slot.timer.start(cmd, 2);
        normals_.bind(cmd);
        normals_.bindSet(cmd, *slot.normalsSet);
        normals_.push(cmd, NormalsPush{templateVertices_});
        normals_.dispatchInvocations(cmd, templateVertices_);
        computeToComputeBarrier(cmd);
        if (triangleCount_ > 0) {
            corners_.bind(cmd);
            corners_.bindSet(cmd, *slot.cornersSet);
            corners_.push(cmd, CornersPush{triangleCount_});
            corners_.dispatchInvocations(cmd, triangleCount_);
            computeToComputeBarrier(cmd);
        }
        slot.timer.stop(cmd, 2);
        slot.timer.start(cmd, 3);
        map_.bind(cmd);
        for (std::size_t c = 0; c < chunks_.size(); ++c) {
            const Chunk& chunk = chunks_[c];
            if (chunk.activeBlocks == 0) {
                continue;
            }
            map_.bindSet(cmd, *slot.mapSets[c]);
            map_.push(cmd, MapPush{chunk.vertices, chunk.listOffset, chunk.activeBlocks});
            const GroupGrid grid = map_.gridFor(chunk.activeBlocks);
            cmd.dispatch(grid.x, grid.y, 1);
        }
        if (slot.readbackBuffer) {
            computeToTransferBarrier(cmd);
            const vk::DeviceSize bytes = vk::DeviceSize{vertexStride(options_.format)} * denseVertices_;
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

void Player::copyRestFrameInto(vk::Buffer buffer, vk::DeviceSize offset) const {
    CommandRunner runner(*context_);
    translateVkErrors("initialising a player output", [&] {
        const vk::CommandBuffer cmd = runner.begin();
        cmd.copyBuffer(rig_->restFrame.handle(), buffer, vk::BufferCopy(0, offset, rig_->restFrame.size()));
        runner.submitAndWait();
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
    checkAgainst(recipe, auNames_);
    const std::vector<PackedCurve> packed = packRecipe(recipe, auNames_);
    setCurves(packed);
}

void Player::setCurves(std::span<const PackedCurve> curves) {
    curves_ = sortCurvesByAu(curves, auCount_);
    curveCount_ = static_cast<std::uint32_t>(curves_.curves.size() / FACSMAP_CURVE_FLOATS);
    ++curvesVersion_; // each slot takes them at its next submit or record
    mode_ = FACSMAP_BLEND_MODE_CURVES;
}

void Player::keepWeights(std::uint32_t mode, std::span<const float> weights, std::size_t expected, const char* what) {
    if (weights.size() != expected) {
        throw InvalidInput(std::string("Player::") + what + ": " + std::to_string(weights.size()) +
                           " weights for a rig of " + std::to_string(expected));
    }
    for (std::size_t k = 0; k < weights.size(); ++k) {
        if (!std::isfinite(weights[k])) {
            throw InvalidInput(std::string("Player::") + what + ": weight " + std::to_string(k) + " is not finite");
        }
    }
    weights_.assign(weights.begin(), weights.end());
    mode_ = mode;
}

void Player::setAuWeights(std::span<const float> weights) {
    keepWeights(FACSMAP_BLEND_MODE_AU_WEIGHTS, weights, auCount_, "setAuWeights");
}

void Player::setShapeWeights(std::span<const float> weights) {
    keepWeights(FACSMAP_BLEND_MODE_SHAPE_WEIGHTS, weights, shapeCount_, "setShapeWeights");
}

void Player::setWeights(std::span<const NamedWeight> weights) {
    ResolvedWeights resolved;
    try {
        resolved = resolveNamedWeights(auNames_, shapeNames_, weights);
    } catch (const InvalidInput& e) {
        throw InvalidInput(std::string("Player::setWeights: ") + e.what());
    }
    if (resolved.shapes) {
        setShapeWeights(resolved.weights);
    } else {
        setAuWeights(resolved.weights);
    }
}

void Player::setOutputs(std::span<const PlayerOutput> outputs) {
    if (!outputs.empty() && outputs.size() != slots_.size()) {
        throw InvalidInput("Player::setOutputs: " + std::to_string(outputs.size()) + " outputs for " +
                           std::to_string(slots_.size()) + " frames in flight");
    }
    const auto alignment = context_->limits().minStorageBufferOffsetAlignment;
    const vk::DeviceSize frameBytes = vk::DeviceSize{vertexStride(options_.format)} * denseVertices_;
    for (std::size_t k = 0; k < outputs.size(); ++k) {
        const PlayerOutput& o = outputs[k];
        if (!o.buffer || o.offset % alignment != 0) {
            throw InvalidInput("Player::setOutputs: a null buffer or an offset not a multiple of " +
                               std::to_string(alignment));
        }
        if (o.size != VK_WHOLE_SIZE && o.size < frameBytes) {
            throw InvalidInput("Player::setOutputs: output " + std::to_string(k) + " holds " + std::to_string(o.size) +
                               " bytes from offset " + std::to_string(o.offset) + "; a frame of " +
                               std::to_string(denseVertices_) + " vertices writes " + std::to_string(frameBytes));
        }
    }
    waitIdle();
    callerOutputs_.assign(outputs.begin(), outputs.end());
    for (const PlayerOutput& o : callerOutputs_) {
        copyRestFrameInto(o.buffer, o.offset);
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
    const std::uint32_t index = ring_.acquire();
    writeSlotParams(index, t);
    ring_.submit(index, sync);
    return PlayerFrame{index, t};
}

void Player::wait(const PlayerFrame& frame) const { ring_.wait(frame.slot); }

void Player::waitIdle() const { ring_.waitIdle(); }

double Player::gpuMilliseconds(const PlayerFrame& frame) const { return slots_.at(frame.slot)->timer.milliseconds(); }

PlayerStepTimes Player::stepMilliseconds(const PlayerFrame& frame) const {
    const GpuTimer& timer = slots_.at(frame.slot)->timer;
    return PlayerStepTimes{timer.milliseconds(1), timer.milliseconds(2), timer.milliseconds(3)};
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
        if (!callerOutputs_.empty()) {
            throw InvalidInput("Player::download: outputs are the caller's and the player has no readback");
        }
        copy.resize(slot.output.size());
        slot.output.read(0, copy);
        bytes = copy;
    }
    positions.resize(std::size_t{3} * denseVertices_);
    normals.resize(std::size_t{3} * denseVertices_);
    for (std::size_t i = 0; i < denseVertices_; ++i) {
        const std::byte* v = bytes.data() + std::size_t{stride} * i;
        std::memcpy(&positions[3 * i], v, 12);
        if (options_.format == PlayerVertexFormat::PositionNormalFloat) {
            std::memcpy(&normals[3 * i], v + 12, 12);
        } else {
            std::uint32_t packed;
            std::memcpy(&packed, v + 12, 4);
            unpackSnorm10(packed, normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]);
        }
    }
}

const DeviceBuffer& Player::output(std::uint32_t slot) const { return slots_.at(slot)->output; }

double Player::bytesPerFrame() const {
    const double n = templateVertices_;
    const double curves = 96.0 * curveCount_ + 4.0 * (auCount_ + 1) + 4.0 * (shapeCount_ + 1) + 8.0 * tableEntries_;
    const double blend = n * 12.0 + n * 12.0 * shapeCount_ + n * 16.0;
    const double normals =
        4.0 * (n + 1) + 12.0 * triangleCount_ /* CSR entries */ + 12.0 * triangleCount_ + 16.0 * n + 16.0 * n;
    const double corners = 12.0 * triangleCount_ + 32.0 * n + 80.0 * triangleCount_;
    const double map = static_cast<double>(activeVertices_) * (kRecordBytes + vertexStride(options_.format)) +
                       80.0 * triangleCount_ + 4.0 * (static_cast<double>(activeVertices_) / options_.workgroupSize);
    return curves + blend + normals + corners + map;
}

} // namespace facsmap
