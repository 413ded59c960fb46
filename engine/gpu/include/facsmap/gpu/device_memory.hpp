#pragma once
/// @file
/// DeviceMemory: one device memory allocation, counted against its Context (Context::allocatedBytes()), and refused
/// with the sizes named (OutOfDeviceMemory) when it is larger than its heap or the driver has no memory left.

#include "facsmap/gpu/context.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <cstdint>
#include <string>

namespace facsmap {

class DeviceMemory {
  public:
    /// Allocates `requirements.size` bytes of memory type `type`.
    /// @throws OutOfDeviceMemory naming the bytes asked for, the heap's size and what facsmap holds on the device;
    ///         VulkanError on another failure.
    DeviceMemory(const Context& context, const vk::MemoryRequirements& requirements, std::uint32_t type);
    ~DeviceMemory();
    DeviceMemory(const DeviceMemory&) = delete;
    DeviceMemory& operator=(const DeviceMemory&) = delete;
    DeviceMemory(DeviceMemory&& other) noexcept;
    DeviceMemory& operator=(DeviceMemory&& other) noexcept;

    vk::DeviceMemory operator*() const { return *memory_; }
    const vk::raii::DeviceMemory& get() const { return memory_; }
    vk::DeviceSize size() const { return bytes_; }

  private:
    /// Takes this allocation off the Context's count (when it holds one).
    void uncount() noexcept;
    const Context* context_;
    vk::DeviceSize bytes_ = 0;
    vk::raii::DeviceMemory memory_{nullptr};
};

/// "12.5 MiB": bytes as people read them in messages.
std::string formatBytes(vk::DeviceSize bytes);

} // namespace facsmap
