#include "facsmap/gpu/vulkan_error.hpp"

namespace facsmap {

VulkanError::VulkanError(const std::string& what, vk::Result result)
    : Error(what + ": " + vk::to_string(result)), result_(result) {}

VulkanError::VulkanError(const std::string& what) : Error(what) {}

void checkVk(vk::Result result, const char* what) {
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
    throw VulkanError(std::string(what) + " (" + call + ")", static_cast<vk::Result>(error.code().value()));
}

} // namespace facsmap
