#pragma once
/// @file
/// RigAsset: a playback rig on the device, uploaded once and never written again, so any number of Players and
/// Crowd instances on the same Context share it (std::shared_ptr<const RigAsset>). It holds the template (rest
/// positions, displacements, triangles and their CSR), the AU table, the dense binding records (4 words on the
/// device), the rest tables and their masks, the active-block list and the rest frame every output starts from; what
/// a frame writes (the blended template, the outputs) belongs to the Player or the Crowd that plays it.
///
/// Dense records are planned in chunks that fit one binding and one texel buffer view (1 chunk up to ~4 M dense
/// vertices on lavapipe); inside each, the blocks of workgroupSize vertices holding a moving vertex are listed, and
/// only those run (a scanned bust's still neck and back of the head are never touched after the rest frame).

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/rig/compact_vertex.hpp"

#include <vulkan/vulkan.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

enum class PlayerVertexFormat {
    PositionNormalPacked, ///< 16 bytes a vertex (facsmap/playback/player.hpp's file comment)
    PositionNormalFloat,  ///< 24 bytes a vertex
    /// 8 bytes a vertex: positions unorm16 over RigAsset::positionBox(), 16-bit octahedral normals
    /// (facsmap/rig/compact_vertex.hpp has the layout and the quantisation budget)
    PositionNormalCompact,
};

/// Bytes per dense vertex of a format.
std::uint32_t vertexStride(PlayerVertexFormat format);

/// GPU milliseconds of each of a Player's or a Crowd's frame's three steps (timestamps between the dispatches).
struct PlayerStepTimes {
    double blend = 0.0;   ///< curves, AU table and template blend
    double normals = 0.0; ///< template normals and the triangle-corner gather
    double map = 0.0;     ///< dense map (and the readback copy when enabled)
};

/// A caller-owned buffer range the player writes frames into (for a host renderer's vertex buffer). The buffer must
/// have been created on the player's device with STORAGE_BUFFER and TRANSFER_DST usage, hold
/// denseVertices * vertexStride(format) bytes from `offset`, and `offset` must be a multiple of the device's
/// minStorageBufferOffsetAlignment. It must outlive the player (or the next setOutputs).
struct PlayerOutput {
    vk::Buffer buffer;
    vk::DeviceSize offset = 0;
    /// Bytes of the range from `offset`, checked against what a frame writes; VK_WHOLE_SIZE: not told (unchecked:
    /// facsmap cannot see the buffer's size).
    vk::DeviceSize size = VK_WHOLE_SIZE;
};

/// What the upload depends on besides the rig: the rest frame's format and the block size of the active-block list.
struct RigAssetOptions {
    PlayerVertexFormat format = PlayerVertexFormat::PositionNormalPacked;
    std::uint32_t workgroupSize = 256; ///< divides 256 or is a multiple of it
    /// Largest binding, 0: the device's maxStorageBufferRange. Smaller values force chunking (tests).
    vk::DeviceSize maxBindingBytes = 0;
    /// Record the upload into the host's command buffer (facsmap/gpu/buffer.hpp) instead of submitting it and
    /// waiting; the host submits it before the first frame that plays the asset. Not kept after construction.
    RecordedUploads* uploads = nullptr;
};

/// Thread safety: immutable after construction; its const members may be called from any thread. The players and
/// crowds that use it keep it alive through their shared_ptr.
class RigAsset {
  public:
    /// A run of dense vertices the map step binds at once, its active blocks in the list, its rest table (the rest
    /// complements c and falloff weights w of playback_rig.hpp of its vertices in active blocks whose c is not 0 or
    /// whose w is not 1, then a zero texel) and the rest table's masks, one a group of 32 vertices (gpu_interface.h,
    /// FACSMAP_MAP_REST_GROUPS).
    struct Chunk {
        std::uint32_t firstVertex = 0;
        std::uint32_t vertices = 0;
        std::uint32_t listOffset = 0;
        std::uint32_t activeBlocks = 0;
        std::uint32_t firstRestTexel = 0;
        std::uint32_t restTexels = 0; ///< the trailing zero included
        std::uint32_t firstRestGroup = 0;
        std::uint32_t restGroups = 0;
    };
    /// What planChunks lays out, chunk after chunk, each table starting at a texel-offset alignment.
    struct Plan {
        std::vector<std::uint32_t> activeBlocks;
        std::vector<float> rests;              ///< (c, w) a texel
        std::vector<std::uint32_t> restGroups; ///< (mask, first rest texel) a texel
    };
    struct Buffers; ///< the device buffers (engine/playback's own header; not installed)

    /// Uploads `rig` (one staging flush, waited for; or recorded, options.uploads). The rig is not referenced
    /// afterwards.
    /// @throws InvalidInput on bad options, more than 256 AUs or 1024 shapes, or an empty rig; VulkanError when a
    ///         buffer exceeds maxStorageBufferRange where it cannot be chunked or a texel buffer
    ///         maxTexelBufferElements; OutOfDeviceMemory naming the rig when it does not fit.
    RigAsset(const Context& context, const PlaybackRig& rig, const RigAssetOptions& options = {});
    ~RigAsset();
    RigAsset(const RigAsset&) = delete;
    RigAsset& operator=(const RigAsset&) = delete;

    /// The same, shared.
    static std::shared_ptr<const RigAsset> create(const Context& context, const PlaybackRig& rig,
                                                  const RigAssetOptions& options = {});

    const Context& context() const { return *context_; }
    const RigAssetOptions& options() const { return options_; }
    std::uint32_t denseVertices() const { return denseVertices_; }
    std::uint32_t templateVertices() const { return templateVertices_; }
    std::uint32_t auCount() const { return static_cast<std::uint32_t>(auNames_.size()); }
    std::uint32_t shapeCount() const { return static_cast<std::uint32_t>(shapeNames_.size()); }
    std::uint32_t triangleCount() const { return triangleCount_; }
    /// Entries of the AU table (shape <- AU weights).
    std::uint32_t tableEntries() const { return tableEntries_; }
    const std::vector<std::string>& auNames() const { return auNames_; }
    const std::vector<std::string>& shapeNames() const { return shapeNames_; }
    std::span<const Chunk> chunks() const { return chunks_; }
    /// Dense vertices in the active blocks (the rest are still and skipped).
    std::uint64_t activeVertices() const { return activeVertices_; }
    /// Dense vertices in the active blocks that read a rest complement (the others' c is 0).
    std::uint64_t restVertices() const { return restVertices_; }
    /// Bytes of the PlaybackRig it was made from (PlaybackRig::bytes()).
    std::size_t rigBytes() const { return rigBytes_; }
    /// Device memory the asset holds, exactly: every allocation it keeps (Context::allocatedBytes before and after
    /// its buffers were made; staging not included).
    vk::DeviceSize deviceBytes() const { return deviceBytes_; }
    /// Device memory allocations it holds.
    std::size_t allocations() const { return allocations_; }
    const Buffers& buffers() const { return *buffers_; }
    /// The box PositionNormalCompact positions are quantised in (compact_vertex.hpp; every format has one, only the
    /// compact one uses it): a host decodes p = origin + q * extent / 65535.
    const PositionBox& positionBox() const { return positionBox_; }
    /// The step of the device records' snorm16 offsets (PlaybackRig::offsetScale).
    float offsetScale() const { return offsetScale_; }

  private:
    friend class Player; // builds its own asset when given a PlaybackRig, naming itself in an out-of-memory refusal
    RigAsset(const Context& context, const PlaybackRig& rig, const RigAssetOptions& options, bool nameOutOfMemory);
    void checkDeviceLimits(const PlaybackRig& rig) const;
    Plan planChunks(const PlaybackRig& rig);
    void upload(const PlaybackRig& rig, const Plan& plan);

    const Context* context_;
    RigAssetOptions options_;
    std::uint32_t denseVertices_;
    std::uint32_t templateVertices_;
    std::uint32_t triangleCount_;
    std::uint32_t tableEntries_;
    std::vector<std::string> auNames_;
    std::vector<std::string> shapeNames_;
    std::vector<Chunk> chunks_;
    std::uint64_t activeVertices_ = 0;
    std::uint64_t restVertices_ = 0;
    std::size_t rigBytes_;
    float offsetScale_;
    PositionBox positionBox_;
    vk::DeviceSize deviceBytes_ = 0;
    std::size_t allocations_ = 0;
    std::unique_ptr<Buffers> buffers_;
};

} // namespace facsmap
