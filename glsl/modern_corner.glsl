// A footprint corner of a tet, shared by modern.vert and the hull pre-pass
// (modern_hull.comp): the projection, the footprint's convex hull, and each
// corner's position and Eq. 3's terms for the ray through it — the same
// arithmetic wherever it runs, so a corner computed ahead by the pre-pass is the
// corner the vertex stage would compute. Needs modern_common.glsl and
// modern_segment.glsl.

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

// The footprint as the convex hull of the four projected vertices Q, two
// triangles (corners 0 1 2, 2 1 3), instead of the two or three front faces:
// each pixel of the hull is still covered once, by fewer and larger triangles.
// The faces opposite each vertex, consistently oriented, have projected areas
// a_i summing to zero; two positive (a quad: the positive pair's opposite
// vertices j, k are its far corners, the other two its diagonal) or one of a
// sign against three (a triangle: the odd face is the silhouette, its opposite
// vertex projects inside and is left out). Returns the vertex of each corner.
ivec4 hull_vertices(vec4 Q[4]) {
    vec2 p0 = Q[0].xy / Q[0].w, p1 = Q[1].xy / Q[1].w, p2 = Q[2].xy / Q[2].w, p3 = Q[3].xy / Q[3].w;
    vec4 area = vec4(cross2(p2 - p1, p3 - p1), cross2(p3 - p0, p2 - p0), cross2(p1 - p0, p3 - p0), cross2(p2 - p0, p1 - p0));
    bvec4 pos = greaterThan(area, vec4(0.0));
    int n_pos = int(pos.x) + int(pos.y) + int(pos.z) + int(pos.w);
    ivec4 v;
    if (n_pos == 2) {
        // Far corners j < k (positive), diagonal l < m: corners j l m k.
        int j = pos.x ? 0 : pos.y ? 1 : 2;
        int k = pos.w ? 3 : pos.z ? 2 : 1;
        int l = !pos.x ? 0 : !pos.y ? 1 : 2;
        int m = !pos.w ? 3 : !pos.z ? 2 : 1;
        v = ivec4(j, l, m, k);
    } else {
        // The vertex inside: the one whose face's sign is the minority (with
        // no positive face, a degenerate footprint, any); corner 3 repeats 2.
        bvec4 odd = n_pos == 1 ? pos : not(pos);
        int o = odd.x ? 0 : odd.y ? 1 : odd.z ? 2 : 3;
        v = ivec4(0 < o ? 0 : 1, 1 < o ? 1 : 2, 2 < o ? 2 : 3, 2 < o ? 2 : 3);
    }
    return v;
}

// Vertex `i` of X and its projection of Q, selected rather than indexed: no
// dynamic index into a local array, which SIMD compilers (lavapipe's) may turn
// into memory traffic per lane.
void vertex_of(vec3 X[4], vec4 Q[4], int i, out vec3 x, out vec4 q) {
    x = i == 0 ? X[0] : i == 1 ? X[1] : i == 2 ? X[2] : X[3];
    q = i == 0 ? Q[0] : i == 1 ? Q[1] : i == 2 ? Q[2] : Q[3];
}

// The footprint's centre, clip coordinates: the mean of the projected vertices.
vec4 hull_centre(vec4 Q[4]) {
    vec2 p0 = Q[0].xy / Q[0].w, p1 = Q[1].xy / Q[1].w, p2 = Q[2].xy / Q[2].w, p3 = Q[3].xy / Q[3].w;
    return vec4(0.25 * (p0 + p1 + p2 + p3), 0.0, 1.0);
}

// What a corner gives the rasterizer: its clip position, and where the terms are
// interpolated (SEGMENT_INTERPOLATED) the faces' numerators and denominators,
// the ray frame, the scalar along the ray and the in-plane mask.
struct Corner {
    vec4 position;
    uint elsewhere;
    vec4 num;
    vec4 den;
    vec2 frame;
    vec2 scalar;
};

// Corner at vertex `x` of cell `tet` (planes P), projected to `q`, with the footprint's centre at clip `c`:
// moved away from the centre by DILATE_PX pixels, and the terms of the ray
// through the moved vertex.
Corner corner_at(uint tet, vec4 P[4], vec3 x, vec4 q, vec4 c) {
    Corner k;
    // Move the vertex away from the projected centroid by DILATE_PX pixels
    // (in clip space: scaled by w, for perspective).
    vec2 ndc = q.xy / q.w;
    vec2 away = ndc - c.xy / c.w;
    float len = length(away * pc.misc.zw);
    vec2 shift = len > 0.0 && c.w > 0.0 && q.w > 0.0 ? away * (DILATE_PX / len) : vec2(0.0);
    ndc += shift;
    k.position = vec4(ndc * q.w, q.zw);
#if SEGMENT_INTERPOLATED
    k.elsewhere = elsewhere_mask(P[0], P[1], P[2], P[3]);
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
    face_terms(P[0], P[1], P[2], P[3], r, D, k.num, k.den);
    // The in-plane tolerance on num (image_extent: the same on every path).
    k.frame = vec2(t_at_r, 2.0e-6 * (abs(P[0].w) + length(r)) + 1.0e-6 * image_extent(t_at_r));
#if !MODEL_THICKNESS
    vec4 lin = linear_at(tet);  // in a cell record, its last vec4
    k.scalar = vec2(dot(lin.xyz, v0 + r) + lin.w, dot(lin.xyz, D));
#endif
#endif
    return k;
}

// A cell's planes (vertex 0 in the w of planes 1–3) from its chunk's binding,
// and its vertices: from its record (CELL_RECORD: one place to read in a depth
// order) or through its vertex indices.
void cell_of(uint tet, out vec4 P[4], out vec3 X[4]) {
    P = vec4[4](plane_at(tet, 0u), plane_at(tet, 1u), plane_at(tet, 2u), plane_at(tet, 3u));
#if CELL_RECORD
    X = vec3[4](vec3(P[1].w, P[2].w, P[3].w), plane_at(tet, 4u).xyz, plane_at(tet, 5u).xyz, plane_at(tet, 6u).xyz);
#else
    uvec4 idx = indices_at(tet);
    X = vec3[4](point_at(idx.x).xyz, point_at(idx.y).xyz, point_at(idx.z).xyz, point_at(idx.w).xyz);
#endif
}

#ifdef CORNER_BINDING
// The pre-pass's corners, CORNER_VEC4S a corner, 4 corners a slot of the draw:
// the clip position (its w, 1 in the orthographic hull pass, holding the
// in-plane mask's bits), then with interpolated terms num, den and (frame,
// scalar). Written by the pre-pass; the draw reads them as vertex attributes.
layout(std430, set = 0, binding = CORNER_BINDING) writeonly buffer Corners { vec4 corners[]; };
#endif
