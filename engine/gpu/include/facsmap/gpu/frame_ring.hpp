#pragma once
/// @file
/// FrameRing: the frames in flight of a producer that submits one command buffer per frame to the Context's queue,
/// slot after slot (the Player's frames, the offscreen renderer's renders). Each slot has a primary command buffer
/// and a fence; the fences start signalled, so a fresh slot is free. A frame reuses its slot only after the frame
/// framesInFlight submissions earlier has finished: acquire() waits for it. The owner keeps whatever else a slot
/// needs (outputs, images, descriptor sets) in its own array, indexed by the slot numbers the ring hands out.

#include "facsmap/gpu/context.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace facsmap {

/// What a submission waits for and signals (non-owning views; they need to live only during the call). A value
/// list, where given, has one value per semaphore of its list and makes them timeline semaphores' values (binary ones
/// ignore theirs); timeline semaphores need the device's timelineSemaphore feature (Context::timelineSemaphores()).
struct SubmitSync {
    std::span<const vk::Semaphore> wait;
    std::span<const vk::PipelineStageFlags> waitStages; ///< one per wait semaphore
    std::span<const std::uint64_t> waitValues;
    std::span<const vk::Semaphore> signal;
    std::span<const std::uint64_t> signalValues;
};

class FrameRing {
  public:
    /// `slots` frames in flight; `owner` names the producer in error messages ("the player").
    /// @throws InvalidInput when slots is 0; VulkanError when the pool, buffers or fences cannot be created.
    FrameRing(const Context& context, std::uint32_t slots, std::string owner);

    std::uint32_t size() const { return static_cast<std::uint32_t>(slots_.size()); }
    /// The slot the next acquire() returns.
    std::uint32_t next() const { return next_; }

    /// Waits until the next slot's previous frame has finished and returns that slot; the ring moves on at submit().
    /// @throws VulkanError on a failed wait (device lost).
    std::uint32_t acquire() const;
    /// The slot's command buffer: reset and begun anew by begin(), or recorded once and submitted many times.
    vk::CommandBuffer commandBuffer(std::uint32_t slot) const { return *slots_.at(slot).commandBuffer; }
    /// Resets the slot's command buffer and begins recording it with `flags`. Only for a slot not in flight.
    /// @throws VulkanError on a failed Vulkan call.
    vk::CommandBuffer begin(std::uint32_t slot, vk::CommandBufferUsageFlags flags = {}) const;
    /// Submits the slot's command buffer (the slot acquire() returned), waiting on `wait` at `waitStages` and
    /// signalling `signal` when given, then moves on to the next slot.
    /// @throws VulkanError on a failed submit.
    void submit(std::uint32_t slot, vk::Semaphore signal = {}, vk::Semaphore wait = {},
                vk::PipelineStageFlags waitStages = {});
    /// The same with any number of binary or timeline semaphores to wait for and signal.
    /// @throws InvalidInput when a list's length does not match its semaphores, or timeline values are given on a
    ///         device without timeline semaphores; VulkanError on a failed submit.
    void submit(std::uint32_t slot, const SubmitSync& sync);
    /// Blocks until the slot's last frame has finished.
    /// @throws VulkanError on a failed wait (device lost).
    void wait(std::uint32_t slot) const;
    /// Waits for every frame in flight.
    /// @throws VulkanError on a failed wait.
    void waitIdle() const;

  private:
    struct Slot {
        vk::raii::CommandBuffer commandBuffer{nullptr};
        vk::raii::Fence fence{nullptr};
    };

    const Context* context_;
    std::string owner_;
    vk::raii::CommandPool pool_{nullptr};
    std::vector<Slot> slots_;
    std::uint32_t next_ = 0;
};

} // namespace facsmap
