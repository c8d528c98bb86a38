#version 450
// Paper stage: §8 future work — vertex pulling. Each tet is a triangle strip of
// its four faces (8 vertices with the stitching repeats [a a b c d a b b]); the
// vertex positions come from the shared mesh points, nothing per vertex is
// stored. STRIP_INDEXED: drawn through the fixed index pattern, vertex id
// 4·slot + corner (src/layout/modern.rs), so each corner is shaded once. The
// rasterizer only decides which tet may cover a pixel; the fragment stage
// computes the pixel's ray segment exactly. HULL (the orthographic main pass):
// instead of the faces, the footprint's convex hull as two triangles through
// the hull pattern (corners 0 1 2, 2 1 3), the vertex stage choosing which
// vertex each corner is.
//
// SEGMENT_INTERPOLATED (the main pass by default): the vertex stage also writes
// Eq. 3's terms for the ray through the vertex, which the rasterizer
// interpolates, so the fragment stage reads nothing from memory. Along a ray
// x = v0 + r + s·D, face i (inside: n_i·(x − v0) <= a_i) is crossed at
// s_i = num_i / den_i, num_i = a_i − n_i·r, den_i = n_i·D (face_terms).
// Orthographic: D = −w and r the ray's point nearest v0, which moves affinely
// across the image, den constant; perspective: D the direction through the
// pixel at unit view depth and r the ray's point at v0's view depth, both
// affine. So noperspective interpolation reproduces the terms at each pixel
// centre up to f32 rounding — the same exact segment, without the fragment
// stage's four gathers; the scalar's s(v0 + r) and g·D likewise. The near pass
// keeps the gathers: its cells are cut by the near plane (clipped triangles
// with vertices behind the eye, where screen space is not affine) or reach
// outside the image (clipped, or extrapolated over huge footprints).
//
// HULL_PREPASS (the orthographic hull pass, by default): a compute pre-pass
// (modern_hull.comp) has computed each cell's four corners once, on every
// thread, in draw order (a sorted draw's in its visibility order); this stage
// only streams them, as vertex attributes (modern_corner.glsl holds the
// arithmetic both run).

#include "modern_common.glsl"
#include "modern_segment.glsl"
#include "modern_corner.glsl"

// The cell, where the fragment stage reads it (NEEDS_TET_ID: modern_common.glsl).
#if NEEDS_TET_ID
layout(location = 0) flat out uint tet_id;
#endif
#if SEGMENT_INTERPOLATED
layout(location = 5) flat out uint plane_elsewhere;  // bit i: face i leaves a ray in its plane to the neighbour
layout(location = 1) noperspective out vec4 plane_num;
#if HULL
layout(location = 2) flat out vec4 plane_den;  // orthographic: the same at every corner
#else
layout(location = 2) noperspective out vec4 plane_den;
#endif
layout(location = 3) flat out vec2 ray_frame;  // x: s0 with t = (s + s0)·|D| (the ray origin at s = −s0); y: the in-plane tolerance on num
#if !MODEL_THICKNESS
layout(location = 4) noperspective out vec2 ray_scalar;  // s(v0 + r), g·D
#endif
#endif

#if HULL_PREPASS
// The pre-pass's corners (CORNER_VEC4S vec4s a corner), the draw's vertex buffer.
layout(location = 0) in vec4 corner_in[CORNER_VEC4S];
#endif

void main() {
    const int strip[8] = int[8](0, 0, 1, 2, 3, 0, 1, 1);
    // The strip's slot in the draw; sorted volume reads the cell through the
    // frame's visibility order.
#if STRIP_INDEXED
    // Drawn through the index pattern: vertex id 4·slot + corner.
    uint slot = uint(gl_VertexIndex) >> 2;
#if HULL_PREPASS
    // The draw's vertices count from its chunk's first cell.
    slot += floatBitsToUint(pc.cue.y);
#endif
    int corner = gl_VertexIndex & 3;
#elif HULL
    // Listed cells (the compute path's large ones): the hull's 6 vertices a slot.
    const int hull[6] = int[6](0, 1, 2, 2, 1, 3);
    uint slot = uint(gl_VertexIndex) / 6u;
    int corner = hull[gl_VertexIndex % 6];
#else
    uint slot = uint(gl_VertexIndex) / 8u;
    int corner = strip[gl_VertexIndex % 8];
#endif
#if ORDERED
    uint tet = order_at(slot);
#else
    uint tet = slot;
#endif
#if HULL_PREPASS
    // The corner as the pre-pass computed it (modern_hull.comp), in draw order:
    // streamed as vertex attributes.
    vec4 head = corner_in[0];
    Corner k;
    k.position = vec4(head.xyz, 1.0);
#if SEGMENT_INTERPOLATED
    k.elsewhere = uint(head.w);
    k.num = corner_in[1];
    k.den = corner_in[2];
    vec4 fs = corner_in[3];
    k.frame = fs.xy;
    k.scalar = fs.zw;
#endif
#else
    // The cell's planes and vertices, in its chunk's binding.
    vec4 P[4];
    vec3 X[4];
    cell_of(tet, P, X);
#if HULL
    vec4 Q[4] = vec4[4](project(X[0]), project(X[1]), project(X[2]), project(X[3]));
    vec3 x;
    vec4 q;
    vertex_of(X, Q, hull_vertices(Q)[corner], x, q);
    Corner k = corner_at(tet, P, x, q, hull_centre(Q));
#else
    vec3 x = X[corner];
    Corner k = corner_at(tet, P, x, project(x), project(0.25 * (X[0] + X[1] + X[2] + X[3])));
#endif
#endif
    gl_Position = k.position;
#if NEEDS_TET_ID
    tet_id = tet;
#endif
#if SEGMENT_INTERPOLATED
    plane_elsewhere = k.elsewhere;
    plane_num = k.num;
    plane_den = k.den;
    ray_frame = k.frame;
#if !MODEL_THICKNESS
    ray_scalar = k.scalar;
#endif
#endif
}
