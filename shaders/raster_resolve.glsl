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

void main() {
    const uint pixel = invocationIndex();
    if (pixel >= pc.width * pc.height) {
        return;
    }
    const uint64_t word = visibility.pixels[pixel];
    if (uint(word >> 32) == FACSMAP_RASTER_EMPTY_WORD) {
        image.pixels[pixel] = params.background;
        return;
    }
    vec3 position, normal;
    surfaceAt(uint(word & 0xFFFFFFFFul), pixel, position, normal);
    image.pixels[pixel] = packRgba8(encodeSrgb(shadeSkinLinear(position, normal, params.albedo.rgb)));
}
