#pragma once
/// @file
/// VulkanError: a failed Vulkan call, with its VkResult; DeviceLost and OutOfDeviceMemory, the two a caller can act on.

#include "facsmap/core/error.hpp"

#include <vulkan/vulkan.hpp>

#include <string>
#include <utility>

namespace facsmap {

/// A Vulkan call that failed, or a device that cannot do what facsmap needs.
class VulkanError : public Error {
  public:
    VulkanError(const std::string& what, vk::Result result);
    explicit VulkanError(const std::string& what);
    vk::Result result() const noexcept { return result_; }

  protected:
    /// `message` as it is, without the result's name appended.
    struct Verbatim {};
    VulkanError(Verbatim, const std::string& message, vk::Result result);

  private:
    vk::Result result_ = vk::Result::eErrorUnknown;
};

/// The device was lost (VK_ERROR_DEVICE_LOST: a driver reset, a GPU fault, a hang killed by the OS). Nothing made on
/// it works again: destroy every facsmap object of its Context (their destructors do not wait and do not throw), then
/// the device, and create a new one. The process and the host's other work are unaffected.
class DeviceLost : public VulkanError {
  public:
    /// `what`: what facsmap was doing ("waiting for a frame of the player").
    explicit DeviceLost(const std::string& what);
    /// Refusing `what` ("submitting a frame of the player") on a device lost before.
    static DeviceLost earlier(const std::string& what);

  private:
    DeviceLost(Verbatim, const std::string& message);
};

/// A device memory allocation failed (VK_ERROR_OUT_OF_DEVICE_MEMORY or OUT_OF_HOST_MEMORY); the message names the
/// bytes asked for, the heap and what facsmap already holds on the device.
class OutOfDeviceMemory : public VulkanError {
  public:
    /// `message`: the whole message, sizes included.
    OutOfDeviceMemory(const std::string& message, vk::Result result);
};

/// Throws VulkanError naming `what` unless `result` is eSuccess (DeviceLost for eErrorDeviceLost).
void checkVk(vk::Result result, const char* what);

/// Rethrows Vulkan-Hpp's vk::SystemError (thrown by vk::raii calls) as VulkanError naming `what` (DeviceLost for a
/// lost device).
[[noreturn]] void rethrowAsVulkanError(const char* what, const vk::SystemError& error);

/// Runs `body`, turning any vk::SystemError it throws into a VulkanError naming `what`.
template <class Body> decltype(auto) translateVkErrors(const char* what, Body&& body) {
    try {
        return std::forward<Body>(body)();
    } catch (const vk::SystemError& error) {
        rethrowAsVulkanError(what, error);
    }
}

} // namespace facsmap
