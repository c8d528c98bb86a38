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

#include "modern_common.glsl"
#include "modern_segment.glsl"

// The cell, where the fragment stage reads it (NEEDS_TET_ID: modern_common.glsl).
#if NEEDS_TET_ID
layout(location = 0) flat out uint tet_id;
#endif
#if SEGMENT_INTERPOLATED
layout(location = 5) flat out uint plane_elsewhere;  // bit i: face i leaves a ray in its plane to the neighbour
layout(location = 1) noperspective out vec4 plane_num;
layout(location = 2) noperspective out vec4 plane_den;
layout(location = 3) flat out vec2 ray_frame;  // x: s0 with t = (s + s0)·|D| (the ray origin at s = −s0); y: the in-plane tolerance on num
#if !MODEL_THICKNESS
layout(location = 4) noperspective out vec2 ray_scalar;  // s(v0 + r), g·D
#endif
#endif

// Screen-space dilation of each tet's footprint, in pixels. The segment is
// computed exactly per pixel, so covering a pixel too many is harmless (its
// exact interval is empty and the fragment is discarded), while a pixel lost to
// the rasterizer's vertex snapping (1/256 px) would lose a piece of a ray.
const float DILATE_PX = 1.0 / 16.0;

float cross2(vec2 a, vec2 b) { return a.x * b.y - a.y * b.x; }

vec4 project(vec3 world) {
    vec3 p = world - pc.eye_near.xyz;
    // The camera of GUIDE.md §3: view coordinates, then Vulkan clip space
    // (y down, depth 0..1 from the near to the far plane).
    float x = dot(p, pc.u_sx.xyz) * pc.u_sx.w;
    float y = -dot(p, pc.v_sy.xyz) * pc.v_sy.w;
    float dist = -dot(p, pc.w_far.xyz);
    float near = pc.eye_near.w;
    float far = pc.w_far.w;
#if PERSPECTIVE
    return vec4(x, y, (dist - near) * far / (far - near), dist);
#else
    return vec4(x, y, (dist - near) / (far - near), 1.0);
#endif
}

void main() {
    const int strip[8] = int[8](0, 0, 1, 2, 3, 0, 1, 1);
    // The strip's slot in the draw; sorted volume reads the cell through the
    // frame's visibility order.
#if STRIP_INDEXED
    // Drawn through the index pattern: vertex id 4·slot + corner.
    uint slot = uint(gl_VertexIndex) >> 2;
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
    uint tet = order[slot];
#else
    uint tet = slot;
#endif
    // The cell's planes (vertex 0 in the w of planes 1–3) in its chunk's binding.
    uint base = (tet - floatBitsToUint(pc.cue.y)) * PLANE_STRIDE;
#if CELL_RECORD || SEGMENT_INTERPOLATED
    vec4 P[4] = vec4[4](planes[base], planes[base + 1u], planes[base + 2u], planes[base + 3u]);
#endif
#if CELL_RECORD
    // The cell's record: then vertices 1–3 and its field — one place to read
    // in a depth order.
    vec3 X[4] = vec3[4](vec3(P[1].w, P[2].w, P[3].w), planes[base + 4u].xyz, planes[base + 5u].xyz, planes[base + 6u].xyz);
#else
    uvec4 idx = tets[tet];
    vec3 X[4] = vec3[4](points[idx.x].xyz, points[idx.y].xyz, points[idx.z].xyz, points[idx.w].xyz);
#endif
#if HULL
    // The footprint as the convex hull of the four projected vertices, two
    // triangles (corners 0 1 2, 2 1 3), instead of the two or three front
    // faces: each pixel of the hull is still covered once, by fewer and larger
    // triangles. The faces opposite each vertex, consistently oriented, have
    // projected areas a_i summing to zero; two positive (a quad: the positive
    // pair's opposite vertices j, k are its far corners, the other two its
    // diagonal) or one of a sign against three (a triangle: the odd face is the
    // silhouette, its opposite vertex projects inside and is left out).
    vec4 Q[4] = vec4[4](project(X[0]), project(X[1]), project(X[2]), project(X[3]));
    vec2 p0 = Q[0].xy / Q[0].w, p1 = Q[1].xy / Q[1].w, p2 = Q[2].xy / Q[2].w, p3 = Q[3].xy / Q[3].w;
    vec4 area = vec4(cross2(p2 - p1, p3 - p1), cross2(p3 - p0, p2 - p0), cross2(p1 - p0, p3 - p0), cross2(p2 - p0, p1 - p0));
    bvec4 pos = greaterThan(area, vec4(0.0));
    int n_pos = int(pos.x) + int(pos.y) + int(pos.z) + int(pos.w);
    int v;
    if (n_pos == 2) {
        // Far corners j < k (positive), diagonal l < m: corners j l m k.
        int j = pos.x ? 0 : pos.y ? 1 : 2;
        int k = pos.w ? 3 : pos.z ? 2 : 1;
        int l = !pos.x ? 0 : !pos.y ? 1 : 2;
        int m = !pos.w ? 3 : !pos.z ? 2 : 1;
        v = corner == 0 ? j : corner == 1 ? l : corner == 2 ? m : k;
    } else {
        // The vertex inside: the one whose face's sign is the minority (with
        // no positive face, a degenerate footprint, any).
        bvec4 odd = n_pos == 1 ? pos : not(pos);
        int o = odd.x ? 0 : odd.y ? 1 : odd.z ? 2 : 3;
        int c3 = min(corner, 2);
        v = c3 < o ? c3 : c3 + 1;
    }
    vec2 c_ndc = 0.25 * (p0 + p1 + p2 + p3);
    vec3 x = X[v];
    vec4 q = Q[v];
    vec4 c = vec4(c_ndc, 0.0, 1.0);
#else
    vec4 c = project(0.25 * (X[0] + X[1] + X[2] + X[3]));
    vec3 x = X[corner];
    vec4 q = project(x);
#endif
    // Move the vertex away from the projected centroid by DILATE_PX pixels
    // (in clip space: scaled by w, for perspective).
    vec2 ndc = q.xy / q.w;
    vec2 away = ndc - c.xy / c.w;
    float len = length(away * pc.misc.zw);
    vec2 shift = len > 0.0 && c.w > 0.0 && q.w > 0.0 ? away * (DILATE_PX / len) : vec2(0.0);
    ndc += shift;
    gl_Position = vec4(ndc * q.w, q.zw);

#if NEEDS_TET_ID
    tet_id = tet;
#endif
#if SEGMENT_INTERPOLATED
    plane_elsewhere = elsewhere_mask(P[0], P[1], P[2], P[3]);
    vec3 v0 = vec3(P[1].w, P[2].w, P[3].w);
    // The ray through the shifted vertex, from r, a point on it near v0 (so
    // that nothing large cancels), with parameter t_at_r there. (Clip space
    // has y down, the image-plane offsets of pixel_ray y up.)
    vec3 xv = x - v0;
    vec3 across_shift = across_of(shift * vec2(1.0, -1.0));
#if PERSPECTIVE
    // D has unit view depth, so s is the view depth; r is the ray's point at
    // v0's depth, reached from x along the ray through x (depth q.w), then
    // moved across by the shift.
    vec3 D = across_of(ndc * vec2(1.0, -1.0)) - pc.w_far.xyz;
    float t_at_r = q.w + dot(xv, pc.w_far.xyz);
    vec3 r = xv + (dot(xv, pc.w_far.xyz) / q.w) * (x - pc.eye_near.xyz) + t_at_r * across_shift;
#else
    // x moved across the image by the shift, then along the view to the
    // point nearest v0.
    vec3 D = -pc.w_far.xyz;
    vec3 r = xv - dot(xv, D) * D + across_shift;
    float t_at_r = dot(v0 - pc.eye_near.xyz, D);
#endif
    face_terms(P[0], P[1], P[2], P[3], r, D, plane_num, plane_den);
    // The in-plane tolerance on num (image_extent: the same on every path).
    ray_frame = vec2(t_at_r, 2.0e-6 * (abs(P[0].w) + length(r)) + 1.0e-6 * image_extent(t_at_r));
#if !MODEL_THICKNESS
#if CELL_RECORD
    vec4 lin = planes[base + 7u];
#else
    vec4 lin = linear[tet];
#endif
    ray_scalar = vec2(dot(lin.xyz, v0 + r) + lin.w, dot(lin.xyz, D));
#endif
#endif
}
