#pragma once
/// @file
/// VulkanError: a failed Vulkan call, with its VkResult.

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

  private:
    vk::Result result_ = vk::Result::eErrorUnknown;
};

/// Throws VulkanError naming `what` unless `result` is eSuccess.
void checkVk(vk::Result result, const char* what);

/// Rethrows Vulkan-Hpp's vk::SystemError (thrown by vk::raii calls) as VulkanError naming `what`.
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
