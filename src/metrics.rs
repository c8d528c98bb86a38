//! Image error metrics against a reference (B), and error heat maps.

use crate::error::{Error, Result};
use crate::image::Image;
use serde::Serialize;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    pub channel: char,
    pub rmse: f64,
    /// RMSE / max |B|.
    pub rel_rmse: f64,
    /// 20·log10(range(B) / RMSE), dB; infinite for identical images.
    pub psnr: f64,
    pub max_abs: f64,
    /// Max over covered pixels (|B| > 1e-6·max|B|) of |A − B| / |B|.
    pub max_rel: f64,
    /// Pixels with |A − B| > tol · max|B|.
    pub wrong_pixels: usize,
    pub pixels: usize,
    pub tol: f64,
}

pub fn channel_index(c: char) -> Result<usize> {
    match c {
        'r' => Ok(0),
        'g' => Ok(1),
        'b' => Ok(2),
        'a' => Ok(3),
        other => Err(Error::usage(format!(
            "--channel '{other}': expected r, g, b or a"
        ))),
    }
}

/// Compares `a` against the reference `b` on one channel.
pub fn compare(a: &Image, b: &Image, channel: char, tol: f64) -> Result<Metrics> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::usage(format!(
            "images differ in shape: {}×{} vs {}×{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let c = channel_index(channel)?;
    compare_values(&a.channel(c), &b.channel(c), channel, tol, |_| true)
}

/// Isosurface errors against the reference: coverage (a hit in one image, none
/// in the other) and colour (both hit, some channel off by more than `tol`
/// of the reference's largest colour value), counted separately.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct IsoErrors {
    /// `missed + extra`.
    pub coverage_wrong: usize,
    /// Hit in the reference only: gaps, pinholes.
    pub missed: usize,
    /// Hit in the image only: a displaced or widened surface.
    pub extra: usize,
    pub colour_wrong: usize,
    /// Pixels the reference covers.
    pub covered: usize,
    pub pixels: usize,
}

impl IsoErrors {
    pub fn text(&self) -> String {
        format!(
            "isosurface: coverage {} wrong ({} missed, {} extra) of {} covered, colour {} wrong, {} pixels",
            self.coverage_wrong, self.missed, self.extra, self.covered, self.colour_wrong, self.pixels
        )
    }
}

pub fn iso_errors(a: &Image, b: &Image, tol: f64) -> Result<IsoErrors> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(Error::usage(format!(
            "images differ in shape: {}×{} vs {}×{}",
            a.width, a.height, b.width, b.height
        )));
    }
    let scale = b
        .data
        .iter()
        .flat_map(|p| p[..3].iter().map(|x| x.abs()))
        .fold(0.0f32, f32::max)
        .max(1e-30) as f64;
    let mut e = IsoErrors {
        coverage_wrong: 0,
        missed: 0,
        extra: 0,
        colour_wrong: 0,
        covered: 0,
        pixels: b.data.len(),
    };
    for (pa, pb) in a.data.iter().zip(&b.data) {
        let (ha, hb) = (pa[3] > 0.5, pb[3] > 0.5);
        e.covered += hb as usize;
        if ha != hb {
            e.coverage_wrong += 1;
            e.missed += hb as usize;
            e.extra += ha as usize;
        } else if hb && (0..3).any(|c| ((pa[c] - pb[c]) as f64).abs() > tol * scale) {
            e.colour_wrong += 1;
        }
    }
    Ok(e)
}

/// The same over a subset of pixels (`keep(index)`), e.g. pixels whose true
/// thickness is above a threshold.
pub fn compare_values(
    a: &[f32],
    b: &[f32],
    channel: char,
    tol: f64,
    keep: impl Fn(usize) -> bool,
) -> Result<Metrics> {
    if a.len() != b.len() {
        return Err(Error::usage(format!(
            "images differ in size: {} vs {} pixels",
            a.len(),
            b.len()
        )));
    }
    let idx: Vec<usize> = (0..a.len()).filter(|&i| keep(i)).collect();
    let bmax = idx.iter().map(|&i| (b[i] as f64).abs()).fold(0.0, f64::max);
    let (bmin_v, bmax_v) = idx
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &i| {
            (lo.min(b[i] as f64), hi.max(b[i] as f64))
        });
    let mut se = 0.0;
    let mut max_abs: f64 = 0.0;
    let mut max_rel: f64 = 0.0;
    let mut wrong = 0;
    for &i in &idx {
        let (x, y) = (a[i] as f64, b[i] as f64);
        let e = if x.is_nan() || y.is_nan() {
            f64::INFINITY
        } else {
            (x - y).abs()
        };
        se += e * e;
        max_abs = max_abs.max(e);
        if y.abs() > 1e-6 * bmax {
            max_rel = max_rel.max(e / y.abs());
        }
        if e > tol * bmax {
            wrong += 1;
        }
    }
    let n = idx.len().max(1) as f64;
    let rmse = (se / n).sqrt();
    let range = if bmax_v > bmin_v {
        bmax_v - bmin_v
    } else {
        bmax.max(1.0)
    };
    Ok(Metrics {
        channel,
        rmse,
        rel_rmse: if bmax > 0.0 { rmse / bmax } else { rmse },
        psnr: if rmse > 0.0 {
            20.0 * (range / rmse).log10()
        } else {
            f64::INFINITY
        },
        max_abs,
        max_rel,
        wrong_pixels: wrong,
        pixels: idx.len(),
        tol,
    })
}

impl Metrics {
    pub fn text(&self) -> String {
        format!(
            "channel {}: rmse {:.6e}  rel_rmse {:.6e}  psnr {:.2} dB  max_abs {:.6e}  max_rel {:.6e}  wrong_pixels {} of {} (tol {})",
            self.channel, self.rmse, self.rel_rmse, self.psnr, self.max_abs, self.max_rel, self.wrong_pixels, self.pixels, self.tol
        )
    }
}

/// A perceptual colour ramp (viridis, 5 stops) for `t ∈ [0, 1]`.
pub fn ramp(t: f64) -> [u8; 3] {
    const STOPS: [[f64; 3]; 5] = [
        [0.267, 0.005, 0.329],
        [0.229, 0.322, 0.546],
        [0.128, 0.567, 0.551],
        [0.369, 0.789, 0.383],
        [0.993, 0.906, 0.144],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let x = t * 4.0;
    let k = (x.floor() as usize).min(3);
    let f = x - k as f64;
    std::array::from_fn(|i| {
        ((STOPS[k][i] + f * (STOPS[k + 1][i] - STOPS[k][i])) * 255.0 + 0.5) as u8
    })
}

/// Writes |A − B| of one channel as a colour-mapped PNG with a labelled colour bar.
pub fn write_heatmap(a: &Image, b: &Image, channel: char, path: &Path) -> Result<()> {
    use plotters::prelude::*;
    let c = channel_index(channel)?;
    let err: Vec<f64> = a
        .data
        .iter()
        .zip(&b.data)
        .map(|(x, y)| (x[c] as f64 - y[c] as f64).abs())
        .collect();
    let emax = err
        .iter()
        .copied()
        .filter(|e| e.is_finite())
        .fold(0.0, f64::max);
    let scale = (256 / a.height.max(1)).clamp(1, 8);
    let (w, h) = (a.width * scale, a.height * scale);
    let legend = 110;
    let (tw, th) = (w + legend, h.max(160));
    let mut buf = vec![255u8; tw * th * 3];
    let labels = crate::plot::ensure_font();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (tw as u32, th as u32)).into_drawing_area();
        let draw_err = |e: String| Error::io(path, std::io::Error::other(e));
        for (k, e) in err.iter().enumerate() {
            let (i, j) = (k % a.width, k / a.width);
            let col = ramp(if emax > 0.0 { e / emax } else { 0.0 });
            root.draw(&Rectangle::new(
                [
                    ((i * scale) as i32, (j * scale) as i32),
                    (((i + 1) * scale) as i32, ((j + 1) * scale) as i32),
                ],
                RGBColor(col[0], col[1], col[2]).filled(),
            ))
            .map_err(|e| draw_err(e.to_string()))?;
        }
        let (bx, by0, by1) = ((w + 12) as i32, 20i32, th as i32 - 20);
        for y in by0..by1 {
            let t = 1.0 - (y - by0) as f64 / (by1 - by0) as f64;
            let col = ramp(t);
            root.draw(&Rectangle::new(
                [(bx, y), (bx + 18, y + 1)],
                RGBColor(col[0], col[1], col[2]).filled(),
            ))
            .map_err(|e| draw_err(e.to_string()))?;
        }
        if labels {
            let style = ("sans-serif", 12).into_font().color(&BLACK);
            for (t, y) in [(1.0, by0), (0.5, (by0 + by1) / 2), (0.0, by1 - 12)] {
                root.draw(&Text::new(
                    format!("{:.2e}", t * emax),
                    (bx + 22, y),
                    style.clone(),
                ))
                .map_err(|e| draw_err(e.to_string()))?;
            }
            root.draw(&Text::new(
                format!("|err| {channel}"),
                (bx, 4),
                style.clone(),
            ))
            .map_err(|e| draw_err(e.to_string()))?;
        }
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    crate::image::write_rgb_png(path, tw, th, &buf)
}
