#version 450
// Paper stage: §8 future work — vertex pulling. Each tet is a triangle strip of
// its four faces (8 vertices with the stitching repeats [a a b c d a b b]); the
// vertex positions come from the shared mesh points, nothing per vertex is
// stored. The rasterizer only decides which tet may cover a pixel; the fragment
// stage computes the pixel's ray segment exactly.

#include "modern_common.glsl"

layout(location = 0) flat out uint tet_id;

// Screen-space dilation of each tet's footprint, in pixels. The segment is
// computed exactly per pixel, so covering a pixel too many is harmless (its
// exact interval is empty and the fragment is discarded), while a pixel lost to
// the rasterizer's vertex snapping (1/256 px) would lose a piece of a ray.
const float DILATE_PX = 1.0 / 16.0;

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
    uint slot = uint(gl_VertexIndex) / 8u;
#if ORDERED
    uint tet = order[slot];
#else
    uint tet = slot;
#endif
    uvec4 idx = tets[tet];
    vec4 c = project(0.25 * (points[idx.x].xyz + points[idx.y].xyz + points[idx.z].xyz + points[idx.w].xyz));
    vec4 q = project(points[idx[strip[gl_VertexIndex % 8]]].xyz);
    // Move the vertex away from the projected centroid by DILATE_PX pixels
    // (in clip space: scaled by w, for perspective).
    vec2 ndc = q.xy / q.w;
    vec2 away = ndc - c.xy / c.w;
    float len = length(away * pc.misc.zw);
    if (len > 0.0 && c.w > 0.0 && q.w > 0.0) ndc += away * (DILATE_PX / len);
    gl_Position = vec4(ndc * q.w, q.zw);
    tet_id = tet;
}
