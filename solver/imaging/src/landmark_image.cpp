#include "facsmap/imaging/landmark_image.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/imaging/image_draw.hpp"
#include "facsmap/imaging/software_raster.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>

namespace facsmap {
namespace {

const Rgba8 kBackground{255, 255, 255, 255};
const Rgba8 kInk{20, 20, 20, 255};

Rgba8 confidenceColour(double c) {
    c = std::clamp(c, 0.0, 1.0);
    return {static_cast<std::uint8_t>(230.0 * (1.0 - c) + 20.0 * c), static_cast<std::uint8_t>(40.0 + 150.0 * c), 40,
            255};
}

void disc(Image& image, double cx, double cy, double radius, Rgba8 colour, bool filled) {
    const auto r = static_cast<std::int64_t>(std::ceil(radius));
    for (std::int64_t dy = -r; dy <= r; ++dy) {
        for (std::int64_t dx = -r; dx <= r; ++dx) {
            const double d = std::hypot(static_cast<double>(dx), static_cast<double>(dy));
            if (d > radius || (!filled && d < radius - 2.0)) continue;
            image.set(static_cast<std::int64_t>(std::floor(cx)) + dx, static_cast<std::int64_t>(std::floor(cy)) + dy,
                      colour);
        }
    }
}

// A cloud as dots: each point a small square, nearest wins, shaded by the depth (no normals needed).
RasterImage dots(const Positions& points, std::span<const std::uint32_t> subset, const OrthographicCamera& camera) {
    RasterImage out;
    out.image = Image(camera.width, camera.height, kBackground);
    out.depth.assign(static_cast<std::size_t>(camera.width) * camera.height, -std::numeric_limits<float>::infinity());
    double near = -std::numeric_limits<double>::infinity(), far = std::numeric_limits<double>::infinity();
    for (std::uint32_t i : subset) {
        const double z = camera.project(points.row(i).transpose()).z();
        near = std::max(near, z);
        far = std::min(far, z);
    }
    const double span = std::max(near - far, 1e-12);
    for (std::uint32_t i : subset) {
        const Eigen::Vector3d q = camera.project(points.row(i).transpose());
        const auto shade = static_cast<std::uint8_t>(90.0 + 140.0 * (q.z() - far) / span);
        for (int dy = -1; dy <= 1; ++dy) {
            for (int dx = -1; dx <= 1; ++dx) {
                const auto x = static_cast<std::int64_t>(std::floor(q.x())) + dx;
                const auto y = static_cast<std::int64_t>(std::floor(q.y())) + dy;
                if (x < 0 || y < 0 || x >= camera.width || y >= camera.height) continue;
                float& depth = out.depth[static_cast<std::size_t>(y) * camera.width + static_cast<std::size_t>(x)];
                if (q.z() <= depth) continue;
                depth = static_cast<float>(q.z());
                out.image.set(x, y, {shade, shade, shade, 255});
            }
        }
    }
    return out;
}

} // namespace

Image renderLandmarkImage(const Mesh& target, std::span<const ImageLandmark> landmarks,
                          const LandmarkImageOptions& options) {
    if (landmarks.empty()) throw InvalidInput("renderLandmarkImage: no landmarks");
    if (options.size < 128)
        throw InvalidInput("renderLandmarkImage: size " + std::to_string(options.size) + " below 128");
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const ImageLandmark& l : landmarks) centre += l.position;
    centre /= static_cast<double>(landmarks.size());
    std::vector<std::uint32_t> subset;
    for (std::uint32_t i = 0; i < target.vertexCount(); ++i) {
        if (options.focusRadius <= 0.0 || (target.positions.row(i).transpose() - centre).norm() <= options.focusRadius)
            subset.push_back(i);
    }
    if (subset.empty()) throw InvalidInput("renderLandmarkImage: no target point near the landmarks");
    const OrthographicCamera camera =
        frameOrthographic(target.positions, subset, options.view, options.size, options.size, 0.06);
    RasterImage drawn;
    if (target.isPointCloud()) {
        drawn = dots(target.positions, subset, camera);
    } else {
        // The triangles near the landmarks only (their three corners in the subset), in a light grey.
        std::vector<char> inside(target.vertexCount(), 0);
        for (std::uint32_t i : subset) inside[i] = 1;
        std::vector<Triangle> triangles;
        for (const Triangle& t : target.triangles()) {
            if (inside[t[0]] && inside[t[1]] && inside[t[2]]) triangles.push_back(t);
        }
        const std::vector<Rgba8> colours(target.vertexCount(), Rgba8{205, 200, 195, 255});
        drawn = rasterize(target.positions, triangles, colours, camera, kBackground);
    }
    const double tolerance = 0.01 * static_cast<double>(options.size) / camera.scale;
    // Each landmark a numbered dot; the names, numbers and confidences in a legend under the picture (names beside
    // the dots overlap around the eyes and the mouth).
    const std::uint32_t scale = options.size >= 512 ? 2 : 1;
    const std::uint32_t line = textHeight(scale) + 4 * scale;
    const std::uint32_t columns = 1;
    const auto rows = static_cast<std::uint32_t>((landmarks.size() + columns - 1) / columns);
    const std::uint32_t strip = 8 * scale + rows * line + (options.caption.empty() ? 0 : line + 4 * scale);
    Image figure(options.size, options.size + strip, kBackground);
    figure.blit(drawn.image, 0, 0);
    const double radius = 4.0 + 2.0 * scale;
    for (std::size_t k = 0; k < landmarks.size(); ++k) {
        const ImageLandmark& l = landmarks[k];
        const Eigen::Vector3d q = camera.project(l.position);
        const bool visible = visibleIn(drawn, camera, l.position, tolerance);
        disc(figure, q.x(), q.y(), radius + 1.5, kInk, true);
        disc(figure, q.x(), q.y(), radius, confidenceColour(l.confidence), visible);
        const std::string number = std::to_string(k + 1);
        drawText(figure, static_cast<std::int64_t>(q.x() + radius + 2.0),
                 static_cast<std::int64_t>(q.y() - radius - 2.0 - textHeight(1)), number, kInk, 1);
    }
    const std::int64_t margin = 8 * static_cast<std::int64_t>(scale);
    const std::int64_t columnWidth = (static_cast<std::int64_t>(options.size) - 2 * margin) / columns;
    for (std::size_t k = 0; k < landmarks.size(); ++k) {
        const ImageLandmark& l = landmarks[k];
        // The font draws upper case (image_draw.hpp): "mouth_corner_left" as "MOUTH CORNER LEFT".
        std::string label = l.name;
        for (char& c : label) c = c == '_' ? ' ' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
        char text[96];
        std::snprintf(text, sizeof text, "%zu %s %.2f", k + 1, label.c_str(), l.confidence);
        const std::int64_t x = margin + static_cast<std::int64_t>(k % columns) * columnWidth;
        const std::int64_t y =
            options.size + 4 * static_cast<std::int64_t>(scale) + static_cast<std::int64_t>((k / columns) * line);
        const auto h = static_cast<std::int64_t>(textHeight(scale));
        figure.fillRect(x, y, h, h, kInk);
        figure.fillRect(x + 1, y + 1, h - 2, h - 2, confidenceColour(l.confidence));
        drawText(figure, x + h + 4 * static_cast<std::int64_t>(scale), y, text, kInk, scale);
    }
    if (!options.caption.empty()) {
        drawText(figure, margin, options.size + 8 * static_cast<std::int64_t>(scale) + rows * line, options.caption,
                 kInk, scale);
    }
    return figure;
}

} // namespace facsmap
