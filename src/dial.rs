//! The speed–accuracy dial (`--target-error E`): the cheapest configuration of a
//! scene predicted to meet a relative RMSE of `E` against the exact image.
//!
//! The candidates are `sweep`'s grid for the scene's model
//! ([`crate::bench::sweep::grid_for`]): on the scene's path, or on every GPU path
//! with `--path auto`. Each is built and drawn at the scene's own size and camera.
//! Its error is predicted from the exact reference on a sample of the image's
//! pixels — one in each `step`×`step` cell, placed by a fixed hash (about
//! [`LATTICE_RAYS`] rays, the same rays the full reference casts): the sample's
//! mean squared error plus two of its standard errors (a one-sided 97.5% bound
//! of the whole image's), over the sample's largest reference value (at most the
//! image's, so the bound only grows). Where the sample is the whole image the
//! prediction is the error itself. The candidates predicted to meet `E` are
//! timed as `sweep` times them; the three fastest, kept built, are timed again
//! in turn, and the fastest of those is the choice.

use crate::bench::sweep::{self, Config, Setting};
use crate::bench::{BenchPath, BenchReport, BenchSpec};
use crate::error::{Error, Result};
use crate::image::Image;
use crate::metrics;
use crate::paths::PathKind;
use crate::reference::Reference;
use crate::render::{self, Prepared, RenderOutput, Session};
use crate::scene::{Scene, Target};
use std::collections::BTreeMap;
use std::time::Instant;

/// About this many reference rays predict a candidate's error.
pub const LATTICE_RAYS: usize = 16_384;
/// Timed frames of each candidate predicted to meet the target (after one untimed).
pub const TIMED_FRAMES: usize = 3;

/// The configuration chosen for a target, and how.
#[derive(Debug, Clone)]
pub struct Choice {
    /// The scene with the chosen configuration applied.
    pub scene: Scene,
    /// The configuration as `sweep` labels it.
    pub label: String,
    /// Knob name as its flag without dashes → value (`path` among them).
    pub chosen: BTreeMap<String, String>,
    pub predicted_error: f64,
    /// Its median frame, ms.
    pub frame_ms: f64,
    /// Candidates tried, and how many were predicted to meet the target.
    pub tried: usize,
    pub met: usize,
    /// The sample: one pixel in each `step`×`step` cell, `rays` in all.
    pub step: usize,
    pub rays: usize,
    /// The time the choice took, ms.
    pub choose_ms: f64,
}

impl Choice {
    /// The chosen configuration as flags (`--path modern --table 256`).
    pub fn flags(&self) -> String {
        let flags: Vec<String> = self
            .chosen
            .iter()
            .map(|(k, v)| match v.as_str() {
                "true" => format!("--{k}"),
                _ => format!("--{k} {v}"),
            })
            .collect();
        flags.join(" ")
    }

    /// What the report says about the choice.
    pub fn note(&self, target: f64) -> String {
        format!(
            "--target-error {}: chose '{}' ({}), predicted rel. RMSE ≤ {:.2e}, {:.1} ms a frame; {} of {} configurations predicted to meet it ({} reference rays, one pixel in each {}×{}; chosen in {:.1} s)",
            crate::error::short(target),
            self.label,
            self.flags(),
            self.predicted_error,
            self.frame_ms,
            self.met,
            self.tried,
            self.rays,
            self.step,
            self.step,
            self.choose_ms / 1e3
        )
    }
}

/// The cell size that casts about [`LATTICE_RAYS`] rays for a `w`×`h` image.
pub fn lattice_step(w: usize, h: usize) -> usize {
    (((w * h) as f64 / LATTICE_RAYS as f64).sqrt().floor() as usize).max(1)
}

/// One pixel (column, row) in each `step`×`step` cell of a `w`×`h` image, placed
/// in its cell by a fixed hash: a stratified sample, so that no pattern of the
/// image (a crack along a diagonal, a texel grid) can line up with it as it could
/// with a regular lattice. With `step` 1, every pixel.
pub fn sample_pixels(w: usize, h: usize, step: usize) -> Vec<(usize, usize)> {
    let step = step.max(1);
    let mut out = Vec::new();
    for cj in 0..h.div_ceil(step) {
        for ci in 0..w.div_ceil(step) {
            let x = splitmix64(((cj as u64) << 32) | ci as u64);
            let (dx, dy) = ((x as usize) % step, ((x >> 32) as usize) % step);
            out.push(((ci * step + dx).min(w - 1), (cj * step + dy).min(h - 1)));
        }
    }
    out
}

/// SplitMix64's finalizer: a fixed, well-mixed hash of `x`.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The predicted relative RMSE of `img` against the exact values `exact` of its
/// pixels `pixels` (see the module's doc), on channel `c`; `whole` when the
/// pixels are the whole image (the prediction is then the error itself).
pub fn predicted_error(
    img: &Image,
    pixels: &[(usize, usize)],
    exact: &[[f32; 4]],
    c: usize,
    whole: bool,
) -> f64 {
    let mut errors = Vec::with_capacity(exact.len());
    let mut bmax: f64 = 0.0;
    for (&(i, j), e) in pixels.iter().zip(exact) {
        let (a, b) = (img.data[j * img.width + i][c] as f64, e[c] as f64);
        let d = if a.is_nan() || b.is_nan() {
            f64::INFINITY
        } else {
            a - b
        };
        errors.push(d * d);
        bmax = bmax.max(b.abs());
    }
    let n = errors.len().max(1) as f64;
    let mean = errors.iter().sum::<f64>() / n;
    let bound = if !whole && n > 1.0 {
        let var = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0);
        mean + 2.0 * (var / n).sqrt()
    } else {
        mean
    };
    let rmse = bound.sqrt();
    if bmax > 0.0 {
        rmse / bmax
    } else {
        rmse
    }
}

/// The flags of a configuration, as `chosen` names them.
fn chosen_of(c: &Config) -> BTreeMap<String, String> {
    c.knobs
        .iter()
        .map(Setting::flag)
        .map(|(k, v)| (k, if v.is_empty() { "true".into() } else { v }))
        .collect()
}

/// The candidates for `scene`: the model's grid on `paths`, but for an order
/// wrong by design (`--sort none`, the sweep's row that shows the error): whether
/// it meets a target depends on the view, which the viewer and bench turn.
pub fn candidates(scene: &Scene, paths: &[&'static PathKind]) -> Vec<Config> {
    sweep::grid_for(scene.model)
        .into_iter()
        .filter(|c| {
            c.knobs.iter().any(|k| match k {
                Setting::Path(p) => paths.contains(p) && scene.model.refusal(p.name).is_none(),
                Setting::Knob(..) => false,
            }) && !c
                .knobs
                .iter()
                .any(|k| k.flag() == ("sort".into(), "none".into()))
        })
        .collect()
}

/// The paths a target chooses among: the scene's, or every GPU path (`--path auto`).
pub fn paths_of(scene: &Scene, target: Target) -> Vec<&'static PathKind> {
    if target.any_path {
        crate::paths::gpu().collect()
    } else {
        vec![scene.path]
    }
}

/// A candidate measured: its predicted error, its frame if it meets the target,
/// and its built path while it is among the [`FINALISTS`] fastest so far.
struct Tried<'a> {
    config: Config,
    scene: Scene,
    predicted: f64,
    frame_ms: Option<f64>,
    built: Option<Box<dyn render::RenderPath + 'a>>,
}

impl Tried<'_> {
    /// The order of the candidates that meet the target: faster first, then
    /// the more accurate.
    fn rank(&self, other: &Tried) -> std::cmp::Ordering {
        let ms = |t: &Tried| t.frame_ms.unwrap_or(f64::INFINITY);
        ms(self)
            .total_cmp(&ms(other))
            .then(self.predicted.total_cmp(&other.predicted))
    }
}

/// Keeps the built paths of the [`FINALISTS`] fastest candidates that meet the
/// target, and drops the others' (their device memory).
fn keep_finalists(tried: &mut [Tried]) {
    let mut order: Vec<usize> = (0..tried.len())
        .filter(|&i| tried[i].frame_ms.is_some())
        .collect();
    order.sort_by(|&a, &b| tried[a].rank(&tried[b]));
    for &i in order.iter().skip(FINALISTS) {
        tried[i].built = None;
    }
}

/// The cheapest configuration of `scene` on `paths` predicted to meet a relative
/// RMSE of `target`, with `reference` built for `prep`'s mesh. None predicted to
/// meet it is a usage error (exit 2) naming the best reachable.
pub fn choose<'a>(
    session: &'a Session,
    scene: &Scene,
    prep: &'a Prepared,
    reference: &Reference,
    target: f64,
    paths: &[&'static PathKind],
) -> Result<Choice> {
    let t0 = Instant::now();
    let step = lattice_step(scene.width, scene.height);
    let params = render::reference::params(scene, prep);
    let pixels = sample_pixels(scene.width, scene.height, step);
    let exact = {
        let _p = crate::progress::step("the reference on the dial's sample of pixels");
        reference.render_pixels(&prep.camera, scene.width, scene.height, &params, &pixels)?
    };
    let c = metrics::channel_index(scene.model.spec().channel)?;
    let configs = candidates(scene, paths);
    let bar = crate::progress::bar(configs.len() as u64, "{bar:30} {pos}/{len} {msg}");
    let mut tried: Vec<Tried> = Vec::new();
    for config in configs {
        bar.set_message(config.label.clone());
        bar.inc(1);
        let cand = match config.apply(scene) {
            Ok(s) => s,
            // A knob the model does not take: not a candidate.
            Err(Error::Usage(_)) => continue,
            Err(e) => return Err(e),
        };
        let mut r = render::build(session, &cand, prep)?;
        r.draw(&prep.camera)?;
        let (img, _) = r.read()?;
        session.check_validation()?;
        let predicted = predicted_error(&img, &pixels, &exact, c, step == 1);
        let frame_ms = if predicted <= target {
            let bounds = prep.mesh.bounds();
            let times = sweep::frame_times(session, r.as_mut(), bounds, TIMED_FRAMES, 1)?;
            Some(crate::bench::stats::median(&times))
        } else {
            None
        };
        tried.push(Tried {
            config,
            scene: cand,
            predicted,
            built: frame_ms.map(|_| r),
            frame_ms,
        });
        keep_finalists(&mut tried);
    }
    bar.finish_and_clear();
    if !tried.iter().any(|t| t.frame_ms.is_some()) {
        return Err(unreachable(target, paths, &tried));
    }
    let (best, frame_ms) = fastest(session, prep, &mut tried)?;
    let t = &tried[best];
    Ok(Choice {
        scene: Scene {
            target: None,
            ..t.scene.clone()
        },
        label: t.config.label.clone(),
        chosen: chosen_of(&t.config),
        predicted_error: t.predicted,
        frame_ms,
        tried: tried.len(),
        met: tried.iter().filter(|t| t.frame_ms.is_some()).count(),
        step,
        rays: exact.len(),
        choose_ms: t0.elapsed().as_secs_f64() * 1e3,
    })
}

/// The fastest of the candidates that meet the target (its index): the
/// [`FINALISTS`] fastest by their first frames, still built, timed again in turn
/// ([`FINAL_ROUNDS`] rounds of two frames each), so that a noisy second of the
/// machine does not decide between close ones; the median of those frames.
fn fastest(session: &Session, prep: &Prepared, tried: &mut [Tried]) -> Result<(usize, f64)> {
    let mut finalists: Vec<usize> = (0..tried.len())
        .filter(|&i| tried[i].built.is_some())
        .collect();
    finalists.sort_by(|&a, &b| tried[a].rank(&tried[b]));
    if let [one] = finalists[..] {
        return Ok((one, tried[one].frame_ms.expect("a finalist met the target")));
    }
    let bounds = prep.mesh.bounds();
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); finalists.len()];
    for _ in 0..FINAL_ROUNDS {
        for (&i, ts) in finalists.iter().zip(&mut times) {
            let r = tried[i].built.as_mut().expect("a finalist is built");
            ts.extend(sweep::frame_times(session, r.as_mut(), bounds, 2, 0)?);
        }
    }
    let medians: Vec<f64> = times
        .iter()
        .map(|t| crate::bench::stats::median(t))
        .collect();
    let best = (0..finalists.len())
        .min_by(|&a, &b| medians[a].total_cmp(&medians[b]))
        .expect("two finalists or more");
    Ok((finalists[best], medians[best]))
}

/// How many of the candidates that meet the target are timed again together.
pub const FINALISTS: usize = 3;
/// Rounds of the finalists' timing in turn.
pub const FINAL_ROUNDS: usize = 5;

/// No configuration is predicted to meet the target: the best reachable, and
/// where more could be tried.
fn unreachable(target: f64, paths: &[&PathKind], tried: &[Tried]) -> Error {
    let best = tried
        .iter()
        .min_by(|a, b| a.predicted.total_cmp(&b.predicted));
    let reach = match best {
        Some(b) => format!(
            "the best reachable is {:.2e} ('{}': {})",
            b.predicted,
            b.config.label,
            b.config.flags()
        ),
        None => "no configuration applies".into(),
    };
    let every = crate::paths::gpu().all(|p| paths.contains(&p));
    let names: Vec<&str> = paths.iter().map(|p| p.name).collect();
    let (of, wider) = if every {
        ("any path".to_string(), "")
    } else {
        (
            format!("the {} path", names.join(", ")),
            "; --path auto tries every path",
        )
    };
    Error::usage(format!(
        "--target-error {}: no configuration of {of} is predicted to meet it on this scene; {reach}{wider}",
        crate::error::short(target)
    ))
}

/// Renders `scene` as `render` does, its configuration chosen first where it has
/// a target; `verify` renders the exact image too and reports the measured error.
pub fn render(scene: &Scene, verify: bool) -> Result<RenderOutput> {
    if !verify && scene.target.is_none() {
        return render::render(scene);
    }
    if verify && !scene.path.gpu {
        return Err(Error::usage(
            "--verify measures a GPU path against the exact image; the reference path is that image",
        ));
    }
    let prep = render::prepare(scene)?;
    let session = Session::new(scene.knobs.device.clone());
    let reference = reference_of(&prep);
    let choice = scene
        .target
        .map(|t| choose_for(&session, scene, &prep, &reference, t))
        .transpose()?;
    let chosen = choice.as_ref().map_or(scene, |c| &c.scene);
    let mut out = render::render_with(&session, chosen, &prep)?;
    if let (Some(c), Some(t)) = (&choice, scene.target) {
        out.report.notes.push(c.note(t.error));
        out.report.predicted_error = Some(c.predicted_error);
        out.report.chosen = Some(c.chosen.clone());
    }
    out.report.measured_error = Some(None);
    if verify {
        let params = render::reference::params(chosen, &prep);
        let t = Instant::now();
        let exact = {
            let _p = crate::progress::step("the exact image (--verify)");
            reference.render(&prep.camera, chosen.width, chosen.height, &params)?
        };
        let channel = chosen.model.spec().channel;
        let m = metrics::compare(&out.image, &exact, channel, 0.05)?;
        out.report.measured_error = Some(Some(m.rel_rmse));
        out.report.notes.push(format!(
            "--verify: measured rel. RMSE {:.2e} against the exact image ({:.0} ms)",
            m.rel_rmse,
            t.elapsed().as_secs_f64() * 1e3
        ));
    }
    Ok(out)
}

/// The scene with its configuration chosen for its target (the viewer's start),
/// the choice's note on stderr; the scene itself where it has none.
pub fn chosen_scene(scene: &Scene) -> Result<Scene> {
    let Some(t) = scene.target else {
        return Ok(scene.clone());
    };
    let prep = render::prepare(scene)?;
    let session = Session::new(scene.knobs.device.clone());
    let c = choose_for(&session, scene, &prep, &reference_of(&prep), t)?;
    eprintln!("{}", c.note(t.error));
    Ok(c.scene)
}

/// [`choose`] for a scene's own target, on the paths it allows.
fn choose_for(
    session: &Session,
    scene: &Scene,
    prep: &Prepared,
    reference: &Reference,
    t: Target,
) -> Result<Choice> {
    choose(
        session,
        scene,
        prep,
        reference,
        t.error,
        &paths_of(scene, t),
    )
}

/// The exact reference of a prepared mesh, its progress shown.
fn reference_of(prep: &Prepared) -> Reference {
    let _p = crate::progress::step("building the reference's planes and BVH");
    Reference::new(&prep.mesh, prep.scalar.as_deref())
}

/// `bench --target-error E`: for each of `spec`'s scenes, models and sizes, the
/// configuration chosen among the paths of `spec.paths` (their registered
/// paths), benchmarked as `spec` says (memory kinds, frames, ceiling…); each
/// of its rows carries the prediction and the configuration.
pub fn bench(
    spec: &BenchSpec,
    target: f64,
    mut progress: impl FnMut(usize, usize, &str),
    mut partial: impl FnMut(&BenchReport),
) -> Result<BenchReport> {
    let mut paths: Vec<&'static PathKind> = Vec::new();
    for p in &spec.paths {
        if let BenchPath::Path(k, _) = p {
            if !paths.contains(k) {
                paths.push(k);
            }
        }
    }
    if paths.is_empty() {
        return Err(Error::usage(
            "--target-error chooses among the paths of --paths; give at least one (legacy, modern, compute)",
        ));
    }
    let mut rows = Vec::new();
    let mut last = None;
    for base in &spec.scenes {
        for &model in &spec.models {
            for &(w, h) in &spec.sizes {
                let mut scene = base.clone();
                (scene.model, scene.width, scene.height) = (model, w, h);
                let prep = render::prepare(&scene)?;
                let session = Session::new(spec.device.clone());
                let c = choose(
                    &session,
                    &scene,
                    &prep,
                    &reference_of(&prep),
                    target,
                    &paths,
                )?;
                drop(session);
                eprintln!("{}", c.note(target));
                let chosen = BenchPath::Path(c.scene.path, None);
                let one = BenchSpec {
                    scenes: vec![c.scene.clone()],
                    paths: vec![chosen],
                    models: vec![model],
                    sizes: vec![(w, h)],
                    ..spec.clone()
                };
                let mut r = crate::bench::run_reporting(&one, &mut progress, &mut partial)?;
                for row in r.rows.iter_mut().filter(|r| r.path == chosen.name()) {
                    row.predicted_error = Some(c.predicted_error);
                    row.chosen = Some(c.chosen.clone());
                    row.note.get_or_insert_with(|| {
                        format!(
                            "chosen for --target-error {}: {} (predicted ≤ {:.1e})",
                            crate::error::short(target),
                            c.flags(),
                            c.predicted_error
                        )
                    });
                }
                rows.append(&mut r.rows);
                last = Some(r);
            }
        }
    }
    let Some(last) = last else {
        return Err(Error::usage(
            "bench --target-error: no scene, model or size to choose for",
        ));
    };
    Ok(BenchReport { rows, ..last })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sample_holds_one_pixel_of_each_cell() {
        for (w, h, step) in [(256, 256, 2), (100, 37, 4), (5, 3, 1), (7, 9, 3)] {
            let px = sample_pixels(w, h, step);
            assert_eq!(px.len(), w.div_ceil(step) * h.div_ceil(step));
            for (k, &(i, j)) in px.iter().enumerate() {
                let (ci, cj) = (k % w.div_ceil(step), k / w.div_ceil(step));
                assert!(i < w && j < h, "({i}, {j}) in {w}×{h}");
                assert_eq!((i / step, j / step), (ci, cj), "pixel {k} in its own cell");
            }
        }
        assert_eq!(lattice_step(256, 256), 2);
        assert_eq!(lattice_step(64, 64), 1);
        assert_eq!(lattice_step(512, 512), 4);
    }

    /// An image exact but for a one-pixel crack along its anti-diagonal (where
    /// `i + j` is odd): a regular lattice at odd pixels never sees it; the sample does.
    #[test]
    fn the_sample_sees_a_crack_a_regular_lattice_misses() {
        let (w, step) = (256, 2);
        let exact = Image::new(w, w, [1.0; 4]);
        let mut img = exact.clone();
        for i in 0..w {
            img.data[(w - 1 - i) * w + i] = [0.0; 4];
        }
        let m = metrics::compare(&img, &exact, 'r', 0.05).unwrap();
        let px = sample_pixels(w, w, step);
        let values: Vec<[f32; 4]> = px.iter().map(|&(i, j)| exact.data[j * w + i]).collect();
        let p = predicted_error(&img, &px, &values, 0, false);
        let lattice: Vec<(usize, usize)> = (0..w / step)
            .flat_map(|j| (0..w / step).map(move |i| (1 + i * step, 1 + j * step)))
            .collect();
        let lv: Vec<[f32; 4]> = lattice
            .iter()
            .map(|&(i, j)| exact.data[j * w + i])
            .collect();
        assert_eq!(predicted_error(&img, &lattice, &lv, 0, false), 0.0);
        assert!(
            p >= m.rel_rmse,
            "predicted {p:e} bounds the error {:e}",
            m.rel_rmse
        );
        assert!(
            p < 4.0 * m.rel_rmse,
            "and not by far: {p:e} vs {:e}",
            m.rel_rmse
        );
    }

    #[test]
    fn on_the_whole_image_the_prediction_is_the_error() {
        let exact = Image::new(8, 8, [2.0, 1.0, 0.0, 1.0]);
        let mut img = exact.clone();
        img.data[9][0] = 2.5;
        img.data[30][0] = 1.0;
        let px = sample_pixels(8, 8, 1);
        let values: Vec<[f32; 4]> = px.iter().map(|&(i, j)| exact.data[j * 8 + i]).collect();
        let m = metrics::compare(&img, &exact, 'r', 0.05).unwrap();
        let p = predicted_error(&img, &px, &values, 0, true);
        assert!(
            (p - m.rel_rmse).abs() <= 1e-12 * m.rel_rmse,
            "{p} vs {}",
            m.rel_rmse
        );
    }
}
