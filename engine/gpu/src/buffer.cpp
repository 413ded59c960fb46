#include "facsmap/gpu/buffer.hpp"

#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/vulkan_error.hpp"

#include <algorithm>
#include <cstring>

namespace facsmap {
namespace {

// A staging chunk takes at most an eighth of the host-visible heap: on a small heap the chunks get smaller (more
// copies), not an allocation that cannot succeed.
vk::DeviceSize stagingChunk(const Context& context, vk::DeviceSize stagingBytes) {
    const vk::MemoryPropertyFlags hostVisible =
        vk::MemoryPropertyFlagBits::eHostVisible | vk::MemoryPropertyFlagBits::eHostCoherent;
    const vk::DeviceSize heap = context.heapBytesOfType(context.findMemoryType(~0u, hostVisible));
    return std::max<vk::DeviceSize>(std::min(stagingBytes, heap / 8) / 4 * 4, 4);
}

} // namespace

DeviceBuffer::DeviceBuffer(const Context& context, vk::DeviceSize bytes, MemoryPlacement placement,
                           vk::BufferUsageFlags extraUsage)
    : context_(&context), size_(bytes), placement_(placement) {
    if (bytes == 0) {
        throw InvalidInput("DeviceBuffer: size 0");
    }
    translateVkErrors("creating a device buffer", [&] {
        const vk::BufferUsageFlags usage = vk::BufferUsageFlagBits::eStorageBuffer |
                                           vk::BufferUsageFlagBits::eTransferSrc |
                                           vk::BufferUsageFlagBits::eTransferDst | extraUsage;
        buffer_ = vk::raii::Buffer(
            context.device(), vk::BufferCreateInfo({}, bytes, usage, vk::SharingMode::eExclusive), context.allocator());
        const vk::MemoryRequirements req = buffer_.getMemoryRequirements();
        uint32_t type = 0;
        if (placement == MemoryPlacement::DeviceLocal) {
            type = context.findMemoryType(req.memoryTypeBits, {}, vk::MemoryPropertyFlagBits::eDeviceLocal);
        } else {
            type = context.findMemoryType(req.memoryTypeBits,
                                          vk::MemoryPropertyFlagBits::eHostVisible |
                                              vk::MemoryPropertyFlagBits::eHostCoherent,
                                          vk::MemoryPropertyFlagBits::eHostCached);
        }
        memory_.emplace(context, req, type);
        buffer_.bindMemory(**memory_, 0);
        if (placement == MemoryPlacement::HostStaging) {
            mapped_ = static_cast<std::byte*>(memory_->get().mapMemory(0, VK_WHOLE_SIZE));
        }
    });
}

void DeviceBuffer::checkRange(vk::DeviceSize offset, vk::DeviceSize bytes, const char* what) const {
    if (offset > size_ || bytes > size_ - offset) {
        throw InvalidInput(std::string(what) + ": bytes [" + std::to_string(offset) + ", " +
                           std::to_string(offset + bytes) + ") outside a buffer of " + std::to_string(size_) +
                           " bytes");
    }
}

BufferRange DeviceBuffer::range(vk::DeviceSize offset, vk::DeviceSize bytes) const {
    checkRange(offset, bytes, "DeviceBuffer::range");
    return BufferRange{*buffer_, offset, bytes};
}

void DeviceBuffer::write(vk::DeviceSize offset, std::span<const std::byte> bytes, vk::DeviceSize stagingBytes) const {
    checkRange(offset, bytes.size(), "DeviceBuffer::write");
    if (bytes.empty()) {
        return;
    }
    if (mapped_ != nullptr) {
        std::memcpy(mapped_ + offset, bytes.data(), bytes.size());
        return;
    }
    StagingUploader uploader(*context_, std::min<vk::DeviceSize>(stagingBytes, bytes.size()));
    uploader.write(*this, offset, bytes);
    uploader.flush();
}

void DeviceBuffer::read(vk::DeviceSize offset, std::span<std::byte> out, vk::DeviceSize stagingBytes) const {
    checkRange(offset, out.size(), "DeviceBuffer::read");
    if (out.empty()) {
        return;
    }
    if (mapped_ != nullptr) {
        // Device writes to mapped memory still need the queue's writes made visible to the host.
        CommandRunner runner(*context_);
        runner.run([](vk::CommandBuffer cmd) {
            memoryBarrier(cmd, vk::PipelineStageFlagBits::eAllCommands, vk::AccessFlagBits::eMemoryWrite,
                          vk::PipelineStageFlagBits::eHost, vk::AccessFlagBits::eHostRead);
        });
        std::memcpy(out.data(), mapped_ + offset, out.size());
        return;
    }
    const vk::DeviceSize chunk = std::min<vk::DeviceSize>(stagingChunk(*context_, stagingBytes), out.size());
    const DeviceBuffer staging(*context_, chunk, MemoryPlacement::HostStaging);
    CommandRunner runner(*context_);
    for (vk::DeviceSize done = 0; done < out.size(); done += chunk) {
        const vk::DeviceSize n = std::min<vk::DeviceSize>(chunk, out.size() - done);
        runner.run([&](vk::CommandBuffer cmd) {
            memoryBarrier(cmd, vk::PipelineStageFlagBits::eAllCommands, vk::AccessFlagBits::eMemoryWrite,
                          vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferRead);
            cmd.copyBuffer(*buffer_, staging.handle(), vk::BufferCopy(offset + done, 0, n));
            memoryBarrier(cmd, vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite,
                          vk::PipelineStageFlagBits::eHost, vk::AccessFlagBits::eHostRead);
        });
        std::memcpy(out.data() + done, staging.mapped(), n);
    }
}

void DeviceBuffer::fill(uint32_t word) const {
    CommandRunner runner(*context_);
    runner.run([&](vk::CommandBuffer cmd) {
        cmd.fillBuffer(*buffer_, 0, VK_WHOLE_SIZE, word);
        transferToAllBarrier(cmd);
    });
}

vk::DeviceSize RecordedUploads::stagingBytes() const {
    vk::DeviceSize bytes = 0;
    for (const auto& b : staging_) {
        bytes += b->size();
    }
    return bytes;
}

StagingUploader::StagingUploader(const Context& context, vk::DeviceSize stagingBytes)
    : context_(&context), stagingBytes_(stagingChunk(context, stagingBytes)),
      staging_(std::make_unique<DeviceBuffer>(context, stagingBytes_, MemoryPlacement::HostStaging)) {}

StagingUploader::StagingUploader(RecordedUploads& recorded, vk::DeviceSize stagingBytes)
    : StagingUploader(recorded.context(), stagingBytes) {
    recorded_ = &recorded;
}

void StagingUploader::write(const DeviceBuffer& destination, vk::DeviceSize offset, std::span<const std::byte> bytes) {
    if (offset > destination.size() || bytes.size() > destination.size() - offset) {
        throw InvalidInput("StagingUploader::write: bytes [" + std::to_string(offset) + ", " +
                           std::to_string(offset + bytes.size()) + ") outside a buffer of " +
                           std::to_string(destination.size()) + " bytes");
    }
    vk::DeviceSize done = 0;
    while (done < bytes.size()) {
        if (staging_ && used_ == staging_->size()) {
            flush();
        }
        if (!staging_) { // handed to RecordedUploads by the last flush
            staging_ = std::make_unique<DeviceBuffer>(*context_, stagingBytes_, MemoryPlacement::HostStaging);
        }
        const vk::DeviceSize n = std::min<vk::DeviceSize>(bytes.size() - done, staging_->size() - used_);
        std::memcpy(staging_->mapped() + used_, bytes.data() + done, n);
        // Writes in destination order merge into one region: copies with thousands of regions are slow to
        // validate and to execute.
        Pending* last = pending_.empty() ? nullptr : &pending_.back();
        if (last != nullptr && last->destination == destination.handle() &&
            last->region.srcOffset + last->region.size == used_ &&
            last->region.dstOffset + last->region.size == offset + done) {
            last->region.size += n;
        } else {
            pending_.push_back(Pending{destination.handle(), vk::BufferCopy(used_, offset + done, n)});
        }
        used_ += n;
        done += n;
    }
}

void StagingUploader::recordCopies(vk::CommandBuffer cmd) const {
    // Earlier submissions may still read the destinations in flight only if the caller broke the contract; the
    // barrier orders this copy after all previous work on the queue anyway.
    memoryBarrier(cmd, vk::PipelineStageFlagBits::eAllCommands, vk::AccessFlagBits::eMemoryWrite,
                  vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eTransferWrite);
    std::vector<vk::BufferCopy> regions;
    for (std::size_t i = 0; i < pending_.size(); ++i) {
        regions.push_back(pending_[i].region);
        if (i + 1 == pending_.size() || pending_[i + 1].destination != pending_[i].destination) {
            cmd.copyBuffer(staging_->handle(), pending_[i].destination, regions);
            regions.clear();
        }
    }
    transferToAllBarrier(cmd);
}

void StagingUploader::flush() {
    if (pending_.empty()) {
        return;
    }
    if (recorded_ != nullptr) {
        translateVkErrors("recording an upload", [&] { recordCopies(recorded_->commandBuffer()); });
        recorded_->keep(std::move(staging_)); // read by the host's submission; further writes get a new chunk
    } else {
        CommandRunner runner(*context_);
        runner.run([&](vk::CommandBuffer cmd) { recordCopies(cmd); });
    }
    pending_.clear();
    used_ = 0;
}

} // namespace facsmap
