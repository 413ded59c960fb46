#version 450
#extension GL_GOOGLE_include_directive : require
// Compute rasteriser, triangles: one invocation a triangle walks the pixel centres of its screen bounding box and
// writes the covered ones (edge functions, inclusive, so a shared edge has no crack) with the interpolated NDC depth
// (affine in screen space). Meant for dense meshes whose triangles cover a pixel or two; a big triangle is right
// but slow (one invocation loops over all its pixels). Triangles with a vertex behind the eye are skipped (the
// camera frames the face from outside it). No culling: scans do not agree on a winding (as the graphics pipeline).
#include "raster_common.glsl"

void main() {
    const uint triangle = invocationIndex();
    if (triangle >= pc.primitives) {
        return;
    }
    const vec4 c0 = pc.viewProjection * vec4(vertexPosition(triangles.indices[3u * triangle]), 1.0);
    const vec4 c1 = pc.viewProjection * vec4(vertexPosition(triangles.indices[3u * triangle + 1u]), 1.0);
    const vec4 c2 = pc.viewProjection * vec4(vertexPosition(triangles.indices[3u * triangle + 2u]), 1.0);
    if (!(c0.w > 0.0 && c1.w > 0.0 && c2.w > 0.0)) {
        return;
    }
    const vec3 s0 = toScreen(c0), s1 = toScreen(c1), s2 = toScreen(c2);
    const float area = edge(s0.xy, s1.xy, s2.xy);
    if (!(abs(area) > 0.0)) {
        return; // degenerate on screen (or NaN)
    }
    const vec2 lo = min(min(s0.xy, s1.xy), s2.xy), hi = max(max(s0.xy, s1.xy), s2.xy);
    const int x0 = max(int(ceil(lo.x - 0.5)), 0), x1 = min(int(floor(hi.x - 0.5)), int(pc.width) - 1);
    const int y0 = max(int(ceil(lo.y - 0.5)), 0), y1 = min(int(floor(hi.y - 0.5)), int(pc.height) - 1);
    const float inverseArea = 1.0 / area;
    for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
            const vec2 p = vec2(float(x) + 0.5, float(y) + 0.5);
            const float b0 = edge(s1.xy, s2.xy, p) * inverseArea;
            const float b1 = edge(s2.xy, s0.xy, p) * inverseArea;
            const float b2 = edge(s0.xy, s1.xy, p) * inverseArea;
            if (b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0) {
                const float depth = b0 * s0.z + b1 * s1.z + b2 * s2.z;
                if (depth >= 0.0 && depth <= 1.0) {
                    depthTest(x, y, visibilityWord(depth, triangle));
                }
            }
        }
    }
}
