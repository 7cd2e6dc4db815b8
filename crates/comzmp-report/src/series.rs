//! Per-trial time series: lateral COM position and ZMP with the support limits and the reference,
//! the velocity below, and bands of the controller mode (S1, S2, S3) behind both; the fitted span
//! (inside the guard intervals) between grey lines. SVG.

use crate::portrait::{PlotError, encode_png, err, register_font};
use comzmp_core::model::Mode;
use plotters::prelude::*;

/// One trial's series, time from the valid start.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Title (the trial).
    pub title: String,
    /// Time (s).
    pub time_s: Vec<f64>,
    /// Lateral COM position (m).
    pub x_m: Vec<f64>,
    /// Lateral COM velocity (m/s).
    pub xd_m_s: Vec<f64>,
    /// ZMP (m).
    pub zmp_m: Vec<f64>,
    /// Support limits (m).
    pub zmp_limits_m: (f64, f64),
    /// Reference (m).
    pub reference_m: f64,
    /// Mode of each sample.
    pub modes: Vec<Option<Mode>>,
    /// Fitted time span (s).
    pub fitted_s: (f64, f64),
}

const BAND: [RGBColor; 3] = [
    RGBColor(253, 224, 221),
    RGBColor(226, 244, 226),
    RGBColor(222, 233, 250),
];

fn range(vals: &[&[f64]], pad: f64) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for v in vals {
        for x in v.iter().filter(|x| x.is_finite()) {
            lo = lo.min(*x);
            hi = hi.max(*x);
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let m = ((hi - lo) * pad).max(1e-3);
    (lo - m, hi + m)
}

fn validate(s: &Series) -> Result<(), PlotError> {
    let n = s.time_s.len();
    if n < 2 || s.x_m.len() != n || s.xd_m_s.len() != n || s.zmp_m.len() != n {
        return Err(PlotError::Draw(format!(
            "{}: series of unequal or too short length",
            s.title
        )));
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, plotters::coord::Shift>,
    s: &Series,
    height_px: u32,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let n = s.time_s.len();
    let (t0, t1) = (s.time_s[0], s.time_s[n - 1]);
    root.fill(&WHITE).map_err(err)?;
    let (top, bottom) = root.split_vertically((height_px as f64 * 0.58) as u32);
    let lims = [s.zmp_limits_m.0, s.zmp_limits_m.1];
    let (ylo, yhi) = range(&[&s.x_m, &s.zmp_m, &lims], 0.08);
    let (vlo, vhi) = range(&[&s.xd_m_s], 0.1);
    for (area, lo, hi, label, panel) in [
        (&top, ylo, yhi, "position [m]", 0),
        (&bottom, vlo, vhi, "velocity [m/s]", 1),
    ] {
        let mut chart = ChartBuilder::on(area)
            .caption(
                if panel == 0 { s.title.as_str() } else { "" },
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(if panel == 1 { 32 } else { 8 })
            .y_label_area_size(58)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        mesh.y_desc(label).label_style(("sans-serif", 12));
        if panel == 1 {
            mesh.x_desc("time from the valid start [s]");
        }
        mesh.draw().map_err(err)?;
        // Mode bands.
        let mut i = 0;
        while i < n {
            let m = s.modes.get(i).copied().flatten();
            let mut j = i;
            while j + 1 < n && s.modes.get(j + 1).copied().flatten() == m {
                j += 1;
            }
            if let Some(m) = m {
                let k = match m {
                    Mode::S1 => 0,
                    Mode::S2 => 1,
                    Mode::S3 => 2,
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(s.time_s[i], lo), (s.time_s[j], hi)],
                        BAND[k].filled(),
                    )))
                    .map_err(err)?;
            }
            i = j + 1;
        }
        for t in [s.fitted_s.0, s.fitted_s.1] {
            chart
                .draw_series(LineSeries::new(
                    [(t, lo), (t, hi)],
                    RGBColor(150, 150, 150).stroke_width(1),
                ))
                .map_err(err)?;
        }
        if panel == 0 {
            for (v, c) in [
                (s.zmp_limits_m.0, RGBColor(215, 35, 35)),
                (s.zmp_limits_m.1, RGBColor(215, 35, 35)),
                (s.reference_m, RGBColor(120, 120, 120)),
            ] {
                chart
                    .draw_series(LineSeries::new([(t0, v), (t1, v)], c.stroke_width(1)))
                    .map_err(err)?;
            }
            chart
                .draw_series(LineSeries::new(
                    s.time_s.iter().zip(&s.zmp_m).map(|(t, v)| (*t, *v)),
                    RGBColor(255, 127, 14).stroke_width(2),
                ))
                .map_err(err)?
                .label("ZMP")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], RGBColor(255, 127, 14)));
            chart
                .draw_series(LineSeries::new(
                    s.time_s.iter().zip(&s.x_m).map(|(t, v)| (*t, *v)),
                    BLACK.stroke_width(2),
                ))
                .map_err(err)?
                .label("COM x")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 16, y)], BLACK));
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font(("sans-serif", 12))
                .draw()
                .map_err(err)?;
        } else {
            chart
                .draw_series(LineSeries::new(
                    s.time_s.iter().zip(&s.xd_m_s).map(|(t, v)| (*t, *v)),
                    RGBColor(31, 119, 180).stroke_width(2),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Render a trial's series as SVG.
pub fn series_svg(s: &Series, width_px: u32, height_px: u32) -> Result<String, PlotError> {
    register_font();
    validate(s)?;
    let (w, h) = (width_px.max(300), height_px.max(240));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (w, h)).into_drawing_area();
        draw(&root, s, h)?;
        root.present().map_err(err)?;
    }
    Ok(out)
}

/// Render a trial's series as PNG bytes.
pub fn series_png(s: &Series, width_px: u32, height_px: u32) -> Result<Vec<u8>, PlotError> {
    register_font();
    validate(s)?;
    let (w, h) = (width_px.max(300), height_px.max(240));
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root, s, h)?;
        root.present().map_err(err)?;
    }
    encode_png(&rgb, w, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_series_renders_with_bands_and_refuses_ragged_input() {
        let n = 200;
        let t: Vec<f64> = (0..n).map(|i| i as f64 * 0.01).collect();
        let s = Series {
            title: "trial".into(),
            x_m: t.iter().map(|t| 0.1 * (-t).exp()).collect(),
            xd_m_s: t.iter().map(|t| -0.1 * (-t).exp()).collect(),
            zmp_m: t.iter().map(|t| (0.3 * (-t).exp()).min(0.2)).collect(),
            modes: (0..n)
                .map(|i| Some(if i < 50 { Mode::S1 } else { Mode::S2 }))
                .collect(),
            zmp_limits_m: (-0.2, 0.2),
            reference_m: 0.0,
            fitted_s: (0.5, 1.5),
            time_s: t,
        };
        let svg = series_svg(&s, 800, 500).unwrap();
        assert!(svg.starts_with("<svg") || svg.contains("<svg"));
        assert!(svg.contains("ZMP") && svg.contains("velocity"));
        let png = series_png(&s, 800, 500).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let mut bad = s.clone();
        bad.x_m.pop();
        assert!(series_svg(&bad, 800, 500).is_err());
    }
}
