#version 450
// Player, step 1 of 3 (one dispatch over the template's vertices): every workgroup evaluates all AU curves at the
// frame's time into shared memory (or takes the host's AU weights), turns AU weights into shape weights through the
// AU table (or takes the host's shape weights), then each invocation blends one template vertex:
// x(t) = x + sum_j s_j D_j. Mirrors frame_reference.cpp (same operation order).
// Workgroup z is the instance of a crowd (facsmap/playback/crowd.hpp): its parameters are entry pc.firstInstance + z,
// its frame the z-th of the bound scratch; a Player dispatches z = 1 with one parameter block.

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

layout(local_size_x_id = FACSMAP_SPEC_WORKGROUP_SIZE) in;

const uint kMaxAus = FACSMAP_PLAYER_MAX_AUS;
const uint kMaxShapes = FACSMAP_PLAYER_MAX_SHAPES;

struct InstanceParams {
    float time;
    uint mode;      // FACSMAP_BLEND_MODE_*
    uint curveBase; // the instance's first entry in curveOffsets (0 for a Player)
    uint unused;
    float weights[FACSMAP_PLAYER_MAX_SHAPES]; // AU or shape weights of a weights-driven frame
};
layout(std430, set = 0, binding = FACSMAP_BLEND_PARAMS) readonly buffer Params {
    InstanceParams instances[]; // FACSMAP_BLEND_PARAMS_WORDS words each
};
layout(std430, set = 0, binding = FACSMAP_BLEND_CURVES) readonly buffer Curves {
    float curves[]; // FACSMAP_CURVE_FLOATS per curve
};
layout(std430, set = 0, binding = FACSMAP_BLEND_CURVE_OFFSETS) readonly buffer CurveOffsets {
    uint curveOffsets[]; // auCount + 1 an instance, indices into curves
};
layout(std430, set = 0, binding = FACSMAP_BLEND_SHAPE_AU_OFFSETS) readonly buffer ShapeAuOffsets {
    uint shapeAuOffsets[];
};
layout(std430, set = 0, binding = FACSMAP_BLEND_SHAPE_AUS) readonly buffer ShapeAus { uint shapeAus[]; };
layout(std430, set = 0, binding = FACSMAP_BLEND_SHAPE_AU_WEIGHTS) readonly buffer ShapeAuWeights {
    float shapeAuWeights[];
};
layout(std430, set = 0, binding = FACSMAP_BLEND_REST) readonly buffer Rest { float rest[]; }; // 3 per vertex
// Shape-major, 3 floats a vertex; a texel buffer because lavapipe fetches texels for all lanes at once and loads
// storage buffers lane by lane (docs: LAVAPIPE.md of the guide).
layout(set = 0, binding = FACSMAP_BLEND_DISPLACEMENTS) uniform samplerBuffer displacements;
layout(std430, set = 0, binding = FACSMAP_BLEND_FRAME) writeonly buffer Frame {
    vec4 frame[]; // FACSMAP_PLAYER_FRAME_VEC4S per vertex: (x, 0), (n, 0)
};

layout(push_constant) uniform Push { FACSMAP_BLEND_PUSH_MEMBERS } pc;

shared float auWeight[kMaxAus];
shared float shapeWeight[kMaxShapes];

// curve.hpp's evaluateSegments: a fixed loop, the last piece with t0 <= t wins, s clamped to [0, 1].
float evaluateCurve(uint base, float t) {
    float v = 0.0;
    for (uint k = 0; k < FACSMAP_CURVE_SEGMENTS; ++k) {
        const uint o = base + FACSMAP_CURVE_SEGMENT_FLOATS * k;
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
    const uint instance = pc.firstInstance + gl_WorkGroupID.z;
    const float t = instances[instance].time;
    // The same for the whole workgroup, so the barriers below stay in uniform control flow.
    const uint mode = instances[instance].mode;
    const uint curveBase = instances[instance].curveBase;
    for (uint a = gl_LocalInvocationID.x; a < pc.auCount; a += gl_WorkGroupSize.x) {
        float sum = 0.0;
        if (mode == FACSMAP_BLEND_MODE_AU_WEIGHTS) {
            sum = instances[instance].weights[a];
        } else {
            for (uint c = curveOffsets[curveBase + a]; c < curveOffsets[curveBase + a + 1]; ++c) {
                sum += evaluateCurve(FACSMAP_CURVE_FLOATS * c, t);
            }
        }
        auWeight[a] = clamp(sum, 0.0, 1.0);
    }
    barrier();
    for (uint j = gl_LocalInvocationID.x; j < pc.shapeCount; j += gl_WorkGroupSize.x) {
        float s = 0.0;
        if (mode == FACSMAP_BLEND_MODE_SHAPE_WEIGHTS) {
            s = clamp(instances[instance].weights[j], 0.0, 1.0);
        } else {
            for (uint e = shapeAuOffsets[j]; e < shapeAuOffsets[j + 1]; ++e) {
                s += shapeAuWeights[e] * auWeight[shapeAus[e]];
            }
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
            const int o = int(3 * (j * pc.vertices + v));
            x += s * vec3(texelFetch(displacements, o).x, texelFetch(displacements, o + 1).x,
                          texelFetch(displacements, o + 2).x);
        }
    }
    frame[FACSMAP_PLAYER_FRAME_VEC4S * (gl_WorkGroupID.z * pc.vertices + v)] = vec4(x, 0.0);
}
