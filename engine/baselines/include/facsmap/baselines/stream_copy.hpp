#pragma once
/// @file
/// StreamCopyKernel: a vec4 copy shader between two device buffers. It does no arithmetic, so its bandwidth is
/// the practical bound of every memory-bound kernel on the same device (on lavapipe ~24% of memcpy): benches
/// report their kernels against it, measured in the same run.

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/compute_pipeline.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/gpu_timer.hpp"

#include <cstdint>
#include <vector>

namespace facsmap {

/// Push constants of shaders/stream_copy.comp.
struct StreamCopyPush {
    uint32_t vec4Count = 0;
};

class StreamCopyKernel {
  public:
    /// Copies the first `bytes` of `source` into `destination` (bytes a multiple of 16), in chunks that each fit
    /// one binding. Both buffers must outlive the kernel.
    /// @throws InvalidInput when bytes is 0, not a multiple of 16, or larger than either buffer;
    ///         VulkanError on a failed Vulkan call.
    StreamCopyKernel(const Context& context, const DeviceBuffer& source, const DeviceBuffer& destination,
                     vk::DeviceSize bytes, uint32_t workgroupSize = 256, vk::DeviceSize maxBindingBytes = 0);

    /// Records the dispatches; the caller adds the barrier before whatever reads the destination.
    void record(vk::CommandBuffer cmd) const;
    /// Records, submits and waits; returns the GPU milliseconds of the copy.
    /// @throws VulkanError on a failed Vulkan call.
    double run();

    vk::DeviceSize bytes() const { return bytes_; }
    /// Bytes read plus bytes written by one run.
    double bytesMoved() const { return 2.0 * static_cast<double>(bytes_); }
    uint32_t chunkCount() const { return static_cast<uint32_t>(chunks_.size()); }

  private:
    struct Chunk {
        vk::DeviceSize offset = 0;
        vk::DeviceSize bytes = 0;
    };
    static std::vector<Chunk> plan(const Context& context, vk::DeviceSize bytes, vk::DeviceSize maxBindingBytes);

    vk::DeviceSize bytes_;
    std::vector<Chunk> chunks_;
    ComputePipeline<StreamCopyPush> pipeline_;
    std::vector<vk::raii::DescriptorSet> sets_;
    CommandRunner runner_;
    GpuTimer timer_;
};

} // namespace facsmap
