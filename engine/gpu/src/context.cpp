#include "facsmap/gpu/context.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string_view>

namespace facsmap {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";

std::string lower(std::string s) {
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    return s;
}

bool envFlag(const char* name) {
    const char* value = std::getenv(name);
    return value != nullptr && std::string(value) == "1";
}

std::string versionString(uint32_t v) {
    return std::to_string(VK_API_VERSION_MAJOR(v)) + "." + std::to_string(VK_API_VERSION_MINOR(v)) + "." +
           std::to_string(VK_API_VERSION_PATCH(v));
}

// Lower is better: the order in which device types are preferred.
int typeRank(vk::PhysicalDeviceType type) {
    switch (type) {
    case vk::PhysicalDeviceType::eDiscreteGpu:
        return 0;
    case vk::PhysicalDeviceType::eIntegratedGpu:
        return 1;
    case vk::PhysicalDeviceType::eVirtualGpu:
        return 2;
    case vk::PhysicalDeviceType::eCpu:
        return 3;
    default:
        return 4;
    }
}

struct Candidate {
    int index = -1;
    uint32_t queueFamily = 0;
};

std::string joined(const std::vector<std::string>& parts) {
    std::string list;
    for (const std::string& p : parts) {
        list += (list.empty() ? "" : "; ") + p;
    }
    return list;
}

// Why `device` cannot be used, or "" when it can; fills `candidate` when it can.
std::string checkDevice(const vk::raii::Instance& instance, const vk::raii::PhysicalDevice& device,
                        Candidate& candidate) {
    const std::vector<vk::QueueFamilyProperties> families = device.getQueueFamilyProperties();
    // Prefer a universal (graphics + compute) family: a host renderer sharing the device uses it anyway, and
    // a result needs no queue-family ownership transfer before it is drawn.
    // Then one with timestamps (GPU times), though a family without them works.
    std::optional<uint32_t> best;
    int bestRank = 4;
    for (uint32_t i = 0; i < families.size(); ++i) {
        const vk::QueueFamilyProperties& f = families[i];
        if (!(f.queueFlags & vk::QueueFlagBits::eCompute) || f.queueCount == 0) {
            continue;
        }
        const int rank = (f.queueFlags & vk::QueueFlagBits::eGraphics ? 0 : 1) + (f.timestampValidBits != 0 ? 0 : 2);
        if (rank < bestRank) {
            best = i;
            bestRank = rank;
        }
    }
    if (!best) {
        return "no queue family with compute";
    }
    // The rest is what a host's device is checked against (one list of requirements for both).
    AdoptedDevice probe;
    probe.instance = static_cast<VkInstance>(*instance);
    probe.physicalDevice = static_cast<VkPhysicalDevice>(*device);
    probe.queueFamily = *best;
    const std::vector<std::string> missing = missingRequirements(probe, false);
    if (!missing.empty()) {
        return joined(missing);
    }
    candidate.queueFamily = *best;
    return "";
}

bool isIndex(const std::string& s) {
    return !s.empty() && std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
}

// The loader found no driver (ICD) that loads: say what to install, and which variable may be pointing elsewhere.
std::string noDriverMessage() {
    std::string message = "no Vulkan driver found: install one (Debian: mesa-vulkan-drivers, whose lavapipe runs "
                          "Vulkan on the CPU, or the GPU vendor's driver)";
    for (const char* variable : {"VK_DRIVER_FILES", "VK_ICD_FILENAMES"}) {
        if (const char* value = std::getenv(variable); value != nullptr && *value != '\0') {
            message += std::string("; ") + variable + "=" + value + " names the drivers to load";
        }
    }
    return message;
}

} // namespace

Context::Context(const ContextOptions& options) : log_(options.log) {
    translateVkErrors("creating the Vulkan context", [&] {
        loader_ = std::make_unique<vk::raii::Context>();
        const uint32_t loaderVersion = loader_->enumerateInstanceVersion();
        const uint32_t apiVersion = std::min(loaderVersion, static_cast<uint32_t>(VK_API_VERSION_1_3));
        if (apiVersion < VK_API_VERSION_1_1) {
            throw VulkanError("the Vulkan loader offers " + versionString(loaderVersion) + "; facsmap needs 1.1");
        }

        const bool validation = options.validation || envFlag("FACSMAP_VALIDATION");
        std::vector<const char*> layers;
        std::vector<const char*> extensions;
        if (validation) {
            const auto available = loader_->enumerateInstanceLayerProperties();
            const bool found = std::any_of(available.begin(), available.end(), [](const vk::LayerProperties& l) {
                return std::string(l.layerName.data()) == kValidationLayer;
            });
            if (!found) {
                throw VulkanError(std::string("validation asked for but ") + kValidationLayer +
                                  " is not installed (Debian: vulkan-validationlayers)");
            }
            layers.push_back(kValidationLayer);
            extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
        }

        const vk::ApplicationInfo appInfo(options.applicationName.c_str(), 1, "facsmap", 1, apiVersion);
        const vk::DebugUtilsMessengerCreateInfoEXT messengerInfo(
            {}, vk::DebugUtilsMessageSeverityFlagBitsEXT::eWarning | vk::DebugUtilsMessageSeverityFlagBitsEXT::eError,
            vk::DebugUtilsMessageTypeFlagBitsEXT::eGeneral | vk::DebugUtilsMessageTypeFlagBitsEXT::eValidation |
                vk::DebugUtilsMessageTypeFlagBitsEXT::ePerformance,
            &Context::onDebugMessage, this);
        vk::InstanceCreateInfo instanceInfo({}, &appInfo, layers, extensions);
        // Chained so that messages about instance creation itself are caught too.
        if (validation) {
            instanceInfo.pNext = &messengerInfo;
        }
        try {
            instance_ = vk::raii::Instance(*loader_, instanceInfo);
        } catch (const vk::IncompatibleDriverError&) {
            throw VulkanError(noDriverMessage());
        }
        if (validation) {
            messenger_ = vk::raii::DebugUtilsMessengerEXT(instance_, messengerInfo);
        }

        vk::raii::PhysicalDevices devices(instance_);
        if (devices.empty()) {
            throw VulkanError(noDriverMessage());
        }
        std::vector<std::string> names;
        std::vector<std::string> reasons(devices.size());
        std::vector<Candidate> candidates(devices.size());
        for (std::size_t i = 0; i < devices.size(); ++i) {
            names.push_back(devices[i].getProperties().deviceName.data());
            candidates[i].index = static_cast<int>(i);
            reasons[i] = checkDevice(instance_, devices[i], candidates[i]);
        }
        auto listing = [&] {
            std::ostringstream out;
            for (std::size_t i = 0; i < devices.size(); ++i) {
                out << (i ? "; " : "") << "[" << i << "] " << names[i] << " ("
                    << vk::to_string(devices[i].getProperties().deviceType) << ")"
                    << (reasons[i].empty() ? "" : ": rejected, " + reasons[i]);
            }
            return out.str();
        };

        std::string selector = options.device;
        std::string selectorSource = "ContextOptions::device";
        if (selector.empty()) {
            if (const char* env = std::getenv("FACSMAP_DEVICE"); env != nullptr && *env != '\0') {
                selector = env;
                selectorSource = "FACSMAP_DEVICE";
            }
        }

        int chosen = -1;
        if (!selector.empty()) {
            if (isIndex(selector)) {
                const unsigned long index = std::stoul(selector);
                if (index >= devices.size()) {
                    throw VulkanError(selectorSource + "=" + selector +
                                      ": no device with that index; devices: " + listing());
                }
                chosen = static_cast<int>(index);
            } else {
                for (std::size_t i = 0; i < devices.size() && chosen < 0; ++i) {
                    if (lower(names[i]).find(lower(selector)) != std::string::npos) {
                        chosen = static_cast<int>(i);
                    }
                }
                if (chosen < 0) {
                    throw VulkanError(selectorSource + "='" + selector +
                                      "' matches no device name; devices: " + listing());
                }
            }
            if (!reasons[chosen].empty()) {
                throw VulkanError(selectorSource + "=" + selector + " selects " + names[chosen] +
                                  ", which cannot be used: " + reasons[chosen]);
            }
            for (std::size_t i = 0; i < devices.size(); ++i) {
                if (static_cast<int>(i) != chosen) {
                    rejections_.push_back(names[i] + ": not selected by " + selectorSource + "=" + selector);
                }
            }
        } else {
            for (std::size_t i = 0; i < devices.size(); ++i) {
                if (!reasons[i].empty()) {
                    continue;
                }
                if (chosen < 0 || typeRank(devices[i].getProperties().deviceType) <
                                      typeRank(devices[chosen].getProperties().deviceType)) {
                    chosen = static_cast<int>(i);
                }
            }
            if (chosen < 0) {
                throw VulkanError("no usable Vulkan device: " + listing());
            }
            for (std::size_t i = 0; i < devices.size(); ++i) {
                if (static_cast<int>(i) == chosen) {
                    continue;
                }
                rejections_.push_back(names[i] + ": " +
                                      (reasons[i].empty()
                                           ? "a preferred device type was available (" +
                                                 vk::to_string(devices[chosen].getProperties().deviceType) + ")"
                                           : reasons[i]));
            }
        }

        deviceIndex_ = chosen;
        queueFamily_ = candidates[chosen].queueFamily;
        physicalDevice_ = std::move(devices[chosen]);

        const float priority = 1.0f;
        const vk::DeviceQueueCreateInfo queueInfo({}, queueFamily_, 1, &priority);
        // Timeline semaphores where the device has them (a host's frame sync; nothing facsmap computes depends on
        // it), and 64-bit integers with 64-bit buffer atomics (the renderer's compute rasteriser: depth | index
        // packed into one atomicMin).
        vk::PhysicalDeviceVulkan12Features vulkan12;
        vk::PhysicalDeviceFeatures core;
        if (physicalDevice_.getProperties().apiVersion >= VK_API_VERSION_1_2 && apiVersion >= VK_API_VERSION_1_2) {
            const auto features =
                physicalDevice_.getFeatures2<vk::PhysicalDeviceFeatures2, vk::PhysicalDeviceVulkan12Features>();
            const auto& has12 = features.get<vk::PhysicalDeviceVulkan12Features>();
            timelineSemaphores_ = has12.timelineSemaphore == VK_TRUE;
            vulkan12.timelineSemaphore = timelineSemaphores_ ? VK_TRUE : VK_FALSE;
            int64Atomics_ = has12.shaderBufferInt64Atomics == VK_TRUE &&
                            features.get<vk::PhysicalDeviceFeatures2>().features.shaderInt64 == VK_TRUE;
            vulkan12.shaderBufferInt64Atomics = int64Atomics_ ? VK_TRUE : VK_FALSE;
            core.shaderInt64 = int64Atomics_ ? VK_TRUE : VK_FALSE;
        }
        vk::DeviceCreateInfo deviceInfo({}, queueInfo, {}, {}, &core);
        if (timelineSemaphores_ || int64Atomics_) {
            deviceInfo.setPNext(&vulkan12);
        }
        device_ = vk::raii::Device(physicalDevice_, deviceInfo);
        queue_ = vk::raii::Queue(device_, queueFamily_, 0);
        finishSetup();
    });
}

Context::Context(const AdoptedDevice& adopted) : adopted_(true) {
    if (adopted.instance == VK_NULL_HANDLE || adopted.physicalDevice == VK_NULL_HANDLE ||
        adopted.device == VK_NULL_HANDLE || adopted.queue == VK_NULL_HANDLE) {
        throw InvalidInput("Context: an adopted device needs non-null instance, physical device, device and queue");
    }
    translateVkErrors("adopting the host's Vulkan device", [&] {
        const std::vector<std::string> missing = missingRequirements(adopted, false);
        if (!missing.empty()) {
            throw VulkanError("the host's Vulkan device cannot be adopted: " + joined(missing));
        }
        loader_ = std::make_unique<vk::raii::Context>();
        // Vulkan-Hpp's raii::Context takes a loader of the caller's only when built without its dynamic loader
        // tool, which would change the type for every translation unit of a host too. Its dispatchers are plain
        // tables it owns, so the host's entry points go into them before anything is loaded through them.
        if (adopted.getInstanceProcAddr != nullptr) {
            const_cast<vk::raii::ContextDispatcher*>(loader_->getDispatcher())->vkGetInstanceProcAddr =
                adopted.getInstanceProcAddr;
        }
        // The raii wrappers load their dispatch tables from the handles; ~Context() releases them unowned.
        instance_ = vk::raii::Instance(*loader_, adopted.instance);
        if (adopted.getDeviceProcAddr != nullptr) {
            const_cast<vk::raii::InstanceDispatcher*>(instance_.getDispatcher())->vkGetDeviceProcAddr =
                adopted.getDeviceProcAddr;
        }
        physicalDevice_ = vk::raii::PhysicalDevice(instance_, adopted.physicalDevice);
        device_ = vk::raii::Device(physicalDevice_, adopted.device);
        queue_ = vk::raii::Queue(device_, adopted.queue);
        if (adopted.pipelineCache != VK_NULL_HANDLE) {
            pipelineCache_ = vk::raii::PipelineCache(device_, adopted.pipelineCache);
        }
        queueFamily_ = adopted.queueFamily;
        timelineSemaphores_ = adopted.timelineSemaphores;
        int64Atomics_ = adopted.int64Atomics;
        allocator_ = reinterpret_cast<const vk::AllocationCallbacks*>(adopted.allocator);
        finishSetup();
    });
}

Context::~Context() {
    if (adopted_) {
        // Borrowed handles: drop them from the wrappers so that nothing of the host's is destroyed.
        (void)pipelineCache_.release();
        (void)queue_.release();
        (void)device_.release();
        (void)physicalDevice_.release();
        (void)instance_.release();
    } else if (*device_) {
        // Children are gone by contract, but the queue may still be busy with their last submission.
        (void)device_.getDispatcher()->vkDeviceWaitIdle(static_cast<VkDevice>(*device_));
    }
}

void Context::finishSetup() {
    properties_ = physicalDevice_.getProperties();
    memoryProperties_ = physicalDevice_.getMemoryProperties();
    const vk::QueueFamilyProperties family = physicalDevice_.getQueueFamilyProperties().at(queueFamily_);
    queueFlags_ = family.queueFlags;
    timestampValidBits_ = family.timestampValidBits;
}

void Context::log(LogLevel level, const std::string& line) const {
    if (log_) {
        log_(level, line);
    } else {
        std::cerr << "facsmap: " << line << "\n";
    }
}

std::string Context::lastValidationMessage() const {
    std::lock_guard<std::mutex> lock(messageMutex_);
    return lastMessage_;
}

void Context::recordValidationMessage(const char* text) {
    {
        std::lock_guard<std::mutex> lock(messageMutex_);
        lastMessage_ = text != nullptr ? text : "";
    }
    ++validationMessages_;
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::onDebugMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                       VkDebugUtilsMessageTypeFlagsEXT types,
                                                       const VkDebugUtilsMessengerCallbackDataEXT* data, void* self) {
    const char* text = data != nullptr && data->pMessage != nullptr ? data->pMessage : "(no message)";
    const bool error = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) != 0;
    const char* level = error ? "error" : "warning";
    // The loader's own general warnings ("env var 'VK_INSTANCE_LAYERS' defined and adding layers ...") report the
    // user's environment, not a misuse of Vulkan: shown, not counted. Its errors and everything else count.
    if (!error && types == VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT && data != nullptr &&
        data->pMessageIdName != nullptr && std::string_view(data->pMessageIdName) == "Loader Message") {
        static_cast<Context*>(self)->log(LogLevel::Warning, std::string("Vulkan loader warning: ") + text);
        return VK_FALSE;
    }
    static_cast<Context*>(self)->log(error ? LogLevel::Error : LogLevel::Warning,
                                     std::string("Vulkan validation ") + level + ": " + text);
    static_cast<Context*>(self)->recordValidationMessage(text);
    return VK_FALSE; // never abort the call: the message is the report
}

uint32_t Context::findMemoryType(uint32_t typeBits, vk::MemoryPropertyFlags required,
                                 vk::MemoryPropertyFlags preferred) const {
    std::optional<uint32_t> fallback;
    for (uint32_t i = 0; i < memoryProperties_.memoryTypeCount; ++i) {
        if ((typeBits & (1u << i)) == 0) {
            continue;
        }
        const vk::MemoryPropertyFlags flags = memoryProperties_.memoryTypes[i].propertyFlags;
        if ((flags & required) != required) {
            continue;
        }
        if ((flags & preferred) == preferred) {
            return i;
        }
        fallback = fallback.value_or(i);
    }
    if (!fallback) {
        throw VulkanError("no memory type with " + vk::to_string(required) + " on " + deviceName());
    }
    return *fallback;
}

vk::DeviceSize Context::heapBytesOfType(uint32_t type) const {
    if (type >= memoryProperties_.memoryTypeCount) {
        throw InvalidInput("Context::heapBytesOfType: memory type " + std::to_string(type) + " of " +
                           std::to_string(memoryProperties_.memoryTypeCount));
    }
    return memoryProperties_.memoryHeaps[memoryProperties_.memoryTypes[type].heapIndex].size;
}

void Context::throwIfLost(const char* what) const {
    if (deviceLost()) {
        throw DeviceLost::earlier(what);
    }
}

std::vector<std::string> missingRequirements(const AdoptedDevice& device, bool renderer) {
    std::vector<std::string> missing;
    if (device.instance == VK_NULL_HANDLE || device.physicalDevice == VK_NULL_HANDLE) {
        missing.emplace_back("no instance or physical device to check");
        return missing;
    }
    if (device.apiVersion != 0 && device.apiVersion < VK_API_VERSION_1_1) {
        missing.push_back("the instance was created for Vulkan " + versionString(device.apiVersion) +
                          " (VkApplicationInfo::apiVersion); facsmap's SPIR-V needs 1.1");
    }
    const vk::DispatchLoaderDynamic dispatch(
        device.instance, device.getInstanceProcAddr != nullptr ? device.getInstanceProcAddr : &vkGetInstanceProcAddr);
    const vk::PhysicalDevice physical(device.physicalDevice);
    const vk::PhysicalDeviceProperties props = physical.getProperties(dispatch);
    const std::string name = props.deviceName.data();
    if (props.apiVersion < VK_API_VERSION_1_1) {
        missing.push_back(name + " offers Vulkan " + versionString(props.apiVersion) + "; facsmap needs 1.1");
    }
    const std::vector<vk::QueueFamilyProperties> families = physical.getQueueFamilyProperties(dispatch);
    const std::string family = "queue family " + std::to_string(device.queueFamily);
    if (device.queueFamily >= families.size()) {
        missing.push_back(family + " does not exist (" + name + " has " + std::to_string(families.size()) + ")");
    } else {
        const vk::QueueFlags flags = families[device.queueFamily].queueFlags;
        if (!(flags & vk::QueueFlagBits::eCompute)) {
            missing.push_back(family + " cannot do compute (the player's kernels)");
        }
        if (renderer && !(flags & vk::QueueFlagBits::eGraphics)) {
            missing.push_back(family + " cannot do graphics (the offscreen renderer)");
        }
    }
    const auto bufferFeatures = [&](vk::Format format) {
        return physical.getFormatProperties(format, dispatch).bufferFeatures;
    };
    for (const vk::Format format : {vk::Format::eR32G32B32A32Uint, vk::Format::eR32Uint}) {
        if (!(bufferFeatures(format) & vk::FormatFeatureFlagBits::eUniformTexelBuffer)) {
            missing.push_back(vk::to_string(format) + " cannot be a uniform texel buffer (the player's dense map)");
        }
    }
    if (renderer && !(bufferFeatures(vk::Format::eR32G32B32Sfloat) & vk::FormatFeatureFlagBits::eVertexBuffer)) {
        missing.emplace_back("R32G32B32Sfloat cannot be a vertex attribute (the offscreen renderer's positions)");
    }
    return missing;
}

bool Context::uniformTexels(vk::Format format) const {
    return static_cast<bool>(physicalDevice_.getFormatProperties(format).bufferFeatures &
                             vk::FormatFeatureFlagBits::eUniformTexelBuffer);
}

} // namespace facsmap
