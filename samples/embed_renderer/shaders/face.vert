#version 450
// The host's vertex shader: reads facsmap's PositionNormalPacked vertices (R32G32B32_SFLOAT position at 0,
// A2B10G10R10_SNORM_PACK32 normal at 12; or the float layout), orthographic three-quarter view from +Z.
layout(location = 0) in vec3 position;
layout(location = 1) in vec4 normal;
layout(push_constant) uniform Push {
    vec4 centre; // xyz: centre of the target's bounds
    vec4 scale;  // x: 1 / half the largest extent (with a margin), y: height / width, zw: the face's place (clip)
} pc;
layout(location = 0) out vec3 viewNormal;

// Turned 25 degrees about Y and tilted 10 degrees about X (columns of a GLSL mat3).
const float cy = 0.906308, sy = 0.422618, cx = 0.984808, sx = 0.173648;
const mat3 view = mat3(cy, sx * sy, -cx * sy, 0.0, cx, sx, sy, -sx * cy, cx * cy);

void main() {
    const vec3 p = view * (position - pc.centre.xyz) * pc.scale.x;
    // Vulkan's clip space has y down and depth in [0, 1]: nearer (larger z) is smaller depth.
    gl_Position = vec4(p.x * pc.scale.y + pc.scale.z, -p.y + pc.scale.w, 0.5 - 0.45 * p.z, 1.0);
    viewNormal = view * normal.xyz;
}
