#pragma once
/// @file
/// Crowd: many faces played in one batch. Each instance is a shared RigAsset (facsmap/playback/rig_asset.hpp) with
/// its own time, recipe or live weights and its own output range; a frame of the whole crowd is a fixed number of
/// dispatches whatever the number of instances: per rig (instances of one asset form a group) one weights, one blend
/// and one normals dispatch over all its instances (workgroup z = instance), and one map dispatch for up to four
/// bands of instances whose outputs fit one binding each (maxStorageBufferRange; 128 MiB on lavapipe holds 8 M packed
/// vertices, so one map dispatch up to 4 x 83 instances of 100k vertices). One set of pipelines per crowd, one
/// parameter buffer, one curve buffer and one output per slot, one template scratch per rig group: the number of
/// device allocations does not depend on the number of instances.
///
/// Per instance the device holds its parameters (4,112 bytes a slot), its curve offsets, its template frame
/// (32 bytes a template vertex, one copy for all slots: every crowd frame starts with a barrier after the previous
/// one's compute work on the same queue, so frames in flight never overlap on the scratch) and its outputs. The map
/// step gathers the triangle corners from the instance's template frame as the Player's does from its own, so a crowd
/// instance's output is bit-identical to a Player's of the same rig and time (tests).
///
/// Outputs: one buffer range per slot holds every instance's frame, at outputOffset(instance) (instances of one rig
/// are adjacent, each range starting at a multiple of minStorageBufferOffsetAlignment and of the vertex stride), in
/// the format of the crowd's options (player.hpp's vertex formats).

#include "facsmap/animation/recipe.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/frame_ring.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/playback/rig_asset.hpp"
#include "facsmap/rig/named_weights.hpp"

#include <vulkan/vulkan.hpp>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

class DeviceBuffer;

struct CrowdOptions {
    std::uint32_t framesInFlight = 2; ///< 1 to 4 frame slots
    PlayerVertexFormat format = PlayerVertexFormat::PositionNormalPacked;
    std::uint32_t workgroupSize = 256;
    /// Allocate an output per slot (a vertex buffer, output()); false: none, and frames are refused until the host
    /// gives its own with setOutputs.
    bool engineOutputs = true;
    /// Largest output binding, 0: the device's maxStorageBufferRange. Smaller values force bands (tests).
    vk::DeviceSize maxBindingBytes = 0;
    /// Record the rest frames' copies into engine outputs into the host's command buffer instead of submitting them
    /// (facsmap/gpu/buffer.hpp); not kept after construction.
    RecordedUploads* uploads = nullptr;
};

/// Thread safety: as the Player (one thread at a time; the setters touch no Vulkan object).
class Crowd {
  public:
    /// One instance per entry of `instances` (an asset may appear any number of times; all on the same Context,
    /// uploaded with the crowd's format and workgroup size and in one chunk). Engine-owned outputs start at the rest
    /// frame; every instance plays no recipe (the rest frame) until told otherwise.
    /// @throws InvalidInput on no instances, a null asset, an asset of another Context, format or workgroup size,
    ///         a chunked asset (more dense vertices than one binding holds), or bad options; VulkanError;
    ///         OutOfDeviceMemory naming the crowd.
    Crowd(std::span<const std::shared_ptr<const RigAsset>> instances, const CrowdOptions& options = {});
    ~Crowd();
    Crowd(const Crowd&) = delete;
    Crowd& operator=(const Crowd&) = delete;

    std::uint32_t instanceCount() const { return static_cast<std::uint32_t>(instances_.size()); }
    const RigAsset& asset(std::uint32_t instance) const;

    /// The instance's time (seconds on its recipe's clock) for the frames recorded or submitted from now on.
    /// @throws InvalidInput on an instance out of range or a time that is not finite.
    void setTime(std::uint32_t instance, double t);
    /// Every instance's time at once (times.size() == instanceCount()).
    /// @throws InvalidInput on a wrong count or a time that is not finite.
    void setTimes(std::span<const double> times);
    /// The instance plays `recipe` (checked against its rig's AUs) from its next frame on.
    /// @throws InvalidInput as Player::setRecipe, or on an instance out of range.
    void setRecipe(std::uint32_t instance, const Recipe& recipe);
    /// The instance plays these curves (PackedCurve::au indexes its rig's AUs).
    /// @throws InvalidInput on an AU index out of range or an instance out of range.
    void setCurves(std::uint32_t instance, std::span<const PackedCurve> curves);
    /// Live weights of one instance, as Player::setAuWeights / setShapeWeights / setWeights.
    /// @throws InvalidInput as the Player's, or on an instance out of range.
    void setAuWeights(std::uint32_t instance, std::span<const float> weights);
    void setShapeWeights(std::uint32_t instance, std::span<const float> weights);
    void setWeights(std::uint32_t instance, std::span<const NamedWeight> weights);

    /// Bytes of one slot's output (every instance).
    vk::DeviceSize outputBytes() const { return outputBytes_; }
    /// Where the instance's frame starts in a slot's output (bytes).
    /// @throws InvalidInput on an instance out of range.
    vk::DeviceSize outputOffset(std::uint32_t instance) const;
    /// Writes frames into caller buffers, one range per slot of at least outputBytes() (the rest frames are copied in
    /// at once); an empty span returns to engine-owned outputs. Requirements on the buffers as Player::setOutputs.
    /// Waits for the crowd's frames in flight; with `record`, the copies are recorded into that host command buffer
    /// instead, with no wait (as Player::setOutputs).
    /// @throws InvalidInput on a wrong count, a misaligned offset or a range smaller than outputBytes(); VulkanError.
    void setOutputs(std::span<const PlayerOutput> outputs, vk::CommandBuffer record = {});
    /// The engine-owned output of a slot (undefined while caller outputs are set).
    /// @throws InvalidInput when the crowd was made without engine outputs.
    const DeviceBuffer& output(std::uint32_t slot) const;

    /// Records the crowd's frame into the host's command buffer for slot `slot`, with every instance at its time or
    /// weights: the same contract as Player::record (the host finished every earlier use of the slot; facsmap
    /// records a compute -> compute barrier first and the compute write -> vertex read barrier last).
    /// @throws InvalidInput on a slot out of range or no outputs (engineOutputs false and no setOutputs);
    ///         DeviceLost after a loss; VulkanError.
    PlayerFrame record(vk::CommandBuffer cmd, std::uint32_t slot);
    /// Records into the next slot's own command buffer and submits it (waits for that slot's previous frame first).
    /// @throws InvalidInput as Player::submit; VulkanError.
    PlayerFrame submit(const SubmitSync& sync = {});
    void wait(const PlayerFrame& frame) const;
    void waitIdle() const;
    /// GPU milliseconds of a finished frame submitted by submit() (timestamps around all its dispatches).
    /// @throws VulkanError when the results are not available.
    double gpuMilliseconds(const PlayerFrame& frame) const;
    /// GPU milliseconds of each step of a finished frame (PlayerStepTimes::normals is the normals alone: a crowd
    /// has no corner step).
    /// @throws VulkanError when the results are not available.
    PlayerStepTimes stepMilliseconds(const PlayerFrame& frame) const;
    /// Positions and normals of one instance in a finished frame, unpacked to 3 floats each (a slow download of the
    /// engine-owned output).
    /// @throws InvalidInput for caller-provided outputs or an instance out of range; VulkanError.
    void download(const PlayerFrame& frame, std::uint32_t instance, std::vector<float>& positions,
                  std::vector<float>& normals) const;

    /// Dispatches a frame records (independent of the number of instances of each rig, up to a band's binding).
    std::uint32_t dispatchesPerFrame() const;
    /// Rig groups (distinct assets).
    std::uint32_t groupCount() const { return static_cast<std::uint32_t>(groups_.size()); }
    /// Device memory the crowd itself holds (its scratch, parameters, curves, outputs, timers; the assets not
    /// included), exactly: Context::allocatedBytes before and after creation, plus curve buffers grown since.
    vk::DeviceSize deviceBytes() const;
    /// Device allocations the crowd holds (assets not included).
    std::size_t allocations() const;
    /// Template frame bytes per instance of a rig (the scratch an instance costs besides its outputs, parameters
    /// and curve offsets).
    static vk::DeviceSize scratchBytesPerInstance(const RigAsset& asset);

  private:
    struct Group;
    struct Slot;
    struct Instance {
        std::uint32_t group = 0;
        vk::DeviceSize outputOffset = 0;
        double time = 0.0;
        std::uint32_t mode = 0;
        std::vector<float> weights;
        PlaybackCurves curves;
    };

    void checkInstance(std::uint32_t instance, const char* what) const;
    bool hasOutputs() const { return options_.engineOutputs || !callerOutputs_.empty(); }
    void checkOutputs(const char* what) const;
    /// Checks the instance, then that `weights` has (asset(instance).*expected)() entries, and keeps them.
    void keepWeights(std::uint32_t instance, std::uint32_t mode, std::span<const float> weights,
                     std::uint32_t (RigAsset::*expected)() const, const char* what);
    void packCurves();
    void syncSlot(std::uint32_t slot);
    void updateGroupSets(Group& group) const;
    void updateSlotSets(std::uint32_t slot);
    void recordFrame(vk::CommandBuffer cmd, std::uint32_t slot) const;
    void copyRestFrames(vk::Buffer buffer, vk::DeviceSize offset, vk::CommandBuffer record) const;
    BufferRange outputRange(std::uint32_t slot, vk::DeviceSize offset, vk::DeviceSize bytes) const;

    const Context* context_;
    CrowdOptions options_;
    std::vector<Instance> instances_;
    struct Pipelines;
    std::unique_ptr<Pipelines> pipelines_; // before the groups and slots: their descriptor sets come from its pools
    std::vector<std::unique_ptr<Group>> groups_;
    vk::DeviceSize outputBytes_ = 0;
    // Every instance's curves packed for the device (rebuilt when one changes; slots copy them at their next frame).
    std::vector<float> packedCurves_;
    std::vector<std::uint32_t> packedOffsets_;
    std::vector<std::uint32_t> curveBases_;
    std::uint64_t curvesVersion_ = 1;
    bool curvesDirty_ = false;

    FrameRing ring_;
    std::vector<std::unique_ptr<Slot>> slots_;
    std::vector<PlayerOutput> callerOutputs_;
    vk::DeviceSize createdBytes_ = 0;
    vk::DeviceSize grownBytes_ = 0; // curve buffers grown since (new minus freed)
    std::size_t createdAllocations_ = 0;
};

} // namespace facsmap
