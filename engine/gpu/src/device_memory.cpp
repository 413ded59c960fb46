#include "facsmap/gpu/device_memory.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <cstdio>
#include <utility>

namespace facsmap {

std::string formatBytes(vk::DeviceSize bytes) {
    char text[32];
    if (bytes < (vk::DeviceSize{1} << 20)) {
        std::snprintf(text, sizeof text, "%.1f KiB", static_cast<double>(bytes) / 1024.0);
    } else if (bytes < (vk::DeviceSize{1} << 30)) {
        std::snprintf(text, sizeof text, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
    } else {
        std::snprintf(text, sizeof text, "%.2f GiB", static_cast<double>(bytes) / (1024.0 * 1024.0 * 1024.0));
    }
    return text;
}

DeviceMemory::DeviceMemory(const Context& context, const vk::MemoryRequirements& requirements, std::uint32_t type)
    : context_(&context), bytes_(requirements.size) {
    const vk::DeviceSize heap = context.heapBytesOfType(type);
    const std::string where = " on " + context.deviceName() + ", whose memory heap holds " + formatBytes(heap) +
                              " and facsmap has " + formatBytes(context.allocatedBytes()) + " of it";
    // Larger than the whole heap: no driver can make it, and some would try for a long time first.
    if (bytes_ > heap) {
        throw OutOfDeviceMemory("out of device memory: one allocation of " + formatBytes(bytes_) + where,
                                vk::Result::eErrorOutOfDeviceMemory);
    }
    try {
        memory_ = vk::raii::DeviceMemory(context.device(), vk::MemoryAllocateInfo(bytes_, type), context.allocator());
    } catch (const vk::SystemError& error) {
        const auto result = static_cast<vk::Result>(error.code().value());
        if (result == vk::Result::eErrorOutOfDeviceMemory || result == vk::Result::eErrorOutOfHostMemory) {
            throw OutOfDeviceMemory("out of device memory: " + formatBytes(bytes_) + " more asked for" + where + " (" +
                                        vk::to_string(result) + ")",
                                    result);
        }
        rethrowAsVulkanError("allocating device memory", error);
    }
    context.countAllocation(static_cast<std::int64_t>(bytes_));
}

DeviceMemory::~DeviceMemory() { uncount(); }

void DeviceMemory::uncount() noexcept {
    if (*memory_) {
        context_->countAllocation(-static_cast<std::int64_t>(bytes_));
    }
}

DeviceMemory::DeviceMemory(DeviceMemory&& other) noexcept
    : context_(other.context_), bytes_(std::exchange(other.bytes_, 0)), memory_(std::move(other.memory_)) {}

DeviceMemory& DeviceMemory::operator=(DeviceMemory&& other) noexcept {
    if (this != &other) {
        uncount();
        context_ = other.context_;
        bytes_ = std::exchange(other.bytes_, 0);
        memory_ = std::move(other.memory_);
    }
    return *this;
}

} // namespace facsmap
