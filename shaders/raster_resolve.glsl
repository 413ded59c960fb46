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
// An empty pixel that at least 3 of its 4 edge neighbours cover is a hole between splats, not the background beside
// the silhouette: it takes the nearest of them (the front surface where two show through). Four neighbours, not
// eight: every background pixel pays for the test (lavapipe runs the branch for all lanes), 2.5 ms at 1024^2.
uint64_t filledHole(uint pixel) {
    const uint x = pixel % pc.width, y = pixel / pc.width;
    const uint64_t empty = ~0ul;
    const uint64_t left = x > 0u ? visibilityAt(pixel - 1u) : empty;
    const uint64_t right = x + 1u < pc.width ? visibilityAt(pixel + 1u) : empty;
    const uint64_t up = y > 0u ? visibilityAt(pixel - pc.width) : empty;
    const uint64_t down = y + 1u < pc.height ? visibilityAt(pixel + pc.width) : empty;
    const uint covered = uint(!isEmpty(left)) + uint(!isEmpty(right)) + uint(!isEmpty(up)) + uint(!isEmpty(down));
    return covered >= 3u ? min(min(left, right), min(up, down)) : empty;
}
#endif

void main() {
    const uint pixel = invocationIndex();
    if (pixel >= pc.width * pc.height) {
        return;
    }
    uint64_t word = visibilityAt(pixel);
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
