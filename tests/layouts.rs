//! The host's `#[repr(C)]` push-constant and uniform structs against the GLSL
//! blocks they fill: every struct `cellproj::render::block_layouts` lists has
//! the member offsets that the compiled SPIR-V of each shader declaring the
//! block gives (its `Offset` decorations), in variants the paths really build
//! (`CELLPROJ_SPIRV_DIR` dumps each one as it is compiled).

mod common;
use common::*;
use std::collections::{BTreeMap, HashMap};

/// The blocks of a SPIR-V module, by their member offsets (the optimizer strips
/// the names): the push-constant block's, and those of the uniform blocks and of
/// the structs they hold.
#[derive(Default)]
struct Blocks {
    push: Option<Vec<u32>>,
    uniform: Vec<Vec<u32>>,
}

fn blocks_of(words: &[u32]) -> Blocks {
    const OP_TYPE_STRUCT: u32 = 30;
    const OP_TYPE_POINTER: u32 = 32;
    const OP_VARIABLE: u32 = 59;
    const OP_MEMBER_DECORATE: u32 = 72;
    const DECORATION_OFFSET: u32 = 35;
    const UNIFORM: u32 = 2;
    const PUSH_CONSTANT: u32 = 9;
    assert_eq!(words.first(), Some(&0x0723_0203), "SPIR-V magic");
    let mut offsets: HashMap<u32, BTreeMap<u32, u32>> = HashMap::new();
    let mut members: HashMap<u32, Vec<u32>> = HashMap::new();
    let mut pointee: HashMap<u32, u32> = HashMap::new();
    let mut variables: Vec<(u32, u32)> = Vec::new(); // (pointer type, storage class)
    let mut i = 5;
    while i < words.len() {
        let count = (words[i] >> 16) as usize;
        assert!(
            count > 0 && i + count <= words.len(),
            "a malformed instruction at word {i}"
        );
        let ins = &words[i..i + count];
        match ins[0] & 0xffff {
            OP_TYPE_STRUCT => {
                members.insert(ins[1], ins[2..].to_vec());
            }
            OP_TYPE_POINTER => {
                pointee.insert(ins[1], ins[3]);
            }
            OP_VARIABLE => variables.push((ins[1], ins[3])),
            OP_MEMBER_DECORATE if ins[3] == DECORATION_OFFSET => {
                offsets.entry(ins[1]).or_default().insert(ins[2], ins[4]);
            }
            _ => {}
        }
        i += count;
    }
    let of = |id: u32| {
        offsets
            .get(&id)
            .map(|m| m.values().copied().collect::<Vec<u32>>())
    };
    let mut b = Blocks::default();
    for (ptr, storage) in variables {
        let Some(&ty) = pointee.get(&ptr) else {
            continue;
        };
        match storage {
            PUSH_CONSTANT => b.push = of(ty),
            UNIFORM => {
                b.uniform.extend(of(ty));
                for m in members.get(&ty).into_iter().flatten() {
                    b.uniform.extend(of(*m));
                }
            }
            _ => {}
        }
    }
    b
}

#[test]
fn every_host_block_matches_its_glsl_block() {
    let d = tmp();
    let dir = d.path().to_str().unwrap().to_string();
    // Variants that between them declare every block: both GPU raster paths with
    // depth cueing (legacy's Fog) and isosurfaces (Lighting), the compute path, and
    // sorted volume with the sort on the device (the sort passes).
    let scenes = [
        ("legacy", "emission", vec!["--depth-cue", "0.5"]),
        ("legacy", "iso", vec!["--iso", "0.5"]),
        ("modern", "emission", vec![]),
        ("modern", "iso", vec!["--iso", "0.5"]),
        ("compute", "emission", vec![]),
        ("compute", "iso", vec!["--iso", "0.5"]),
        (
            "modern",
            "volume",
            vec!["--sort", "centroid", "--sort-device", "gpu"],
        ),
    ];
    for (path, model, extra) in &scenes {
        let mut args = vec![
            "render",
            "--synthetic",
            "sphere:4",
            "--path",
            path,
            "--model",
            model,
            "--size",
            "24x24",
        ];
        args.extend(extra.iter());
        let r = run_env(&args, &[("CELLPROJ_SPIRV_DIR", dir.as_str())]);
        assert_eq!(r.code, 0, "{args:?}: {}", r.stderr);
    }
    // Each dumped variant: its shader's name and its blocks.
    let mut modules: Vec<(String, Blocks)> = Vec::new();
    for entry in std::fs::read_dir(d.path()).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_str().unwrap().to_string();
        let shader = name.rsplitn(3, '.').nth(2).unwrap().to_string();
        let bytes = std::fs::read(&p).unwrap();
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        modules.push((shader, blocks_of(&words)));
    }
    assert!(modules.len() >= 10, "{} variants dumped", modules.len());
    for layout in cellproj::render::block_layouts() {
        let mut seen = 0;
        for (shader, blocks) in &modules {
            if !layout.shaders.contains(&shader.as_str()) {
                continue;
            }
            if layout.block == "Push" {
                // A shader has at most one push-constant block (a stage that reads
                // none of it has none): it must be the host's.
                let Some(glsl) = &blocks.push else { continue };
                assert_eq!(
                    glsl, &layout.offsets,
                    "Push in {shader}: the GLSL member offsets against the host struct's"
                );
                seen += 1;
            } else if blocks.uniform.contains(&layout.offsets) {
                // A uniform block (or a struct in one) with the host's offsets.
                seen += 1;
            }
        }
        assert!(
            seen > 0,
            "{} of {:?} ({:?}): no variant of those shaders declares a block with these offsets",
            layout.block,
            layout.shaders,
            layout.offsets
        );
    }
}
