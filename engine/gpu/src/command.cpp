#include "facsmap/gpu/command.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <limits>

namespace facsmap {

CommandRunner::CommandRunner(const Context& context) : context_(&context) {
    translateVkErrors("creating a command buffer", [&] {
        const vk::raii::Device& device = context.device();
        pool_ = vk::raii::CommandPool(
            device,
            vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, context.queueFamily()),
            context.allocator());
        vk::raii::CommandBuffers buffers(device,
                                         vk::CommandBufferAllocateInfo(*pool_, vk::CommandBufferLevel::ePrimary, 1));
        buffer_ = std::move(buffers.front());
        fence_ = vk::raii::Fence(device, vk::FenceCreateInfo(), context.allocator());
    });
}

vk::CommandBuffer CommandRunner::begin() {
    onDevice(*context_, "beginning a command buffer", [&] {
        buffer_.reset();
        buffer_.begin(vk::CommandBufferBeginInfo(vk::CommandBufferUsageFlagBits::eOneTimeSubmit));
    });
    return *buffer_;
}

void CommandRunner::submitAndWait() {
    onDevice(*context_, "submitting a command buffer", [&] {
        buffer_.end();
        const vk::CommandBuffer cmd = *buffer_;
        const vk::SubmitInfo submit({}, {}, cmd);
        context_->queue().submit(submit, *fence_);
        const vk::Result waited =
            context_->device().waitForFences(*fence_, VK_TRUE, std::numeric_limits<uint64_t>::max());
        checkVk(waited, "waiting for a fence");
        context_->device().resetFences(*fence_);
    });
}

void memoryBarrier(vk::CommandBuffer cmd, vk::PipelineStageFlags src, vk::AccessFlags srcAccess,
                   vk::PipelineStageFlags dst, vk::AccessFlags dstAccess) {
    const vk::MemoryBarrier barrier(srcAccess, dstAccess);
    cmd.pipelineBarrier(src, dst, {}, barrier, {}, {});
}

void executionBarrier(vk::CommandBuffer cmd, vk::PipelineStageFlags src, vk::PipelineStageFlags dst) {
    cmd.pipelineBarrier(src, dst, {}, {}, {}, {});
}

void computeToComputeBarrier(vk::CommandBuffer cmd) {
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader, vk::AccessFlagBits::eShaderWrite,
                  vk::PipelineStageFlagBits::eComputeShader,
                  vk::AccessFlagBits::eShaderRead | vk::AccessFlagBits::eShaderWrite);
}

void transferToComputeBarrier(vk::CommandBuffer cmd) {
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite,
                  vk::PipelineStageFlagBits::eComputeShader,
                  vk::AccessFlagBits::eShaderRead | vk::AccessFlagBits::eShaderWrite);
}

void transferToAllBarrier(vk::CommandBuffer cmd) {
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite,
                  vk::PipelineStageFlagBits::eAllCommands,
                  vk::AccessFlagBits::eMemoryRead | vk::AccessFlagBits::eMemoryWrite);
}

void computeToTransferBarrier(vk::CommandBuffer cmd) {
    // Reads need only the execution dependency (write-after-read); writes need to be made visible.
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader, vk::AccessFlagBits::eShaderWrite,
                  vk::PipelineStageFlagBits::eTransfer,
                  vk::AccessFlagBits::eTransferRead | vk::AccessFlagBits::eTransferWrite);
}

void transferToHostBarrier(vk::CommandBuffer cmd) {
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite,
                  vk::PipelineStageFlagBits::eHost, vk::AccessFlagBits::eHostRead);
}

void computeToVertexBarrier(vk::CommandBuffer cmd) {
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader | vk::PipelineStageFlagBits::eTransfer,
                  vk::AccessFlagBits::eShaderWrite | vk::AccessFlagBits::eTransferWrite,
                  vk::PipelineStageFlagBits::eVertexInput | vk::PipelineStageFlagBits::eVertexShader,
                  vk::AccessFlagBits::eVertexAttributeRead | vk::AccessFlagBits::eShaderRead);
}

void vertexToComputeBarrier(vk::CommandBuffer cmd) {
    executionBarrier(cmd, vk::PipelineStageFlagBits::eVertexInput | vk::PipelineStageFlagBits::eVertexShader,
                     vk::PipelineStageFlagBits::eComputeShader | vk::PipelineStageFlagBits::eTransfer);
}

} // namespace facsmap
