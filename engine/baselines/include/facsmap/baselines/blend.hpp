#pragma once
/// @file
/// BlendKernel: x = v + sum_k w_k D_k, K displacement sets blended onto N vertices on the GPU (float32).
///
/// Layout, chosen for bandwidth: positions are flat xyz floats read as vec4s (no padding per vertex: 12 bytes a
/// vertex, each invocation does one full vec4). The vertex range is cut into chunks small enough that every
/// binding of a chunk fits maxStorageBufferRange (128 MiB on lavapipe). Inside a chunk the displacements are
/// blocked: one block per workgroup (workgroupSize vec4s), and inside a block set-major. A GPU's workgroup thus
/// reads, for every set, one contiguous coalesced run, while a CPU driver (lavapipe) walks one nearly sequential
/// stream instead of 35 far-apart ones, which its hardware prefetchers cannot all follow.

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/compute_pipeline.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/gpu_timer.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace facsmap {

struct BlendOptions {
    uint32_t workgroupSize = 256;
    /// Largest binding, 0: the device's maxStorageBufferRange. Smaller values force chunking (tests).
    vk::DeviceSize maxBindingBytes = 0;
};

/// Push constants of shaders/blend.comp.
struct BlendPush {
    uint32_t vec4Count = 0; ///< vec4s of the chunk's positions
    uint32_t setCount = 0;
};

class BlendKernel {
  public:
    /// Allocates base, displacement, weight and output buffers (zeroed) and the pipeline.
    /// @throws InvalidInput when vertexCount or setCount is 0 or setCount > 16384 (vkCmdUpdateBuffer's 64 KiB);
    ///         VulkanError when one chunk of even the smallest vertex count does not fit a binding, or on a failed
    ///         allocation.
    BlendKernel(const Context& context, uint32_t vertexCount, uint32_t setCount, const BlendOptions& options = {});

    /// The rest positions v: 3 * vertexCount floats (x, y, z per vertex).
    /// @throws InvalidInput on a wrong size; VulkanError on a failed Vulkan call.
    void setBase(std::span<const float> positions);
    /// The displacement sets D: setCount * 3 * vertexCount floats, set after set (set k starts at k * 3N).
    /// @throws InvalidInput on a wrong size; VulkanError on a failed Vulkan call.
    void setDisplacements(std::span<const float> displacements);

    /// Records: weights into the weight buffer, barrier, one dispatch per chunk. The caller puts a barrier
    /// (computeToComputeBarrier, computeToTransferBarrier...) between this and whatever reads output().
    /// @throws InvalidInput unless weights.size() == setCount.
    void record(vk::CommandBuffer cmd, std::span<const float> weights) const;
    /// Records, submits and waits; returns the GPU milliseconds of the dispatches (timestamps).
    /// @throws InvalidInput unless weights.size() == setCount; VulkanError on a failed Vulkan call.
    double run(std::span<const float> weights);
    /// Reads the blended positions back: 3 * vertexCount floats.
    /// @throws VulkanError on a failed Vulkan call.
    std::vector<float> result() const;

    /// Output buffer: chunk after chunk, flat xyz; the first 3 * vertexCount floats are the positions in order
    /// (chunks are contiguous, only the last is padded to a multiple of 4 vertices).
    const DeviceBuffer& output() const { return output_; }

    uint32_t vertexCount() const { return vertexCount_; }
    uint32_t setCount() const { return setCount_; }
    uint32_t chunkCount() const { return static_cast<uint32_t>(layout_.chunks.size()); }
    /// Vertices of every chunk but the last.
    uint32_t chunkVertices() const { return layout_.chunkVertices; }
    /// Bytes read and written by one blend: base + all sets + output (+ weights).
    double bytesPerBlend() const;

  private:
    struct Chunk {
        uint32_t firstVertex = 0;
        uint32_t vertices = 0;       ///< real vertices
        uint32_t paddedVertices = 0; ///< multiple of 4
        uint32_t blocks = 0;         ///< workgroup-sized blocks of vec4s
        vk::DeviceSize displacementOffset = 0;
        vk::DeviceSize displacementBytes = 0;
    };
    struct Layout {
        uint32_t blockVec4 = 0; ///< vec4s of one block = the workgroup size
        uint32_t chunkVertices = 0;
        std::vector<Chunk> chunks;
        vk::DeviceSize positionBytes = 0;
        vk::DeviceSize displacementBytes = 0;
    };
    static Layout plan(const Context& context, uint32_t vertexCount, uint32_t setCount, const BlendOptions& options);

    const Context* context_;
    uint32_t vertexCount_;
    uint32_t setCount_;
    Layout layout_;
    DeviceBuffer base_;
    DeviceBuffer displacements_;
    DeviceBuffer weights_;
    DeviceBuffer output_;
    ComputePipeline<BlendPush> pipeline_;
    std::vector<vk::raii::DescriptorSet> sets_;
    CommandRunner runner_;
    GpuTimer timer_;
};

} // namespace facsmap
