#version 450
// Player map step writing PlayerVertexFormat::PositionNormalPacked (16 bytes a vertex), see player_map.glsl.
#extension GL_GOOGLE_include_directive : require
#include "player_map.glsl"
