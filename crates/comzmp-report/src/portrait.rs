//! Phase portraits in the style of the paper's Fig. 2: streamlines of the closed loop, the switching
//! lines a (S1|S2, $\tilde x_Z = x_{Z\max}$) and b (S2|S3, $\tilde x_Z = x_{Z\min}$), the capture-strip
//! edges $x + \dot x/\omega = x_{Z\min}, x_{Z\max}$ (dashed), the exact stable region shaded with its
//! boundary (the saddles' stable manifolds), the equilibria, a parameter legend, and measured loci
//! overlaid, coloured by label. Axes are x (m) and xd (m/s). SVG and PNG from the same drawing code.
//!
//! ## Reference
//! Kaneta, Murai, Sugihara, Fig. 2 (portraits), Figs. 6 and 10 (loci over identified portraits).

use comzmp_core::geometry::{PhaseBox, Point, clip_polyline};
use comzmp_core::model::{Mode, State};
use comzmp_core::region::{RegionKind, StableRegion};
use comzmp_core::sim::Stepper;
use comzmp_io::phase_csv::Locus;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;

/// Errors of figure drawing.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The drawing backend failed.
    #[error("drawing the figure failed: {0}")]
    Draw(String),
    /// The ranges are empty or not finite.
    #[error(
        "plot range x = {x:?}, xd = {xd:?} is empty or not finite: give min < max, e.g. --x-range -0.3,0.3"
    )]
    BadRange {
        /// x range.
        x: (f64, f64),
        /// xd range.
        xd: (f64, f64),
    },
    /// PNG encoding failed.
    #[error("encoding the PNG failed: {0}")]
    Png(String),
}

/// Options of a portrait.
#[derive(Debug, Clone, PartialEq)]
pub struct PortraitOptions {
    /// The plotted box (x in m, xd in m/s).
    pub bounds: PhaseBox,
    /// Width in pixels.
    pub width_px: u32,
    /// Height in pixels.
    pub height_px: u32,
    /// Title line (e.g. "(A) q1 = 0.2, q2 = 0.6").
    pub title: Option<String>,
    /// Draw streamlines of the closed loop.
    pub streamlines: bool,
    /// The stable-region share to print in the legend, if computed.
    pub strip_share: Option<f64>,
}

impl PortraitOptions {
    /// Defaults for a box: 900 x 760 px, streamlines on, no title.
    pub fn new(bounds: PhaseBox) -> Self {
        Self {
            bounds,
            width_px: 900,
            height_px: 760,
            title: None,
            streamlines: true,
            strip_share: None,
        }
    }
}

static FONT: Once = Once::new();

pub(crate) fn register_font() {
    FONT.call_once(|| {
        // DejaVu Sans (Bitstream Vera licence, assets/DejaVuSans-LICENSE.txt): no system fonts needed.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        );
    });
}

const REGION_FILL: RGBColor = RGBColor(190, 215, 250);
const MANIFOLD: RGBColor = RGBColor(20, 70, 200);
const SWITCH: RGBColor = RGBColor(215, 35, 35);
const STREAM: RGBColor = RGBColor(150, 150, 150);
const EDGE: RGBColor = RGBColor(40, 40, 40);
/// Colours of loci labels (the Tableau 10 palette, without the blue of the region; its red, too
/// close to the switching lines, last).
const PALETTE: [RGBColor; 9] = [
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(214, 39, 40),
];

/// Render a portrait as an SVG document.
pub fn portrait_svg(
    region: &StableRegion,
    loci: &[Locus],
    opts: &PortraitOptions,
) -> Result<String, PlotError> {
    check(opts)?;
    register_font();
    let mut out = String::new();
    {
        let root =
            SVGBackend::with_string(&mut out, (opts.width_px, opts.height_px)).into_drawing_area();
        draw(&root, region, loci, opts)?;
        root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
    }
    Ok(out)
}

/// Render a portrait as PNG bytes.
pub fn portrait_png(
    region: &StableRegion,
    loci: &[Locus],
    opts: &PortraitOptions,
) -> Result<Vec<u8>, PlotError> {
    check(opts)?;
    register_font();
    let (w, h) = (opts.width_px, opts.height_px);
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root, region, loci, opts)?;
        root.present().map_err(|e| PlotError::Draw(e.to_string()))?;
    }
    encode_png(&rgb, w, h)
}

/// Encode RGB pixels as PNG.
pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, PlotError> {
    let mut png_bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png_bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| PlotError::Png(e.to_string()))?;
        writer
            .write_image_data(rgb)
            .map_err(|e| PlotError::Png(e.to_string()))?;
    }
    Ok(png_bytes)
}

fn check(opts: &PortraitOptions) -> Result<(), PlotError> {
    let b = &opts.bounds;
    let ok = [b.x.0, b.x.1, b.xd.0, b.xd.1].iter().all(|v| v.is_finite())
        && b.x.0 < b.x.1
        && b.xd.0 < b.xd.1
        && opts.width_px >= 200
        && opts.height_px >= 200;
    if ok {
        Ok(())
    } else {
        Err(PlotError::BadRange { x: b.x, xd: b.xd })
    }
}

pub(crate) fn err<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// The parameter legend lines.
pub fn legend_lines(region: &StableRegion, strip_share: Option<f64>) -> Vec<String> {
    let cl = region.closed_loop();
    let g = cl.gains();
    let q = cl.poles();
    let sup = cl.support();
    let qs = if q.is_complex() {
        format!("q = {:.3} ± {:.3}i", q.q1.re, q.q1.im.abs())
    } else {
        format!("q1 = {:.3}, q2 = {:.3}", q.q1.re, q.q2.re)
    };
    let mut second = format!("k1 = {:.3}, k2 = {:.3} s, {qs} (poles −ωq)", g.k1, g.k2);
    if let Some((wn, zeta)) = cl.natural_frequency_and_damping() {
        second.push_str(&format!(", ωn = {wn:.2} rad/s, ζ = {zeta:.2}"));
    }
    let mut third = format!("stable region: {}", region.kind().label());
    if let Some(s) = strip_share {
        third.push_str(&format!(
            ", {:.1} % of the capture strip in this box",
            100.0 * s
        ));
    }
    if let RegionKind::Degenerate { reason } = region.kind() {
        third.push_str(&format!(" ({reason})"));
    }
    vec![
        format!(
            "ω = {:.3} 1/s, x_Zmin = {:.3} m, x_Zmax = {:.3} m, reference = {:.3} m",
            cl.omega(),
            sup.zmp_min(),
            sup.zmp_max(),
            cl.reference()
        ),
        second,
        third,
    ]
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    region: &StableRegion,
    loci: &[Locus],
    opts: &PortraitOptions,
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(err)?;
    let b = opts.bounds;
    let cl = region.closed_loop();
    let title_h = if opts.title.is_some() { 34 } else { 0 };
    let (head, body) = root.split_vertically(title_h + 70);
    if let Some(t) = &opts.title {
        head.draw(&Text::new(
            t.clone(),
            (14, 8),
            ("sans-serif", 24).into_font().color(&BLACK),
        ))
        .map_err(err)?;
    }
    for (i, line) in legend_lines(region, opts.strip_share).iter().enumerate() {
        head.draw(&Text::new(
            line.clone(),
            (14, title_h + 8 + 21 * i as i32),
            ("sans-serif", 16).into_font().color(&RGBColor(30, 30, 30)),
        ))
        .map_err(err)?;
    }
    let mut chart = ChartBuilder::on(&body)
        .margin(14)
        .x_label_area_size(46)
        .y_label_area_size(66)
        .build_cartesian_2d(b.x.0..b.x.1, b.xd.0..b.xd.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("ẋ [m/s]")
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .x_labels(9)
        .y_labels(9)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .light_line_style(TRANSPARENT)
        .bold_line_style(RGBColor(228, 228, 228))
        .draw()
        .map_err(err)?;

    // Stable region: exact intervals on pixel-thin rows.
    let (_, plot_h) = chart.plotting_area().dim_in_pixel();
    let rows = (plot_h / 2).max(50) as usize;
    let dy = (b.xd.1 - b.xd.0) / rows as f64;
    let mut rects = Vec::new();
    let mut intervals = Vec::new();
    for i in 0..rows {
        let y = b.xd.0 + (i as f64 + 0.5) * dy;
        intervals.clear();
        region.row_intervals(y, b.x, &mut intervals);
        for &(x0, x1) in &intervals {
            let y0 = b.xd.0 + i as f64 * dy;
            let y1 = (y0 + 1.35 * dy).min(b.xd.1);
            rects.push(Rectangle::new([(x0, y0), (x1, y1)], REGION_FILL.filled()));
        }
    }
    chart
        .draw_series(rects)
        .map_err(err)?
        .label("stable region")
        .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], REGION_FILL.filled()));

    // Streamlines.
    if opts.streamlines {
        let stepper = Stepper::new(cl);
        let lines = streamlines(&stepper, &b);
        for line in &lines {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    line.points.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                    STREAM.stroke_width(1),
                )))
                .map_err(err)?;
        }
        let area = chart.plotting_area();
        for line in &lines {
            if let Some((tip, dir)) = line.arrow {
                let p = area.map_coordinate(&(tip[0], tip[1]));
                let q = area.map_coordinate(&(tip[0] + dir[0], tip[1] + dir[1]));
                let (ux, uy) = ((q.0 - p.0) as f64, (q.1 - p.1) as f64);
                let n = (ux * ux + uy * uy).sqrt();
                if n > 0.0 {
                    let (ux, uy) = (ux / n, uy / n);
                    let (s, wdt) = (9.0, 4.0);
                    let tri = vec![
                        (p.0 + (ux * s * 0.5) as i32, p.1 + (uy * s * 0.5) as i32),
                        (
                            p.0 - (ux * s * 0.5 - uy * wdt) as i32,
                            p.1 - (uy * s * 0.5 + ux * wdt) as i32,
                        ),
                        (
                            p.0 - (ux * s * 0.5 + uy * wdt) as i32,
                            p.1 - (uy * s * 0.5 - ux * wdt) as i32,
                        ),
                    ];
                    root.draw(&Polygon::new(tri, STREAM.filled()))
                        .map_err(err)?;
                }
            }
        }
    }

    // Capture-strip edges (dashed).
    let mut first = true;
    for (_, runs) in region.strip_edges(&b) {
        for run in runs {
            let s = chart
                .draw_series(DashedLineSeries::new(
                    run.iter().map(|p| (p[0], p[1])),
                    8,
                    6,
                    EDGE.stroke_width(2),
                ))
                .map_err(err)?;
            if first {
                s.label("capture-strip edges x + ẋ/ω = x_Zmin, x_Zmax")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], EDGE.stroke_width(2))
                    });
                first = false;
            }
        }
    }

    // Switching lines a and b.
    let g = cl.gains();
    let dxr = cl.reference();
    let sup = cl.support();
    let mut first = true;
    for (name, z) in [("a", sup.zmp_max()), ("b", sup.zmp_min())] {
        let Some(seg) = line_in_box(g.k1, g.k2, z - dxr + g.k1 * dxr, &b) else {
            continue;
        };
        for run in clip_polyline(&seg, &b) {
            let s = chart
                .draw_series(LineSeries::new(
                    run.iter().map(|p| (p[0], p[1])),
                    SWITCH.stroke_width(2),
                ))
                .map_err(err)?;
            if first {
                s.label("switching lines a (S1|S2), b (S2|S3)")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], SWITCH.stroke_width(2))
                    });
                first = false;
            }
            // Label near the end of the line that is highest on the plot.
            let top = if run[0][1] > run[run.len() - 1][1] {
                run[0]
            } else {
                run[run.len() - 1]
            };
            let inward = [
                0.5 * (b.x.0 + b.x.1) - top[0],
                0.5 * (b.xd.0 + b.xd.1) - top[1],
            ];
            let at = (top[0] + 0.09 * inward[0], top[1] + 0.09 * inward[1]);
            chart
                .draw_series(std::iter::once(Text::new(
                    name.to_string(),
                    at,
                    ("sans-serif", 22).into_font().color(&SWITCH),
                )))
                .map_err(err)?;
        }
    }

    // Boundary of the stable region: the saddles' stable manifolds.
    let mut first = true;
    for (_, runs) in region.boundary_in(&b) {
        for run in runs {
            let run = thin(&run, &b, 0.002);
            let s = chart
                .draw_series(LineSeries::new(
                    run.iter().map(|p| (p[0], p[1])),
                    MANIFOLD.stroke_width(3),
                ))
                .map_err(err)?;
            if first {
                s.label("stable manifolds of the saddles (region boundary)")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], MANIFOLD.stroke_width(3))
                    });
                first = false;
            }
        }
    }

    // Measured loci, coloured by label.
    let mut labels: Vec<&str> = Vec::new();
    for l in loci {
        if !labels.contains(&l.label.as_str()) {
            labels.push(&l.label);
        }
    }
    for (li, label) in labels.iter().enumerate() {
        let colour = PALETTE[li % PALETTE.len()];
        let mut first = true;
        for l in loci.iter().filter(|l| l.label == *label) {
            for run in clip_polyline(&l.points, &b) {
                let s = chart
                    .draw_series(LineSeries::new(
                        run.iter().map(|p| (p[0], p[1])),
                        colour.stroke_width(2),
                    ))
                    .map_err(err)?;
                if first {
                    let name = if label.is_empty() {
                        "measured loci".to_string()
                    } else {
                        format!("loci: {label}")
                    };
                    s.label(name).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
                    first = false;
                }
            }
            if let Some(p) = l.points.first().filter(|p| b.contains(**p)) {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        (p[0], p[1]),
                        3,
                        colour.filled(),
                    )))
                    .map_err(err)?;
            }
        }
    }

    // Equilibria: the reference (filled when it attracts) and the saddles (open).
    let attracts = !matches!(region.kind(), RegionKind::Degenerate { .. });
    let r = (dxr, 0.0);
    if b.contains([r.0, r.1]) {
        let style = if attracts {
            BLACK.filled()
        } else {
            BLACK.stroke_width(2)
        };
        chart
            .draw_series(std::iter::once(Circle::new(r, 6, style)))
            .map_err(err)?
            .label(if attracts {
                "reference equilibrium (stable)"
            } else {
                "reference equilibrium (not asymptotically stable)"
            })
            .legend(move |(x, y)| Circle::new((x + 9, y), 5, style));
    }
    if g.k1 > 1.0 {
        let mut first = true;
        for z in [sup.zmp_min(), sup.zmp_max()] {
            if b.contains([z, 0.0]) {
                let s = chart
                    .draw_series(std::iter::once(Circle::new(
                        (z, 0.0),
                        6,
                        BLACK.stroke_width(2),
                    )))
                    .map_err(err)?;
                if first {
                    s.label("saddles (ZMP at a support edge)")
                        .legend(|(x, y)| Circle::new((x + 9, y), 5, BLACK.stroke_width(2)));
                    first = false;
                }
            }
        }
    }

    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Drop points closer than `frac` of the box to the last kept one (keeps both ends), so thick lines
/// are not drawn as many sub-pixel segments.
fn thin(points: &[Point], b: &PhaseBox, frac: f64) -> Vec<Point> {
    let (sx, sy) = (b.x.1 - b.x.0, b.xd.1 - b.xd.0);
    let mut out: Vec<Point> = Vec::with_capacity(points.len());
    for (i, p) in points.iter().enumerate() {
        let keep = match out.last() {
            None => true,
            Some(l) => {
                i + 1 == points.len() || ((p[0] - l[0]) / sx).hypot((p[1] - l[1]) / sy) >= frac
            }
        };
        if keep {
            out.push(*p);
        }
    }
    out
}

/// A tick label without a negative zero.
fn tick(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" { "0".to_string() } else { s }
}

/// The line `a x + b xd = c` as a segment spanning the box (before clipping), if it is a line.
fn line_in_box(a: f64, bcoef: f64, c: f64, bx: &PhaseBox) -> Option<Vec<Point>> {
    let span = (bx.x.1 - bx.x.0).max(bx.xd.1 - bx.xd.0) * 10.0;
    if bcoef.abs() * (bx.xd.1 - bx.xd.0) >= a.abs() * (bx.x.1 - bx.x.0) * 1e-9 && bcoef != 0.0 {
        let xs = [bx.x.0 - span, bx.x.1 + span];
        Some(xs.iter().map(|&x| [x, (c - a * x) / bcoef]).collect())
    } else if a != 0.0 {
        let x = c / a;
        Some(vec![[x, bx.xd.0 - span], [x, bx.xd.1 + span]])
    } else {
        None
    }
}

/// One streamline with an arrow (tip point and direction) at its middle.
struct Streamline {
    points: Vec<Point>,
    arrow: Option<(Point, Point)>,
}

/// Evenly spread streamlines: seeds on a grid, each traced forward and backward with the exact
/// stepper until it leaves the box, nears an equilibrium, or runs into another streamline's cell.
fn streamlines(stepper: &Stepper, b: &PhaseBox) -> Vec<Streamline> {
    const CELLS: usize = 36;
    const SEEDS: usize = 18;
    let cl = stepper.closed_loop();
    let w = cl.omega();
    let cell = |p: Point| -> Option<usize> {
        let i = ((p[0] - b.x.0) / (b.x.1 - b.x.0) * CELLS as f64).floor();
        let j = ((p[1] - b.xd.0) / (b.xd.1 - b.xd.0) * CELLS as f64).floor();
        if (0.0..CELLS as f64).contains(&i) && (0.0..CELLS as f64).contains(&j) {
            Some(i as usize * CELLS + j as usize)
        } else {
            None
        }
    };
    let sup = cl.support();
    let equilibria = [
        [cl.reference(), 0.0],
        [sup.zmp_min(), 0.0],
        [sup.zmp_max(), 0.0],
    ];
    let near_eq = |p: Point| {
        equilibria.iter().any(|e| {
            ((p[0] - e[0]) / (b.x.1 - b.x.0)).abs() < 0.006
                && ((p[1] - e[1]) / (b.xd.1 - b.xd.0)).abs() < 0.006
        })
    };
    let mut owner: Vec<Option<usize>> = vec![None; CELLS * CELLS];
    let mut out = Vec::new();
    let dt = 0.01 / w;
    // Seeds in a fixed interleaved order so that the first lines spread over the whole box.
    let mut seeds = Vec::new();
    for step in [6usize, 3, 1] {
        for i in (0..SEEDS).step_by(step) {
            for j in (0..SEEDS).step_by(step) {
                if !seeds.contains(&(i, j)) {
                    seeds.push((i, j));
                }
            }
        }
    }
    for (i, j) in seeds {
        let seed = [
            b.x.0 + (i as f64 + 0.5) / SEEDS as f64 * (b.x.1 - b.x.0),
            b.xd.0 + (j as f64 + 0.5) / SEEDS as f64 * (b.xd.1 - b.xd.0),
        ];
        let Some(c0) = cell(seed) else { continue };
        if owner[c0].is_some() {
            continue;
        }
        let id = out.len();
        let mut halves: [Vec<Point>; 2] = [Vec::new(), Vec::new()];
        for (k, sign) in [1.0f64, -1.0].into_iter().enumerate() {
            let mut s = State::new(seed[0], seed[1]);
            let mut mode: Mode = cl.mode(s);
            for _ in 0..1500 {
                let (n, m) = stepper.advance(s, mode, sign * dt, &mut |_| {});
                s = n;
                mode = m;
                let p = [s.x, s.xd];
                let Some(c) = cell(p) else { break };
                if owner[c].is_some_and(|o| o != id) || near_eq(p) {
                    break;
                }
                owner[c] = Some(id);
                halves[k].push(p);
            }
        }
        owner[c0] = Some(id);
        let [fwd, mut bwd] = halves;
        if fwd.len() + bwd.len() < 8 {
            continue;
        }
        bwd.reverse();
        let mut points = bwd;
        points.push(seed);
        let mid = points.len();
        points.extend(fwd);
        let arrow = if points.len() > mid + 2 {
            let k = (mid + points.len()) / 2;
            let (p, q) = (points[k - 1], points[k]);
            Some((p, [q[0] - p[0], q[1] - p[1]]))
        } else if mid >= 3 {
            let (p, q) = (points[mid / 2 - 1], points[mid / 2]);
            Some((p, [q[0] - p[0], q[1] - p[1]]))
        } else {
            None
        };
        out.push(Streamline { points, arrow });
    }
    out
}
