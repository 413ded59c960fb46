#include "facsmap/imaging/image_draw.hpp"

#include "facsmap/imaging/colour_map.hpp"
#include "facsmap/core/error.hpp"

#include <algorithm>
#include <array>
#include <cctype>

namespace facsmap {
namespace {

// 5x7 glyphs, one byte a row (bit 4 = leftmost column), top row first.
struct Glyph {
    char c;
    std::array<std::uint8_t, 7> rows;
};

constexpr std::array<Glyph, 56> kFont = {{
    {' ', {0, 0, 0, 0, 0, 0, 0}},
    {'0', {0x0E, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0E}},
    {'1', {0x04, 0x0C, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'2', {0x0E, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1F}},
    {'3', {0x1F, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0E}},
    {'4', {0x02, 0x06, 0x0A, 0x12, 0x1F, 0x02, 0x02}},
    {'5', {0x1F, 0x10, 0x1E, 0x01, 0x01, 0x11, 0x0E}},
    {'6', {0x06, 0x08, 0x10, 0x1E, 0x11, 0x11, 0x0E}},
    {'7', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
    {'8', {0x0E, 0x11, 0x11, 0x0E, 0x11, 0x11, 0x0E}},
    {'9', {0x0E, 0x11, 0x11, 0x0F, 0x01, 0x02, 0x0C}},
    {'A', {0x0E, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'B', {0x1E, 0x11, 0x11, 0x1E, 0x11, 0x11, 0x1E}},
    {'C', {0x0E, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0E}},
    {'D', {0x1C, 0x12, 0x11, 0x11, 0x11, 0x12, 0x1C}},
    {'E', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x1F}},
    {'F', {0x1F, 0x10, 0x10, 0x1E, 0x10, 0x10, 0x10}},
    {'G', {0x0E, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0F}},
    {'H', {0x11, 0x11, 0x11, 0x1F, 0x11, 0x11, 0x11}},
    {'I', {0x0E, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0E}},
    {'J', {0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0C}},
    {'K', {0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11}},
    {'L', {0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1F}},
    {'M', {0x11, 0x1B, 0x15, 0x15, 0x11, 0x11, 0x11}},
    {'N', {0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11}},
    {'O', {0x0E, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
    {'P', {0x1E, 0x11, 0x11, 0x1E, 0x10, 0x10, 0x10}},
    {'Q', {0x0E, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0D}},
    {'R', {0x1E, 0x11, 0x11, 0x1E, 0x14, 0x12, 0x11}},
    {'S', {0x0F, 0x10, 0x10, 0x0E, 0x01, 0x01, 0x1E}},
    {'T', {0x1F, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04}},
    {'U', {0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0E}},
    {'V', {0x11, 0x11, 0x11, 0x11, 0x11, 0x0A, 0x04}},
    {'W', {0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0A}},
    {'X', {0x11, 0x11, 0x0A, 0x04, 0x0A, 0x11, 0x11}},
    {'Y', {0x11, 0x11, 0x11, 0x0A, 0x04, 0x04, 0x04}},
    {'Z', {0x1F, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1F}},
    {'-', {0, 0, 0, 0x1F, 0, 0, 0}},
    {'_', {0, 0, 0, 0, 0, 0, 0x1F}},
    {'.', {0, 0, 0, 0, 0, 0x0C, 0x0C}},
    {',', {0, 0, 0, 0, 0x0C, 0x04, 0x08}},
    {':', {0, 0x0C, 0x0C, 0, 0x0C, 0x0C, 0}},
    {'/', {0, 0x01, 0x02, 0x04, 0x08, 0x10, 0}},
    {'+', {0, 0x04, 0x04, 0x1F, 0x04, 0x04, 0}},
    {'%', {0x18, 0x19, 0x02, 0x04, 0x08, 0x13, 0x03}},
    {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
    {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
    {'=', {0, 0, 0x1F, 0, 0x1F, 0, 0}},
    {'<', {0x02, 0x04, 0x08, 0x10, 0x08, 0x04, 0x02}},
    {'>', {0x08, 0x04, 0x02, 0x01, 0x02, 0x04, 0x08}},
    {'#', {0x0A, 0x0A, 0x1F, 0x0A, 0x1F, 0x0A, 0x0A}},
    {'\'', {0x04, 0x04, 0x08, 0, 0, 0, 0}},
    // The lower-case letters of length units (mm, cm, dm, m): "M" would read as mega.
    {'c', {0, 0, 0x0E, 0x10, 0x10, 0x11, 0x0E}},
    {'d', {0x01, 0x01, 0x0D, 0x13, 0x11, 0x11, 0x0F}},
    {'m', {0, 0, 0x1A, 0x15, 0x15, 0x11, 0x11}},
    {'?', {0x0E, 0x11, 0x01, 0x02, 0x04, 0, 0x04}},
}};

const Glyph* findGlyph(char c) noexcept {
    for (const Glyph& g : kFont) {
        if (g.c == c) {
            return &g;
        }
    }
    const char upper = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    for (const Glyph& g : kFont) {
        if (g.c == upper) {
            return &g;
        }
    }
    return nullptr;
}

const Glyph& glyphOrQuestion(char c) noexcept {
    const Glyph* g = findGlyph(c);
    return g != nullptr ? *g : kFont.back();
}

} // namespace

bool fontHasGlyph(char c) noexcept { return findGlyph(c) != nullptr; }

std::uint32_t textWidth(std::string_view text, std::uint32_t scale) noexcept {
    if (text.empty()) {
        return 0;
    }
    return static_cast<std::uint32_t>(text.size() * 6 - 1) * scale;
}

void drawText(Image& image, std::int64_t x, std::int64_t y, std::string_view text, Rgba8 colour,
              std::uint32_t scale) noexcept {
    scale = std::max<std::uint32_t>(scale, 1);
    for (char c : text) {
        const Glyph& g = glyphOrQuestion(c);
        for (int row = 0; row < 7; ++row) {
            for (int col = 0; col < 5; ++col) {
                if ((g.rows[static_cast<std::size_t>(row)] >> (4 - col)) & 1U) {
                    image.fillRect(x + col * static_cast<std::int64_t>(scale),
                                   y + row * static_cast<std::int64_t>(scale), scale, scale, colour);
                }
            }
        }
        x += 6 * static_cast<std::int64_t>(scale);
    }
}

void drawColourBar(Image& image, std::int64_t x, std::int64_t y, std::uint32_t w, std::uint32_t h,
                   std::string_view lowLabel, std::string_view highLabel, Rgba8 textColour,
                   std::uint32_t scale) noexcept {
    if (w == 0 || h == 0) {
        return;
    }
    for (std::uint32_t i = 0; i < w; ++i) {
        const double t = w == 1 ? 1.0 : static_cast<double>(i) / static_cast<double>(w - 1);
        image.fillRect(x + i, y, 1, h, heatColour(t));
    }
    const std::int64_t labelY = y + h + 2 * static_cast<std::int64_t>(scale);
    drawText(image, x, labelY, lowLabel, textColour, scale);
    drawText(image, x + w - textWidth(highLabel, scale), labelY, highLabel, textColour, scale);
}

Image contactSheet(std::span<const Image> tiles, std::span<const std::string> labels,
                   const ContactSheetOptions& options) {
    if (tiles.empty()) {
        throw InvalidInput("contactSheet: no tiles");
    }
    if (labels.size() != tiles.size()) {
        throw InvalidInput("contactSheet: " + std::to_string(labels.size()) + " labels for " +
                           std::to_string(tiles.size()) + " tiles");
    }
    std::uint32_t cellW = 0;
    std::uint32_t cellH = 0;
    for (const Image& t : tiles) {
        if (t.empty()) {
            throw InvalidInput("contactSheet: an empty tile");
        }
        cellW = std::max(cellW, t.width());
        cellH = std::max(cellH, t.height());
    }
    const std::uint32_t scale = std::max<std::uint32_t>(options.labelScale, 1);
    const std::uint32_t pad = options.padding;
    const std::uint32_t labelH = textHeight(scale) + pad;
    const auto count = static_cast<std::uint32_t>(tiles.size());
    const std::uint32_t columns = std::clamp<std::uint32_t>(options.columns, 1, count);
    const std::uint32_t rows = (count + columns - 1) / columns;
    const std::uint32_t strideX = cellW + pad;
    const std::uint32_t strideY = cellH + labelH + pad;
    Image sheet(columns * strideX + pad, rows * strideY + pad, options.background);
    for (std::uint32_t k = 0; k < count; ++k) {
        const std::int64_t x0 = pad + (k % columns) * strideX;
        const std::int64_t y0 = pad + (k / columns) * strideY;
        const Image& t = tiles[k];
        sheet.blit(t, x0 + (cellW - t.width()) / 2, y0 + (cellH - t.height()) / 2);
        const std::string& label = labels[k];
        const std::int64_t lx = x0 + (static_cast<std::int64_t>(cellW) - textWidth(label, scale)) / 2;
        drawText(sheet, lx, y0 + cellH + pad, label, options.labelColour, scale);
    }
    return sheet;
}

} // namespace facsmap
