// Flat isosurface shading (§5.2), shared by the legacy vertex program and the
// modern fragment stage; mirrored by `Lighting` in src/render/common.rs. The
// reference's rule (src/reference/mod.rs `shade`): the tet's gradient direction
// turned towards the viewer, ambient + Σ max(0, n·L)·light.
const int MAX_LIGHTS = 16;
struct Lighting {
    vec4 ambient_count;      // x: ambient term; y: number of lights
    vec4 dir[MAX_LIGHTS];    // unit directions towards the lights
    vec4 col[MAX_LIGHTS];    // diffuse colours
};

vec3 shade_light(Lighting L, vec3 grad, vec3 d) {
    float len = length(grad);
    vec3 n = len > 0.0 ? grad / len : vec3(0.0);
    if (dot(n, d) > 0.0) n = -n;
    vec3 c = vec3(L.ambient_count.x);
    for (int i = 0; i < int(L.ambient_count.y); i++) {
        c += max(0.0, dot(n, L.dir[i].xyz)) * L.col[i].rgb;
    }
    return c;
}
