#version 450
// Crowd map step writing PlayerVertexFormat::PositionNormalCompact (8 bytes a vertex), see player_map.glsl.
#define PLAYER_OUTPUT_COMPACT 1
#extension GL_GOOGLE_include_directive : require
#define FACSMAP_CROWD_MAP
#include "player_map.glsl"
