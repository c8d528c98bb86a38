//! Every model's spec against every registered path: the path renders it as the
//! reference does, or refuses it with the sentence its spec gives. A model added
//! to `optics::MODELS` is walked here without a line of this file changing.

mod common;
use cellproj::optics::MODELS;
use cellproj::render::PATHS;
use cellproj::scene::SceneSettings;
use common::{render, synth};

/// The relative RMSE a path's image keeps against the reference on the walked
/// scene (sphere:6, 64², the default knobs; measured: ≤ 1.3e-4 on every path,
/// mip's 128-texel table the largest): the legacy path's 16-bit minimum texture
/// on top of the tables the per-fragment paths read too.
fn bar(path: &str) -> f64 {
    match path {
        "legacy" => 1e-3,
        "reference" => 0.0,
        _ => 5e-4,
    }
}

fn scene(path: &str, model: &str) -> SceneSettings {
    SceneSettings {
        isovalues: Some(vec![[0.55, 0.9, 0.5, 0.2]]),
        density: Some(2.0),
        ..synth("sphere:6", path, model, 64, [30.0, 20.0])
    }
}

#[test]
fn every_path_renders_every_model_as_the_reference_or_refuses_it_as_its_spec_says() {
    let mut walked = 0;
    for spec in MODELS.iter() {
        let exact = render(scene("reference", spec.name));
        for entry in PATHS.iter().map(|e| e.kind) {
            let what = format!("{} on {}", spec.name, entry.name);
            let s = scene(entry.name, spec.name);
            if let Some(why) = spec.model.refusal(entry.name) {
                let scene = cellproj::scene::Scene::resolve(s).expect("scene");
                let e = cellproj::render::render(&scene)
                    .err()
                    .unwrap_or_else(|| panic!("{what}: rendered, but its spec refuses it"));
                assert!(e.to_string().contains(why), "{what}: {e}");
                assert_eq!(e.exit_code(), 2, "{what}: {e}");
                walked += 1;
                continue;
            }
            let out = render(s);
            let img = &out.image;
            assert_eq!(
                img.data
                    .iter()
                    .filter(|p| p.iter().all(|v| v.is_finite()))
                    .count(),
                img.data.len(),
                "{what}: non-finite pixels"
            );
            if spec.isosurfaces {
                let m = cellproj::metrics::iso_errors(img, &exact.image, 0.05).unwrap();
                assert!(
                    m.covered > 50,
                    "{what}: the surface covers {} pixels",
                    m.covered
                );
                let frac = |n: usize| n as f64 / m.covered as f64;
                eprintln!("{what}: {}", m.text());
                assert!(frac(m.coverage_wrong) <= 0.01, "{what}: {}", m.text());
                assert!(frac(m.colour_wrong) <= 0.02, "{what}: {}", m.text());
            } else {
                let m = cellproj::metrics::compare(img, &exact.image, spec.channel, 0.05).unwrap();
                eprintln!("{what}: rel RMSE {:.2e} ({})", m.rel_rmse, spec.channel);
                assert!(
                    m.rel_rmse <= bar(entry.name),
                    "{what}: rel RMSE {:.3e}",
                    m.rel_rmse
                );
                // An image that is all background would match nothing but itself.
                let bg = spec.background.map(|x| x as f32);
                assert!(img.data.iter().any(|p| *p != bg), "{what}: an empty image");
            }
            walked += 1;
        }
    }
    assert_eq!(walked, MODELS.len() * PATHS.len());
}

#[test]
fn every_path_kind_has_one_builder_in_the_registry_in_its_order() {
    let kinds: Vec<&str> = cellproj::paths::ALL.iter().map(|k| k.name).collect();
    let built: Vec<&str> = PATHS.iter().map(|e| e.kind.name).collect();
    assert_eq!(kinds, built);
    for k in cellproj::paths::ALL.iter() {
        assert!(
            std::ptr::eq(cellproj::render::entry(k).kind, *k),
            "{}",
            k.name
        );
        assert_eq!(cellproj::paths::parse(k.name).unwrap(), *k);
    }
    let e = cellproj::paths::parse("vtk").unwrap_err().to_string();
    assert!(
        e.contains("unknown path 'vtk' (legacy, modern, compute, reference)"),
        "{e}"
    );
}
