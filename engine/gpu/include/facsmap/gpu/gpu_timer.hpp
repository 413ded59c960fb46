#pragma once
/// @file
/// GpuTimer: timestamp queries around recorded work, so that GPU time is measured apart from the CPU time of
/// recording, submitting and waiting.

#include "facsmap/gpu/context.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <cstdint>

namespace facsmap {

/// A pool of `intervals` start/stop timestamp pairs. On a queue without timestamps (Context::timestampValidBits() 0)
/// it records nothing and every interval reads NaN.
class GpuTimer {
  public:
    /// @throws InvalidInput when intervals is 0; VulkanError when the query pool cannot be created.
    explicit GpuTimer(const Context& context, uint32_t intervals = 1);

    /// Records the reset of every query; once per command buffer, before any start().
    void reset(vk::CommandBuffer cmd) const;
    /// Timestamp written once all earlier commands have finished.
    /// @throws InvalidInput on an interval out of range.
    void start(vk::CommandBuffer cmd, uint32_t interval = 0) const;
    /// Timestamp written once all earlier commands (the timed work) have finished.
    /// @throws InvalidInput on an interval out of range.
    void stop(vk::CommandBuffer cmd, uint32_t interval = 0) const;

    /// GPU milliseconds between start and stop of `interval`, after the command buffer completed
    /// (waits for the results); NaN on a queue without timestamps.
    /// @throws InvalidInput on an interval out of range; VulkanError when the results are not available.
    double milliseconds(uint32_t interval = 0) const;

    uint32_t intervals() const { return intervals_; }

  private:
    void checkInterval(uint32_t interval) const;

    const Context* context_;
    uint32_t intervals_;
    vk::raii::QueryPool pool_{nullptr};
};

} // namespace facsmap
