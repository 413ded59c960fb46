#include "facsmap/render/offscreen_renderer.hpp"

#include "compute_raster.hpp"

#include "facsmap/gpu/command.hpp"
#include "facsmap/gpu/device_memory.hpp"
#include "facsmap/gpu/gpu_timer.hpp"
#include "facsmap/gpu/vulkan_error.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/rig/gpu_interface.h"

#include <facsmap/shaders/mesh_frag.h>
#include <facsmap/shaders/mesh_vert.h>
#include <facsmap/shaders/splat_frag.h>
#include <facsmap/shaders/splat_vert.h>

#include <Eigen/Geometry>
#include <glm/glm.hpp>
#include <glm/gtc/type_ptr.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>

namespace facsmap {
namespace {

constexpr vk::Format kPositionFormat = vk::Format::eR32G32B32Sfloat;
constexpr vk::Format kPackedNormalFormat = vk::Format::eA2B10G10R10SnormPack32;

// The shaders' push-constant block (render_common.glsl), std430/std140-compatible: a mat4 and three vec4.
struct RenderPush {
    FACSMAP_RENDER_PUSH_MEMBERS
};
static_assert(sizeof(RenderPush) == FACSMAP_RENDER_PUSH_BYTES);

struct FragmentConstants {
    float albedo[3];
    std::int32_t encodeSrgb;
};

float srgbToLinear(float c) {
    c = std::clamp(c, 0.0f, 1.0f);
    return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

bool supportsVertexFormat(const Context& context, vk::Format format) {
    return static_cast<bool>(context.physicalDevice().getFormatProperties(format).bufferFeatures &
                             vk::FormatFeatureFlagBits::eVertexBuffer);
}

vk::SampleCountFlags imageSampleCounts(const Context& context, vk::Format format, vk::ImageUsageFlags usage) {
    try {
        const vk::ImageFormatProperties p = context.physicalDevice().getImageFormatProperties(
            format, vk::ImageType::e2D, vk::ImageTiling::eOptimal, usage);
        return p.sampleCounts;
    } catch (const vk::SystemError&) {
        return {}; // eErrorFormatNotSupported: the format cannot be such an image at all
    }
}

bool colourFormatUsable(const Context& context, vk::Format format, vk::SampleCountFlagBits samples) {
    const auto features = context.physicalDevice().getFormatProperties(format).optimalTilingFeatures;
    if (!(features & vk::FormatFeatureFlagBits::eColorAttachment) ||
        !(features & vk::FormatFeatureFlagBits::eTransferSrc)) {
        return false;
    }
    const auto counts = imageSampleCounts(
        context, format, vk::ImageUsageFlagBits::eColorAttachment | vk::ImageUsageFlagBits::eTransferSrc);
    return static_cast<bool>(counts & samples);
}

vk::Format pickDepthFormat(const Context& context) {
    for (const vk::Format f : {vk::Format::eD32Sfloat, vk::Format::eD24UnormS8Uint, vk::Format::eD16Unorm}) {
        const auto features = context.physicalDevice().getFormatProperties(f).optimalTilingFeatures;
        if (features & vk::FormatFeatureFlagBits::eDepthStencilAttachment) {
            return f;
        }
    }
    throw VulkanError("OffscreenRenderer: " + context.deviceName() + " has no depth attachment format");
}

// The largest sample count not above `requested` that colour and depth framebuffers (and both formats) support.
vk::SampleCountFlagBits pickSamples(const Context& context, std::uint32_t requested, vk::Format colour,
                                    vk::Format depth) {
    const vk::SampleCountFlags counts =
        context.limits().framebufferColorSampleCounts & context.limits().framebufferDepthSampleCounts &
        imageSampleCounts(context, colour, vk::ImageUsageFlagBits::eColorAttachment) &
        imageSampleCounts(context, depth, vk::ImageUsageFlagBits::eDepthStencilAttachment);
    for (std::uint32_t s = 64; s >= 1; s /= 2) {
        const auto bit = static_cast<vk::SampleCountFlagBits>(s);
        if (s <= requested && (counts & bit)) {
            return bit;
        }
    }
    return vk::SampleCountFlagBits::e1;
}

// An image with its own memory and a view.
struct Image {
    vk::raii::Image image{nullptr};
    std::optional<DeviceMemory> memory;
    vk::raii::ImageView view{nullptr};

    Image(const Context& context, vk::Format format, vk::Extent2D extent, vk::SampleCountFlagBits samples,
          vk::ImageUsageFlags usage, vk::ImageAspectFlags aspect) {
        image = vk::raii::Image(context.device(),
                                vk::ImageCreateInfo({}, vk::ImageType::e2D, format, vk::Extent3D(extent, 1), 1, 1,
                                                    samples, vk::ImageTiling::eOptimal, usage,
                                                    vk::SharingMode::eExclusive, {}, vk::ImageLayout::eUndefined),
                                context.allocator());
        const vk::MemoryRequirements req = image.getMemoryRequirements();
        memory.emplace(context, req,
                       context.findMemoryType(req.memoryTypeBits, {}, vk::MemoryPropertyFlagBits::eDeviceLocal));
        image.bindMemory(**memory, 0);
        view = vk::raii::ImageView(context.device(),
                                   vk::ImageViewCreateInfo({}, *image, vk::ImageViewType::e2D, format, {},
                                                           vk::ImageSubresourceRange(aspect, 0, 1, 0, 1)),
                                   context.allocator());
    }
};

} // namespace

struct OffscreenRenderer::Pipelines {
    // Splats pull their points from a storage buffer (splat.vert): one binding, one set per slot.
    vk::raii::DescriptorSetLayout setLayout{nullptr};
    vk::raii::DescriptorPool pool{nullptr};
    vk::raii::PipelineLayout layout{nullptr};
    vk::raii::Pipeline packed{nullptr}; // PositionNormalPacked input (null when the device cannot read it)
    vk::raii::Pipeline floats{nullptr}; // PositionNormalFloat input
};

struct OffscreenRenderer::Slot {
    std::unique_ptr<Image> colour; // multisampled (or the only one when samples == 1)
    std::unique_ptr<Image> depth;
    std::unique_ptr<Image> resolve; // single-sampled, copied out; null when samples == 1
    vk::raii::Framebuffer framebuffer{nullptr};
    std::unique_ptr<DeviceBuffer> readback;
    std::unique_ptr<GpuTimer> timer;         // interval 0: render pass; 1: readback copy
    vk::raii::Semaphore ready{nullptr};      // handed out by nextWaitSemaphore()
    vk::raii::DescriptorSet points{nullptr}; // splats: the vertex buffer as a storage buffer
    std::uint64_t serial = 0;
    vk::Image copySource() const { return resolve ? *resolve->image : *colour->image; }
};

namespace {

const RendererOptions& checkedOptions(const Context& context, const Rig& rig, const RendererOptions& options) {
    const std::size_t n = rig.target.vertexCount();
    if (n == 0) {
        throw InvalidInput("OffscreenRenderer: the rig's target has no vertices");
    }
    if (n > std::numeric_limits<std::uint32_t>::max() / 3) {
        throw InvalidInput("OffscreenRenderer: " + std::to_string(n) + " target vertices are too many to draw");
    }
    const vk::PhysicalDeviceLimits& limits = context.limits();
    const std::uint32_t maxW = std::min(limits.maxImageDimension2D, limits.maxFramebufferWidth);
    const std::uint32_t maxH = std::min(limits.maxImageDimension2D, limits.maxFramebufferHeight);
    if (options.width == 0 || options.height == 0 || options.width > maxW || options.height > maxH) {
        throw InvalidInput("OffscreenRenderer: image size " + std::to_string(options.width) + " x " +
                           std::to_string(options.height) + "; " + context.deviceName() + " allows 1 x 1 to " +
                           std::to_string(maxW) + " x " + std::to_string(maxH));
    }
    if (options.samples == 0) {
        throw InvalidInput("OffscreenRenderer: 0 samples; at least 1");
    }
    if (options.framesInFlight < 1 || options.framesInFlight > 4) {
        throw InvalidInput("OffscreenRenderer: framesInFlight " + std::to_string(options.framesInFlight) +
                           "; 1 to 4 supported");
    }
    if (!(options.splatScale > 0.0f) || !std::isfinite(options.splatScale)) {
        throw InvalidInput("OffscreenRenderer: splat scale must be a positive number");
    }
    for (const float c : options.background) {
        if (!(c >= 0.0f && c <= 1.0f)) throw InvalidInput("OffscreenRenderer: background outside [0, 1]");
    }
    for (const float c : options.albedo) {
        if (!(c >= 0.0f && c <= 1.0f)) throw InvalidInput("OffscreenRenderer: albedo outside [0, 1]");
    }
    return options;
}

// Rasterizer::Automatic's choice (offscreen_renderer.hpp); Compute asked for where it cannot run is refused here.
bool pickCompute(const Context& context, const RendererOptions& options, std::uint32_t primitives, bool points) {
    const std::string unsupported = ComputeRaster::unsupported(context, options.width, options.height);
    if (options.compactBox && options.rasterizer == Rasterizer::Graphics) {
        throw InvalidInput("OffscreenRenderer: compact frames (RendererOptions::compactBox) are drawn by the compute "
                           "rasteriser only, not the graphics pipeline");
    }
    if ((options.rasterizer == Rasterizer::Compute || options.compactBox) && !unsupported.empty()) {
        throw VulkanError("OffscreenRenderer: " + unsupported);
    }
    if (options.compactBox) {
        return true;
    }
    if (options.rasterizer != Rasterizer::Automatic) {
        return options.rasterizer == Rasterizer::Compute;
    }
    return unsupported.empty() && primitives >= (points ? kComputeRasterPoints : kComputeRasterTriangles);
}

// The camera as the shaders take it: the FACSMAP_RENDER_PUSH_MEMBERS of Push (RenderPush for render_common.glsl,
// RasterPush for raster_common.glsl, whose other members are left 0).
template <class Push> Push cameraPush(const Camera& camera, double splatRadius) {
    Push push{};
    const std::array<float, 16> vp = camera.viewProjection();
    push.viewProjection = glm::make_mat4(vp.data()); // both column-major
    const Eigen::Vector3d forward = (camera.target - camera.eye).normalized();
    const Eigen::Vector3d right = forward.cross(camera.up).normalized();
    const Eigen::Vector3d up = right.cross(forward);
    const auto vec4Of = [](const Eigen::Vector3d& v, double w) {
        return glm::vec4(static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z()),
                         static_cast<float>(w));
    };
    push.eye = vec4Of(camera.eye, splatRadius);
    push.cameraRight = vec4Of(right, 0.0);
    push.cameraUp = vec4Of(up, 0.0);
    return push;
}

// The background as the resolve pass writes it: sRGB-encoded RGBA8, opaque.
std::uint32_t packedBackground(const std::array<float, 3>& srgb) {
    std::uint32_t word = 255u << 24;
    for (int c = 0; c < 3; ++c) {
        word |= static_cast<std::uint32_t>(std::lround(srgb[static_cast<std::size_t>(c)] * 255.0f)) << (8 * c);
    }
    return word;
}

void checkGraphicsQueue(const Context& context) {
    if (!(context.queueFlags() & vk::QueueFlagBits::eGraphics)) {
        throw VulkanError("OffscreenRenderer: the context's queue family " + std::to_string(context.queueFamily()) +
                          " on " + context.deviceName() + " cannot do graphics");
    }
}

vk::raii::RenderPass makeRenderPass(const Context& context, vk::Format colour, vk::Format depth,
                                    vk::SampleCountFlagBits samples) {
    const bool resolve = samples != vk::SampleCountFlagBits::e1;
    std::vector<vk::AttachmentDescription> attachments;
    attachments.emplace_back(vk::AttachmentDescriptionFlags{}, colour, samples, vk::AttachmentLoadOp::eClear,
                             resolve ? vk::AttachmentStoreOp::eDontCare : vk::AttachmentStoreOp::eStore,
                             vk::AttachmentLoadOp::eDontCare, vk::AttachmentStoreOp::eDontCare,
                             vk::ImageLayout::eUndefined,
                             resolve ? vk::ImageLayout::eColorAttachmentOptimal : vk::ImageLayout::eTransferSrcOptimal);
    attachments.emplace_back(vk::AttachmentDescriptionFlags{}, depth, samples, vk::AttachmentLoadOp::eClear,
                             vk::AttachmentStoreOp::eDontCare, vk::AttachmentLoadOp::eDontCare,
                             vk::AttachmentStoreOp::eDontCare, vk::ImageLayout::eUndefined,
                             vk::ImageLayout::eDepthStencilAttachmentOptimal);
    if (resolve) {
        attachments.emplace_back(vk::AttachmentDescriptionFlags{}, colour, vk::SampleCountFlagBits::e1,
                                 vk::AttachmentLoadOp::eDontCare, vk::AttachmentStoreOp::eStore,
                                 vk::AttachmentLoadOp::eDontCare, vk::AttachmentStoreOp::eDontCare,
                                 vk::ImageLayout::eUndefined, vk::ImageLayout::eTransferSrcOptimal);
    }
    const vk::AttachmentReference colourRef(0, vk::ImageLayout::eColorAttachmentOptimal);
    const vk::AttachmentReference depthRef(1, vk::ImageLayout::eDepthStencilAttachmentOptimal);
    const vk::AttachmentReference resolveRef(2, vk::ImageLayout::eColorAttachmentOptimal);
    vk::SubpassDescription subpass({}, vk::PipelineBindPoint::eGraphics, {}, colourRef, {}, &depthRef);
    if (resolve) {
        subpass.setPResolveAttachments(&resolveRef);
    }
    const auto attachmentStages = vk::PipelineStageFlagBits::eColorAttachmentOutput |
                                  vk::PipelineStageFlagBits::eEarlyFragmentTests |
                                  vk::PipelineStageFlagBits::eLateFragmentTests;
    const auto attachmentWrites =
        vk::AccessFlagBits::eColorAttachmentWrite | vk::AccessFlagBits::eDepthStencilAttachmentWrite;
    const std::array<vk::SubpassDependency, 2> dependencies = {
        // The slot's previous frame (attachment writes and the copy reading the image) before this one's writes.
        vk::SubpassDependency(VK_SUBPASS_EXTERNAL, 0, attachmentStages | vk::PipelineStageFlagBits::eTransfer,
                              attachmentStages, attachmentWrites,
                              attachmentWrites | vk::AccessFlagBits::eColorAttachmentRead |
                                  vk::AccessFlagBits::eDepthStencilAttachmentRead),
        // The resolved (or only) colour image before the copy that reads it back.
        vk::SubpassDependency(0, VK_SUBPASS_EXTERNAL, vk::PipelineStageFlagBits::eColorAttachmentOutput,
                              vk::PipelineStageFlagBits::eTransfer, vk::AccessFlagBits::eColorAttachmentWrite,
                              vk::AccessFlagBits::eTransferRead),
    };
    return vk::raii::RenderPass(context.device(), vk::RenderPassCreateInfo({}, attachments, subpass, dependencies),
                                context.allocator());
}

vk::raii::Pipeline makePipeline(const Context& context, vk::PipelineLayout layout, vk::RenderPass renderPass,
                                bool splats, PlayerVertexFormat format, vk::SampleCountFlagBits samples,
                                vk::Extent2D extent, const FragmentConstants& constants, bool cullBackfacing) {
    const vk::raii::ShaderModule vert(context.device(),
                                      splats ? vk::ShaderModuleCreateInfo({}, sizeof(splat_vert), splat_vert)
                                             : vk::ShaderModuleCreateInfo({}, sizeof(mesh_vert), mesh_vert),
                                      context.allocator());
    const vk::raii::ShaderModule frag(context.device(),
                                      splats ? vk::ShaderModuleCreateInfo({}, sizeof(splat_frag), splat_frag)
                                             : vk::ShaderModuleCreateInfo({}, sizeof(mesh_frag), mesh_frag),
                                      context.allocator());
    const std::array<std::int32_t, 2> vertexConstants = {format == PlayerVertexFormat::PositionNormalFloat ? 1 : 0,
                                                         cullBackfacing ? 1 : 0};
    const std::array<vk::SpecializationMapEntry, 2> vertexEntries = {
        vk::SpecializationMapEntry(FACSMAP_SPEC_FLOAT_NORMALS, 0, sizeof(std::int32_t)),
        vk::SpecializationMapEntry(FACSMAP_SPEC_CULL_BACKFACING, sizeof(std::int32_t), sizeof(std::int32_t))};
    const vk::SpecializationInfo vertexSpecialization(2, vertexEntries.data(), sizeof vertexConstants,
                                                      vertexConstants.data());
    const std::array<vk::SpecializationMapEntry, 4> entries = {
        vk::SpecializationMapEntry(FACSMAP_SPEC_ALBEDO_R, offsetof(FragmentConstants, albedo) + 0, sizeof(float)),
        vk::SpecializationMapEntry(FACSMAP_SPEC_ALBEDO_G, offsetof(FragmentConstants, albedo) + 4, sizeof(float)),
        vk::SpecializationMapEntry(FACSMAP_SPEC_ALBEDO_B, offsetof(FragmentConstants, albedo) + 8, sizeof(float)),
        vk::SpecializationMapEntry(FACSMAP_SPEC_ENCODE_SRGB, offsetof(FragmentConstants, encodeSrgb),
                                   sizeof(std::int32_t)),
    };
    const vk::SpecializationInfo specialization(static_cast<std::uint32_t>(entries.size()), entries.data(),
                                                sizeof constants, &constants);
    const std::array<vk::PipelineShaderStageCreateInfo, 2> stages = {
        vk::PipelineShaderStageCreateInfo({}, vk::ShaderStageFlagBits::eVertex, *vert, "main",
                                          splats ? &vertexSpecialization : nullptr),
        vk::PipelineShaderStageCreateInfo({}, vk::ShaderStageFlagBits::eFragment, *frag, "main", &specialization),
    };
    const vk::VertexInputBindingDescription binding(0, vertexStride(format), vk::VertexInputRate::eVertex);
    const std::array<vk::VertexInputAttributeDescription, 2> attributes = {
        vk::VertexInputAttributeDescription(0, 0, kPositionFormat, 0),
        vk::VertexInputAttributeDescription(
            1, 0, format == PlayerVertexFormat::PositionNormalPacked ? kPackedNormalFormat : kPositionFormat, 12),
    };
    const vk::PipelineVertexInputStateCreateInfo vertexInput =
        splats ? vk::PipelineVertexInputStateCreateInfo()
               : vk::PipelineVertexInputStateCreateInfo({}, binding, attributes);
    const vk::PipelineInputAssemblyStateCreateInfo assembly({}, vk::PrimitiveTopology::eTriangleList);
    const vk::Viewport viewport(0.0f, 0.0f, static_cast<float>(extent.width), static_cast<float>(extent.height), 0.0f,
                                1.0f);
    const vk::Rect2D scissor({0, 0}, extent);
    const vk::PipelineViewportStateCreateInfo viewportState({}, viewport, scissor);
    // No culling: scans and conformed meshes do not agree on a winding, and the shader lights both sides.
    const vk::PipelineRasterizationStateCreateInfo raster({}, VK_FALSE, VK_FALSE, vk::PolygonMode::eFill,
                                                          vk::CullModeFlagBits::eNone, vk::FrontFace::eCounterClockwise,
                                                          VK_FALSE, 0.0f, 0.0f, 0.0f, 1.0f);
    const vk::PipelineMultisampleStateCreateInfo multisample({}, samples);
    const vk::PipelineDepthStencilStateCreateInfo depth({}, VK_TRUE, VK_TRUE, vk::CompareOp::eLess);
    const vk::PipelineColorBlendAttachmentState blendAttachment(
        VK_FALSE, {}, {}, {}, {}, {}, {},
        vk::ColorComponentFlagBits::eR | vk::ColorComponentFlagBits::eG | vk::ColorComponentFlagBits::eB |
            vk::ColorComponentFlagBits::eA);
    const vk::PipelineColorBlendStateCreateInfo blend({}, VK_FALSE, vk::LogicOp::eCopy, blendAttachment);
    const vk::GraphicsPipelineCreateInfo info({}, stages, &vertexInput, &assembly, nullptr, &viewportState, &raster,
                                              &multisample, &depth, &blend, nullptr, layout, renderPass, 0);
    return vk::raii::Pipeline(context.device(), context.pipelineCache(), info, context.allocator());
}

} // namespace

void OffscreenRenderer::makeGraphics(const Context& context) {
    checkGraphicsQueue(context);
    if (!supportsVertexFormat(context, kPositionFormat)) {
        throw VulkanError("OffscreenRenderer: " + context.deviceName() +
                          " cannot read R32G32B32_SFLOAT vertex attributes");
    }
    const vk::Extent2D extent(options_.width, options_.height);
    depthFormat_ = pickDepthFormat(context);
    const auto requestedBits = pickSamples(context, options_.samples, vk::Format::eR8G8B8A8Srgb, depthFormat_);
    vk::SampleCountFlagBits samples = requestedBits;
    colorFormat_ = vk::Format::eR8G8B8A8Srgb;
    if (!colourFormatUsable(context, colorFormat_, vk::SampleCountFlagBits::e1) ||
        !(imageSampleCounts(context, colorFormat_, vk::ImageUsageFlagBits::eColorAttachment) & samples)) {
        colorFormat_ = vk::Format::eR8G8B8A8Unorm;
        srgbInShader_ = true;
        samples = pickSamples(context, options_.samples, colorFormat_, depthFormat_);
        if (!colourFormatUsable(context, colorFormat_, vk::SampleCountFlagBits::e1)) {
            throw VulkanError("OffscreenRenderer: " + context.deviceName() +
                              " can render to neither R8G8B8A8_SRGB nor R8G8B8A8_UNORM");
        }
    }
    samples_ = static_cast<std::uint32_t>(samples);

    renderPass_ = makeRenderPass(context, colorFormat_, depthFormat_, samples);
    pipelines_ = std::make_unique<Pipelines>();
    const vk::PushConstantRange push(vk::ShaderStageFlagBits::eVertex | vk::ShaderStageFlagBits::eFragment, 0,
                                     sizeof(RenderPush));
    if (splats_) {
        const vk::DescriptorSetLayoutBinding binding(FACSMAP_SPLAT_POINTS, vk::DescriptorType::eStorageBuffer, 1,
                                                     vk::ShaderStageFlagBits::eVertex);
        pipelines_->setLayout = vk::raii::DescriptorSetLayout(
            context.device(), vk::DescriptorSetLayoutCreateInfo({}, binding), context.allocator());
        const vk::DescriptorPoolSize size(vk::DescriptorType::eStorageBuffer, options_.framesInFlight);
        pipelines_->pool =
            vk::raii::DescriptorPool(context.device(),
                                     vk::DescriptorPoolCreateInfo(vk::DescriptorPoolCreateFlagBits::eFreeDescriptorSet,
                                                                  options_.framesInFlight, size),
                                     context.allocator());
        pipelines_->layout = vk::raii::PipelineLayout(
            context.device(), vk::PipelineLayoutCreateInfo({}, *pipelines_->setLayout, push), context.allocator());
    } else {
        pipelines_->layout =
            vk::raii::PipelineLayout(context.device(), vk::PipelineLayoutCreateInfo({}, {}, push), context.allocator());
    }
    const FragmentConstants constants{{options_.albedo[0], options_.albedo[1], options_.albedo[2]},
                                      srgbInShader_ ? 1 : 0};
    if (splats_ || supportsVertexFormat(context, kPackedNormalFormat)) {
        pipelines_->packed =
            makePipeline(context, *pipelines_->layout, *renderPass_, splats_, PlayerVertexFormat::PositionNormalPacked,
                         samples, extent, constants, options_.cullBackfacingSplats);
    }
    pipelines_->floats =
        makePipeline(context, *pipelines_->layout, *renderPass_, splats_, PlayerVertexFormat::PositionNormalFloat,
                     samples, extent, constants, options_.cullBackfacingSplats);
}

std::unique_ptr<OffscreenRenderer::Slot> OffscreenRenderer::makeGraphicsSlot(const Context& context) const {
    const vk::Extent2D extent(options_.width, options_.height);
    const auto samples = static_cast<vk::SampleCountFlagBits>(samples_);
    const bool resolve = samples != vk::SampleCountFlagBits::e1;
    auto slot = std::make_unique<Slot>();
    slot->colour = std::make_unique<Image>(
        context, colorFormat_, extent, samples,
        resolve ? vk::ImageUsageFlagBits::eColorAttachment | vk::ImageUsageFlagBits::eTransientAttachment
                : vk::ImageUsageFlagBits::eColorAttachment | vk::ImageUsageFlagBits::eTransferSrc,
        vk::ImageAspectFlagBits::eColor);
    slot->depth = std::make_unique<Image>(context, depthFormat_, extent, samples,
                                          vk::ImageUsageFlagBits::eDepthStencilAttachment |
                                              vk::ImageUsageFlagBits::eTransientAttachment,
                                          vk::ImageAspectFlagBits::eDepth);
    std::vector<vk::ImageView> views = {*slot->colour->view, *slot->depth->view};
    if (resolve) {
        slot->resolve =
            std::make_unique<Image>(context, colorFormat_, extent, vk::SampleCountFlagBits::e1,
                                    vk::ImageUsageFlagBits::eColorAttachment | vk::ImageUsageFlagBits::eTransferSrc,
                                    vk::ImageAspectFlagBits::eColor);
        views.push_back(*slot->resolve->view);
    }
    slot->framebuffer = vk::raii::Framebuffer(
        context.device(), vk::FramebufferCreateInfo({}, *renderPass_, views, extent.width, extent.height, 1),
        context.allocator());
    if (splats_) {
        vk::raii::DescriptorSets sets(context.device(),
                                      vk::DescriptorSetAllocateInfo(*pipelines_->pool, *pipelines_->setLayout));
        slot->points = std::move(sets[0]);
    }
    return slot;
}

OffscreenRenderer::OffscreenRenderer(const Context& context, const Rig& rig, const RendererOptions& options) try
    : context_(&context), options_(checkedOptions(context, rig, options)), faceFrame_(faceFrameOf(rig)),
      vertexCount_(static_cast<std::uint32_t>(rig.target.vertexCount())),
      ring_(context, options_.framesInFlight, "the offscreen renderer") {
    splats_ = rig.target.isPointCloud() || options.forceSplats;
    splatRadius_ = options.splatScale * faceFrame_.pointSpacing;

    if (!splats_) {
        const std::vector<Triangle> triangles = rig.target.triangles();
        std::vector<std::uint32_t> indices;
        indices.reserve(3 * triangles.size());
        for (const Triangle& t : triangles) {
            for (const std::uint32_t v : t) {
                if (v >= vertexCount_) {
                    throw InvalidInput("OffscreenRenderer: a face of the target uses vertex " + std::to_string(v) +
                                       " of " + std::to_string(vertexCount_));
                }
                indices.push_back(v);
            }
        }
        if (indices.empty()) {
            throw InvalidInput("OffscreenRenderer: the target's faces give no triangles");
        }
        indexCount_ = static_cast<std::uint32_t>(indices.size());
        // Storage usage too (DeviceBuffer's default): the compute rasteriser reads the indices as words.
        indices_ = std::make_unique<DeviceBuffer>(context, vk::DeviceSize{4} * indices.size(),
                                                  MemoryPlacement::DeviceLocal, vk::BufferUsageFlagBits::eIndexBuffer);
        indices_->write(0, std::as_bytes(std::span<const std::uint32_t>(indices)));
    }

    translateVkErrors("creating the offscreen renderer", [&] {
        if (pickCompute(context, options_, splats_ ? vertexCount_ : indexCount_ / 3, splats_)) {
            ComputeRasterSetup setup;
            setup.width = options_.width;
            setup.height = options_.height;
            setup.slots = options_.framesInFlight;
            setup.primitives = splats_ ? vertexCount_ : indexCount_ / 3;
            setup.indices = splats_ ? nullptr : indices_.get();
            setup.albedo = options_.albedo;
            setup.background = packedBackground(options_.background);
            setup.cullBackfacing = options_.cullBackfacingSplats;
            setup.compactBox = options_.compactBox;
            compute_ = std::make_unique<ComputeRaster>(context, setup);
            srgbInShader_ = true;
        } else {
            makeGraphics(context);
        }
        for (std::uint32_t s = 0; s < options_.framesInFlight; ++s) {
            auto slot = compute_ ? std::make_unique<Slot>() : makeGraphicsSlot(context);
            slot->readback = std::make_unique<DeviceBuffer>(
                context, vk::DeviceSize{4} * options_.width * options_.height, MemoryPlacement::HostStaging);
            slot->timer = std::make_unique<GpuTimer>(context, 2);
            slot->ready = vk::raii::Semaphore(context.device(), vk::SemaphoreCreateInfo(), context.allocator());
            slots_.push_back(std::move(slot));
        }
    });
} catch (const OutOfDeviceMemory& e) {
    // The members are gone by now (a function-try-block's handler runs after them).
    throw OutOfDeviceMemory("rendering " + std::to_string(options.width) + "x" + std::to_string(options.height) +
                                " frames of a target of " + std::to_string(rig.target.vertexCount()) +
                                " vertices does not fit: " + e.what(),
                            e.result());
}

OffscreenRenderer::~OffscreenRenderer() {
    // Destructors never throw: a lost device leaves nothing to wait for.
    try {
        waitIdle();
    } catch (...) {
    }
}

Camera OffscreenRenderer::camera(const CameraOptions& options) const {
    return frameCamera(faceFrame_, options, static_cast<double>(options_.width) / options_.height);
}

vk::Semaphore OffscreenRenderer::nextWaitSemaphore() const { return *slots_[ring_.next()]->ready; }

void OffscreenRenderer::recordRenderPass(vk::CommandBuffer cmd, const Slot& slot, vk::Buffer vertices,
                                         vk::DeviceSize offset, PlayerVertexFormat format, const Camera& camera) const {
    const vk::Extent2D extent(options_.width, options_.height);
    std::array<vk::ClearValue, 3> clears{};
    std::array<float, 4> background = {options_.background[0], options_.background[1], options_.background[2], 1.0f};
    if (!srgbInShader_) {
        // An sRGB attachment takes linear clear values and encodes them.
        for (int c = 0; c < 3; ++c)
            background[static_cast<std::size_t>(c)] = srgbToLinear(background[static_cast<std::size_t>(c)]);
    }
    clears[0].color = vk::ClearColorValue(background);
    clears[1].depthStencil = vk::ClearDepthStencilValue(1.0f, 0);
    clears[2].color = clears[0].color;
    cmd.beginRenderPass(vk::RenderPassBeginInfo(*renderPass_, *slot.framebuffer, vk::Rect2D({0, 0}, extent),
                                                slot.resolve ? 3u : 2u, clears.data()),
                        vk::SubpassContents::eInline);
    const vk::raii::Pipeline& pipeline =
        format == PlayerVertexFormat::PositionNormalPacked ? pipelines_->packed : pipelines_->floats;
    cmd.bindPipeline(vk::PipelineBindPoint::eGraphics, *pipeline);
    const RenderPush push = cameraPush<RenderPush>(camera, splatRadius_);
    cmd.pushConstants(*pipelines_->layout, vk::ShaderStageFlagBits::eVertex | vk::ShaderStageFlagBits::eFragment, 0,
                      sizeof push, &push);
    if (splats_) {
        const vk::DescriptorBufferInfo range(vertices, offset, vk::DeviceSize{vertexStride(format)} * vertexCount_);
        context_->device().updateDescriptorSets(
            vk::WriteDescriptorSet(*slot.points, 0, 0, vk::DescriptorType::eStorageBuffer, {}, range), {});
        cmd.bindDescriptorSets(vk::PipelineBindPoint::eGraphics, *pipelines_->layout, 0, *slot.points, {});
        cmd.draw(3 * vertexCount_, 1, 0, 0);
    } else {
        cmd.bindVertexBuffers(0, vertices, offset);
        cmd.bindIndexBuffer(indices_->handle(), 0, vk::IndexType::eUint32);
        cmd.drawIndexed(indexCount_, 1, 0, 0, 0);
    }
    cmd.endRenderPass();
}

void OffscreenRenderer::record(std::uint32_t index, vk::Buffer vertices, vk::DeviceSize offset,
                               PlayerVertexFormat format, const Camera& camera, bool waited) {
    Slot& slot = *slots_[index];
    const vk::CommandBuffer cmd = ring_.begin(index, vk::CommandBufferUsageFlagBits::eOneTimeSubmit);
    slot.timer->reset(cmd);
    if (!waited && compute_) {
        // Same-queue producers (the player's map step, a copy) finished before the raster pass reads their output.
        memoryBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader | vk::PipelineStageFlagBits::eTransfer,
                      vk::AccessFlagBits::eShaderWrite | vk::AccessFlagBits::eTransferWrite,
                      vk::PipelineStageFlagBits::eComputeShader, vk::AccessFlagBits::eShaderRead);
    } else if (!waited) {
        // The same before this draw reads their output.
        computeToVertexBarrier(cmd);
    }
    slot.timer->start(cmd, 0);
    if (compute_) {
        compute_->record(cmd, index, BufferRange{vertices, offset, vk::DeviceSize{vertexStride(format)} * vertexCount_},
                         format, cameraPush<RasterPush>(camera, splatRadius_),
                         slot.readback->range(0, slot.readback->size()));
    } else {
        recordRenderPass(cmd, slot, vertices, offset, format, camera);
    }
    slot.timer->stop(cmd, 0);
    slot.timer->start(cmd, 1);
    if (!compute_) { // the compute resolve wrote the readback buffer itself: nothing to copy
        const vk::BufferImageCopy region(0, 0, 0, vk::ImageSubresourceLayers(vk::ImageAspectFlagBits::eColor, 0, 0, 1),
                                         {0, 0, 0}, vk::Extent3D(vk::Extent2D(options_.width, options_.height), 1));
        cmd.copyImageToBuffer(slot.copySource(), vk::ImageLayout::eTransferSrcOptimal, slot.readback->handle(), region);
        transferToHostBarrier(cmd);
    }
    slot.timer->stop(cmd, 1);
    // Write-after-read: later compute or transfer writes on this queue (the player's next frame into the same
    // buffer) wait until this frame has read its vertices.
    if (compute_) {
        executionBarrier(cmd, vk::PipelineStageFlagBits::eComputeShader,
                         vk::PipelineStageFlagBits::eComputeShader | vk::PipelineStageFlagBits::eTransfer);
    } else {
        vertexToComputeBarrier(cmd);
    }
    cmd.end();
}

RenderTicket OffscreenRenderer::render(vk::Buffer vertices, vk::DeviceSize offset, PlayerVertexFormat format,
                                       const Camera& camera, vk::Semaphore waitFor) {
    if (!vertices) {
        throw InvalidInput("OffscreenRenderer::render: null vertex buffer");
    }
    if (offset % 4 != 0) {
        throw InvalidInput("OffscreenRenderer::render: vertex buffer offset " + std::to_string(offset) +
                           " is not a multiple of 4");
    }
    if ((format == PlayerVertexFormat::PositionNormalCompact) != options_.compactBox.has_value()) {
        throw InvalidInput(options_.compactBox
                               ? "OffscreenRenderer::render: this renderer was made for PositionNormalCompact frames "
                                 "(RendererOptions::compactBox); a frame of another format needs another renderer"
                               : "OffscreenRenderer::render: PositionNormalCompact frames need the renderer made with "
                                 "RendererOptions::compactBox (the rig asset's positionBox())");
    }
    if (!compute_ && format == PlayerVertexFormat::PositionNormalPacked && !*pipelines_->packed) {
        throw VulkanError("OffscreenRenderer: " + context_->deviceName() +
                          " cannot read A2B10G10R10_SNORM_PACK32 vertex attributes; use PositionNormalFloat");
    }
    if (splats_ || compute_) {
        const vk::DeviceSize alignment = context_->limits().minStorageBufferOffsetAlignment;
        if (offset % alignment != 0) {
            throw InvalidInput(
                "OffscreenRenderer::render: splats and the compute rasteriser read the vertex buffer as a "
                "storage buffer; offset " +
                std::to_string(offset) + " is not a multiple of " + std::to_string(alignment));
        }
        if (vk::DeviceSize{vertexStride(format)} * vertexCount_ > context_->maxStorageBufferRange()) {
            throw VulkanError("OffscreenRenderer: " + std::to_string(vertexCount_) + " vertices of " +
                              std::to_string(vertexStride(format)) + " bytes exceed maxStorageBufferRange of " +
                              context_->deviceName());
        }
    }
    const std::uint32_t index = ring_.acquire();
    translateVkErrors("recording an offscreen render",
                      [&] { record(index, vertices, offset, format, camera, static_cast<bool>(waitFor)); });
    ring_.submit(index, {}, waitFor,
                 compute_ ? vk::PipelineStageFlags(vk::PipelineStageFlagBits::eComputeShader)
                          : vk::PipelineStageFlagBits::eVertexInput | vk::PipelineStageFlagBits::eVertexShader);
    Slot& slot = *slots_[index];
    slot.serial = ++serial_;
    return RenderTicket{index, slot.serial};
}

const OffscreenRenderer::Slot& OffscreenRenderer::checkedSlot(const RenderTicket& ticket) const {
    if (ticket.slot >= slots_.size() || ticket.serial == 0 || slots_[ticket.slot]->serial != ticket.serial) {
        throw InvalidInput("OffscreenRenderer: render ticket " + std::to_string(ticket.serial) +
                           " is unknown or its slot has been reused");
    }
    ring_.wait(ticket.slot);
    return *slots_[ticket.slot];
}

std::span<const std::uint8_t> OffscreenRenderer::pixels(const RenderTicket& ticket) const {
    const Slot& slot = checkedSlot(ticket);
    return {reinterpret_cast<const std::uint8_t*>(slot.readback->mapped()),
            static_cast<std::size_t>(slot.readback->size())};
}

RenderTimes OffscreenRenderer::milliseconds(const RenderTicket& ticket) const {
    const Slot& slot = checkedSlot(ticket);
    return RenderTimes{slot.timer->milliseconds(0), slot.timer->milliseconds(1)};
}

void OffscreenRenderer::waitIdle() const { ring_.waitIdle(); }

} // namespace facsmap
