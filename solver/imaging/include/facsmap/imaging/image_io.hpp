#pragma once
/// @file
/// RGBA8 images and PNG files. PNGs are encoded with stb_image_write (zlib level 8, no filtering heuristics beyond
/// stb's) and written through writeFileAtomically, so a PNG appears whole or not at all. Reading uses stb_image and is
/// meant for tests and tools (round trips, comparing renders), not for untrusted input at scale.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace facsmap {

/// One pixel, 8 bits a channel, straight (not premultiplied) alpha.
struct Rgba8 {
    std::uint8_t r = 0, g = 0, b = 0, a = 255;
    bool operator==(const Rgba8&) const = default;
};

/// An RGBA8 image, rows top to bottom, 4 bytes a pixel, no padding between rows.
class Image {
  public:
    Image() = default;
    /// A width x height image filled with `fill`. @throws InvalidInput when a side is 0 or above 32768.
    Image(std::uint32_t width, std::uint32_t height, Rgba8 fill = {});
    /// Wraps width * height * 4 bytes (copied). @throws InvalidInput on a size mismatch or a bad side.
    Image(std::uint32_t width, std::uint32_t height, std::span<const std::uint8_t> rgba);

    std::uint32_t width() const noexcept { return width_; }
    std::uint32_t height() const noexcept { return height_; }
    bool empty() const noexcept { return width_ == 0 || height_ == 0; }
    std::span<const std::uint8_t> bytes() const noexcept { return bytes_; }
    std::span<std::uint8_t> bytes() noexcept { return bytes_; }

    /// The pixel at column x, row y (unchecked beyond an assert-free bound test in set()).
    Rgba8 at(std::uint32_t x, std::uint32_t y) const noexcept {
        const std::uint8_t* p = bytes_.data() + (static_cast<std::size_t>(y) * width_ + x) * 4;
        return {p[0], p[1], p[2], p[3]};
    }
    /// Sets a pixel; coordinates outside the image are ignored (drawing code clips for free).
    void set(std::int64_t x, std::int64_t y, Rgba8 c) noexcept {
        if (x < 0 || y < 0 || x >= width_ || y >= height_) {
            return;
        }
        std::uint8_t* p = bytes_.data() + (static_cast<std::size_t>(y) * width_ + static_cast<std::size_t>(x)) * 4;
        p[0] = c.r;
        p[1] = c.g;
        p[2] = c.b;
        p[3] = c.a;
    }
    /// Fills the rectangle [x0, x0+w) x [y0, y0+h), clipped to the image.
    void fillRect(std::int64_t x0, std::int64_t y0, std::int64_t w, std::int64_t h, Rgba8 c) noexcept;
    /// Copies `src` with its top-left corner at (x0, y0), clipped to this image.
    void blit(const Image& src, std::int64_t x0, std::int64_t y0) noexcept;

    bool operator==(const Image&) const = default;

  private:
    std::uint32_t width_ = 0;
    std::uint32_t height_ = 0;
    std::vector<std::uint8_t> bytes_;
};

/// The PNG file bytes of `image` (RGBA, 8 bits a channel).
/// @throws InvalidInput for an empty image; IoError (no file) when the encoder fails.
std::vector<std::uint8_t> encodePng(const Image& image);

/// Writes `image` as a PNG file, atomically (temporary name in the same directory, then rename).
/// @throws InvalidInput for an empty image; IoError naming the file when it cannot be written.
void writePng(const std::filesystem::path& file, const Image& image);

/// Writes already encoded PNG bytes (encodePng) atomically. @throws IoError naming the file.
void writePngBytes(const std::filesystem::path& file, std::span<const std::uint8_t> png);

/// Decodes PNG bytes into RGBA8 (grey, grey+alpha and RGB are expanded; 16-bit channels are reduced to 8).
/// `origin` names the bytes in messages. @throws IoError naming `origin` when the bytes are not a PNG or are corrupt.
Image decodePng(std::span<const std::uint8_t> png, const std::filesystem::path& origin);

/// Reads a PNG file. @throws IoError naming the file when it cannot be read, is not a PNG, or is corrupt.
Image readPng(const std::filesystem::path& file);

} // namespace facsmap
