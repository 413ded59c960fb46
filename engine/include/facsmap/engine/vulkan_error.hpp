#pragma once
/// @file
/// VulkanError: a failed Vulkan call, with its VkResult.

#include "facsmap/solver/error.hpp"

#include <vulkan/vulkan.hpp>

#include <string>

namespace facsmap {

/// A Vulkan call that failed, or a device that cannot do what facsmap needs.
class VulkanError : public Error {
public:
    VulkanError(const std::string& what, vk::Result result);
    explicit VulkanError(const std::string& what);
    vk::Result result() const noexcept { return result_; }

private:
    vk::Result result_ = vk::Result::eErrorUnknown;
};

/// Throws VulkanError naming `what` unless `result` is eSuccess.
void checkVk(vk::Result result, const char* what);

} // namespace facsmap
