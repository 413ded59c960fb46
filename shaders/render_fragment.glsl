// The fragment shaders' shading (mesh.frag, splat.frag): render_shading.glsl with the material and the sRGB choice
// as specialization constants. Needs render_common.glsl first.
#include "render_shading.glsl"

layout(constant_id = FACSMAP_SPEC_ALBEDO_R) const float kAlbedoR = 0.62;
layout(constant_id = FACSMAP_SPEC_ALBEDO_G) const float kAlbedoG = 0.42;
layout(constant_id = FACSMAP_SPEC_ALBEDO_B) const float kAlbedoB = 0.33;
// 1: the attachment is UNORM and the shader encodes sRGB; 0: the attachment's sRGB format encodes.
layout(constant_id = FACSMAP_SPEC_ENCODE_SRGB) const int kEncodeSrgb = 0;

vec4 shadeSkin(vec3 worldPosition, vec3 worldNormal) {
    const vec3 colour = shadeSkinLinear(worldPosition, worldNormal, vec3(kAlbedoR, kAlbedoG, kAlbedoB));
    return vec4(kEncodeSrgb != 0 ? encodeSrgb(colour) : colour, 1.0);
}
