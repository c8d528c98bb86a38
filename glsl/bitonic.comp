#version 450
// One step (k, j) of a bitonic sorting network over (key, cell) pairs, a power
// of two of them: each invocation compares and orders one pair of slots. Keys
// tie-break on the cell, so the order is total and the same every run.

layout(local_size_x = 256) in;

layout(push_constant) uniform Push {
    uint k;  // the size of the bitonic sequences being merged
    uint j;  // the distance of the compared slots
} pc;

layout(std430, set = 0, binding = 0) buffer Pairs { uvec2 pairs[]; };

bool greater(uvec2 a, uvec2 b) {
    return a.x > b.x || (a.x == b.x && a.y > b.y);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (2u * i >= uint(pairs.length())) return;
    uint lo = ((i & ~(pc.j - 1u)) << 1u) | (i & (pc.j - 1u));
    uint hi = lo | pc.j;
    bool ascending = (lo & pc.k) == 0u;
    uvec2 a = pairs[lo];
    uvec2 b = pairs[hi];
    if (greater(a, b) == ascending) {
        pairs[lo] = b;
        pairs[hi] = a;
    }
}
