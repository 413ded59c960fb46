#include "facsmap/baselines/stream_copy.hpp"

#include "facsmap/gpu/vulkan_error.hpp"

#include <facsmap/shaders/stream_copy_comp.h>

#include <algorithm>

namespace facsmap {

std::vector<StreamCopyKernel::Chunk> StreamCopyKernel::plan(const Context& context, vk::DeviceSize bytes,
                                                            vk::DeviceSize maxBindingBytes) {
    if (bytes == 0 || bytes % 16 != 0) {
        throw InvalidInput("StreamCopyKernel: " + std::to_string(bytes) + " bytes; a positive multiple of 16 needed");
    }
    vk::DeviceSize maxBinding = context.maxStorageBufferRange();
    if (maxBindingBytes > 0) {
        maxBinding = std::min(maxBinding, maxBindingBytes);
    }
    // Chunk sizes keep every offset a multiple of the alignment (a power of two) and of 16 (vec4).
    const vk::DeviceSize granule = std::max<vk::DeviceSize>(16, context.limits().minStorageBufferOffsetAlignment);
    const vk::DeviceSize chunkBytes = maxBinding / granule * granule;
    if (chunkBytes == 0) {
        throw InvalidInput("StreamCopyKernel: binding limit " + std::to_string(maxBinding) + " below one granule");
    }
    std::vector<Chunk> chunks;
    for (vk::DeviceSize offset = 0; offset < bytes; offset += chunkBytes) {
        chunks.push_back(Chunk{offset, std::min(chunkBytes, bytes - offset)});
    }
    return chunks;
}

StreamCopyKernel::StreamCopyKernel(const Context& context, const DeviceBuffer& source, const DeviceBuffer& destination,
                                   vk::DeviceSize bytes, uint32_t workgroupSize, vk::DeviceSize maxBindingBytes)
    : bytes_(bytes), chunks_(plan(context, bytes, maxBindingBytes)),
      pipeline_(context, stream_copy_comp,
                ComputePipelineDesc{.storageBuffers = 2,
                                    .localSizeX = workgroupSize,
                                    .maxDescriptorSets = static_cast<uint32_t>(chunks_.size())}),
      runner_(context), timer_(context) {
    if (bytes > source.size() || bytes > destination.size()) {
        throw InvalidInput("StreamCopyKernel: " + std::to_string(bytes) + " bytes do not fit buffers of " +
                           std::to_string(source.size()) + " and " + std::to_string(destination.size()) + " bytes");
    }
    for (const Chunk& chunk : chunks_) {
        const BufferRange ranges[] = {source.range(chunk.offset, chunk.bytes),
                                      destination.range(chunk.offset, chunk.bytes)};
        sets_.push_back(pipeline_.allocateSet());
        pipeline_.updateSet(*sets_.back(), ranges);
    }
}

void StreamCopyKernel::record(vk::CommandBuffer cmd) const {
    pipeline_.bind(cmd);
    for (std::size_t c = 0; c < chunks_.size(); ++c) {
        const StreamCopyPush push{static_cast<uint32_t>(chunks_[c].bytes / 16)};
        pipeline_.bindSet(cmd, *sets_[c]);
        pipeline_.push(cmd, push);
        pipeline_.dispatchInvocations(cmd, push.vec4Count);
    }
}

double StreamCopyKernel::run() {
    translateVkErrors("running the stream copy kernel", [&] {
        const vk::CommandBuffer cmd = runner_.begin();
        timer_.reset(cmd);
        timer_.start(cmd);
        record(cmd);
        timer_.stop(cmd);
        runner_.submitAndWait();
    });
    return timer_.milliseconds();
}

} // namespace facsmap
