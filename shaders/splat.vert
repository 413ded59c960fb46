#version 450
#extension GL_GOOGLE_include_directive : require
// Offscreen renderer, point clouds: one triangle per point circumscribing a camera-facing disc of radius pc.eye.w
// (the fragment shader cuts the disc out). Not instanced and not gl_PointSize: lavapipe runs an instanced draw one
// instance at a time (1M instances took ~13 s a frame) and its point size range is limited. The points are pulled
// from the player output bound as a storage buffer, vertex gl_VertexIndex / 3, corner gl_VertexIndex % 3.
#include "render_common.glsl"

// 1: PositionNormalFloat (6 words a point); 0: PositionNormalPacked (4 words, normal as snorm 10-10-10-2).
layout(constant_id = FACSMAP_SPEC_FLOAT_NORMALS) const int kFloatNormals = 0;
// 1: points whose normal faces away from the camera are dropped (a closed scan's far side is hidden anyway and
// lavapipe's cost is per triangle).
layout(constant_id = FACSMAP_SPEC_CULL_BACKFACING) const int kCullBackfacing = 1;

layout(std430, set = 0, binding = FACSMAP_SPLAT_POINTS) readonly buffer Points {
    uint words[];
} points;

layout(location = 0) out vec3 outPosition;
layout(location = 1) out vec3 outNormal;
layout(location = 2) out vec2 outCorner;

// An equilateral triangle around the unit circle.
const vec2 kCorners[3] = vec2[](vec2(0.0, 2.0), vec2(-1.7320508, -1.0), vec2(1.7320508, -1.0));

float snorm10(uint bits) { return FACSMAP_SNORM10_DECODE(bits); }

void main() {
    const uint point = uint(gl_VertexIndex) / 3u;
    const vec2 corner = kCorners[uint(gl_VertexIndex) % 3u];
    const uint stride = kFloatNormals != 0 ? uint(FACSMAP_FLOAT_VERTEX_WORDS) : uint(FACSMAP_PACKED_VERTEX_WORDS);
    const uint base = point * stride;
    const vec3 position = vec3(uintBitsToFloat(points.words[base]), uintBitsToFloat(points.words[base + 1u]),
                               uintBitsToFloat(points.words[base + 2u]));
    vec3 normal;
    if (kFloatNormals != 0) {
        normal = vec3(uintBitsToFloat(points.words[base + 3u]), uintBitsToFloat(points.words[base + 4u]),
                      uintBitsToFloat(points.words[base + 5u]));
    } else {
        const uint packed = points.words[base + 3u];
        normal = vec3(snorm10(FACSMAP_SNORM10_X_BITS(packed)), snorm10(FACSMAP_SNORM10_Y_BITS(packed)),
                      snorm10(FACSMAP_SNORM10_Z_BITS(packed)));
    }
    if (kCullBackfacing != 0 && dot(normal, pc.eye.xyz - position) < 0.0) {
        gl_Position = vec4(2.0, 2.0, 2.0, 1.0); // all three corners outside the clip volume: rejected before setup
        outPosition = position;
        outNormal = normal;
        outCorner = corner;
        return;
    }
    outPosition = position;
    outNormal = normal;
    outCorner = corner;
    const vec3 expanded = position + pc.eye.w * (corner.x * pc.cameraRight.xyz + corner.y * pc.cameraUp.xyz);
    gl_Position = pc.viewProjection * vec4(expanded, 1.0);
}
