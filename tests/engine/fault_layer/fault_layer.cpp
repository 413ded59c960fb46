// VK_LAYER_FACSMAP_fault: a Vulkan layer that injects the GPU faults a healthy driver never produces on demand, so
// that the tests can see what facsmap does when they happen on a real device:
//  - FACSMAP_FAULT_DEVICE_MEMORY_BYTES=N: every memory heap reports at most N bytes, and vkAllocateMemory returns
//    VK_ERROR_OUT_OF_DEVICE_MEMORY once the device's live allocations would pass N (read at vkCreateInstance and
//    vkCreateDevice).
//  - FACSMAP_FAULT_LOSE_DEVICE_AFTER_SUBMITS=N: the device is lost at its (N+1)-th vkQueueSubmit: that submit and
//    every later submit or wait (fences, queues, the device) return VK_ERROR_DEVICE_LOST, as a driver reset does
//    (waits still pass down without blocking, so validation below sees the work that ran finish).
//    Read at every submit, so a test in the same process can lose a device it has already used by setting 0.
//  - FACSMAP_FAULT_NO_TIMESTAMPS=1: every queue family reports timestampValidBits 0, as some compute-only and
//    mobile queues do (read at vkCreateInstance).
//  - FACSMAP_FAULT_NO_INT64_ATOMICS=1: the device reports neither shaderInt64 nor shaderBufferInt64Atomics, as
//    many mobile and older GPUs do (read at vkCreateInstance).
//  - FACSMAP_FAULT_NO_RGB32_TEXELS=1: R32G32B32_SFLOAT and _UINT report no buffer features (no 3-component texel
//    buffers), as many mobile GPUs do (read at vkCreateInstance).
// Everything else passes through to the next layer or the driver untouched. Enabled by the tests through
// VK_ADD_LAYER_PATH (the folder of its manifest) and VK_INSTANCE_LAYERS=VK_LAYER_FACSMAP_fault.
#include <vulkan/vk_layer.h>
#include <vulkan/vulkan.h>

#include <cstdlib>
#include <cstring>
#include <mutex>
#include <optional>
#include <string>
#include <unordered_map>

namespace {

struct InstanceData {
    VkInstance instance = VK_NULL_HANDLE;
    PFN_vkGetInstanceProcAddr next = nullptr;
    PFN_vkDestroyInstance destroy = nullptr;
    PFN_vkGetPhysicalDeviceMemoryProperties memoryProperties = nullptr;
    PFN_vkGetPhysicalDeviceMemoryProperties2 memoryProperties2 = nullptr;
    PFN_vkGetPhysicalDeviceMemoryProperties2 memoryProperties2Khr = nullptr;
    PFN_vkGetPhysicalDeviceQueueFamilyProperties queueFamilies = nullptr;
    PFN_vkGetPhysicalDeviceQueueFamilyProperties2 queueFamilies2 = nullptr;
    PFN_vkGetPhysicalDeviceQueueFamilyProperties2 queueFamilies2Khr = nullptr;
    PFN_vkGetPhysicalDeviceFeatures features = nullptr;
    PFN_vkGetPhysicalDeviceFeatures2 features2 = nullptr;
    PFN_vkGetPhysicalDeviceFeatures2 features2Khr = nullptr;
    PFN_vkGetPhysicalDeviceFormatProperties formatProperties = nullptr;
    PFN_vkGetPhysicalDeviceFormatProperties2 formatProperties2 = nullptr;
    PFN_vkGetPhysicalDeviceFormatProperties2 formatProperties2Khr = nullptr;
    std::optional<VkDeviceSize> memoryLimit;
    bool noTimestamps = false;
    bool noInt64Atomics = false;
    bool noRgb32Texels = false;
};

struct DeviceData {
    PFN_vkGetDeviceProcAddr next = nullptr;
    PFN_vkDestroyDevice destroy = nullptr;
    PFN_vkAllocateMemory allocate = nullptr;
    PFN_vkFreeMemory free = nullptr;
    PFN_vkQueueSubmit submit = nullptr;
    PFN_vkQueueSubmit2 submit2 = nullptr;
    PFN_vkQueueSubmit2 submit2Khr = nullptr;
    PFN_vkWaitForFences waitForFences = nullptr;
    PFN_vkGetFenceStatus fenceStatus = nullptr;
    PFN_vkQueueWaitIdle queueWaitIdle = nullptr;
    PFN_vkDeviceWaitIdle deviceWaitIdle = nullptr;
    std::optional<VkDeviceSize> memoryLimit;
    VkDeviceSize allocated = 0;
    std::unordered_map<VkDeviceMemory, VkDeviceSize> sizes;
    unsigned long submits = 0;
    bool lost = false;
};

std::mutex mutex;
std::unordered_map<void*, InstanceData> instances; // by dispatch key: an instance and its physical devices
std::unordered_map<void*, DeviceData> devices;     // by dispatch key: a device and its queues

// Dispatchable handles start with the loader's dispatch table pointer, shared by an object and its children.
void* key(const void* handle) { return *static_cast<void* const*>(handle); }

std::optional<unsigned long long> envNumber(const char* name) {
    const char* value = std::getenv(name);
    if (value == nullptr || *value == '\0') {
        return std::nullopt;
    }
    return std::strtoull(value, nullptr, 10);
}

InstanceData& instanceOf(const void* handle) { return instances.at(key(handle)); }
DeviceData& deviceOf(const void* handle) { return devices.at(key(handle)); }

template <class Info> Info* findLinkInfo(const void* pNext, VkStructureType type) {
    auto* info = static_cast<Info*>(const_cast<void*>(pNext));
    while (info != nullptr && !(info->sType == type && info->function == VK_LAYER_LINK_INFO)) {
        info = static_cast<Info*>(const_cast<void*>(info->pNext));
    }
    return info;
}

VKAPI_ATTR VkResult VKAPI_CALL CreateInstance(const VkInstanceCreateInfo* info, const VkAllocationCallbacks* allocator,
                                              VkInstance* instance) {
    auto* link = findLinkInfo<VkLayerInstanceCreateInfo>(info->pNext, VK_STRUCTURE_TYPE_LOADER_INSTANCE_CREATE_INFO);
    if (link == nullptr) {
        return VK_ERROR_INITIALIZATION_FAILED;
    }
    const PFN_vkGetInstanceProcAddr next = link->u.pLayerInfo->pfnNextGetInstanceProcAddr;
    link->u.pLayerInfo = link->u.pLayerInfo->pNext;
    auto create = reinterpret_cast<PFN_vkCreateInstance>(next(VK_NULL_HANDLE, "vkCreateInstance"));
    const VkResult result = create(info, allocator, instance);
    if (result != VK_SUCCESS) {
        return result;
    }
    InstanceData data;
    data.instance = *instance;
    data.next = next;
    data.destroy = reinterpret_cast<PFN_vkDestroyInstance>(next(*instance, "vkDestroyInstance"));
    data.memoryProperties = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties>(
        next(*instance, "vkGetPhysicalDeviceMemoryProperties"));
    data.memoryProperties2 = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties2>(
        next(*instance, "vkGetPhysicalDeviceMemoryProperties2"));
    data.memoryProperties2Khr = reinterpret_cast<PFN_vkGetPhysicalDeviceMemoryProperties2>(
        next(*instance, "vkGetPhysicalDeviceMemoryProperties2KHR"));
    data.queueFamilies = reinterpret_cast<PFN_vkGetPhysicalDeviceQueueFamilyProperties>(
        next(*instance, "vkGetPhysicalDeviceQueueFamilyProperties"));
    data.queueFamilies2 = reinterpret_cast<PFN_vkGetPhysicalDeviceQueueFamilyProperties2>(
        next(*instance, "vkGetPhysicalDeviceQueueFamilyProperties2"));
    data.queueFamilies2Khr = reinterpret_cast<PFN_vkGetPhysicalDeviceQueueFamilyProperties2>(
        next(*instance, "vkGetPhysicalDeviceQueueFamilyProperties2KHR"));
    data.features = reinterpret_cast<PFN_vkGetPhysicalDeviceFeatures>(next(*instance, "vkGetPhysicalDeviceFeatures"));
    data.features2 =
        reinterpret_cast<PFN_vkGetPhysicalDeviceFeatures2>(next(*instance, "vkGetPhysicalDeviceFeatures2"));
    data.features2Khr =
        reinterpret_cast<PFN_vkGetPhysicalDeviceFeatures2>(next(*instance, "vkGetPhysicalDeviceFeatures2KHR"));
    data.memoryLimit = envNumber("FACSMAP_FAULT_DEVICE_MEMORY_BYTES");
    data.noTimestamps = envNumber("FACSMAP_FAULT_NO_TIMESTAMPS").value_or(0) != 0;
    data.noInt64Atomics = envNumber("FACSMAP_FAULT_NO_INT64_ATOMICS").value_or(0) != 0;
    data.formatProperties = reinterpret_cast<PFN_vkGetPhysicalDeviceFormatProperties>(
        next(*instance, "vkGetPhysicalDeviceFormatProperties"));
    data.formatProperties2 = reinterpret_cast<PFN_vkGetPhysicalDeviceFormatProperties2>(
        next(*instance, "vkGetPhysicalDeviceFormatProperties2"));
    data.formatProperties2Khr = reinterpret_cast<PFN_vkGetPhysicalDeviceFormatProperties2>(
        next(*instance, "vkGetPhysicalDeviceFormatProperties2KHR"));
    data.noRgb32Texels = envNumber("FACSMAP_FAULT_NO_RGB32_TEXELS").value_or(0) != 0;
    const std::lock_guard<std::mutex> lock(mutex);
    instances[key(*instance)] = data;
    return VK_SUCCESS;
}

VKAPI_ATTR void VKAPI_CALL DestroyInstance(VkInstance instance, const VkAllocationCallbacks* allocator) {
    PFN_vkDestroyInstance destroy = nullptr;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        destroy = instanceOf(instance).destroy;
        instances.erase(key(instance));
    }
    destroy(instance, allocator);
}

void clampHeaps(const InstanceData& data, VkPhysicalDeviceMemoryProperties& properties) {
    if (!data.memoryLimit) {
        return;
    }
    for (uint32_t h = 0; h < properties.memoryHeapCount; ++h) {
        if (properties.memoryHeaps[h].size > *data.memoryLimit) {
            properties.memoryHeaps[h].size = *data.memoryLimit;
        }
    }
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceMemoryProperties(VkPhysicalDevice physical,
                                                             VkPhysicalDeviceMemoryProperties* properties) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    data.memoryProperties(physical, properties);
    clampHeaps(data, *properties);
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceMemoryProperties2(VkPhysicalDevice physical,
                                                              VkPhysicalDeviceMemoryProperties2* properties) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    (data.memoryProperties2 != nullptr ? data.memoryProperties2 : data.memoryProperties2Khr)(physical, properties);
    clampHeaps(data, properties->memoryProperties);
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceQueueFamilyProperties(VkPhysicalDevice physical, uint32_t* count,
                                                                  VkQueueFamilyProperties* families) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    data.queueFamilies(physical, count, families);
    for (uint32_t f = 0; families != nullptr && data.noTimestamps && f < *count; ++f) {
        families[f].timestampValidBits = 0;
    }
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceQueueFamilyProperties2(VkPhysicalDevice physical, uint32_t* count,
                                                                   VkQueueFamilyProperties2* families) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    (data.queueFamilies2 != nullptr ? data.queueFamilies2 : data.queueFamilies2Khr)(physical, count, families);
    for (uint32_t f = 0; families != nullptr && data.noTimestamps && f < *count; ++f) {
        families[f].queueFamilyProperties.timestampValidBits = 0;
    }
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceFeatures(VkPhysicalDevice physical, VkPhysicalDeviceFeatures* features) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    data.features(physical, features);
    if (data.noInt64Atomics) {
        features->shaderInt64 = VK_FALSE;
    }
}

bool isRgb32(VkFormat format) {
    return format == VK_FORMAT_R32G32B32_SFLOAT || format == VK_FORMAT_R32G32B32_UINT ||
           format == VK_FORMAT_R32G32B32_SINT;
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceFormatProperties(VkPhysicalDevice physical, VkFormat format,
                                                             VkFormatProperties* properties) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    data.formatProperties(physical, format, properties);
    if (data.noRgb32Texels && isRgb32(format)) {
        properties->bufferFeatures = 0;
    }
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceFormatProperties2(VkPhysicalDevice physical, VkFormat format,
                                                              VkFormatProperties2* properties) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    (data.formatProperties2 != nullptr ? data.formatProperties2 : data.formatProperties2Khr)(physical, format,
                                                                                             properties);
    if (data.noRgb32Texels && isRgb32(format)) {
        properties->formatProperties.bufferFeatures = 0;
    }
}

VKAPI_ATTR void VKAPI_CALL GetPhysicalDeviceFeatures2(VkPhysicalDevice physical, VkPhysicalDeviceFeatures2* features) {
    InstanceData data;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        data = instanceOf(physical);
    }
    (data.features2 != nullptr ? data.features2 : data.features2Khr)(physical, features);
    if (!data.noInt64Atomics) {
        return;
    }
    features->features.shaderInt64 = VK_FALSE;
    for (auto* s = static_cast<VkBaseOutStructure*>(features->pNext); s != nullptr; s = s->pNext) {
        if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_VULKAN_1_2_FEATURES) {
            reinterpret_cast<VkPhysicalDeviceVulkan12Features*>(s)->shaderBufferInt64Atomics = VK_FALSE;
            reinterpret_cast<VkPhysicalDeviceVulkan12Features*>(s)->shaderSharedInt64Atomics = VK_FALSE;
        } else if (s->sType == VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SHADER_ATOMIC_INT64_FEATURES) {
            reinterpret_cast<VkPhysicalDeviceShaderAtomicInt64Features*>(s)->shaderBufferInt64Atomics = VK_FALSE;
            reinterpret_cast<VkPhysicalDeviceShaderAtomicInt64Features*>(s)->shaderSharedInt64Atomics = VK_FALSE;
        }
    }
}

VKAPI_ATTR VkResult VKAPI_CALL CreateDevice(VkPhysicalDevice physical, const VkDeviceCreateInfo* info,
                                            const VkAllocationCallbacks* allocator, VkDevice* device) {
    auto* link = findLinkInfo<VkLayerDeviceCreateInfo>(info->pNext, VK_STRUCTURE_TYPE_LOADER_DEVICE_CREATE_INFO);
    if (link == nullptr) {
        return VK_ERROR_INITIALIZATION_FAILED;
    }
    const PFN_vkGetInstanceProcAddr nextInstance = link->u.pLayerInfo->pfnNextGetInstanceProcAddr;
    const PFN_vkGetDeviceProcAddr next = link->u.pLayerInfo->pfnNextGetDeviceProcAddr;
    link->u.pLayerInfo = link->u.pLayerInfo->pNext;
    VkInstance instance = VK_NULL_HANDLE;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        instance = instanceOf(physical).instance;
    }
    auto create = reinterpret_cast<PFN_vkCreateDevice>(nextInstance(instance, "vkCreateDevice"));
    const VkResult result = create(physical, info, allocator, device);
    if (result != VK_SUCCESS) {
        return result;
    }
    DeviceData data;
    data.next = next;
    data.destroy = reinterpret_cast<PFN_vkDestroyDevice>(next(*device, "vkDestroyDevice"));
    data.allocate = reinterpret_cast<PFN_vkAllocateMemory>(next(*device, "vkAllocateMemory"));
    data.free = reinterpret_cast<PFN_vkFreeMemory>(next(*device, "vkFreeMemory"));
    data.submit = reinterpret_cast<PFN_vkQueueSubmit>(next(*device, "vkQueueSubmit"));
    data.submit2 = reinterpret_cast<PFN_vkQueueSubmit2>(next(*device, "vkQueueSubmit2"));
    data.submit2Khr = reinterpret_cast<PFN_vkQueueSubmit2>(next(*device, "vkQueueSubmit2KHR"));
    data.waitForFences = reinterpret_cast<PFN_vkWaitForFences>(next(*device, "vkWaitForFences"));
    data.fenceStatus = reinterpret_cast<PFN_vkGetFenceStatus>(next(*device, "vkGetFenceStatus"));
    data.queueWaitIdle = reinterpret_cast<PFN_vkQueueWaitIdle>(next(*device, "vkQueueWaitIdle"));
    data.deviceWaitIdle = reinterpret_cast<PFN_vkDeviceWaitIdle>(next(*device, "vkDeviceWaitIdle"));
    data.memoryLimit = envNumber("FACSMAP_FAULT_DEVICE_MEMORY_BYTES");
    const std::lock_guard<std::mutex> lock(mutex);
    devices[key(*device)] = std::move(data);
    return VK_SUCCESS;
}

VKAPI_ATTR void VKAPI_CALL DestroyDevice(VkDevice device, const VkAllocationCallbacks* allocator) {
    PFN_vkDestroyDevice destroy = nullptr;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        destroy = deviceOf(device).destroy;
        devices.erase(key(device));
    }
    destroy(device, allocator);
}

VKAPI_ATTR VkResult VKAPI_CALL AllocateMemory(VkDevice device, const VkMemoryAllocateInfo* info,
                                              const VkAllocationCallbacks* allocator, VkDeviceMemory* memory) {
    const std::lock_guard<std::mutex> lock(mutex);
    DeviceData& data = deviceOf(device);
    if (data.memoryLimit && data.allocated + info->allocationSize > *data.memoryLimit) {
        return VK_ERROR_OUT_OF_DEVICE_MEMORY;
    }
    const VkResult result = data.allocate(device, info, allocator, memory);
    if (result == VK_SUCCESS) {
        data.allocated += info->allocationSize;
        data.sizes[*memory] = info->allocationSize;
    }
    return result;
}

VKAPI_ATTR void VKAPI_CALL FreeMemory(VkDevice device, VkDeviceMemory memory, const VkAllocationCallbacks* allocator) {
    const std::lock_guard<std::mutex> lock(mutex);
    DeviceData& data = deviceOf(device);
    if (const auto found = data.sizes.find(memory); found != data.sizes.end()) {
        data.allocated -= found->second;
        data.sizes.erase(found);
    }
    data.free(device, memory, allocator);
}

// True when this submit loses the device (or it is lost already); counts the submit otherwise.
bool loseAtSubmit(DeviceData& data) {
    if (!data.lost) {
        const auto after = envNumber("FACSMAP_FAULT_LOSE_DEVICE_AFTER_SUBMITS");
        data.lost = after && data.submits >= *after;
    }
    if (!data.lost) {
        ++data.submits;
    }
    return data.lost;
}

VKAPI_ATTR VkResult VKAPI_CALL QueueSubmit(VkQueue queue, uint32_t count, const VkSubmitInfo* submits, VkFence fence) {
    PFN_vkQueueSubmit submit = nullptr;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        DeviceData& data = deviceOf(queue);
        if (loseAtSubmit(data)) {
            return VK_ERROR_DEVICE_LOST;
        }
        submit = data.submit;
    }
    return submit(queue, count, submits, fence);
}

template <bool Khr> VKAPI_ATTR VkResult VKAPI_CALL QueueSubmit2(VkQueue queue, uint32_t count,
                                                                const VkSubmitInfo2* submits, VkFence fence) {
    PFN_vkQueueSubmit2 submit = nullptr;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        DeviceData& data = deviceOf(queue);
        if (loseAtSubmit(data)) {
            return VK_ERROR_DEVICE_LOST;
        }
        submit = Khr ? data.submit2Khr : data.submit2;
    }
    return submit(queue, count, submits, fence);
}

// After the loss, waits still go down, without blocking, so that the layers below (validation) see the work that
// did run finish, and then report the loss. Nothing that was lost at submit ever reached them.
DeviceData* deviceData(const void* handle, bool& lost) {
    const std::lock_guard<std::mutex> lock(mutex);
    DeviceData& data = deviceOf(handle);
    lost = data.lost;
    return &data;
}

VKAPI_ATTR VkResult VKAPI_CALL WaitForFences(VkDevice device, uint32_t count, const VkFence* fences, VkBool32 all,
                                             uint64_t timeout) {
    bool lost = false;
    DeviceData* data = deviceData(device, lost);
    if (!lost) {
        return data->waitForFences(device, count, fences, all, timeout);
    }
    (void)data->waitForFences(device, count, fences, all, 0); // a fence reset but never submitted would block
    return VK_ERROR_DEVICE_LOST;
}

VKAPI_ATTR VkResult VKAPI_CALL GetFenceStatus(VkDevice device, VkFence fence) {
    bool lost = false;
    DeviceData* data = deviceData(device, lost);
    const VkResult result = data->fenceStatus(device, fence);
    return lost ? VK_ERROR_DEVICE_LOST : result;
}

VKAPI_ATTR VkResult VKAPI_CALL QueueWaitIdle(VkQueue queue) {
    bool lost = false;
    DeviceData* data = deviceData(queue, lost);
    const VkResult result = data->queueWaitIdle(queue);
    return lost ? VK_ERROR_DEVICE_LOST : result;
}

VKAPI_ATTR VkResult VKAPI_CALL DeviceWaitIdle(VkDevice device) {
    bool lost = false;
    DeviceData* data = deviceData(device, lost);
    const VkResult result = data->deviceWaitIdle(device);
    return lost ? VK_ERROR_DEVICE_LOST : result;
}

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL GetDeviceProcAddr(VkDevice device, const char* name);

// The device functions this layer wraps; nullptr for any other name. vkQueueSubmit2 only where the next one has it.
PFN_vkVoidFunction deviceIntercept(const char* name, const DeviceData* data) {
    const std::string n = name;
    if (n == "vkGetDeviceProcAddr") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetDeviceProcAddr);
    }
    if (n == "vkDestroyDevice") {
        return reinterpret_cast<PFN_vkVoidFunction>(DestroyDevice);
    }
    if (n == "vkAllocateMemory") {
        return reinterpret_cast<PFN_vkVoidFunction>(AllocateMemory);
    }
    if (n == "vkFreeMemory") {
        return reinterpret_cast<PFN_vkVoidFunction>(FreeMemory);
    }
    if (n == "vkQueueSubmit") {
        return reinterpret_cast<PFN_vkVoidFunction>(QueueSubmit);
    }
    if (n == "vkQueueSubmit2" && (data == nullptr || data->submit2 != nullptr)) {
        return reinterpret_cast<PFN_vkVoidFunction>(QueueSubmit2<false>);
    }
    if (n == "vkQueueSubmit2KHR" && (data == nullptr || data->submit2Khr != nullptr)) {
        return reinterpret_cast<PFN_vkVoidFunction>(QueueSubmit2<true>);
    }
    if (n == "vkWaitForFences") {
        return reinterpret_cast<PFN_vkVoidFunction>(WaitForFences);
    }
    if (n == "vkGetFenceStatus") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetFenceStatus);
    }
    if (n == "vkQueueWaitIdle") {
        return reinterpret_cast<PFN_vkVoidFunction>(QueueWaitIdle);
    }
    if (n == "vkDeviceWaitIdle") {
        return reinterpret_cast<PFN_vkVoidFunction>(DeviceWaitIdle);
    }
    return nullptr;
}

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL GetDeviceProcAddr(VkDevice device, const char* name) {
    PFN_vkGetDeviceProcAddr next = nullptr;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        const DeviceData& data = deviceOf(device);
        if (const PFN_vkVoidFunction own = deviceIntercept(name, &data)) {
            return own;
        }
        next = data.next;
    }
    return next(device, name);
}

VKAPI_ATTR PFN_vkVoidFunction VKAPI_CALL GetInstanceProcAddr(VkInstance instance, const char* name) {
    const std::string n = name;
    if (n == "vkGetInstanceProcAddr") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetInstanceProcAddr);
    }
    if (n == "vkCreateInstance") {
        return reinterpret_cast<PFN_vkVoidFunction>(CreateInstance);
    }
    if (n == "vkDestroyInstance") {
        return reinterpret_cast<PFN_vkVoidFunction>(DestroyInstance);
    }
    if (n == "vkCreateDevice") {
        return reinterpret_cast<PFN_vkVoidFunction>(CreateDevice);
    }
    if (n == "vkGetPhysicalDeviceMemoryProperties") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceMemoryProperties);
    }
    if (n == "vkGetPhysicalDeviceMemoryProperties2" || n == "vkGetPhysicalDeviceMemoryProperties2KHR") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceMemoryProperties2);
    }
    if (n == "vkGetPhysicalDeviceFeatures") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceFeatures);
    }
    if (n == "vkGetPhysicalDeviceFeatures2" || n == "vkGetPhysicalDeviceFeatures2KHR") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceFeatures2);
    }
    if (n == "vkGetPhysicalDeviceFormatProperties") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceFormatProperties);
    }
    if (n == "vkGetPhysicalDeviceFormatProperties2" || n == "vkGetPhysicalDeviceFormatProperties2KHR") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceFormatProperties2);
    }
    if (n == "vkGetPhysicalDeviceQueueFamilyProperties") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceQueueFamilyProperties);
    }
    if (n == "vkGetPhysicalDeviceQueueFamilyProperties2" || n == "vkGetPhysicalDeviceQueueFamilyProperties2KHR") {
        return reinterpret_cast<PFN_vkVoidFunction>(GetPhysicalDeviceQueueFamilyProperties2);
    }
    if (const PFN_vkVoidFunction own = deviceIntercept(name, nullptr)) {
        return own;
    }
    if (instance == VK_NULL_HANDLE) {
        return nullptr;
    }
    PFN_vkGetInstanceProcAddr next = nullptr;
    {
        const std::lock_guard<std::mutex> lock(mutex);
        next = instanceOf(instance).next;
    }
    return next(instance, name);
}

} // namespace

extern "C" VK_LAYER_EXPORT VKAPI_ATTR VkResult VKAPI_CALL
vkNegotiateLoaderLayerInterfaceVersion(VkNegotiateLayerInterface* version) {
    if (version == nullptr || version->sType != LAYER_NEGOTIATE_INTERFACE_STRUCT) {
        return VK_ERROR_INITIALIZATION_FAILED;
    }
    if (version->loaderLayerInterfaceVersion > 2) {
        version->loaderLayerInterfaceVersion = 2;
    }
    version->pfnGetInstanceProcAddr = GetInstanceProcAddr;
    version->pfnGetDeviceProcAddr = GetDeviceProcAddr;
    version->pfnGetPhysicalDeviceProcAddr = nullptr;
    return VK_SUCCESS;
}
