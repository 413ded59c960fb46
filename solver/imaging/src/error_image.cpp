#include "facsmap/imaging/error_image.hpp"

#include "facsmap/imaging/colour_map.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/imaging/image_draw.hpp"
#include "facsmap/imaging/software_raster.hpp"

#include <cmath>
#include <cstdio>

namespace facsmap {

std::vector<Rgba8> errorColours(std::span<const double> distance, double maxDistance) {
    std::vector<Rgba8> colours(distance.size());
    for (std::size_t i = 0; i < colours.size(); ++i) {
        colours[i] = std::isfinite(distance[i]) ? heatColourOf(distance[i], maxDistance) : Rgba8{150, 150, 150, 255};
    }
    return colours;
}

Image renderErrorImage(const Mesh& mesh, std::span<const double> distance, double maxDistance,
                       const ErrorImageOptions& options) {
    if (distance.size() != mesh.vertexCount()) {
        throw InvalidInput("renderErrorImage: " + std::to_string(distance.size()) + " distances for " +
                           std::to_string(mesh.vertexCount()) + " vertices");
    }
    if (mesh.isPointCloud()) {
        throw InvalidInput("renderErrorImage: the mesh has no faces");
    }
    if (options.size < 64) {
        throw InvalidInput("renderErrorImage: size " + std::to_string(options.size) + " below 64");
    }
    const Rgba8 background{255, 255, 255, 255};
    const Rgba8 ink{20, 20, 20, 255};
    const std::vector<Rgba8> colours = errorColours(distance, maxDistance);
    const std::vector<Triangle> triangles = mesh.triangles();
    const OrthographicCamera camera =
        frameOrthographic(mesh.positions, {}, options.view, options.size, options.size, 0.04);
    const RasterImage face = rasterize(mesh.positions, triangles, colours, camera, background);

    const std::uint32_t scale = options.size >= 384 ? 2 : 1;
    const std::uint32_t barH = 6 * scale;
    const std::uint32_t strip = textHeight(scale) * 2 + barH + 10 * scale;
    Image figure(options.size, options.size + strip, background);
    figure.blit(face.image, 0, 0);
    const std::int64_t margin = 8 * static_cast<std::int64_t>(scale);
    std::int64_t y = options.size;
    if (!options.caption.empty()) {
        drawText(figure, margin, y, options.caption, ink, scale);
    }
    y += textHeight(scale) + 3 * static_cast<std::int64_t>(scale);
    char high[64];
    std::snprintf(high, sizeof high, "%.3g%s%s", maxDistance, options.units.empty() ? "" : " ", options.units.c_str());
    drawColourBar(figure, margin, y, options.size - 2 * static_cast<std::uint32_t>(margin), barH, "0", high, ink,
                  scale);
    return figure;
}

} // namespace facsmap
