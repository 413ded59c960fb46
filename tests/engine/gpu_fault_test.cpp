// GPU faults (issue 21) injected by VK_LAYER_FACSMAP_fault (tests/engine/fault_layer) under the real loader and
// lavapipe: a device heap too small for a rig, and a device lost in the middle of playback on a host's own device.
// The executable puts the layer under every instance it creates (VK_ADD_LAYER_PATH, VK_INSTANCE_LAYERS, set before
// main); each test turns its fault on through the layer's environment variables before it creates the device.

#include "scoped_env.hpp"
#include "vulkan_fixture.hpp"

#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/vulkan_error.hpp"
#include "facsmap/playback/player.hpp"
#include "facsmap/rig/playback_rig.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <string>
#include <vector>

namespace facsmap::test {
namespace {

constexpr vk::DeviceSize kMiB = vk::DeviceSize{1} << 20;

// Before any test creates an instance: the loader reads both at vkCreateInstance.
const bool layerLoaded = [] {
    ::setenv("VK_ADD_LAYER_PATH", FACSMAP_FAULT_LAYER_DIR, 1);
    ::setenv("VK_INSTANCE_LAYERS", "VK_LAYER_FACSMAP_fault", 1);
    return true;
}();

PlaybackRig sampledPlaybackRig(std::size_t densePoints) {
    SampledRigOptions options;
    options.densePoints = densePoints;
    return buildPlaybackRig(makeSyntheticSampledRig(30, options));
}

// The device-local heap as the device reports it: the layer clamps it when its memory fault is on.
vk::DeviceSize deviceLocalHeap(const Context& context) {
    return context.heapBytesOfType(context.findMemoryType(~0u, vk::MemoryPropertyFlagBits::eDeviceLocal));
}

template <class Body> std::string refusal(Body body) {
    try {
        body();
    } catch (const OutOfDeviceMemory& e) {
        return e.what();
    }
    return "(no OutOfDeviceMemory thrown)";
}

TEST(GpuFaults, AllocationsBeyondTheHeapAreRefusedWithTheirSizes) {
    const ScopedEnv limit("FACSMAP_FAULT_DEVICE_MEMORY_BYTES", std::to_string(16 * kMiB).c_str());
    const Context context(validatedOptions());
    ASSERT_EQ(deviceLocalHeap(context), 16 * kMiB)
        << "VK_LAYER_FACSMAP_fault is not loaded (ctest sets VK_ADD_LAYER_PATH and VK_INSTANCE_LAYERS)";

    const std::string tooLarge = refusal([&] { DeviceBuffer buffer(context, 32 * kMiB); });
    EXPECT_NE(tooLarge.find("one allocation of 32.0 MiB"), std::string::npos) << tooLarge;
    EXPECT_NE(tooLarge.find("heap holds 16.0 MiB"), std::string::npos) << tooLarge;
    {
        const DeviceBuffer first(context, 10 * kMiB);
        EXPECT_EQ(context.allocatedBytes(), first.size());
        const std::string full = refusal([&] { DeviceBuffer second(context, 10 * kMiB); });
        EXPECT_NE(full.find("10.0 MiB more asked for"), std::string::npos) << full;
        EXPECT_NE(full.find("facsmap has 10.0 MiB"), std::string::npos) << full;
        EXPECT_NE(full.find("ErrorOutOfDeviceMemory"), std::string::npos) << full;
    }
    EXPECT_EQ(context.allocatedBytes(), 0u);
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

TEST(GpuFaults, ARigTooLargeForTheDeviceIsRefusedAndASmallerOneStillPlays) {
    const ScopedEnv limit("FACSMAP_FAULT_DEVICE_MEMORY_BYTES", std::to_string(24 * kMiB).c_str());
    const Context context(validatedOptions());
    ASSERT_EQ(deviceLocalHeap(context), 24 * kMiB) << "VK_LAYER_FACSMAP_fault is not loaded";

    const PlaybackRig large = sampledPlaybackRig(600'000); // 24 B records + 2 x 16 B outputs a dense vertex
    const std::string message = refusal([&] { Player player(context, large); });
    EXPECT_NE(message.find("the player of a rig of 600000 dense"), std::string::npos) << message;
    EXPECT_NE(message.find("does not fit: out of device memory"), std::string::npos) << message;
    EXPECT_NE(message.find("heap holds 24.0 MiB"), std::string::npos) << message;
    EXPECT_EQ(context.allocatedBytes(), 0u) << "the refused player left memory allocated";

    // Nothing of the refused player is left behind: the same device plays a rig that fits.
    const PlaybackRig small = sampledPlaybackRig(5'000);
    PlayerOptions options;
    options.readback = true;
    Player player(context, small, options);
    player.setRecipe(builtinRecipe("happiness"));
    const PlayerFrame frame = player.submit(1.0);
    player.wait(frame);
    std::vector<float> positions;
    std::vector<float> normals;
    player.download(frame, positions, normals);
    ASSERT_EQ(positions.size(), 3 * small.denseVertices);
    EXPECT_TRUE(std::isfinite(positions.front()));
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

// A host application's own instance (with validation and its own messenger) and device, as an engine makes them.
class HostDevice {
  public:
    HostDevice() {
        VkApplicationInfo app{};
        app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
        app.apiVersion = VK_API_VERSION_1_1;
        const char* layer = "VK_LAYER_KHRONOS_validation";
        const char* extension = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
        VkInstanceCreateInfo instanceInfo{};
        instanceInfo.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
        instanceInfo.pApplicationInfo = &app;
        instanceInfo.enabledLayerCount = 1;
        instanceInfo.ppEnabledLayerNames = &layer;
        instanceInfo.enabledExtensionCount = 1;
        instanceInfo.ppEnabledExtensionNames = &extension;
        EXPECT_EQ(vkCreateInstance(&instanceInfo, nullptr, &instance), VK_SUCCESS);
        VkDebugUtilsMessengerCreateInfoEXT messengerInfo{};
        messengerInfo.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
        messengerInfo.messageSeverity =
            VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
        messengerInfo.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                                    VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
        messengerInfo.pfnUserCallback = &HostDevice::onMessage;
        messengerInfo.pUserData = this;
        const auto createMessenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
        EXPECT_EQ(createMessenger(instance, &messengerInfo, nullptr, &messenger), VK_SUCCESS);
        uint32_t count = 1;
        const VkResult enumerated = vkEnumeratePhysicalDevices(instance, &count, &physical);
        EXPECT_TRUE(enumerated == VK_SUCCESS || enumerated == VK_INCOMPLETE);
        uint32_t familyCount = 0;
        vkGetPhysicalDeviceQueueFamilyProperties(physical, &familyCount, nullptr);
        std::vector<VkQueueFamilyProperties> families(familyCount);
        vkGetPhysicalDeviceQueueFamilyProperties(physical, &familyCount, families.data());
        while (family < familyCount && (families[family].queueFlags & VK_QUEUE_COMPUTE_BIT) == 0) {
            ++family;
        }
        const float priority = 1.0f;
        VkDeviceQueueCreateInfo queueInfo{};
        queueInfo.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
        queueInfo.queueFamilyIndex = family;
        queueInfo.queueCount = 1;
        queueInfo.pQueuePriorities = &priority;
        VkDeviceCreateInfo deviceInfo{};
        deviceInfo.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
        deviceInfo.queueCreateInfoCount = 1;
        deviceInfo.pQueueCreateInfos = &queueInfo;
        EXPECT_EQ(vkCreateDevice(physical, &deviceInfo, nullptr, &device), VK_SUCCESS);
        vkGetDeviceQueue(device, family, 0, &queue);
    }
    ~HostDevice() {
        vkDestroyDevice(device, nullptr);
        const auto destroyMessenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
            vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
        destroyMessenger(instance, messenger, nullptr);
        vkDestroyInstance(instance, nullptr);
    }
    HostDevice(const HostDevice&) = delete;
    HostDevice& operator=(const HostDevice&) = delete;

    AdoptedDevice adopted() const { return AdoptedDevice{instance, physical, device, queue, family}; }

    VkInstance instance = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
    VkPhysicalDevice physical = VK_NULL_HANDLE;
    VkDevice device = VK_NULL_HANDLE;
    VkQueue queue = VK_NULL_HANDLE;
    uint32_t family = 0;
    std::atomic<int> validationMessages{0};
    std::string lastMessage;

  private:
    static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                    VkDebugUtilsMessageTypeFlagsEXT,
                                                    const VkDebugUtilsMessengerCallbackDataEXT* data, void* self) {
        auto* host = static_cast<HostDevice*>(self);
        host->lastMessage = data->pMessage;
        ++host->validationMessages;
        return VK_FALSE;
    }
};

template <class Body> std::string lostMessage(Body body) {
    try {
        body();
    } catch (const DeviceLost& e) {
        return e.what();
    }
    return "(no DeviceLost thrown)";
}

TEST(GpuFaults, ALostDeviceIsReportedAndTheHostCarriesOn) {
    const PlaybackRig rig = sampledPlaybackRig(5'000);
    {
        HostDevice host;
        {
            const Context context(host.adopted());
            Player player(context, rig);
            player.setRecipe(builtinRecipe("happiness"));
            for (int k = 0; k < 3; ++k) {
                player.wait(player.submit(0.1 * k));
            }
            // The driver resets under the player: the next frame is refused as lost, and so is all that follows.
            const ScopedEnv lose("FACSMAP_FAULT_LOSE_DEVICE_AFTER_SUBMITS", "0");
            const std::string lost = lostMessage([&] { (void)player.submit(0.4); });
            EXPECT_NE(lost.find("the Vulkan device was lost while submitting a frame of the player"), std::string::npos)
                << lost;
            EXPECT_TRUE(context.deviceLost());
            const std::string later = lostMessage([&] { (void)player.submit(0.5); });
            EXPECT_NE(later.find("lost earlier"), std::string::npos) << later;
            const std::string upload = lostMessage([&] {
                Buffer<float> buffer(context, 16);
                buffer.upload(std::vector<float>(16, 1.0f));
            });
            EXPECT_NE(upload.find("lost earlier"), std::string::npos) << upload;
            EXPECT_THROW(player.setRecipe(builtinRecipe("sadness")), DeviceLost);
        } // the player and the context go without throwing or waiting forever
        EXPECT_EQ(vkDeviceWaitIdle(host.device), VK_ERROR_DEVICE_LOST) << "the host sees the loss too";
        EXPECT_EQ(host.validationMessages.load(), 0) << host.lastMessage;
    } // the host destroys its device and instance
    // The process carries on: a new device plays the same rig.
    const Context fresh(validatedOptions());
    Player player(fresh, rig);
    player.setRecipe(builtinRecipe("happiness"));
    player.wait(player.submit(1.0));
    EXPECT_FALSE(fresh.deviceLost());
    EXPECT_EQ(fresh.validationMessageCount(), 0u) << fresh.lastValidationMessage();
}

// A queue without timestamps (some compute-only and mobile queues): facsmap plays and renders on it, and GPU times read
// NaN instead of failing.
TEST(GpuFaults, AQueueWithoutTimestampsStillPlays) {
    const ScopedEnv noTimestamps("FACSMAP_FAULT_NO_TIMESTAMPS", "1");
    const Context context(validatedOptions());
    ASSERT_EQ(context.timestampValidBits(), 0u) << "VK_LAYER_FACSMAP_fault is not loaded";
    Player player(context, sampledPlaybackRig(5'000));
    player.setRecipe(builtinRecipe("happiness"));
    const PlayerFrame frame = player.submit(1.0);
    player.wait(frame);
    EXPECT_TRUE(std::isnan(player.gpuMilliseconds(frame)));
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

} // namespace
} // namespace facsmap::test
