//! Scene files: parsing, relative paths, and CLI settings overriding the file.

mod common;
use cellproj::scene::{CameraSetting, MeshSource, Scene, SceneSettings, TfSetting};

#[test]
fn scene_file_then_cli_overrides() {
    let d = common::tmp();
    let p = common::write(
        d.path(),
        "s.toml",
        "mesh = \"data/m.vtk\"\nscalar = \"lin\"\nmodel = \"mip\"\nsize = \"64x32\"\ntf = [[0,0,0,0,0],[1,1,1,1,1]]\nview = [30.0, 10.0]\ndensity = 2.5\nmin_texture = 64\n",
    );
    let file = SceneSettings::from_file(&p).unwrap();
    assert_eq!(
        file.mesh.as_deref(),
        Some(d.path().join("data/m.vtk").as_path()),
        "relative to the scene file"
    );
    assert!(matches!(file.tf, Some(TfSetting::Points(ref v)) if v.len() == 2));
    let scene = Scene::resolve(file.clone()).unwrap();
    assert_eq!((scene.width, scene.height), (64, 32));
    assert_eq!(scene.density, 2.5);
    assert_eq!(
        scene.camera,
        CameraSetting::Framing {
            view: Some((30.0, 10.0))
        }
    );
    assert_eq!(scene.knobs.min_texture, 64, "typed when resolved");
    // CLI: a synthetic mesh replaces the file's mesh; an explicit camera replaces --view.
    let cli = SceneSettings {
        synthetic: Some("cube:2".into()),
        model: Some("emission".into()),
        eye: Some([0.5, 0.5, 5.0]),
        target: Some([0.5, 0.5, 0.5]),
        up: Some([0.0, 1.0, 0.0]),
        fov: Some(40.0),
        path: Some("reference".into()),
        ..Default::default()
    };
    let scene = Scene::resolve(file.merge(cli)).unwrap();
    assert_eq!(scene.source, MeshSource::Synthetic("cube:2".into()));
    assert_eq!(scene.model, cellproj::optics::Model::Emission);
    assert_eq!(scene.path.name, "reference");
    assert!(matches!(scene.camera, CameraSetting::Explicit(c) if !c.is_ortho()));
    assert_eq!(scene.scalar.as_deref(), Some("lin"), "kept from the file");
    assert_eq!(scene.density, 2.5, "kept from the file");
}

#[test]
fn scene_errors_are_clear() {
    let d = common::tmp();
    let p = common::write(d.path(), "bad.toml", "model = \"mip\"\nnot_a_setting = 3\n");
    let e = SceneSettings::from_file(&p).unwrap_err().to_string();
    assert!(
        e.contains("bad.toml") && e.contains("line 2") && e.contains("not_a_setting"),
        "{e}"
    );
    let bad = |s: SceneSettings| Scene::resolve(s).unwrap_err().to_string();
    assert!(bad(SceneSettings {
        size: Some("0x5".into()),
        ..Default::default()
    })
    .contains("--size"));
    assert!(bad(SceneSettings {
        model: Some("glow".into()),
        ..Default::default()
    })
    .contains("glow"));
    assert!(bad(SceneSettings {
        eye: Some([0.0; 3]),
        ..Default::default()
    })
    .contains("--eye"));
    let e = bad(SceneSettings {
        eye: Some([0.0; 3]),
        target: Some([0.0; 3]),
        up: Some([0.0, 1.0, 0.0]),
        ortho_height: Some(1.0),
        ..Default::default()
    });
    assert!(e.contains("eye and target"), "{e}");
    assert!(bad(SceneSettings {
        tf: Some(TfSetting::Spec("nope".into())),
        ..Default::default()
    })
    .contains("nope"));
}
