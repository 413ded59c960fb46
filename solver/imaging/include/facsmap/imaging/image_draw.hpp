#pragma once
/// @file
/// Drawing on RGBA8 images for facsmap's figures: text in a built-in 5x7 bitmap font (digits, A-Z, a little
/// punctuation, and c, d, m for units; other lower case is drawn as upper case, anything else as '?'), a heat colour
/// bar with end labels, and contact sheets (tiles in a grid, each with a label under it). No font files, so figures
/// look the same everywhere. Write words in upper case: a lower-case c, d or m is drawn as that lower-case letter.

#include "facsmap/imaging/image_io.hpp"

#include <span>
#include <string>
#include <string_view>

namespace facsmap {

/// Width in pixels of `text` drawn at `scale` (each glyph 5 x 7 cells plus a 1-cell gap, a cell = scale pixels).
std::uint32_t textWidth(std::string_view text, std::uint32_t scale) noexcept;
/// Height in pixels of a line of text at `scale` (7 cells).
inline std::uint32_t textHeight(std::uint32_t scale) noexcept { return 7 * scale; }

/// Draws `text` with its top-left corner at (x, y), clipped to the image.
void drawText(Image& image, std::int64_t x, std::int64_t y, std::string_view text, Rgba8 colour,
              std::uint32_t scale = 1) noexcept;

/// True when the font has a glyph of its own for c (after upper-casing).
bool fontHasGlyph(char c) noexcept;

/// A horizontal heat colour bar (colour_map.hpp) in the rectangle [x, x+w) x [y, y+h) with `lowLabel` under its left
/// end and `highLabel` under its right end (drawn in `textColour`).
void drawColourBar(Image& image, std::int64_t x, std::int64_t y, std::uint32_t w, std::uint32_t h,
                   std::string_view lowLabel, std::string_view highLabel, Rgba8 textColour,
                   std::uint32_t scale = 1) noexcept;

struct ContactSheetOptions {
    std::uint32_t columns = 6; ///< tiles per row (fewer when there are fewer tiles)
    std::uint32_t padding = 4; ///< pixels around every tile and label
    std::uint32_t labelScale = 2;
    Rgba8 background{255, 255, 255, 255};
    Rgba8 labelColour{20, 20, 20, 255};
};

/// Tiles in a grid, row by row, each with its label centred under it; every cell has the size of the largest tile.
/// @throws InvalidInput when there are no tiles, a tile is empty, or labels.size() != tiles.size().
Image contactSheet(std::span<const Image> tiles, std::span<const std::string> labels,
                   const ContactSheetOptions& options = {});

} // namespace facsmap
