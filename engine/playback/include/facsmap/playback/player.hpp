#pragma once
/// @file
/// Player: real-time playback of a rig on the GPU. Per frame, entirely on the device: every AU curve of the recipe is
/// evaluated at time t, AU weights become shape weights, the template displacements are blended, the template normals
/// recomputed, and every dense target vertex is mapped through its binding (facsmap/rig/playback_rig.hpp has the
/// formulas; facsmap/rig/frame_reference.hpp is the CPU reference of the same frame).
///
/// The map step reads records, triangles, the template frame and its block list through uniform texel buffers (lavapipe fetches
/// texels for all lanes at once but loads storage buffers lane by lane; dense records are chunked to fit both
/// maxStorageBufferRange and maxTexelBufferElements).
/// Three dispatches a frame (blend+curves, normals, map) in one command buffer recorded ONCE per
/// frame slot: what changes between frames (the time, or the host's weights, and the recipe's curves) goes through
/// small host-visible buffers of the slot, written when the slot is next submitted or recorded.
/// Frames in flight (framesInFlight slots, each with its own template buffer, output, fence and timestamps) let the
/// CPU prepare frame i+1 while the GPU runs frame i; nothing is allocated per frame.
///
/// Output vertex formats (all in the target's vertex order, tightly packed):
///  - PositionNormalPacked, 16 bytes: float x, y, z; normal as VK_FORMAT_A2B10G10R10_SNORM_PACK32 (x bits 0-9,
///    y 10-19, z 20-29, w = 0). A vertex buffer binding of stride 16 with attributes R32G32B32_SFLOAT at offset 0 and
///    A2B10G10R10_SNORM_PACK32 at offset 12 reads it directly.
///  - PositionNormalFloat, 24 bytes: float x, y, z, nx, ny, nz (R32G32B32_SFLOAT at offsets 0 and 12).
///  - PositionNormalCompact, 8 bytes: x, y, z as unorm16 over the asset's positionBox() and the normal as 16-bit
///    octahedral (facsmap/rig/compact_vertex.hpp: layout, decoding and the quantisation budget, 2.6 microns and
///    0.95 degrees at most on the ICT skin). An R16G16B16A16_UINT attribute at offset 0 reads it; the host's vertex
///    shader decodes p = origin + q * extent / 65535 and the normal. The offscreen renderer's compute rasteriser
///    draws it (RendererOptions::compactBox); its graphics pipeline does not.
/// Dense vertices with falloff weight 0 are never touched by a frame: their rest values are written once when an
/// output is attached (so a caller-provided buffer must not be overwritten by the caller between frames).

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/compute_pipeline.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/frame_ring.hpp"
#include "facsmap/gpu/gpu_timer.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/rig/gpu_interface.h"
#include "facsmap/rig/named_weights.hpp"
#include "facsmap/rig/playback_rig.hpp"
#include "facsmap/animation/recipe.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

struct PlayerOptions {
    std::uint32_t framesInFlight = 2; ///< 1 to 4 frame slots
    PlayerVertexFormat format = PlayerVertexFormat::PositionNormalPacked;
    /// Copy every frame into a host-visible buffer of its slot (frame()), e.g. to write files.
    bool readback = false;
    /// Allocate an output per slot (a vertex buffer, output()); false: none, for a host that writes frames into its
    /// own buffers: submit() and record() refuse until setOutputs gave them.
    bool engineOutputs = true;
    std::uint32_t workgroupSize = 256;
    /// Largest binding, 0: the device's maxStorageBufferRange. Smaller values force chunking (tests).
    vk::DeviceSize maxBindingBytes = 0;
    /// Record the initialisation's copies (the rig's upload when the player makes its own asset, the rest frame
    /// into engine outputs) into the host's command buffer (facsmap/gpu/buffer.hpp) instead of submitting them;
    /// the host submits it before the first frame. Not kept after construction.
    RecordedUploads* uploads = nullptr;
};

/// The asset options a player of these options plays (format, workgroup size, largest binding).
RigAssetOptions assetOptions(const PlayerOptions& options);

/// A submitted frame.
struct PlayerFrame {
    std::uint32_t slot = 0;
    double time = 0.0;
};

/// Thread safety: not thread-safe; one thread at a time calls a Player (and its Context's other objects). The
/// weight and recipe setters touch no Vulkan object, so a host may call them from its input thread only if it orders
/// them with its render thread's submit() / record() itself (e.g. under the same lock).
class Player {
  public:
    /// Uploads the rig, builds pipelines, descriptor sets and engine-owned outputs (initialised to the rest frame),
    /// and records each slot's command buffer. The rig is not referenced afterwards.
    /// @throws InvalidInput on bad options (framesInFlight outside 1..4, a rig with more than 256 AUs or 1024
    ///         shapes); VulkanError when a buffer exceeds maxStorageBufferRange where it cannot be chunked, when a
    ///         texel buffer exceeds maxTexelBufferElements, or on a failed allocation or Vulkan call.
    Player(const Context& context, const PlaybackRig& rig, const PlayerOptions& options = {});
    /// Plays a shared rig asset (facsmap/playback/rig_asset.hpp) on the asset's Context: nothing of the rig is
    /// uploaded again, the player adds only its frame slots (template frame, parameters, outputs).
    /// @throws InvalidInput on bad options or an asset uploaded for another format, workgroup size or largest
    ///         binding (assetOptions(options) must equal the asset's options); VulkanError.
    Player(std::shared_ptr<const RigAsset> asset, const PlayerOptions& options = {});
    ~Player();
    Player(const Player&) = delete;
    Player& operator=(const Player&) = delete;

    /// Plays `recipe` from the next submit() or record() on. No wait: the curves are kept on the host and written
    /// into a slot's own curve buffers when that slot is next submitted or recorded (growing them then, while the slot
    /// is idle); frames in flight keep theirs.
    /// @throws InvalidInput when the recipe is invalid or uses an AU the rig lacks; VulkanError.
    void setRecipe(const Recipe& recipe);
    /// Plays these curves (recipe.hpp's PackedCurve, AU index into the rig's AUs).
    /// @throws InvalidInput when a curve names an AU index out of range; VulkanError.
    void setCurves(std::span<const PackedCurve> curves);

    /// Drives the frames by weights instead of the recipe's curves, from the next submit() or record() on, until
    /// the next setRecipe/setCurves or weights: for a face tracker's live values. No wait: the weights are kept on the
    /// host and written into a slot's parameters when that slot is next submitted or recorded (frames already in
    /// flight keep theirs). Weights are clamped to [0, 1] on the device, as a recipe's AU weights are.
    /// setAuWeights: one weight per AU, in auNames() order; shapes follow through the rig's AU table.
    /// @throws InvalidInput on a count other than auNames().size() or a weight that is not finite.
    void setAuWeights(std::span<const float> weights);
    /// One weight per source shape, in shapeNames() order; the AU table is bypassed.
    /// @throws InvalidInput on a count other than the rig's shape count or a weight that is not finite.
    void setShapeWeights(std::span<const float> weights);
    /// Weights by name (facsmap/rig/named_weights.hpp): an AU of the rig ("AU12") or a shape of its source
    /// (ICT-FaceKit's ARKit-style "jawOpen", "mouthSmile_L"), all of one kind; names not listed weigh 0.
    /// @throws InvalidInput as resolveNamedWeights, prefixed "Player::setWeights: ".
    void setWeights(std::span<const NamedWeight> weights);

    /// Writes frames into caller buffers from now on, one per slot (outputs.size() == framesInFlight); the rest
    /// frame is copied into each at once (waiting for the frames in flight first). An empty span returns to
    /// engine-owned outputs. With `record`, a host command buffer in the recording state: the copies (and a
    /// transfer -> all-commands barrier) are recorded into it instead, with no wait and no submit; the host has no
    /// frame of this player in flight and submits `record` before the next one.
    /// @throws InvalidInput on a wrong count, a misaligned offset or a range smaller than a frame; VulkanError.
    void setOutputs(std::span<const PlayerOutput> outputs, vk::CommandBuffer record = {});

    /// Starts the frame at time t (seconds on the recipe's clock) in the next slot: waits for that slot's previous
    /// frame, writes t, submits. `signal`, if given, is signalled when the frame is done (for a host renderer).
    /// @throws InvalidInput with no outputs (engineOutputs false, no setOutputs); VulkanError on a failed submit.
    PlayerFrame submit(double t, vk::Semaphore signal = {});
    /// The same, waiting for and signalling the host's binary or timeline semaphores (SubmitSync,
    /// facsmap/gpu/frame_ring.hpp): e.g. wait for the host's draw of this slot's previous frame at value n, signal
    /// n + 1 when this one is written.
    /// @throws InvalidInput on mismatched lists or timeline values without the feature; VulkanError.
    PlayerFrame submit(double t, const SubmitSync& sync);
    /// Records the frame at time t into the host's command buffer `cmd` instead of submitting it: no queue submit, no
    /// fence, no wait. `cmd` is in the recording state, from a pool of the player's queue family, outside a render
    /// pass; `slot` (0 .. framesInFlight-1) picks the slot's template buffers, parameters and output, and t is
    /// written into the slot's parameters at once.
    /// Barrier contract: before record(), the host must have finished (its own fence) every earlier use of the slot:
    /// its last frame, and the host's reads of that slot's output (facsmap records nothing to order against them).
    /// After the frame's dispatches facsmap records one barrier: compute and transfer writes -> vertex attribute and
    /// vertex shader reads (on a family without graphics: -> all commands, memory reads), so a draw recorded next
    /// in `cmd` reads the new vertices. A host drawing on another queue family records the release (from
    /// queueFamily()) and acquire of the output buffer itself. Do not mix record() and submit() on one slot in
    /// flight. GPU times and frameBytes() of the returned frame work as for submit() once the host's submission
    /// finished.
    /// @throws InvalidInput on a slot out of range or no outputs (engineOutputs false, no setOutputs); DeviceLost
    ///         after a loss; VulkanError.
    PlayerFrame record(vk::CommandBuffer cmd, std::uint32_t slot, double t);
    /// Blocks until the frame has finished on the device.
    /// @throws VulkanError on a failed wait (device lost).
    void wait(const PlayerFrame& frame) const;
    /// Waits for every frame in flight.
    void waitIdle() const;

    /// GPU milliseconds of a finished frame (timestamps around all its steps).
    /// @throws VulkanError when the results are not available.
    double gpuMilliseconds(const PlayerFrame& frame) const;
    /// GPU milliseconds of each step of a finished frame.
    /// @throws VulkanError when the results are not available.
    PlayerStepTimes stepMilliseconds(const PlayerFrame& frame) const;
    /// The bytes of a finished frame (readback option): denseVertices * vertexStride bytes.
    /// @throws InvalidInput when the player was made without readback.
    std::span<const std::byte> frameBytes(const PlayerFrame& frame) const;
    /// Positions and normals of a finished frame, unpacked to 3 floats each (readback option, or a slow download
    /// of the slot's output otherwise; not for caller-provided outputs).
    /// @throws InvalidInput for caller-provided outputs without readback; VulkanError.
    void download(const PlayerFrame& frame, std::vector<float>& positions, std::vector<float>& normals) const;

    /// The engine-owned output of a slot (undefined while caller outputs are set).
    /// @throws InvalidInput when the player was made without engine outputs.
    const DeviceBuffer& output(std::uint32_t slot) const;

    std::uint32_t denseVertices() const { return asset_->denseVertices(); }
    std::uint32_t templateVertices() const { return asset_->templateVertices(); }
    /// The rig's AUs; PackedCurve::au indexes them.
    const std::vector<std::string>& auNames() const { return asset_->auNames(); }
    /// The source's shapes (setShapeWeights order).
    const std::vector<std::string>& shapeNames() const { return asset_->shapeNames(); }
    std::uint32_t framesInFlight() const { return ring_.size(); }
    PlayerVertexFormat format() const { return options_.format; }
    std::uint32_t chunkCount() const { return static_cast<std::uint32_t>(asset_->chunks().size()); }
    /// Dense vertices in blocks the map step runs over (the rest are still and skipped).
    std::uint64_t activeVertices() const { return asset_->activeVertices(); }
    /// The rig on the device (shared with every player and crowd made from the same asset).
    const std::shared_ptr<const RigAsset>& asset() const { return asset_; }
    /// Bytes a frame reads and writes at least once (compulsory traffic): curves and tables, the template blend
    /// (rest + displacements + frame), normals (CSR, triangles, frame), the map (12-byte device records and output
    /// of active blocks, the 16-byte rest complements of the vertices that have one and a rest mask a group of 32, the
    /// block list, the triangles and the template frame its corners are gathered from).
    /// Gathers that hit a cache again are not counted.
    double bytesPerFrame() const;
    /// Bytes of the rig as uploaded (what a player keeps resident besides its outputs).
    std::size_t rigBytes() const { return asset_->rigBytes(); }

  private:
    struct Slot;
    // The push-constant blocks of the four steps (gpu_interface.h).
    struct BlendPush {
        FACSMAP_BLEND_PUSH_MEMBERS
    };
    struct NormalsPush {
        FACSMAP_NORMALS_PUSH_MEMBERS
    };
    struct MapPush {
        FACSMAP_MAP_PUSH_MEMBERS
    };

    Player(std::shared_ptr<const RigAsset> asset, const PlayerOptions& options, int); // the constructors' common part
    void createSlots();

    /// Brings slot `index`'s curve buffers to the latest curves (the slot is idle).
    void syncSlotCurves(std::uint32_t index);
    void updateDescriptorSets();
    void updateSlotSets(std::uint32_t slot);
    void recordAll();
    void recordSlot(std::uint32_t index);
    void recordFrame(vk::CommandBuffer cmd, std::uint32_t index) const;
    /// Writes the frame's time, what drives it and its weights into the parameter buffer of slot `slot`.
    void writeSlotParams(std::uint32_t slot, double t);
    bool hasOutputs() const;
    void checkOutputs(const char* what) const;
    void keepWeights(std::uint32_t mode, std::span<const float> weights, std::size_t expected, const char* what);
    /// Copies the rest frame into [offset, ...) of `buffer`: recorded into `record` when given, else submitted.
    void copyRestFrameInto(vk::Buffer buffer, vk::DeviceSize offset, vk::CommandBuffer record = {}) const;
    BufferRange outputRange(std::uint32_t slot, vk::DeviceSize offset, vk::DeviceSize bytes) const;

    const Context* context_;
    PlayerOptions options_;
    std::shared_ptr<const RigAsset> asset_;
    std::uint32_t mode_ = FACSMAP_BLEND_MODE_CURVES; // what drives the next frames
    std::vector<float> weights_;                     // their weights in weights modes (AU or shape order)
    std::uint32_t curveCount_ = 0;

    PlaybackCurves curves_;           // the latest recipe's curves, sorted by AU
    std::uint64_t curvesVersion_ = 0; // bumped by every setRecipe / setCurves

    ComputePipeline<BlendPush> blend_;
    ComputePipeline<NormalsPush> normals_;
    ComputePipeline<MapPush> map_;

    FrameRing ring_;
    std::vector<std::unique_ptr<Slot>> slots_; ///< what each slot of ring_ owns besides its command buffer and fence
    std::vector<PlayerOutput> callerOutputs_;
};

} // namespace facsmap
