#version 450
// The rasterization ceiling of the benchmark: the legacy path's vertices and
// triangles (12 per tet, back faces culled) with a pass-through vertex shader.
layout(push_constant) uniform Push {
    mat4 clip_from_world;
} pc;
layout(location = 0) in vec4 in_pos_h;
void main() {
    gl_Position = pc.clip_from_world * vec4(in_pos_h.xyz, 1.0);
}
