// Skin-like shading in linear light with two camera-fixed lights (offscreen_renderer.hpp documents the choices).
// Needs a block `pc` with the FACSMAP_RENDER_PUSH_MEMBERS first (render_common.glsl, raster_common.glsl). No
// specialization constants here: the compute rasteriser's constant 0 is its workgroup size
// (render_fragment.glsl has the fragment shaders' constants).

vec3 encodeSrgb(vec3 linear) {
    vec3 c = clamp(linear, 0.0, 1.0);
    return mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(vec3(0.0031308), c));
}

// Wrapped diffuse (light reaches past the terminator, as it does through skin) with the wrapped part tinted warm
// (the subsurface scattering look), a soft Blinn-Phong highlight and a little sky/ground ambient.
vec3 skinLight(vec3 n, vec3 v, vec3 l, vec3 lightColour, vec3 albedo) {
    const float wrap = 0.45;
    const vec3 subsurfaceTint = vec3(0.85, 0.28, 0.18);
    const float ndl = dot(n, l);
    const float lambert = max(ndl, 0.0);
    const float wrapped = max((ndl + wrap) / (1.0 + wrap), 0.0);
    const vec3 diffuse = albedo * (vec3(lambert) + (wrapped - lambert) * subsurfaceTint);
    const vec3 h = normalize(l + v);
    const float fresnel = 0.04 + 0.96 * pow(1.0 - max(dot(h, v), 0.0), 5.0);
    const float specular = 0.35 * fresnel * pow(max(dot(n, h), 0.0), 28.0) * lambert;
    return lightColour * (diffuse + vec3(specular));
}

// The colour of a surface point in linear light.
vec3 shadeSkinLinear(vec3 worldPosition, vec3 worldNormal, vec3 albedo) {
    const vec3 right = pc.cameraRight.xyz;
    const vec3 up = pc.cameraUp.xyz;
    const vec3 toCamera = cross(right, up);
    const vec3 v = normalize(pc.eye.xyz - worldPosition);
    vec3 n = length(worldNormal) > 0.0 ? normalize(worldNormal) : v;
    // Two-sided: a normal facing away (inside of the lips, an inverted winding) is lit as seen.
    if (dot(n, v) < 0.0) n = -n;
    const vec3 key = normalize(-0.55 * right + 0.65 * up + 0.75 * toCamera);
    const vec3 fill = normalize(0.8 * right + 0.05 * up + 0.6 * toCamera);
    vec3 colour = skinLight(n, v, key, vec3(1.0, 0.97, 0.92) * 1.05, albedo);
    colour += skinLight(n, v, fill, vec3(0.55, 0.62, 0.75) * 0.45, albedo);
    const float sky = 0.5 + 0.5 * dot(n, up);
    colour += albedo * mix(vec3(0.05, 0.04, 0.035), vec3(0.09, 0.10, 0.12), sky);
    return colour;
}
