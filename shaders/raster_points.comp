#version 450
#extension GL_GOOGLE_include_directive : require
// Compute rasteriser, point clouds: each point writes a camera-facing disc of the splat radius (pc.eye.w, world
// units) at its own depth into the visibility buffer, as splat.vert + splat.frag draw it. The disc's pixel radius
// comes from projecting the point moved by that radius along the camera's up axis; the pixel under the point is
// always written, so no point vanishes between pixel centres.
#include "raster_common.glsl"

void main() {
    const uint point = invocationIndex();
    if (point >= pc.primitives) {
        return;
    }
    const vec3 position = vertexPosition(point);
    if (params.cullBackfacing != 0u && dot(vertexNormal(point), pc.eye.xyz - position) < 0.0) {
        return; // as splat.vert: the far side of a closed scan is hidden anyway
    }
    const vec4 clip = pc.viewProjection * vec4(position, 1.0);
    if (clip.w <= 0.0) {
        return;
    }
    const vec3 centre = toScreen(clip);
    if (!(centre.z >= 0.0 && centre.z <= 1.0)) {
        return; // outside the depth range (or NaN): clipped, as the graphics pipeline clips
    }
    if (!(all(greaterThan(centre.xy, vec2(-params.maxRadius))) &&
          all(lessThan(centre.xy, vec2(pc.width, pc.height) + params.maxRadius)))) {
        return; // no pixel of the image within reach (and pixel numbers stay small integers)
    }
    const vec4 clipUp = pc.viewProjection * vec4(position + pc.eye.w * pc.cameraUp.xyz, 1.0);
    // A point closer to the eye than its own splat radius projects the offset behind the eye: the largest disc then.
    const float radius = clipUp.w > 0.0 ? min(distance(toScreen(clipUp).xy, centre.xy), params.maxRadius)
                                        : params.maxRadius;
    // The disc is centred on the point's pixel, not on its sub-pixel position: a square loop of fixed size for a
    // given radius (lavapipe runs 8 points in lock step, each loop as long as the longest), at most half a pixel off.
    const int px = int(floor(centre.x)), py = int(floor(centre.y));
    const int reach = int(radius);
    const int r2 = int(radius * radius);
    const uint64_t word = visibilityWord(centre.z, point);
    for (int dy = -reach; dy <= reach; ++dy) {
        const int y = py + dy;
        for (int dx = -reach; dx <= reach; ++dx) {
            const int x = px + dx;
            if (dx * dx + dy * dy <= r2 && x >= 0 && y >= 0 && x < int(pc.width) && y < int(pc.height)) {
                depthTest(x, y, word);
            }
        }
    }
}
