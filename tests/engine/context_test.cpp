#include "host_device.hpp"
#include "scoped_env.hpp"
#include "vulkan_fixture.hpp"

#include "facsmap/gpu/buffer.hpp"
#include "facsmap/gpu/context.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <gtest/gtest.h>

#include <cctype>
#include <cstdlib>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

namespace facsmap::test {
namespace {

std::string lower(std::string s) {
    for (char& c : s) {
        c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    return s;
}

void expectNoValidationMessages(const Context& context) {
    EXPECT_EQ(context.validationMessageCount(), 0u) << context.lastValidationMessage();
}

// An invalid call the validation layer reports: a buffer with no usage flags
// (VUID-VkBufferCreateInfo-usage-requiredbitmask).
void makeAnInvalidBuffer(const Context& context) {
    VkBufferCreateInfo info{};
    info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
    info.size = 64;
    info.usage = 0;
    VkBuffer buffer = VK_NULL_HANDLE;
    const VkDevice device = static_cast<VkDevice>(*context.device());
    if (context.device().getDispatcher()->vkCreateBuffer(device, &info, nullptr, &buffer) == VK_SUCCESS) {
        context.device().getDispatcher()->vkDestroyBuffer(device, buffer, nullptr);
    }
}

using ContextTest = VulkanTest;

TEST_F(ContextTest, HeadlessContextReportsDeviceAndLimits) {
    EXPECT_TRUE(ctx().validationEnabled());
    EXPECT_TRUE(ctx().ownsDevice());
    EXPECT_FALSE(ctx().deviceName().empty());
    EXPECT_GE(ctx().properties().apiVersion, VK_API_VERSION_1_1);
    EXPECT_GE(ctx().maxStorageBufferRange(), vk::DeviceSize{1} << 27); // the spec minimum is 2^27
    EXPECT_GT(ctx().timestampPeriod(), 0.0);
    EXPECT_GT(ctx().timestampValidBits(), 0u);
    EXPECT_GE(ctx().limits().maxComputeWorkGroupCount[0], 65535u);
    EXPECT_GE(ctx().deviceIndex(), 0);
    if (lower(ctx().deviceName()).find("llvmpipe") != std::string::npos) {
        EXPECT_TRUE(ctx().isCpu());
    }
}

TEST_F(ContextTest, SelectsDeviceByIndexZero) {
    const Context context(validatedOptions("0"));
    EXPECT_EQ(context.deviceIndex(), 0);
    const std::size_t deviceCount = vk::raii::PhysicalDevices(context.instance()).size();
    EXPECT_EQ(context.rejectionReasons().size(), deviceCount - 1);
    for (const std::string& reason : context.rejectionReasons()) {
        EXPECT_NE(reason.find("not selected"), std::string::npos) << reason;
    }
    expectNoValidationMessages(context);
}

TEST_F(ContextTest, SelectsDeviceByNameFromEnvironment) {
    // A substring of the default device's name, in another case: matching ignores case.
    const std::string name = ctx().deviceName();
    const std::string needle = name.substr(0, std::min<std::size_t>(name.size(), 6));
    std::string upper = needle;
    for (char& c : upper) {
        c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    }
    const ScopedEnv env("FACSMAP_DEVICE", upper.c_str());
    const Context context(validatedOptions());
    EXPECT_NE(lower(context.deviceName()).find(lower(needle)), std::string::npos);
    expectNoValidationMessages(context);
}

TEST_F(ContextTest, SelectsLavapipeByName) {
    if (lower(ctx().deviceName()).find("llvmpipe") == std::string::npos) {
        GTEST_SKIP() << "lavapipe is not the default device here (" << ctx().deviceName() << ")";
    }
    const ScopedEnv env("FACSMAP_DEVICE", "llvmpipe");
    const Context context(validatedOptions());
    EXPECT_TRUE(context.isCpu());
    expectNoValidationMessages(context);
}

TEST_F(ContextTest, UnknownDeviceNameIsAClearError) {
    const ScopedEnv env("FACSMAP_DEVICE", "no-such-gpu-xyz");
    try {
        const Context context(validatedOptions());
        FAIL() << "a device selector that matches nothing must throw";
    } catch (const VulkanError& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("FACSMAP_DEVICE"), std::string::npos) << what;
        EXPECT_NE(what.find("no-such-gpu-xyz"), std::string::npos) << what;
        EXPECT_NE(what.find(ctx().deviceName()), std::string::npos) << "the message lists the devices: " << what;
    }
}

TEST_F(ContextTest, DeviceIndexOutOfRangeIsAClearError) {
    try {
        const Context context(validatedOptions("97"));
        FAIL() << "index 97 must not exist";
    } catch (const VulkanError& e) {
        EXPECT_NE(std::string(e.what()).find("no device with that index"), std::string::npos) << e.what();
    }
}

TEST_F(ContextTest, OptionOverridesEnvironment) {
    const ScopedEnv env("FACSMAP_DEVICE", "no-such-gpu-xyz");
    const Context context(validatedOptions("0"));
    EXPECT_EQ(context.deviceIndex(), 0);
    expectNoValidationMessages(context);
}

TEST_F(ContextTest, FindsMemoryTypesOrThrows) {
    const uint32_t type = ctx().findMemoryType(~0u, vk::MemoryPropertyFlagBits::eHostVisible);
    EXPECT_LT(type, 32u);
    EXPECT_THROW((void)ctx().findMemoryType(0u, {}), VulkanError);
}

// The messenger must really count: an invalid call (a buffer with no usage flags) is reported.
TEST(ContextValidation, CountsValidationErrors) {
    const Context context(validatedOptions());
    ASSERT_TRUE(context.validationEnabled());
    EXPECT_EQ(context.validationMessageCount(), 0u);
    makeAnInvalidBuffer(context);
    EXPECT_GE(context.validationMessageCount(), 1u);
    EXPECT_NE(context.lastValidationMessage().find("usage"), std::string::npos) << context.lastValidationMessage();
}

// A host's log receives the messages instead of stderr, with their level.
TEST(ContextValidation, MessagesGoToTheHostsLog) {
    ContextOptions options = validatedOptions();
    std::vector<std::pair<LogLevel, std::string>> logged;
    options.log = [&](LogLevel level, std::string_view message) { logged.emplace_back(level, std::string(message)); };
    const Context context(options);
    const std::size_t before = logged.size(); // the loader may note the environment's layers
    makeAnInvalidBuffer(context);
    ASSERT_GT(logged.size(), before);
    EXPECT_EQ(logged.back().first, LogLevel::Error);
    EXPECT_EQ(logged.back().second.rfind("Vulkan validation error: ", 0), 0u) << logged.back().second;
    EXPECT_NE(logged.back().second.find("usage"), std::string::npos) << logged.back().second;
    EXPECT_GE(context.validationMessageCount(), 1u);
}

TEST(ContextAdoption, RejectsNullHandles) { EXPECT_THROW(Context(AdoptedDevice{}), InvalidInput); }

// A host creates its own instance and device with the plain C API; facsmap borrows them, works, and leaves them
// alive and usable for the host to destroy.
TEST(ContextAdoption, BorrowsHostDeviceWithoutDestroyingIt) {
    HostDevice host;
    {
        const Context context(host.adopted());
        EXPECT_FALSE(context.ownsDevice());
        EXPECT_EQ(*context.device(), vk::Device(host.device));
        Buffer<int> buffer(context, 257);
        std::vector<int> values(257);
        std::iota(values.begin(), values.end(), -100);
        buffer.upload(values);
        EXPECT_EQ(buffer.download(), values);
    }
    // Still alive: the host can use its objects (and ~HostDevice destroys them).
    EXPECT_EQ(vkDeviceWaitIdle(host.device), VK_SUCCESS);
    EXPECT_EQ(vkQueueWaitIdle(host.queue), VK_SUCCESS);
    EXPECT_EQ(host.validationMessages.load(), 0) << host.lastMessage;
}

// What a host can ask before it adopts: every unmet requirement at once, in words; adoption refuses with the same.
TEST_F(ContextTest, MissingRequirementsAreListedAllAtOnce) {
    AdoptedDevice device;
    device.instance = *ctx().instance();
    device.physicalDevice = *ctx().physicalDevice();
    device.queueFamily = ctx().queueFamily();
    EXPECT_TRUE(missingRequirements(device).empty());
    device.apiVersion = VK_API_VERSION_1_0;
    device.queueFamily = 99;
    const std::vector<std::string> missing = missingRequirements(device);
    ASSERT_EQ(missing.size(), 2u);
    EXPECT_NE(missing[0].find("the instance was created for Vulkan 1.0"), std::string::npos) << missing[0];
    EXPECT_NE(missing[1].find("queue family 99 does not exist"), std::string::npos) << missing[1];
    device.device = *ctx().device();
    device.queue = *ctx().queue();
    try {
        const Context adopted(device);
        FAIL() << "an instance made for Vulkan 1.0 was adopted";
    } catch (const VulkanError& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find("cannot be adopted: the instance was created for Vulkan 1.0"), std::string::npos)
            << message;
        EXPECT_NE(message.find("; queue family 99 does not exist"), std::string::npos) << message;
    }
}

} // namespace
} // namespace facsmap::test
