//! The benchmark harness's logic: the configuration grid, table formatting,
//! Pareto-front selection, statistics, and one tiny real run of each command.
//! Nothing here asserts a time.

mod common;
use cellproj::bench::{pareto, stats, sweep, table, BenchPath, BenchSpec};

/// The bench path of `name`.
fn bp(name: &str) -> BenchPath {
    BenchPath::parse(name).unwrap()
}
use cellproj::gpu::MemoryKind;
use cellproj::optics::Model;
use cellproj::scene::{Scene, SceneSettings};
use clap::Parser;

#[test]
fn pareto_front_selection() {
    // (speed, error): 0 dominates 3; 1, 2, 0 are on the front; 4 is dominated by 2.
    let pts = [
        (10.0, 0.1),
        (5.0, 0.01),
        (1.0, 0.001),
        (9.0, 0.2),
        (0.5, 0.002),
        (f64::NAN, 0.0),
    ];
    assert_eq!(pareto::front(&pts), vec![2, 1, 0], "sorted by speed");
    // Ties: identical points do not dominate each other.
    assert_eq!(pareto::front(&[(1.0, 1.0), (1.0, 1.0)]), vec![0, 1]);
    assert!(pareto::front(&[]).is_empty());
}

#[test]
fn statistics() {
    assert_eq!(stats::median(&[3.0, 1.0, 2.0]), 2.0);
    assert_eq!(stats::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
    assert!(stats::median(&[]).is_nan());
    assert_eq!(stats::min(&[3.0, 1.0]), 1.0);
    assert_eq!(stats::max(&[3.0, 1.0]), 3.0);
    assert!(stats::peak_rss_mb().unwrap() > 1.0);
    // The median's interval: the whole range below six values, with its coverage.
    assert_eq!(
        stats::median_interval(&[3.0, 1.0, 2.0]),
        Some((1.0, 3.0, 0.75))
    );
    let (lo, hi, c) = stats::median_interval(&[5.0, 1.0, 4.0, 2.0, 6.0, 3.0]).unwrap();
    assert_eq!((lo, hi), (1.0, 6.0));
    assert!((c - (1.0 - 2.0 / 64.0)).abs() < 1e-12);
    // Nine values: the second and eighth (coverage 1 − 2·10/512 ≈ 0.961).
    let v: Vec<f64> = (1..=9).map(f64::from).collect();
    let (lo, hi, c) = stats::median_interval(&v).unwrap();
    assert_eq!((lo, hi), (2.0, 8.0));
    assert!((c - (1.0 - 20.0 / 512.0)).abs() < 1e-12 && c >= 0.95);
    // A hundred: an interval about the median, each side within a few values of it.
    let v: Vec<f64> = (0..100).map(f64::from).collect();
    let (lo, hi, c) = stats::median_interval(&v).unwrap();
    assert!(
        lo < 49.5 && hi > 49.5 && hi - lo < 25.0 && c >= 0.95,
        "{lo} {hi} {c}"
    );
    assert_eq!(stats::median_interval(&[f64::NAN]), None);
}

#[test]
fn table_formatting() {
    let md = table::markdown(
        &["a", "b|c"],
        &[vec!["1".into(), "x|y".into()], vec!["2".into(), "z".into()]],
    );
    let lines: Vec<&str> = md.lines().collect();
    assert_eq!(
        lines,
        vec!["| a | b\\|c |", "|---|---|", "| 1 | x\\|y |", "| 2 | z |"]
    );
    let csv = table::csv(&["a", "b"], &[vec!["1,5".into(), "say \"hi\"".into()]]);
    assert_eq!(csv, "a,b\n\"1,5\",\"say \"\"hi\"\"\"\n");
    assert_eq!(table::thousands(224874.0), "224,874");
    assert_eq!(table::thousands(999.4), "999");
    assert_eq!(table::thousands(1234567.0), "1,234,567");
    assert_eq!(table::thousands(-1000.0), "-1,000");
}

#[test]
fn sweep_grid_covers_every_knob_once() {
    let g = sweep::grid();
    for (i, a) in g.iter().enumerate() {
        for b in &g[i + 1..] {
            assert_ne!(
                a.knobs, b.knobs,
                "duplicate configuration {} / {}",
                a.label, b.label
            );
        }
    }
    let has = |k: &str, v: &str| {
        g.iter().any(|c| {
            c.knobs
                .iter()
                .any(|x| x.flag() == (k.to_string(), v.to_string()))
        })
    };
    for n in ["16", "32", "64", "128", "256"] {
        assert!(has("min-texture", n), "min-texture {n}");
    }
    for f in ["r8", "r16", "r32f"] {
        assert!(has("min-format", f));
    }
    for f in ["rgba8", "rgba16f", "rgba32f"] {
        assert!(has("table-format", f) && has("framebuffer", f));
    }
    for (k, v) in [
        ("vertex-format", "i16"),
        ("edge-fix", "off"),
        ("edge-fix", "full"),
        ("integration", "analytic"),
        ("path", "modern"),
        ("faithful", ""),
        ("path", "compute"),
        ("accumulate", "float"),
        ("large-tets", "group"),
    ] {
        assert!(has(k, v), "{k} {v}");
    }
    // Every configuration (of both grids), set typed, is the scene its printed
    // flags give.
    let iso = sweep::grid_for(Model::Iso);
    assert!(iso
        .iter()
        .any(|c| c.flags().contains("--iso-thicken 0 ") || c.flags().ends_with("--iso-thicken 0")));
    assert!(iso.iter().any(|c| c.flags() == "--path modern"));
    assert!(iso.iter().any(|c| c.flags() == "--path compute"));
    let volume = sweep::grid_for(Model::Volume);
    for sort in ["mpvo", "centroid", "none"] {
        for path in ["legacy", "modern"] {
            let want = format!("--path {path} --sort {sort}");
            assert!(volume.iter().any(|c| c.flags() == want), "{want}");
        }
    }
    for c in g.iter().chain(&iso).chain(&volume) {
        let mut typed = Scene::resolve(SceneSettings::default()).unwrap();
        for k in &c.knobs {
            k.apply(&mut typed).unwrap();
        }
        let mut argv = vec!["render".to_string()];
        argv.extend(c.flags().split(' ').map(String::from));
        let flags = Flags::try_parse_from(&argv).unwrap_or_else(|e| panic!("{argv:?}: {e}"));
        let parsed = Scene::resolve(flags.s).unwrap();
        assert_eq!(parsed.path, typed.path, "{}", c.label);
        assert_eq!(parsed.knobs, typed.knobs, "{}", c.label);
    }
}

/// The scene flags of `cellproj render`, as the command line parses them.
#[derive(clap::Parser)]
struct Flags {
    #[command(flatten)]
    s: SceneSettings,
}

/// A small benchmark of synthetic scene `name` on the device's memory, 2
/// timed frames after 1 warm-up, the ceiling measured, blocked order.
fn tiny_spec(
    name: &str,
    paths: Vec<BenchPath>,
    models: Vec<Model>,
    size: (usize, usize),
) -> BenchSpec {
    BenchSpec {
        scenes: vec![Scene::resolve(SceneSettings {
            synthetic: Some(name.into()),
            ..Default::default()
        })
        .unwrap()],
        paths,
        models,
        sizes: vec![size],
        memories: vec![MemoryKind::Device],
        frames: 2,
        warmup: 1,
        ceiling: true,
        device: None,
        peer_vtk: false,
        interleave: false,
        sort_ahead: true,
        repeat: 1,
        breakdown: false,
        in_flight: cellproj::gpu::FRAMES_IN_FLIGHT,
    }
}

#[test]
fn tiny_bench_run_reports_every_configuration() {
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    let spec = BenchSpec {
        memories: vec![MemoryKind::Device, MemoryKind::Host],
        ..tiny_spec(
            "cube:2",
            vec![bp("legacy-f32"), bp("legacy-i16"), bp("modern")],
            vec![Model::Emission, Model::Thickness],
            (32, 32),
        )
    };
    let mut calls = 0;
    let r = cellproj::bench::run(&spec, |_, _, _| calls += 1).unwrap();
    // 2 models × 2 memories × (3 paths + ceiling + ceiling-hull, for modern's hulls)
    assert_eq!(r.rows.len(), 20);
    assert_eq!(calls, 20);
    for row in &r.rows {
        assert_eq!(row.frames, 2);
        assert!(
            row.tets_per_s > 0.0
                && row.draw_ms_min <= row.draw_ms_median
                && row.draw_ms_median <= row.draw_ms_max
        );
        assert!(row.of_ceiling.is_some());
        // Fragments counted by pipeline statistics (lavapipe has them): the work
        // of each frame, more than one per tet at 32² for cube:2.
        let f = row
            .fragments_per_tet
            .expect("fragments_per_tet in every row");
        assert!(f > 1.0 && f.is_finite(), "{row:?}");
        assert!(row.fragments_per_s.is_some_and(|x| x > 0.0));
        // The allocation's own memory flags: device memory is device-local; host
        // memory is host-visible, and not device-local wherever the device has
        // such a type (lavapipe has none).
        let flags: Vec<&str> = row.memory_flags.split('|').collect();
        if row.vertex_memory == "device" {
            assert!(flags.contains(&"DEVICE_LOCAL"), "{row:?}");
        } else {
            assert!(flags.contains(&"HOST_VISIBLE"), "{row:?}");
            assert_eq!(
                flags.contains(&"DEVICE_LOCAL"),
                !r.host_only_memory,
                "{row:?}"
            );
        }
        assert_eq!(row.device_local, flags.contains(&"DEVICE_LOCAL"));
    }
    let ceiling: Vec<_> = r.rows.iter().filter(|x| x.path == "ceiling").collect();
    assert_eq!(ceiling.len(), 4);
    assert!(ceiling.iter().all(|c| c.of_ceiling == Some(1.0)));
    // The ceiling reads the positions out of the path's own records: 12 vertices of
    // an f32x4 position (both record formats keep positions in f32).
    assert!(ceiling
        .iter()
        .all(|c| c.bytes_per_tet == 192.0 && c.buffer_bytes == 48 * 192));
    // The second ceiling: the hull with a constant fragment, its own ceiling's 1,
    // and the modern rows' own ratio to it; the legacy rows have none.
    let hull: Vec<_> = r.rows.iter().filter(|x| x.path == "ceiling-hull").collect();
    assert_eq!(hull.len(), 4);
    assert!(hull
        .iter()
        .all(|c| c.of_ceiling_hull == Some(1.0) && !c.probe && c.model == "pass-through (hull)"));
    for row in &r.rows {
        assert_eq!(
            row.of_ceiling_hull.is_some(),
            row.path == "modern" || row.path == "ceiling-hull",
            "{row:?}"
        );
    }
    for cells in cellproj::bench::rows_as_cells(&r) {
        assert_eq!(
            cells.len(),
            cellproj::bench::HEADER.len(),
            "a cell per column"
        );
    }
    let md = r.markdown();
    assert!(md.contains("tets/sec") && md.contains("legacy-i16") && md.contains("LP_NUM_THREADS"));
    assert!(md.contains(&format!("host: {}", r.host.line())), "{md}");
    assert_eq!(r.csv().lines().count(), 21);
}

#[test]
fn a_bench_of_several_configurations_opens_the_device_once() {
    let r = common::run_env(
        &[
            "bench",
            "--synthetic",
            "cube:2",
            "--paths",
            "legacy-f32,legacy-i16,modern",
            "--models",
            "emission,thickness",
            "--sizes",
            "16x16,24x16",
            "--frames",
            "1",
            "--warmup",
            "0",
            "--json",
        ],
        &[("CELLPROJ_DEBUG", "1")],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report = serde_json::from_str::<serde_json::Value>(&r.stdout).unwrap();
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(
        rows.len(),
        2 * 2 * 5,
        "2 models × 2 sizes × (3 paths + ceiling + ceiling-hull)"
    );
    // Every row names the machine that measured it, beside the device.
    common::assert_host_sane(&report);
    for row in rows {
        common::assert_host_sane(row);
        common::assert_peak_sane(row);
        // Every device buffer the path took, its vertex data among them.
        let (device, data) = (row["device_bytes"].as_u64(), row["buffer_bytes"].as_u64());
        assert!(device > Some(0), "device_bytes in {row}");
        if !row["path"].as_str().unwrap().starts_with("ceiling") {
            assert!(device >= data, "device_bytes below buffer_bytes in {row}");
        }
        assert_eq!(row["host"], report["host"]);
        assert_eq!(row["device"], report["device"], "{row}");
        assert!(!row["driver"].as_str().unwrap().is_empty(), "{row}");
    }
    let opened = r.stderr.matches("debug: opened Vulkan device").count();
    assert_eq!(opened, 1, "{}", r.stderr);
    // The reference path opens none.
    let r = common::run_env(
        &[
            "render",
            "--synthetic",
            "cube:2",
            "--path",
            "reference",
            "--size",
            "8x8",
        ],
        &[("CELLPROJ_DEBUG", "1")],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    assert_eq!(r.stderr.matches("debug: opened Vulkan device").count(), 0);
}

#[test]
fn tiny_sweep_compares_with_the_reference() {
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    let base = Scene::resolve(SceneSettings {
        synthetic: Some("cube:2".into()),
        model: Some("emission".into()),
        size: Some("32x32".into()),
        view: Some([30.0, 20.0]),
        ..Default::default()
    })
    .unwrap();
    let g: Vec<sweep::Config> = sweep::grid()
        .into_iter()
        .filter(|c| {
            c.label == "legacy min 256 r32f"
                || c.label == "legacy min-texture 16"
                || c.label == "modern analytic"
                || c.label == "compute large tets in groups"
        })
        .collect();
    assert_eq!(g.len(), 4);
    // The rows so far after each configuration but the last (what `sweep
    // --out` writes while it goes on), each report extending the one before.
    let mut partial: Vec<Vec<String>> = Vec::new();
    let r = sweep::run_reporting(
        &base,
        &g,
        1,
        0,
        |_, _, _| {},
        |so_far| {
            let labels: Vec<String> = so_far.rows.iter().map(|x| x.config.clone()).collect();
            assert!(labels.starts_with(partial.last().map_or(&[][..], |l| &l[..])));
            assert!(so_far.rows.iter().any(|x| x.pareto), "a partial front");
            partial.push(labels);
        },
    )
    .unwrap();
    assert_eq!(
        partial.iter().map(|l| l.len()).collect::<Vec<_>>(),
        vec![1, 2, 3]
    );
    assert_eq!(r.rows.len(), 4);
    let json = serde_json::to_value(&r).unwrap();
    common::assert_host_sane(&json);
    for row in json["rows"].as_array().unwrap() {
        common::assert_host_sane(row);
    }
    assert!(r.markdown().contains(&format!("host: {}", r.host.line())));
    let by = |l: &str| r.rows.iter().find(|x| x.config == l).unwrap();
    assert!(
        by("modern analytic").rel_rmse < 1e-5,
        "{}",
        by("modern analytic").rel_rmse
    );
    let groups = by("compute large tets in groups");
    assert!(
        groups.rel_rmse < 1e-4 && groups.wrong_pixels == 0,
        "{}",
        groups.rel_rmse
    );
    assert!(by("legacy min-texture 16").rel_rmse > by("legacy min 256 r32f").rel_rmse);
    assert!(r.rows.iter().any(|x| x.pareto), "someone is on the front");
    assert_eq!(r.csv().lines().count(), 5);
    let d = common::tmp();
    let svg = d.path().join("p.svg");
    r.plot(&svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.contains("<svg"));
    // Every configuration is keyed on the plot, by number and label.
    for (k, c) in g.iter().enumerate() {
        assert!(
            text.contains(&format!("{} ", k + 1)) && text.contains(&c.label),
            "{}",
            c.label
        );
    }
}

#[test]
fn sorted_volume_rows_time_the_sort_as_part_of_the_frame() {
    std::env::set_var("CELLPROJ_VALIDATION", "1");
    let spec = BenchSpec {
        ceiling: false,
        ..tiny_spec(
            "sphere:6",
            vec![bp("legacy-i16"), bp("modern")],
            vec![Model::Volume, Model::Emission],
            (32, 32),
        )
    };
    // By default each frame's sort runs during the previous frame's draw (the
    // warm-up frame sorts for the first timed one); --no-sort-ahead sorts
    // each in its own frame.
    for sort_ahead in [true, false] {
        let spec = BenchSpec {
            sort_ahead,
            ..spec.clone()
        };
        let r = cellproj::bench::run(&spec, |_, _, _| {}).unwrap();
        assert_eq!(r.rows.len(), 4);
        for row in &r.rows {
            if row.model == "volume" {
                let sort = row.sort_ms_median.expect("volume rows time their sort");
                let share = row.sort_share.unwrap();
                assert!(sort > 0.0 && share > 0.0 && share < 1.0, "{row:?}");
                // tets/s counts the whole frame: the draw and the sort (the
                // order's write, and the sort or the wait for it).
                let frame_s = (row.draw_ms_median + sort) / 1e3;
                assert!((row.tets_per_s - row.tets as f64 / frame_s).abs() < 1e-6 * row.tets_per_s);
                assert_eq!(
                    row.sort_ahead_ms_median.is_some_and(|a| a > 0.0),
                    sort_ahead,
                    "{row:?}"
                );
            } else {
                assert!(
                    row.sort_ms_median.is_none() && row.sort_ahead_ms_median.is_none(),
                    "emission sorts nothing: {row:?}"
                );
            }
        }
        assert!(r.markdown().contains("sort ms (share)"));
        assert_eq!(r.markdown().contains(" ahead |"), sort_ahead);
    }
}

#[test]
fn an_interleaved_bench_measures_the_same_configurations_at_the_same_cameras() {
    // --interleave takes the frames of a scene's configurations (every model's
    // paths and ceilings) in turn; its rows are the blocked run's rows (same
    // order, same frames), each frame at the same camera: the fragment
    // counts, which depend only on the view, are equal.
    let spec = |paths: Vec<BenchPath>, models: Vec<Model>, interleave| BenchSpec {
        frames: 3,
        interleave,
        ..tiny_spec("cube:3", paths, models, (48, 40))
    };
    // The compute path's frame (its passes); emission and sorted volume in
    // one interleaved group (the sort in the frame).
    for (paths, models) in [
        (
            vec![bp("legacy-i16"), bp("modern"), bp("compute")],
            vec![Model::Emission],
        ),
        (
            vec![bp("legacy-i16"), bp("modern")],
            vec![Model::Emission, Model::Volume],
        ),
    ] {
        let blocked =
            cellproj::bench::run(&spec(paths.clone(), models.clone(), false), |_, _, _| {})
                .unwrap();
        let mut calls = 0;
        let inter = cellproj::bench::run(&spec(paths.clone(), models.clone(), true), |_, _, _| {
            calls += 1
        })
        .unwrap();
        assert_eq!(calls, 1, "one progress step per scene, size and memory");
        let key = |r: &cellproj::bench::BenchRow| (r.path.clone(), r.model.clone(), r.frames);
        let keys: Vec<_> = inter.rows.iter().map(key).collect();
        assert_eq!(blocked.rows.iter().map(key).collect::<Vec<_>>(), keys);
        // Each path, the ceiling, and ceiling-hull (modern draws hulls).
        assert_eq!(keys.len(), models.len() * (paths.len() + 2), "{keys:?}");
        for (a, b) in blocked.rows.iter().zip(&inter.rows) {
            assert_eq!(
                a.fragments_per_tet, b.fragments_per_tet,
                "{} {}",
                a.path, a.model
            );
            assert!(b.fragments_per_tet.is_some_and(|f| f > 0.0), "{b:?}");
            assert!(b.draw_ms_median > 0.0 && b.of_ceiling.is_some(), "{b:?}");
            assert_eq!(a.sort_ms_median.is_some(), b.sort_ms_median.is_some());
            if b.model == "volume" {
                assert!(b.sort_ms_median.is_some(), "{b:?}");
            }
        }
        assert_eq!(
            inter
                .rows
                .iter()
                .filter(|r| r.of_ceiling == Some(1.0))
                .count(),
            models.len(),
            "a ceiling per model"
        );
    }
}

#[test]
fn a_bench_without_a_legacy_path_still_measures_the_ceiling() {
    // The ceiling draws a legacy path's triangles: without one among the
    // paths, legacy-i16 is built for the ceiling alone (its row says so, and
    // no legacy row appears), blocked and interleaved alike, at the same
    // cameras (equal fragment counts). With a legacy path, no such note;
    // --no-ceiling, no ceiling.
    let added =
        |r: &cellproj::bench::BenchRow| r.note.as_deref() == Some(cellproj::bench::CEILING_ADDED);
    let mut ceilings = Vec::new();
    for interleave in [false, true] {
        let spec = |paths: Vec<BenchPath>, ceiling| BenchSpec {
            interleave,
            ceiling,
            ..tiny_spec("cube:2", paths, vec![Model::Emission], (24, 24))
        };
        let without =
            cellproj::bench::run(&spec(vec![bp("modern"), bp("compute")], true), |_, _, _| {})
                .unwrap();
        let paths: Vec<&str> = without.rows.iter().map(|r| r.path.as_str()).collect();
        assert_eq!(
            paths,
            ["modern", "compute", "ceiling-hull", "ceiling"],
            "{interleave}"
        );
        assert!(without.rows.iter().all(|r| r.of_ceiling.is_some()));
        assert!(added(&without.rows[3]) && without.rows[3].of_ceiling == Some(1.0));
        assert!((0..3).all(|i| !added(&without.rows[i])));
        ceilings.push(without.rows[3].fragments_per_tet);
        let with = cellproj::bench::run(
            &spec(vec![bp("modern"), bp("legacy-i16")], true),
            |_, _, _| {},
        )
        .unwrap();
        assert_eq!(
            with.rows.len(),
            4,
            "modern, legacy-i16, the ceiling, ceiling-hull"
        );
        assert!(with
            .rows
            .iter()
            .all(|r| r.of_ceiling.is_some() && !added(r)));
        let not_asked =
            cellproj::bench::run(&spec(vec![bp("modern")], false), |_, _, _| {}).unwrap();
        assert_eq!(not_asked.rows.len(), 1);
        assert!(not_asked.rows[0].of_ceiling.is_none());
    }
    assert_eq!(ceilings[0], ceilings[1], "the same cameras in both orders");
    assert!(ceilings[0].is_some_and(|f| f > 0.0));
}

#[test]
fn a_modern_only_knob_leaves_the_added_ceiling_alone() {
    // --integration is the modern and compute paths' (the legacy path refuses
    // it); the ceiling legacy-i16 draws for them has a constant fragment, so
    // it is measured, not refused.
    let args = "--paths modern,compute --sizes 16x16 --frames 1 --warmup 0 --integration analytic";
    let (v, _) = bench_json("cube:2", &args.split(' ').collect::<Vec<_>>());
    let rows = v["rows"].as_array().unwrap();
    let paths: Vec<&str> = rows.iter().map(|r| r["path"].as_str().unwrap()).collect();
    assert_eq!(paths, ["modern", "compute", "ceiling-hull", "ceiling"]);
    assert!(rows
        .iter()
        .all(|r| r["error"].is_null() && r["of_ceiling"].is_number()));
}

#[test]
fn a_long_bench_reports_its_rows_as_it_goes() {
    // run_reporting hands over the rows measured so far after each group (a
    // scene's paths and ceiling at one size), blocked and interleaved alike:
    // what `bench --out` writes while the run goes on, so a run stopped early
    // keeps them. Each partial report extends the last; the last is the result.
    for interleave in [false, true] {
        let mut spec = BenchSpec {
            interleave,
            sizes: vec![(16, 16), (24, 16)],
            ..tiny_spec(
                "cube:2",
                vec![bp("legacy-i16"), bp("modern")],
                vec![Model::Emission],
                (16, 16),
            )
        };
        spec.scenes.push(spec.scenes[0].clone());
        let mut seen: Vec<usize> = Vec::new();
        let mut last = Vec::new();
        let r = cellproj::bench::run_reporting(
            &spec,
            |_, _, _| {},
            |so_far| {
                assert!(
                    !so_far.device.is_empty(),
                    "the device is named in a partial report"
                );
                let keys: Vec<_> = so_far
                    .rows
                    .iter()
                    .map(|x| (x.path.clone(), x.size))
                    .collect();
                assert!(
                    keys.starts_with(&last),
                    "a partial report extends the one before"
                );
                last = keys;
                seen.push(so_far.rows.len());
            },
        )
        .unwrap();
        // 2 scenes × 2 sizes, 4 rows each (two paths and both ceilings).
        assert_eq!(seen, vec![4, 8, 12, 16], "interleave {interleave}");
        assert_eq!(r.rows.len(), 16);
        let final_keys: Vec<_> = r.rows.iter().map(|x| (x.path.clone(), x.size)).collect();
        assert_eq!(final_keys, last);
    }
}

/// `bench --synthetic SCENE ARGS… --json` (validation on), which must succeed: its
/// report, and what it printed on stderr (the Markdown table).
fn bench_json(scene: &str, args: &[&str]) -> (serde_json::Value, String) {
    let mut all = vec!["bench", "--synthetic", scene];
    all.extend_from_slice(args);
    all.push("--json");
    let r = common::run(&all);
    assert_eq!(r.code, 0, "{}", r.stderr);
    (serde_json::from_str(&r.stdout).unwrap(), r.stderr)
}

#[test]
fn repeated_runs_give_each_ratio_an_interval_about_its_median() {
    let (report, md) = bench_json(
        "cube:2",
        &[
            "--paths",
            "legacy-i16,modern",
            "--models",
            "emission,volume",
            "--sizes",
            "24x24",
            "--frames",
            "2",
            "--warmup",
            "0",
            "--repeat",
            "3",
        ],
    );
    let rows = report["rows"].as_array().unwrap();
    // 2 models × (2 paths + both ceilings): one row each, however many repetitions.
    assert_eq!(rows.len(), 8, "{md}");
    let num = |row: &serde_json::Value, k: &str| row[k].as_f64();
    for row in rows {
        assert_eq!(row["repeats"], 3, "{row}");
        assert_eq!(row["frames"], 6, "2 frames × 3 repetitions: {row}");
        let (x, lo, hi) = (
            num(row, "of_ceiling").unwrap(),
            num(row, "of_ceiling_lo").unwrap(),
            num(row, "of_ceiling_hi").unwrap(),
        );
        assert!(lo <= x && x <= hi && lo > 0.0, "{row}");
        // Three values: the interval is their range, which holds the median with 75%.
        assert_eq!(num(row, "interval_coverage"), Some(0.75), "{row}");
        if row["model"] == "volume" {
            let (x, lo, hi) = (
                num(row, "of_emission").expect("of_emission on sorted volume"),
                num(row, "of_emission_lo").unwrap(),
                num(row, "of_emission_hi").unwrap(),
            );
            assert!(lo <= x && x <= hi && x > 0.0, "{row}");
        } else {
            assert!(row["of_emission"].is_null(), "{row}");
        }
    }
    assert!(md.contains("of emission"), "{md}");
    for value in ["0", "-1", "x", "1001"] {
        let r = common::run(&["bench", "--synthetic", "cube:2", "--repeat", value]);
        common::assert_refused(&r, "--repeat", value);
    }
}

#[test]
fn the_breakdown_splits_each_draw_into_geometry_and_the_rest() {
    let bench = |extra: &[&str]| {
        let mut args = vec![
            "--paths",
            "legacy-i16,modern,compute",
            "--sizes",
            "64x48",
            "--frames",
            "3",
            "--warmup",
            "1",
        ];
        args.extend_from_slice(extra);
        bench_json("cube:3", &args)
    };
    let (report, md) = bench(&["--breakdown"]);
    assert!(
        report["breakdown"]
            .as_str()
            .unwrap()
            .contains("one-pixel scissor"),
        "{report}"
    );
    assert!(md.contains("breakdown: geometry_ms"), "{md}");
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5, "3 paths, the ceiling and ceiling-hull");
    for row in rows {
        let f = |k: &str| row[k].as_f64().unwrap_or_else(|| panic!("{k} in {row}"));
        let (draw, geometry, fragment) = (f("draw_ms_median"), f("geometry_ms"), f("fragment_ms"));
        assert!(geometry > 0.0 && geometry.is_finite(), "{row}");
        // The parts add up to the draw, the rest never negative: a geometry timed
        // above a sub-millisecond draw (noise) leaves no rest.
        assert!(
            fragment >= 0.0 && (geometry + fragment - draw.max(geometry)).abs() <= 1e-9 * draw,
            "{geometry} + {fragment} against {draw}: {row}"
        );
        let tets = f("tets");
        let (vertices, primitives) = (f("vertex_invocations"), f("primitives"));
        match row["path"].as_str().unwrap() {
            // Twelve vertices and four triangles per tet; the hull's strip of four
            // corners (two triangles).
            "legacy-i16" | "ceiling" => {
                assert_eq!((vertices, primitives), (12.0 * tets, 4.0 * tets), "{row}")
            }
            "modern" | "ceiling-hull" => assert_eq!(primitives, 2.0 * tets, "{row}"),
            // Every tet of cube:3 at 64×48 is small enough for compute: nothing rasterized.
            "compute" => assert_eq!((vertices, primitives), (0.0, 0.0), "{row}"),
            p => panic!("{p}"),
        }
    }
    // Where the split lies: at 8×8 a draw is next to all geometry; at 256² the
    // legacy path's 162 large tets spend most of their draw on their pixels, and
    // the small frame's geometry share is larger than the large one's.
    let mut shares = Vec::new();
    for (size, geometry_most) in [("8x8", true), ("256x256", false)] {
        let (v, _) = bench_json(
            "cube:3",
            &[
                "--paths",
                "legacy-i16",
                "--no-ceiling",
                "--sizes",
                size,
                "--frames",
                "5",
                "--warmup",
                "1",
                "--breakdown",
            ],
        );
        let row = &v["rows"][0];
        let (g, f) = (
            row["geometry_ms"].as_f64().unwrap(),
            row["fragment_ms"].as_f64().unwrap(),
        );
        if geometry_most {
            assert!(g >= 0.3 * (g + f), "{size}: {row}");
        } else {
            assert!(f > g, "{size}: {row}");
        }
        shares.push((g / (g + f).max(1e-9), row.clone()));
    }
    assert!(shares[0].0 > shares[1].0, "{shares:?}");
    // Without --breakdown: the device's counts, no split.
    let (report, _) = bench(&[]);
    for row in report["rows"].as_array().unwrap() {
        assert!(
            row["geometry_ms"].is_null() && row["fragment_ms"].is_null(),
            "{row}"
        );
        assert!(row["primitives"].as_f64().unwrap() >= 0.0, "{row}");
    }
    assert!(report.get("breakdown").is_none());
    let r = common::run(&["bench", "--synthetic", "cube:2", "--breakdown=1"]);
    common::assert_refused(&r, "--breakdown", "--breakdown=1");
}

#[test]
fn covered_pixels_are_counted_apart_from_the_devices_lanes() {
    let (report, _) = bench_json(
        "cube:4",
        &[
            "--paths",
            "legacy-i16,modern,compute",
            "--sizes",
            "96x80",
            "--frames",
            "2",
            "--warmup",
            "0",
        ],
    );
    let rows = report["rows"].as_array().unwrap();
    let covered = rows[0]["covered_px_per_tet"]
        .as_f64()
        .expect("covered_px_per_tet");
    assert!(covered > 1.0, "{covered}");
    for row in rows {
        // One scene, one size, the same cameras: one count for every row.
        assert_eq!(row["covered_px_per_tet"].as_f64(), Some(covered), "{row}");
        let lanes = row["fragments_per_tet"].as_f64().unwrap();
        match row["path"].as_str().unwrap() {
            // The compute pass counts the pixels it visits in each footprint's rows
            // (with a rounding margin): the same pixels within a few per cent.
            "compute" => assert!(
                (lanes - covered).abs() <= 0.1 * covered,
                "{lanes} visited against {covered} covered"
            ),
            // lavapipe counts 16 per 4×4 block a triangle touches: never fewer
            // than the pixels covered.
            _ => assert!(
                lanes >= covered,
                "{lanes} invocations against {covered}: {row}"
            ),
        }
    }
}

#[test]
fn bound_probes_run_on_request_and_never_by_default() {
    let names = [
        "probe-hull-constant",
        "probe-hull-table",
        "probe-legacy-3d",
        "probe-compute-no-table",
    ];
    let (report, _) = bench_json(
        "cube:2",
        &[
            "--paths",
            &names.join(","),
            "--models",
            "emission,absorption",
            "--sizes",
            "32x32",
            "--frames",
            "1",
            "--warmup",
            "0",
        ],
    );
    let rows = report["rows"].as_array().unwrap();
    // 2 models × (4 probes + the ceiling + ceiling-hull), each measured.
    assert_eq!(rows.len(), 12);
    for row in rows {
        assert!(row["error"].is_null(), "{row}");
        assert!(row["tets_per_s"].as_f64().unwrap() > 0.0, "{row}");
        let path = row["path"].as_str().unwrap();
        assert_eq!(row["probe"], path.starts_with("probe-"), "{row}");
        if path.starts_with("probe-hull") || path == "probe-compute-no-table" {
            assert!(row["of_ceiling_hull"].as_f64().is_some(), "{row}");
        }
    }
    // Listed by --help, absent from the default set and the sweep's grid.
    let help = common::run(&["bench", "--help"]);
    for n in names {
        assert!(help.stdout.contains(n), "{n} in bench --help");
    }
    let (report, _) = bench_json(
        "cube:2",
        &["--sizes", "16x16", "--frames", "1", "--warmup", "0"],
    );
    for row in report["rows"].as_array().unwrap() {
        assert_eq!(row["probe"], false, "{row}");
    }
    assert!(sweep::grid().iter().all(|c| !c.flags().contains("probe")));
    // A probe of a table the model does not have, and a name that is none.
    let r = common::run(&[
        "bench",
        "--synthetic",
        "cube:2",
        "--paths",
        "probe-hull-table",
        "--models",
        "thickness",
    ]);
    common::assert_refused(
        &r,
        "probe-hull-table leaves out the table fetch",
        "thickness",
    );
    let r = common::run(&["bench", "--synthetic", "cube:2", "--paths", "probe-nothing"]);
    common::assert_refused(&r, "--paths", "probe-nothing");
}

#[test]
fn the_peer_runs_beside_our_paths_and_lights_pixels() {
    // VTK's projected tetrahedra (tools/setup.sh installs VTK into the virtual
    // environment the program looks for): its row is measured, says how many pixels
    // it lit, and every row of ours states its multiple of the peer's rate.
    // On its own, then with its frames in turn with the paths' (--interleave).
    for (extra, says) in [
        (None, "its frames in a block of their own"),
        (Some("--interleave"), "its frames in turn with the paths'"),
    ] {
        let mut args = vec![
            "--models",
            "volume",
            "--paths",
            "modern",
            "--no-ceiling",
            "--sizes",
            "48x48",
            "--frames",
            "2",
            "--warmup",
            "0",
            "--peer",
            "vtk",
        ];
        args.extend(extra);
        let (report, md) = bench_json("cube:4", &args);
        let rows = report["rows"].as_array().unwrap();
        let peer = rows
            .iter()
            .find(|r| r["path"] == "vtk-pt")
            .unwrap_or_else(|| panic!("a peer row: {md}"));
        assert!(
            peer["error"].is_null(),
            "the peer must run (tools/setup.sh installs VTK): {peer}"
        );
        assert!(peer["tets_per_s"].as_f64().unwrap() > 0.0, "{peer}");
        assert_eq!(peer["of_peer"].as_f64(), Some(1.0), "{peer}");
        let note = peer["note"].as_str().unwrap();
        let lit: u64 = note
            .split(" pixels lit")
            .next()
            .and_then(|s| s.rsplit(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("lit pixels in the note: {note}"));
        assert!(lit > 0 && lit <= 48 * 48, "{note}");
        assert!(note.contains("density 1, no multisampling"), "{note}");
        let ours = rows.iter().find(|r| r["path"] == "modern").unwrap();
        assert!(ours["of_peer"].as_f64().is_some_and(|x| x > 0.0), "{ours}");
        assert!(note.contains(says), "{note}");
    }
    // A transparent map: VTK draws nothing, and its row is an error, not a rate.
    let (report, _) = bench_json(
        "cube:4",
        &[
            "--models",
            "volume",
            "--paths",
            "modern",
            "--no-ceiling",
            "--sizes",
            "32x32",
            "--frames",
            "1",
            "--warmup",
            "0",
            "--peer",
            "vtk",
            "--tf",
            "0,1,1,1,0;6,1,1,1,0",
        ],
    );
    let peer = report["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["path"] == "vtk-pt")
        .unwrap()
        .clone();
    assert!(
        peer["error"]
            .as_str()
            .is_some_and(|e| e.contains("VTK drew nothing")),
        "{peer}"
    );
    assert!(report["rows"][0]["of_peer"].is_null());
}

#[test]
fn max_cells_bounds_the_scaling_series() {
    // cube:12 (10,368 cells) and cube:16 (24,576) are at most 30,000; cube:24 is not.
    let r = common::run(&[
        "bench",
        "--scaling",
        "--max-cells",
        "30000",
        "--paths",
        "compute",
        "--no-ceiling",
        "--sizes",
        "16x16",
        "--frames",
        "1",
        "--warmup",
        "0",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let report: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let scenes: Vec<&str> = report["rows"]
        .as_array()
        .unwrap()
        .iter()
        .map(|row| row["scene"].as_str().unwrap())
        .collect();
    assert_eq!(
        scenes,
        ["synthetic cube:12", "synthetic cube:16"],
        "{scenes:?}"
    );
    for (args, says) in [
        (vec!["--scaling", "--max-cells", "100"], "--max-cells 100"),
        (vec!["--max-cells", "30000"], "--max-cells"),
        (vec!["--scaling", "--max-cells", "x"], "--max-cells"),
        (vec!["--scaling", "--max-cells", "-5"], "--max-cells"),
    ] {
        let mut a = vec!["bench", "--paths", "compute"];
        a.extend(args.iter());
        common::assert_refused(&common::run(&a), says, &format!("{args:?}"));
    }
}

#[test]
fn a_peer_that_dies_between_frames_is_its_rows_error_not_the_runs() {
    // A stand-in for Python that starts, draws its warm-up frame and one more,
    // then exits: in either order the paths are measured and the peer's row says
    // why it has no rate, from the script's error output.
    let d = common::tmp();
    let fake = d.path().join("python");
    std::fs::write(
        &fake,
        "#!/bin/sh\necho '{\"ready\": true}'\nread a; echo '{\"ms\": 5.0}'\nread b; echo '{\"ms\": 5.0}'\necho 'stand-in peer: gone after two frames' >&2\nexit 3\n",
    )
    .unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    for order in [None, Some("--interleave")] {
        let mut args = vec![
            "bench",
            "--synthetic",
            "cube:4",
            "--models",
            "volume",
            "--paths",
            "modern",
            "--no-ceiling",
            "--sizes",
            "24x24",
            "--frames",
            "3",
            "--warmup",
            "0",
            "--peer",
            "vtk",
            "--json",
        ];
        args.extend(order);
        let r = common::run_env(&args, &[("CELLPROJ_PYTHON", fake.to_str().unwrap())]);
        assert_eq!(r.code, 0, "{order:?}: {}", r.stderr);
        let report: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
        let rows = report["rows"].as_array().unwrap();
        let ours = rows.iter().find(|r| r["path"] == "modern").unwrap();
        assert!(
            ours["tets_per_s"].as_f64().is_some_and(|x| x > 0.0),
            "{ours}"
        );
        let peer = rows.iter().find(|r| r["path"] == "vtk-pt").unwrap();
        let error = peer["error"]
            .as_str()
            .unwrap_or_else(|| panic!("{order:?}: {peer}"));
        assert!(
            error.contains("gone after two frames"),
            "{order:?}: {error}"
        );
    }
}
