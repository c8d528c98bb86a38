//! The speed–accuracy dial (`--target-error`, GUIDE §7): the configuration it
//! chooses meets the target by `--verify` (the exact image rendered too), it says
//! so in the report and the JSON, and a target no configuration meets, or a bad
//! one, is refused (exit 2) naming the flag.

mod common;
use common::*;

/// `render --json --verify` with `args`: the JSON, after checking it succeeded.
fn verified(args: &[&str]) -> (serde_json::Value, String) {
    let mut all = vec!["render", "--json", "--verify"];
    all.extend_from_slice(args);
    let r = run(&all);
    assert_eq!(r.code, 0, "{args:?}: {}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).expect("render --json");
    (j, r.stderr)
}

/// A convex mesh on a given path at 256² (the prediction is from a sample of one
/// pixel in each 2×2), and a non-convex one in sorted volume with the path chosen
/// too (64²: the whole image).
const SCENES: [&[&str]; 2] = [
    &[
        "--synthetic",
        "cube:4",
        "--size",
        "256x256",
        "--view",
        "30,20",
        "--path",
        "legacy",
    ],
    &[
        "--synthetic",
        "heatsink:4",
        "--model",
        "volume",
        "--size",
        "64x64",
        "--view",
        "30,20",
        "--path",
        "auto",
    ],
];

#[test]
fn the_chosen_configuration_meets_1e_2_and_1e_3_by_verify() {
    for scene in SCENES {
        for target in ["1e-2", "1e-3"] {
            let mut args = scene.to_vec();
            args.extend(["--target-error", target]);
            let (j, text) = verified(&args);
            let e: f64 = target.parse().unwrap();
            let predicted = j["predicted_error"].as_f64().expect("predicted_error");
            let measured = j["measured_error"].as_f64().expect("measured_error");
            assert!(predicted <= e, "{args:?}: predicted {predicted:e}");
            assert!(measured <= e, "{args:?}: measured {measured:e} > {e:e}");
            // The measured error is one the image really has: not zero on a
            // scene whose GPU paths round.
            assert!(measured > 0.0, "{args:?}: measured {measured:e}");
            let chosen = j["chosen"].as_object().expect("chosen is an object");
            assert_eq!(chosen["path"], j["path"], "{args:?}: {chosen:?}");
            if scene.contains(&"legacy") {
                assert_eq!(j["path"], "legacy", "a given path is kept");
            }
            assert!(
                text.contains(&format!("--target-error {}", e)) && text.contains("predicted"),
                "the report names the choice: {text}"
            );
            assert!(text.contains("--verify: measured"), "{text}");
        }
    }
}

/// `cellproj CMD` on a small cube at 32², with `extra`.
fn small<'a>(cmd: &'a str, extra: &[&'a str]) -> Run {
    let mut args = vec![cmd, "--synthetic", "cube:2", "--size", "32x32"];
    args.extend_from_slice(extra);
    run(&args)
}

#[test]
fn without_verify_the_measured_error_is_null_and_without_a_target_absent() {
    let r = small(
        "render",
        &["--json", "--path", "modern", "--target-error", "1e-2"],
    );
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    assert!(j["measured_error"].is_null() && j.get("measured_error").is_some());
    assert!(j["predicted_error"].as_f64().is_some_and(|p| p <= 1e-2));
    let plain = small("render", &["--json"]);
    let j: serde_json::Value = serde_json::from_str(&plain.stdout).unwrap();
    for k in ["predicted_error", "measured_error", "chosen"] {
        assert!(j.get(k).is_none(), "{k} without --target-error: {j}");
    }
    // --verify alone measures the scene as given.
    let (j, _) = verified(&["--synthetic", "cube:2", "--size", "32x32"]);
    assert!(j["measured_error"]
        .as_f64()
        .is_some_and(|m| m > 0.0 && m < 1.0));
}

#[test]
fn a_target_no_configuration_meets_is_refused_with_the_best_reachable() {
    let r = small("render", &["--path", "modern", "--target-error", "1e-30"]);
    assert_refused(&r, "--target-error 1e-30", "an unreachable target");
    assert!(r.stderr.contains("the best reachable is"), "{}", r.stderr);
    assert!(
        r.stderr.contains("--path auto"),
        "says where to look: {}",
        r.stderr
    );
}

#[test]
fn bench_rows_carry_the_choice() {
    let r = run(&[
        "bench",
        "--synthetic",
        "cube:3",
        "--sizes",
        "48x48",
        "--paths",
        "modern,compute",
        "--frames",
        "2",
        "--warmup",
        "0",
        "--no-ceiling",
        "--target-error",
        "1e-2",
        "--json",
    ]);
    assert_eq!(r.code, 0, "{}", r.stderr);
    let j: serde_json::Value = serde_json::from_str(&r.stdout).unwrap();
    let rows = j["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 1, "one chosen configuration: {rows:?}");
    let row = &rows[0];
    assert!(row["predicted_error"].as_f64().is_some_and(|p| p <= 1e-2));
    let path = row["chosen"]["path"].as_str().unwrap();
    assert!(["modern", "compute"].contains(&path), "{row}");
    assert_eq!(row["path"], path);
}

#[test]
fn bad_targets_are_refused_naming_the_flag() {
    for bad in ["0", "-1", "nan", "2", "inf"] {
        for cmd in ["render", "view"] {
            let r = small(cmd, &["--path", "modern", "--target-error", bad]);
            assert_refused(&r, "--target-error", &format!("{cmd} {bad}"));
        }
        let r = run(&["bench", "--synthetic", "cube:2", "--target-error", bad]);
        assert_refused(&r, "--target-error", &format!("bench {bad}"));
    }
    let auto = small("render", &["--path", "auto"]);
    assert_refused(&auto, "--path auto", "auto without a target");
    assert!(auto.stderr.contains("--target-error"), "{}", auto.stderr);
    let exact = small("render", &["--path", "reference", "--target-error", "1e-3"]);
    assert_refused(&exact, "--target-error", "a target on the reference");
    let verify = small("render", &["--verify", "--path", "reference"]);
    assert_refused(&verify, "--verify", "--verify of the reference");
    let r = run(&[
        "bench",
        "--synthetic",
        "cube:2",
        "--paths",
        "probe-hull-constant",
        "--target-error",
        "1e-2",
    ]);
    assert_refused(&r, "--target-error", "a target with only probes");
}
