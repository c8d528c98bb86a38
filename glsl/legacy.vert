#version 450
// Paper stage: the vertex program (§4.2; ALGORITHM.md §3.1). Computes, per vertex
// instance, its own ray parameter t (Eq. 3) towards the face opposite itself,
// rebuilds the plane normal's third component (Eq. 4), puts t into the r/s/t
// component chosen by its index (SLT mask or ARL indexed constant), replaces
// entering faces by the large value, applies the edge fix (§4.3), and prepares
// the texture coordinates of the dependent-lookup chain (§5, Fig. 8).
//
// Variants (#define): VERTEX_I16, EDGE_FIX_ON, EDGE_FIX_FULL,
// COMPONENT_SELECT_SLT (else ARL), DEPTH_CUE (the fog coordinate: the vertex's
// depth), and the model: MODEL_THICKNESS, MODEL_EMISSION, MODEL_ABSORPTION and
// MODEL_VOLUME (3D table coordinate in tc3), MODEL_MIP, MODEL_ISO (flat
// lighting from the tet's gradient, as a GeForce3 vertex program could).

#include "legacy_push.glsl"
#if MODEL_ISO
#include "lighting.glsl"
layout(std140, set = 0, binding = 2) uniform Lights { Lighting lighting; };
layout(location = 4) flat out vec3 light;  // the tet's flat lighting, multiplied in the final combiner
#endif

layout(location = 0) in vec4 in_pos_h;   // position, h = distance to the opposite plane
layout(location = 1) in vec4 in_plane;   // n_0, n_1, component index, q (max edge)
#if !MODEL_THICKNESS
layout(location = 2) in vec4 in_grad_s;  // gradient, scalar
#endif
#if EDGE_FIX_ON || EDGE_FIX_FULL
layout(location = 3) in vec3 in_adj1;    // normal of the face across this vertex's edge
#endif
#if EDGE_FIX_FULL
layout(location = 4) in vec3 in_adj2;    // normal of the other neighbouring face
#endif

layout(location = 0) out vec4 tc0;  // (r, s, t, q): projective minimum-texture coordinate
// Only the coordinates the model's fragment chain reads are written.
#if !MODEL_THICKNESS
layout(location = 1) out vec2 tc1;  // dot with (L, 1) -> s_b coordinate
layout(location = 2) out vec2 tc2;  // dot with (L, 1) -> s_f coordinate
#endif
#if !MODEL_MIP && !MODEL_ISO
layout(location = 3) out vec2 tc3;  // dot with (L, 1) -> l (scaled) or its table coordinate
#endif
#if DEPTH_CUE
layout(location = 5) out float fog_z;  // the fog coordinate: depth from the eye (linear across a face)
#endif

// One-hot vector selecting component `idx` of (r, s, t).
vec3 select_component(float idx) {
#if COMPONENT_SELECT_SLT
    // SLT/SGE: the mask is built from comparisons (Fig. 5).
    float ge1 = step(0.5, idx);
    float ge2 = step(1.5, idx);
    return vec3(1.0 - ge1, ge1 - ge2, ge2);
#else
    // ARL: an address register indexes a constant array (Fig. 6).
    const vec3 basis[3] = vec3[3](vec3(1.0, 0.0, 0.0), vec3(0.0, 1.0, 0.0), vec3(0.0, 0.0, 1.0));
    return basis[int(idx + 0.5)];
#endif
}

void main() {
#if VERTEX_I16
    float idx = floor(in_plane.z * 4.0 + 0.5);
    float q = in_plane.w * pc.decode.x;
#if !MODEL_THICKNESS
    vec3 g = in_grad_s.xyz * pc.decode.y;
    float s = pc.decode.z + pc.decode.w * in_grad_s.w;
#endif
#else
    float idx = in_plane.z;
    float q = in_plane.w;
#if !MODEL_THICKNESS
    vec3 g = in_grad_s.xyz;
    float s = in_grad_s.w;
#endif
#endif
    vec3 d = pc.view_dir_big.xyz;
    float big = pc.view_dir_big.w * q;

    // Eq. 4: n_2 = sqrt(1 - n_0^2 - n_1^2), n_2 >= 0 by the sign convention.
    vec3 n = vec3(in_plane.xy, sqrt(max(0.0, 1.0 - dot(in_plane.xy, in_plane.xy))));
    // Eq. 3 with the numerator precomputed at the vertex: t = h / (n . d).
    // The sign convention may have negated the plane (n and h together), so the
    // face is exiting exactly when t > 0; a potentially entering face (t <= 0,
    // or parallel: t infinite) gets the large value.
    float t = in_pos_h.w / dot(n, d);
    t = t > 0.0 ? min(t, big) : big;
    vec3 rst = select_component(idx) * t;

#if EDGE_FIX_ON || EDGE_FIX_FULL
    // §4.3: this vertex starts the edge shared with the face opposite the
    // vertex two slots on (slot idx + 2 mod 3); if that face is entering, its
    // slot holds the large value instead of 0.
    float idx_adj1 = idx + 2.0 - 3.0 * step(0.5, idx);
    rst += select_component(idx_adj1) * (big * (1.0 - step(0.0, dot(in_adj1, d))));
#endif
#if EDGE_FIX_FULL
    // The alternative the paper rejects for its cost: classify the other
    // neighbouring face too (slot idx + 1 mod 3), so no endpoint is unclassified.
    float idx_adj2 = idx + 1.0 - 3.0 * step(1.5, idx);
    rst += select_component(idx_adj2) * (big * (1.0 - step(0.0, dot(in_adj2, d))));
#endif

    // Normalization by q (the max edge) through the projective divide; the
    // affine map onto the texel centres of the minimum texture is folded in.
    tc0 = vec4(rst * pc.misc.y + q * pc.misc.z, q);
    // Eq. 1 in table coordinates: s_b = s_f + (g . d) l = s_f + (g . d) q L.
#if !MODEL_THICKNESS
    float sf = pc.coords.x * s + pc.coords.y;
    tc1 = vec2(pc.coords.x * dot(g, d) * q, sf);
    tc2 = vec2(0.0, sf);
#endif
#if MODEL_ABSORPTION || MODEL_VOLUME
    tc3 = vec2(pc.coords.z * q, pc.coords.w);
#elif MODEL_ISO
    light = shade_light(lighting, g, d);
#elif !MODEL_MIP
    tc3 = vec2(q * pc.misc.x, 0.0);
#endif
#if DEPTH_CUE
    fog_z = dot(in_pos_h.xyz, d) + fog_c.y;
#endif
    gl_Position = pc.clip_from_world * vec4(in_pos_h.xyz, 1.0);
}
