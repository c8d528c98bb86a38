//! `--cell-reads` (issue 30): the modern and compute paths read the per-cell
//! arrays from uniform texel buffers (the default) or from storage buffers. The
//! bytes read are the same, so the images must be too — every model, both
//! projections, the camera inside with a clip plane, and split into chunks.

mod common;
use cellproj::scene::SceneSettings;
use common::*;

/// The scene `base` read both ways: its two images, which must be the same bytes
/// (and not empty), and each report naming how it read.
fn assert_reads_agree(base: SceneSettings, what: &str) {
    let image = |reads: &str| {
        let out = render(SceneSettings {
            cell_reads: Some(reads.into()),
            ..base.clone()
        });
        let said = out
            .report
            .notes
            .iter()
            .any(|n| n.starts_with("cell reads: texels"));
        assert_eq!(said, reads == "texels", "{what}: {:?}", out.report.notes);
        out.image.data
    };
    let (texels, storage) = (image("texels"), image("storage"));
    assert!(
        texels.iter().any(|p| p.iter().any(|&c| c != texels[0][0])),
        "{what}: an image"
    );
    assert!(
        texels == storage,
        "{what}: texel reads must give the storage reads' bytes"
    );
}

#[test]
fn texel_reads_give_the_storage_reads_bytes_for_every_model_on_both_paths() {
    let models: [(&str, &[&str]); 6] = [
        ("thickness", &["modern", "compute"]),
        ("emission", &["modern", "compute"]),
        ("absorption", &["modern", "compute"]),
        ("mip", &["modern", "compute"]),
        ("volume", &["modern"]),
        ("iso", &["modern", "compute"]),
    ];
    for (model, paths) in models {
        for &path in paths {
            for perspective in [false, true] {
                let mut s = SceneSettings {
                    density: Some(2.0),
                    ..synth("heatsink:4", path, model, 40, [30.0, 20.0])
                };
                if model == "iso" {
                    s.isovalues = Some(vec![[0.5, 1.0, 0.8, 0.6]]);
                }
                if perspective {
                    // From inside with a clip plane (the isosurface from outside,
                    // where it is seen).
                    s.view = None;
                    s.target = Some([0.0, 0.0, 0.0]);
                    s.up = Some([0.0, 1.0, 0.0]);
                    if model == "iso" {
                        s.eye = Some([1.5, 1.0, 2.5]);
                        s.fov = Some(40.0);
                    } else {
                        s.eye = Some([0.2, 0.1, 0.3]);
                        s.fov = Some(70.0);
                        s.clip = Some(vec![[1.0, 0.2, 0.0, 0.1]]);
                    }
                }
                assert_reads_agree(s, &format!("{path} {model} perspective {perspective}"));
            }
        }
    }
}

#[test]
fn texel_reads_split_into_chunks_give_the_storage_reads_bytes() {
    // Tiny limits: sphere:10's cells in many chunks, each chunk's arrays a view
    // of their own (sorted volume reads its cells by address: storage, said so).
    let d = tmp();
    for (path, model, note) in [
        ("modern", "emission", "cell reads: texels"),
        ("compute", "absorption", "cell reads: texels"),
        (
            "modern",
            "volume",
            "cell reads: storage: the cells are read by their device addresses",
        ),
    ] {
        let image = |reads: &str| {
            let p = d.path().join(format!("{path}-{model}-{reads}.npy"));
            let r = run_env(
                &[
                    "render",
                    "--synthetic",
                    "sphere:10",
                    "--size",
                    "40x40",
                    "--view",
                    "30,20",
                    "--path",
                    path,
                    "--model",
                    model,
                    "--cell-reads",
                    reads,
                    "--raw",
                    p.to_str().unwrap(),
                ],
                &[("CELLPROJ_LIMITS", "storage-range=65536,allocation=1048576")],
            );
            assert_eq!(r.code, 0, "{path} {model} {reads}: {}", r.stderr);
            assert!(
                r.stdout.contains("chunks of"),
                "{path} {model}: {}",
                r.stdout
            );
            (std::fs::read(p).unwrap(), r.stdout)
        };
        let ((texels, said), (storage, _)) = (image("texels"), image("storage"));
        assert!(said.contains(note), "{path} {model}: {said}");
        assert!(
            texels == storage,
            "{path} {model}: chunked texel reads changed the image"
        );
    }
}

#[test]
fn a_bad_cell_reads_value_is_refused_naming_the_flag() {
    assert_knob_refuses("--cell-reads", &["textures", "", "1"]);
}
