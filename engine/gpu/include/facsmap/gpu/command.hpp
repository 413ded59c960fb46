#pragma once
/// @file
/// CommandRunner: record one command buffer, submit it to the Context's queue and wait on a fence; and the
/// pipeline barriers the engine's kernels put between their steps.

#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <utility>

namespace facsmap {

/// One reusable primary command buffer with its pool and fence. Each begin() .. submitAndWait() records anew.
class CommandRunner {
  public:
    /// @throws VulkanError when the pool, buffer or fence cannot be created.
    explicit CommandRunner(const Context& context);

    /// Resets and begins the command buffer (one-time-submit).
    /// @throws VulkanError on a failed Vulkan call.
    vk::CommandBuffer begin();
    /// Ends the command buffer, submits it and blocks until the device has finished it.
    /// @throws VulkanError on a failed submit or wait (device lost...).
    void submitAndWait();

    /// begin(), `record(commandBuffer)`, submitAndWait().
    template <class Record> void run(Record&& record) {
        std::forward<Record>(record)(begin());
        submitAndWait();
    }

    const Context& context() const { return *context_; }

  private:
    const Context* context_;
    vk::raii::CommandPool pool_{nullptr};
    vk::raii::CommandBuffer buffer_{nullptr};
    vk::raii::Fence fence_{nullptr};
};

/// Global memory barrier: writes by stages `src` (accesses `srcAccess`) made visible to `dst` (`dstAccess`).
void memoryBarrier(vk::CommandBuffer cmd, vk::PipelineStageFlags src, vk::AccessFlags srcAccess,
                   vk::PipelineStageFlags dst, vk::AccessFlags dstAccess);
/// Execution dependency only: stages `dst` of later commands wait for stages `src` of earlier ones (enough for
/// write-after-read).
void executionBarrier(vk::CommandBuffer cmd, vk::PipelineStageFlags src, vk::PipelineStageFlags dst);

/// Compute shader writes -> compute shader reads and writes (one kernel feeding the next).
void computeToComputeBarrier(vk::CommandBuffer cmd);
/// Transfer writes (copy, fill, update) -> compute shader reads and writes.
void transferToComputeBarrier(vk::CommandBuffer cmd);
/// Compute shader reads and writes -> transfer reads and writes (readback, or overwriting an input).
void computeToTransferBarrier(vk::CommandBuffer cmd);
/// `record(cmd)` recorded into the host's `into` when it is given (nothing submitted, nothing waited for), else into a
/// CommandRunner's command buffer that is submitted and waited for. `what` names the work in errors.
/// @throws VulkanError (or DeviceLost) on a failed Vulkan call.
template <class Record>
void recordOrRun(const Context& context, vk::CommandBuffer into, const char* what, Record&& record) {
    if (into) {
        translateVkErrors(what, [&] { record(into); });
        return;
    }
    CommandRunner runner(context);
    translateVkErrors(what, [&] {
        record(runner.begin());
        runner.submitAndWait();
    });
}

/// Transfer writes -> everything after (an upload or a copy before whatever reads it).
void transferToAllBarrier(vk::CommandBuffer cmd);
/// Transfer writes -> host reads (a readback copy the CPU maps after the fence).
void transferToHostBarrier(vk::CommandBuffer cmd);
/// Compute shader and transfer writes -> vertex input and vertex shader reads (a draw of a kernel's output).
void computeToVertexBarrier(vk::CommandBuffer cmd);
/// Vertex input and vertex shader reads -> later compute shader and transfer writes of the same buffer
/// (write-after-read: an execution dependency).
void vertexToComputeBarrier(vk::CommandBuffer cmd);

} // namespace facsmap
