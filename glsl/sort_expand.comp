#version 450
// The sorted pairs to the frame's order: the modern path's cell ids, or
// (LEGACY_INDICES) the legacy path's index buffer, the tet's 12 vertex
// instances per cell.

layout(local_size_x = 256) in;

layout(push_constant) uniform Push {
    uint count;  // cells
} pc;

layout(std430, set = 0, binding = 0) readonly buffer Pairs { uvec2 pairs[]; };
layout(std430, set = 0, binding = 1) writeonly buffer Order { uint order[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) return;
    uint cell = pairs[i].y;
#if LEGACY_INDICES
    for (uint k = 0u; k < 12u; k++) order[12u * i + k] = 12u * cell + k;
#else
    order[i] = cell;
#endif
}
