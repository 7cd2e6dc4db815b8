//! The report's other charts, in SVG: bootstrap distributions, loci of several conditions overlaid
//! in one phase plane, and maps of a residual over the phase plane.

use crate::portrait::{PlotError, err, register_font};
use comzmp_core::geometry::Point;
use plotters::prelude::*;

/// One histogram panel: name, replicate values, the point estimate and the truth if known.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Histogram {
    /// Parameter name.
    pub name: String,
    /// Bootstrap replicates.
    pub values: Vec<f64>,
    /// Point estimate.
    pub estimate: f64,
    /// Truth, if known.
    pub truth: Option<f64>,
}

const COLOURS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

fn finite_range(v: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for x in v.filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    (lo.is_finite() && hi.is_finite()).then_some((lo, hi))
}

/// Histograms of bootstrap replicates, three panels per row; the estimate as a black line, the
/// truth as a red one.
pub fn histograms_svg(
    title: &str,
    panels: &[Histogram],
    width_px: u32,
) -> Result<String, PlotError> {
    register_font();
    let cols = 3usize;
    let rows = panels.len().div_ceil(cols).max(1);
    let h = 60 + 220 * rows as u32;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width_px.max(400), h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (head, body) = root.split_vertically(40);
        head.draw(&Text::new(
            title.to_string(),
            (10, 10),
            ("sans-serif", 18).into_font(),
        ))
        .map_err(err)?;
        let areas = body.split_evenly((rows, cols));
        for (p, area) in panels.iter().zip(areas.iter()) {
            let mut all: Vec<f64> = p.values.clone();
            all.push(p.estimate);
            all.extend(p.truth);
            let Some((mut lo, mut hi)) = finite_range(all.into_iter()) else {
                continue;
            };
            if hi - lo < 1e-12 {
                lo -= 1e-6;
                hi += 1e-6;
            }
            let pad = 0.05 * (hi - lo);
            let (lo, hi) = (lo - pad, hi + pad);
            let bins = 30usize;
            let mut counts = vec![0u32; bins];
            for v in p.values.iter().filter(|v| v.is_finite()) {
                let k = (((v - lo) / (hi - lo)) * bins as f64).floor() as isize;
                counts[k.clamp(0, bins as isize - 1) as usize] += 1;
            }
            let top = counts.iter().copied().max().unwrap_or(1).max(1) as f64 * 1.1;
            let mut chart = ChartBuilder::on(area)
                .caption(&p.name, ("sans-serif", 14))
                .margin(6)
                .margin_right(24)
                .x_label_area_size(24)
                .y_label_area_size(36)
                .build_cartesian_2d(lo..hi, 0.0..top)
                .map_err(err)?;
            let fmt = tick_format(hi - lo, 4);
            chart
                .configure_mesh()
                .x_labels(4)
                .y_labels(4)
                .x_label_formatter(&fmt)
                .y_label_formatter(&|v: &f64| format!("{v:.0}"))
                .y_desc("replicates")
                .label_style(("sans-serif", 10))
                .axis_desc_style(("sans-serif", 10))
                .draw()
                .map_err(err)?;
            let w = (hi - lo) / bins as f64;
            chart
                .draw_series(counts.iter().enumerate().map(|(k, c)| {
                    let x0 = lo + k as f64 * w;
                    Rectangle::new(
                        [(x0, 0.0), (x0 + w, *c as f64)],
                        COLOURS[0].mix(0.6).filled(),
                    )
                }))
                .map_err(err)?;
            for (v, c) in [(Some(p.estimate), BLACK), (p.truth, RGBColor(215, 35, 35))] {
                if let Some(v) = v {
                    chart
                        .draw_series(LineSeries::new([(v, 0.0), (v, top)], c.stroke_width(2)))
                        .map_err(err)?;
                }
            }
        }
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// A tick formatter for a range of `span` with about `ticks` ticks: enough decimals that
/// neighbouring ticks differ (narrow ranges printed 2.0, 2.0, 2.0), and never "-0.0".
pub fn tick_format(span: f64, ticks: usize) -> impl Fn(&f64) -> String {
    let step = (span / ticks.max(1) as f64).abs();
    let digits = if step > 0.0 && step.is_finite() {
        (-step.log10()).ceil().clamp(0.0, 8.0) as usize
    } else {
        2
    };
    move |v: &f64| {
        let t = format!("{v:.digits$}");
        if t.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            t.trim_start_matches('-').to_string()
        } else {
            t
        }
    }
}

/// Loci of several groups (conditions) in one phase plane, one colour per group.
pub fn overlay_svg(
    title: &str,
    groups: &[(String, Vec<Vec<Point>>)],
    width_px: u32,
    height_px: u32,
) -> Result<String, PlotError> {
    lines_svg(
        title,
        ("x - reference [m]", "xd [m/s]"),
        groups,
        width_px,
        height_px,
    )
}

/// Polylines of several groups in one plane with the axis names `(x, y)`, one colour per group,
/// each group's name in the legend.
pub fn lines_svg(
    title: &str,
    axes: (&str, &str),
    groups: &[(String, Vec<Vec<Point>>)],
    width_px: u32,
    height_px: u32,
) -> Result<String, PlotError> {
    register_font();
    let pts = || groups.iter().flat_map(|g| g.1.iter().flatten());
    let (x0, x1) = finite_range(pts().map(|p| p[0])).unwrap_or((-1.0, 1.0));
    let (v0, v1) = finite_range(pts().map(|p| p[1])).unwrap_or((-1.0, 1.0));
    let (px, pv) = (0.05 * (x1 - x0).max(1e-3), 0.05 * (v1 - v0).max(1e-3));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width_px.max(300), height_px.max(240)))
            .into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(x0 - px..x1 + px, v0 - pv..v1 + pv)
            .map_err(err)?;
        let (fx, fv) = (
            tick_format(x1 - x0 + 2.0 * px, 10),
            tick_format(v1 - v0 + 2.0 * pv, 10),
        );
        chart
            .configure_mesh()
            .x_desc(axes.0)
            .y_desc(axes.1)
            .x_label_formatter(&fx)
            .y_label_formatter(&fv)
            .draw()
            .map_err(err)?;
        for (k, (label, loci)) in groups.iter().enumerate() {
            let c = COLOURS[k % COLOURS.len()];
            for (i, l) in loci.iter().enumerate() {
                let s = chart
                    .draw_series(LineSeries::new(
                        l.iter().map(|p| (p[0], p[1])),
                        c.stroke_width(1),
                    ))
                    .map_err(err)?;
                if i == 0 {
                    s.label(label.clone())
                        .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], c));
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// A map of a value over the phase plane: `cells[i][j]` for x bin `i` of `x_range` and xd bin `j` of
/// `xd_range` (`None`: no samples), coloured from white (0) to dark red (`max`).
pub fn heatmap_svg(
    title: &str,
    x_range: (f64, f64),
    xd_range: (f64, f64),
    cells: &[Vec<Option<f64>>],
    value_name: &str,
    width_px: u32,
    height_px: u32,
) -> Result<String, PlotError> {
    register_font();
    let nx = cells.len().max(1);
    let nv = cells.first().map_or(1, |c| c.len().max(1));
    let max = cells
        .iter()
        .flatten()
        .flatten()
        .fold(0.0f64, |m, v| m.max(*v))
        .max(1e-12);
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width_px.max(300), height_px.max(240)))
            .into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let w = width_px.max(300);
        let (plot, bar) = root.split_horizontally(w - 90);
        let shade = |f: f64| {
            RGBColor(
                255 - (f * 100.0) as u8,
                255 - (f * 225.0) as u8,
                255 - (f * 225.0) as u8,
            )
        };
        // The colour scale: 0 at the bottom, the largest cell at the top.
        let mut scale = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(46)
            .margin_right(8)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..1.0, 0.0..max)
            .map_err(err)?;
        let fmt = tick_format(max, 5);
        scale
            .configure_mesh()
            .disable_x_mesh()
            .disable_x_axis()
            .y_labels(5)
            .y_label_formatter(&fmt)
            .y_desc(value_name)
            .label_style(("sans-serif", 10))
            .draw()
            .map_err(err)?;
        let steps = 50;
        scale
            .draw_series((0..steps).map(|k| {
                let (a, b) = (k as f64 / steps as f64, (k + 1) as f64 / steps as f64);
                Rectangle::new(
                    [(0.0, a * max), (1.0, b * max)],
                    shade(0.5 * (a + b)).filled(),
                )
            }))
            .map_err(err)?;
        let mut chart = ChartBuilder::on(&plot)
            .caption(format!("{title} (blank: no samples)"), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d(x_range.0..x_range.1, xd_range.0..xd_range.1)
            .map_err(err)?;
        let (fx, fv) = (
            tick_format(x_range.1 - x_range.0, 10),
            tick_format(xd_range.1 - xd_range.0, 10),
        );
        chart
            .configure_mesh()
            .x_desc("x - reference [m]")
            .y_desc("xd [m/s]")
            .x_label_formatter(&fx)
            .y_label_formatter(&fv)
            .draw()
            .map_err(err)?;
        let (dx, dv) = (
            (x_range.1 - x_range.0) / nx as f64,
            (xd_range.1 - xd_range.0) / nv as f64,
        );
        chart
            .draw_series(cells.iter().enumerate().flat_map(|(i, col)| {
                col.iter().enumerate().filter_map(move |(j, v)| {
                    v.map(|v| {
                        let c = shade((v / max).clamp(0.0, 1.0));
                        let (x, y) = (x_range.0 + i as f64 * dx, xd_range.0 + j as f64 * dv);
                        Rectangle::new([(x, y), (x + dx, y + dv)], c.filled())
                    })
                })
            }))
            .map_err(err)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_charts_render() {
        let h = histograms_svg(
            "bootstrap",
            &[Histogram {
                name: "k1".into(),
                values: (0..100).map(|i| 2.0 + 0.001 * i as f64).collect(),
                estimate: 2.05,
                truth: Some(2.03),
            }],
            900,
        )
        .unwrap();
        assert!(h.contains("<svg") && h.contains("k1"));
        let o = overlay_svg(
            "loci",
            &[
                ("a".into(), vec![vec![[0.0, 0.0], [0.1, 0.2]]]),
                ("b".into(), vec![vec![[0.0, 0.1], [-0.1, 0.0]]]),
            ],
            800,
            600,
        )
        .unwrap();
        assert!(o.contains("<svg"));
        let m = heatmap_svg(
            "residual",
            (-0.2, 0.2),
            (-1.0, 1.0),
            &[vec![Some(1.0), None], vec![Some(0.5), Some(2.0)]],
            "mm",
            800,
            600,
        )
        .unwrap();
        // The colour scale is labelled with the value's unit and reaches the largest cell.
        assert!(
            m.contains("<svg") && m.contains("\nmm\n") && m.contains("\n2.0\n"),
            "{m}"
        );
        let f = tick_format(0.004, 4);
        assert_eq!(
            (f(&2.001), f(&2.002), f(&-0.0001)),
            ("2.001".into(), "2.002".into(), "0.000".into())
        );
    }
}
