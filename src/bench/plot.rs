//! SVG plots with `plotters`: the scaling series and the sweep's Pareto plot.

use crate::error::{Error, Result};
use plotters::prelude::*;
use std::path::Path;

/// Writes a drawn SVG, every error of the write reported (a full disk included:
/// plotters' own file backend drops them).
fn write_svg(path: &Path, svg: &str) -> Result<()> {
    std::fs::write(path, svg).map_err(|e| Error::io(path, e))
}

fn err(path: &Path) -> impl Fn(String) -> Error + '_ {
    move |e| Error::io(path, std::io::Error::other(e))
}

/// The bounds `((x0, x1), (y0, y1))` of the plottable points (both coordinates
/// positive and finite, as log axes need), or an error when there are none.
fn extent(points: impl Iterator<Item = (f64, f64)>) -> Result<((f64, f64), (f64, f64))> {
    let mut b = ((f64::INFINITY, 0.0f64), (f64::INFINITY, 0.0f64));
    let mut any = false;
    for (x, y) in points.filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite()) {
        any = true;
        b = (
            (b.0 .0.min(x), b.0 .1.max(x)),
            (b.1 .0.min(y), b.1 .1.max(y)),
        );
    }
    if any {
        Ok(b)
    } else {
        Err(Error::usage("nothing to plot"))
    }
}

const COLORS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// Log–log lines, one series per name: `(x, y)` points.
pub fn lines(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<()> {
    crate::plot::ensure_font();
    let ((x0, x1), (y0, y1)) = extent(series.iter().flat_map(|s| s.1.iter().copied()))?;
    let e = err(path);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 520)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x0 / 1.3..x1 * 1.3).log_scale(),
                (y0 / 1.5..y1 * 1.5).log_scale(),
            )
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .x_desc(xlabel)
            .y_desc(ylabel)
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&|x| short(*x))
            .y_label_formatter(&|y| short(*y))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        for (i, (name, s)) in series.iter().enumerate() {
            let c = COLORS[i % COLORS.len()];
            // Configurations that did not run (NaN) are left out of their line.
            let s: Vec<(f64, f64)> = s
                .iter()
                .copied()
                .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
                .collect();
            chart
                .draw_series(LineSeries::new(s.iter().copied(), c.stroke_width(2)))
                .map_err(|x| e(x.to_string()))?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
            chart
                .draw_series(s.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(|x| e(x.to_string()))?;
        }
        // Rates rise with mesh size: the lower right is free of data.
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(x.to_string()))?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_svg(path, &svg)
}

/// A short axis label: 950, 12K, 1.5M, 2G.
fn short(v: f64) -> String {
    let a = v.abs();
    let (d, unit) = if a >= 1e9 {
        (1e9, "G")
    } else if a >= 1e6 {
        (1e6, "M")
    } else if a >= 1e3 {
        (1e3, "K")
    } else {
        (1.0, "")
    };
    let x = v / d;
    if (x - x.round()).abs() < 0.05 {
        format!("{:.0}{unit}", x)
    } else {
        format!("{:.1}{unit}", x)
    }
}

/// Error against speed: every configuration a point, the Pareto front marked
/// and labelled. `points`: (tets/s, error, label).
pub fn pareto(
    path: &Path,
    title: &str,
    ylabel: &str,
    points: &[(f64, f64, String)],
    front: &[usize],
) -> Result<()> {
    crate::plot::ensure_font();
    let ok: Vec<&(f64, f64, String)> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
        .collect();
    let ((x0, x1), (y0, y1)) = extent(ok.iter().map(|p| (p.0, p.1)))?;
    let e = err(path);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1200, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
        // Every configuration is numbered on the plot and keyed on the right.
        let (plot_area, key_area) = root.split_horizontally(820);
        let key_font = ("sans-serif", 12).into_font();
        for (k, p) in points.iter().enumerate() {
            let mark = if front.contains(&k) { "(Pareto) " } else { "" };
            key_area
                .draw(&Text::new(
                    format!("{:>2}  {mark}{}", k + 1, p.2),
                    (4, 40 + 18 * k as i32),
                    key_font.clone(),
                ))
                .map_err(|x| e(x.to_string()))?;
        }
        let mut chart = ChartBuilder::on(&plot_area)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(80)
            .build_cartesian_2d((x0 * 0.9)..(x1 * 1.1), (y0 / 2.0..y1 * 2.0).log_scale())
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_mesh()
            .x_desc("tets/s")
            .y_desc(ylabel)
            .x_label_formatter(&|x| short(*x))
            .y_label_formatter(&|y| format!("{y:.0e}"))
            .draw()
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(
                ok.iter()
                    .map(|p| Circle::new((p.0, p.1), 4, COLORS[0].mix(0.6).filled())),
            )
            .map_err(|x| e(x.to_string()))?
            .label("configuration")
            .legend(|(x, y)| Circle::new((x + 8, y), 4, COLORS[0].filled()));
        let fp: Vec<(f64, f64)> = front.iter().map(|&i| (points[i].0, points[i].1)).collect();
        chart
            .draw_series(LineSeries::new(
                fp.iter().copied(),
                COLORS[1].stroke_width(2),
            ))
            .map_err(|x| e(x.to_string()))?
            .label("Pareto front")
            .legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], COLORS[1].stroke_width(2))
            });
        chart
            .draw_series(
                front
                    .iter()
                    .map(|&i| Circle::new((points[i].0, points[i].1), 6, COLORS[1].filled())),
            )
            .map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(
                points
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite())
                    .map(|(k, p)| {
                        Text::new(
                            format!("{}", k + 1),
                            (p.0, p.1),
                            ("sans-serif", 11).into_font(),
                        )
                    }),
            )
            .map_err(|x| e(x.to_string()))?;
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(x.to_string()))?;
        root.present().map_err(|x| e(x.to_string()))?;
    }
    write_svg(path, &svg)
}
