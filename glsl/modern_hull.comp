#version 450
// The hull pre-pass of the modern path (HULL_PREPASS): each cell's footprint
// corners computed once per cell — its planes and vertices loaded, its four
// vertices projected, the hull chosen, each corner moved and its Eq. 3 terms
// evaluated — and written for a vertex stage that only streams them
// (modern.vert). On a device that shades vertices on one thread (lavapipe) this
// work leaves it for a compute dispatch on every thread; a vertex stage that
// did it loaded and projected every cell once for each of its four corners.
// One invocation per slot of the dispatch's planes chunk (the push constants'
// first cell, as the draw's).
layout(local_size_x = 64) in;

#include "modern_common.glsl"
#include "modern_segment.glsl"
#include "modern_corner.glsl"

void main() {
    uint local = gl_GlobalInvocationID.x;
    if (local >= cells_bound()) {
        return;
    }
    // Written in draw order: a sorted draw's slot holds the cell its order
    // names (one chunk), an unsorted one's its chunk's cell.
#if ORDERED
    uint tet = order_at(local);
#else
    uint tet = floatBitsToUint(pc.cue.y) + local;
#endif
    vec4 P[4];
    vec3 X[4];
    cell_of(tet, P, X);
    vec4 Q[4] = vec4[4](project(X[0]), project(X[1]), project(X[2]), project(X[3]));
    ivec4 v = hull_vertices(Q);
    vec4 c = hull_centre(Q);
    for (int corner = 0; corner < 4; corner++) {
        vec3 x;
        vec4 q;
        vertex_of(X, Q, v[corner], x, q);
        Corner k = corner_at(tet, P, x, q, c);
        uint at = (4u * local + uint(corner)) * CORNER_VEC4S;
#if SEGMENT_INTERPOLATED
        corners[at] = vec4(k.position.xyz, float(k.elsewhere));
        corners[at + 1u] = k.num;
        corners[at + 2u] = k.den;
        corners[at + 3u] = vec4(k.frame, k.scalar);
#else
        corners[at] = vec4(k.position.xyz, 0.0);
#endif
    }
}
