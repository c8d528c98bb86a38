// Push constants of the legacy path (128 bytes, the Vulkan minimum), and with
// depth cueing the fog constants (a uniform, written per frame).
layout(push_constant) uniform Push {
    mat4 clip_from_world;  // world (relative to the layout origin) -> clip
    vec4 view_dir_big;     // xyz: unit ray direction d; w: the large value B (units of q)
    vec4 coords;           // scalar -> table coordinate (a, b); length -> table coordinate (a, b)
    vec4 decode;           // i16 records: q_max, g_max, s_min, s_range
    vec4 misc;             // x: output scale; y, z: minimum-texture texel-centre map (N-1)/N, 0.5/N
} pc;
#if DEPTH_CUE
layout(std140, set = 0, binding = FOG_BINDING) uniform Fog {
    vec4 fog_c;            // x: depth cue C; y: z0, the eye depth of the layout origin (z = x·d + z0)
};
#endif
