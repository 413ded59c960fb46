#version 450
#extension GL_GOOGLE_include_directive : require
// Compute rasteriser, resolve of triangles: shaded at the pixel centre, position and normal interpolated with
// perspective-correct barycentrics (as the graphics pipeline interpolates).
#include "raster_resolve.glsl"

void surfaceAt(uint triangle, uint pixel, out vec3 position, out vec3 normal) {
    const uvec3 v = uvec3(triangles.indices[3u * triangle], triangles.indices[3u * triangle + 1u],
                          triangles.indices[3u * triangle + 2u]);
    const vec3 p0 = vertexPosition(v.x), p1 = vertexPosition(v.y), p2 = vertexPosition(v.z);
    const vec4 c0 = pc.viewProjection * vec4(p0, 1.0);
    const vec4 c1 = pc.viewProjection * vec4(p1, 1.0);
    const vec4 c2 = pc.viewProjection * vec4(p2, 1.0);
    const vec2 s0 = toScreen(c0).xy, s1 = toScreen(c1).xy, s2 = toScreen(c2).xy;
    const vec2 p = vec2(float(pixel % pc.width) + 0.5, float(pixel / pc.width) + 0.5);
    // Screen-space barycentrics over w give the perspective-correct ones.
    vec3 b = vec3(edge(s1, s2, p), edge(s2, s0, p), edge(s0, s1, p)) / edge(s0, s1, s2);
    b = b / vec3(c0.w, c1.w, c2.w);
    b /= b.x + b.y + b.z;
    position = b.x * p0 + b.y * p1 + b.z * p2;
    normal = b.x * vertexNormal(v.x) + b.y * vertexNormal(v.y) + b.z * vertexNormal(v.z);
}
