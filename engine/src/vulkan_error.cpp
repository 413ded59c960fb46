#include "facsmap/engine/vulkan_error.hpp"

namespace facsmap {

VulkanError::VulkanError(const std::string& what, vk::Result result)
    : Error(what + ": " + vk::to_string(result)), result_(result) {}

VulkanError::VulkanError(const std::string& what) : Error(what) {}

void checkVk(vk::Result result, const char* what) {
    if (result != vk::Result::eSuccess) {
        throw VulkanError(what, result);
    }
}

} // namespace facsmap
