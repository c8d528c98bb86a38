// Shared by modern.vert and modern.frag: push constants (the camera frame of
// GUIDE.md §3, relative to the layout origin; mirrored by `Push` in
// src/render/modern.rs), the per-scene constants (`Constants` there) and the
// mesh arrays, all ranges of the one device-local buffer.
#if CELLS_BY_ADDRESS
#extension GL_EXT_buffer_reference : require
#extension GL_EXT_buffer_reference_uvec2 : require
#endif
layout(push_constant) uniform Push {
    vec4 eye_near;  // xyz: eye E; w: near-plane depth
    vec4 u_sx;      // xyz: u; w: x scale (orthographic 2/(h·W/H), perspective 1/(tan(φ/2)·W/H))
    vec4 v_sy;      // xyz: v; w: y scale (orthographic 2/h, perspective 1/tan(φ/2))
    vec4 w_far;     // xyz: w (the camera looks along -w); w: far-plane depth
    vec4 coords;    // scalar -> table coordinate (a, b); length -> table coordinate (a, b)
    vec4 misc;      // x: output scale; y: density k; z, w: image width, height
    vec4 cue;       // x: depth cue C (contributions weighted by exp(-C z)); y: the first cell of the planes binding (uint bits); z: the image's width plus height (world units; per unit of view depth for perspective)
#if COMPUTE
    vec4 compute;   // x: cells (uint bits); y: the largest footprint drawn in compute (uint bits); z: fixed-point scale
#endif
} pc;

// A cell's index in its chunk: a chunk's bindings (its cells' indices, planes,
// linear fields and hull corners) hold the cells from the first one named in
// pc.cue.y (0 where one binding holds every cell).
uint in_chunk(uint tet) { return tet - floatBitsToUint(pc.cue.y); }

#include "lighting.glsl"
const int MAX_CLIP_PLANES = 16;
const int MAX_TF_POINTS = 256;
const int MAX_ISOVALUES = 64;
const int MAX_ADDRESSED_CHUNKS = 256;

// PLANE_STRIDE vec4s per tet: its 4 planes (n, a); in cell records (CELL_RECORD,
// sorted scenes: layout/modern.rs) then vertices 1–3 and the linear field.
#ifndef PLANE_STRIDE
#define PLANE_STRIDE 4u
#endif
// The points (xyz, scalar), the cells' vertex indices and planes, and below the
// linear fields (cell records sorted on the CPU bind 16 unread bytes for the
// points and the indices: layout/modern.rs): storage buffers, or the same ranges as uniform texel buffers
// (CELL_TEXELS, render/cell_texels.rs), read through point_at, indices_at,
// plane_at and linear_at either way.
#if CELL_TEXELS
layout(set = 0, binding = 0) uniform samplerBuffer points_t;
layout(set = 0, binding = 1) uniform usamplerBuffer tets_t;
layout(set = 0, binding = 2) uniform samplerBuffer planes_t;
#else
layout(std430, set = 0, binding = 0) readonly buffer Points { vec4 points[]; };
layout(std430, set = 0, binding = 1) readonly buffer Tets { uvec4 tets[]; };
layout(std430, set = 0, binding = 2) readonly buffer Planes { vec4 planes[]; };
#endif
layout(std140, set = 0, binding = 3) uniform Constants {
    vec4 tie_break;                  // xyz: the reference's perturbation direction (src/reference/mod.rs)
    uvec4 counts;                    // x: clip planes; z: isovalues (the TF's point count is the variant's TF_POINTS)
    vec4 clip_planes[MAX_CLIP_PLANES];  // relative to the origin, unit normals: keep A·x + D >= 0
    vec4 tf_s4[MAX_TF_POINTS / 4];   // TF positions, four to a vec4
    vec4 tf_c[MAX_TF_POINTS];        // TF colours
    vec4 iso[MAX_ISOVALUES];         // isovalue, material colour
    Lighting lighting;               // flat isosurface shading
    uvec4 chunk_addr[2 * MAX_ADDRESSED_CHUNKS];  // CELLS_BY_ADDRESS, per chunk: (planes, linear), (indices, unused) device addresses
    uvec4 order_addr;                // CELLS_BY_ADDRESS: xy the order's device address
} consts;
// The linear fields' array: not built for thickness, nor with cell records,
// whose last vec4 is the field (linear_at reads it there).
#define LINEAR_ARRAY (!MODEL_THICKNESS && !CELL_RECORD)
#if LINEAR_ARRAY && CELL_TEXELS
layout(set = 0, binding = 4) uniform samplerBuffer linear_t;   // g, c: s = g.x + c
#elif LINEAR_ARRAY
layout(std430, set = 0, binding = 4) readonly buffer Linear { vec4 linear[]; };   // g, c: s = g.x + c
#endif
// Whether modern.vert passes the cell's id to modern.frag: the gathered
// variant reads the cell's planes through it, isosurfaces its gradient.
#define NEEDS_TET_ID (!SEGMENT_INTERPOLATED || MODEL_ISO)
#if ORDERED && !CELLS_BY_ADDRESS
layout(std430, set = 0, binding = ORDER_BINDING) readonly buffer Order { uint order[]; };  // the frame's cells, back to front
#endif

// A cell's arrays. A pass reads its chunk's bindings (in_chunk); past one
// binding, a pass that reads any cell (a sorted draw's visibility order, the
// compute path's isosurface resolve) reads every chunk of CHUNK_CELLS cells
// through its device addresses instead (CELLS_BY_ADDRESS), and the order too.
#if CELLS_BY_ADDRESS
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer Vec4s { vec4 v[]; };
layout(buffer_reference, std430, buffer_reference_align = 16) readonly buffer UVec4s { uvec4 v[]; };
layout(buffer_reference, std430, buffer_reference_align = 4) readonly buffer Uints { uint v[]; };
vec4 plane_at(uint tet, uint k) {
    return Vec4s(consts.chunk_addr[2u * (tet / CHUNK_CELLS)].xy).v[(tet % CHUNK_CELLS) * PLANE_STRIDE + k];
}
uvec4 indices_at(uint tet) {
    return UVec4s(consts.chunk_addr[2u * (tet / CHUNK_CELLS) + 1u].xy).v[tet % CHUNK_CELLS];
}
#if LINEAR_ARRAY
vec4 linear_at(uint tet) {
    return Vec4s(consts.chunk_addr[2u * (tet / CHUNK_CELLS)].zw).v[tet % CHUNK_CELLS];
}
#endif
#if ORDERED
uint order_at(uint slot) { return Uints(consts.order_addr.xy).v[slot]; }
#endif
#elif CELL_TEXELS
vec4 plane_at(uint tet, uint k) { return texelFetch(planes_t, int(in_chunk(tet) * PLANE_STRIDE + k)); }
uvec4 indices_at(uint tet) { return texelFetch(tets_t, int(in_chunk(tet))); }
#if LINEAR_ARRAY
vec4 linear_at(uint tet) { return texelFetch(linear_t, int(in_chunk(tet))); }
#endif
#if ORDERED
uint order_at(uint slot) { return order[slot]; }
#endif
#else
vec4 plane_at(uint tet, uint k) { return planes[in_chunk(tet) * PLANE_STRIDE + k]; }
uvec4 indices_at(uint tet) { return tets[in_chunk(tet)]; }
#if LINEAR_ARRAY
vec4 linear_at(uint tet) { return linear[in_chunk(tet)]; }
#endif
#if ORDERED
uint order_at(uint slot) { return order[slot]; }
#endif
#endif
#if !MODEL_THICKNESS && CELL_RECORD
vec4 linear_at(uint tet) { return plane_at(tet, 7u); }
#endif

// Point i (xyz, scalar), and the cells of the bound planes chunk.
#if CELL_TEXELS
vec4 point_at(uint i) { return texelFetch(points_t, int(i)); }
uint cells_bound() { return uint(textureSize(planes_t)) / PLANE_STRIDE; }
#else
vec4 point_at(uint i) { return points[i]; }
uint cells_bound() { return uint(planes.length()) / PLANE_STRIDE; }
#endif
