// The compute rasteriser's resolve passes (raster_resolve_points.comp, raster_resolve_triangles.comp): one invocation
// a pixel shades the primitive the visibility buffer kept there with the renderer's skin shading
// (render_shading.glsl) and writes the sRGB-encoded RGBA8 straight into the readback buffer. Two shaders, not one
// with a branch: lavapipe runs both sides of a branch for every pixel, so the points would pay for the triangles.
// Each defines `bool surfaceAt(uint primitive, uint pixel, out vec3 position, out vec3 normal)` before including this.
#include "raster_common.glsl"
#include "render_shading.glsl"

uint packRgba8(vec3 srgb) {
    const uvec3 q = uvec3(clamp(srgb, 0.0, 1.0) * 255.0 + 0.5);
    return q.r | (q.g << 8) | (q.b << 16) | (255u << 24);
}

void surfaceAt(uint primitive, uint pixel, out vec3 position, out vec3 normal);

bool isEmpty(uint64_t word) { return uint(word >> 32) == FACSMAP_RASTER_EMPTY_WORD; }

#ifdef FACSMAP_RASTER_FILL_HOLES
// An empty pixel that at least 5 of its 8 neighbours cover is a hole between splats, not the background beside the
// silhouette: it takes the nearest of those neighbours (the front surface where two show through).
uint64_t filledHole(uint pixel) {
    const int x = int(pixel % pc.width), y = int(pixel / pc.width);
    uint64_t nearest = ~0ul;
    uint covered = 0u;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            const int nx = x + dx, ny = y + dy;
            if ((dx != 0 || dy != 0) && nx >= 0 && ny >= 0 && nx < int(pc.width) && ny < int(pc.height)) {
                const uint64_t neighbour = visibility.pixels[uint(ny) * pc.width + uint(nx)];
                if (!isEmpty(neighbour)) {
                    ++covered;
                    nearest = min(nearest, neighbour);
                }
            }
        }
    }
    return covered >= 5u ? nearest : ~0ul;
}
#endif

void main() {
    const uint pixel = invocationIndex();
    if (pixel >= pc.width * pc.height) {
        return;
    }
    uint64_t word = visibility.pixels[pixel];
#ifdef FACSMAP_RASTER_FILL_HOLES
    if (isEmpty(word)) {
        word = filledHole(pixel);
    }
#endif
    if (isEmpty(word)) {
        image.pixels[pixel] = params.background;
        return;
    }
    vec3 position, normal;
    surfaceAt(uint(word & 0xFFFFFFFFul), pixel, position, normal);
    image.pixels[pixel] = packRgba8(encodeSrgb(shadeSkinLinear(position, normal, params.albedo.rgb)));
}
