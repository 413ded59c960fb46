#include "counting_loader.hpp"

#include <atomic>
#include <cstring>

namespace embed {
namespace {

std::atomic<int> submits{0};
// Set once, when facsmap loads its device functions (one device in this process).
PFN_vkQueueSubmit realQueueSubmit = nullptr;
PFN_vkGetDeviceProcAddr realGetDeviceProcAddr = nullptr;

VKAPI_ATTR VkResult VKAPI_CALL countingQueueSubmit(VkQueue queue, uint32_t count, const VkSubmitInfo* infos,
                                                   VkFence fence) {
    ++submits;
    return realQueueSubmit(queue, count, infos, fence);
}

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL countingGetDeviceProcAddr(VkDevice device, const char* name) {
    // A loader's vkGetDeviceProcAddr gives itself for its own name: Vulkan-Hpp reloads it through itself.
    if (std::strcmp(name, "vkGetDeviceProcAddr") == 0) {
        return reinterpret_cast<PFN_vkVoidFunction>(&countingGetDeviceProcAddr);
    }
    if (std::strcmp(name, "vkQueueSubmit") == 0) {
        realQueueSubmit = reinterpret_cast<PFN_vkQueueSubmit>(realGetDeviceProcAddr(device, name));
        return reinterpret_cast<PFN_vkVoidFunction>(&countingQueueSubmit);
    }
    return realGetDeviceProcAddr(device, name);
}

} // namespace

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL countingGetInstanceProcAddr(VkInstance instance, const char* name) {
    if (std::strcmp(name, "vkGetInstanceProcAddr") == 0) {
        return reinterpret_cast<PFN_vkVoidFunction>(&countingGetInstanceProcAddr);
    }
    if (std::strcmp(name, "vkGetDeviceProcAddr") == 0) {
        realGetDeviceProcAddr = reinterpret_cast<PFN_vkGetDeviceProcAddr>(vkGetInstanceProcAddr(instance, name));
        return reinterpret_cast<PFN_vkVoidFunction>(&countingGetDeviceProcAddr);
    }
    return vkGetInstanceProcAddr(instance, name);
}

int countedSubmits() { return submits.load(); }

} // namespace embed
