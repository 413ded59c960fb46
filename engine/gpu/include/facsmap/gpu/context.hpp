#pragma once
/// @file
/// Context: the Vulkan instance, physical device, logical device and compute queue every engine object uses.
/// Created headless (no window system, no surface extension), or adopting a host application's handles.

#include "facsmap/gpu/vulkan_error.hpp"

#include <vulkan/vulkan_raii.hpp>

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace facsmap {

/// How bad a message of facsmap's is.
enum class LogLevel {
    Warning, ///< a validation warning, or the loader's note about the environment
    Error,   ///< a validation error
};

/// Receives a Context's messages (validation findings, the loader's notes), one line each without a trailing newline,
/// on the thread that made the Vulkan call that caused it. It must not throw or call back into Vulkan.
using LogCallback = std::function<void(LogLevel level, std::string_view message)>;

/// How a headless Context is created.
struct ContextOptions {
    /// Enable VK_LAYER_KHRONOS_validation and a debug messenger. Also enabled when the environment has
    /// FACSMAP_VALIDATION=1.
    bool validation = false;
    /// Device selector: an index into vkEnumeratePhysicalDevices or a case-insensitive substring of the device
    /// name. Empty: FACSMAP_DEVICE from the environment, and if that is unset the best device by type
    /// (discrete GPU, integrated GPU, virtual GPU, CPU).
    std::string device;
    /// Application name given to the driver.
    std::string applicationName = "facsmap";
    /// Where messages go (a host's log); empty: stderr, each line prefixed "facsmap: ".
    LogCallback log;
};

/// A host application's Vulkan objects that a Context uses without owning them (they are never destroyed by
/// facsmap). The device must have been created with at least one queue of `queueFamily`, and everything
/// missingRequirements() lists must be met (Vulkan 1.1, compute on the family, the texel formats of the player).
/// Timestamps are optional: without them GPU times read NaN.
struct AdoptedDevice {
    VkInstance instance = VK_NULL_HANDLE;
    VkPhysicalDevice physicalDevice = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    uint32_t queueFamily = 0;
    /// The instance's VkApplicationInfo::apiVersion: facsmap's SPIR-V needs 1.1, and an instance made for 1.0 is
    /// refused by name. 0: not told (taken as 1.1).
    uint32_t apiVersion = 0;
    /// The host created the device with VkPhysicalDeviceVulkan12Features::timelineSemaphore (or the extension's):
    /// then submit() takes timeline values.
    bool timelineSemaphores = false;
    /// The host enabled VkPhysicalDeviceFeatures::shaderInt64 and VkPhysicalDeviceVulkan12Features::
    /// shaderBufferInt64Atomics (or VK_KHR_shader_atomic_int64's): then the renderer may rasterise in compute.
    bool int64Atomics = false;
    /// The host's loader entry point (a volk-style loader, or a layer of its own): every instance and device function
    /// facsmap calls through its Context (queue submits, allocations, pipelines, waits) is loaded through it.
    /// Null: the system loader's (libvulkan.so.1). Command-buffer recording (vkCmd*) goes through the system
    /// loader's trampolines either way, which dispatch on the handle, so they reach the same driver.
    PFN_vkGetInstanceProcAddr getInstanceProcAddr = nullptr;
    /// The host's vkGetDeviceProcAddr; null: what getInstanceProcAddr gives for "vkGetDeviceProcAddr".
    PFN_vkGetDeviceProcAddr getDeviceProcAddr = nullptr;
    /// A pipeline cache of the host's on `device` that facsmap's pipelines are created with (never destroyed by
    /// facsmap; the host saves its data as it does its own). Null: none.
    VkPipelineCache pipelineCache = VK_NULL_HANDLE;
    /// The host's host-memory allocation callbacks: every Vulkan object facsmap creates (and destroys) on the
    /// device, device memory included, is created with them. Must outlive the Context and everything made on it.
    /// Null: the driver's own.
    const VkAllocationCallbacks* allocator = nullptr;
};

/// Every requirement facsmap has of `device` (instance, physical device and queue family; the device and queue
/// handles are not needed) that it does not meet, one phrase each, all at once ("queue family 1 cannot do compute
/// (the player's kernels)"); empty when every one is met. `renderer`: also what the offscreen renderer needs
/// (graphics on the family, its vertex formats). For a host choosing a device and family before it adopts one;
/// Context(AdoptedDevice) refuses with the same list (playback's part).
std::vector<std::string> missingRequirements(const AdoptedDevice& device, bool renderer = true);

/// Owns (or borrows, see AdoptedDevice) the Vulkan instance and device. Engine objects keep a reference to the
/// Context they were created with, so it must outlive them; it is neither copyable nor movable.
/// Thread safety: the const queries (properties, limits, allocatedBytes, deviceLost, validation counts) may be called
/// from any thread; everything that submits to queue() (every engine object's uploads, frames and waits) is not
/// synchronised, so one thread at a time uses a Context and the objects made on it. A host that submits to the same
/// queue from another thread must serialise those submits with facsmap's calls (Vulkan requires it of a VkQueue).
class Context {
  public:
    /// Creates an instance (API 1.3 where the loader has it, else 1.2 or 1.1) and a device with one compute queue.
    /// @throws VulkanError when no device qualifies (the message lists every device and why it was rejected),
    ///         when the selector matches no device, or when validation is asked for and the layer is missing.
    explicit Context(const ContextOptions& options = {});

    /// Adopts a host's instance, physical device, device and queue. Nothing of them is destroyed by ~Context().
    /// Validation is the host's business here: validationMessageCount() stays 0.
    /// @throws InvalidInput on null handles; VulkanError listing every unmet requirement (missingRequirements with
    ///         renderer = false).
    explicit Context(const AdoptedDevice& adopted);

    ~Context();
    Context(const Context&) = delete;
    Context& operator=(const Context&) = delete;
    Context(Context&&) = delete;
    Context& operator=(Context&&) = delete;

    const vk::raii::Instance& instance() const { return instance_; }
    const vk::raii::PhysicalDevice& physicalDevice() const { return physicalDevice_; }
    const vk::raii::Device& device() const { return device_; }
    const vk::raii::Queue& queue() const { return queue_; }
    uint32_t queueFamily() const { return queueFamily_; }
    /// What queue() can do (a graphics family takes the vertex-input barrier of Player::record, and the renderer).
    vk::QueueFlags queueFlags() const { return queueFlags_; }
    /// False when the handles were adopted from a host.
    bool ownsDevice() const { return !adopted_; }
    /// The host's pipeline cache (AdoptedDevice::pipelineCache), or null: what every pipeline is created with.
    const vk::raii::PipelineCache* pipelineCache() const { return *pipelineCache_ ? &pipelineCache_ : nullptr; }

    const vk::PhysicalDeviceProperties& properties() const { return properties_; }
    const vk::PhysicalDeviceLimits& limits() const { return properties_.limits; }
    std::string deviceName() const { return properties_.deviceName.data(); }
    /// Index of the chosen device in vkEnumeratePhysicalDevices order (-1 when adopted).
    int deviceIndex() const { return deviceIndex_; }
    /// True for a CPU implementation such as lavapipe.
    bool isCpu() const { return properties_.deviceType == vk::PhysicalDeviceType::eCpu; }
    vk::DeviceSize maxStorageBufferRange() const { return properties_.limits.maxStorageBufferRange; }
    /// Nanoseconds per timestamp tick.
    double timestampPeriod() const { return properties_.limits.timestampPeriod; }
    /// Valid bits of timestamps written on queue() (64 on most devices; 0: no timestamps, GPU times read NaN).
    uint32_t timestampValidBits() const { return timestampValidBits_; }
    /// Whether the device was created with timeline semaphores (a headless Context enables them where the device
    /// has Vulkan 1.2; an adopted one as AdoptedDevice says).
    bool timelineSemaphores() const { return timelineSemaphores_; }
    /// Whether shaders may use 64-bit integers and 64-bit atomics on storage buffers (the renderer's compute
    /// rasteriser; a headless Context enables both where the device has Vulkan 1.2 and them; an adopted one as
    /// AdoptedDevice says).
    bool int64Atomics() const { return int64Atomics_; }
    /// Whether `format` may back a uniform texel buffer (samplerBuffer) on this device.
    bool uniformTexels(vk::Format format) const;

    /// Devices that were not chosen, each as "name: reason" (empty when adopted).
    const std::vector<std::string>& rejectionReasons() const { return rejections_; }

    bool validationEnabled() const { return static_cast<bool>(*messenger_); }
    /// Validation warnings and errors reported since creation (the loader's general warnings, such as the layers an
    /// environment variable added, are printed but not counted).
    std::size_t validationMessageCount() const { return validationMessages_.load(); }
    /// The most recent validation warning or error ("" if none).
    std::string lastValidationMessage() const;

    /// First memory type in `typeBits` having all of `required`, preferring one that also has `preferred`.
    /// @throws VulkanError when none has `required`.
    uint32_t findMemoryType(uint32_t typeBits, vk::MemoryPropertyFlags required,
                            vk::MemoryPropertyFlags preferred = {}) const;
    /// Size of the heap memory type `type` lives in, as the device reports it.
    vk::DeviceSize heapBytesOfType(uint32_t type) const;
    /// The allocation callbacks every Vulkan object of facsmap's on this device is created with (AdoptedDevice's;
    /// null for a Context that made its own device).
    const vk::AllocationCallbacks* allocator() const { return allocator_; }
    /// Device memory facsmap's objects on this Context hold now (every DeviceMemory).
    vk::DeviceSize allocatedBytes() const { return allocated_.load(); }
    /// Device memory allocations facsmap's objects on this Context hold now (vkAllocateMemory calls not yet freed).
    std::size_t allocationCount() const { return allocations_.load(); }

    /// True once a submit or wait on this Context's device returned VK_ERROR_DEVICE_LOST: every later frame, upload
    /// or render refuses at once with DeviceLost (facsmap/gpu/vulkan_error.hpp).
    bool deviceLost() const { return lost_.load(); }
    /// Records the loss (the frame ring and the command runner call it when they see one).
    void markDeviceLost() const { lost_.store(true); }
    /// Throws DeviceLost naming `what` when the device was lost earlier.
    void throwIfLost(const char* what) const;

  private:
    friend class DeviceMemory;
    /// `bytes` > 0: one allocation made; < 0: one freed.
    void countAllocation(std::int64_t bytes) const {
        allocated_ += static_cast<vk::DeviceSize>(bytes);
        if (bytes > 0) {
            ++allocations_;
        } else if (bytes < 0) {
            --allocations_;
        }
    }

    static VKAPI_ATTR VkBool32 VKAPI_CALL onDebugMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                         VkDebugUtilsMessageTypeFlagsEXT types,
                                                         const VkDebugUtilsMessengerCallbackDataEXT* data, void* self);
    void recordValidationMessage(const char* text);
    void log(LogLevel level, const std::string& line) const;
    void finishSetup();

    // Declaration order is destruction order in reverse: device before instance, messenger last-but-one.
    std::unique_ptr<vk::raii::Context> loader_;
    vk::raii::Instance instance_{nullptr};
    vk::raii::DebugUtilsMessengerEXT messenger_{nullptr};
    vk::raii::PhysicalDevice physicalDevice_{nullptr};
    vk::raii::Device device_{nullptr};
    vk::raii::Queue queue_{nullptr};
    vk::raii::PipelineCache pipelineCache_{nullptr}; // borrowed from the host, released unowned
    const vk::AllocationCallbacks* allocator_ = nullptr;
    uint32_t queueFamily_ = 0;
    vk::QueueFlags queueFlags_{};
    uint32_t timestampValidBits_ = 0;
    bool timelineSemaphores_ = false;
    bool int64Atomics_ = false;
    int deviceIndex_ = -1;
    bool adopted_ = false;
    vk::PhysicalDeviceProperties properties_{};
    vk::PhysicalDeviceMemoryProperties memoryProperties_{};
    std::vector<std::string> rejections_;
    LogCallback log_;

    mutable std::atomic<vk::DeviceSize> allocated_{0};
    mutable std::atomic<std::size_t> allocations_{0};
    mutable std::atomic<bool> lost_{false};
    std::atomic<std::size_t> validationMessages_{0};
    mutable std::mutex messageMutex_;
    std::string lastMessage_;
};

/// translateVkErrors for work on `context`'s queue: refused at once (DeviceLost) when the device was lost before, and
/// a loss it meets is recorded in the Context, so every later frame, upload or render is refused the same way.
template <class Body> decltype(auto) onDevice(const Context& context, const char* what, Body&& body) {
    context.throwIfLost(what);
    try {
        return translateVkErrors(what, std::forward<Body>(body));
    } catch (const DeviceLost&) {
        context.markDeviceLost();
        throw;
    }
}

} // namespace facsmap
