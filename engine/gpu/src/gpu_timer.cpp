#include "facsmap/gpu/gpu_timer.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <array>
#include <limits>

namespace facsmap {

GpuTimer::GpuTimer(const Context& context, uint32_t intervals) : context_(&context), intervals_(intervals) {
    if (intervals == 0) {
        throw InvalidInput("GpuTimer: 0 intervals");
    }
    if (context.timestampValidBits() == 0) {
        return; // a queue without timestamps: nothing is recorded, milliseconds() is NaN
    }
    translateVkErrors("creating a timestamp query pool", [&] {
        pool_ =
            vk::raii::QueryPool(context.device(), vk::QueryPoolCreateInfo({}, vk::QueryType::eTimestamp, 2 * intervals),
                                context.allocator());
    });
}

void GpuTimer::checkInterval(uint32_t interval) const {
    if (interval >= intervals_) {
        throw InvalidInput("GpuTimer: interval " + std::to_string(interval) + " of " + std::to_string(intervals_));
    }
}

void GpuTimer::reset(vk::CommandBuffer cmd) const {
    if (*pool_) {
        cmd.resetQueryPool(*pool_, 0, 2 * intervals_);
    }
}

void GpuTimer::start(vk::CommandBuffer cmd, uint32_t interval) const {
    checkInterval(interval);
    if (*pool_) {
        cmd.writeTimestamp(vk::PipelineStageFlagBits::eAllCommands, *pool_, 2 * interval);
    }
}

void GpuTimer::stop(vk::CommandBuffer cmd, uint32_t interval) const {
    checkInterval(interval);
    if (*pool_) {
        cmd.writeTimestamp(vk::PipelineStageFlagBits::eAllCommands, *pool_, 2 * interval + 1);
    }
}

double GpuTimer::milliseconds(uint32_t interval) const {
    checkInterval(interval);
    if (!*pool_) {
        return std::numeric_limits<double>::quiet_NaN();
    }
    std::array<uint64_t, 2> ticks{};
    const VkResult result = translateVkErrors("reading timestamps", [&] {
        return context_->device().getDispatcher()->vkGetQueryPoolResults(
            static_cast<VkDevice>(*context_->device()), static_cast<VkQueryPool>(*pool_), 2 * interval, 2,
            sizeof(ticks), ticks.data(), sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
    });
    checkVk(static_cast<vk::Result>(result), "reading timestamps");
    const uint32_t bits = context_->timestampValidBits();
    const uint64_t mask = bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1;
    // Masked difference: correct across one wrap of a counter narrower than 64 bits.
    const uint64_t elapsed = (ticks[1] - ticks[0]) & mask;
    return static_cast<double>(elapsed) * context_->timestampPeriod() * 1e-6;
}

} // namespace facsmap
