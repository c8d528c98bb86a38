//! Sort-last rendering over MPI (issue 33): `mpirun -np K cellproj render …`
//! against the one-process render, on every model, for K = 1, 2, 3, 4 and 7;
//! orthographic and perspective from inside the mesh; a non-convex mesh; more
//! ranks than cells; and a failure on one rank ending every rank.
//!
//! Built only with `--features mpi` (the README's test command runs it so);
//! every run is bounded by `timeout`, so a hang fails the test instead of the
//! suite.
#![cfg(feature = "mpi")]

mod common;
use cellproj::image::Image;
use common::rel_rmse_rgb as rel_rmse;
use common::Run;
use std::path::Path;
use std::process::Command;

/// `mpirun -np k cellproj ARGS` (as root where CI runs, oversubscribed: more
/// ranks than cores), validation on.
fn mpirun(k: usize, args: &[&str]) -> Run {
    mpirun_mpmd(&[(k, vec![], args.to_vec())])
}

/// One program of an MPI world: its rank count, extra environment, arguments.
type Part<'a> = (usize, Vec<(&'a str, &'a str)>, Vec<&'a str>);

/// Several programs in one MPI world (`A : B`).
fn mpirun_mpmd(parts: &[Part]) -> Run {
    let mut cmd = Command::new("timeout");
    cmd.args(["300", "mpirun", "--allow-run-as-root", "--oversubscribe"]);
    cmd.args(["-x", "CELLPROJ_VALIDATION=1"]);
    for (i, (k, env, args)) in parts.iter().enumerate() {
        if i > 0 {
            cmd.arg(":");
        }
        cmd.args(["-np", &k.to_string()]);
        for (key, value) in env {
            cmd.args(["-x", &format!("{key}={value}")]);
        }
        cmd.arg(common::bin()).args(args);
    }
    let out = cmd.output().expect("run mpirun");
    let r = Run {
        code: out.status.code().unwrap_or(-1),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    };
    assert_ne!(r.code, 124, "mpirun timed out (a hang): {}", r.stderr);
    r
}

/// The one-process image of `args` and its K-rank image; asserts the K-rank
/// run's JSON (GUIDE §7) and that the image is not blank.
fn both(k: usize, args: &[&str], dir: &Path, tag: &str) -> (Image, Image) {
    let one = dir.join(format!("{tag}-one.npy"));
    let many = dir.join(format!("{tag}-{k}.npy"));
    let r = common::run(&[args, &["--raw", one.to_str().unwrap()]].concat());
    assert_eq!(r.code, 0, "{tag}: one process: {}", r.stderr);
    let r = mpirun(
        k,
        &[args, &["--raw", many.to_str().unwrap(), "--json"]].concat(),
    );
    assert_eq!(r.code, 0, "{tag}: {k} ranks: {}", r.stderr);
    let v: serde_json::Value = serde_json::from_str(&r.stdout)
        .unwrap_or_else(|e| panic!("{tag}: one JSON object from rank 0 ({e}): {}", r.stdout));
    assert_eq!(v["ranks"].as_u64(), Some(k as u64), "{v}");
    let draws = v["rank_draw_ms"].as_array().expect("rank_draw_ms");
    assert_eq!(draws.len(), k, "{v}");
    assert!(v["composite_ms"].as_f64().unwrap() >= 0.0, "{v}");
    let size = v["size"][0].as_u64().unwrap() * v["size"][1].as_u64().unwrap();
    assert_eq!(
        v["composite_bytes"].as_u64(),
        Some((k as u64 - 1) * size * 16),
        "{v}"
    );
    let (a, b) = (
        Image::read_raw(&many).unwrap(),
        Image::read_raw(&one).unwrap(),
    );
    assert!(
        b.data.iter().any(|p| p[3] > 0.0),
        "{tag}: a blank image tests nothing"
    );
    (a, b)
}

/// The K-rank image of `args` against the one-process image ([`both`]): its
/// relative RMSE, printed as `what`'s and held below `bar`.
fn like_one_process(k: usize, args: &[&str], dir: &Path, what: &str, bar: f64) {
    let tag: String = what
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let (many, one) = both(k, args, dir, &tag);
    let e = rel_rmse(&many, &one);
    eprintln!("{what}, {k} ranks: rel RMSE {e:.2e} of one process");
    assert!(e < bar, "{what}, {k} ranks: rel RMSE {e} of one process");
}

/// A perspective render of sorted volume on cube:8 at `size`, from `eye`
/// towards `target` with `up`.
fn perspective<'a>(
    path: &'a str,
    [eye, target, up]: [&'a str; 3],
    fov: &'a str,
    size: &'a str,
) -> Vec<&'a str> {
    vec![
        "render",
        "--synthetic",
        "cube:8",
        "--path",
        path,
        "--model",
        "volume",
        "--density",
        "5",
        "--size",
        size,
        "--eye",
        eye,
        "--target",
        target,
        "--up",
        up,
        "--fov",
        fov,
    ]
}

fn scene<'a>(mesh: &'a str, path: &'a str, model: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec![
        "render",
        "--synthetic",
        mesh,
        "--path",
        path,
        "--model",
        model,
    ];
    v.extend_from_slice(&["--size", "40x40", "--view", "30,20"]);
    v.extend_from_slice(extra);
    v
}

/// Every model on the exact reference: K ranks give the one-process image to
/// within the summation order (1e-5), cut cells and all.
#[test]
fn every_model_composites_to_the_one_process_image() {
    let dir = common::tmp();
    for model in cellproj::optics::MODELS.iter().map(|m| m.name) {
        let extra: &[&str] = if model == "iso" {
            &["--iso", "0.3"]
        } else {
            &["--density", "4"]
        };
        let args = scene("sphere:6", "reference", model, extra);
        like_one_process(3, &args, dir.path(), &format!("reference {model}"), 1e-5);
    }
}

/// K = 1, 2, 3, 4 and 7 on the modern path: emission (whole cells to each
/// brick) within 1e-5 of one process; sorted volume (cells cut, the ranks
/// composited front to back) within 1e-4 of one process and within the
/// modern path's bar against the reference.
#[test]
fn any_number_of_ranks_gives_the_one_process_image() {
    let dir = common::tmp();
    let reference = dir.path().join("reference.npy");
    let vol = scene("sphere:8", "modern", "volume", &["--density", "6"]);
    let mut exact = vol.clone();
    exact[4] = "reference";
    let r = common::run(&[&exact[..], &["--raw", reference.to_str().unwrap()]].concat());
    assert_eq!(r.code, 0, "{}", r.stderr);
    let reference = Image::read_raw(&reference).unwrap();
    for k in [1, 2, 3, 4, 7] {
        let emission = scene("sphere:8", "modern", "emission", &[]);
        like_one_process(k, &emission, dir.path(), "modern emission", 1e-5);
        let (many, one) = both(k, &vol, dir.path(), "volume");
        let (e, r) = (rel_rmse(&many, &one), rel_rmse(&many, &reference));
        eprintln!("modern volume, {k} ranks: {e:.2e} of one process, {r:.2e} of the reference");
        assert!(e < 1e-4, "volume, {k} ranks: rel RMSE {e} of one process");
        assert!(r < 1e-3, "volume, {k} ranks: rel RMSE {r} of the reference");
    }
}

/// Perspective from inside the mesh: the eye in a brick, bricks beside and
/// behind it; the ranks still composite front to back (modern and the
/// reference; the legacy path is orthographic only).
#[test]
fn perspective_from_inside_a_brick() {
    let dir = common::tmp();
    for path in ["modern", "reference"] {
        let args = perspective(
            path,
            ["0.45,0.52,0.4", "0.9,0.6,0.95", "0,1,0"],
            "70",
            "40x40",
        );
        for k in [2, 4, 7] {
            like_one_process(
                k,
                &args,
                dir.path(),
                &format!("{path} volume from inside"),
                1e-4,
            );
        }
    }
}

/// A brick wholly behind the eye: two bricks of cube:8 split at a mid plane,
/// the eye just past it looking away along each axis in turn (so along the
/// split's axis, whichever the tree chose, the other brick is all behind the
/// eye) — it draws nothing and composites as the empty image.
#[test]
fn a_brick_wholly_behind_the_eye_adds_nothing() {
    let dir = common::tmp();
    for (eye, target) in [
        ("0.55,0.5,0.5", "1.5,0.5,0.5"),
        ("0.5,0.55,0.5", "0.5,1.5,0.5"),
        ("0.5,0.5,0.55", "0.5,0.5,1.5"),
    ] {
        let up = if eye.starts_with("0.5,0.55") {
            "0,0,1"
        } else {
            "0,1,0"
        };
        let args = perspective("modern", [eye, target, up], "60", "32x32");
        let what = format!("eye {eye} looking away from a brick");
        like_one_process(2, &args, dir.path(), &what, 1e-4);
    }
}

/// A non-convex mesh (the heat sink's fins): its bricks are not convex
/// either, and each rank's MPVO orders its own brick's gaps far to near.
#[test]
fn a_non_convex_mesh_composites_in_brick_order() {
    let dir = common::tmp();
    let args = scene("heatsink:8", "modern", "volume", &["--density", "6"]);
    for k in [2, 3] {
        like_one_process(k, &args, dir.path(), "heatsink volume", 1e-4);
    }
}

/// More ranks than cells: a one-cell mesh on three ranks and cube:1's six
/// cells on seven; ranks without cells are idle and the image is whole.
#[test]
fn more_ranks_than_cells_leave_ranks_idle() {
    let dir = common::tmp();
    let pts = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    let one = common::write(
        dir.path(),
        "one.vtk",
        common::ascii_vtk_tets(&pts, &[[0, 1, 2, 3]], &common::lin(&pts)),
    );
    let args = [
        "render",
        "--mesh",
        one.to_str().unwrap(),
        "--path",
        "modern",
        "--model",
        "emission",
        "--size",
        "32x32",
    ];
    like_one_process(3, &args, dir.path(), "one cell", 1e-5);
    let args = scene("cube:1", "modern", "emission", &[]);
    like_one_process(7, &args, dir.path(), "cube:1 emission", 1e-5);
    // Sorted volume cuts cube:1's six cells into slivers for seven bricks:
    // each sliver's segment is looked up in the table on its own, so the
    // image is held to the modern path's bar against the exact one.
    let args = scene("cube:1", "modern", "volume", &[]);
    let (many, _) = both(7, &args, dir.path(), "volume");
    let mut exact = args.clone();
    exact[4] = "reference";
    let (_, reference) = both(1, &exact, dir.path(), "volume-reference");
    let e = rel_rmse(&many, &reference);
    eprintln!("cube:1 volume on 7 ranks: {e:.2e} of the reference");
    assert!(
        e < 1e-3,
        "cube:1 volume on 7 ranks: rel RMSE {e} of the reference"
    );
}

/// A failure ends every rank, never a hang: an unreadable mesh and a bad
/// flag (every rank), and a memory limit and a missing device that only rank
/// 1 runs into; rank 0 prints the message once and every rank exits 2, as one
/// process would.
#[test]
fn a_failure_on_any_rank_ends_every_rank() {
    let r = mpirun(
        3,
        &[
            "render",
            "--mesh",
            "/nonexistent/mesh.vtk",
            "--size",
            "16x16",
        ],
    );
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(
        r.stderr.matches("/nonexistent/mesh.vtk").count(),
        1,
        "{}",
        r.stderr
    );
    // Only `render` and `bench` run across the ranks: the other commands are
    // refused once, not run K times over.
    let r = mpirun(3, &["info", "--synthetic", "cube:2"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(
        r.stderr
            .matches("only `cellproj render` and `cellproj bench`")
            .count(),
        1,
        "once: {}",
        r.stderr
    );
    // An argument error before MPI is up: rank 0 prints it before any rank
    // exits (mpirun ends the job at the first failing rank).
    let r = mpirun(3, &["render", "--bogus-flag"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(
        r.stderr.matches("'--bogus-flag'").count(),
        1,
        "once: {}",
        r.stderr
    );
    let r = mpirun(2, &["render", "--synthetic", "cube:2", "--model", "bogus"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(r.stderr.matches("bogus").count(), 1, "once: {}", r.stderr);
    // Rank 1 alone may hold 1 KB of device memory: its brick is refused.
    let args = vec![
        "render",
        "--synthetic",
        "cube:4",
        "--path",
        "modern",
        "--size",
        "16x16",
    ];
    let r = mpirun_mpmd(&[
        (1, vec![], args.clone()),
        (1, vec![("CELLPROJ_LIMITS", "heap=1024")], args),
    ]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(
        r.stderr.contains("rank 1 of 2"),
        "names the rank: {}",
        r.stderr
    );
    assert!(
        r.stderr.contains("heap") || r.stderr.contains("memory"),
        "{}",
        r.stderr
    );
    // Rank 1 alone has no device to draw on: its failure ends both ranks.
    let args = vec!["render", "--synthetic", "cube:4", "--size", "16x16"];
    let no_device = [&args[..], &["--device", "nosuchgpu"]].concat();
    let r = mpirun_mpmd(&[(1, vec![], args), (1, vec![], no_device)]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert!(r.stderr.contains("rank 1 of 2"), "{}", r.stderr);
    assert_eq!(
        r.stderr.matches("nosuchgpu").count(),
        1,
        "once: {}",
        r.stderr
    );
}

/// The two composites (CELLPROJ_COMPOSITE, docs/distributed.md) give the same
/// image to within the grouping of the float operations (MPI picks it), an
/// image whose pixels the ranks do not divide evenly included, and report
/// their own bytes; a bad value fails every rank with exit 2, once.
#[test]
fn reduce_scatter_composites_as_reduce_does() {
    let dir = common::tmp();
    for (k, model) in [(3, "volume"), (4, "emission")] {
        let mut images = Vec::new();
        for strategy in ["reduce", "reduce-scatter"] {
            let out = dir.path().join(format!("{model}-{strategy}.npy"));
            let mut args = scene("sphere:6", "modern", model, &[]);
            let at = args.iter().position(|&a| a == "--size").unwrap();
            args[at + 1] = "50x37";
            args.extend_from_slice(&["--raw", out.to_str().unwrap(), "--json"]);
            let r = mpirun_mpmd(&[(k, vec![("CELLPROJ_COMPOSITE", strategy)], args)]);
            assert_eq!(r.code, 0, "{strategy}: {}", r.stderr);
            let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
            let (k, image) = (k as u64, 50 * 37 * 16);
            let bytes = if strategy == "reduce" {
                (k - 1) * image
            } else {
                let block = 16 * (50u64 * 37).div_ceil(k);
                (k - 1) * block * k + (k - 1) * block
            };
            assert_eq!(
                v["composite_bytes"].as_u64(),
                Some(bytes),
                "{strategy}: {v}"
            );
            images.push(Image::read_raw(&out).unwrap());
        }
        let e = rel_rmse(&images[1], &images[0]);
        assert!(e < 1e-6, "{model}: the two composites differ by {e}");
    }
    for bad in ["bogus", "", "REDUCE"] {
        let args = vec!["render", "--synthetic", "cube:2", "--size", "8x8"];
        let r = mpirun_mpmd(&[(2, vec![("CELLPROJ_COMPOSITE", bad)], args)]);
        assert_eq!(r.code, 2, "{bad:?}: {}", r.stderr);
        assert_eq!(
            r.stderr.matches("CELLPROJ_COMPOSITE").count(),
            1,
            "{bad:?}: {}",
            r.stderr
        );
    }
}

/// A partitioned mesh (a `.pvtu` of three pieces): each rank reads its share
/// of the pieces and the cells move to their bricks by all-to-all, so no rank
/// holds the whole mesh; K = 2, 3 and 5 (two ranks without a piece) give the
/// one-process image of the same mesh in one `.vtu`. A missing piece fails
/// every rank once, naming it.
#[test]
fn a_partitioned_mesh_is_read_a_share_of_pieces_a_rank() {
    let dir = common::tmp();
    let cube = cellproj::synth::build("cube:6").unwrap();
    let pts: Vec<[f64; 3]> = cube.points.iter().map(|p| p.to_array()).collect();
    let (whole, pvtu) = common::pvtu_pieces(dir.path(), &pts, &cube.tets, 3);
    let (whole, pvtu) = (whole.to_str().unwrap(), pvtu.to_str().unwrap());
    let tail = [
        "--scalar",
        "lin",
        "--size",
        "40x40",
        "--view",
        "30,20",
        "--density",
        "2",
    ];
    for (model, bar) in [("emission", 1e-5), ("volume", 1e-4)] {
        let one = dir.path().join(format!("{model}-whole.npy"));
        let mut args = vec![
            "render", "--mesh", whole, "--path", "modern", "--model", model,
        ];
        args.extend_from_slice(&tail);
        let r = common::run(&[&args[..], &["--raw", one.to_str().unwrap()]].concat());
        assert_eq!(r.code, 0, "{}", r.stderr);
        let one = Image::read_raw(&one).unwrap();
        assert!(
            one.data.iter().any(|p| p[3] > 0.0),
            "a blank image tests nothing"
        );
        args[2] = pvtu;
        for k in [2, 3, 5] {
            let out = dir.path().join(format!("{model}-{k}.npy"));
            let r = mpirun(
                k,
                &[&args[..], &["--raw", out.to_str().unwrap(), "--json"]].concat(),
            );
            assert_eq!(r.code, 0, "{model} on {k}: {}", r.stderr);
            let v: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
            assert_eq!(v["ranks"].as_u64(), Some(k as u64));
            let e = rel_rmse(&Image::read_raw(&out).unwrap(), &one);
            eprintln!("pvtu {model}, {k} ranks: {e:.2e} of one process");
            assert!(e < bar, "{model} on {k} ranks: rel RMSE {e}");
        }
    }
    std::fs::remove_file(dir.path().join("piece_1.vtu")).unwrap();
    let r = mpirun(3, &["render", "--mesh", pvtu, "--size", "16x16"]);
    assert_eq!(r.code, 2, "{}", r.stderr);
    assert_eq!(
        r.stderr.matches("piece_1.vtu").count(),
        1,
        "once: {}",
        r.stderr
    );
}

/// `bench` under mpirun (GUIDE §7): a row per configuration from rank 0 with
/// every rank's frame, the composite's time and bytes, the whole mesh's cells
/// (the bricks' cells, a cut cell once a part: none on the grid-aligned cube)
/// and tets/s over the slowest rank's frame and the composite; more ranks
/// than cells leave ranks idle (a frame of 0 ms); the flags that need one
/// process are refused once, each naming itself.
#[test]
fn bench_under_mpirun_reports_every_rank() {
    let (k, frames) = (3usize, 3usize);
    let bench = |k: usize, mesh: &str, models: &str| {
        let r = mpirun(
            k,
            &[
                "bench",
                "--synthetic",
                mesh,
                "--paths",
                "modern,legacy-i16",
                "--models",
                models,
                "--sizes",
                "32x32,48x40",
                "--frames",
                &frames.to_string(),
                "--warmup",
                "1",
                "--json",
            ],
        );
        assert_eq!(r.code, 0, "{}", r.stderr);
        let v: serde_json::Value = serde_json::from_str(&r.stdout)
            .unwrap_or_else(|e| panic!("one JSON report from rank 0 ({e}): {}", r.stdout));
        v
    };
    let v = bench(k, "cube:4", "emission,volume");
    assert!(v["host"]["cpu"].is_string(), "{v}");
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2 * 2 * 2, "paths × models × sizes: {v}");
    for x in rows {
        assert!(x["error"].is_null(), "{x}");
        assert_eq!(x["ranks"].as_u64(), Some(k as u64), "{x}");
        assert_eq!(x["tets"].as_u64(), Some(6 * 4 * 4 * 4), "{x}");
        assert_eq!(x["frames"].as_u64(), Some(frames as u64), "{x}");
        let draws: Vec<f64> = x["rank_draw_ms"]
            .as_array()
            .unwrap()
            .iter()
            .map(|d| d.as_f64().unwrap())
            .collect();
        assert_eq!(draws.len(), k, "{x}");
        assert!(draws.iter().all(|&d| d > 0.0 && d.is_finite()), "{x}");
        let composite = x["composite_ms"].as_f64().unwrap();
        assert!(composite > 0.0 && composite.is_finite(), "{x}");
        let px = x["size"][0].as_u64().unwrap() * x["size"][1].as_u64().unwrap();
        assert_eq!(
            x["composite_bytes"].as_u64(),
            Some((k as u64 - 1) * 16 * px)
        );
        // tets/s counts the slowest rank's median frame at most and the composite.
        let slowest = draws.iter().copied().fold(0.0, f64::max);
        let tets_per_s = x["tets_per_s"].as_f64().unwrap();
        assert!(tets_per_s > 0.0, "{x}");
        assert!(x["wall_ms_median"].as_f64().unwrap() >= x["draw_ms_median"].as_f64().unwrap());
        assert!(
            x["draw_ms_median"].as_f64().unwrap() >= 0.5 * slowest,
            "{x}"
        );
        assert!(x["buffer_bytes"].as_u64().unwrap() > 0, "{x}");
    }
    // Seven ranks on cube:1's six cells: one rank draws nothing.
    let v = bench(7, "cube:1", "emission");
    for x in v["rows"].as_array().unwrap() {
        assert_eq!(x["tets"].as_u64(), Some(6), "{x}");
        let draws = x["rank_draw_ms"].as_array().unwrap();
        assert_eq!(draws.len(), 7, "{x}");
        assert!(
            draws.iter().any(|d| d.as_f64() == Some(0.0)),
            "an idle rank: {x}"
        );
    }
    for flag in [
        vec!["--interleave"],
        vec!["--repeat", "3"],
        vec!["--breakdown"],
        vec!["--target-error", "0.01"],
    ] {
        let args = [
            &["bench", "--synthetic", "cube:2", "--sizes", "16x16"][..],
            &flag,
        ]
        .concat();
        let r = mpirun(2, &args);
        assert_eq!(r.code, 2, "{flag:?}: {}", r.stderr);
        let said = format!("{} does not run under mpirun", flag[0]);
        assert_eq!(r.stderr.matches(&said).count(), 1, "once: {}", r.stderr);
    }
}
