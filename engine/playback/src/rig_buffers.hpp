#pragma once
// The device side of a RigAsset and the layout constants the Player and the Crowd share with it (engine/playback's
// own header: not installed, no host sees these types).

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/gpu_timer.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/rig/gpu_interface.h"

#include <vulkan/vulkan_raii.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

inline constexpr std::uint32_t kMaxAus = FACSMAP_PLAYER_MAX_AUS;
inline constexpr std::uint32_t kMaxShapes = FACSMAP_PLAYER_MAX_SHAPES;
// On the device a record is 3 words, one R32G32B32_UINT texel (gpu_interface.h), and c and w live in the rest table:
// the map step reads records, rests, triangles, template frame and the active-block list through uniform texel buffers,
// because lavapipe (Mesa 22.3) loads a storage buffer lane by lane with a branch per load instruction while it
// fetches texels for all lanes at once (bench playback map_ms); fewer, wider fetches win as well.
inline constexpr std::uint32_t kDeviceRecordWords = FACSMAP_DEVICE_RECORD_WORDS;
static_assert(kDeviceRecordWords == 3);
inline constexpr vk::DeviceSize kRecordBytes = vk::DeviceSize{4} * kDeviceRecordWords;
inline constexpr vk::DeviceSize kFrameBytesPerVertex = vk::DeviceSize{16} * FACSMAP_PLAYER_FRAME_VEC4S;
// Chunks are counted by planChunks; 4 M vertices need one, so 64 map descriptor sets per slot are ample.
inline constexpr std::uint32_t kMaxChunks = 64;

/// Whether the template displacements are viewed as R32G32B32_SFLOAT texels (a vertex a fetch) on this device, rather
/// than R32_SFLOAT ones (FACSMAP_SPEC_RGB_DISPLACEMENTS: the same floats, a third of the fetches).
static_assert(FACSMAP_SPEC_RGB_DISPLACEMENTS == 1, "ComputePipelineDesc::constants begin at constant 1");
inline bool rgbDisplacements(const Context& context) { return context.uniformTexels(vk::Format::eR32G32B32Sfloat); }
/// Whether the device records are viewed as R32G32B32_UINT texels (a record a fetch) rather than R32_UINT ones
/// (FACSMAP_SPEC_RGB_RECORDS: the same words, three fetches).
inline bool rgbRecords(const Context& context) { return context.uniformTexels(vk::Format::eR32G32B32Uint); }
/// The specialization constants of the map steps (player_map.glsl): FACSMAP_SPEC_RGB_RECORDS.
inline std::vector<std::uint32_t> mapConstants(const Context& context) { return {rgbRecords(context) ? 1u : 0u}; }
static_assert(FACSMAP_SPEC_RGB_RECORDS == 1, "ComputePipelineDesc::constants begin at constant 1");
/// The specialization constants of the blend steps (player_blend.comp, crowd_blend.comp): FACSMAP_SPEC_RGB_DISPLACEMENTS.
inline std::vector<std::uint32_t> blendConstants(const Context& context) {
    return {rgbDisplacements(context) ? 1u : 0u};
}

/// DeviceBuffer refuses 0 bytes; an empty table still gets one word so every binding is valid.
inline vk::DeviceSize atLeastWord(std::size_t bytes) { return std::max<vk::DeviceSize>(bytes, 4); }

/// A texel view of [offset, offset + bytes) of `buffer`.
/// @throws VulkanError on a failed Vulkan call.
vk::raii::BufferView texelView(const Context& context, const DeviceBuffer& buffer, vk::Format format,
                               vk::DeviceSize offset, vk::DeviceSize bytes);

/// A persistently mapped buffer the host writes and the device reads, zeroed (a slot's curves and parameters).
/// @throws VulkanError as DeviceBuffer.
std::unique_ptr<DeviceBuffer> hostBuffer(const Context& context, std::size_t bytes);

/// Refuses `weights` unless there are `expected` of them, all finite ("<what>: ..." in the message).
/// @throws InvalidInput.
void checkWeights(std::span<const float> weights, std::size_t expected, const std::string& what);

/// Refuses caller outputs (Player/Crowd::setOutputs) unless there is none or one per slot, each a buffer at an
/// offset that is a multiple of minStorageBufferOffsetAlignment with room for `frameBytes` (`frame` names them).
/// @throws InvalidInput naming `what`.
void checkCallerOutputs(const Context& context, std::span<const PlayerOutput> outputs, std::uint32_t slots,
                        vk::DeviceSize frameBytes, const char* what, const std::string& frame);

/// Positions and normals of frame bytes in `format` (PositionNormalCompact: positions in `box`), unpacked to 3
/// floats each.
void unpackVertices(std::span<const std::byte> bytes, PlayerVertexFormat format, const PositionBox& box,
                    std::vector<float>& positions, std::vector<float>& normals);

struct RigAsset::Buffers {
    Buffers(const Context& context, const PlaybackRig& rig, const RigAssetOptions& options, const Plan& plan);

    DeviceBuffer restTemplate;
    DeviceBuffer displacements;
    DeviceBuffer vertexTriangleOffsets;
    DeviceBuffer vertexTriangles;
    DeviceBuffer shapeAuOffsets;
    DeviceBuffer shapeAus;
    DeviceBuffer shapeAuWeights;
    DeviceBuffer records;      // kDeviceRecordWords per dense vertex (gpu_interface.h)
    DeviceBuffer activeBlocks; // an active block's index in its chunk, R32_UINT
    DeviceBuffer rests;        // the chunks' rest tables, (c, w) as R32G32B32A32_SFLOAT
    DeviceBuffer restGroups;   // the chunks' rest masks, R32G32_UINT
    DeviceBuffer restFrame;
    DeviceBuffer paddedTriangles; // a, b, c, 0: one R32G32B32A32_UINT texel a triangle (normals, map)
    // The gathers of the blend, normals and map steps, shared by every descriptor set that reads the asset.
    vk::raii::BufferView displacementsView;
    vk::raii::BufferView vertexTriangleOffsetsView;
    vk::raii::BufferView vertexTrianglesView;
    vk::raii::BufferView activeBlocksView;
    vk::raii::BufferView paddedTrianglesView;
    std::vector<vk::raii::BufferView> recordViews;    // one per chunk, R32G32B32_UINT (or R32_UINT)
    std::vector<vk::raii::BufferView> restViews;      // one per chunk, R32G32B32A32_SFLOAT
    std::vector<vk::raii::BufferView> restGroupViews; // one per chunk, R32G32_UINT
};

/// The rig's members of a map step's push block (FACSMAP_MAP_PUSH_MEMBERS): the offset step, and the position box
/// PositionNormalCompact quantises with (the other formats ignore it).
template <class MapPushBlock> void setAssetPush(MapPushBlock& push, const RigAsset& asset) {
    const PositionBox& box = asset.positionBox();
    push.offsetScale = asset.offsetScale();
    push.boxOriginX = box.origin[0];
    push.boxOriginY = box.origin[1];
    push.boxOriginZ = box.origin[2];
    push.boxScaleX = box.scale(0);
    push.boxScaleY = box.scale(1);
    push.boxScaleZ = box.scale(2);
}

/// The step times of a frame whose timer has the Player's and the Crowd's intervals (1 blend, 2 normals, 3 map).
inline PlayerStepTimes stepTimesOf(const GpuTimer& timer) {
    return PlayerStepTimes{timer.milliseconds(1), timer.milliseconds(2), timer.milliseconds(3)};
}

} // namespace facsmap
