#include "facsmap/gpu/vulkan_error.hpp"

namespace facsmap {

VulkanError::VulkanError(const std::string& what, vk::Result result)
    : Error(what + ": " + vk::to_string(result)), result_(result) {}

VulkanError::VulkanError(const std::string& what) : Error(what) {}

VulkanError::VulkanError(Verbatim, const std::string& message, vk::Result result) : Error(message), result_(result) {}

namespace {
constexpr const char* kLostAdvice =
    " (VK_ERROR_DEVICE_LOST: a driver reset, a GPU fault or a hang); everything made on it must be recreated";
}

DeviceLost::DeviceLost(const std::string& what)
    : VulkanError(Verbatim{}, "the Vulkan device was lost while " + what + kLostAdvice, vk::Result::eErrorDeviceLost) {}

DeviceLost::DeviceLost(Verbatim, const std::string& message)
    : VulkanError(Verbatim{}, message, vk::Result::eErrorDeviceLost) {}

DeviceLost DeviceLost::earlier(const std::string& what) {
    return DeviceLost(Verbatim{}, "the Vulkan device was lost earlier, so " + what + " is refused" + kLostAdvice);
}

OutOfDeviceMemory::OutOfDeviceMemory(const std::string& message, vk::Result result)
    : VulkanError(Verbatim{}, message, result) {}

void checkVk(vk::Result result, const char* what) {
    if (result == vk::Result::eErrorDeviceLost) {
        throw DeviceLost(what);
    }
    if (result != vk::Result::eSuccess) {
        throw VulkanError(what, result);
    }
}

void rethrowAsVulkanError(const char* what, const vk::SystemError& error) {
    // e.what() is "vk::Device::createBuffer: ErrorOutOfDeviceMemory"; keep the call's name, the result is appended.
    std::string call = error.what();
    if (const auto colon = call.find(": "); colon != std::string::npos) {
        call.resize(colon);
    }
    const auto result = static_cast<vk::Result>(error.code().value());
    if (result == vk::Result::eErrorDeviceLost) {
        throw DeviceLost(what);
    }
    throw VulkanError(std::string(what) + " (" + call + ")", result);
}

} // namespace facsmap
