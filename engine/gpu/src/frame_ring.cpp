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
            vk::CommandPoolCreateInfo(vk::CommandPoolCreateFlagBits::eResetCommandBuffer, context.queueFamily()),
            context.allocator());
        vk::raii::CommandBuffers buffers(
            context.device(), vk::CommandBufferAllocateInfo(*pool_, vk::CommandBufferLevel::ePrimary, slots));
        for (std::uint32_t s = 0; s < slots; ++s) {
            Slot slot;
            slot.commandBuffer = std::move(buffers[s]);
            slot.fence = vk::raii::Fence(context.device(), vk::FenceCreateInfo(vk::FenceCreateFlagBits::eSignaled),
                                         context.allocator());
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
    SubmitSync sync;
    if (wait) {
        sync.wait = std::span<const vk::Semaphore>(&wait, 1);
        sync.waitStages = std::span<const vk::PipelineStageFlags>(&waitStages, 1);
    }
    if (signal) {
        sync.signal = std::span<const vk::Semaphore>(&signal, 1);
    }
    submit(slot, sync);
}

void FrameRing::submit(std::uint32_t slot, const SubmitSync& sync) {
    const Slot& s = slots_.at(slot);
    if (sync.waitStages.size() != sync.wait.size() ||
        (!sync.waitValues.empty() && sync.waitValues.size() != sync.wait.size()) ||
        (!sync.signalValues.empty() && sync.signalValues.size() != sync.signal.size())) {
        throw InvalidInput("submitting a frame of " + owner_ + ": " + std::to_string(sync.wait.size()) +
                           " wait semaphores with " + std::to_string(sync.waitStages.size()) + " stage masks and " +
                           std::to_string(sync.waitValues.size()) + " values, " + std::to_string(sync.signal.size()) +
                           " signal semaphores with " + std::to_string(sync.signalValues.size()) + " values");
    }
    const bool timeline = !sync.waitValues.empty() || !sync.signalValues.empty();
    if (timeline && !context_->timelineSemaphores()) {
        throw InvalidInput("submitting a frame of " + owner_ + ": timeline values, but " + context_->deviceName() +
                           " was created without the timelineSemaphore feature");
    }
    onDevice(*context_, ("submitting a frame of " + owner_).c_str(), [&] {
        context_->device().resetFences(*s.fence);
        const vk::CommandBuffer cmd = *s.commandBuffer;
        vk::SubmitInfo info({}, {}, cmd);
        info.setWaitSemaphores(sync.wait);
        info.setWaitDstStageMask(sync.waitStages);
        info.setSignalSemaphores(sync.signal);
        const vk::TimelineSemaphoreSubmitInfo values(sync.waitValues, sync.signalValues);
        if (timeline) {
            info.setPNext(&values);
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
