//! Ratios between rows of one run, and series of repetitions merged into one row
//! with an interval (`bench --repeat N`).
//!
//! A ratio (of the ceiling, of emission, of the peer) is taken within one repetition,
//! between rows whose frames were interleaved, so that both sides saw the same seconds
//! of the machine. The series of a ratio over N repetitions is then summarized by its
//! median and a distribution-free interval of that median (`stats::median_interval`):
//! the docs call a target met only when the interval lies above it.
use super::{stats, BenchRow};

/// The path name of the peer's rows.
pub const PEER: &str = "vtk-pt";

/// Each sorted-volume row's tets/s as a fraction of the emission row of the same path,
/// scene, size and memory; each row's tets/s as a multiple of the peer's row at the same
/// scene and size (the peer's own: 1). Rows without a counterpart, or failed, get none.
pub fn relate(rows: &mut [BenchRow]) {
    let same_frame = |a: &BenchRow, b: &BenchRow| a.scene == b.scene && a.size == b.size;
    let rate = |r: &BenchRow| (r.error.is_none() && r.tets_per_s > 0.0).then_some(r.tets_per_s);
    let emission: Vec<Option<f64>> = rows
        .iter()
        .map(|v| {
            // Only rows of a model drawn in visibility order have a share.
            if !v
                .model
                .parse::<crate::optics::Model>()
                .is_ok_and(|m| m.needs_order())
            {
                return None;
            }
            rows.iter()
                .find(|e| {
                    e.model == "emission"
                        && e.path == v.path
                        && e.vertex_memory == v.vertex_memory
                        && same_frame(e, v)
                })
                .and_then(rate)
        })
        .collect();
    let peer: Vec<Option<f64>> = rows
        .iter()
        .map(|r| {
            rows.iter()
                .find(|p| p.path == PEER && same_frame(p, r))
                .and_then(rate)
        })
        .collect();
    for (i, r) in rows.iter_mut().enumerate() {
        let Some(own) = rate(r) else { continue };
        r.of_emission = emission[i].map(|e| own / e);
        r.of_peer = peer[i].map(|p| own / p);
    }
}

/// One row per configuration from `reps`, the rows of each repetition in the same order
/// (the same configurations; a repetition builds them alike). Each merged row is the
/// first repetition's with its measurements replaced by the medians over the
/// repetitions, its extremes by the extremes, its frame count by the total, and each
/// ratio by the median of the repetitions' ratios with its interval.
pub fn merge(reps: Vec<Vec<BenchRow>>) -> Vec<BenchRow> {
    let n = reps.len();
    let mut reps = reps.into_iter();
    let Some(first) = reps.next() else {
        return Vec::new();
    };
    if n == 1 {
        return first;
    }
    let rest: Vec<Vec<BenchRow>> = reps.collect();
    first
        .into_iter()
        .enumerate()
        .map(|(j, row)| {
            let series: Vec<&BenchRow> = std::iter::once(&row)
                .chain(rest.iter().filter_map(|rep| rep.get(j)))
                .collect();
            merged(&row, &series)
        })
        .collect()
}

/// `row` with the series' medians, extremes, total frames and ratio intervals.
fn merged(row: &BenchRow, series: &[&BenchRow]) -> BenchRow {
    let med =
        |f: fn(&BenchRow) -> f64| stats::median(&series.iter().map(|r| f(r)).collect::<Vec<_>>());
    let opt_med = |f: fn(&BenchRow) -> Option<f64>| {
        let v: Vec<f64> = series.iter().filter_map(|r| f(r)).collect();
        (!v.is_empty()).then(|| stats::median(&v))
    };
    let mut m = row.clone();
    m.repeats = series.len();
    m.frames = series.iter().map(|r| r.frames).sum();
    m.draw_ms_median = med(|r| r.draw_ms_median);
    m.draw_ms_min = series
        .iter()
        .map(|r| r.draw_ms_min)
        .fold(f64::INFINITY, f64::min);
    m.draw_ms_max = series
        .iter()
        .map(|r| r.draw_ms_max)
        .fold(f64::NEG_INFINITY, f64::max);
    m.wall_ms_median = med(|r| r.wall_ms_median);
    m.fps = 1e3 / m.wall_ms_median;
    m.tets_per_s = med(|r| r.tets_per_s);
    m.mb_per_s = med(|r| r.mb_per_s);
    m.preprocess_ms = med(|r| r.preprocess_ms);
    m.preprocess_tets_per_s = med(|r| r.preprocess_tets_per_s);
    m.peak_rss_mb = series
        .iter()
        .map(|r| r.peak_rss_mb)
        .fold(f64::NAN, f64::max);
    m.peak_rss_bytes = series.iter().filter_map(|r| r.peak_rss_bytes).max();
    m.fragments_per_tet = opt_med(|r| r.fragments_per_tet);
    m.fragments_per_s = opt_med(|r| r.fragments_per_s);
    m.sort_ms_median = opt_med(|r| r.sort_ms_median);
    m.sort_share = opt_med(|r| r.sort_share);
    m.sort_ahead_ms_median = opt_med(|r| r.sort_ahead_ms_median);
    m.of_ceiling_hull = opt_med(|r| r.of_ceiling_hull);
    let mut coverage = None;
    let mut interval = |f: fn(&BenchRow) -> Option<f64>| {
        let v: Vec<f64> = series.iter().filter_map(|r| f(r)).collect();
        let (lo, hi, c) = stats::median_interval(&v)?;
        coverage = Some(c);
        Some((stats::median(&v), lo, hi))
    };
    let split = |x: Option<(f64, f64, f64)>| (x.map(|t| t.0), x.map(|t| t.1), x.map(|t| t.2));
    (m.of_ceiling, m.of_ceiling_lo, m.of_ceiling_hi) = split(interval(|r| r.of_ceiling));
    (m.of_emission, m.of_emission_lo, m.of_emission_hi) = split(interval(|r| r.of_emission));
    (m.of_peer, m.of_peer_lo, m.of_peer_hi) = split(interval(|r| r.of_peer));
    m.interval_coverage = coverage;
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(path: &str, model: &str, tets_per_s: f64) -> BenchRow {
        let scene = crate::scene::Scene::resolve(crate::scene::SceneSettings {
            synthetic: Some("cube:1".into()),
            ..Default::default()
        })
        .unwrap();
        let mut r = super::super::failed_row(
            &scene,
            path,
            crate::gpu::MemoryKind::Device,
            6,
            String::new(),
        );
        r.error = None;
        r.model = model.into();
        r.tets_per_s = tets_per_s;
        r
    }

    #[test]
    fn ratios_within_a_repetition() {
        let mut rows = vec![
            row("modern", "emission", 100.0),
            row("modern", "volume", 80.0),
            row("legacy-i16", "volume", 40.0),
            row(PEER, "volume (VTK PT)", 20.0),
        ];
        relate(&mut rows);
        assert_eq!(rows[1].of_emission, Some(0.8));
        assert_eq!(rows[2].of_emission, None, "no emission row on its path");
        assert_eq!(rows[0].of_emission, None);
        assert_eq!(rows[1].of_peer, Some(4.0));
        assert_eq!(rows[3].of_peer, Some(1.0));
    }

    #[test]
    fn repetitions_merge_to_medians_with_intervals() {
        let reps: Vec<Vec<BenchRow>> = [0.5, 0.4, 0.6]
            .iter()
            .map(|&c| {
                let mut r = row("modern", "emission", 100.0 * c);
                r.of_ceiling = Some(c);
                r.frames = 2;
                vec![r]
            })
            .collect();
        let m = merge(reps);
        assert_eq!(m.len(), 1);
        let m = &m[0];
        assert_eq!((m.repeats, m.frames), (3, 6));
        assert_eq!(m.of_ceiling, Some(0.5));
        assert_eq!((m.of_ceiling_lo, m.of_ceiling_hi), (Some(0.4), Some(0.6)));
        assert_eq!(m.interval_coverage, Some(0.75));
        assert_eq!(m.tets_per_s, 50.0);
        assert_eq!(m.of_emission, None);
    }
}
