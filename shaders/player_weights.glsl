// The first half of a frame (included by player_blend.comp and crowd_weights.comp): the AU curves of an instance
// evaluated at its time into shared memory (or the host's AU weights taken), AU weights turned into shape weights
// through the AU table (or the host's shape weights taken), into shared shapeWeight[]. Mirrors frame_reference.cpp
// (same operation order). The including shader declares its local size before including this.

#extension GL_GOOGLE_include_directive : require
#include "facsmap/rig/gpu_interface.h"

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

// Fills shapeWeight[0 .. pc.shapeCount) for parameter block `instance`; every invocation of the workgroup calls it
// (it holds barriers).
void computeShapeWeights(uint instance) {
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
}
