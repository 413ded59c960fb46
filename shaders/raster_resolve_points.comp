#version 450
#extension GL_GOOGLE_include_directive : require
// Compute rasteriser, resolve of points: a point is shaded at its own position and normal (as splat.frag); holes
// of a pixel between splats are filled from their neighbours (raster_resolve.glsl).
#define FACSMAP_RASTER_FILL_HOLES
#include "raster_resolve.glsl"

void surfaceAt(uint point, uint pixel, out vec3 position, out vec3 normal) {
    position = vertexPosition(point);
    normal = vertexNormal(point);
}
