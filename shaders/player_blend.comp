#version 450
// Player, step 1 of 3 (one dispatch over the template's vertices): every workgroup evaluates all AU curves at the
// frame's time into shared memory, turns AU weights into shape weights through the AU table, then each invocation
// blends one template vertex: x(t) = x + sum_j s_j D_j. Mirrors frame_reference.cpp (same operation order).

layout(local_size_x_id = 0) in;

const uint kMaxAus = 256;
const uint kMaxShapes = 1024;

layout(std430, set = 0, binding = 0) readonly buffer Params { float time; } params;
layout(std430, set = 0, binding = 1) readonly buffer Curves { float curves[]; };      // 24 floats per curve
layout(std430, set = 0, binding = 2) readonly buffer CurveOffsets { uint curveOffsets[]; }; // auCount + 1
layout(std430, set = 0, binding = 3) readonly buffer ShapeAuOffsets { uint shapeAuOffsets[]; };
layout(std430, set = 0, binding = 4) readonly buffer ShapeAus { uint shapeAus[]; };
layout(std430, set = 0, binding = 5) readonly buffer ShapeAuWeights { float shapeAuWeights[]; };
layout(std430, set = 0, binding = 6) readonly buffer Rest { float rest[]; };          // 3 per vertex
layout(std430, set = 0, binding = 7) readonly buffer Displacements { float displacements[]; }; // shape-major
layout(std430, set = 0, binding = 8) writeonly buffer Frame { vec4 frame[]; };        // (x, 0), (n, 0) per vertex

layout(push_constant) uniform Push {
    uint vertices;
    uint auCount;
    uint shapeCount;
} pc;

shared float auWeight[kMaxAus];
shared float shapeWeight[kMaxShapes];

// curve.hpp's evaluateSegments: a fixed loop, the last piece with t0 <= t wins, s clamped to [0, 1].
float evaluateCurve(uint base, float t) {
    float v = 0.0;
    for (uint k = 0; k < 4; ++k) {
        const uint o = base + 6 * k;
        const float t0 = curves[o];
        if (t >= t0) {
            const float h = curves[o + 1] - t0;
            const float s = clamp((t - t0) / h, 0.0, 1.0);
            const float s2 = s * s;
            const float s3 = s2 * s;
            v = (2.0 * s3 - 3.0 * s2 + 1.0) * curves[o + 2] + (s3 - 2.0 * s2 + s) * h * curves[o + 4] +
                (-2.0 * s3 + 3.0 * s2) * curves[o + 3] + (s3 - s2) * h * curves[o + 5];
        }
    }
    return v;
}

void main() {
    const float t = params.time;
    for (uint a = gl_LocalInvocationID.x; a < pc.auCount; a += gl_WorkGroupSize.x) {
        float sum = 0.0;
        for (uint c = curveOffsets[a]; c < curveOffsets[a + 1]; ++c) {
            sum += evaluateCurve(24 * c, t);
        }
        auWeight[a] = clamp(sum, 0.0, 1.0);
    }
    barrier();
    for (uint j = gl_LocalInvocationID.x; j < pc.shapeCount; j += gl_WorkGroupSize.x) {
        float s = 0.0;
        for (uint e = shapeAuOffsets[j]; e < shapeAuOffsets[j + 1]; ++e) {
            s += shapeAuWeights[e] * auWeight[shapeAus[e]];
        }
        shapeWeight[j] = s;
    }
    barrier();

    const uint group = gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x;
    const uint v = group * gl_WorkGroupSize.x + gl_LocalInvocationID.x;
    if (v >= pc.vertices) {
        return;
    }
    vec3 x = vec3(rest[3 * v], rest[3 * v + 1], rest[3 * v + 2]);
    for (uint j = 0; j < pc.shapeCount; ++j) {
        const float s = shapeWeight[j];
        if (s != 0.0) {
            const uint o = 3 * (j * pc.vertices + v);
            x += s * vec3(displacements[o], displacements[o + 1], displacements[o + 2]);
        }
    }
    frame[2 * v] = vec4(x, 0.0);
}
