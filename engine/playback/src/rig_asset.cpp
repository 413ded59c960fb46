#include "facsmap/playback/rig_asset.hpp"

#include "rig_buffers.hpp"

#include "facsmap/gpu/device_memory.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <optional>
#include <string>
#include <type_traits>

namespace facsmap {
namespace {

// The device records (gpu_interface.h) of the host records: barycentrics, rest normal and triangle, triangle and the
// offset's snorm16 step (the host's offset is a whole number of steps already: exact). w and c go to the rest tables.
std::vector<std::uint32_t> deviceRecords(const PlaybackRig& rig) {
    std::vector<std::uint32_t> device(std::size_t{kDeviceRecordWords} * rig.denseVertices);
    for (std::size_t i = 0; i < rig.denseVertices; ++i) {
        const std::uint32_t* r = rig.records.data() + kPlaybackRecordWords * i;
        std::uint32_t* o = device.data() + kDeviceRecordWords * i;
        const std::uint32_t triangle = FACSMAP_RECORD_TRIANGLE(r[FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD]);
        o[FACSMAP_DEVICE_RECORD_BARYCENTRIC_WORD] = r[FACSMAP_RECORD_BARYCENTRIC_WORD];
        o[FACSMAP_DEVICE_RECORD_REST_NORMAL_WORD] =
            FACSMAP_DEVICE_PACK_NORMAL_TRIANGLE(r[FACSMAP_RECORD_REST_NORMAL_WORD], triangle);
        o[FACSMAP_DEVICE_RECORD_TRIANGLE_OFFSET_WORD] = FACSMAP_DEVICE_PACK_TRIANGLE_OFFSET(
            triangle, static_cast<std::uint32_t>(
                          quantiseOffset(std::bit_cast<float>(r[FACSMAP_RECORD_OFFSET_WORD]), rig.offsetScale)));
    }
    return device;
}

// The three words of dense vertex i's rest complement c in its host record.
const std::uint32_t* restWords(const PlaybackRig& rig, std::uint32_t i) {
    return rig.records.data() + std::size_t{kPlaybackRecordWords} * i + FACSMAP_RECORD_REST_WORD;
}

// Dense vertex i's falloff weight, as the CPU reference decodes it.
float weightOf(const PlaybackRig& rig, std::uint32_t i) {
    return FACSMAP_RECORD_WEIGHT(
        rig.records[std::size_t{kPlaybackRecordWords} * i + FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD]);
}

// Whether dense vertex i's c is not (+0, +0, +0) or its w not 1: it then has a texel (c, w) in its chunk's rest table.
bool hasRest(const PlaybackRig& rig, std::uint32_t i) {
    const std::uint32_t* c = restWords(rig, i);
    return (c[0] | c[1] | c[2]) != 0u || weightOf(rig, i) != 1.0f;
}

// `gathered`: also read through a uniform texel buffer (the gathers of the blend, normals and map steps).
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

// The rest frame: what the map step would write for a still vertex (p = c, n = normalize(cn)), so a still vertex
// reads the same whether or not its block runs.
std::vector<std::uint32_t> restFrameOf(const PlaybackRig& rig, PlayerVertexFormat format, const PositionBox& box) {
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
        if (format == PlayerVertexFormat::PositionNormalCompact) {
            float c[3];
            std::memcpy(c, r + FACSMAP_RECORD_REST_WORD, sizeof c);
            packCompactVertex(c, n, box, o);
            continue;
        }
        std::copy_n(r + FACSMAP_RECORD_REST_WORD, 3, o);
        if (format == PlayerVertexFormat::PositionNormalFloat) {
            std::memcpy(o + 3, n, sizeof n);
        } else {
            o[3] = packSnorm10(n[0], n[1], n[2]);
        }
    }
    return rest;
}

const RigAssetOptions& checkedOptions(const RigAssetOptions& options, const PlaybackRig& rig, const Context& context) {
    if (options.uploads != nullptr && &options.uploads->context() != &context) {
        throw InvalidInput("RigAsset: the recorded uploads belong to another Context");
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

vk::raii::BufferView wholeView(const Context& context, const DeviceBuffer& buffer, vk::Format format) {
    return texelView(context, buffer, format, 0, buffer.size());
}

} // namespace

std::uint32_t vertexStride(PlayerVertexFormat format) {
    switch (format) {
    case PlayerVertexFormat::PositionNormalFloat:
        return 4u * FACSMAP_FLOAT_VERTEX_WORDS;
    case PlayerVertexFormat::PositionNormalCompact:
        return 4u * FACSMAP_COMPACT_VERTEX_WORDS;
    case PlayerVertexFormat::PositionNormalPacked:
        break;
    }
    return 4u * FACSMAP_PACKED_VERTEX_WORDS;
}

vk::raii::BufferView texelView(const Context& context, const DeviceBuffer& buffer, vk::Format format,
                               vk::DeviceSize offset, vk::DeviceSize bytes) {
    return translateVkErrors("creating a texel buffer view", [&] {
        return vk::raii::BufferView(context.device(),
                                    vk::BufferViewCreateInfo({}, buffer.handle(), format, offset, bytes),
                                    context.allocator());
    });
}

std::unique_ptr<DeviceBuffer> hostBuffer(const Context& context, std::size_t bytes) {
    auto buffer = std::make_unique<DeviceBuffer>(context, bytes, MemoryPlacement::HostStaging);
    std::memset(buffer->mapped(), 0, bytes);
    return buffer;
}

void checkWeights(std::span<const float> weights, std::size_t expected, const std::string& what) {
    if (weights.size() != expected) {
        throw InvalidInput(what + ": " + std::to_string(weights.size()) + " weights for a rig of " +
                           std::to_string(expected));
    }
    for (std::size_t k = 0; k < weights.size(); ++k) {
        if (!std::isfinite(weights[k])) {
            throw InvalidInput(what + ": weight " + std::to_string(k) + " is not finite");
        }
    }
}

void checkCallerOutputs(const Context& context, std::span<const PlayerOutput> outputs, std::uint32_t slots,
                        vk::DeviceSize frameBytes, const char* what, const std::string& frame) {
    if (!outputs.empty() && outputs.size() != slots) {
        throw InvalidInput(std::string(what) + ": " + std::to_string(outputs.size()) + " outputs for " +
                           std::to_string(slots) + " frames in flight");
    }
    const auto alignment = context.limits().minStorageBufferOffsetAlignment;
    for (std::size_t k = 0; k < outputs.size(); ++k) {
        const PlayerOutput& o = outputs[k];
        if (!o.buffer || o.offset % alignment != 0) {
            throw InvalidInput(std::string(what) + ": a null buffer or an offset not a multiple of " +
                               std::to_string(alignment));
        }
        if (o.size != VK_WHOLE_SIZE && o.size < frameBytes) {
            throw InvalidInput(std::string(what) + ": output " + std::to_string(k) + " holds " +
                               std::to_string(o.size) + " bytes from offset " + std::to_string(o.offset) + "; " +
                               frame + " writes " + std::to_string(frameBytes));
        }
    }
}

void unpackVertices(std::span<const std::byte> bytes, PlayerVertexFormat format, const PositionBox& box,
                    std::vector<float>& positions, std::vector<float>& normals) {
    const std::uint32_t stride = vertexStride(format);
    const std::size_t count = bytes.size() / stride;
    positions.resize(3 * count);
    normals.resize(3 * count);
    for (std::size_t i = 0; i < count; ++i) {
        const std::byte* v = bytes.data() + std::size_t{stride} * i;
        if (format == PlayerVertexFormat::PositionNormalCompact) {
            std::uint32_t words[FACSMAP_COMPACT_VERTEX_WORDS];
            std::memcpy(words, v, sizeof words);
            unpackCompactVertex(words, box, &positions[3 * i], &normals[3 * i]);
            continue;
        }
        std::memcpy(&positions[3 * i], v, 12);
        if (format == PlayerVertexFormat::PositionNormalFloat) {
            std::memcpy(&normals[3 * i], v + 12, 12);
        } else {
            std::uint32_t packed;
            std::memcpy(&packed, v + 12, 4);
            unpackSnorm10(packed, normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]);
        }
    }
}

RigAsset::Buffers::Buffers(const Context& context, const PlaybackRig& rig, const RigAssetOptions& options,
                           const Plan& plan)
    : restTemplate(storageFor(context, rig.restTemplate)),
      // At least one RGB texel, so the view is valid for a rig without shapes.
      displacements(context, std::max<vk::DeviceSize>(12, sizeof(float) * rig.displacements.size()),
                    MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
      vertexTriangleOffsets(storageFor(context, rig.vertexTriangleOffsets, true)),
      vertexTriangles(storageFor(context, rig.vertexTriangles, true)),
      shapeAuOffsets(storageFor(context, rig.shapeAuOffsets)), shapeAus(storageFor(context, rig.shapeAus)),
      shapeAuWeights(storageFor(context, rig.shapeAuWeights)),
      records(context, kRecordBytes * rig.denseVertices, MemoryPlacement::DeviceLocal,
              vk::BufferUsageFlagBits::eUniformTexelBuffer),
      activeBlocks(context,
                   atLeastWord(sizeof(std::uint32_t) *
                               ((std::size_t{rig.denseVertices} + options.workgroupSize - 1) / options.workgroupSize)),
                   MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
      rests(context, sizeof(float) * plan.rests.size(), MemoryPlacement::DeviceLocal,
            vk::BufferUsageFlagBits::eUniformTexelBuffer),
      restGroups(context, sizeof(std::uint32_t) * plan.restGroups.size(), MemoryPlacement::DeviceLocal,
                 vk::BufferUsageFlagBits::eUniformTexelBuffer),
      restFrame(context, vk::DeviceSize{vertexStride(options.format)} * rig.denseVertices),
      paddedTriangles(context, atLeastWord(sizeof(std::uint32_t) * 4 * (rig.triangles.size() / 3)),
                      MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eUniformTexelBuffer),
      displacementsView(texelView(context, displacements,
                                  rgbDisplacements(context) ? vk::Format::eR32G32B32Sfloat : vk::Format::eR32Sfloat, 0,
                                  displacements.size() / 12 * 12)),
      vertexTriangleOffsetsView(wholeView(context, vertexTriangleOffsets, vk::Format::eR32Uint)),
      vertexTrianglesView(wholeView(context, vertexTriangles, vk::Format::eR32Uint)),
      activeBlocksView(wholeView(context, activeBlocks, vk::Format::eR32Uint)),
      paddedTrianglesView(texelView(context, paddedTriangles, vk::Format::eR32G32B32A32Uint, 0,
                                    std::max<vk::DeviceSize>(16, paddedTriangles.size() / 16 * 16))) {}

RigAsset::RigAsset(const Context& context, const PlaybackRig& rig, const RigAssetOptions& options)
    : RigAsset(context, rig, options, true) {}

RigAsset::RigAsset(const Context& context, const PlaybackRig& rig, const RigAssetOptions& options,
                   bool nameOutOfMemory) try
    : context_(&context), options_(checkedOptions(options, rig, context)), denseVertices_(rig.denseVertices),
      templateVertices_(rig.templateVertices), triangleCount_(static_cast<std::uint32_t>(rig.triangles.size() / 3)),
      tableEntries_(static_cast<std::uint32_t>(rig.shapeAus.size())), auNames_(rig.auNames),
      shapeNames_(rig.shapeNames), rigBytes_(rig.bytes()), offsetScale_(rig.offsetScale),
      positionBox_(facsmap::positionBox(rig)) {
    checkDeviceLimits(rig);
    upload(rig, planChunks(rig));
    options_.uploads = nullptr; // the host's, not kept
} catch (const OutOfDeviceMemory& e) {
    if (!nameOutOfMemory) {
        throw;
    }
    throw OutOfDeviceMemory("the rig asset of a rig of " + std::to_string(rig.denseVertices) + " dense and " +
                                std::to_string(rig.templateVertices) + " template vertices (" +
                                formatBytes(rig.bytes()) + ") does not fit: " + e.what(),
                            e.result());
}

RigAsset::~RigAsset() = default;

std::shared_ptr<const RigAsset> RigAsset::create(const Context& context, const PlaybackRig& rig,
                                                 const RigAssetOptions& options) {
    return std::make_shared<const RigAsset>(context, rig, options);
}

void RigAsset::checkDeviceLimits(const PlaybackRig& rig) const {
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
    checkTexels(rig.displacements.size() / (rgbDisplacements(context) ? 3 : 1), "the template displacements");
    checkTexels(rig.vertexTriangles.size(), "the vertex-triangle lists");
    checkTexels(std::uint64_t{FACSMAP_PLAYER_FRAME_VEC4S} * templateVertices_, "the template frame");
    checkTexels(triangleCount_, "the binding triangles");
}

// Chunks of whole 256-vertex granules (every record and output offset then stays aligned) that fit a binding and a
// texel buffer view; in each, the blocks of workgroupSize vertices that hold a moving vertex, the rest table of their
// vertices with c other than 0 or w other than 1 and its masks (a group of FACSMAP_REST_GROUP vertices a texel). Returns them for all
// chunks, chunk after chunk (Chunk::listOffset, firstRestTexel and firstRestGroup say where each chunk's begin).
RigAsset::Plan RigAsset::planChunks(const PlaybackRig& rig) {
    const std::uint32_t wg = options_.workgroupSize;
    vk::DeviceSize maxBinding = context_->maxStorageBufferRange();
    if (options_.maxBindingBytes > 0) {
        maxBinding = std::min(maxBinding, options_.maxBindingBytes);
    }
    const std::uint32_t granule = std::max<std::uint32_t>(wg, 256);
    const vk::DeviceSize perVertex = std::max<vk::DeviceSize>(kRecordBytes, vertexStride(options_.format));
    const std::uint32_t maxTexels = context_->limits().maxTexelBufferElements;
    // A chunk's rest table holds at most its vertices, a zero texel and the alignment padding; its records are one
    // texel a vertex, or three.
    const vk::DeviceSize texelFit =
        maxTexels > granule ? (maxTexels - granule) / (rgbRecords(*context_) ? 1 : kDeviceRecordWords) : 0;
    const vk::DeviceSize alignment = std::max<vk::DeviceSize>(16, context_->limits().minTexelBufferOffsetAlignment);
    // Each chunk's tables start at a texel-buffer offset the device accepts.
    const auto pad = [&](auto& table) {
        using Word = typename std::decay_t<decltype(table)>::value_type;
        const std::size_t words = alignment / sizeof(Word);
        table.resize((table.size() + words - 1) / words * words, Word{0});
    };
    const vk::DeviceSize fit = std::min<vk::DeviceSize>(maxBinding / perVertex, texelFit) / granule * granule;
    if (fit == 0) {
        throw VulkanError("Player: a binding of " + std::to_string(maxBinding) + " bytes cannot hold " +
                          std::to_string(granule) + " dense vertices");
    }
    const auto chunkVertices = static_cast<std::uint32_t>(std::min<vk::DeviceSize>(fit, denseVertices_));
    Plan plan;
    for (std::uint32_t first = 0; first < denseVertices_; first += chunkVertices) {
        Chunk chunk;
        chunk.firstVertex = first;
        chunk.vertices = std::min(chunkVertices, denseVertices_ - first);
        chunk.listOffset = static_cast<std::uint32_t>(plan.activeBlocks.size());
        chunk.firstRestTexel = static_cast<std::uint32_t>(plan.rests.size() / 4);
        chunk.firstRestGroup = static_cast<std::uint32_t>(plan.restGroups.size() / 2);
        chunk.restGroups = (chunk.vertices + FACSMAP_REST_GROUP - 1) / FACSMAP_REST_GROUP;
        plan.restGroups.resize(plan.restGroups.size() + std::size_t{2} * chunk.restGroups, 0u);
        std::uint32_t* groups = plan.restGroups.data() + std::size_t{2} * chunk.firstRestGroup;
        std::uint32_t restsOfChunk = 0;
        std::uint32_t currentGroup = ~0u;
        const std::uint32_t blocks = (chunk.vertices + wg - 1) / wg;
        for (std::uint32_t b = 0; b < blocks; ++b) {
            const std::uint32_t begin = first + b * wg;
            const std::uint32_t end = std::min(begin + wg, first + chunk.vertices);
            bool active = false;
            for (std::uint32_t i = begin; i < end && !active; ++i) {
                active = !rig.isStatic(i);
            }
            if (!active) {
                continue; // a still block is never read: its vertices need no rest texels
            }
            activeVertices_ += end - begin;
            plan.activeBlocks.push_back(b);
            // Vertices come in order, so a group's rest texels are consecutive; a group may span blocks (workgroups
            // under 32), and one of them may be still: it has no bits then.
            for (std::uint32_t i = begin; i < end; ++i) {
                const std::uint32_t local = i - first;
                std::uint32_t* group = groups + std::size_t{2} * (local / FACSMAP_REST_GROUP);
                if (local / FACSMAP_REST_GROUP != currentGroup) {
                    currentGroup = local / FACSMAP_REST_GROUP;
                    group[1] = restsOfChunk;
                }
                if (!hasRest(rig, i)) {
                    continue;
                }
                group[0] |= 1u << (local % FACSMAP_REST_GROUP);
                const std::uint32_t* c = restWords(rig, i);
                plan.rests.insert(plan.rests.end(), {std::bit_cast<float>(c[0]), std::bit_cast<float>(c[1]),
                                                     std::bit_cast<float>(c[2]), weightOf(rig, i)});
                ++restsOfChunk;
                ++restVertices_;
            }
        }
        plan.rests.insert(plan.rests.end(), 4, 0.0f); // the trailing zero texel
        chunk.restTexels = restsOfChunk + 1;
        pad(plan.rests);
        pad(plan.restGroups);
        chunk.activeBlocks = static_cast<std::uint32_t>(plan.activeBlocks.size()) - chunk.listOffset;
        chunks_.push_back(chunk);
    }
    if (chunks_.size() > kMaxChunks) {
        throw VulkanError("Player: " + std::to_string(chunks_.size()) + " chunks of dense vertices; at most " +
                          std::to_string(kMaxChunks));
    }
    return plan;
}

void RigAsset::upload(const PlaybackRig& rig, const Plan& plan) {
    const vk::DeviceSize bytesBefore = context_->allocatedBytes();
    const std::size_t allocationsBefore = context_->allocationCount();
    buffers_ = std::make_unique<Buffers>(*context_, rig, options_, plan);
    deviceBytes_ = context_->allocatedBytes() - bytesBefore; // what the asset keeps; the staging comes after
    allocations_ = context_->allocationCount() - allocationsBefore;
    Buffers& b = *buffers_;
    for (const Chunk& chunk : chunks_) {
        b.recordViews.push_back(texelView(*context_, b.records,
                                          rgbRecords(*context_) ? vk::Format::eR32G32B32Uint : vk::Format::eR32Uint,
                                          kRecordBytes * chunk.firstVertex, kRecordBytes * chunk.vertices));
        b.restViews.push_back(texelView(*context_, b.rests, vk::Format::eR32G32B32A32Sfloat,
                                        vk::DeviceSize{16} * chunk.firstRestTexel,
                                        vk::DeviceSize{16} * chunk.restTexels));
        b.restGroupViews.push_back(texelView(*context_, b.restGroups, vk::Format::eR32G32Uint,
                                             vk::DeviceSize{8} * chunk.firstRestGroup,
                                             vk::DeviceSize{8} * chunk.restGroups));
    }
    std::optional<StagingUploader> uploads;
    if (options_.uploads != nullptr) {
        uploads.emplace(*options_.uploads);
    } else {
        uploads.emplace(*context_);
    }
    StagingUploader& uploader = *uploads;
    uploader.write(b.restTemplate, 0, bytesOf(rig.restTemplate));
    if (!rig.displacements.empty()) uploader.write(b.displacements, 0, bytesOf(rig.displacements));
    uploader.write(b.vertexTriangleOffsets, 0, bytesOf(rig.vertexTriangleOffsets));
    if (!rig.vertexTriangles.empty()) uploader.write(b.vertexTriangles, 0, bytesOf(rig.vertexTriangles));
    uploader.write(b.shapeAuOffsets, 0, bytesOf(rig.shapeAuOffsets));
    if (!rig.shapeAus.empty()) uploader.write(b.shapeAus, 0, bytesOf(rig.shapeAus));
    if (!rig.shapeAuWeights.empty()) uploader.write(b.shapeAuWeights, 0, bytesOf(rig.shapeAuWeights));
    uploader.write(b.records, 0, bytesOf(deviceRecords(rig)));
    if (!plan.activeBlocks.empty()) uploader.write(b.activeBlocks, 0, bytesOf(plan.activeBlocks));
    uploader.write(b.rests, 0, bytesOf(plan.rests));
    uploader.write(b.restGroups, 0, bytesOf(plan.restGroups));
    uploader.write(b.restFrame, 0, bytesOf(restFrameOf(rig, options_.format, positionBox_)));
    if (!rig.triangles.empty()) {
        std::vector<std::uint32_t> padded(4 * (rig.triangles.size() / 3), 0u);
        for (std::size_t t = 0; t < rig.triangles.size() / 3; ++t) {
            std::copy_n(rig.triangles.data() + 3 * t, 3, padded.data() + 4 * t);
        }
        uploader.write(b.paddedTriangles, 0, bytesOf(padded));
    }
    uploader.flush();
}

} // namespace facsmap
