//! Frames in flight: a path keeps two frames recorded and submitted before it
//! waits for the oldest; each frame's own data (its order, its fog, its
//! counters) travels with its own submission, so every frame draws the image
//! a fresh renderer draws for its camera, byte for byte.

mod common;

use cellproj::camera::Camera;
use cellproj::render::{self, Session};
use cellproj::scene::{Scene, SceneSettings};
use common::{assert_refused, run};

fn scene(mesh: &str, path: &str, model: &str, extra: impl FnOnce(&mut SceneSettings)) -> Scene {
    let mut s = SceneSettings {
        synthetic: Some(mesh.into()),
        path: Some(path.into()),
        model: Some(model.into()),
        size: Some("48x40".into()),
        ..Default::default()
    };
    extra(&mut s);
    Scene::resolve(s).unwrap()
}

#[test]
fn frames_in_flight_draw_what_one_frame_at_a_time_draws() {
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    let cases = [
        scene("heatsink:8", "legacy", "volume", |s| {
            s.sort = Some("mpvo".into());
            s.density = Some(12.0)
        }),
        scene("heatsink:8", "modern", "volume", |s| {
            s.sort = Some("mpvo".into());
            s.density = Some(12.0)
        }),
        scene("cube:4", "legacy", "emission", |s| s.depth_cue = Some(0.5)),
        scene("cube:4", "modern", "absorption", |_| {}),
        scene("heatsink:8", "compute", "thickness", |s| {
            s.compute_max_px = Some(4)
        }),
        scene("cube:4", "compute", "emission", |s| {
            s.large_tets = Some("group".into());
            s.compute_max_px = Some(4)
        }),
    ];
    let session = Session::new(None);
    for scene in &cases {
        let what = format!("{} {}", scene.path.name, scene.model.name());
        let prep = render::prepare(scene).unwrap();
        let cam = |az| Camera::framing(prep.mesh.bounds(), Some((az, 20.0)));
        let cams = [cam(30.0), cam(100.0), cam(250.0), cam(320.0)];
        let fresh = |camera: &Camera| {
            let mut r = render::build(&session, scene, &prep).unwrap();
            r.draw(camera).unwrap();
            r.read().unwrap().0
        };
        let mut r = render::build(&session, scene, &prep).unwrap();
        // Two in flight: submit k + 1 before finishing k, each planned ahead.
        let mut finished = Vec::new();
        for (k, c) in cams.iter().enumerate() {
            r.plan_next(cams.get(k + 1));
            r.submit(c).unwrap();
            if k >= 1 {
                finished.push(r.finish().unwrap().expect("a frame in flight"));
            }
        }
        finished.push(r.finish().unwrap().expect("the last frame"));
        assert!(
            r.finish().unwrap().is_none(),
            "{what}: nothing left in flight"
        );
        assert_eq!(finished.len(), cams.len(), "{what}");
        assert!(
            finished.iter().all(|ms| ms.is_finite() && *ms >= 0.0),
            "{what}: {finished:?}"
        );
        if scene.model.needs_order() {
            let passes = r.frame_passes();
            assert!(
                passes.iter().any(|p| p.name == "order" && p.on_gpu),
                "{what}: the frame's order upload is its own pass: {passes:?}"
            );
        }
        let last = r.read().unwrap().0;
        assert_eq!(last.data, fresh(&cams[3]).data, "{what}: the last frame");
        // The views differ, so the comparison above can fail.
        assert_ne!(last.data, fresh(&cams[2]).data, "{what}");
        session.check_validation().unwrap();
    }
}

#[test]
fn a_bad_frames_in_flight_value_is_refused_naming_the_flag() {
    for bad in ["0", "3", "two"] {
        let r = run(&[
            "bench",
            "--synthetic",
            "cube:2",
            "--paths",
            "modern",
            "--sizes",
            "8x8",
            "--frames-in-flight",
            bad,
        ]);
        assert_refused(&r, "--frames-in-flight", bad);
    }
}

#[test]
fn a_one_configuration_bench_keeps_frames_in_flight_and_times_each() {
    // Each frame's wall time is the time since the frame before it finished:
    // positive, and the frames' GPU times are their own.
    let r = run(&[
        "bench",
        "--synthetic",
        "cube:3",
        "--paths",
        "modern",
        "--models",
        "emission",
        "--sizes",
        "16x16",
        "--frames",
        "4",
        "--warmup",
        "1",
        "--no-ceiling",
        "--frames-in-flight",
        "2",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let rows = v["rows"].as_array().unwrap();
    let row = rows.iter().find(|x| x["path"] == "modern").unwrap();
    assert!(row["wall_ms_median"].as_f64().unwrap() > 0.0, "{row}");
    assert!(row["draw_ms_median"].as_f64().unwrap() > 0.0, "{row}");
}
