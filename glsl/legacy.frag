#version 450
// Paper stage: the texture-shader chain of §5 (Fig. 8; ALGORITHM.md §3.3) and the
// final register combiner. Nothing else happens per fragment: no min(), no
// division, no branches, no arithmetic before the last fetch.
//
// Variants (#define): MODEL_THICKNESS, MODEL_EMISSION, MODEL_ABSORPTION, MODEL_MIP,
// MODEL_VOLUME (§5: the 3D emission–absorption table, premultiplied, composited
// "over" in visibility order), MODEL_ISO (§5.2: the 2D isosurface table, then
// the fixed-function alpha test); DEPTH_CUE (§5: the fixed-function fog stage
// after the final combiner, GL_EXP from the interpolated fog coordinate).

#if DEPTH_CUE
#include "legacy_push.glsl"
layout(location = 5) in float fog_z;
#endif

layout(location = 0) in vec4 tc0;
#if !MODEL_THICKNESS
layout(location = 1) in vec2 tc1;
layout(location = 2) in vec2 tc2;
#endif
#if !MODEL_MIP && !MODEL_ISO
layout(location = 3) in vec2 tc3;
#endif
#if MODEL_ISO
layout(location = 4) flat in vec3 light;
#endif

layout(set = 0, binding = 0) uniform sampler3D min_texture;
#if MODEL_EMISSION || MODEL_MIP || MODEL_ISO
layout(set = 0, binding = 1) uniform sampler2D preintegration_table;
#elif MODEL_ABSORPTION || MODEL_VOLUME
layout(set = 0, binding = 1) uniform sampler3D preintegration_table;
#endif

layout(location = 0) out vec4 color;

void main() {
    // Stage 0: projective 3D fetch of the minimum texture at (r, s, t) / q.
    // The texture holds min(r, s, t) = l / q in red; alpha is 1.
    vec2 L1 = textureProj(min_texture, tc0).ra;
#if PROBE_LEGACY_3D
    // Bound probe: the chain's 3D fetch alone. The other interpolants are read
    // (a multiply-add each) so that the rasterizer interpolates what the chain
    // reads, and nothing is left unconsumed.
    color = vec4(L1.x, L1.x, L1.x, L1.y) * (1.0 / 64.0);
#if !MODEL_THICKNESS
    color += vec4(tc1, tc2) * 1.0e-30;
#endif
#if !MODEL_MIP && !MODEL_ISO
    color.xy += tc3 * 1.0e-30;
#endif
#if MODEL_ISO
    color.xyz += light * 1.0e-30;
#endif
#if DEPTH_CUE
    color.x += fog_z * 1.0e-30;
#endif
    return;
#endif

#if !MODEL_THICKNESS
    // Stage 1: dot product of texcoord 1 with (L, 1): s_b.
    float s_b = dot(tc1, L1);

    // Stage 2: dot product of texcoord 2 with (L, 1): s_f.
    float s_f = dot(tc2, L1);
#endif

    // Stage 3: dot product of texcoord 3 with (L, 1): the thickness l (scaled),
    // or its table coordinate; then the dependent fetch of the table.
#if !MODEL_MIP && !MODEL_ISO
    float l3 = dot(tc3, L1);
#endif
#if MODEL_EMISSION || MODEL_MIP || MODEL_ISO
    vec4 segment = texture(preintegration_table, vec2(s_f, s_b));
#elif MODEL_ABSORPTION || MODEL_VOLUME
    vec4 segment = texture(preintegration_table, vec3(s_f, s_b, l3));
#endif

    // Final combiner.
#if MODEL_THICKNESS
    color = vec4(l3, l3, l3, 1.0);       // thickness (Fig. 7)
#elif MODEL_EMISSION
    color = segment * l3;                // mean emission times l
#elif MODEL_ISO
    // The alpha test (fixed function, after the combiners) keeps the opaque
    // texels; the combiner multiplies the material colour by the lighting.
    if (segment.a < 0.5) discard;
    color = vec4(segment.rgb * light, 1.0);
#else
    color = segment;                     // transmittance (absorption), max (MIP), or (C, 1 − T) (volume)
#endif

#if DEPTH_CUE
    // Fog: the colour moves towards the fog colour by 1 − f, f = exp(−C·z) —
    // black for the models that add light, white for transmittance. Alpha
    // (coverage, opacity) is not fogged.
    float fog = exp(-fog_c.x * fog_z);
#if MODEL_ABSORPTION
    color.rgb = 1.0 - fog * (1.0 - color.rgb);
#else
    color.rgb *= fog;
#endif
#endif
}
