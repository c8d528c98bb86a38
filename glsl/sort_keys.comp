#version 450
// The centroid sort on the device (§5, any cell-sorting algorithm fits): one
// invocation per cell computes its centroid's depth and writes (key, cell) with
// ascending keys = far to near; slots past the cell count get the largest key.
//
// Variants (#define): LEGACY_POSITIONS (the centroid is the mean of the tet's
// 12 vertex instances, each of its 4 points appearing 3 times) or the modern
// path's shared points and tets.

layout(local_size_x = 256) in;

layout(push_constant) uniform Push {
    vec4 eye_ortho;  // xyz: eye relative to the layout origin; w: 1 orthographic, 0 perspective
    vec4 w_count;    // xyz: w (the camera looks along -w); w: the cell count (as a float's bits)
} pc;

#if LEGACY_POSITIONS
layout(std430, set = 0, binding = 0) readonly buffer Positions { vec4 positions[]; };  // xyz, h
#else
layout(std430, set = 0, binding = 0) readonly buffer Points { vec4 points[]; };        // xyz, scalar
layout(std430, set = 0, binding = 1) readonly buffer Tets { uvec4 tets[]; };
#endif
layout(std430, set = 0, binding = PAIRS_BINDING) writeonly buffer Pairs { uvec2 pairs[]; };

// An f32's bits as a uint whose unsigned order is the float's order.
uint sortable(float f) {
    uint b = floatBitsToUint(f);
    return (b & 0x80000000u) != 0u ? ~b : (b | 0x80000000u);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint n = floatBitsToUint(pc.w_count.w);
    if (i >= uint(pairs.length())) return;
    if (i >= n) {
        pairs[i] = uvec2(0xFFFFFFFFu);
        return;
    }
#if LEGACY_POSITIONS
    vec3 c = vec3(0.0);
    for (uint k = 0u; k < 12u; k++) c += positions[12u * i + k].xyz;
    c *= 1.0 / 12.0;
#else
    uvec4 t = tets[i];
    vec3 c = 0.25 * (points[t.x].xyz + points[t.y].xyz + points[t.z].xyz + points[t.w].xyz);
#endif
    float depth = pc.eye_ortho.w > 0.5 ? dot(pc.eye_ortho.xyz - c, pc.w_count.xyz)
                                       : length(c - pc.eye_ortho.xyz);
    // Far first: the complement of the depth's order; never the padding's key.
    pairs[i] = uvec2(min(~sortable(depth), 0xFFFFFFFEu), i);
}
