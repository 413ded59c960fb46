#version 450
// Crowd map step writing PlayerVertexFormat::PositionNormalPacked (16 bytes a vertex), see player_map.glsl.
#extension GL_GOOGLE_include_directive : require
#define FACSMAP_CROWD_MAP
#include "player_map.glsl"
