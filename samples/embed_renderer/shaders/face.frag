#version 450
// Lambert with a key light from the upper left and a little ambient; both sides lit (the scan may face either way).
layout(location = 0) in vec3 viewNormal;
layout(location = 0) out vec4 colour;

void main() {
    const vec3 n = normalize(viewNormal);
    const vec3 light = normalize(vec3(-0.35, 0.45, 1.0));
    const float diffuse = abs(dot(n, light));
    const vec3 albedo = vec3(0.80, 0.64, 0.55);
    colour = vec4(albedo * (0.18 + 0.82 * diffuse), 1.0);
}
