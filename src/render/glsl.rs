//! The GLSL sources of `glsl/`, embedded at build time and compiled at run time
//! (so a scene gets exactly its variant). `CELLPROJ_GLSL_DIR` points the program
//! at another folder, for shader development without rebuilding.

const SOURCES: &[(&str, &str)] = &[
    (
        "legacy_push.glsl",
        include_str!("../../glsl/legacy_push.glsl"),
    ),
    ("legacy.vert", include_str!("../../glsl/legacy.vert")),
    ("legacy.frag", include_str!("../../glsl/legacy.frag")),
    (
        "modern_common.glsl",
        include_str!("../../glsl/modern_common.glsl"),
    ),
    (
        "modern_segment.glsl",
        include_str!("../../glsl/modern_segment.glsl"),
    ),
    ("modern_tf.glsl", include_str!("../../glsl/modern_tf.glsl")),
    (
        "modern_corner.glsl",
        include_str!("../../glsl/modern_corner.glsl"),
    ),
    (
        "modern_hull.comp",
        include_str!("../../glsl/modern_hull.comp"),
    ),
    ("modern.vert", include_str!("../../glsl/modern.vert")),
    ("modern.frag", include_str!("../../glsl/modern.frag")),
    ("ceiling.vert", include_str!("../../glsl/ceiling.vert")),
    ("lighting.glsl", include_str!("../../glsl/lighting.glsl")),
    ("ceiling.frag", include_str!("../../glsl/ceiling.frag")),
    ("sort_keys.comp", include_str!("../../glsl/sort_keys.comp")),
    ("bitonic.comp", include_str!("../../glsl/bitonic.comp")),
    (
        "sort_expand.comp",
        include_str!("../../glsl/sort_expand.comp"),
    ),
    ("compute.comp", include_str!("../../glsl/compute.comp")),
    ("display.comp", include_str!("../../glsl/display.comp")),
];

/// The source of `name`, from `CELLPROJ_GLSL_DIR` if set, else the embedded copy.
pub fn lookup(name: &str) -> Option<String> {
    if let Ok(dir) = std::env::var("CELLPROJ_GLSL_DIR") {
        if let Ok(s) = std::fs::read_to_string(std::path::Path::new(&dir).join(name)) {
            return Some(s);
        }
    }
    SOURCES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| s.to_string())
}

/// Compiles `name.vert` and `name.frag` of `glsl/` with `defines` (the variant).
pub fn compile_pair(
    name: &str,
    defines: &[(String, String)],
) -> crate::error::Result<(Vec<u32>, Vec<u32>)> {
    use crate::gpu::{shader::compile, ShaderSource, Stage};
    let src = ShaderSource { lookup: &lookup };
    Ok((
        compile(&src, &format!("{name}.vert"), Stage::Vertex, defines)?,
        compile(&src, &format!("{name}.frag"), Stage::Fragment, defines)?,
    ))
}

/// Compiles the compute shader `name` of `glsl/` with `defines`.
pub fn compile_compute(name: &str, defines: &[(String, String)]) -> crate::error::Result<Vec<u32>> {
    use crate::gpu::{shader::compile, ShaderSource, Stage};
    compile(
        &ShaderSource { lookup: &lookup },
        name,
        Stage::Compute,
        defines,
    )
}

/// The `MODEL_…` define selecting a model's variant.
pub fn model_define(model: crate::optics::Model) -> (String, String) {
    (model.spec().define.into(), "1".into())
}
