//! GLSL → SPIR-V at run time with `shaderc`, with `#include` and `#define`s, so a
//! scene gets exactly the shader variant it needs.

use crate::error::{Error, Result};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Vertex,
    Fragment,
    Compute,
}

/// Where GLSL sources come from: a lookup by file name (the `glsl/` folder).
pub struct ShaderSource<'a> {
    pub lookup: &'a dyn Fn(&str) -> Option<String>,
}

/// Compiles `name` for `stage` with the given `#define NAME VALUE`s.
pub fn compile(
    src: &ShaderSource,
    name: &str,
    stage: Stage,
    defines: &[(String, String)],
) -> Result<Vec<u32>> {
    let text = (src.lookup)(name)
        .ok_or_else(|| Error::Device(format!("shader source '{name}' not found")))?;
    let compiler = shaderc::Compiler::new().map_err(|e| Error::Device(format!("shaderc: {e}")))?;
    let mut opts = shaderc::CompileOptions::new()
        .map_err(|e| Error::Device(format!("shaderc options: {e}")))?;
    opts.set_target_env(
        shaderc::TargetEnv::Vulkan,
        shaderc::EnvVersion::Vulkan1_2 as u32,
    );
    opts.set_optimization_level(shaderc::OptimizationLevel::Performance);
    for (k, v) in defines {
        opts.add_macro_definition(k, Some(v));
    }
    let lookup = src.lookup;
    opts.set_include_callback(move |requested, _ty, _from, _depth| {
        lookup(requested)
            .map(|content| shaderc::ResolvedInclude {
                resolved_name: requested.to_string(),
                content,
            })
            .ok_or_else(|| format!("include '{requested}' not found in glsl/"))
    });
    let kind = match stage {
        Stage::Vertex => shaderc::ShaderKind::Vertex,
        Stage::Fragment => shaderc::ShaderKind::Fragment,
        Stage::Compute => shaderc::ShaderKind::Compute,
    };
    let art = compiler
        .compile_into_spirv(&text, kind, name, "main", Some(&opts))
        .map_err(|e| Error::Device(format!("compiling {name}: {e}")))?;
    let words = art.as_binary().to_vec();
    dump(name, defines, &words);
    Ok(words)
}

/// With `CELLPROJ_SPIRV_DIR` set, each compiled variant is also written there as
/// `NAME.HASH.spv` (HASH of its defines), for inspection and for the test that
/// checks the host's block layouts against the shaders'. A failed write is ignored.
fn dump(name: &str, defines: &[(String, String)], words: &[u32]) {
    let Some(dir) = std::env::var_os("CELLPROJ_SPIRV_DIR") else {
        return;
    };
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    defines.hash(&mut h);
    let path = std::path::Path::new(&dir).join(format!("{name}.{:016x}.spv", h.finish()));
    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
    let _ = std::fs::write(path, bytes);
}
