#include "facsmap/gpu/frame_ring.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <limits>
#include <utility>

namespace facsmap {

FrameRing::FrameRing(const Context& context, std::uint32_t slots, std::string owner)
    : context_(&context), owner_(std::move(owner)) {
    if (slots == 0) {
        throw InvalidInput("FrameRing: no frames in flight");
    }
    translateVkErrors(("creating the frames in flight of " + owner_).c_str(), [&] {
        pool_ = vk::raii::CommandPool(
            context.device(),
            vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, context.queueFamily()));
        vk::raii::CommandBuffers buffers(
            context.device(), vk::CommandBufferAllocateInfo(*pool_, vk::CommandBufferLevel::ePrimary, slots));
        for (std::uint32_t s = 0; s < slots; ++s) {
            Slot slot;
            slot.commandBuffer = std::move(buffers[s]);
            slot.fence = vk::raii::Fence(context.device(), vk::FenceCreateInfo(vk::FenceCreateFlagBits::eSignaled));
            slots_.push_back(std::move(slot));
        }
    });
}

std::uint32_t FrameRing::acquire() const {
    wait(next_);
    return next_;
}

vk::CommandBuffer FrameRing::begin(std::uint32_t slot, vk::CommandBufferUsageFlags flags) const {
    const vk::CommandBuffer cmd = commandBuffer(slot);
    onDevice(*context_, ("recording a frame of " + owner_).c_str(), [&] {
        cmd.reset();
        cmd.begin(vk::CommandBufferBeginInfo(flags));
    });
    return cmd;
}

void FrameRing::submit(std::uint32_t slot, vk::Semaphore signal, vk::Semaphore wait,
                       vk::PipelineStageFlags waitStages) {
    const Slot& s = slots_.at(slot);
    onDevice(*context_, ("submitting a frame of " + owner_).c_str(), [&] {
        context_->device().resetFences(*s.fence);
        const vk::CommandBuffer cmd = *s.commandBuffer;
        vk::SubmitInfo info({}, {}, cmd);
        if (wait) {
            info.setWaitSemaphores(wait);
            info.setWaitDstStageMask(waitStages);
        }
        if (signal) {
            info.setSignalSemaphores(signal);
        }
        context_->queue().submit(info, *s.fence);
    });
    next_ = (slot + 1) % size();
}

void FrameRing::wait(std::uint32_t slot) const {
    const Slot& s = slots_.at(slot);
    const std::string what = "waiting for a frame of " + owner_;
    onDevice(*context_, what.c_str(), [&] {
        checkVk(context_->device().waitForFences(*s.fence, VK_TRUE, std::numeric_limits<std::uint64_t>::max()),
                what.c_str());
    });
}

void FrameRing::waitIdle() const {
    for (std::uint32_t s = 0; s < size(); ++s) {
        wait(s);
    }
}

} // namespace facsmap
