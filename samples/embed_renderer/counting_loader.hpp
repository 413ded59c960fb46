#pragma once
// The host's own loader entry points, handed to facsmap (AdoptedDevice::getInstanceProcAddr) as a volk-style host
// would: everything facsmap loads goes through them, so the host counts facsmap's vkQueueSubmit calls.

#include <vulkan/vulkan.h>

namespace embed {

/// vkGetInstanceProcAddr of the system loader, except that vkGetDeviceProcAddr (and through it vkQueueSubmit) come
/// back wrapped.
VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL countingGetInstanceProcAddr(VkInstance instance, const char* name);
/// vkQueueSubmit calls made through the functions above since the start.
int countedSubmits();

} // namespace embed
