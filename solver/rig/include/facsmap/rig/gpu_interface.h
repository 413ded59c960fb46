#ifndef FACSMAP_RIG_GPU_INTERFACE_H
#define FACSMAP_RIG_GPU_INTERFACE_H
/// @file
/// The contract between the C++ of the Player and the offscreen renderer and their shaders, written once in the one
/// language both read: the C preprocessor. The shaders include it as "facsmap/rig/gpu_interface.h"
/// (shaders/CMakeLists.txt passes -I solver/rig/include), the C++ as <facsmap/rig/gpu_interface.h>. Everything is a
/// #define; the macros expand to expressions that mean the same in GLSL and C++ (float(x) is a cast in both, 1.0f a
/// float literal in both); where the languages differ (a type name, std::max against max) the __cplusplus guard picks
/// the spelling. It lives in the rig module because the dense record is the rig's GPU layout (playback_rig.hpp).
///
/// - Limits: the AU and shape counts the blend's shared-memory arrays hold, the binding triangles a record can name.
/// - The dense record (playback_rig.hpp has the formulas): 7 words on the host; on the device 3 words (below, "The
///   dense record"), c and w in the rest table (FACSMAP_MAP_RESTS, only where c is not 0 or w not 1).
///     word 0: template triangle (bits 0-19) | falloff weight w as unorm12 (bits 20-31)
///     word 1: b1 as unorm16 (bits 0-15) | b2 as unorm16 (bits 16-31); b0 = 1 - b1 - b2
///     word 2: offset d (float bits, a whole number of offsetScale steps); words 3-5: c (float bits);
///     word 6: cn / 2 as snorm 10-10-10
/// - snorm 10-10-10-2 (VK_FORMAT_A2B10G10R10_SNORM_PACK32 order, x bits 0-9, y 10-19, z 20-29, w = 0): q =
///   round_half_away_from_zero(clamp(v, -1, 1) * 511) per component; decoded as max(q / 511, -1).
/// - The descriptor bindings of each pipeline (storage buffers first, then uniform texel buffers, as
///   engine/gpu's ComputePipeline lays them out), specialization-constant ids and push-constant blocks (member lists
///   a GLSL block and a C++ struct both expand; C++ spells mat4 and vec4 as GLM's, so it includes <glm/glm.hpp>
///   before it expands FACSMAP_RENDER_PUSH_MEMBERS).

#ifdef __cplusplus
#include <algorithm>
#include <cstdint>
#define FACSMAP_GLSL_UINT std::uint32_t
#define FACSMAP_GLSL_VEC4 glm::vec4
#define FACSMAP_GLSL_MAT4 glm::mat4
#define FACSMAP_GLSL_MAX std::max
#else
#define FACSMAP_GLSL_UINT uint
#define FACSMAP_GLSL_VEC4 vec4
#define FACSMAP_GLSL_MAT4 mat4
#define FACSMAP_GLSL_MAX max
#endif

// ---- Limits ------------------------------------------------------------------------------------------------------
#define FACSMAP_PLAYER_MAX_AUS 256     // player_blend.comp's shared auWeight[]
#define FACSMAP_PLAYER_MAX_SHAPES 1024 // player_blend.comp's shared shapeWeight[]

// ---- The dense record ----------------------------------------------------------------------------------------------
#define FACSMAP_RECORD_WORDS 7 // on the host (PlaybackRig::records)
// On the device: 3 words a vertex, one R32G32B32_UINT texel (three R32_UINT texels where the device cannot view that
// format, FACSMAP_SPEC_RGB_RECORDS):
//   word 0: b1 | b2, as host word 1
//   word 1: cn / 2 as snorm 10-10-10 (bits 0-29, as host word 6) | the triangle's bits 16-17 (bits 30-31)
//   word 2: the triangle's bits 0-15 (bits 0-15) | the offset d as snorm16 q (bits 16-31, two's complement):
//           d = float(q) * offsetScale (PlaybackRig::offsetScale, the map's push block), the host record's value
// The falloff weight w and the rest complement c live in a rest table that holds only the vertices whose c is not 0
// or whose w is not 1, (c, w) a texel, found through a bit mask a group of 32 vertices (FACSMAP_MAP_REST_GROUPS); a
// vertex without one has c = 0 and w = 1 (playback_rig.hpp: a bound vertex its binding reproduces stores c = 0).
#define FACSMAP_DEVICE_RECORD_WORDS 3
#define FACSMAP_DEVICE_RECORD_BARYCENTRIC_WORD 0
#define FACSMAP_DEVICE_RECORD_REST_NORMAL_WORD 1
#define FACSMAP_DEVICE_RECORD_TRIANGLE_OFFSET_WORD 2
#define FACSMAP_DEVICE_TRIANGLE_LOW_MASK 0xFFFFu
#define FACSMAP_DEVICE_TRIANGLE_HIGH_SHIFT 30 // of word 1; the bits go to 16-17 of the triangle
#define FACSMAP_DEVICE_PACK_NORMAL_TRIANGLE(cnBits, triangle)                                                          \
    ((cnBits) | (((triangle) >> 16) << FACSMAP_DEVICE_TRIANGLE_HIGH_SHIFT))
#define FACSMAP_DEVICE_PACK_TRIANGLE_OFFSET(triangle, offsetQ)                                                         \
    (((triangle)&FACSMAP_DEVICE_TRIANGLE_LOW_MASK) | (((offsetQ)&0xFFFFu) << 16))
#define FACSMAP_DEVICE_TRIANGLE(word1, word2)                                                                          \
    (((word2)&FACSMAP_DEVICE_TRIANGLE_LOW_MASK) | (((word1) >> FACSMAP_DEVICE_TRIANGLE_HIGH_SHIFT) << 16))
#define FACSMAP_DEVICE_REST_NORMAL_MASK 0x3FFFFFFFu
#define FACSMAP_RECORD_TRIANGLE_WEIGHT_WORD 0
#define FACSMAP_RECORD_BARYCENTRIC_WORD 1
#define FACSMAP_RECORD_OFFSET_WORD 2
#define FACSMAP_RECORD_REST_WORD 3 // c.x; c.y and c.z follow
#define FACSMAP_RECORD_REST_NORMAL_WORD 6
#define FACSMAP_RECORD_TRIANGLE_BITS 20 // of host word 0
#define FACSMAP_RECORD_TRIANGLE_MASK 0xFFFFFu
#define FACSMAP_RECORD_MAX_TRIANGLES (1u << 18) // what the device record's 18 triangle bits can name
#define FACSMAP_RECORD_WEIGHT_MAX 4095          // unorm12
#define FACSMAP_RECORD_B2_SHIFT 16
#define FACSMAP_RECORD_B1_MASK 0xFFFFu
#define FACSMAP_RECORD_BARYCENTRIC_MAX 65535 // unorm16

#define FACSMAP_RECORD_PACK_TRIANGLE_WEIGHT(triangle, weightQ)                                                         \
    ((triangle) | ((weightQ) << FACSMAP_RECORD_TRIANGLE_BITS))
#define FACSMAP_RECORD_PACK_BARYCENTRICS(b1Q, b2Q) ((b1Q) | ((b2Q) << FACSMAP_RECORD_B2_SHIFT))
#define FACSMAP_RECORD_TRIANGLE(word0) ((word0)&FACSMAP_RECORD_TRIANGLE_MASK)
#define FACSMAP_RECORD_WEIGHT_Q(word0) ((word0) >> FACSMAP_RECORD_TRIANGLE_BITS)
#define FACSMAP_RECORD_WEIGHT(word0) (float(FACSMAP_RECORD_WEIGHT_Q(word0)) * (1.0f / 4095.0f))
#define FACSMAP_RECORD_B1(word1) (float((word1)&FACSMAP_RECORD_B1_MASK) * (1.0f / 65535.0f))
#define FACSMAP_RECORD_B2(word1) (float((word1) >> FACSMAP_RECORD_B2_SHIFT) * (1.0f / 65535.0f))

// ---- snorm 10-10-10-2 ----------------------------------------------------------------------------------------------
#define FACSMAP_SNORM10_MASK 0x3FFu
#define FACSMAP_SNORM10_Y_SHIFT 10
#define FACSMAP_SNORM10_Z_SHIFT 20
#define FACSMAP_SNORM10_SCALE 511.0f
// Three components already rounded to integers (as unsigned, two's complement) into one word.
#define FACSMAP_SNORM10_PACK(qx, qy, qz)                                                                               \
    (((qx)&FACSMAP_SNORM10_MASK) | (((qy)&FACSMAP_SNORM10_MASK) << FACSMAP_SNORM10_Y_SHIFT) |                          \
     (((qz)&FACSMAP_SNORM10_MASK) << FACSMAP_SNORM10_Z_SHIFT))
#define FACSMAP_SNORM10_X_BITS(packed) ((packed)&FACSMAP_SNORM10_MASK)
#define FACSMAP_SNORM10_Y_BITS(packed) (((packed) >> FACSMAP_SNORM10_Y_SHIFT) & FACSMAP_SNORM10_MASK)
#define FACSMAP_SNORM10_Z_BITS(packed) (((packed) >> FACSMAP_SNORM10_Z_SHIFT) & FACSMAP_SNORM10_MASK)
// One component's 10 bits, sign-extended, to a float in [-1, 1].
#define FACSMAP_SNORM10_DECODE(bits) FACSMAP_GLSL_MAX(float(int((bits) << 22) >> 22) / 511.0f, -1.0f)

// ---- Curves (animation/curve.hpp's CurveSegments) ----------------------------------------------------------------
#define FACSMAP_CURVE_SEGMENTS 4
#define FACSMAP_CURVE_SEGMENT_FLOATS 6 // t0, t1, v0, v1, m0, m1
#define FACSMAP_CURVE_FLOATS 24

// ---- Player buffers ------------------------------------------------------------------------------------------------
#define FACSMAP_PLAYER_FRAME_VEC4S 2   // a template vertex's frame entry: (x, 0), (n, 0)
#define FACSMAP_PACKED_VERTEX_WORDS 4  // PlayerVertexFormat::PositionNormalPacked: x, y, z, snorm10 normal
#define FACSMAP_FLOAT_VERTEX_WORDS 6   // PlayerVertexFormat::PositionNormalFloat: x, y, z, nx, ny, nz
#define FACSMAP_COMPACT_VERTEX_WORDS 2 // PlayerVertexFormat::PositionNormalCompact (below)

// ---- PlayerVertexFormat::PositionNormalCompact (facsmap/rig/compact_vertex.hpp) -------------------------------------
// word 0: x (bits 0-15) | y (bits 16-31); word 1: z (bits 0-15) | octahedral normal (bits 16-31). x, y, z are unorm16
// over the rig's position box: q = floor(clamp((p - origin) * scale, 0, 65535) + 0.5) with scale = 65535 / extent,
// decoded p = origin + q * (extent / 65535). The normal: its octahedral projection o (lower hemisphere folded), each
// component as snorm8 (round half away from zero of o * 127, two's complement; decoded max(q / 127, -1), so 0 and
// the axes are exact), u in bits 16-23 and v in bits 24-31; a zero normal is stored as +z.
#define FACSMAP_COMPACT_POSITION_MAX 65535.0f
#define FACSMAP_COMPACT_OCT_SCALE 127.0f
#define FACSMAP_COMPACT_OCT_DECODE(bits) FACSMAP_GLSL_MAX(float(int((bits) << 24) >> 24) / 127.0f, -1.0f)
#define FACSMAP_COMPACT_HIGH_SHIFT 16
#define FACSMAP_COMPACT_LOW_MASK 0xFFFFu
#define FACSMAP_COMPACT_OCT_V_SHIFT 8
#define FACSMAP_COMPACT_OCT_MASK 0xFFu

// ---- Specialization constants --------------------------------------------------------------------------------------
#define FACSMAP_SPEC_WORKGROUP_SIZE 0 // every compute shader: engine/gpu's ComputePipeline sets constant 0
// player_blend.comp, crowd_blend.comp: true where the displacements are viewed as R32G32B32_SFLOAT texels (one fetch
// a vertex and shape), false for R32_SFLOAT (three); the same floats either way (RigAsset picks what the device has).
#define FACSMAP_SPEC_RGB_DISPLACEMENTS 1
// player_map.glsl: true where the device records are viewed as R32G32B32_UINT texels (one fetch a vertex), false for
// R32_UINT (three); the same words either way.
#define FACSMAP_SPEC_RGB_RECORDS 1
#define FACSMAP_SPEC_ALBEDO_R 0 // render_shading.glsl
#define FACSMAP_SPEC_ALBEDO_G 1
#define FACSMAP_SPEC_ALBEDO_B 2
#define FACSMAP_SPEC_ENCODE_SRGB 3
#define FACSMAP_SPEC_FLOAT_NORMALS 10   // splat.vert
#define FACSMAP_SPEC_CULL_BACKFACING 11 // splat.vert
#define FACSMAP_SPEC_RASTER_COMPACT 1   // raster_common.glsl: the renderer draws PositionNormalCompact frames

// ---- player_blend.comp ---------------------------------------------------------------------------------------------
#define FACSMAP_BLEND_PARAMS 0
#define FACSMAP_BLEND_CURVES 1
#define FACSMAP_BLEND_CURVE_OFFSETS 2
#define FACSMAP_BLEND_SHAPE_AU_OFFSETS 3
#define FACSMAP_BLEND_SHAPE_AUS 4
#define FACSMAP_BLEND_SHAPE_AU_WEIGHTS 5
#define FACSMAP_BLEND_REST 6
#define FACSMAP_BLEND_FRAME 7
#define FACSMAP_BLEND_STORAGE_BUFFERS 8
// Uniform texel buffers after the storage buffers: the displacements (R32_SFLOAT), gathered per shape.
#define FACSMAP_BLEND_DISPLACEMENTS 8
#define FACSMAP_BLEND_TEXEL_BUFFERS 1
// A slot's parameters (host-visible, written at each submit/record), one block an instance (a Player has one): time,
// what drives the frame, the instance's first entry in the curve offsets, an unused word, then the weights of a
// weights-driven frame (AU or shape weights, in the rig's order).
#define FACSMAP_BLEND_MODE_CURVES 0u        // AU weights from the curves at `time` (a recipe)
#define FACSMAP_BLEND_MODE_AU_WEIGHTS 1u    // AU weights as given, clamped to [0, 1]; shapes through the AU table
#define FACSMAP_BLEND_MODE_SHAPE_WEIGHTS 2u // shape weights as given, clamped to [0, 1]; no AU table
#define FACSMAP_BLEND_PARAMS_HEADER_WORDS 4
#define FACSMAP_BLEND_PARAMS_WORDS (FACSMAP_BLEND_PARAMS_HEADER_WORDS + FACSMAP_PLAYER_MAX_SHAPES)
// firstInstance: the parameter block of workgroup z = 0 (a crowd's rig group; 0 for a Player).
#define FACSMAP_BLEND_PUSH_MEMBERS                                                                                     \
    FACSMAP_GLSL_UINT vertices;                                                                                        \
    FACSMAP_GLSL_UINT auCount;                                                                                         \
    FACSMAP_GLSL_UINT shapeCount;                                                                                      \
    FACSMAP_GLSL_UINT firstInstance;

// ---- player_normals.comp -------------------------------------------------------------------------------------------
#define FACSMAP_NORMALS_FRAME 0 // storage buffer: the normals are written into it
#define FACSMAP_NORMALS_STORAGE_BUFFERS 1
// Uniform texel buffers (gathers): triangles, CSR (R32_UINT) and the frame's positions (R32G32B32A32_SFLOAT).
#define FACSMAP_NORMALS_TRIANGLES 1 // R32G32B32A32_UINT: a, b, c, 0 a triangle (one fetch)
#define FACSMAP_NORMALS_VERTEX_TRIANGLE_OFFSETS 2
#define FACSMAP_NORMALS_VERTEX_TRIANGLES 3
#define FACSMAP_NORMALS_POSITIONS 4
#define FACSMAP_NORMALS_TEXEL_BUFFERS 4
#define FACSMAP_NORMALS_PUSH_MEMBERS FACSMAP_GLSL_UINT vertices;

// ---- player_map.glsl -----------------------------------------------------------------------------------------------
#define FACSMAP_MAP_OUTPUT 0 // storage buffer
#define FACSMAP_MAP_STORAGE_BUFFERS 1
#define FACSMAP_MAP_RECORDS 1       // uniform texel buffers from here on
#define FACSMAP_MAP_FRAME 2         // R32G32B32A32_SFLOAT: the template frame, (x, 0), (n, 0) a vertex
#define FACSMAP_MAP_ACTIVE_BLOCKS 3 // R32_UINT: the chunk's blocks with a moving vertex
#define FACSMAP_MAP_RESTS 4 // R32G32B32A32_SFLOAT: (c, w) of each vertex with c != 0 or w != 1, then a zero texel
// R32G32_UINT, a group of FACSMAP_REST_GROUP vertices of the chunk: (bit k set: vertex k has a rest texel, the first
// of the group's rest texels); vertex k's is first + bitCount(mask & ((1 << k) - 1)).
#define FACSMAP_MAP_REST_GROUPS 5
#define FACSMAP_MAP_TRIANGLES 6 // R32G32B32A32_UINT: a, b, c, 0 a triangle
#define FACSMAP_MAP_TEXEL_BUFFERS 6
#define FACSMAP_REST_GROUP 32
// vertices: of the chunk; listOffset: its first entry in the active-block list; blockCount: its active blocks;
// the rig's offset step (PlaybackRig::offsetScale); the position box of PositionNormalCompact (origin, and scale =
// 65535 / extent per axis; unused by the other formats).
#define FACSMAP_MAP_PUSH_MEMBERS                                                                                       \
    FACSMAP_GLSL_UINT vertices;                                                                                        \
    FACSMAP_GLSL_UINT listOffset;                                                                                      \
    FACSMAP_GLSL_UINT blockCount;                                                                                      \
    float offsetScale;                                                                                                 \
    float boxOriginX;                                                                                                  \
    float boxOriginY;                                                                                                  \
    float boxOriginZ;                                                                                                  \
    float boxScaleX;                                                                                                   \
    float boxScaleY;                                                                                                   \
    float boxScaleZ;

// ---- crowd_weights.comp: the shape weights of each instance, once (bindings 0-5 as player_blend.comp's) ----------
#define FACSMAP_CROWD_WEIGHTS_OUTPUT 6 // storage buffer: the non-zero shape weights of each instance of the group
// Words an instance: the count n, then n pairs (shape index, weight as float bits).
#define FACSMAP_CROWD_ACTIVE_WORDS(shapeCount) (1u + 2u * (shapeCount))
#define FACSMAP_CROWD_WEIGHTS_STORAGE_BUFFERS 7
#define FACSMAP_CROWD_WEIGHTS_LOCAL_SIZE 32 // one small workgroup an instance: its barriers are cheap on lavapipe
// Push: FACSMAP_BLEND_PUSH_MEMBERS (vertices unused).

// ---- crowd_blend.comp: the template blend of each instance, by the weights above (no barriers) --------------------
#define FACSMAP_CROWD_BLEND_REST 0
#define FACSMAP_CROWD_BLEND_FRAME 1
#define FACSMAP_CROWD_BLEND_STORAGE_BUFFERS 2
#define FACSMAP_CROWD_BLEND_DISPLACEMENTS 2 // uniform texel buffers from here on (R32_SFLOAT)
#define FACSMAP_CROWD_BLEND_SHAPE_WEIGHTS 3 // R32_UINT: crowd_weights.comp's output
#define FACSMAP_CROWD_BLEND_TEXEL_BUFFERS 2
// Push: FACSMAP_BLEND_PUSH_MEMBERS (auCount and firstInstance unused).

// ---- crowd_map_*.comp: player_map.glsl with FACSMAP_CROWD_MAP defined (facsmap/playback/crowd.hpp) ---------------
// As the Player's map, the three corners are gathered from the instance's template frame by the rig's triangles. The outputs of up to FACSMAP_CROWD_MAP_OUTPUTS bands of instances
// (each band's outputs fit one binding, maxStorageBufferRange) are bound at once, so one dispatch writes them all.
#define FACSMAP_CROWD_MAP_OUTPUTS 4 // storage buffers 0 .. 3
#define FACSMAP_CROWD_MAP_RECORDS 4 // uniform texel buffers from here on
#define FACSMAP_CROWD_MAP_FRAME 5   // R32G32B32A32_SFLOAT: the group's frames, instance after instance
#define FACSMAP_CROWD_MAP_ACTIVE_BLOCKS 6
#define FACSMAP_CROWD_MAP_TRIANGLES 7   // R32G32B32A32_UINT: a, b, c, 0 a triangle
#define FACSMAP_CROWD_MAP_RESTS 8       // as FACSMAP_MAP_RESTS
#define FACSMAP_CROWD_MAP_REST_GROUPS 9 // as FACSMAP_MAP_REST_GROUPS
#define FACSMAP_CROWD_MAP_TEXEL_BUFFERS 6
// The map's members, then: templateVertices (frame entries an instance), firstInstance (the group's instance of
// workgroup z = 0, whose output starts the first bound range), outputStride (vertices from one instance's output to
// the next), bandInstances (instances a bound range holds: workgroup z writes range z / bandInstances).
#define FACSMAP_CROWD_MAP_PUSH_MEMBERS                                                                                 \
    FACSMAP_MAP_PUSH_MEMBERS                                                                                           \
    FACSMAP_GLSL_UINT templateVertices;                                                                                \
    FACSMAP_GLSL_UINT firstInstance;                                                                                   \
    FACSMAP_GLSL_UINT outputStride;                                                                                    \
    FACSMAP_GLSL_UINT bandInstances;

// ---- The offscreen renderer (render_common.glsl, splat.vert) -------------------------------------------------------
#define FACSMAP_SPLAT_POINTS 0 // splat.vert's storage buffer
#define FACSMAP_RENDER_PUSH_BYTES 112
// viewProjection: world -> Vulkan clip space; eye.xyz: camera position, eye.w: splat radius in world units;
// cameraRight.xyz, cameraUp.xyz: unit camera axes.
#define FACSMAP_RENDER_PUSH_MEMBERS                                                                                    \
    FACSMAP_GLSL_MAT4 viewProjection;                                                                                  \
    FACSMAP_GLSL_VEC4 eye;                                                                                             \
    FACSMAP_GLSL_VEC4 cameraRight;                                                                                     \
    FACSMAP_GLSL_VEC4 cameraUp;

// ---- The renderer's compute rasteriser (raster_common.glsl, raster_*.comp) ----------------------------------------
// Bindings of all three pipelines (storage buffers, then the uniform block). A point cloud has no indices: its
// binding 1 is given the visibility buffer again and never read.
#define FACSMAP_RASTER_VERTICES 0          // the drawn vertex buffer as words (PlayerVertexFormat)
#define FACSMAP_RASTER_INDICES 1           // triangles: 3 uint vertex indices each
#define FACSMAP_RASTER_VISIBILITY 2        // uint64 a pixel: depth (float bits) << 32 | primitive; all ones = empty
#define FACSMAP_RASTER_IMAGE 3             // the resolved pixels, RGBA8 (sRGB) a uint, rows top-down
#define FACSMAP_RASTER_PARAMS 4            // uniform block FACSMAP_RASTER_PARAMS_MEMBERS
#define FACSMAP_RASTER_VISIBILITY_TEXELS 5 // the visibility buffer again, as an R32G32_UINT uniform texel buffer
#define FACSMAP_RASTER_EMPTY_WORD 0xFFFFFFFFu
// Per render: the renderer's push block, then primitives (points or triangles), floatNormals (1:
// PositionNormalFloat; compact vertices are a specialization constant, FACSMAP_SPEC_RASTER_COMPACT), the image size in
// pixels.
#define FACSMAP_RASTER_PUSH_MEMBERS                                                                                    \
    FACSMAP_RENDER_PUSH_MEMBERS                                                                                        \
    FACSMAP_GLSL_UINT primitives;                                                                                      \
    FACSMAP_GLSL_UINT floatNormals;                                                                                    \
    FACSMAP_GLSL_UINT width;                                                                                           \
    FACSMAP_GLSL_UINT height;
// Per renderer (std140; the vec4s first, so C++ lays them out alike): albedo.rgb in linear light; boxOrigin.xyz and
// boxStep.xyz: the position box of compact vertices (compact_vertex.hpp: p = origin + q * step); background: the
// sRGB-encoded RGBA8 of an empty pixel; cullBackfacing: 1 drops points facing away; maxRadius: the largest splat
// radius in pixels.
#define FACSMAP_RASTER_PARAMS_MEMBERS                                                                                  \
    FACSMAP_GLSL_VEC4 albedo;                                                                                          \
    FACSMAP_GLSL_VEC4 boxOrigin;                                                                                       \
    FACSMAP_GLSL_VEC4 boxStep;                                                                                         \
    FACSMAP_GLSL_UINT background;                                                                                      \
    FACSMAP_GLSL_UINT cullBackfacing;                                                                                  \
    float maxRadius;

#endif // FACSMAP_RIG_GPU_INTERFACE_H
