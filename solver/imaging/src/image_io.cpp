#include "facsmap/imaging/image_io.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>

// The stb implementations live in this translation unit only, with internal linkage, so nothing else can collide
// with them. stb keeps its PNG compression level in a global variable; we never change it (thread safety).
// stb's C code trips GCC's -Wnull-dereference after inlining (unchecked mallocs); it is not ours to change.
#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wnull-dereference"
#endif
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STB_IMAGE_WRITE_STATIC
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>

#define STB_IMAGE_IMPLEMENTATION
#define STB_IMAGE_STATIC
#define STBI_ONLY_PNG
#define STBI_NO_STDIO
#include <stb/stb_image.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace facsmap {
namespace {

constexpr std::uint32_t kMaxSide = 32768;

void checkSides(std::uint32_t width, std::uint32_t height) {
    if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide) {
        throw InvalidInput("image of " + std::to_string(width) + " x " + std::to_string(height) +
                           " pixels: each side must be in 1.." + std::to_string(kMaxSide));
    }
}

void appendBytes(void* context, void* data, int size) {
    auto* out = static_cast<std::vector<std::uint8_t>*>(context);
    const auto* bytes = static_cast<const std::uint8_t*>(data);
    out->insert(out->end(), bytes, bytes + size);
}

} // namespace

Image::Image(std::uint32_t width, std::uint32_t height, Rgba8 fill) : width_(width), height_(height) {
    checkSides(width, height);
    bytes_.resize(static_cast<std::size_t>(width) * height * 4);
    for (std::size_t i = 0; i < bytes_.size(); i += 4) {
        bytes_[i] = fill.r;
        bytes_[i + 1] = fill.g;
        bytes_[i + 2] = fill.b;
        bytes_[i + 3] = fill.a;
    }
}

Image::Image(std::uint32_t width, std::uint32_t height, std::span<const std::uint8_t> rgba)
    : width_(width), height_(height) {
    checkSides(width, height);
    if (rgba.size() != static_cast<std::size_t>(width) * height * 4) {
        throw InvalidInput("image of " + std::to_string(width) + " x " + std::to_string(height) + " pixels needs " +
                           std::to_string(static_cast<std::size_t>(width) * height * 4) + " RGBA bytes, got " +
                           std::to_string(rgba.size()));
    }
    bytes_.assign(rgba.begin(), rgba.end());
}

void Image::fillRect(std::int64_t x0, std::int64_t y0, std::int64_t w, std::int64_t h, Rgba8 c) noexcept {
    const std::int64_t xa = std::max<std::int64_t>(x0, 0);
    const std::int64_t ya = std::max<std::int64_t>(y0, 0);
    const std::int64_t xb = std::min<std::int64_t>(x0 + w, width_);
    const std::int64_t yb = std::min<std::int64_t>(y0 + h, height_);
    for (std::int64_t y = ya; y < yb; ++y) {
        for (std::int64_t x = xa; x < xb; ++x) {
            set(x, y, c);
        }
    }
}

void Image::blit(const Image& src, std::int64_t x0, std::int64_t y0) noexcept {
    const std::int64_t xa = std::max<std::int64_t>(x0, 0);
    const std::int64_t xb = std::min<std::int64_t>(x0 + src.width(), width_);
    if (xb <= xa) {
        return;
    }
    for (std::uint32_t sy = 0; sy < src.height(); ++sy) {
        const std::int64_t y = y0 + sy;
        if (y < 0 || y >= height_) {
            continue;
        }
        const std::uint8_t* from = src.bytes_.data() + (static_cast<std::size_t>(sy) * src.width() + (xa - x0)) * 4;
        std::uint8_t* to = bytes_.data() + (static_cast<std::size_t>(y) * width_ + static_cast<std::size_t>(xa)) * 4;
        std::memcpy(to, from, static_cast<std::size_t>(xb - xa) * 4);
    }
}

std::vector<std::uint8_t> encodePng(const Image& image) {
    if (image.empty()) {
        throw InvalidInput("encodePng: the image is empty");
    }
    std::vector<std::uint8_t> png;
    png.reserve(image.bytes().size() / 4 + 1024);
    const int ok =
        stbi_write_png_to_func(appendBytes, &png, static_cast<int>(image.width()), static_cast<int>(image.height()), 4,
                               image.bytes().data(), static_cast<int>(image.width() * 4));
    if (ok == 0 || png.empty()) {
        throw IoError(std::filesystem::path(), "PNG encoding failed (out of memory?)");
    }
    return png;
}

void writePngBytes(const std::filesystem::path& file, std::span<const std::uint8_t> png) {
    writeFileAtomically(file, [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    });
}

void writePng(const std::filesystem::path& file, const Image& image) {
    if (image.empty()) {
        throw InvalidInput("writePng " + file.string() + ": the image is empty");
    }
    writePngBytes(file, encodePng(image));
}

Image decodePng(std::span<const std::uint8_t> png, const std::filesystem::path& origin) {
    static constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
    if (png.size() < 8 || std::memcmp(png.data(), kSignature, 8) != 0) {
        throw IoError::atByte(origin, 0, "not a PNG file (bad signature)");
    }
    int w = 0;
    int h = 0;
    int channels = 0;
    stbi_uc* pixels =
        stbi_load_from_memory(png.data(), static_cast<int>(png.size()), &w, &h, &channels, STBI_rgb_alpha);
    if (pixels == nullptr) {
        throw IoError(origin, std::string("corrupt PNG: ") + stbi_failure_reason());
    }
    try {
        Image image(
            static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h),
            std::span<const std::uint8_t>(pixels, static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4));
        stbi_image_free(pixels);
        return image;
    } catch (const InvalidInput& e) {
        stbi_image_free(pixels);
        throw IoError(origin, e.what());
    }
}

Image readPng(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) {
        throw IoError(file, "cannot open for reading");
    }
    std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (in.bad()) {
        throw IoError(file, "read failed");
    }
    return decodePng(bytes, file);
}

} // namespace facsmap
